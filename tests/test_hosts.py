"""The FMUs in hosts that are not Python: a plain C host and the ecos engine.

Both run in subprocesses with no ``LD_PRELOAD`` and no ``PYTHONPATH``: the FMUs'
native layer (``fmus/common/python_host.c``) loads libpython and starts the
interpreter that built them. Each run is compared with the master's explicit
Jacobi coupling (``solve_cosim``), the algorithm these hosts run.
"""

from __future__ import annotations

import csv
import importlib.util
import os
import shutil
import signal
import stat
import subprocess
import sys
import time
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

from cbv_cosim.fmu_build.builder import native_limitation
from cbv_cosim.fmu_build.native import symbol_offset
from cbv_cosim.interop.system_files import ROAD_FILE, SSP_FILE, write_system_files
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.cosim.master import solve_cosim
from cbv_cosim.system import coupled_system
from cbv_cosim.vehicle_tire.road import read_road_csv

HERE = Path(__file__).resolve().parent
STOP, DT = 1.0, 1e-3
# Same FMUs, same algorithm, same order of floating-point operations: the C host
# must agree to rounding (measured: bit for bit).
AGREE = 1e-12
RECORDED = {"u_t": ("vehicle", "u_t"), "u_v": ("vehicle", "u_v"), "Fz": ("vehicle", "tire.Fz"),
            "w_mid": ("bridge", "sensor.w"), "a_mid": ("bridge", "sensor.a")}

needs_layer = pytest.mark.skipif(bool(native_limitation()), reason=native_limitation() or "-")


def _scenario() -> Scenario:
    s = Scenario()
    return replace(s, simulation=replace(s.simulation, dt=DT, stop_time=STOP),
                   coupling=replace(s.coupling, method="explicit", scheme="jacobi"))


def _bare_env() -> dict[str, str]:
    """The environment of a user's shell: nothing that helps the FMU find Python."""
    env = dict(os.environ)
    for name in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV"):
        env.pop(name, None)
    return env


def _signalled(run: subprocess.CompletedProcess) -> bool:
    return run.returncode < 0 or run.returncode >= 128


@pytest.fixture(scope="module")
def system_dir(fmu_dir, tmp_path_factory) -> Path:
    out = tmp_path_factory.mktemp("hosts")
    for name in ("VehicleTire.fmu", "Bridge.fmu"):
        shutil.copy2(Path(fmu_dir) / name, out / name)
    write_system_files(out)
    return out


@pytest.fixture(scope="module")
def master(system_dir):
    return solve_cosim(_scenario(), read_road_csv(system_dir / ROAD_FILE), fmu_dir=system_dir)


@pytest.fixture(scope="module")
def c_host(tmp_path_factory) -> Path:
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the host")
    host = tmp_path_factory.mktemp("c_host") / "fmi2_host"
    subprocess.run([compiler, "-O1", "-Wall", "-Werror", "-o", str(host),
                    str(HERE / "fmi2_host.c"), "-ldl"], check=True, capture_output=True)
    return host


@pytest.fixture(scope="module")
def host_config(system_dir, tmp_path_factory) -> Path:
    """The pair, unpacked, with the system's parameters and connections."""
    work = tmp_path_factory.mktemp("c_host_run")
    system = coupled_system(_scenario(), str(system_dir / ROAD_FILE))
    parameters = system.parameters()
    lines, variables = [], {}
    for instance, model in (("vehicle", "VehicleTire"), ("bridge", "Bridge")):
        with zipfile.ZipFile(system_dir / f"{model}.fmu") as fmu:
            fmu.extractall(work / instance)
        description = read_model_description(str(work / instance / "modelDescription.xml"))
        variables[instance] = {v.name: v for v in description.modelVariables}
        lines.append(f"fmu {instance} {work / instance} {model} {description.guid}")
    for instance, values in parameters.items():
        for name, value in values.items():
            v = variables[instance][name]
            kind = {"Real": "R", "Integer": "I", "String": "S"}[v.type]
            text = repr(value) if kind == "R" else str(value)
            lines.append(f"param {instance} {kind} {v.valueReference} {text}")
    for c in system.connections:
        lines.append(f"link {c.source} {variables[c.source][c.output].valueReference} "
                     f"{c.target} {variables[c.target][c.input].valueReference}")
    for instance, name in RECORDED.values():
        lines.append(f"record {instance} {variables[instance][name].valueReference}")
    config = work / "system.txt"
    config.write_text("\n".join(lines) + "\n")
    return config


def _run_host(host: Path, config: Path, *extra: str, env=None) -> subprocess.CompletedProcess:
    return subprocess.run([str(host), str(config), repr(STOP), repr(DT), *extra],
                          env=_bare_env() if env is None else env, capture_output=True,
                          text=True, timeout=300)


def _check_against_master(stdout: str, master) -> None:
    table = np.loadtxt(stdout.splitlines())
    assert table.shape == (round(STOP / DT), 1 + len(RECORDED))
    np.testing.assert_allclose(table[:, 0], master["t"][1:], rtol=0, atol=1e-12)
    for j, name in enumerate(RECORDED, start=1):
        reference = master[name][1:]
        error = np.max(np.abs(table[:, j] - reference)) / np.max(np.abs(reference))
        assert error <= AGREE, (name, error)


@needs_layer
def test_a_plain_c_host_runs_the_pair_without_preload(c_host, host_config, master):
    run = _run_host(c_host, host_config)
    assert run.returncode == 0, run.stderr[-2000:]
    _check_against_master(run.stdout, master)


@needs_layer
def test_fifty_load_instantiate_free_cycles_then_a_run(c_host, host_config, master):
    run = _run_host(c_host, host_config, "50")
    assert run.returncode == 0, run.stderr[-2000:]
    _check_against_master(run.stdout, master)
    # Resident memory after the first cycle and after the fiftieth: measured
    # 0.3 MiB apart. An instance that is not freed costs about 0.17 MiB (the
    # vehicle's), so a leak of one per cycle would show as 8 MiB or more.
    before, after = (int(x) for x in run.stderr.split("rss_kib")[1].split()[:2])
    assert after - before < 4 * 1024, (before, after)


@needs_layer
def test_a_host_whose_python_cannot_import_numpy_survives(c_host, host_config, tmp_path):
    broken = tmp_path / "site" / "numpy"
    broken.mkdir(parents=True)
    (broken / "__init__.py").write_text('raise ImportError("numpy broken for this test")\n')
    env = {**_bare_env(), "PYTHONPATH": str(broken.parent)}
    run = _run_host(c_host, host_config, env=env)
    assert not _signalled(run), run
    assert run.returncode == 3, run  # the host's own exit for a failed fmi2Instantiate
    logged = [line for line in run.stderr.splitlines() if "status 3" in line]
    assert len(logged) == 1, run.stderr
    assert "numpy cannot be imported" in logged[0]
    assert "numpy broken for this test" in logged[0]
    assert "host: fmi2Instantiate failed for vehicle" in run.stderr


@needs_layer
def test_a_missing_fmu_binary_is_an_error_status_not_a_crash(c_host, host_config, tmp_path):
    config = host_config.read_text()
    vehicle_dir = config.split("\n")[0].split()[2]
    copy = tmp_path / "vehicle"
    shutil.copytree(vehicle_dir, copy)
    (copy / "binaries" / "linux64" / "VehicleTire.pythonfmu.so").unlink()
    patched = tmp_path / "system.txt"
    patched.write_text(config.replace(vehicle_dir, str(copy), 1))
    run = _run_host(c_host, patched)
    assert run.returncode == 3, run
    assert "cannot load the FMU's runtime" in run.stderr


@needs_layer
def test_the_layer_finds_pythonfmus_finalizer_in_the_symbol_table(system_dir):
    nm = shutil.which("nm")
    if nm is None:
        pytest.skip("no nm to compare with")
    with zipfile.ZipFile(system_dir / "VehicleTire.fmu") as fmu:
        runtime = fmu.read("binaries/linux64/VehicleTire.pythonfmu.so")
    path = system_dir / "runtime.so"
    path.write_bytes(runtime)
    listed = subprocess.run([nm, str(path)], capture_output=True, text=True, check=True).stdout
    address = next(int(line.split()[0], 16) for line in listed.splitlines()
                   if line.endswith(" finalizePythonInterpreter"))
    assert symbol_offset(runtime, "finalizePythonInterpreter") == address
    with pytest.raises(RuntimeError, match="no function"):
        symbol_offset(runtime, "no_such_function")


@needs_layer
def test_the_model_description_says_what_the_fmu_needs(system_dir):
    for name in ("VehicleTire.fmu", "Bridge.fmu"):
        text = read_model_description(str(system_dir / name)).description
        assert "numpy" in text and sys.executable in text, text


# --- ecos --------------------------------------------------------------------------------

def _ecos(tmp_path: Path) -> tuple[Path, dict[str, str]]:
    """The ecos program of ecospy, runnable, and the environment it needs."""
    # Found, not imported: importing ecospy loads its library, which needs TBB.
    spec = importlib.util.find_spec("ecospy")
    if spec is None or not spec.submodule_search_locations:
        pytest.skip("ecospy is not installed (pip install 'cbv-cosim[test]')")
    binaries = Path(next(iter(spec.submodule_search_locations))) / "binaries"
    program = tmp_path / "ecos"
    shutil.copy2(binaries / "ecos", program)  # the wheel does not keep its mode bits
    program.chmod(program.stat().st_mode | stat.S_IXUSR)
    # ecos links Intel TBB, which the PyPI package tbb installs into <prefix>/lib.
    env = {**_bare_env(), "LD_LIBRARY_PATH": os.path.join(sys.prefix, "lib")}
    return program, env


def _read_ecos_csv(path: Path) -> dict[str, np.ndarray]:
    with path.open(newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    names = [h.split("[")[0] for h in rows[0]]
    columns: dict[str, list[float]] = {name: [] for name in names}
    for row in rows[1:]:
        for name, text in zip(names, row, strict=True):
            try:
                columns[name].append(float(text))
            except ValueError:  # String variables
                columns[name].append(np.nan)
    return {name: np.array(values) for name, values in columns.items()}


@needs_layer
def test_ecos_runs_the_ssp_file_as_written(system_dir, master, tmp_path):
    program, env = _ecos(tmp_path)
    ssp = system_dir / SSP_FILE
    for attempt in range(5):
        work = tmp_path / f"run{attempt}"
        work.mkdir()
        run = subprocess.run([str(program), "simulate", "--path", str(ssp), "--stepSize",
                              repr(DT), "--stopTime", repr(STOP)], cwd=work, env=env,
                             capture_output=True, text=True, timeout=300)
        assert run.returncode == 0, (attempt, run.returncode, run.stdout[-2000:], run.stderr)
        result = _read_ecos_csv(work / "CBV.csv")
        # ecos writes the values at t = 0, dt, ..., STOP - dt with six decimals.
        n = round(STOP / DT)
        np.testing.assert_allclose(result["time"], master["t"][:n], rtol=0, atol=1e-9)
        for name, (instance, variable) in RECORDED.items():
            printed = result[f"{instance}::{variable}"]
            np.testing.assert_allclose(printed, master[name][:n], rtol=1e-12, atol=5.0001e-7,
                                       err_msg=f"run {attempt}: {name}")
        assert np.max(np.abs(result["bridge::sensor.w"])) > 0.03  # the loaded bridge


@needs_layer
def test_signals_reach_the_host_not_the_embedded_python(c_host, host_config):
    # The interpreter is started without Python's signal handlers: SIGTERM ends the
    # C host as it would without the FMU, not as a KeyboardInterrupt in its code.
    process = subprocess.Popen([str(c_host), str(host_config), "4.0", "1e-4"],
                               env=_bare_env(), stdout=subprocess.DEVNULL,
                               stderr=subprocess.PIPE, text=True)
    try:
        time.sleep(1.5)  # 40000 steps: some 20 s
        process.send_signal(signal.SIGTERM)
        _, err = process.communicate(timeout=60)
    finally:
        process.kill()
    assert process.returncode == -signal.SIGTERM, err
    assert "KeyboardInterrupt" not in err and "Traceback" not in err


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the layer is Linux's")
def test_without_a_compiler_the_fmus_are_plain_and_the_build_says_so(tmp_path):
    import pythonfmu

    out = tmp_path / "fmus"
    env = {**os.environ, "CC": str(tmp_path / "no-such-cc")}
    run = subprocess.run([sys.executable, "-m", "cbv_cosim", "build", "--out", str(out)],
                         env=env, capture_output=True, text=True, timeout=300)
    assert run.returncode == 0, run.stderr
    assert run.stderr.splitlines() == [
        f"cbv build: note: no C compiler ({tmp_path / 'no-such-cc'}): the FMUs run in Python "
        "hosts only; a C/C++ host must preload libpython (docs/interop.md)"]
    plain = (Path(pythonfmu.__file__).parent / "resources" / "binaries" / "linux64"
             / "libpythonfmu-export.so").read_bytes()
    for model in ("VehicleTire", "Bridge"):
        with zipfile.ZipFile(out / f"{model}.fmu") as fmu:
            assert fmu.read(f"binaries/linux64/{model}.so") == plain
            assert f"binaries/linux64/{model}.pythonfmu.so" not in fmu.namelist()
        assert "Runs its model" not in read_model_description(str(out / f"{model}.fmu")).description
