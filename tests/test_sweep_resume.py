"""A sweep that survives interruption: rows on disk as they come (``store.py``),
a rerun that computes only the tasks without an ``ok`` row, ``--fresh``, and a
``cbv sweep`` killed (SIGINT, then SIGKILL) that the next run completes to the
same table as an uninterrupted run."""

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

# isort: split
from cli_helpers import assert_one_line_error, cbv

from cbv_cosim.errors import RunError
from cbv_cosim.sweep import core as sweep
from cbv_cosim.sweep import plan, store
from cbv_cosim.sweep.worker import MEASURES, failed_outcome

pd = pytest.importorskip("pandas")
pq = pytest.importorskip("pyarrow.parquet")

# 12 tasks of about 0.4 s each (a second of NSST, monolithic).
TWELVE = """
seeds = 3
[axes]
"vehicle.speed" = [5.0, 10.0, 15.0, 20.0]
[set]
"coupling.method" = "monolithic"
"simulation.stop_time" = 1.0
"tire.model" = "NSST"
"""
QUICK = """
[axes]
"vehicle.speed" = [1.0, 20.0]
[set]
"coupling.method" = "monolithic"
"simulation.stop_time" = 0.2
"tire.model" = "NSST"
"""
# The second task's road file is too short: it fails on the worker.
ONE_FAILS = QUICK + '"road.type" = "file"\n"road.file" = "road.csv"\n'
ROAD = "x,z\n-1.0,0.0\n0.5,0.001\n1.5,0.0\n"
VOLATILE = ["run_id", "wall_time_s"]  # what differs between two runs of the same task


def write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def planned(path: Path) -> tuple[plan.Sweep, list[plan.Task]]:
    loaded = sweep.load_sweep(path)
    return loaded, sweep.plan_tasks(loaded)


@pytest.fixture(scope="module")
def scheduler():
    """A local cluster of two worker threads (quick to start; the tasks are short)."""
    with sweep.dask_client(workers=2, processes=False) as client:
        yield client.scheduler.address


def part_rows(out: Path) -> pd.DataFrame:
    tables = []
    for path in sorted((out / "parts").glob("*.parquet")):
        try:
            tables.append(pq.read_table(path).to_pandas())
        except FileNotFoundError:  # merged away meanwhile
            pass
    return pd.concat(tables) if tables else pd.DataFrame(columns=["task_id", "run_id"])


# --- task identities -------------------------------------------------------------------

def test_a_task_is_named_by_its_scenario_as_run_and_the_version(tmp_path, monkeypatch):
    (tmp_path / "road.csv").write_text(ROAD)
    _, tasks = planned(write(tmp_path, ONE_FAILS))
    ids = [t.task_id for t in tasks]
    assert len(set(ids)) == 2 and all(len(i) == plan.TASK_ID_LENGTH for i in ids)
    assert [t.task_id for t in planned(write(tmp_path, ONE_FAILS))[1]] == ids  # stable
    as_int = ONE_FAILS.replace("[1.0, 20.0]", "[1, 20]")  # the same values as run
    assert [t.task_id for t in planned(write(tmp_path, as_int))[1]] == ids
    other = ONE_FAILS.replace("stop_time\" = 0.2", "stop_time\" = 0.3")
    assert not set(ids) & {t.task_id for t in planned(write(tmp_path, other))[1]}
    (tmp_path / "road.csv").write_text(ROAD.replace("0.001", "0.002"))  # other heights
    assert not set(ids) & {t.task_id for t in planned(write(tmp_path, ONE_FAILS))[1]}
    (tmp_path / "road.csv").write_text(ROAD)
    monkeypatch.setattr(plan, "__version__", "9.9.9")
    assert not set(ids) & {t.task_id for t in planned(write(tmp_path, ONE_FAILS))[1]}


# --- the store ---------------------------------------------------------------------------

def test_an_ok_row_wins_over_an_error_row_whatever_their_order(tmp_path):
    (tmp_path / "road.csv").write_text(ROAD)
    _, tasks = planned(write(tmp_path, ONE_FAILS))
    ok = {"status": "ok", "error": None, **dict.fromkeys(MEASURES, 1.0)}
    error = failed_outcome(RunError("diverged"))
    for i, order in enumerate([(error, ok), (ok, error)]):
        out = tmp_path / f"out{i}"
        s = store.ResultStore(out)
        with s.locked():
            for outcome in order:  # task 0: two rows, one part each
                s.append([(tasks[0], outcome)])
            s.append([(tasks[1], error)])
            assert s.done() == {tasks[0].task_id}
            table, written = s.compact(tasks, plan.sweep_info(tasks))
        assert [p.name for p in written] == ["results.parquet", "results.csv"]
        assert list(table["status"]) == ["ok", "error"] and table.loc[1, "error"] == "diverged"
        assert [p.name for p in (out / "parts").iterdir()] == [f"{s.run_id}-compact.parquet"]
        assert len(part_rows(out)) == 2  # merged: one row per task


def test_a_part_is_whole_or_absent(tmp_path, monkeypatch):
    (tmp_path / "road.csv").write_text(ROAD)
    _, tasks = planned(write(tmp_path, ONE_FAILS))
    s = store.ResultStore(tmp_path / "out")

    def torn(table, where, **kwargs):
        Path(where).write_bytes(b"PAR1 half a file")
        raise OSError("disk full")

    with s.locked():
        monkeypatch.setattr(pq, "write_table", torn)
        with pytest.raises(OSError, match="disk full"):
            s.append([(tasks[0], failed_outcome(RunError("x")))])
        monkeypatch.undo()
        assert list((tmp_path / "out" / "parts").iterdir()) == []  # nothing, not half
        assert s.done() == set()


def test_a_second_sweep_into_a_busy_folder_is_one_line(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "road.csv").write_text(ROAD)
    write(tmp_path, ONE_FAILS)
    with store.ResultStore(tmp_path / "out").locked():
        status, out, err = cbv(capsys, "sweep", "sweep.toml", "--out", "out")
    assert status == 1
    assert_one_line_error(err, "another cbv sweep is writing to out")


def test_a_rerun_computes_only_the_tasks_without_an_ok_row(tmp_path, scheduler):
    (tmp_path / "road.csv").write_text(ROAD)
    loaded, tasks = planned(write(tmp_path, ONE_FAILS))
    out = tmp_path / "out"
    first = sweep.run_tasks(tasks, out, sweep=loaded, scheduler=scheduler)
    assert list(first.table["status"]) == ["ok", "error"] and first.computed == 2
    second = sweep.run_tasks(tasks, out, sweep=loaded, scheduler=scheduler)
    assert second.computed == 1 and second.reused == 1  # the failed task, again
    assert list(second.table["run_id"]) == [first.run_id, second.run_id]
    assert list(second.table["status"]) == ["ok", "error"]
    fresh = sweep.run_tasks(tasks, out, sweep=loaded, scheduler=scheduler, fresh=True)
    assert fresh.computed == 2 and set(fresh.table["run_id"]) == {fresh.run_id}
    assert len(part_rows(out)) == 2  # the earlier rows are gone
    info = json.loads(pq.read_table(out / "results.parquet").schema.metadata[b"cbv_sweep"])
    assert info["axes"] == {"vehicle.speed": [1.0, 20.0]} and info["tasks"] == 2
    assert info["set"]["tire.model"] == "NSST" and info["sweep_file"] == str(loaded.path)


def test_more_seeds_run_only_the_new_seeds(tmp_path, scheduler):
    out = tmp_path / "out"
    first = sweep.run_tasks(planned(write(tmp_path, f"seeds = 2\n{QUICK}"))[1], out,
                            scheduler=scheduler)
    more = sweep.run_tasks(planned(write(tmp_path, f"seeds = 3\n{QUICK}"))[1], out,
                           scheduler=scheduler)
    assert (first.computed, more.computed) == (4, 2)
    assert list(more.table["seed"]) == [0, 1, 2, 0, 1, 2]
    assert list(more.table["run_id"] == more.run_id) == [False, False, True] * 2


def test_a_rerun_with_every_row_starts_no_cluster(tmp_path, capsys, monkeypatch, scheduler):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, f"seeds = 1\n{QUICK}")
    status, _, err = cbv(capsys, "sweep", "sweep.toml", "--scheduler", scheduler, "--out", "o")
    assert status == 0, err
    status, out, err = cbv(capsys, "sweep", "sweep.toml", "--workers", "1", "--out", "o")
    assert (status, err) == (0, "")
    assert out.startswith("2 tasks, each with its row from an earlier run")


# --- a killed cbv sweep -------------------------------------------------------------------

def start_sweep(path: Path, out: Path) -> subprocess.Popen:
    """``cbv sweep`` on a local cluster of two processes, in a process group of its own
    (its workers included, so that they can be cleaned up after a SIGKILL)."""
    return subprocess.Popen(
        [sys.executable, "-m", "cbv_cosim", "sweep", str(path), "--out", str(out),
         "--workers", "2", "--quiet"],
        stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True, start_new_session=True,
    )


def wait_for_rows(proc: subprocess.Popen, out: Path, more_than: int, timeout: float = 120.0
                  ) -> None:
    deadline = time.monotonic() + timeout
    while len(part_rows(out)) <= more_than:
        assert proc.poll() is None, proc.communicate()
        assert time.monotonic() < deadline, "no row landed"
        time.sleep(0.02)


def end_group(proc: subprocess.Popen) -> None:
    try:
        os.killpg(proc.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    proc.wait(timeout=30)


def test_a_killed_sweep_resumes_where_it_stopped(tmp_path, capsys, scheduler):
    path = write(tmp_path, TWELVE)
    out = tmp_path / "out"
    loaded, tasks = planned(path)

    interrupted = start_sweep(path, out)  # SIGINT: a clean stop, status 130
    try:
        wait_for_rows(interrupted, out, 0)
        interrupted.send_signal(signal.SIGINT)
        _, err = interrupted.communicate(timeout=60)
    finally:
        end_group(interrupted)
    after_sigint = part_rows(out)
    assert interrupted.returncode == 130, err
    assert_one_line_error(err.replace("cbv: interrupted", "cbv: error: interrupted"),
                          f"interrupted: {len(after_sigint)} of 12 tasks have their row",
                          "the same command again computes the rest")

    killed = start_sweep(path, out)  # SIGKILL: no chance to clean up
    try:
        wait_for_rows(killed, out, len(after_sigint))
        killed.send_signal(signal.SIGKILL)
        killed.wait(timeout=30)
    finally:
        end_group(killed)
    before = part_rows(out)
    assert len(after_sigint) < len(before) < 12, "the sweeps were not interrupted mid-way"
    assert before["task_id"].is_unique and set(before["status"]) == {"ok"}
    assert not (out / "results.parquet").exists()  # only a finished sweep writes the table

    status, text, err = cbv(capsys, "sweep", str(path), "--out", str(out), "--scheduler",
                            scheduler)
    assert status == 0, err
    assert f"{len(before)} rows from earlier runs, {12 - len(before)} computed now" in text
    resumed = pd.read_parquet(out / "results.parquet")
    assert list(resumed["task_id"]) == [t.task_id for t in tasks]  # every task, once
    earlier = dict(zip(before["task_id"], before["run_id"], strict=True))
    kept = resumed[resumed["task_id"].isin(earlier)]
    assert list(kept["run_id"]) == [earlier[i] for i in kept["task_id"]]  # not run again
    rest = resumed[~resumed["task_id"].isin(earlier)]
    assert len(rest) == 12 - len(before) and rest["run_id"].nunique() == 1
    assert rest["run_id"].iloc[0] not in set(earlier.values())
    assert resumed["run_id"].nunique() == 3  # the SIGINT'd run, the SIGKILL'd, the last

    reference = sweep.run_tasks(tasks, tmp_path / "ref", sweep=loaded, scheduler=scheduler)
    assert reference.computed == 12
    pd.testing.assert_frame_equal(
        resumed.drop(columns=VOLATILE),
        pd.read_parquet(tmp_path / "ref" / "results.parquet").drop(columns=VOLATILE))
