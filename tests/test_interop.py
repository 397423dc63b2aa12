"""The FMU pair in other tools, each loading the shipped system file (docs/interop.md).

fmpy's SSP simulator runs ``CBV.ssp``; libcosim (the Open Simulation Platform's
co-simulation library, through libcosimpy) runs ``OspSystemStructure.xml`` and
``CBV.ssp``; a C program runs the OSP file through libcosimc. All of them are
explicit Jacobi schemes: both FMUs step at once on the other's outputs of the
previous communication point, as the master's ``coupling.method = "explicit"``,
``coupling.scheme = "jacobi"`` does. Where the coupling data start decides the rest:

- libcosim's fixedStep algorithm exchanges the outputs it reads in Initialization
  Mode (the FMUs compute them on request, FMI 2.0's InitialUnknowns), so the bridge
  is initialized under the vehicle's load, then the outputs after initialization:
  the master's start exactly. It is compared with ``solve_cosim``, to 1e-9.
- fmpy's ``simulate_ssp`` initializes each FMU on its own (the bridge unloaded) and
  sets every connector to 0 before the first step, which therefore carries no
  load. It is compared with the master's own Jacobi step
  (:class:`~cbv_cosim.solvers.cosim.schemes.Jacobi` on
  :class:`~cbv_cosim.solvers.cosim.coupled.Coupled`) started
  from zero coupling data, to 1e-9, and differs from ``solve_cosim`` by a few 1e-5.

Both are compared with the monolithic solution too: an explicit scheme misses it
by the coupling error of the step, the same for all three.
"""

from __future__ import annotations

import io
import os
import re
import shutil
import subprocess
import tempfile
import zipfile
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description

# isort: split
from cbv_cosim.fmu_build.builder import native_limitation
from cbv_cosim.interop.fmpy_ssp import ssp_parameter_set, string_parameters
from cbv_cosim.interop.system_files import OSP_FILE, ROAD_FILE, SSP_FILE, write_system_files
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.cosim.coupled import Coupled
from cbv_cosim.solvers.cosim.fmu_runner import FmuRunner
from cbv_cosim.solvers.cosim.master import _records, solve_cosim
from cbv_cosim.solvers.cosim.schemes import Jacobi
from cbv_cosim.solvers.monolithic import solve_monolithic
from cbv_cosim.system import System, coupled_system
from cbv_cosim.vehicle_tire.road import read_road_csv

ROOT = Path(__file__).resolve().parents[1]
DOCS = ROOT / "docs" / "interop.md"

STOP, DT = 1.0, 1e-3  # the 1 s PT1 case at the paper's step
AGREE = 1e-9  # same algorithm, same FMUs: agreement to rounding

# Result column -> (instance, FMU variable).
COMPARED = {
    "u_v": ("vehicle", "u_v"), "u_t": ("vehicle", "u_t"), "a_v": ("vehicle", "a_v"),
    "Fz": ("vehicle", "tire.Fz"), "w_mid": ("bridge", "sensor.w"),
    "a_mid": ("bridge", "sensor.a"),
}
# Explicit Jacobi at dt = 1 ms against the monolithic solution over the first
# second (max |error| / max |monolithic|): measured 0.0076, 0.025, 0.44, 0.27,
# 0.0045, 0.91. Coupling error, not a tolerance: the bounds only catch a change.
EXPLICIT_ERROR = {"u_v": 0.01, "u_t": 0.03, "a_v": 0.5, "Fz": 0.3, "w_mid": 0.006,
                  "a_mid": 1.0}


def _scenario() -> Scenario:
    """The paper's PT1 case (the system files' parameters), 1 s, explicit Jacobi."""
    s = Scenario()
    return replace(
        s,
        simulation=replace(s.simulation, dt=DT, stop_time=STOP),
        coupling=replace(s.coupling, method="explicit", scheme="jacobi"),
    )


def _rel(a, b) -> float:
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))) / np.max(np.abs(b)))


# --- the shipped files and the references -------------------------------------------------

@pytest.fixture(scope="module")
def system_dir(fmu_dir, tmp_path_factory) -> Path:
    """The FMUs with their system files, as ``cbv build`` leaves them."""
    out = tmp_path_factory.mktemp("system")
    for name in ("VehicleTire.fmu", "Bridge.fmu"):
        shutil.copy2(Path(fmu_dir) / name, out / name)
    written = write_system_files(out)
    assert set(written) == {"ssp", "osp", "road"}
    return out


@pytest.fixture(scope="module")
def road(system_dir):
    return read_road_csv(system_dir / ROAD_FILE)


@pytest.fixture(scope="module")
def master(system_dir, road):
    return solve_cosim(_scenario(), road, fmu_dir=system_dir)


@pytest.fixture(scope="module")
def monolithic(road):
    return solve_monolithic(_scenario(), road)


def jacobi_from_zero(scenario: Scenario, system: System, fmu_dir: Path,
                     work: Path) -> dict[str, np.ndarray]:
    """The master's explicit Jacobi step started as fmpy's ``simulate_ssp`` starts:
    each FMU initialized on its own, every coupling value 0 for the first step.
    Columns (the master's names) at t = dt, 2 dt, ..., as the master's."""
    runners = {i.name: FmuRunner(fmu_dir / f"{i.model}.fmu", i.name, work / i.name)
               for i in system}
    try:
        c = Coupled(system, runners)
        for instance in system:
            runner = runners[instance.name]
            runner.setup(0.0, scenario.stop_time)  # the stop time only bounds the road check
            runner.set_parameters(instance.parameters)
            runner.enter_initialization()
            runner.exit_initialization()
        scheme = Jacobi()
        x = np.zeros_like(scheme.initial(c))
        reads, names = [], ["t"]
        for instance in system:
            reals, integers = _records(system, instance)
            runner = runners[instance.name]
            reads.append((runner, runner.signals(list(reals)),
                          runner.integer_signals(list(integers)) if integers else None))
            names += [*reals.values(), *integers.values()]
        dt = scenario.simulation.dt
        rows = []
        for n in range(scenario.n_steps):
            x = scheme.evaluate(c, n * dt, dt, x)
            row = [(n + 1) * dt]
            for runner, real, integer in reads:
                row += list(runner.read(real))
                if integer is not None:
                    row += list(runner.read_integers(integer))
            rows.append(row)
    finally:
        for runner in runners.values():
            runner.close()
    table = np.array(rows, dtype=float)
    return {name: table[:, j] for j, name in enumerate(names)}


def _check_coupling_error(result, master, monolithic) -> None:
    """``result`` (columns at t = dt..STOP) misses the monolithic solution by the
    master's explicit-coupling error, to the start-up difference."""
    for name in COMPARED:
        coupling_error = _rel(master[name][1:], monolithic[name][1:])
        assert coupling_error < EXPLICIT_ERROR[name], name
        assert _rel(result[name], monolithic[name][1:]) <= 1.01 * coupling_error, name


# --- the SSP package ----------------------------------------------------------------------

def test_ssp_package_is_valid_and_complete(system_dir, road):
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    ssp = system_dir / SSP_FILE
    ssd = read_ssd(str(ssp), validate=True)  # SSP 1.0 schemas, the .ssv files included
    components = {c.name: c for c in find_components(ssd.system)}
    assert {n: c.source for n, c in components.items()} == {
        "vehicle": "resources/VehicleTire.fmu", "bridge": "resources/Bridge.fmu"}
    connected = {(a.parent.name, a.name, b.parent.name, b.name)
                 for a, b in get_connections(ssd.system)}
    system = coupled_system(Scenario(), str(system_dir / ROAD_FILE))
    assert connected == {(c.source, c.output, c.target, c.input) for c in system.connections}
    expected = system.parameters()
    given = {p.name: p.value for p in ssp_parameter_set(ssp).parameters}
    assert given == {f"{i}.{k}": (repr(v) if isinstance(v, float) else str(v))
                     for i, values in expected.items() for k, v in values.items()}
    with zipfile.ZipFile(ssp) as zf:
        names = set(zf.namelist())
        assert {"SystemStructure.ssd", "resources/VehicleTire.fmu", "resources/Bridge.fmu",
                "resources/vehicle.ssv", "resources/bridge.ssv", f"resources/{ROAD_FILE}"} <= names
        assert zf.read(f"resources/{ROAD_FILE}") == (system_dir / ROAD_FILE).read_bytes()
        for instance, model in (("vehicle", "VehicleTire"), ("bridge", "Bridge")):
            _check_configured(zf.read(f"resources/{model}.fmu"), system_dir / f"{model}.fmu",
                              expected[instance])
    paper = road_for_scenario(Scenario())  # PT1: ISO 8608 class A, seed 0
    np.testing.assert_array_equal(road.x, paper.x)
    np.testing.assert_array_equal(road.z, paper.z)


def _check_configured(configured: bytes, original: Path, values: dict) -> None:
    """The SSP's FMU is the built one but for its model description, whose
    parameter start values are the system's (and whose GUID is its own)."""
    with zipfile.ZipFile(io.BytesIO(configured)) as copy, zipfile.ZipFile(original) as built:
        assert copy.namelist() == [*built.namelist(), "resources/modelDescription.xml"]
        for name in built.namelist():
            if name != "modelDescription.xml":
                assert copy.read(name) == built.read(name), name
        assert copy.read("resources/modelDescription.xml") == copy.read("modelDescription.xml")
        (tmp := Path(tempfile.mkdtemp()) / "copy.fmu").write_bytes(configured)
    copy_md, built_md = read_model_description(str(tmp)), read_model_description(str(original))
    assert copy_md.guid != built_md.guid
    starts = {v.name: v.start for v in copy_md.modelVariables if v.causality == "parameter"}
    for name, value in values.items():
        assert starts[name] == (repr(value) if isinstance(value, float) else str(value)), name
    others = {v.name: v.start for v in built_md.modelVariables if v.name not in values}
    assert {n: v.start for n, v in ((v.name, v) for v in copy_md.modelVariables)
            if n in others} == others


def test_a_configured_fmu_starts_from_its_model_description(system_dir, tmp_path):
    # No parameter is set: the FMU takes the system's values from its own description.
    from fmpy import simulate_fmu

    with zipfile.ZipFile(system_dir / SSP_FILE) as zf:
        (tmp_path / "VehicleTire.fmu").write_bytes(zf.read("resources/VehicleTire.fmu"))
    configured = simulate_fmu(str(tmp_path / "VehicleTire.fmu"), stop_time=0.2,
                              output_interval=DT, output=["tire.Fz"])
    plain = simulate_fmu(str(system_dir / "VehicleTire.fmu"), stop_time=0.2,
                         output_interval=DT, output=["tire.Fz"])
    given = simulate_fmu(str(system_dir / "VehicleTire.fmu"), stop_time=0.2,
                         output_interval=DT, output=["tire.Fz"],
                         start_values={"road_file": str(system_dir / ROAD_FILE)})
    np.testing.assert_array_equal(configured["tire.Fz"], given["tire.Fz"])
    assert np.ptp(plain["tire.Fz"]) < 1.0 < np.ptp(configured["tire.Fz"])  # flat vs rough


def test_fmpy_rejects_an_invalid_ssd(system_dir, tmp_path):
    from fmpy.ssp.ssd import read_ssd

    broken = tmp_path / "broken.ssp"
    with zipfile.ZipFile(system_dir / SSP_FILE) as src, zipfile.ZipFile(broken, "w") as dst:
        for item in src.infolist():
            data = src.read(item.filename)
            if item.filename == "SystemStructure.ssd":
                data = data.replace(b'kind="input"', b'kind="sideways"', 1)
            dst.writestr(item, data)
    with pytest.raises(Exception, match="Failed to validate"):
        read_ssd(str(broken), validate=True)


def test_system_files_follow_the_scenario_and_a_given_road(fmu_dir, tmp_path):
    for name in ("VehicleTire.fmu", "Bridge.fmu"):
        shutil.copy2(Path(fmu_dir) / name, tmp_path / name)
    flat = replace(Scenario(), road=replace(Scenario().road, type="flat"))
    written = write_system_files(tmp_path, scenario=flat)
    assert "road" not in written and not (tmp_path / ROAD_FILE).exists()
    values = {p.name: p.value for p in ssp_parameter_set(written["ssp"]).parameters}
    assert values["vehicle.road_file"] == ""
    measured = tmp_path / "measured.csv"
    measured.write_text("x,z\n-2,0\n30,0.001\n")
    written = write_system_files(tmp_path, road_file=measured)
    assert written["road"].read_bytes() == measured.read_bytes()
    values = {p.name: p.value for p in ssp_parameter_set(written["ssp"]).parameters}
    assert values["vehicle.road_file"] == str(tmp_path.resolve() / ROAD_FILE)


# --- fmpy -----------------------------------------------------------------------------------

def _fmpy_run(ssp: Path):
    from fmpy.ssp.simulation import simulate_ssp

    with string_parameters():
        return simulate_ssp(str(ssp), stop_time=STOP, step_size=DT,
                            parameter_set=ssp_parameter_set(ssp))


def test_fmpy_simulate_ssp_needs_no_help(system_dir, tmp_path):
    # The FMUs inside carry the system's parameters: fmpy as it is gives the run
    # that our parameter set and String support give.
    from fmpy.ssp.simulation import simulate_ssp

    bare = simulate_ssp(str(system_dir / SSP_FILE), stop_time=STOP, step_size=DT)
    helped = _fmpy_run(system_dir / SSP_FILE)
    for _, (instance, variable) in COMPARED.items():
        name = f"{instance}.{variable}"
        np.testing.assert_array_equal(bare[name], helped[name], err_msg=name)


def test_fmpy_simulate_ssp_is_jacobi_from_zero_coupling_data(system_dir, master, monolithic,
                                                              tmp_path):
    result = _fmpy_run(system_dir / SSP_FILE)
    # Row k holds the values at the end of the step that starts at result["time"][k].
    np.testing.assert_allclose(result["time"] + DT, master["t"][1:], rtol=0, atol=1e-12)
    columns = {name: result[f"{i}.{v}"] for name, (i, v) in COMPARED.items()}
    s = _scenario()
    reference = jacobi_from_zero(s, coupled_system(s, str(system_dir / ROAD_FILE)), system_dir,
                                 tmp_path)
    for name in COMPARED:
        assert _rel(columns[name], reference[name]) <= AGREE, name
    # The unloaded first step, against the master's start: measured 2.6e-5 and 3.2e-5.
    startup = {name: _rel(columns[name], master[name][1:]) for name in COMPARED}
    assert startup["u_t"] < 1e-4 and startup["w_mid"] < 1e-4, startup
    _check_coupling_error(columns, master, monolithic)


# --- libcosim (Open Simulation Platform) --------------------------------------------------

def _libcosim():
    """libcosimpy's modules, or a skip naming why they cannot be used here."""
    pytest.importorskip("libcosimpy", reason="libcosimpy is not installed (pip install "
                                             "'cbv-cosim[interop]')")
    try:
        from libcosimpy.CosimExecution import CosimExecution
        from libcosimpy.CosimLogging import CosimLogLevel, log_output_level
        from libcosimpy.CosimObserver import CosimObserver
    except OSError as exc:  # libcosimc.so itself could not be loaded
        pytest.skip(f"libcosimc cannot be loaded on this platform: {exc}")
    log_output_level(CosimLogLevel.ERROR)
    return CosimExecution, CosimObserver


def _libcosim_run(execution, observer_class, n_steps: int) -> dict[str, np.ndarray]:
    """Step a libcosim execution; the COMPARED columns at every communication point."""
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in index.items()}
    observer = observer_class.create_last_value()
    execution.add_observer(observer)
    wanted = [(index[i], refs[i][v]) for i, v in COMPARED.values()]
    rows = []
    for _ in range(n_steps):
        assert execution.step(), execution.status()
        rows.append([observer.last_real_values(i, [vr])[0] for i, vr in wanted])
    table = np.array(rows)
    return {name: table[:, j] for j, name in enumerate(COMPARED)}


@pytest.mark.parametrize("system_file", [OSP_FILE, SSP_FILE])
def test_libcosim_fixed_step_is_the_master_explicit_jacobi(system_dir, system_file, master,
                                                           monolithic):
    CosimExecution, CosimObserver = _libcosim()
    path = str(system_dir / system_file)
    if system_file == OSP_FILE:
        execution = CosimExecution.from_osp_config_file(path)  # validated against its XSD
    else:
        execution = CosimExecution.from_ssp_file(path)
    result = _libcosim_run(execution, CosimObserver, _scenario().n_steps)
    assert execution.status().current_time == round(STOP * 1e9)
    for name in COMPARED:
        assert _rel(result[name], master[name][1:]) <= AGREE, name
    _check_coupling_error(result, master, monolithic)


def test_libcosim_refuses_an_invalid_osp_file(system_dir, tmp_path):
    CosimExecution, _ = _libcosim()
    broken = tmp_path / OSP_FILE
    text = (system_dir / OSP_FILE).read_text()
    broken.write_text(text.replace("<BaseStepSize>", "<StepSize>", 1)
                      .replace("</BaseStepSize>", "</StepSize>", 1))
    with pytest.raises(AssertionError, match="Unable to create execution"):
        CosimExecution.from_osp_config_file(str(broken))


def test_fmus_give_their_outputs_in_initialization_mode(system_dir, tmp_path):
    # What makes libcosim start as the master: the vehicle's load is there to pass on
    # before the bridge leaves Initialization Mode.
    runner = FmuRunner(system_dir / "VehicleTire.fmu", "probe", tmp_path / "probe")
    try:
        runner.setup(0.0, STOP)
        runner.set_parameters(coupled_system(_scenario(), str(system_dir / ROAD_FILE))
                              .instance("vehicle").parameters)
        runner.enter_initialization()
        signals = runner.signals(["contact.Fz", "tire.Fz", "u_t"])
        provisional = runner.read(signals)
        runner.exit_initialization()
        np.testing.assert_array_equal(provisional, runner.read(signals))
        assert provisional[1] > 0.0
    finally:
        runner.close()


# --- a C host -----------------------------------------------------------------------------

C_HOST = r"""
#include <stdbool.h>
#include <stdint.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>
/* The few libcosimc functions used (libcosimc's cosim.h). */
typedef struct cosim_execution_s cosim_execution;
typedef struct cosim_observer_s cosim_observer;
typedef struct { char name[1024]; int index; } cosim_slave_info;
cosim_execution* cosim_osp_config_execution_create(const char*, bool, int64_t);
int cosim_execution_simulate_until(cosim_execution*, int64_t);
size_t cosim_execution_get_num_slaves(cosim_execution*);
int cosim_execution_get_slave_infos(cosim_execution*, cosim_slave_info*, size_t);
cosim_observer* cosim_last_value_observer_create(void);
int cosim_execution_add_observer(cosim_execution*, cosim_observer*);
int cosim_observer_slave_get_real(cosim_observer*, int, const uint32_t*, size_t, double*);
const char* cosim_last_error_message(void);

/* host OSP_FILE STOP_TIME INSTANCE VALUE_REFERENCE: the variable's value at STOP_TIME. */
int main(int argc, char** argv)
{
    cosim_execution* execution = cosim_osp_config_execution_create(argv[1], false, 0);
    if (!execution) { fprintf(stderr, "%s\n", cosim_last_error_message()); return 1; }
    cosim_observer* observer = cosim_last_value_observer_create();
    cosim_execution_add_observer(execution, observer);
    if (cosim_execution_simulate_until(execution, (int64_t)(atof(argv[2]) * 1e9)) < 0) {
        fprintf(stderr, "%s\n", cosim_last_error_message()); return 1;
    }
    size_t n = cosim_execution_get_num_slaves(execution);
    cosim_slave_info infos[8];
    if (n > 8 || cosim_execution_get_slave_infos(execution, infos, n) < 0) return 1;
    uint32_t vr = (uint32_t)atoi(argv[4]);
    for (size_t i = 0; i < n; ++i) {
        if (strcmp(infos[i].name, argv[3]) == 0) {
            double value;
            cosim_observer_slave_get_real(observer, infos[i].index, &vr, 1, &value);
            printf("%.17g\n", value);
            return 0;
        }
    }
    fprintf(stderr, "no simulator %s\n", argv[3]);
    return 1;
}
"""


def test_a_c_host_runs_the_osp_file_through_libcosimc(system_dir, tmp_path):
    _libcosim()
    import libcosimpy

    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the host")
    if native_limitation():
        pytest.skip(native_limitation())
    libdir = Path(libcosimpy.__file__).parent / "libcosimc"
    (tmp_path / "host.c").write_text(C_HOST)
    host = tmp_path / "host"
    subprocess.run([compiler, "-o", str(host), str(tmp_path / "host.c"), f"-L{libdir}",
                    "-lcosimc", f"-Wl,-rpath,{libdir}"], check=True, capture_output=True)
    refs = {v.name: v.valueReference
            for v in read_model_description(str(system_dir / "VehicleTire.fmu")).modelVariables}
    args = [str(host), str(system_dir / OSP_FILE), repr(STOP), "vehicle", str(refs["u_t"])]
    # Nothing that helps the FMU find Python: its native layer does that.
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    run = subprocess.run(args, env=env, capture_output=True, text=True, timeout=120)
    assert run.returncode == 0, run.stdout + run.stderr
    CosimExecution, CosimObserver = _libcosim()
    in_python = _libcosim_run(CosimExecution.from_osp_config_file(str(system_dir / OSP_FILE)),
                              CosimObserver, _scenario().n_steps)
    assert float(run.stdout.split()[-1]) == pytest.approx(in_python["u_t"][-1], rel=1e-12)


# --- the documentation ----------------------------------------------------------------------

def _examples() -> list[tuple[str, str]]:
    text = DOCS.read_text(encoding="utf-8")
    return re.findall(r"<!-- example:(\S+) -->\s*```python\n(.*?)```", text, re.S)


def test_the_documented_commands_run(system_dir, tmp_path, monkeypatch):
    # The examples use build/fmus, where `cbv build` writes the FMUs and system files.
    (tmp_path / "build").mkdir()
    (tmp_path / "build" / "fmus").symlink_to(system_dir, target_is_directory=True)
    monkeypatch.chdir(tmp_path)
    examples = _examples()
    assert {name for name, _ in examples} >= {"fmpy-fmu", "fmpy-ssp", "libcosim"}
    namespace = {"__name__": "__interop_docs__"}
    for name, code in examples:
        if name == "libcosim":
            _libcosim()
        exec(compile(code, f"docs/interop.md (example:{name})", "exec"), namespace)
