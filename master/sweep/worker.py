"""One task, on a Dask worker: its scenario run by ``api.run``, its outcome a row.

A task never raises for a failed run: the error is its row (``status = "error"``
and the one line ``cbv`` would print), and the other tasks go on. What a worker
cannot catch (the process killed, the machine gone) is Dask's to retry.
"""

from __future__ import annotations

import math
import socket
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from cbv_cosim import api
from cbv_cosim.errors import describe as describe_error
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.results import TIMESERIES_COLUMNS, Results
from cbv_cosim.sweep.plan import Task

# Columns whose extrema every row carries: the contract's timeseries columns
# (``t`` is the time axis, its extrema are the run length; with several vehicles a
# vehicle column is the envelope over the vehicles). A fixed list keeps the table's
# schema the same whichever solver ran and whether the task failed.
EXTREMA_COLUMNS = tuple(c for c in TIMESERIES_COLUMNS if c != "t")
MEASURES = (
    "daf",
    *(f"{c}_{end}" for c in EXTREMA_COLUMNS for end in ("min", "max")),
    "iterations_mean",
    "wall_time_s",
)


@dataclass(frozen=True)
class FmuSource:
    """Where the client built the FMUs, so that workers on its machine use them as they are."""

    path: str
    host: str
    contacts: tuple[int, ...] = (1,)  # the Bridge FMUs the tasks need, by contact points


_WORKER_FMU_DIRS: dict[str, Path] = {}  # per worker process: the host's checked FMU folder


def _host() -> str:
    return socket.gethostname()


def worker_fmu_dir(source: FmuSource) -> Path:
    """The FMU folder a worker uses: the client's on the client's machine; elsewhere the
    worker's own cache, brought up to date by one worker process of that host at a time."""
    host = _host()
    if host == source.host:
        return Path(source.path)
    if host not in _WORKER_FMU_DIRS:
        from distributed import Lock

        # The worker processes of one machine share its cache folder: without the
        # lock they would all find it missing and build into it at once.
        with Lock(f"cbv-cosim-fmus-{host}"):
            for k in source.contacts:
                _WORKER_FMU_DIRS[host] = ensure_fmus(None, contacts=k)
    return _WORKER_FMU_DIRS[host]


def failed_outcome(exc: BaseException) -> dict[str, Any]:
    """The row's measures of a task that failed: its message (the one line cbv would
    print) and no numbers."""
    return {"status": "error", "error": describe_error(exc)[0],
            **dict.fromkeys(MEASURES, math.nan)}


def _envelope(extrema: dict[str, dict[str, float]], column: str) -> tuple[float, float]:
    """The extrema of ``column``; a vehicle column of a run with several vehicles is the
    envelope over them (``v1.u_v``, ``v2.u_v``, ...), so every row has one schema."""
    if column in extrema:
        return extrema[column]["min"], extrema[column]["max"]
    found = [e for name, e in extrema.items() if name.partition(".")[2] == column]
    return min(e["min"] for e in found), max(e["max"] for e in found)


def result_outcome(results: Results) -> dict[str, Any]:
    extrema = results.extrema()
    row: dict[str, Any] = {"status": "ok", "error": None, "daf": float(results.daf)}
    for column in EXTREMA_COLUMNS:
        lo, hi = _envelope(extrema, column)
        row[f"{column}_min"] = float(lo)
        row[f"{column}_max"] = float(hi)
    iterations = results.coupling.get("iterations_mean")
    row["iterations_mean"] = math.nan if iterations is None else float(iterations)
    row["wall_time_s"] = float(results.wall_time_s)
    return row


def run_task(task: Task, fmus: FmuSource | None = None) -> dict[str, Any]:
    """Run one task and return its outcome (status, error, measures); never raises for a
    failed run."""
    try:
        _, uses_fmus = api.SOLVERS[task.scenario["coupling"]["method"]]
        fmu_dir = worker_fmu_dir(fmus) if uses_fmus and fmus is not None else None
        results = api.run(task.scenario, fmu_dir=fmu_dir)
    except Exception as exc:  # one failed task is one row, not the end of the sweep
        return failed_outcome(exc)
    return result_outcome(results)
