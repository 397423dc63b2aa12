"""The result files of one run (CONTRACT.md, "Results of `cbv run`").

A folder of results is written whole or not at all: every file goes into a
temporary folder beside ``out_dir`` first and is moved in only when all of them
exist, so a run that fails half-way never leaves a plausible-looking but
incomplete set of files behind.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import tempfile
from collections.abc import Iterator
from contextlib import contextmanager
from pathlib import Path

import numpy as np

from cbv_cosim.results.data import TIMESERIES_COLUMNS, Results
from cbv_cosim.scenario import scenario_to_dict
from cbv_cosim.vehicle_tire.road import write_road_csv

TIMESERIES = "timeseries.csv"
SUMMARY = "summary.json"
ROAD = "road.csv"
# Columns that count things: written as integers even when a solver stores floats.
INTEGER_COLUMNS = frozenset({"n_active", "newton_iterations", "iterations"})
# Beyond the vehicle's path, as the road generators do (docs/MODEL.md, choices).


def column_order(results: Results) -> list[str]:
    """The contract's columns first, in its order, then whatever else the solver recorded."""
    missing = [c for c in TIMESERIES_COLUMNS if c not in results.columns]
    if missing:
        raise ValueError(f"results lack the timeseries columns {', '.join(missing)}")
    extra = [c for c in results.columns if c not in TIMESERIES_COLUMNS]
    return [*TIMESERIES_COLUMNS, *extra]


def _column_text(name: str, values: np.ndarray) -> list[str]:
    # repr() is the shortest text that reads back to the same double: full
    # precision without the 0.0030000000000000001 noise of %.17g.
    if name in INTEGER_COLUMNS or values.dtype.kind in "iub":
        return [str(int(v)) for v in values.tolist()]
    return [repr(v) for v in values.astype(float).tolist()]


def write_timeseries_csv(path: Path, results: Results) -> None:
    names = column_order(results)
    lengths = {len(results.columns[n]) for n in names}
    if len(lengths) != 1:
        raise ValueError(f"timeseries columns differ in length: {sorted(lengths)}")
    texts = [_column_text(n, np.asarray(results.columns[n])) for n in names]
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(names) + "\n")
        fh.writelines(",".join(row) + "\n" for row in zip(*texts, strict=True))


def _json_safe(value):
    """Plain JSON: numpy scalars to Python, nan and inf (invalid JSON) to null."""
    if isinstance(value, dict):
        return {str(k): _json_safe(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_json_safe(v) for v in value]
    if isinstance(value, np.ndarray):
        return _json_safe(value.tolist())
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def summary(results: Results) -> dict:
    """The content of ``summary.json``: CONTRACT.md's keys first, then the extras."""
    coupling = {
        "method": results.scenario.coupling.method,
        "iterations_mean": None,  # stays null when a solver does not iterate per step
        "iterations_max": None,
        **results.coupling,
    }
    return _json_safe({
        "extrema": results.extrema(),
        "daf": results.daf,
        "coupling": coupling,
        "wall_time_s": results.wall_time_s,
        "static_midspan_deflection": results.static_midspan_deflection,
        "scenario": scenario_to_dict(results.scenario),
    })


def write_summary_json(path: Path, results: Results) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(summary(results), fh, indent=2, allow_nan=False)
        fh.write("\n")


def write_road(path: Path, results: Results) -> None:
    write_road_csv(path, *results.road_profile())


@contextmanager
def _staging(out_dir: Path) -> Iterator[Path]:
    """A temporary folder beside ``out_dir`` (same file system: moves are renames)."""
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.partial-", dir=out_dir.parent))
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _move_in(staged: Path, out_dir: Path) -> None:
    """Move every staged file into ``out_dir``; on failure take the moved ones out again."""
    names = sorted(p.name for p in staged.iterdir())
    out_dir.mkdir(parents=True, exist_ok=True)
    moved: list[Path] = []
    try:
        for name in names:
            os.replace(staged / name, out_dir / name)
            moved.append(out_dir / name)
    except BaseException:
        for path in moved:
            path.unlink(missing_ok=True)
        raise


def _remove_stale(out_dir: Path, written: set[str], owned: set[str]) -> None:
    """Files of an earlier run that this run did not write (plots after --no-plots)."""
    for name in owned - written:
        (out_dir / name).unlink(missing_ok=True)


def write_results(results: Results, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write ``timeseries.csv``, ``summary.json``, ``road.csv`` and the plots to ``out_dir``.

    Returns the paths written. On any exception nothing of this run is left in
    ``out_dir`` (an earlier run's files there stay untouched unless replaced).
    """
    from cbv_cosim.results.plots import PLOT_FILES, write_plots  # matplotlib only when results are written

    out_dir = Path(out_dir)
    with _staging(out_dir) as tmp:
        write_timeseries_csv(tmp / TIMESERIES, results)
        write_summary_json(tmp / SUMMARY, results)
        write_road(tmp / ROAD, results)
        if plots:
            write_plots(results, tmp)
        written = {p.name for p in tmp.iterdir()}
        _move_in(tmp, out_dir)
    _remove_stale(out_dir, written, {TIMESERIES, SUMMARY, ROAD, *PLOT_FILES})
    return [out_dir / name for name in sorted(written)]
