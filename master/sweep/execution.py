"""Running the tasks on Dask, each row to the results store as it arrives.

The client keeps a bounded number of tasks submitted (enough for every worker
thread, the scheduler queues the rest) and writes each batch of finished tasks
as one part file before it asks for more, so its memory does not grow with the
sweep and a killed client loses nothing it received. What happens when a worker
dies is Dask's: the scheduler gives the task to another worker, up to
``ALLOWED_FAILURES`` deaths per task (``distributed.scheduler.allowed-failures``;
a local cluster's nannies also restart the dead worker), after which the task is
an error row; ``TASK_RETRIES`` reruns a task that raised on its worker.

dask, distributed, pandas and pyarrow are the optional extra ``sweep`` and are
imported only when a sweep runs, so ``cbv run`` works without them.
"""

from __future__ import annotations

import importlib
import itertools
import logging
import math
import os
import sys
import time
from collections.abc import Callable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any, Literal

from tqdm import tqdm

from cbv_cosim import api, errors
from cbv_cosim.errors import RunError
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.scenario import scenario_from_dict
from cbv_cosim.sweep.plan import Sweep, SweepError, Task, sweep_info
from cbv_cosim.sweep.store import ResultStore
from cbv_cosim.sweep.worker import FmuSource, _host, failed_outcome, run_task

if TYPE_CHECKING:  # pragma: no cover
    import pandas as pd
    from distributed import Client, Future

INSTALL_HINT = "pip install 'cbv-cosim[sweep]'"
EXTRA_MODULES = ("dask", "distributed", "pandas", "pyarrow")
CONNECT_TIMEOUT = "20s"  # to reach a remote scheduler
WORKER_WAIT_S = 60.0  # for the first worker to join a remote scheduler
TASK_RETRIES = 2  # reruns of a task that raised on its worker (a failed run is a row, not this)
ALLOWED_FAILURES = 3  # workers that may die running one task (a local cluster's scheduler)
IN_FLIGHT_PER_THREAD = 2  # tasks submitted per worker thread: one running, one ready
MIN_IN_FLIGHT = 4
CAPACITY_REFRESH_S = 5.0  # how often the client asks how many worker threads there are


class MissingExtraError(RunError):
    """dask, distributed, pandas or pyarrow is not installed."""


class Interrupted(errors.Interrupted):
    """SIGINT or SIGTERM stopped the sweep; every row received is on disk, and the
    message says how many and what to do next."""

    def __init__(self, message: str):
        super().__init__()
        self.args = (message,)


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
    # One Bridge FMU per number of vehicles among the tasks (MODEL.md section 12).
    contacts = tuple(sorted({scenario_from_dict(t.scenario).contact_points for t in tasks}))
    fmu_dir = None
    for k in contacts:
        fmu_dir = ensure_fmus(None, contacts=k)
    return FmuSource(str(fmu_dir), _host(), contacts)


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
    worker processes (one task per core: the solvers are single-threaded numpy).

    Dask's log lines stay off the terminal (cbv's stderr is one line per error):
    task errors come back as rows, and what else it logs (a worker that died and is
    replaced, heartbeats racing the shutdown) is Dask doing its job."""
    import dask
    from distributed import Client, LocalCluster
    from distributed.utils import silence_logging_cmgr

    with silence_logging_cmgr(logging.CRITICAL):
        if scheduler:
            with _connect(scheduler) as client:
                yield client
            return
        n_workers = default_workers() if workers is None else workers
        with (
            dask.config.set({"distributed.scheduler.allowed-failures": ALLOWED_FAILURES}),
            LocalCluster(
                n_workers=n_workers, threads_per_worker=1, processes=processes,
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
    n_workers: int  # 0: every task had a row already, no cluster was started
    elapsed_s: float  # the whole call: cluster, tasks, compaction
    computed: int  # tasks run by this call
    run_id: str
    compute_s: float = 0.0  # from the first task submitted to the last row written
    written: list[Path] = field(default_factory=list)

    @property
    def failed(self) -> pd.DataFrame:
        return self.table[self.table["status"] != "ok"]

    @property
    def reused(self) -> int:
        """Tasks whose ok row came from an earlier run."""
        return len(self.table) - self.computed


def _progress_bar(total: int, done: int, enabled: bool) -> tqdm:
    """Tasks done of the sweep's, with the rate and the time left (of this run's)."""
    stream = sys.stderr
    try:
        terminal = stream.isatty()
    except (AttributeError, ValueError):
        terminal = False
    return tqdm(total=total, initial=done, unit="task", file=stream, dynamic_ncols=True,
                disable=not (enabled and terminal), leave=False, smoothing=0.1)


class _Capacity:
    """How many tasks to keep submitted: enough to keep every worker thread busy,
    few enough that neither the client nor the scheduler holds the whole sweep
    (workers that join later are counted at the next refresh)."""

    def __init__(self, client: Client):
        self.client = client
        self.asked_at = -math.inf
        self.size = MIN_IN_FLIGHT

    def __call__(self) -> int:
        if time.monotonic() - self.asked_at > CAPACITY_REFRESH_S:
            threads = sum(self.client.nthreads().values())
            self.size = max(MIN_IN_FLIGHT, IN_FLIGHT_PER_THREAD * threads)
            self.asked_at = time.monotonic()
        return self.size


def _outcome(future: Future) -> dict[str, Any]:
    if future.status == "finished":
        return future.result()
    if future.status == "error":  # raised on every try, or its workers died: KilledWorker
        return failed_outcome(future.exception())
    return failed_outcome(RunError(
        f"Dask reports the task {future.status} (its scheduler or workers went away); "
        "running the sweep again computes it"))


Observer = Callable[[int], None]  # called with the number of rows written so far


def stream_rows(client: Client, tasks: Sequence[Task], fmus: FmuSource | None,
                store: ResultStore, bar: tqdm, observer: Observer | None = None) -> None:
    """Run ``tasks`` on ``client``; every batch of finished tasks becomes a part file."""
    from distributed import as_completed

    queue = iter(tasks)
    task_of: dict[str, Task] = {}
    finished = as_completed()
    capacity = _Capacity(client)

    def submit(n: int) -> None:
        for task in itertools.islice(queue, max(n, 0)):
            future = client.submit(run_task, task, fmus, key=f"cbv-{store.run_id}-{task.index}",
                                   pure=False, retries=TASK_RETRIES)
            task_of[future.key] = task
            finished.add(future)

    errors = written = 0
    submit(capacity())
    for batch in finished.batches():
        rows = [(task_of.pop(future.key), _outcome(future)) for future in batch]
        store.append(rows)
        for future in batch:
            future.release()  # the scheduler forgets it: its memory stays flat too
        errors += sum(outcome["status"] != "ok" for _, outcome in rows)
        bar.set_postfix_str(f"{errors} failed" if errors else "", refresh=False)
        bar.update(len(rows))
        written += len(rows)
        if observer is not None:
            observer(written)
        submit(capacity() - len(task_of))


def run_tasks(tasks: Sequence[Task], out_dir: str | Path, *, sweep: Sweep | None = None,
              fmus: FmuSource | None | Literal["prepare"] = "prepare",
              scheduler: str | None = None, workers: int | None = None,
              progress: bool = False, processes: bool = True,
              fresh: bool = False, observer: Observer | None = None) -> SweepOutcome:
    """Run the tasks that have no ``ok`` row in ``out_dir`` yet (all with ``fresh``),
    each row to disk as it comes, then write ``results.parquet`` and ``results.csv``
    with one row per task.

    ``fmus`` is what :func:`prepare_fmus` returned for these tasks; by default it is
    called here, for the tasks left to run. A client of ``scheduler`` or a local
    cluster of ``workers`` processes is started only if a task is left to run.
    ``observer`` is called with the number of rows written, after each part file.
    """
    require_extra()
    start = time.perf_counter()
    store = ResultStore(out_dir)
    axes = list(tasks[0].labels) if tasks else []
    n_workers, compute_s = 0, 0.0
    with store.locked():
        if fresh:
            store.forget()
        done = store.done()
        todo = [t for t in tasks if t.task_id not in done]
        if todo:
            if fmus == "prepare":
                fmus = prepare_fmus(todo)
            try:
                with (dask_client(scheduler, workers, processes) as client,
                      _progress_bar(len(tasks), len(tasks) - len(todo), progress) as bar):
                    n_workers = len(client.nthreads())
                    begin = time.perf_counter()
                    stream_rows(client, todo, fmus, store, bar, observer)
                    compute_s = time.perf_counter() - begin
            except KeyboardInterrupt:
                have = len(store.done() & {t.task_id for t in tasks})
                raise Interrupted(
                    f"interrupted: {have} of {len(tasks)} tasks have their row in "
                    f"{store.parts}; the same command again computes the rest") from None
        table, written = store.compact(tasks, sweep_info(tasks, sweep))
    return SweepOutcome(table, axes, n_workers, time.perf_counter() - start, len(todo),
                        store.run_id, compute_s, written)
