"""The result files of one run (CONTRACT.md, "Results of `cbv run`").

A folder of results is written whole or not at all: every file goes into a
staging folder beside ``out_dir`` first, and that folder becomes ``out_dir`` by
directory renames only when all files exist (:func:`_switch`). A run that fails
or is killed half-way never leaves a plausible-looking but incomplete set of
files, nor a mix of two runs; files in ``out_dir`` that no run writes are carried
over into the new folder.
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

from cbv_cosim.errors import InputError
from cbv_cosim.interrupts import check_interrupted, deferred_signals
from cbv_cosim.results.data import (
    AXLE_NAMES,
    BRIDGE_COLUMNS,
    TIMESERIES_COLUMNS,
    Results,
    static_axle_loads,
    vehicle_column,
    vehicle_columns,
    vehicle_weight,
)
from cbv_cosim.results.spans import span_summary
from cbv_cosim.scenario import scenario_to_dict
from cbv_cosim.vehicle_tire.road import write_road_csv

TIMESERIES = "timeseries.csv"
SUMMARY = "summary.json"
ROAD = "road.csv"
# Columns that count things: written as integers even when a solver stores floats.
CSV_CHUNK_ROWS = 20000
INTEGER_COLUMNS = frozenset({"n_active", "n_active1", "n_active2", "newton_iterations",
                             "iterations"})
# Beyond the vehicle's path, as the road generators do (docs/MODEL.md, choices).


def contract_columns(results: Results) -> list[str]:
    """The columns every result of this run has, in the contract's order: one quarter
    car, :data:`TIMESERIES_COLUMNS`; otherwise (several vehicles, or a half car) ``t``,
    the bridge's columns, then each vehicle's columns with its prefix: a quarter car's
    :data:`VEHICLE_COLUMNS` (``v1.x``, ..., ``v1.w_contact``), a half car's
    :data:`HALF_CAR_COLUMNS` (``v2.u_b``, ..., ``v2.w_contact2``)."""
    if results.one_quarter_car:
        return list(TIMESERIES_COLUMNS)
    return ["t", *BRIDGE_COLUMNS, *(vehicle_column(p, c) for p, spec in
                                    zip(results.vehicle_prefixes, results.scenario.fleet,
                                        strict=True) for c in vehicle_columns(spec))]


def column_order(results: Results) -> list[str]:
    """The contract's columns first, in its order, then whatever else the solver recorded."""
    expected = contract_columns(results)
    missing = [c for c in expected if c not in results.columns]
    if missing:
        raise ValueError(f"results lack the timeseries columns {', '.join(missing)}")
    known = set(expected)
    extra = [c for c in results.columns if c not in known]
    return [*expected, *extra]


def is_integer_column(name: str) -> bool:
    """A count (``n_active``, ``v3.n_active``, ``v1.n_active2``, ``iterations``, ...)."""
    return name in INTEGER_COLUMNS or name.rpartition(".")[2] in INTEGER_COLUMNS


def _column_text(name: str, values: np.ndarray) -> list[str]:
    # repr() is the shortest text that reads back to the same double: full
    # precision without the 0.0030000000000000001 noise of %.17g.
    if is_integer_column(name) or values.dtype.kind in "iub":
        return [str(int(v)) for v in values.tolist()]
    return [repr(v) for v in values.astype(float).tolist()]


def write_timeseries_csv(path: Path, results: Results) -> None:
    names = column_order(results)
    lengths = {len(results.columns[n]) for n in names}
    if len(lengths) != 1:
        raise ValueError(f"timeseries columns differ in length: {sorted(lengths)}")
    columns = [np.asarray(results.columns[n]) for n in names]
    with open(path, "w", encoding="utf-8", newline="\n") as fh:
        fh.write(",".join(names) + "\n")
        # In chunks of rows: the text of a long run would need many times its memory.
        for start in range(0, lengths.pop(), CSV_CHUNK_ROWS):
            texts = [_column_text(n, c[start:start + CSV_CHUNK_ROWS])
                     for n, c in zip(names, columns, strict=True)]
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
    head = {
        "extrema": results.extrema(),
        "daf": results.daf,
        "coupling": coupling,
        "wall_time_s": results.wall_time_s,
    }
    # A deck of several spans: each span's extremes and DAF, and the reactions.
    deck = span_summary(results) or {}
    if results.one_quarter_car:
        reference = ({"static_midspan_deflection": results.static_midspan_deflection}
                     if results.scenario.bridge.is_exact_sine
                     else {"static_reference": results.static_reference})
        return _json_safe({
            **head,
            **reference,
            **deck,
            "scenario": scenario_to_dict(results.scenario),
        })
    return _json_safe({
        **head,
        "static_reference": results.static_reference,
        "vehicles": vehicle_summaries(results),
        **deck,
        "scenario": scenario_to_dict(results.scenario),
    })


def _extrema(column) -> dict[str, float]:
    col = np.asarray(column)
    return {"min": float(np.min(col)), "max": float(np.max(col))}


def vehicle_summaries(results: Results) -> list[dict]:
    """``summary.json``'s ``vehicles`` of a run with prefixed columns (several vehicles,
    or a half car): one entry each, in the fleet's order, its extrema under the
    unprefixed column names; a half car's also with ``axles`` (front, rear) and the
    extrema of its bounce acceleration and pitch."""
    entries = []
    spans = results.span_times()
    contacts = results.contacts
    contact_spans = results.contact_span_times()
    for j, (prefix, spec, span) in enumerate(zip(results.vehicle_prefixes, results.scenario.fleet,
                                                 spans, strict=True), start=1):
        v, tire = spec.vehicle, spec.tire
        own = f"{prefix}."
        extrema = {name[len(own):]: _extrema(col)
                   for name, col in results.columns.items() if name.startswith(own)}
        mine = [(c, cs) for c, cs in zip(contacts, contact_spans, strict=True) if c.j == j]
        forces = [np.asarray(results[c.column("Fz")]) for c, _ in mine]
        airborne = np.zeros(forces[0].shape, dtype=bool)
        for fz in forces:
            airborne |= fz == 0.0
        entry = {
            "name": prefix,
            "kind": spec.kind,
            "direction": v.direction,
            "speed": v.speed,
            "x_start": v.x_start,
            "tire_model": tire.model,
            "n_springs": tire.n_springs,
            "weight": vehicle_weight(spec),
            "on_span": None if span is None else list(span),
            "max_Fz": max(float(np.max(fz)) for fz in forces),
            "airborne_samples": int(np.count_nonzero(airborne)),
        }
        if spec.half_car is not None:
            h = spec.half_car
            entry.update({
                "wheelbase": h.wheelbase,
                "static_axle_loads": list(static_axle_loads(spec)),
                "axles": [{
                    "axle": AXLE_NAMES[c.axle - 1],
                    "x_start": c.x_start,
                    "tire_model": c.tire.model,
                    "n_springs": c.tire.n_springs,
                    "static_load": c.static_load,
                    "on_span": None if cs is None else list(cs),
                    "max_Fz": float(np.max(fz)),
                    "airborne_samples": int(np.count_nonzero(fz == 0.0)),
                } for (c, cs), fz in zip(mine, forces, strict=True)],
                **{name: _extrema(results.column(prefix, name))
                   for name in ("a_b", "theta", "theta_acc")},
            })
        entry["extrema"] = extrema
        entries.append(entry)
    return entries


def write_summary_json(path: Path, results: Results) -> None:
    with open(path, "w", encoding="utf-8") as fh:
        json.dump(summary(results), fh, indent=2, allow_nan=False)
        fh.write("\n")


def write_road(path: Path, results: Results) -> None:
    write_road_csv(path, *results.road_profile())


STAGING = ".{name}.partial-"  # beside the target: the new folder while it is written
RETIRED = ".{name}.old-"  # beside the target: the earlier folder while it is replaced


def _clean_stale(out_dir: Path) -> None:
    """Staging and retired folders a killed run left beside ``out_dir``."""
    if not out_dir.parent.is_dir():
        return
    for pattern in (STAGING, RETIRED):
        for stale in out_dir.parent.glob(pattern.format(name=out_dir.name) + "*"):
            shutil.rmtree(stale, ignore_errors=True)


@contextmanager
def _staging(out_dir: Path) -> Iterator[Path]:
    """A temporary folder beside ``out_dir`` (same file system: moves are renames)."""
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    tmp = Path(tempfile.mkdtemp(prefix=STAGING.format(name=out_dir.name), dir=out_dir.parent))
    try:
        yield tmp
    finally:
        shutil.rmtree(tmp, ignore_errors=True)


def _keep_foreign(out_dir: Path, staged: Path, owned: set[str]) -> None:
    """Files in ``out_dir`` that no run writes (a user's notes) go into the new folder
    too, as hard links where the file system allows, so the switch loses nothing."""
    if not out_dir.is_dir():
        return
    for path in out_dir.iterdir():
        if path.name in owned or (staged / path.name).exists():
            continue
        target = staged / path.name
        if path.is_dir() and not path.is_symlink():
            shutil.copytree(path, target, symlinks=True)
            continue
        try:
            os.link(path, target, follow_symlinks=False)
        except OSError:
            shutil.copy2(path, target, follow_symlinks=False)


def _switch(staged: Path, out_dir: Path) -> None:
    """Make ``staged`` the folder ``out_dir`` with directory renames only: a reader
    (or a kill at any instant) finds the complete earlier folder, the complete new
    one or, between the two renames, none; never a mix. What a kill leaves beside it
    (``.<name>.partial-*``, ``.<name>.old-*``) the next run into it removes."""
    if not out_dir.exists():
        os.rename(staged, out_dir)
        return
    retired = Path(tempfile.mkdtemp(prefix=RETIRED.format(name=out_dir.name),
                                    dir=out_dir.parent))
    os.rename(out_dir, retired / "run")
    try:
        os.rename(staged, out_dir)
    except BaseException:
        os.rename(retired / "run", out_dir)  # put the earlier run back
        raise
    finally:
        shutil.rmtree(retired, ignore_errors=True)


def write_results(results: Results, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write ``timeseries.csv``, ``summary.json``, ``road.csv`` and the plots to ``out_dir``.

    Returns the paths written. On any exception nothing of this run is left in
    ``out_dir`` (an earlier run's files there stay untouched unless replaced).
    """
    out_dir = Path(out_dir)
    check_writable(out_dir)
    _clean_stale(out_dir)
    # Signals wait while the files are written (matplotlib's import among them) and
    # are taken just before the switch: an interrupted run leaves no folder.
    with deferred_signals(), _staging(out_dir) as tmp:
        from cbv_cosim.results.plots import ALL_PLOT_FILES, write_plots  # matplotlib: only here

        write_timeseries_csv(tmp / TIMESERIES, results)
        write_summary_json(tmp / SUMMARY, results)
        write_road(tmp / ROAD, results)
        if plots:
            write_plots(results, tmp)
        written = {p.name for p in tmp.iterdir()}
        _keep_foreign(out_dir, tmp, {TIMESERIES, SUMMARY, ROAD, *ALL_PLOT_FILES})
        _sync(tmp)
        check_interrupted(results.scenario.stop_time)
        _switch(tmp, out_dir)
    return [out_dir / name for name in sorted(written)]


def _sync(folder: Path) -> None:
    """The staged files on disk before the switch makes them the results."""
    for path in folder.iterdir():
        if path.is_file():
            with open(path, "rb") as fh:
                os.fsync(fh.fileno())


def check_writable(out_dir: Path) -> None:
    """Fail now, naming ``out_dir``, if results cannot be written there: before a run
    rather than after it."""
    out_dir = Path(out_dir)
    if out_dir.exists() and not out_dir.is_dir():
        raise InputError(f"--out {out_dir}: exists and is not a folder")
    parent = out_dir.parent
    while not parent.exists() and parent != parent.parent:
        parent = parent.parent
    if not parent.is_dir() or not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"--out {out_dir}: cannot write in {parent}")
    try:
        probe = Path(tempfile.mkdtemp(prefix=STAGING.format(name=out_dir.name), dir=parent))
    except OSError as exc:
        raise InputError(f"--out {out_dir}: cannot write there ({exc.strerror or exc})") from None
    probe.rmdir()
