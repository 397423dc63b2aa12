"""The ``cbv`` command, the API front door and the result files, on a fake solver.

The fake solver returns a plausible Results in milliseconds, so these tests
check the plumbing (validation, dispatch, files, error reporting) on their own;
the solvers are tested against the model elsewhere.
"""

from __future__ import annotations

import csv
import json
import subprocess
import sys
import time
import zipfile
from pathlib import Path

import numpy as np
import pytest

# The package's own imports stay one block however ruff classifies cbv_cosim.
# isort: split
from cli_helpers import assert_one_line_error, cbv

import cbv_cosim
from cbv_cosim import api
from cbv_cosim.bench import sections as bench
from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.progress import ProgressBar
from cbv_cosim.results import files as output
from cbv_cosim.results import plots
from cbv_cosim.results.data import TIMESERIES_COLUMNS, Results
from cbv_cosim.scenario import Scenario, ScenarioError, load_scenario
from cbv_cosim.vehicle_tire.road import RoadProfile

ROOT = Path(__file__).resolve().parents[1]
PNGS = set(plots.PLOT_FILES)
DATA_FILES = {"timeseries.csv", "summary.json", "road.csv"}
EXTRA = ("Fz_bridge", "iterations")


# --- a fake, fast solver ---------------------------------------------------------------

def fake_results(scenario: Scenario, road=None, progress=None, **_) -> Results:
    """Smooth signals of the right shapes; a short separation near t = 0.1 s."""
    n = scenario.n_steps + 1
    t = np.arange(n) * scenario.simulation.dt
    s = np.sin(np.pi * t / scenario.stop_time)
    col = {name: 1e-3 * np.cos(7.0 * t + k) for k, name in enumerate(TIMESERIES_COLUMNS)}
    col["t"] = t
    col["x"] = scenario.vehicle.x_start + scenario.vehicle.speed * t
    col["w_mid"] = -0.058 * s + 1e-15 * np.arange(n)  # distinct, full-precision values
    col["Fz"] = 5.9e5 * (1.0 + 0.1 * np.sin(40.0 * t))
    col["contact_stiffness"] = np.full(n, 3e8)
    col["n_active"] = np.full(n, 70.0)
    gap = (t > 0.1) & (t < 0.12)
    col["n_active"][gap] = 0.0
    col["contact_stiffness"][gap] = 0.0
    col["Fz"][gap] = 0.0
    col["Fz_bridge"] = 0.9 * col["Fz"]
    col["iterations"] = np.full(n, 3.0)
    if progress is not None:
        progress(n - 1, {"iterations": 3})
    return Results(
        scenario=scenario,
        columns=col,
        spring_offsets=np.zeros(scenario.tire.n_springs),
        coupling={"method": scenario.coupling.method, "iterations_mean": 3.0,
                  "iterations_max": 4, "unconverged_steps": 0},
        wall_time_s=0.0123,
    )


def fake_road(scenario: Scenario) -> RoadProfile:
    x = np.linspace(-2.0, scenario.bridge.length + 5.0, 4001)
    return RoadProfile(x, 1e-3 * np.sin(2.0 * np.pi * x / 3.0), name="fake road")


@pytest.fixture
def fake_solver(monkeypatch):
    """Every coupling method runs the fake solver on the fake road."""
    calls: list[tuple[str, dict]] = []

    def solver_for(method):
        def solve(scenario, road, **kwargs):
            calls.append((method, kwargs))
            return fake_results(scenario, road, **kwargs)
        return solve, method != "monolithic"

    monkeypatch.setattr(api, "solver_for", solver_for)
    monkeypatch.setattr(api, "build_road", fake_road)
    return calls


def scenario_file(tmp_path: Path, text: str = "", name: str = "case.toml") -> Path:
    path = tmp_path / name
    path.write_text(text)
    return path


SHORT = ["--set", "simulation.stop_time=0.5"]


# --- errors: one line, right status, nothing written ----------------------------------

@pytest.mark.parametrize("text, overrides, fragments", [
    ("[vehicle]\nmass = 1.0\n", [], ["vehicle.mass", "case.toml"]),
    ("[tire]\nfootprint_length = 0.5\n", [], ["footprint_length = 0.5 must be < 2*tire.radius"]),
    ("[vehicle\n", [], ["not valid TOML"]),
    ("", ["--set", "tire.model=NSTX"], ["tire.model", "--set"]),
    ("", ["--set", "vehicle.speed=true"], ["vehicle.speed", "a number"]),
    ("", ["--set", "nonsense"], ["section.key=value"]),
])
def test_bad_scenario(tmp_path, capsys, fake_solver, text, overrides, fragments):
    out = tmp_path / "out"
    status, stdout, err = cbv(capsys, "run", str(scenario_file(tmp_path, text)),
                              "--out", str(out), *overrides)
    assert status == 2
    assert_one_line_error(err, *fragments)
    assert not out.exists()
    assert fake_solver == []  # nothing ran


def test_missing_scenario_file(tmp_path, capsys):
    status, _, err = cbv(capsys, "run", str(tmp_path / "nope.toml"), "--out", str(tmp_path / "o"))
    assert status == 2
    assert_one_line_error(err, "nope.toml", "not found")


@pytest.mark.parametrize("args", [["run"], ["frobnicate"], ["run", "x.toml", "--bogus"]])
def test_usage_errors(capsys, args):
    status, _, err = cbv(capsys, *args)
    assert status == 2
    assert_one_line_error(err)


@pytest.mark.parametrize("exc, fragments", [
    (ConvergenceError("Newton did not converge at t = 0.25 s", 0.25), ["t = 0.25 s"]),
    (OSError(28, "No space left on device"), ["No space left"]),
    (KeyError("w_mid"), ["KeyError", "w_mid"]),
    (RuntimeError("multi\nline\nmessage"), ["RuntimeError: multi line message"]),
])
def test_run_failures(tmp_path, capsys, monkeypatch, exc, fragments):
    def failing(scenario, road, **_):
        raise exc

    monkeypatch.setattr(api, "solver_for", lambda method: (failing, False))
    monkeypatch.setattr(api, "build_road", fake_road)
    out = tmp_path / "out"
    status, _, err = cbv(capsys, "run", str(scenario_file(tmp_path)), "--out", str(out))
    assert status == 1
    assert_one_line_error(err, *fragments)
    assert not out.exists()


def test_real_process_reports_one_line(tmp_path):
    """The installed entry point, as a user runs it: no traceback reaches the terminal."""
    bad = scenario_file(tmp_path, "[road]\nclass = 'Z'\n")
    proc = subprocess.run(
        [sys.executable, "-m", "cbv_cosim", "run", str(bad), "--out", str(tmp_path / "o")],
        capture_output=True, text=True, timeout=60,
    )
    assert proc.returncode == 2
    assert_one_line_error(proc.stderr, "road.class")
    assert proc.stdout == ""
    assert not (tmp_path / "o").exists()
    help_proc = subprocess.run([sys.executable, "-m", "cbv_cosim", "--help"],
                               capture_output=True, text=True, timeout=60)
    assert help_proc.returncode == 0 and "run" in help_proc.stdout


# --- success ---------------------------------------------------------------------------

def test_run_writes_the_contract_files(tmp_path, capsys, fake_solver):
    out = tmp_path / "out"
    status, stdout, err = cbv(capsys, "run", str(scenario_file(tmp_path)), "--out", str(out),
                              "--set", "coupling.method=monolithic", *SHORT)
    assert status == 0, err
    assert {p.name for p in out.iterdir()} == DATA_FILES | PNGS
    assert fake_solver[0][0] == "monolithic"
    assert "DAF" in stdout and "wall time" in stdout and "iterations" in stdout

    summary = json.loads((out / "summary.json").read_text())
    assert list(summary)[:4] == ["extrema", "daf", "coupling", "wall_time_s"]
    assert {"static_midspan_deflection", "scenario"} <= set(summary)
    for column in TIMESERIES_COLUMNS[1:]:
        assert set(summary["extrema"][column]) == {"min", "max"}
    assert summary["coupling"]["method"] == "monolithic"
    assert summary["coupling"]["iterations_mean"] == 3.0
    assert summary["coupling"]["iterations_max"] == 4
    assert summary["coupling"]["unconverged_steps"] == 0  # the solver's own figures pass through
    assert summary["wall_time_s"] == 0.0123
    assert summary["daf"] == pytest.approx(0.058 / 5.806e-2, rel=1e-3)
    assert summary["scenario"]["coupling"]["method"] == "monolithic"
    assert cbv_cosim.scenario_from_dict(summary["scenario"]).simulation.stop_time == 0.5

    with open(out / "timeseries.csv", newline="") as fh:
        rows = list(csv.reader(fh))
    header, data = rows[0], np.array(rows[1:], dtype=float)
    assert tuple(header[:len(TIMESERIES_COLUMNS)]) == TIMESERIES_COLUMNS
    assert tuple(header[len(TIMESERIES_COLUMNS):]) == EXTRA
    assert data.shape == (501, len(header))
    expected = fake_results(load_scenario(None, ["simulation.stop_time=0.5"]))
    for j, name in enumerate(header):
        np.testing.assert_array_equal(data[:, j], expected[name], err_msg=name)  # bit for bit
    assert rows[1][header.index("n_active")] == "70"  # counts as integers

    road = np.loadtxt(out / "road.csv", delimiter=",", skiprows=1)
    assert (out / "road.csv").read_text().startswith("x,z\n")
    assert road.shape == (4001, 2)


def test_default_out_dir_and_quiet(tmp_path, capsys, monkeypatch, fake_solver):
    monkeypatch.chdir(tmp_path)
    path = scenario_file(tmp_path, name="bridge_case.toml")
    status, stdout, err = cbv(capsys, "run", str(path), "--quiet", "--no-plots", *SHORT)
    assert status == 0, err
    assert stdout == "" and err == ""
    assert {p.name for p in (tmp_path / "results" / "bridge_case").iterdir()} == DATA_FILES


def test_no_plots_removes_plots_of_an_earlier_run(tmp_path, capsys, fake_solver):
    out = tmp_path / "out"
    path = scenario_file(tmp_path)
    assert cbv(capsys, "run", str(path), "--out", str(out), *SHORT)[0] == 0
    assert PNGS <= {p.name for p in out.iterdir()}
    assert cbv(capsys, "run", str(path), "--out", str(out), "--no-plots", *SHORT)[0] == 0
    assert {p.name for p in out.iterdir()} == DATA_FILES


def test_cosim_methods_get_the_fmu_dir(tmp_path, capsys, fake_solver):
    fmus = tmp_path / "fmus"
    status, _, err = cbv(capsys, "run", str(scenario_file(tmp_path)), "--out", str(tmp_path / "o"),
                         "--fmu-dir", str(fmus), "--no-plots", *SHORT)
    assert status == 0, err
    method, kwargs = fake_solver[0]
    assert method == "implicit" and kwargs["fmu_dir"] == fmus and callable(kwargs["progress"])


# --- all or nothing --------------------------------------------------------------------

def test_failure_while_writing_leaves_nothing(tmp_path, capsys, monkeypatch, fake_solver):
    written_before_failure = []

    def broken_plot(results, path):
        written_before_failure.extend(p.name for p in path.parent.iterdir())
        raise RuntimeError("disk full while plotting")

    monkeypatch.setitem(plots.PLOTTERS, "contact.png", broken_plot)
    out = tmp_path / "out"
    status, _, err = cbv(capsys, "run", str(scenario_file(tmp_path)), "--out", str(out), *SHORT)
    assert status == 1
    assert_one_line_error(err, "disk full while plotting")
    assert "timeseries.csv" in written_before_failure  # it failed half-way, really
    assert not out.exists()
    assert list(tmp_path.iterdir()) == [tmp_path / "case.toml"]  # no staging folder left


def test_failure_keeps_an_earlier_run_intact(tmp_path, monkeypatch):
    out = tmp_path / "out"
    good = fake_results(load_scenario(None, ["simulation.stop_time=0.5"]))
    output.write_results(good, out, plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}

    bad = fake_results(load_scenario(None, ["simulation.stop_time=0.2"]))
    del bad.columns["My"]  # a solver bug: a contract column missing
    with pytest.raises(ValueError, match="My"):
        output.write_results(bad, out, plots=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


def test_a_failed_switch_puts_the_earlier_run_back(tmp_path, monkeypatch):
    results = fake_results(load_scenario(None, ["simulation.stop_time=0.2"]))
    out = tmp_path / "out"
    output.write_results(results, out, plots=False)
    before = {p.name: p.read_bytes() for p in out.iterdir()}
    real_rename = output.os.rename
    calls = []

    def flaky_rename(src, dst):
        calls.append(dst)
        if len(calls) == 2:  # the new folder into place
            raise OSError(5, "Input/output error")
        real_rename(src, dst)

    monkeypatch.setattr(output.os, "rename", flaky_rename)
    with pytest.raises(OSError):
        output.write_results(fake_results(load_scenario(None, ["vehicle.speed=7"])), out,
                             plots=False)
    assert {p.name: p.read_bytes() for p in out.iterdir()} == before
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out"]


# --- API -------------------------------------------------------------------------------

def test_api_accepts_dict_path_and_scenario(tmp_path, fake_solver):
    path = scenario_file(tmp_path, "[vehicle]\nspeed = 10\n")
    from_dict = api.run({"vehicle": {"speed": 10}})
    from_path = api.run(path)
    from_scenario = api.run(load_scenario(path))
    assert from_dict.scenario == from_path.scenario == from_scenario.scenario
    assert from_dict.scenario.vehicle.speed == 10.0
    # run() fills in what a solver may leave out
    assert from_dict.road_x is not None and from_dict.road_x[0] == -2.0
    assert from_dict.coupling["method"] == "implicit"


def test_api_validates_dicts_and_scenarios(fake_solver):
    with pytest.raises(ScenarioError, match="vehicle.speed"):
        api.run({"vehicle": {"speed": -1}})
    bad = Scenario(tire=Scenario().tire.__class__(model="X"))
    with pytest.raises(ScenarioError, match="tire.model"):
        api.run(bad)
    with pytest.raises(TypeError):
        api.run(42)
    assert fake_solver == []


def test_api_measures_wall_time_when_the_solver_does_not(monkeypatch):
    def untimed(scenario, road, **kwargs):
        results = fake_results(scenario)
        results.wall_time_s = 0.0
        results.road_x = results.road_z = None
        time.sleep(0.01)
        return results

    monkeypatch.setattr(api, "solver_for", lambda method: (untimed, False))
    monkeypatch.setattr(api, "build_road", fake_road)
    results = api.run({"simulation": {"stop_time": 0.1}})
    assert results.wall_time_s >= 0.01
    assert results.road_z is not None


def test_package_exports_are_lazy():
    code = ("import sys, cbv_cosim; "
            "heavy = [m for m in ('matplotlib', 'fmpy', 'scipy', 'numpy', 'jsonschema') "
            "if m in sys.modules]; "
            "assert not heavy, heavy; "
            "assert cbv_cosim.run is cbv_cosim.api.run; "
            "assert cbv_cosim.Scenario is cbv_cosim.scenario.Scenario; "
            "assert 'matplotlib' not in sys.modules")
    subprocess.run([sys.executable, "-c", code], check=True, timeout=60)
    assert set(cbv_cosim.__all__) == set(cbv_cosim._EXPORTS)


# --- progress, plots, bench, build ----------------------------------------------------

def test_progress_adapter():
    s = load_scenario(None, ["simulation.stop_time=1.0"])
    with ProgressBar(s, file=sys.stderr) as bar:  # not a terminal under pytest: disabled
        assert bar.bar.disable
        bar(100, {"iterations": 4})
        bar(50, {})
        assert bar.steps == 150
        assert bar.postfix({"iterations": 4, "label": "x"}) == "t = 0.150/1 s, iter/step 4"
    with ProgressBar(s, enabled=False) as bar:
        assert bar.bar.disable


def test_plots_are_fast_and_readable(tmp_path):
    results = fake_results(Scenario())  # 5001 points, as PT1
    results.road_x, results.road_z = fake_road(results.scenario).x, fake_road(results.scenario).z
    plots.write_plots(results, tmp_path)  # the first figure pays matplotlib's start-up
    for name, plot in plots.PLOTTERS.items():
        start = time.perf_counter()
        plot(results, tmp_path / name)
        elapsed = time.perf_counter() - start
        assert elapsed < 1.5, f"{name} took {elapsed:.2f} s"  # ~0.25 s; generous for slow machines
        assert (tmp_path / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_road_psd_units():
    """Welch on white noise of variance s^2 sampled every dx: G = 2 s^2 dx in m^3 per
    (cycle/m), and the PSD integrates over n in cycle/m back to the variance."""
    rng = np.random.default_rng(1)
    dx, sigma = 1e-3, 4e-3
    x = dx * np.arange(200_000)
    z = sigma * rng.standard_normal(x.size)
    n, G = plots.road_psd(x, z)
    assert n[-1] == pytest.approx(0.5 / dx, rel=1e-3)  # Nyquist, cycle/m
    assert np.mean(G) == pytest.approx(2.0 * sigma**2 * dx, rel=0.05)  # one-sided, flat
    assert np.sum(G) * (n[1] - n[0]) == pytest.approx(sigma**2, rel=0.05)


def test_bench_sections_print_tables(capsys, monkeypatch):
    def fake_section():
        return bench.Table("Fake", [bench.Row("fast thing", 0.01, 0.2),
                                    bench.Row("slow thing", 2.0, 1.0),
                                    bench.Row("missing thing", None, 1.0, note="n/a: no module")])

    monkeypatch.setattr(bench, "SECTIONS", [fake_section])
    status, out, err = cbv(capsys, "bench")
    assert status == 0, err
    assert "Fake" in out and "ok" in out and "OVER TARGET" in out and "no module" in out


def test_bench_defaults_are_pt1():
    s = bench.pt1_scenario("monolithic")
    assert s.coupling.method == "monolithic"
    assert (s.road.type, s.road.road_class, s.vehicle.speed, s.simulation.dt) == (
        "iso8608", "A", 5.0, 1e-3)
    assert (s.tire.model, s.tire.n_springs) == ("RNMST", 250)


def test_build_writes_the_fmus_and_the_system_files(tmp_path, capsys):
    out_dir = tmp_path / "fmus"
    status, out, err = cbv(capsys, "build", "--out", str(out_dir))
    assert status == 0, err
    names = {"VehicleTire.fmu", "Bridge.fmu", "CBV.ssp", "OspSystemStructure.xml", "road.csv"}
    assert names <= {p.name for p in out_dir.iterdir()}
    for name in names:
        assert name in out
    with zipfile.ZipFile(out_dir / "CBV.ssp") as ssp:
        packed = set(ssp.namelist())
    assert {"SystemStructure.ssd", "resources/VehicleTire.fmu", "resources/Bridge.fmu"} <= packed
