"""Statistics of a sweep's table: per combination of the axes, over its seeds.

For the DAF and each extreme (``<column>_max``, ``<column>_min``) of the ``ok``
rows: count, mean, standard deviation (``ddof = 1``), the 5 / 50 / 95 %
percentiles (linear interpolation between order statistics, numpy's default),
the 95 % confidence interval of the mean from Student's t,
``mean -/+ t(0.975, n - 1) sd / sqrt(n)``, and the characteristic value
``mean + 1.645 sd``, the 95 % fractile of a normal distribution with that mean and
sd: the value exceeded by 5 % of the seeds. For a ``<column>_min`` extreme the
adverse side is down, and its characteristic value is ``mean - 1.645 sd``, the 5 %
fractile. A statistic that needs more seeds than there are is NaN (sd and the
interval need two).

The convergence of a combination is the running mean over its first n seeds
(in seed order) and the running interval, n = 1 .. count: a user sees whether
the seeds were enough.
"""

from __future__ import annotations

from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
from scipy import stats as scipy_stats

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd

CONFIDENCE = 0.95
CHARACTERISTIC_Z = 1.645  # the standard normal's 95 % quantile
PERCENTILES = (5.0, 50.0, 95.0)
STATISTICS = ("count", "mean", "sd", "p5", "p50", "p95", "ci_low", "ci_high", "characteristic")
INTERVAL_METHOD = "Student's t"


def axes_of(table: pd.DataFrame) -> list[str]:
    """The axis columns of a results table: those between ``task`` and ``seed``."""
    columns = list(table.columns)
    return columns[columns.index("task") + 1:columns.index("seed")]


def measures_of(table: pd.DataFrame) -> list[str]:
    """The DAF and every extreme column the table has, in its order."""
    extremes = [c for c in table.columns if c.endswith(("_max", "_min"))]
    return ["daf", *extremes]


def is_minimum(measure: str) -> bool:
    return measure.endswith("_min")


def t_quantile(n: int | np.ndarray) -> np.ndarray:
    """The two-sided ``CONFIDENCE`` quantile of Student's t with n - 1 degrees of freedom
    (NaN below two values)."""
    n = np.asarray(n, dtype=float)
    dof = np.where(n >= 2, n - 1, np.nan)
    return scipy_stats.t.ppf(0.5 + CONFIDENCE / 2, dof)


def describe(values: Sequence[float] | np.ndarray, lower: bool = False) -> dict[str, float]:
    """The statistics of one sample (the finite values of ``values``); ``lower``: a
    minimum, whose characteristic value is the lower fractile."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = len(x)
    out = dict.fromkeys(STATISTICS, np.nan)
    out["count"] = n
    if n == 0:
        return out
    mean = float(x.mean())
    sd = float(x.std(ddof=1)) if n >= 2 else np.nan
    half = float(t_quantile(n)) * sd / np.sqrt(n)
    p5, p50, p95 = np.percentile(x, PERCENTILES)
    out.update(mean=mean, sd=sd, p5=float(p5), p50=float(p50), p95=float(p95),
               ci_low=mean - half, ci_high=mean + half,
               characteristic=mean + (-1 if lower else 1) * CHARACTERISTIC_Z * sd)
    return out


@dataclass(frozen=True)
class Combination:
    """One combination of the axis values and its rows (all statuses, in seed order)."""

    values: dict[str, Any]  # axis -> value
    rows: pd.DataFrame

    @property
    def ok(self) -> pd.DataFrame:
        return self.rows[self.rows["status"] == "ok"]

    @property
    def label(self) -> str:
        return ", ".join(f"{k} = {v}" for k, v in self.values.items()) or "all tasks"


def combinations(table: pd.DataFrame) -> Iterator[Combination]:
    """The combinations of the axes, in the table's order (a sweep's: file order)."""
    axes = axes_of(table)
    if not axes:
        yield Combination({}, table.sort_values("seed", kind="stable"))
        return
    for values, rows in table.groupby(axes, sort=False, dropna=False):
        values = values if isinstance(values, tuple) else (values,)
        plain = [v.item() if hasattr(v, "item") else v for v in values]
        yield Combination(dict(zip(axes, plain, strict=True)),
                          rows.sort_values("seed", kind="stable"))


def statistics_table(table: pd.DataFrame) -> pd.DataFrame:
    """One row per combination and measure: the axis values, ``measure``, then
    ``STATISTICS`` (as :func:`describe`, computed for all combinations at once)."""
    import pandas as pd

    axes = axes_of(table)
    measures = measures_of(table)
    by = axes or ["_all"]
    table = table if axes else table.assign(_all=0)
    every = pd.MultiIndex.from_frame(table[by].drop_duplicates())  # in the table's order
    groups = table[table["status"] == "ok"].groupby(by, sort=False, dropna=False)[measures]

    def long(frame: pd.DataFrame) -> pd.Series:
        if not isinstance(frame.index, pd.MultiIndex):
            frame.index = pd.MultiIndex.from_arrays([frame.index])
        frame = frame.reindex(every)
        frame.columns.name = "measure"
        return frame.stack(future_stack=True)

    out = pd.DataFrame({
        "count": long(groups.count()).fillna(0).astype("int64"),
        "mean": long(groups.mean()), "sd": long(groups.std(ddof=1)),
        **{f"p{p:g}": long(groups.quantile(p / 100)) for p in PERCENTILES},
    })
    n = out["count"].to_numpy(dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        half = t_quantile(n) * out["sd"].to_numpy() / np.sqrt(n)
    sign = np.where([is_minimum(m) for m in out.index.get_level_values("measure")], -1.0, 1.0)
    out["ci_low"] = out["mean"] - half
    out["ci_high"] = out["mean"] + half
    out["characteristic"] = out["mean"] + sign * CHARACTERISTIC_Z * out["sd"]
    out = out.reset_index()
    return out[[*axes, "measure", *STATISTICS]]


@dataclass(frozen=True)
class Convergence:
    n: np.ndarray  # 1 .. count
    mean: np.ndarray  # running mean over the first n values
    ci_low: np.ndarray  # running interval (NaN at n = 1)
    ci_high: np.ndarray


def convergence(values: Sequence[float] | np.ndarray) -> Convergence:
    """The running mean of ``values`` (finite ones, in order) and its interval."""
    x = np.asarray(values, dtype=float)
    x = x[np.isfinite(x)]
    n = np.arange(1, len(x) + 1, dtype=float)
    # Running sums of the values less the first one (which keeps the variance's
    # difference of sums from cancelling); clipped at 0 against rounding.
    shifted = x - (x[0] if len(x) else 0.0)
    mean_shifted = np.cumsum(shifted) / n
    squares = np.cumsum(shifted * shifted)
    var = (squares - n * mean_shifted**2) / np.maximum(n - 1, 1)
    half = t_quantile(n) * np.sqrt(np.clip(var, 0.0, None)) / np.sqrt(n)
    mean = mean_shifted + (x[0] if len(x) else 0.0)
    return Convergence(n.astype(int), mean, mean - half, mean + half)
