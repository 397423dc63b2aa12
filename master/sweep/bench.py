"""The sweep's performance figures (README, "Parameter sweeps"):

    python -m cbv_cosim.sweep.bench [--tasks 20] [--memory-tasks 2000]

0. The machine: a pure-Python loop in 1 process, then in 2 processes at once (no
   Dask, no numpy): the speed-up the hardware itself gives two processes, the
   ceiling of any two-worker figure below (shared cores, hyper-threads or a CPU
   quota show here).
1. Throughput: ``--tasks`` PT1 crossings (the default scenario: class A road at
   5 m/s, RNMST with 250 springs) with the monolithic solver, one road seed each,
   run through ``run_tasks`` (rows to disk, compaction: the whole path) on a local
   cluster of 1 and then of 2 worker processes, the same tasks. Printed: the time
   of each from the first task submitted to the last row written, the speed-up,
   the parallel efficiency (speed-up / 2) and the time 1000 crossings would take on
   2 workers at that rate.
2. Client memory: ``--memory-tasks`` tiny tasks (0.02 s of NSST) on 2 workers; the
   client's resident memory (which, for a local cluster, holds the scheduler too)
   after 10 %, 50 % and 100 % of the rows. Flat: the rows go to disk, not to a list.
"""

from __future__ import annotations

import argparse
import tempfile
import time
from collections.abc import Sequence
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import psutil

from cbv_cosim.sweep.execution import run_tasks
from cbv_cosim.sweep.plan import Sweep, Task, plan_tasks

THROUGHPUT_TARGET_S = 600.0  # 1000 PT1 crossings on 2 workers (issue 14)
EFFICIENCY_TARGET = 0.85
PROJECTED_TASKS = 1000
MB = 1024.0 * 1024.0


BUSY_LOOP = 20_000_000  # about a second of pure Python


def busy(n: int = BUSY_LOOP) -> float:
    start = time.perf_counter()
    total = 0
    for i in range(n):
        total += i
    return time.perf_counter() - start


def machine() -> tuple[float, list[str]]:
    alone = busy()
    with ProcessPoolExecutor(2) as pool:
        pool.submit(busy, 1000).result()  # both processes started before the clock
        pool.submit(busy, 1000).result()
        start = time.perf_counter()
        list(pool.map(busy, [BUSY_LOOP, BUSY_LOOP]))
        together = time.perf_counter() - start
    speedup = 2 * alone / together
    return speedup, ["the machine: a pure-Python loop, no Dask:",
                     f"  1 process {alone:.2f} s; 2 processes at once {together:.2f} s: "
                     f"speed-up {speedup:.2f} for 2 processes (2.0 on two free cores)"]


def pt1_tasks(n: int) -> list[Task]:
    sweep = Sweep(path=Path("<bench>"), base=None, seeds=n, axes={},
                  overrides={"coupling.method": "monolithic"})
    return plan_tasks(sweep)


def tiny_tasks(n: int) -> list[Task]:
    sweep = Sweep(path=Path("<bench>"), base=None, seeds=n, axes={},
                  overrides={"coupling.method": "monolithic", "tire.model": "NSST",
                             "simulation.stop_time": 0.02})
    return plan_tasks(sweep)


def timed_run(tasks: Sequence[Task], workers: int) -> float:
    """Seconds from the first task submitted to the last row written."""
    with tempfile.TemporaryDirectory(prefix="cbv-sweep-bench-") as folder:
        outcome = run_tasks(tasks, folder, workers=workers)
    failed = len(outcome.failed)
    if failed:
        raise RuntimeError(f"{failed} benchmark tasks failed: {outcome.failed['error'].iloc[0]}")
    return outcome.compute_s


def throughput(n: int, ceiling: float) -> list[str]:
    tasks = pt1_tasks(n)
    one = timed_run(tasks, 1)
    two = timed_run(tasks, 2)
    speedup = one / two
    efficiency = speedup / 2
    projected = two / n * PROJECTED_TASKS
    verdict = ("ok" if projected <= THROUGHPUT_TARGET_S else "OVER TARGET",
               "ok" if efficiency >= EFFICIENCY_TARGET else "UNDER TARGET")
    return [
        f"{n} PT1 monolithic crossings (RNMST, 250 springs, dt "
        f"{tasks[0].scenario['simulation']['dt']:g} s), the same tasks on 1 and on 2 workers:",
        f"  1 worker   {one:8.2f} s   {one / n:6.3f} s per crossing",
        f"  2 workers  {two:8.2f} s   {two / n:6.3f} s per crossing",
        f"  speed-up {speedup:.3f}, parallel efficiency {efficiency:.3f} "
        f"(target >= {EFFICIENCY_TARGET}: {verdict[1]}); "
        f"{speedup / ceiling:.2f} of what this machine gives two processes",
        f"  {PROJECTED_TASKS} crossings on 2 workers: {projected:.0f} s = {projected / 60:.1f} min "
        f"(target <= {THROUGHPUT_TARGET_S / 60:.0f} min: {verdict[0]})",
    ]


def client_memory(n: int) -> list[str]:
    process = psutil.Process()
    marks = {max(1, n // 10): None, n // 2: None, n: None}
    samples: dict[int, float] = {}

    def observe(rows: int) -> None:
        for mark in marks:
            if rows >= mark and mark not in samples:
                samples[mark] = process.memory_info().rss / MB

    start, cpu = time.perf_counter(), sum(process.cpu_times()[:2])
    with tempfile.TemporaryDirectory(prefix="cbv-sweep-bench-") as folder:
        outcome = run_tasks(tiny_tasks(n), folder, workers=2, observer=observe)
    elapsed, cpu = time.perf_counter() - start, sum(process.cpu_times()[:2]) - cpu
    lines = [f"client memory over {n} tiny tasks ({outcome.compute_s:.1f} s of tasks, "
             f"{elapsed:.1f} s in all; the local scheduler runs in the client process, "
             f"which used {1e3 * cpu / n:.1f} ms of CPU per task):"]
    for mark, rss in sorted(samples.items()):
        lines.append(f"  after {mark:6d} rows: {rss:7.1f} MB")
    (a, first), (b, middle), (c, last) = sorted(samples.items())
    lines.append(f"  growth {last - first:+.1f} MB in all; over the second half "
                 f"{(last - middle) / max(1, c - b) * 1000:+.2f} MB per 1000 tasks")
    return lines


def main(argv: Sequence[str] | None = None) -> None:
    parser = argparse.ArgumentParser(prog="python -m cbv_cosim.sweep.bench",
                                     description=__doc__.split("\n\n")[0])
    parser.add_argument("--tasks", type=int, default=20,
                        help="PT1 crossings per run (0: skip the throughput)")
    parser.add_argument("--memory-tasks", type=int, default=2000,
                        help="tiny tasks for the memory check (0: skip it)")
    args = parser.parse_args(argv)
    ceiling, lines = machine()
    for line in lines:
        print(line, flush=True)
    if args.tasks:
        for line in throughput(args.tasks, ceiling):
            print(line, flush=True)
    if args.memory_tasks:
        for line in client_memory(args.memory_tasks):
            print(line, flush=True)


if __name__ == "__main__":
    main()
