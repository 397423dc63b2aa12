"""Parameter sweeps: every combination of some scenario keys, times road seeds, on Dask
(CONTRACT.md, "Sweep file (TOML) for `cbv sweep`").

The flow: sweep file -> tasks (one validated scenario each, as a plain dict) ->
Dask workers (``api.run`` per task) -> one row per task -> ``results.parquet``.

    base = "paper_pt1.toml"        # optional, relative to this file
    seeds = 3                      # road.seed = 0, 1, 2 for every combination
    [axes]
    "vehicle.speed" = [5.0, 10.0]
    "tire.model" = ["NSST", "RNMST"]
    [set]
    "coupling.method" = "monolithic"

Every task's scenario is checked on the client before anything is submitted, so
a wrong value fails in one line naming its axis rather than as N failed rows.
At run time each task catches its own errors: a task that fails is a row with
``status = "error"`` and the message, and the other tasks go on.

dask, distributed, pandas and pyarrow are the optional extra ``sweep`` and are
imported only when a sweep runs, so ``cbv run`` works without them.
"""

from __future__ import annotations

import importlib
import importlib.util
import itertools
import logging
import math
import os
import socket
import sys
import tempfile
import time
import uuid
from collections.abc import Iterator, Mapping, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from difflib import get_close_matches
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from tqdm import tqdm

from cbv_cosim import api
from cbv_cosim.errors import describe as describe_error
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.results import TIMESERIES_COLUMNS, Results
from cbv_cosim.scenario import (
    SCHEMA,
    ScenarioError,
    _fmt,
    _read_toml,
    apply_overrides,
    did_you_mean,
    load_scenario,
    resolve_file,
    scenario_from_dict,
    scenario_to_dict,
)

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from distributed import Client

SWEEP_KEYS = ("base", "seeds", "axes", "set")
RESULTS_PARQUET = "results.parquet"
RESULTS_CSV = "results.csv"  # the same table, for tools without a parquet reader
INSTALL_HINT = "pip install 'cbv-cosim[sweep]'"
EXTRA_MODULES = ("dask", "distributed", "pandas", "pyarrow")

# Columns whose extrema every row carries: the contract's timeseries columns
# (``t`` is the time axis, its extrema are the run length). A fixed list keeps the
# table's schema the same whichever solver ran and whether the task failed.
EXTREMA_COLUMNS = tuple(c for c in TIMESERIES_COLUMNS if c != "t")
MEASURES = (
    "daf",
    *(f"{c}_{end}" for c in EXTREMA_COLUMNS for end in ("min", "max")),
    "iterations_mean",
    "wall_time_s",
)

CONNECT_TIMEOUT = "20s"  # to reach a remote scheduler
WORKER_WAIT_S = 60.0  # for the first worker to join a remote scheduler
SUMMARY_ROWS = 20  # combinations shown in the summary table
SUMMARY_FAILURES = 3  # failed tasks quoted in the summary


class SweepError(ScenarioError):
    """A sweep file the project cannot accept: one line naming the key and the file."""


class MissingExtraError(ImportError):
    """dask, distributed, pandas or pyarrow is not installed."""


# ---------------------------------------------------------------------------
# The sweep file: read and checked once, into a Sweep and then a list of Tasks.


@dataclass(frozen=True)
class Sweep:
    path: Path
    base: Path | None
    seeds: int | None  # None: every task keeps the road.seed of its scenario
    axes: dict[str, list[Any]]  # "section.key" -> values, in file order
    overrides: dict[str, Any]  # the [set] table, "section.key" -> value


@dataclass(frozen=True)
class Task:
    """One run: a validated scenario as a plain dict (picklable, read by ``api.run``)."""

    index: int
    scenario: dict[str, dict[str, Any]]
    labels: dict[str, Any]  # axis key -> value as run
    seed: int


def _check_top_level(data: Mapping[str, Any], path: Path) -> None:
    for key in data:
        if key in SWEEP_KEYS:
            continue
        sections = SCHEMA["properties"]
        if key in sections:
            example = f"{key}.{next(iter(sections[key]['properties']))}"
            hint = f'; scenario keys go in [set] (e.g. "{example}") or in the base file'
        else:
            near = get_close_matches(key, SWEEP_KEYS, n=1)
            hint = f"; did you mean {near[0]!r}?" if near else ""
        raise SweepError(
            f"{key} is not a sweep key (keys: {', '.join(SWEEP_KEYS)}){hint} (in {path})", key
        )


def _flatten(table: Any, where: str, path: Path) -> dict[str, Any]:
    """``{"vehicle.speed": v}`` from either spelling of TOML: the quoted key
    ``"vehicle.speed" = v`` or the dotted ``vehicle.speed = v`` (a nested table)."""
    if not isinstance(table, Mapping):
        raise SweepError(f"[{where}] must be a table of section.key entries, got {_fmt(table)} "
                         f"(in {path})", where)
    flat: dict[str, Any] = {}
    for key, value in table.items():
        items = (
            [(f"{key}.{sub}", v) for sub, v in value.items()]
            if isinstance(value, Mapping) and "." not in key
            else [(key, value)]
        )
        for dotted, v in items:
            if dotted in flat:
                raise SweepError(f'[{where}] "{dotted}" is given twice (in {path})', dotted)
            flat[dotted] = v
    return flat


def _check_scenario_key(key: str, where: str, path: Path) -> None:
    """``key`` names a scenario key, else one line with the nearest one."""
    section, dot, name = key.partition(".")
    sections = SCHEMA["properties"]
    if not (dot and section and name) or "." in name:
        raise SweepError(
            f'{where} "{key}" must be section.key, e.g. "vehicle.speed" (in {path})', key
        )
    if section not in sections:
        raise SweepError(
            f'{where} "{key}": [{section}] is not a scenario section (sections: '
            f"{', '.join(sections)}){did_you_mean(section, sections)} (in {path})", key,
        )
    keys = sections[section]["properties"]
    if name not in keys:
        raise SweepError(
            f'{where} "{key}" is not a scenario key ([{section}] has: {", ".join(keys)})'
            f"{did_you_mean(name, keys, f'{section}.')} (in {path})", key,
        )


def _check_axis_values(key: str, values: Any, path: Path) -> list[Any]:
    if not isinstance(values, list) or not values:
        raise SweepError(
            f'axis "{key}" = {_fmt(values)} must be a non-empty array of values, '
            f"e.g. [5.0, 10.0] (in {path})", key,
        )
    for i, value in enumerate(values):
        if value in values[:i]:  # a repeated value would run the same tasks twice
            raise SweepError(f'axis "{key}" lists {_fmt(value)} twice (in {path})', key)
    return values


def _check_seeds(value: Any, path: Path) -> int:
    if isinstance(value, bool) or not isinstance(value, int) or value < 1:
        raise SweepError(f"seeds = {_fmt(value)} must be an integer >= 1 (in {path})", "seeds")
    return value


def load_sweep(path: str | Path) -> Sweep:
    """Read and check a sweep file (its keys; the tasks are checked by :func:`plan_tasks`)."""
    path = Path(path)
    data = _read_toml(path, "sweep", SweepError)
    _check_top_level(data, path)
    folder = path.parent

    base = data.get("base")
    if base is not None and (not isinstance(base, str) or not base):
        raise SweepError(f"base = {_fmt(base)} must be the path of a scenario file (in {path})",
                         "base")
    base_path = None if base is None else folder / Path(base).expanduser()

    seeds = None if "seeds" not in data else _check_seeds(data["seeds"], path)
    axes = _flatten(data.get("axes", {}), "axes", path)
    overrides = _flatten(data.get("set", {}), "set", path)
    for key in axes:
        _check_scenario_key(key, "axis", path)
        axes[key] = _check_axis_values(key, axes[key], path)
    for key in overrides:
        _check_scenario_key(key, "[set]", path)
    both = [key for key in axes if key in overrides]
    if both:
        raise SweepError(f'"{both[0]}" is both an axis and in [set] (in {path})', both[0])
    if seeds is not None and ("road.seed" in axes or "road.seed" in overrides):
        raise SweepError(
            f'seeds sets road.seed = 0..seeds-1: give either seeds or "road.seed" (in {path})',
            "seeds",
        )
    if "road.file" in axes:
        axes["road.file"] = [resolve_file(v, folder) for v in axes["road.file"]]
    if "road.file" in overrides:
        overrides["road.file"] = resolve_file(overrides["road.file"], folder)
    return Sweep(path=path, base=base_path, seeds=seeds, axes=axes, overrides=overrides)


def _base_scenario(sweep: Sweep) -> dict[str, dict[str, Any]]:
    if sweep.base is None:
        return {}
    try:
        return scenario_to_dict(load_scenario(sweep.base))
    except ScenarioError as exc:
        raise SweepError(f"base: {exc} (in {sweep.path})", exc.key) from None


def _task_error(exc: ScenarioError, sweep: Sweep, labels: Mapping[str, Any],
                seed: int | None) -> SweepError:
    """The scenario error of one task, told by where its value came from."""
    key = exc.key
    if key in labels:
        origin = f'axis "{key}" = {_fmt(labels[key])}'
    elif key in sweep.overrides:
        origin = f'[set] "{key}"'
    else:
        parts = [f"{k} = {_fmt(v)}" for k, v in labels.items()]
        if seed is not None:
            parts.append(f"seed {seed}")
        origin = "the task " + ", ".join(parts) if parts else "every task"
    return SweepError(f"{exc} ({origin} in {sweep.path})", key)


def _check_road_file(data: Mapping[str, Any]) -> None:
    """A missing road file fails here, not in every task that reads it."""
    road = data.get("road", {})
    if road.get("type") == "file" and not Path(road["file"]).is_file():
        raise ScenarioError(f"road.file = {_fmt(road['file'])} not found", "road.file")


def _plan_task(sweep: Sweep, base: Mapping[str, Any], index: int,
               labels: dict[str, Any], seed: int | None) -> Task:
    overrides = {**sweep.overrides, **labels}
    if seed is not None:
        overrides["road.seed"] = seed
    try:
        scenario = scenario_from_dict(apply_overrides(base, overrides))
        data = scenario_to_dict(scenario)
        _check_road_file(data)
    except ScenarioError as exc:
        raise _task_error(exc, sweep, labels, seed) from None
    # The axis values as run (5 becomes 5.0 where a real is wanted): one type per column.
    as_run = {key: data[key.split(".")[0]].get(_toml_key(key)) for key in labels}
    return Task(index, data, as_run, scenario.road.seed)


def plan_tasks(sweep: Sweep) -> list[Task]:
    """Every combination of the axes (in file order, the last varying fastest), times
    the seeds; each task's scenario validated here, before anything runs."""
    base = _base_scenario(sweep)
    seeds: Sequence[int | None] = [None] if sweep.seeds is None else range(sweep.seeds)
    tasks: list[Task] = []
    for values in itertools.product(*sweep.axes.values()):
        labels = dict(zip(sweep.axes, values, strict=True))
        for seed in seeds:
            tasks.append(_plan_task(sweep, base, len(tasks), labels, seed))
    return tasks


def _toml_key(dotted: str) -> str:
    return dotted.split(".", 1)[1]


# ---------------------------------------------------------------------------
# One task, on a worker.


@dataclass(frozen=True)
class FmuSource:
    """Where the client built the FMUs, so that workers on its machine use them as they are."""

    path: str
    host: str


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
            _WORKER_FMU_DIRS[host] = ensure_fmus(None)
    return _WORKER_FMU_DIRS[host]


def _error_text(exc: BaseException) -> str:
    """The row's message: the one line cbv would print."""
    return describe_error(exc)[0]


def _row_head(task: Task) -> dict[str, Any]:
    return {"task": task.index, **task.labels, "seed": task.seed}


def failed_row(task: Task, exc: BaseException) -> dict[str, Any]:
    return {**_row_head(task), "status": "error", "error": _error_text(exc),
            **dict.fromkeys(MEASURES, math.nan)}


def result_row(task: Task, results: Results) -> dict[str, Any]:
    extrema = results.extrema()
    row: dict[str, Any] = {**_row_head(task), "status": "ok", "error": None,
                           "daf": results.daf}
    for column in EXTREMA_COLUMNS:
        row[f"{column}_min"] = extrema[column]["min"]
        row[f"{column}_max"] = extrema[column]["max"]
    iterations = results.coupling.get("iterations_mean")
    row["iterations_mean"] = math.nan if iterations is None else float(iterations)
    row["wall_time_s"] = float(results.wall_time_s)
    return row


def run_task(task: Task, fmus: FmuSource | None = None) -> dict[str, Any]:
    """Run one task and return its row; never raises for a failed run."""
    try:
        _, uses_fmus = api.SOLVERS[task.scenario["coupling"]["method"]]
        fmu_dir = worker_fmu_dir(fmus) if uses_fmus and fmus is not None else None
        results = api.run(task.scenario, fmu_dir=fmu_dir)
    except Exception as exc:  # one failed task is one row, not the end of the sweep
        return failed_row(task, exc)
    return result_row(task, results)


# ---------------------------------------------------------------------------
# Running the tasks on Dask.


def require_extra() -> None:
    """Import the sweep extra now, so that a missing package fails before anything runs."""
    for name in EXTRA_MODULES:
        try:
            importlib.import_module(name)
        except ImportError as exc:
            raise MissingExtraError(
                f"cbv sweep needs dask[distributed], pandas and pyarrow ({exc}): {INSTALL_HINT}"
            ) from None


def prepare_fmus(tasks: Sequence[Task]) -> FmuSource | None:
    """Check that every task's solver is installed and, for co-simulation, build the
    FMUs once here, so that workers do not race to build them."""
    uses_fmus = False
    for method in sorted({t.scenario["coupling"]["method"] for t in tasks}):
        uses_fmus |= api.solver_for(method)[1]
    if not uses_fmus:
        return None
    return FmuSource(str(ensure_fmus(None)), _host())


def default_workers() -> int:
    try:
        return len(os.sched_getaffinity(0))  # the cores this process may use
    except AttributeError:  # pragma: no cover - not on Linux
        return os.cpu_count() or 1


def _connect(address: str) -> Client:
    from distributed import Client

    try:
        client = Client(address, timeout=CONNECT_TIMEOUT)
    except ValueError as exc:  # not an address at all: a wrong command line
        raise SweepError(f"--scheduler {address!r}: {exc}", "scheduler") from None
    except OSError as exc:  # TimeoutError included
        raise OSError(f"cannot connect to the Dask scheduler at {address}: {exc}") from None
    try:
        if not client.scheduler_info()["workers"]:
            print(f"cbv: waiting for a Dask worker at {address} "
                  f"(start one with: dask worker {address})", file=sys.stderr)
        client.wait_for_workers(1, timeout=WORKER_WAIT_S)
    except TimeoutError:
        client.close()
        raise TimeoutError(
            f"no Dask worker joined the scheduler at {address} within {WORKER_WAIT_S:g} s; "
            f"start one with: dask worker {address}"
        ) from None
    return client


@contextmanager
def dask_client(scheduler: str | None = None, workers: int | None = None,
                processes: bool = True) -> Iterator[Client]:
    """A client of ``scheduler``, or of a local cluster of ``workers`` single-threaded
    worker processes (one task per core: the solvers are single-threaded numpy)."""
    from distributed import Client, LocalCluster

    if scheduler:
        client = _connect(scheduler)
        with client:
            yield client
        return
    n_workers = default_workers() if workers is None else workers
    with (
        LocalCluster(
            n_workers=n_workers, threads_per_worker=1, processes=processes,
            # Task errors come back as rows; what else the workers log (heartbeats
            # racing the shutdown, say) would break cbv's one-line stderr.
            silence_logs=logging.CRITICAL,
            # No dashboard, and the scheduler's HTTP routes on a free port: on the
            # default 8787 a second sweep on the machine would warn on stderr.
            scheduler_kwargs={"dashboard": False, "dashboard_address": ":0"},
        ) as cluster,
        Client(cluster) as client,
    ):
        yield client


@dataclass
class SweepOutcome:
    table: pd.DataFrame  # one row per task, in task order
    axes: list[str]
    n_workers: int
    elapsed_s: float

    @property
    def failed(self) -> pd.DataFrame:
        return self.table[self.table["status"] != "ok"]


def _progress_bar(total: int, enabled: bool) -> tqdm:
    stream = sys.stderr
    try:
        terminal = stream.isatty()
    except (AttributeError, ValueError):
        terminal = False
    return tqdm(total=total, unit="task", file=stream, disable=not (enabled and terminal),
                dynamic_ncols=True, leave=False)


def _gather_rows(client: Client, tasks: Sequence[Task], fmus: FmuSource | None,
                 progress: bool) -> list[dict[str, Any]]:
    from distributed import as_completed

    token = uuid.uuid4().hex[:8]
    futures = client.map(run_task, tasks, fmus=fmus, pure=False,
                         key=[f"cbv-task-{token}-{t.index}" for t in tasks])
    task_of = {f.key: t for f, t in zip(futures, tasks, strict=True)}
    rows: list[dict[str, Any]] = []
    errors = 0
    with _progress_bar(len(tasks), progress) as bar:
        for future in as_completed(futures):
            task = task_of[future.key]
            if future.status == "finished":
                row = future.result()
            else:  # the worker died or the task could not be unpickled there
                exc = future.exception() if future.status == "error" else None
                row = failed_row(task, exc or RuntimeError(f"task {future.status}"))
            future.release()  # keep the scheduler's memory flat over long sweeps
            errors += row["status"] != "ok"
            rows.append(row)
            bar.set_postfix_str(f"{errors} failed" if errors else "", refresh=False)
            bar.update(1)
    return rows


def run_tasks(tasks: Sequence[Task], *, fmus: FmuSource | None | Literal["prepare"] = "prepare",
              scheduler: str | None = None, workers: int | None = None,
              progress: bool = False, processes: bool = True) -> SweepOutcome:
    """Run the tasks on Dask and return the table of their rows.

    ``fmus`` is what :func:`prepare_fmus` returned for these tasks; by default it is
    called here.
    """
    require_extra()
    import pandas as pd

    if fmus == "prepare":
        fmus = prepare_fmus(tasks)
    axes = list(tasks[0].labels) if tasks else []
    start = time.perf_counter()
    with dask_client(scheduler, workers, processes) as client:
        n_workers = len(client.scheduler_info()["workers"])
        rows = _gather_rows(client, tasks, fmus, progress)
    rows.sort(key=lambda r: r["task"])
    columns = ["task", *axes, "seed", "status", "error", *MEASURES]
    table = pd.DataFrame(rows, columns=columns)
    # A string column even when no task failed (all None would be a column of nulls).
    table["error"] = table["error"].astype("string")
    return SweepOutcome(table, axes, n_workers, time.perf_counter() - start)


def run_sweep(path: str | Path, *, scheduler: str | None = None, workers: int | None = None,
              progress: bool = False) -> SweepOutcome:
    """Read a sweep file, check every task, run them all: the Python front door."""
    return run_tasks(plan_tasks(load_sweep(path)), scheduler=scheduler, workers=workers,
                     progress=progress)


# ---------------------------------------------------------------------------
# The table on disk, and the summary on the terminal.


def save_table(table: pd.DataFrame, out_dir: str | Path) -> list[Path]:
    """Write ``results.parquet`` and ``results.csv``; each appears whole or not at all
    (written beside its final name, then renamed over it)."""
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    writers = {
        RESULTS_PARQUET: lambda p: table.to_parquet(p, index=False, engine="pyarrow"),
        RESULTS_CSV: lambda p: table.to_csv(p, index=False),
    }
    staged: list[tuple[Path, Path]] = []
    try:
        for name, write in writers.items():
            fd, tmp = tempfile.mkstemp(prefix=f".{name}.", suffix=".partial", dir=out_dir)
            os.close(fd)
            staged.append((Path(tmp), out_dir / name))
            write(tmp)
        for tmp, final in staged:
            os.replace(tmp, final)
    finally:
        for tmp, _ in staged:
            tmp.unlink(missing_ok=True)
    return [final for _, final in staged]


def _plain(value: Any) -> Any:
    """A numpy scalar from a table cell as the Python value it holds."""
    return value.item() if hasattr(value, "item") else value


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _text_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    cells = [list(header), *([_cell(v) for v in row] for row in rows)]
    widths = [max(len(r[j]) for r in cells) for j in range(len(header))]
    return ["  " + "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)).rstrip()
            for r in cells]


def summary_lines(outcome: SweepOutcome, written: Sequence[Path] = ()) -> list[str]:
    """Tasks, time, then the DAF per combination of the axes (over the seeds)."""
    table, axes = outcome.table, outcome.axes
    n, failed = len(table), len(outcome.failed)
    lines = [f"{n} tasks on {outcome.n_workers} workers in {outcome.elapsed_s:.3g} s: "
             f"{n - failed} ok, {failed} failed"]
    groups = table.groupby(axes, sort=False, dropna=False) if axes else [((), table)]
    rows = []
    for values, group in groups:
        values = values if isinstance(values, tuple) else (values,)
        ok = group[group["status"] == "ok"]["daf"]
        stats = [ok.mean(), ok.min(), ok.max()] if len(ok) else ["-"] * 3
        # Axis values in full (they name the case); the DAF to four digits.
        rows.append([*(str(_plain(v)) for v in values), f"{len(ok)}/{len(group)}", *stats])
    lines += _text_table([*axes, "ok", "daf mean", "daf min", "daf max"], rows[:SUMMARY_ROWS])
    if len(rows) > SUMMARY_ROWS:
        lines.append(f"  ... {len(rows) - SUMMARY_ROWS} more combinations")
    for _, row in outcome.failed.head(SUMMARY_FAILURES).iterrows():
        labels = ", ".join([*(f"{a} = {_fmt(_plain(row[a]))}" for a in axes),
                            f"seed {row['seed']}"])
        lines.append(f"failed: task {row['task']} ({labels}): {row['error']}")
    if failed > SUMMARY_FAILURES:
        lines.append(f"failed: ... {failed - SUMMARY_FAILURES} more (the error column)")
    if written:
        folder = written[0].parent
        lines.append(f"results in {folder}: {', '.join(p.name for p in written)}")
    return lines
