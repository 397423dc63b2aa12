"""``cbv bench``: the performance figures, each beside its target (:mod:`.sections`),
and the measurements behind them (:mod:`.fmus`, :mod:`.road`)."""
