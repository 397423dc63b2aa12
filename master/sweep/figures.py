"""The report's figures, as PNG files: the DAF against the first axis with its
band over the seeds, histograms of the DAF, and one convergence figure per
combination of the axes.

Rendered with ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, as
``results/plots.py``); matplotlib is imported when a figure is drawn.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from cbv_cosim.sweep.stats import Combination, combinations, convergence, describe

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from matplotlib.axes import Axes
    from matplotlib.figure import Figure

DPI = 100
PANELS_PER_HISTOGRAM_FIGURE = 12
HISTOGRAM_COLUMNS = 3
MEAN_COLOUR, BAND_ALPHA = "tab:blue", 0.2


@dataclass
class Figures:
    """The figure files of a report (paths inside the report's folder)."""

    daf: Path | None = None  # None: the sweep has no axis
    histograms: list[Path] = field(default_factory=list)
    convergence: list[tuple[Combination, Path]] = field(default_factory=list)

    @property
    def files(self) -> list[Path]:
        daf = [] if self.daf is None else [self.daf]
        return [*daf, *self.histograms, *(path for _, path in self.convergence)]


def _figure(width: float, height: float, top_in: float = 0.4) -> Figure:
    """A figure with fixed margins (``top_in`` inches above the axes): a layout solver
    would double the drawing time, and a sweep draws one figure per combination."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(width, height), dpi=DPI)
    fig.subplots_adjust(left=0.75 / width, right=1 - 0.2 / width, bottom=0.6 / height,
                        top=1 - top_in / height, hspace=0.65 / (height / 3.0), wspace=0.3)
    return fig


def _save(fig: Figure, path: Path) -> Path:
    fig.savefig(path, dpi=DPI)
    return path


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool)


def _positions(values: Sequence[Any]) -> tuple[np.ndarray, list[str] | None]:
    """x positions of axis values: the values if they are numbers, else 0, 1, ..."""
    if all(_is_number(v) for v in values):
        return np.asarray(values, dtype=float), None
    return np.arange(len(values), dtype=float), [str(v) for v in values]


def daf_against_first_axis(table: pd.DataFrame, axes: Sequence[str], path: Path) -> Path | None:
    """The DAF's mean and 5-95 % band over the seeds against the first axis, one line
    per value of the other axes (their combinations)."""
    if not axes:
        return None
    first, others = axes[0], list(axes[1:])
    xs = list(dict.fromkeys(table[first].tolist()))
    positions, ticks = _positions(xs)
    fig = _figure(7.0, 4.2)
    ax = fig.add_subplot()
    groups = table.groupby(others, sort=False, dropna=False) if others else [((), table)]
    for values, rows in groups:
        values = values if isinstance(values, tuple) else (values,)
        label = ", ".join(f"{k} = {v}" for k, v in zip(others, values, strict=True)) or None
        summary = [describe(rows[(rows[first] == x) & (rows["status"] == "ok")]["daf"]
                            .to_numpy(dtype=float)) for x in xs]
        mean = np.array([s["mean"] for s in summary])
        low, high = (np.array([s[k] for s in summary]) for k in ("p5", "p95"))
        line, = ax.plot(positions, mean, marker="o", label=label)
        ax.fill_between(positions, low, high, color=line.get_color(), alpha=BAND_ALPHA,
                        linewidth=0)
        ax.errorbar(positions, mean, yerr=[mean - low, high - mean], fmt="none",
                    ecolor=line.get_color(), capsize=3, linewidth=0.8)
    if ticks is not None:
        ax.set_xticks(positions, ticks)
    ax.set_xlabel(first)
    ax.set_ylabel("DAF")
    ax.set_title("DAF over the seeds: mean (line) and 5-95 % band", fontsize="medium")
    ax.grid(True, alpha=0.3)
    if others:
        ax.legend(fontsize="small")
    return _save(fig, path)


def _histogram_panel(ax: Axes, combination: Combination) -> None:
    from matplotlib.ticker import MaxNLocator

    daf = combination.ok["daf"].to_numpy(dtype=float)
    daf = daf[np.isfinite(daf)]
    ax.set_title(combination.label, fontsize="small")
    ax.tick_params(labelsize="small")
    ax.grid(True, alpha=0.3)
    if not len(daf):
        ax.text(0.5, 0.5, "no ok row", ha="center", va="center", transform=ax.transAxes)
        return
    bins = int(min(20, max(5, math.ceil(math.sqrt(len(daf))))))
    ax.hist(daf, bins=bins, color="0.7", edgecolor="0.3")
    s = describe(daf)
    ax.axvline(s["mean"], color=MEAN_COLOUR, label="mean")
    for key, style, colour, label in (("p5", ":", "0.2", "5 / 95 %"), ("p95", ":", "0.2", None),
                                      ("characteristic", "--", "tab:red", "mean + 1.645 sd")):
        if np.isfinite(s[key]):
            ax.axvline(s[key], color=colour, linestyle=style, label=label)
    ax.set_xlabel("DAF", fontsize="small")
    ax.xaxis.set_major_locator(MaxNLocator(4))
    ax.yaxis.set_major_locator(MaxNLocator(integer=True))


def histograms(table: pd.DataFrame, folder: Path) -> list[Path]:
    """Histograms of the DAF of each combination, up to
    ``PANELS_PER_HISTOGRAM_FIGURE`` panels a figure."""
    cases = list(combinations(table))
    paths = []
    for start in range(0, len(cases), PANELS_PER_HISTOGRAM_FIGURE):
        chunk = cases[start:start + PANELS_PER_HISTOGRAM_FIGURE]
        cols = min(HISTOGRAM_COLUMNS, len(chunk))
        rows = math.ceil(len(chunk) / cols)
        fig = _figure(3.3 * cols, 2.6 * rows + 0.5, top_in=0.75)
        grid = fig.subplots(rows, cols, squeeze=False)
        for ax, combination in zip(grid.flat, chunk, strict=False):
            _histogram_panel(ax, combination)
        for ax in grid.flat[len(chunk):]:
            ax.set_visible(False)
        handles, labels = grid.flat[0].get_legend_handles_labels()
        if handles:
            fig.legend(handles, labels, loc="upper center", ncols=len(handles),
                       fontsize="small", frameon=False)
        number = start // PANELS_PER_HISTOGRAM_FIGURE + 1
        paths.append(_save(fig, folder / f"daf_histograms_{number}.png"))
    return paths


def convergence_figure(combination: Combination, path: Path) -> Path:
    """The running mean of the DAF over the first n seeds and its 95 % interval."""
    from matplotlib.ticker import MaxNLocator

    run = convergence(combination.ok["daf"].to_numpy(dtype=float))
    fig = _figure(6.0, 3.4)
    ax = fig.add_subplot()
    ax.fill_between(run.n, run.ci_low, run.ci_high, color=MEAN_COLOUR, alpha=BAND_ALPHA,
                    linewidth=0, label="95 % interval of the mean")
    ax.plot(run.n, run.mean, color=MEAN_COLOUR, marker="o", markersize=3, label="running mean")
    if len(run.n):
        ax.axhline(run.mean[-1], color="0.3", linestyle="--", linewidth=0.8,
                   label="mean over all seeds")
    ax.set_xlabel("number of seeds n")
    ax.xaxis.set_major_locator(MaxNLocator(integer=True))
    ax.set_ylabel("DAF")
    ax.set_title(combination.label, fontsize="medium")
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize="small")
    return _save(fig, path)


def write_figures(table: pd.DataFrame, axes: Sequence[str], folder: Path) -> Figures:
    """Every figure of the report, into ``folder``; older figures there are removed."""
    folder.mkdir(parents=True, exist_ok=True)
    for old in folder.glob("*.png"):
        old.unlink()
    out = Figures(daf=daf_against_first_axis(table, axes, folder / "daf.png"),
                  histograms=histograms(table, folder))
    for number, combination in enumerate(combinations(table), start=1):
        if len(combination.ok):
            path = convergence_figure(combination, folder / f"convergence_{number}.png")
            out.convergence.append((combination, path))
    return out
