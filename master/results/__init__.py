"""Results of a run: the data (:mod:`.data`), its files (:mod:`.files`) and its
plots (:mod:`.plots`)."""

from cbv_cosim.results.data import TIMESERIES_COLUMNS, Results

__all__ = ["Results", "TIMESERIES_COLUMNS"]
