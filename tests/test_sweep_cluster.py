"""``cbv sweep --scheduler`` on a real external Dask cluster, started as the README
tells a user to: ``dask scheduler`` and two ``dask worker`` processes (here all on
127.0.0.1, on free ports), and a worker process killed in the middle of a task."""

from __future__ import annotations

import json
import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import pytest

pd = pytest.importorskip("pandas")
distributed = pytest.importorskip("distributed")

DASK = Path(sys.executable).with_name("dask")
START_TIMEOUT_S = 120.0
SWEEP = """
seeds = 3
[axes]
"vehicle.speed" = [5.0, 10.0]
[set]
"coupling.method" = "monolithic"
"simulation.stop_time" = {stop_time}
"tire.model" = "NSST"
"""


def wait_until(condition, timeout: float, what: str):
    deadline = time.monotonic() + timeout
    while not (value := condition()):
        assert time.monotonic() < deadline, f"timed out waiting for {what}"
        time.sleep(0.05)
    return value


@pytest.fixture(scope="module")
def dask_cluster(tmp_path_factory):
    """The address of `dask scheduler` with two `dask worker` processes (one thread
    each, each under its nanny), all stopped at the end whatever happened."""
    folder = tmp_path_factory.mktemp("dask")
    started: list[tuple[subprocess.Popen, object]] = []

    def start(name: str, *args: str) -> None:
        log = open(folder / f"{name}.log", "w")  # noqa: SIM115 - closed below
        proc = subprocess.Popen([str(DASK), *args], stdout=log, stderr=subprocess.STDOUT,
                                cwd=folder, start_new_session=True)
        started.append((proc, log))

    def address_written() -> str | None:
        try:
            return json.loads((folder / "scheduler.json").read_text())["address"]
        except (OSError, ValueError, KeyError):
            return None

    try:
        # --idle-timeout and --death-timeout: nothing outlives a test run that dies.
        start("scheduler", "scheduler", "--host", "127.0.0.1", "--port", "0", "--no-dashboard",
              "--scheduler-file", str(folder / "scheduler.json"), "--idle-timeout", "600")
        address = wait_until(address_written, START_TIMEOUT_S, "the scheduler")
        for name in ("w1", "w2"):
            start(name, "worker", address, "--nthreads", "1", "--name", name, "--host",
                  "127.0.0.1", "--no-dashboard", "--death-timeout", "60",
                  "--local-directory", str(folder / name))
        with distributed.Client(address, timeout="30s") as client:
            client.wait_for_workers(2, timeout=START_TIMEOUT_S)
        yield address
    finally:
        for proc, _ in reversed(started):
            if proc.poll() is None:
                os.killpg(proc.pid, signal.SIGTERM)
        for proc, log in started:
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=20)
            log.close()


def sweep_command(folder: Path, address: str, stop_time: float) -> list[str]:
    path = folder / "sweep.toml"
    path.write_text(textwrap.dedent(SWEEP.format(stop_time=stop_time)), encoding="utf-8")
    return [sys.executable, "-m", "cbv_cosim", "sweep", str(path), "--scheduler", address,
            "--out", str(folder / "out")]


def test_cbv_sweep_runs_on_an_external_cluster(tmp_path, dask_cluster):
    done = subprocess.run(sweep_command(tmp_path, dask_cluster, 0.2), capture_output=True,
                          text=True, timeout=180, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    assert done.stderr == ""
    assert done.stdout.startswith("6 tasks on 2 workers")
    table = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert list(table["task"]) == list(range(6)) and set(table["status"]) == {"ok"}
    assert (tmp_path / "out" / "report.html").is_file()


def test_a_worker_killed_during_a_task_costs_no_row(tmp_path, dask_cluster):
    # Tasks of about 1.5 s: a worker is killed while it runs one; the scheduler gives
    # the task to a worker again (the nanny restarts the dead one), every row once.
    command = sweep_command(tmp_path, dask_cluster, 3.5)
    sweep = subprocess.Popen([*command, "--quiet"], stdout=subprocess.PIPE,
                             stderr=subprocess.PIPE, text=True, cwd=tmp_path)

    def executing(dask_worker) -> tuple[int, int]:
        """On a worker (sent by value, as a local function): its process id and how
        many tasks it is running now."""
        return os.getpid(), dask_worker.state.executing_count

    try:
        with distributed.Client(dask_cluster, timeout="30s") as client:
            def busy_worker() -> int | None:
                running = client.run(executing)
                return next((pid for pid, n in running.values() if n), None)

            victim = wait_until(busy_worker, START_TIMEOUT_S, "a worker running a task")
            os.kill(victim, signal.SIGKILL)
            out, err = sweep.communicate(timeout=300)
            assert victim not in {pid for pid, _ in client.run(executing).values()}
    finally:
        if sweep.poll() is None:
            sweep.kill()
            sweep.wait(timeout=30)
    assert sweep.returncode == 0, err
    table = pd.read_parquet(tmp_path / "out" / "results.parquet")
    assert list(table["task"]) == list(range(6)) and table["task_id"].is_unique
    assert set(table["status"]) == {"ok"}, list(table["error"])
    assert table["run_id"].nunique() == 1
