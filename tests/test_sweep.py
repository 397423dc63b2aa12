"""``cbv sweep``: the sweep file, the tasks it makes, their rows on Dask, the CLI.

The runs are short monolithic ones (0.2 s of PT1, ~0.1 s each), so the tests
check the sweep's plumbing; the solvers are tested against the model elsewhere.
One two-worker process cluster serves every test that runs tasks.
"""

from __future__ import annotations

import io
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

# The package's own imports stay one block however ruff classifies cbv_cosim.
# isort: split
from cli_helpers import assert_one_line_error, cbv

from cbv_cosim import api
from cbv_cosim.results.data import TIMESERIES_COLUMNS
from cbv_cosim.sweep import core as sweep
from cbv_cosim.sweep import execution, worker

pd = pytest.importorskip("pandas")
distributed = pytest.importorskip("distributed")

ROOT = Path(__file__).resolve().parents[1]
SHORT = """
[set]
"coupling.method" = "monolithic"
"simulation.stop_time" = 0.2
"""
TINY = """
seeds = 2
[axes]
"vehicle.speed" = [5, 10.0]
"tire.model" = ["NSST", "RNMST"]
""" + SHORT
# A road file that covers the first speed's path but not the second's: that task
# passes every check on the client and fails on the worker, reading the road.
SHORT_ROAD = """
[axes]
"vehicle.speed" = [1.0, 20.0]
[set]
"coupling.method" = "monolithic"
"simulation.stop_time" = 0.2
"tire.model" = "NSST"
"road.type" = "file"
"road.file" = "short_road.csv"
"""


def write(folder: Path, text: str, name: str = "sweep.toml") -> Path:
    path = folder / name
    path.write_text(textwrap.dedent(text), encoding="utf-8")
    return path


def write_short_road(folder: Path) -> None:
    (folder / "short_road.csv").write_text("x,z\n-1.0,0.0\n0.5,0.001\n1.5,0.0\n")


@pytest.fixture(scope="module")
def scheduler():
    """The address of a two-worker cluster of processes, as `dask scheduler` would give."""
    with sweep.dask_client(workers=2) as client:
        # Both workers up before any test counts them: on a loaded machine the
        # second process can join a few seconds after the first.
        client.wait_for_workers(2, timeout=120)
        yield client.scheduler.address


# --- the sweep file and its tasks ---------------------------------------------------------

def test_tasks_are_the_product_of_the_axes_times_the_seeds(tmp_path):
    tasks = sweep.plan_tasks(sweep.load_sweep(write(tmp_path, TINY)))
    assert [t.index for t in tasks] == list(range(8))
    assert [(t.labels["vehicle.speed"], t.labels["tire.model"], t.seed) for t in tasks] == [
        (5.0, "NSST", 0), (5.0, "NSST", 1), (5.0, "RNMST", 0), (5.0, "RNMST", 1),
        (10.0, "NSST", 0), (10.0, "NSST", 1), (10.0, "RNMST", 0), (10.0, "RNMST", 1),
    ]
    assert all(isinstance(t.labels["vehicle.speed"], float) for t in tasks)  # 5 as run: 5.0
    for t in tasks:
        assert t.scenario["road"]["seed"] == t.seed
        assert t.scenario["simulation"]["stop_time"] == 0.2
        assert t.scenario["coupling"]["method"] == "monolithic"
        assert t.scenario["tire"]["model"] == t.labels["tire.model"]


def test_base_is_relative_to_the_sweep_file_and_keeps_its_seed(tmp_path):
    (tmp_path / "cases").mkdir()
    write_short_road(tmp_path / "cases")
    write(tmp_path / "cases", """
        [vehicle]
        speed = 2.0
        [road]
        type = "file"
        file = "short_road.csv"
        seed = 4
        [tire]
        model = "NSST"
    """, "base.toml")
    path = write(tmp_path, """
        base = "cases/base.toml"
        [axes]
        vehicle.m_v = [4.0e4, 5.0e4]
    """ + SHORT)
    tasks = sweep.plan_tasks(sweep.load_sweep(path))
    assert [t.labels for t in tasks] == [{"vehicle.m_v": 4.0e4}, {"vehicle.m_v": 5.0e4}]
    for t in tasks:
        assert t.scenario["vehicle"]["speed"] == 2.0
        assert t.scenario["road"]["file"] == str(tmp_path / "cases" / "short_road.csv")
        assert t.seed == 4  # no seeds key: the base's road.seed stays


def test_dotted_keys_read_as_quoted_ones(tmp_path):
    quoted = sweep.load_sweep(write(tmp_path, TINY, "a.toml"))
    dotted = sweep.load_sweep(write(tmp_path, """
        seeds = 2
        [axes]
        vehicle.speed = [5, 10.0]
        tire.model = ["NSST", "RNMST"]
        [set.coupling]
        method = "monolithic"
        [set.simulation]
        stop_time = 0.2
    """, "b.toml"))
    assert (dotted.axes, dotted.overrides) == (quoted.axes, quoted.overrides)


def test_a_sweep_without_axes_is_its_seeds(tmp_path):
    tasks = sweep.plan_tasks(sweep.load_sweep(write(tmp_path, "seeds = 3\n" + SHORT)))
    assert [(t.labels, t.seed) for t in tasks] == [({}, 0), ({}, 1), ({}, 2)]


def test_the_example_sweep_file_is_valid():
    tasks = sweep.plan_tasks(sweep.load_sweep(ROOT / "scenarios" / "sweep_example.toml"))
    assert len(tasks) == 27
    assert tasks[0].scenario["vehicle"]["k_s"] == 9.14e7  # from its base, paper_pt1.toml


BAD_SWEEPS = [
    ("bogus = 1", ["bogus is not a sweep key"]),
    ("sets = {}", ["sets is not a sweep key", "did you mean 'set'"]),
    ("[vehicle]\nspeed = 3.0", ["vehicle is not a sweep key", "[set]"]),
    ("seeds = 0", ["seeds = 0 must be an integer >= 1"]),
    ("seeds = 1.5", ["seeds = 1.5 must be an integer >= 1"]),
    ("seeds = true", ["seeds = true must be an integer >= 1"]),
    ('[axes]\n"vehicle.speed" = [5.0, -1.0]', ['axis "vehicle.speed" = -1.0', "must be > 0"]),
    ('[axes]\n"tire.model" = ["NSST", "XX"]', ['axis "tire.model" = "XX"', "NSST, NMST or RNMST"]),
    ('[axes]\n"vehicle.sped" = [5.0]', ['"vehicle.sped" is not a scenario key',
                                        "did you mean 'vehicle.speed'"]),
    ('[axes]\n"vehicle" = [5.0]', ['"vehicle" must be section.key']),
    ('[axes]\n"vehicle.speed" = 5.0', ['axis "vehicle.speed" = 5.0 must be a non-empty array']),
    ('[axes]\n"vehicle.speed" = []', ["must be a non-empty array"]),
    ('[axes]\n"vehicle.speed" = [5.0, 5.0]', ["lists 5.0 twice"]),
    ('[axes]\n"tire.footprint_length" = [0.25, 0.5]',
     ['axis "tire.footprint_length" = 0.5', "2*tire.radius"]),
    ('[axes]\n"tire.radius" = [0.2, 0.1]', ["tire.footprint_length", "the task tire.radius = 0.1"]),
    ('[set]\n"simulation.dt" = "fast"', ['[set] "simulation.dt"', "must be a number"]),
    ('[set]\n"road.type" = "file"\n"road.file" = "nowhere.csv"', ["nowhere.csv", "not found"]),
    ('seeds = 2\n[axes]\n"road.seed" = [1, 2]', ['give either seeds or "road.seed"']),
    ('[axes]\n"vehicle.speed" = [5.0]\n[set]\n"vehicle.speed" = 2.0',
     ["both an axis and in [set]"]),
    ('base = "missing.toml"', ["base:", "missing.toml", "not found"]),
    ("seeds = [", ["not valid TOML"]),
]


@pytest.mark.parametrize(("text", "fragments"), BAD_SWEEPS, ids=[b[0] for b in BAD_SWEEPS])
def test_a_bad_sweep_file_is_one_line_naming_the_key(tmp_path, text, fragments):
    path = write(tmp_path, text + "\n")
    with pytest.raises(sweep.SweepError) as info:
        sweep.plan_tasks(sweep.load_sweep(path))
    message = str(info.value)
    assert "\n" not in message and str(path) in message
    for fragment in fragments:
        assert fragment in message


# --- running the tasks on Dask --------------------------------------------------------------

def test_rows_are_the_direct_runs_of_the_tasks(tmp_path, scheduler):
    tasks = sweep.plan_tasks(sweep.load_sweep(write(tmp_path, TINY)))
    outcome = sweep.run_tasks(tasks, tmp_path / "out", scheduler=scheduler)
    table = outcome.table
    assert outcome.n_workers == 2 and outcome.axes == ["vehicle.speed", "tire.model"]
    assert list(table.columns[:6]) == ["task", "vehicle.speed", "tire.model", "seed", "status",
                                       "error"]
    assert list(table.columns[-2:]) == ["task_id", "run_id"]
    assert list(table["task_id"]) == [t.task_id for t in tasks]
    assert set(table["run_id"]) == {outcome.run_id}
    for column in TIMESERIES_COLUMNS[1:]:
        assert {f"{column}_min", f"{column}_max"} <= set(table.columns)
    assert {"daf", "iterations_mean", "wall_time_s"} <= set(table.columns)
    assert list(table["task"]) == list(range(8))
    assert list(table["seed"]) == [0, 1] * 4
    assert set(table["status"]) == {"ok"} and table["error"].isna().all()
    assert (table["daf"] > 0).all() and (table["wall_time_s"] > 0).all()
    for task, row in zip(tasks, table.to_dict("records"), strict=True):
        assert (row["vehicle.speed"], row["tire.model"]) == (
            task.labels["vehicle.speed"], task.labels["tire.model"])
        direct = api.run(task.scenario)
        assert row["daf"] == pytest.approx(direct.daf, rel=1e-12)
        for column, ends in direct.extrema().items():
            if column in sweep.EXTREMA_COLUMNS:
                assert row[f"{column}_min"] == pytest.approx(ends["min"], rel=1e-12, abs=1e-300)
                assert row[f"{column}_max"] == pytest.approx(ends["max"], rel=1e-12, abs=1e-300)
        assert row["iterations_mean"] == pytest.approx(direct.coupling["iterations_mean"])
    assert table.loc[0, "u_v_min"] != table.loc[1, "u_v_min"]  # another seed, another road


def test_a_task_that_fails_at_run_time_is_a_row(tmp_path, scheduler):
    write_short_road(tmp_path)
    tasks = sweep.plan_tasks(sweep.load_sweep(write(tmp_path, SHORT_ROAD)))
    table = sweep.run_tasks(tasks, tmp_path / "out", scheduler=scheduler).table
    ok, failed = table.iloc[0], table.iloc[1]
    assert (ok["status"], failed["status"]) == ("ok", "error")
    assert pd.isna(ok["error"]) and ok["daf"] > 0
    assert "short_road.csv" in failed["error"] and "covers x = [-1, 1.5] m" in failed["error"]
    assert pd.isna(failed["daf"]) and pd.isna(failed["u_v_min"])


def test_the_table_is_written_whole(tmp_path, scheduler, monkeypatch):
    tasks = sweep.plan_tasks(sweep.load_sweep(write(tmp_path, "seeds = 2\n" + SHORT)))
    outcome = sweep.run_tasks(tasks, tmp_path / "run", scheduler=scheduler)
    out = tmp_path / "out"
    written = sweep.save_table(outcome.table, out)
    assert [p.name for p in written] == ["results.parquet", "results.csv"]
    back = pd.read_parquet(out / "results.parquet")
    assert back["daf"].tolist() == outcome.table["daf"].tolist()
    assert str(back["error"].dtype) in ("string", "str")  # a string column with no error
    assert len(pd.read_csv(out / "results.csv")) == 2
    before = (out / "results.parquet").read_bytes()

    def broken(*args, **kwargs):
        raise OSError("disk full")

    monkeypatch.setattr(pd.DataFrame, "to_csv", broken)
    with pytest.raises(OSError, match="disk full"):
        sweep.save_table(outcome.table.iloc[:1], out)
    assert (out / "results.parquet").read_bytes() == before  # the old table, untouched
    assert sorted(p.name for p in out.iterdir()) == ["results.csv", "results.parquet"]


def test_summary_shows_the_daf_per_combination(tmp_path, scheduler):
    write_short_road(tmp_path)
    tasks = sweep.plan_tasks(sweep.load_sweep(write(tmp_path, SHORT_ROAD)))
    outcome = sweep.run_tasks(tasks, tmp_path / "out", scheduler=scheduler)
    lines = sweep.summary_lines(outcome, [tmp_path / "results.parquet"])
    assert lines[0].startswith("2 tasks on 2 workers") and lines[0].endswith("1 ok, 1 failed")
    assert lines[1].split() == ["vehicle.speed", "ok", "daf", "mean", "daf", "min", "daf", "max",
                                "mean+1.645sd"]
    assert lines[2].split()[:2] == ["1.0", "1/1"]
    assert lines[3].split() == ["20.0", "0/1", "-", "-", "-", "-"]
    assert lines[4].startswith("failed: task 1 (vehicle.speed = 20.0, seed 0): road file")
    assert lines[-1] == f"results in {tmp_path}: results.parquet"


def test_a_scheduler_without_workers_is_one_line(monkeypatch, capsys):
    monkeypatch.setattr(execution, "WORKER_WAIT_S", 0.2)
    with sweep.dask_client(workers=0, processes=False) as empty:  # a scheduler alone
        address = empty.scheduler.address
        with pytest.raises(TimeoutError, match=f"start one with: dask worker {address}$"):
            with sweep.dask_client(address):
                pass  # pragma: no cover
    assert capsys.readouterr().err.startswith(f"cbv: waiting for a Dask worker at {address}")


def test_workers_elsewhere_build_the_fmus_once_per_machine(monkeypatch, scheduler):
    here = sweep.FmuSource("/client/fmus", worker._host())
    assert worker.worker_fmu_dir(here) == Path("/client/fmus")  # same machine: the client's
    builds = []
    monkeypatch.setattr(worker, "ensure_fmus",
                        lambda d, contacts=1: builds.append(d) or Path("/own/fmus"))
    monkeypatch.setattr(worker, "_WORKER_FMU_DIRS", {})
    monkeypatch.setattr(worker, "_host", lambda: "another-machine")
    with distributed.Client(scheduler):  # the lock lives on the scheduler
        assert worker.worker_fmu_dir(here) == Path("/own/fmus")
        assert worker.worker_fmu_dir(here) == Path("/own/fmus")
    assert builds == [None]  # its own default folder, checked once per process


def test_co_simulation_tasks_use_the_fmus_built_before_them(tmp_path, monkeypatch, scheduler,
                                                            request):
    fmu_dir = request.getfixturevalue("fmu_dir")  # built once per session (conftest.py)
    monkeypatch.setenv("CBV_FMU_DIR", str(fmu_dir))  # where prepare_fmus looks, and finds them
    path = write(tmp_path, """
        [axes]
        "coupling.method" = ["implicit", "monolithic"]
        [set]
        "simulation.stop_time" = 0.03
        "tire.model" = "NSST"
    """)
    tasks = sweep.plan_tasks(sweep.load_sweep(path))
    assert sweep.prepare_fmus(tasks) == sweep.FmuSource(str(fmu_dir), worker._host())
    table = sweep.run_tasks(tasks, tmp_path / "out", scheduler=scheduler).table
    assert list(table["status"]) == ["ok", "ok"], list(table["error"])
    direct = api.run(tasks[0].scenario, fmu_dir=fmu_dir)
    assert table.loc[0, "daf"] == pytest.approx(direct.daf, rel=1e-12)
    assert table.loc[0, "iterations_mean"] == pytest.approx(direct.coupling["iterations_mean"])
    # An implicit co-simulation solves the monolithic equations (MODEL.md section 8).
    assert table.loc[0, "daf"] == pytest.approx(table.loc[1, "daf"], rel=1e-6)


# --- the command ------------------------------------------------------------------------

def test_cbv_sweep_end_to_end_on_a_local_cluster(tmp_path):
    write_short_road(tmp_path)
    path = write(tmp_path, SHORT_ROAD)
    proc = subprocess.run(
        [sys.executable, "-m", "cbv_cosim", "sweep", str(path), "--out", str(tmp_path / "o"),
         "--workers", "2"],
        capture_output=True, text=True, timeout=120, cwd=tmp_path,
    )
    assert proc.returncode == 1, proc.stderr  # one task failed; the others' rows are written
    assert_one_line_error(proc.stderr, "1 of 2 tasks failed", "task 1", "results.parquet")
    assert "2 tasks on 2 workers" in proc.stdout and "results in" in proc.stdout
    table = pd.read_parquet(tmp_path / "o" / "results.parquet")
    assert list(table["status"]) == ["ok", "error"]
    assert {"stats.csv", "report.html", "report.md"} <= {p.name for p in (tmp_path / "o").iterdir()}
    assert "short_road.csv" in (tmp_path / "o" / "report.md").read_text()  # the failure


def test_cbv_sweep_on_a_scheduler(tmp_path, capsys, monkeypatch, scheduler):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, TINY)
    status, out, err = cbv(capsys, "sweep", "sweep.toml", "--scheduler", scheduler)
    assert status == 0, err
    assert out.splitlines()[0].startswith("8 tasks on 2 workers")
    assert ("results in results/sweep: results.parquet, results.csv, stats.csv, stats.parquet, "
            "report.html, report.md") in out
    assert len(pd.read_parquet(tmp_path / "results" / "sweep" / "results.parquet")) == 8
    status, out, err = cbv(capsys, "sweep", "sweep.toml", "--scheduler", scheduler, "--quiet",
                           "--out", "q")
    assert (status, out) == (0, "") and (tmp_path / "q" / "results.parquet").is_file()


class Terminal(io.StringIO):
    def isatty(self) -> bool:
        return True


def test_the_progress_bar_shows_tasks_rate_and_time_left(monkeypatch):
    terminal = Terminal()
    monkeypatch.setattr(sys, "stderr", terminal)
    with execution._progress_bar(12, 4, True) as bar:  # 4 tasks done by an earlier run
        for _ in range(3):
            bar.update(1)
            bar.refresh()
    shown = terminal.getvalue().replace("\r", "\n").splitlines()
    last = [line for line in shown if "7/12" in line][-1]
    assert "task/s" in last and "<" in last  # the rate, elapsed<left
    quiet = Terminal()
    monkeypatch.setattr(sys, "stderr", quiet)
    with execution._progress_bar(12, 0, False) as bar:  # --quiet
        bar.update(1)
    assert quiet.getvalue() == ""


SOME_BAD_SWEEPS = BAD_SWEEPS[::3]


@pytest.mark.parametrize(("text", "fragments"), SOME_BAD_SWEEPS,
                         ids=[b[0] for b in SOME_BAD_SWEEPS])
def test_cbv_sweep_with_a_bad_file_runs_nothing(tmp_path, capsys, monkeypatch, text, fragments):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, text + "\n")
    status, out, err = cbv(capsys, "sweep", "sweep.toml", "--out", "o")
    assert status == 2 and out == ""
    assert_one_line_error(err, *fragments)
    assert not (tmp_path / "o").exists() and not (tmp_path / "results").exists()


@pytest.mark.parametrize(("args", "fragment"), [
    (["--workers", "0"], "0 is not in the range"),
    (["--workers", "2", "--scheduler", "tcp://127.0.0.1:8786"], "--workers sizes the local"),
    (["--scheduler", "no-port"], "--scheduler 'no-port'"),
])
def test_cbv_sweep_with_bad_options(tmp_path, capsys, monkeypatch, args, fragment):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, TINY)
    status, out, err = cbv(capsys, "sweep", "sweep.toml", *args)
    assert status == 2
    assert_one_line_error(err, fragment)


def test_a_missing_extra_names_the_install_command(tmp_path, capsys, monkeypatch):
    monkeypatch.chdir(tmp_path)
    write(tmp_path, TINY)
    monkeypatch.setitem(sys.modules, "pandas", None)  # import pandas now fails
    status, out, err = cbv(capsys, "sweep", "sweep.toml")
    assert status == 1
    assert_one_line_error(err, "pip install 'cbv-cosim[sweep]'")
    assert not (tmp_path / "results").exists()


def test_cbv_run_does_not_need_the_sweep_extra():
    code = ("import sys, cbv_cosim.cli, cbv_cosim.sweep; "
            "heavy = {'dask', 'distributed', 'pandas', 'pyarrow'} & set(sys.modules); "
            "assert not heavy, heavy")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
