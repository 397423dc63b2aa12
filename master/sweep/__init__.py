"""``cbv sweep``: parameter sweeps over scenario keys and road seeds on Dask."""
