"""Traffic in other tools: the system files of three vehicles on a bridge with three
contact points (docs/interop.md, "Traffic"), run by libcosim and fmpy, against the
master's explicit Jacobi on the same FMUs.

The start conventions are those of tests/test_interop.py: libcosim initializes the
bridge under the vehicles' loads, as the master does, and is compared with
``cbv_cosim.run`` (``coupling.method = "explicit"``, ``scheme = "jacobi"``); fmpy's
``simulate_ssp`` starts from zero coupling data and is compared with the master's
Jacobi step started so (:func:`test_interop.jacobi_from_zero`). Every Real output the
master records, of the bridge and of each vehicle, agrees to 1e-9 of its largest
magnitude; the springs in contact agree exactly. ecos, which starts as libcosim
does, agrees with the master to the six decimals of its CSV.
"""

from __future__ import annotations

import csv
import io
import subprocess
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import read_model_description
from fmpy.validation import validate_fmu

# isort: split
from test_hosts import _ecos, needs_layer
from test_interop import _check_configured, _libcosim, jacobi_from_zero

from cbv_cosim.api import run
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.interop.fmpy_ssp import ssp_parameter_set, string_parameters
from cbv_cosim.interop.system_files import OSP_FILE, SSP_FILE, write_system_files
from cbv_cosim.roughness import vehicle_roads
from cbv_cosim.scenario import scenario_from_dict
from cbv_cosim.solvers.cosim.master import _records
from cbv_cosim.system import coupled_system
from cbv_cosim.vehicle_tire.road import read_road_csv

STOP, DT = 0.4, 1e-3
AGREE = 1e-9
VEHICLES = ("v1", "v2", "v3")

# NSST, NMST 25 and RNMST 50; the NMST one right to left on a lane of its own (another
# seed), the other two on the first lane.
TRAFFIC = {
    "road": {"type": "iso8608", "seed": 5},
    "simulation": {"stop_time": STOP, "dt": DT},
    "coupling": {"method": "explicit", "scheme": "jacobi"},
    "vehicles": [
        {"speed": 10.0, "x_start": 2.0, "tire": {"model": "NSST"}},
        {"speed": 20.0, "direction": "right-to-left", "entry_time": 0.05,
         "tire": {"model": "NMST", "n_springs": 25}, "road": {"seed": 9}},
        {"speed": 5.0, "x_start": 4.0, "tire": {"model": "RNMST", "n_springs": 50}},
    ],
}
LANE = {"v1": "road.csv", "v2": "road2.csv", "v3": "road.csv"}


def _rel(a, b) -> float:
    """Largest difference relative to the reference's largest magnitude (0 for two
    zero columns)."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    diff = float(np.max(np.abs(a - b)))
    return diff / float(np.max(np.abs(b))) if diff else 0.0


@pytest.fixture(scope="module")
def scenario():
    return scenario_from_dict(TRAFFIC)


@pytest.fixture(scope="module")
def traffic_dir(fmu_dir, scenario, tmp_path_factory) -> Path:
    """VehicleTire.fmu and Bridge_K3.fmu with the system files of the three vehicles."""
    out = tmp_path_factory.mktemp("traffic")
    ensure_fmus(out, contacts=3)
    written = write_system_files(out, scenario=scenario)
    assert set(written) == {"ssp", "osp", "road", "road2"}
    return out


@pytest.fixture(scope="module")
def system(traffic_dir, scenario):
    return coupled_system(scenario, [str(traffic_dir / LANE[v]) for v in VEHICLES])


@pytest.fixture(scope="module")
def master(traffic_dir, scenario):
    return run(scenario, fmu_dir=traffic_dir)


def _outputs(system) -> tuple[dict, dict]:
    """``{(instance, variable): column}`` of the Real and the Integer outputs recorded."""
    reals, integers = {}, {}
    for instance in system:
        r, i = _records(system, instance)
        reals.update({(instance.name, v): col for v, col in r.items()})
        integers.update({(instance.name, v): col for v, col in i.items()})
    return reals, integers


def _check(result: dict, reference: dict, system) -> dict[str, float]:
    """``result`` (columns at t = dt .. STOP) equals ``reference`` in every recorded output;
    the largest relative difference of the bridge and of each vehicle."""
    reals, integers = _outputs(system)
    worst: dict[str, float] = {}
    for (instance, _), column in reals.items():
        difference = _rel(result[column], reference[column])
        assert difference <= AGREE, (column, difference)
        worst[instance] = max(worst.get(instance, 0.0), difference)
    for column in integers.values():
        np.testing.assert_array_equal(result[column], reference[column], err_msg=column)
    return worst


# --- the files ------------------------------------------------------------------------------

def test_the_package_holds_every_instance_connection_and_lane(traffic_dir, scenario, system):
    from fmpy.ssp.ssd import find_components, get_connections, read_ssd

    ssp = traffic_dir / SSP_FILE
    ssd = read_ssd(str(ssp), validate=True)
    components = {c.name: c.source for c in find_components(ssd.system)}
    assert components == {**{v: f"resources/VehicleTire_{v}.fmu" for v in VEHICLES},
                          "bridge": "resources/Bridge_K3.fmu"}
    connected = {(a.parent.name, a.name, b.parent.name, b.name)
                 for a, b in get_connections(ssd.system)}
    assert len(connected) == 24
    assert connected == {(c.source, c.output, c.target, c.input) for c in system.connections}
    assert ("v3", "contact.Fz", "bridge", "contact[3].Fz") in connected
    given = {p.name: p.value for p in ssp_parameter_set(ssp).parameters}
    expected = system.parameters()
    assert given == {f"{i}.{k}": (repr(v) if isinstance(v, float) else str(v))
                     for i, values in expected.items() for k, v in values.items()}
    assert given["v2.direction"] == "right-to-left" and given["v1.direction"] == "left-to-right"
    assert {v: given[f"{v}.road_file"] for v in VEHICLES} == {
        v: str(traffic_dir / LANE[v]) for v in VEHICLES}
    # One road per lane, the scenario's: vehicles of a lane share it.
    roads = vehicle_roads(scenario)
    for v, profile in zip(VEHICLES, roads, strict=True):
        written = read_road_csv(traffic_dir / LANE[v])
        np.testing.assert_array_equal(written.x, profile.x)
        np.testing.assert_array_equal(written.z, profile.z)
    assert not np.array_equal(read_road_csv(traffic_dir / "road.csv").z[:100],
                              read_road_csv(traffic_dir / "road2.csv").z[:100])
    with zipfile.ZipFile(ssp) as zf:
        names = set(zf.namelist())
        assert {f"resources/{n}.ssv" for n in (*VEHICLES, "bridge")} <= names
        for lane in ("road.csv", "road2.csv"):
            assert zf.read(f"resources/{lane}") == (traffic_dir / lane).read_bytes()
        assert not any(n.startswith("resources/road3") for n in names)


def test_the_osp_file_names_every_simulator_and_connection(traffic_dir, system):
    from xml.etree import ElementTree as ET

    ns = {"o": "http://opensimulationplatform.com/MSMI/OSPSystemStructure"}
    root = ET.parse(traffic_dir / OSP_FILE).getroot()
    sources = {s.get("name"): s.get("source") for s in root.iterfind("o:Simulators/o:Simulator",
                                                                     ns)}
    assert sources == {**{v: "VehicleTire.fmu" for v in VEHICLES}, "bridge": "Bridge_K3.fmu"}
    connections = {tuple((v.get("simulator"), v.get("name")) for v in c)
                   for c in root.iterfind("o:Connections/o:VariableConnection", ns)}
    assert connections == {((c.source, c.output), (c.target, c.input))
                           for c in system.connections}
    initial = {(s.get("name"), iv.get("variable")): iv[0].get("value")
               for s in root.iterfind("o:Simulators/o:Simulator", ns)
               for iv in s.iterfind("o:InitialValues/o:InitialValue", ns)}
    assert initial[("v2", "direction")] == "right-to-left"
    assert initial[("v3", "n_springs")] == "50" and initial[("v1", "tire_model")] == "NSST"


def test_fmpy_validates_each_configured_fmu_in_the_package(traffic_dir, system, tmp_path):
    with zipfile.ZipFile(traffic_dir / SSP_FILE) as zf:
        copies = {i.name: zf.read(f"resources/VehicleTire_{i.name}.fmu" if i.name != "bridge"
                                  else "resources/Bridge_K3.fmu") for i in system}
    guids = set()
    for instance in system:
        data = copies[instance.name]
        _check_configured(data, traffic_dir / f"{instance.model}.fmu", instance.parameters)
        path = tmp_path / f"{instance.name}.fmu"
        path.write_bytes(data)
        assert validate_fmu(str(path)) == [], instance.name
        description = read_model_description(str(path))
        assert description.coSimulation.modelIdentifier == instance.model
        guids.add(description.guid)
        with zipfile.ZipFile(io.BytesIO(data)) as fmu:
            assert fmu.read("resources/modelDescription.xml") == fmu.read("modelDescription.xml")
    assert len(guids) == 4  # a copy per vehicle: their parameters differ


def test_vehicles_of_a_lane_share_its_file_and_a_flat_lane_has_none(fmu_dir, tmp_path):
    ensure_fmus(tmp_path, contacts=2)
    (tmp_path / "road2.csv").write_text("x,z\n0,0\n1,0\n")  # a lane gone since
    same_lane = scenario_from_dict({"vehicles": [{}, {"x_start": 3.0}],
                                    "simulation": {"stop_time": 0.2}})
    written = write_system_files(tmp_path, scenario=same_lane)
    assert set(written) == {"ssp", "osp", "road"} and not (tmp_path / "road2.csv").exists()
    values = {p.name: p.value for p in ssp_parameter_set(written["ssp"]).parameters}
    assert values["v1.road_file"] == values["v2.road_file"] == str(written["road"])
    one_flat = scenario_from_dict({"vehicles": [{"road": {"type": "flat"}}, {}],
                                   "simulation": {"stop_time": 0.2}})
    written = write_system_files(tmp_path, scenario=one_flat)
    values = {p.name: p.value for p in ssp_parameter_set(written["ssp"]).parameters}
    assert (values["v1.road_file"], values["v2.road_file"]) == ("", str(written["road"]))


# --- the hosts ------------------------------------------------------------------------------

def _libcosim_run(execution, observer_class, system, n_steps: int) -> dict[str, np.ndarray]:
    """Step a libcosim execution; every recorded output at every communication point."""
    index = {info.name.decode(): info.index for info in execution.slave_infos()}
    refs = {name: {v.name.decode(): v.reference for v in execution.slave_variables(i)}
            for name, i in index.items()}
    observer = observer_class.create_last_value()
    execution.add_observer(observer)
    reals, integers = _outputs(system)
    rows = []
    for _ in range(n_steps):
        assert execution.step(), execution.status()
        row = [observer.last_real_values(index[i], [refs[i][v]])[0] for i, v in reals]
        row += [observer.last_integer_values(index[i], [refs[i][v]])[0] for i, v in integers]
        rows.append(row)
    table = np.array(rows, dtype=float)
    return {name: table[:, j] for j, name in enumerate([*reals.values(), *integers.values()])}


@pytest.mark.parametrize("system_file", [OSP_FILE, SSP_FILE])
def test_libcosim_runs_the_traffic_as_the_master_explicit_jacobi(traffic_dir, system_file,
                                                                 system, master, scenario):
    CosimExecution, CosimObserver = _libcosim()
    path = str(traffic_dir / system_file)
    if system_file == OSP_FILE:
        execution = CosimExecution.from_osp_config_file(path)
    else:
        execution = CosimExecution.from_ssp_file(path)
    result = _libcosim_run(execution, CosimObserver, system, scenario.n_steps)
    assert execution.status().current_time == round(STOP * 1e9)
    reference = {name: master[name][1:] for name in master.columns}
    worst = _check(result, reference, system)
    print(f"libcosim ({system_file}) vs master explicit Jacobi: {worst}")
    # The vehicles load the bridge, the NMST one from the right.
    assert np.max(np.abs(result["w_mid"])) > 1e-3
    assert result["v2.x"][-1] < result["v2.x"][0]


def test_fmpy_simulate_ssp_runs_the_traffic_as_jacobi_from_zero(traffic_dir, system, master,
                                                                scenario, tmp_path):
    from fmpy.ssp.simulation import simulate_ssp

    ssp = str(traffic_dir / SSP_FILE)
    bare = simulate_ssp(ssp, stop_time=STOP, step_size=DT)  # the package as it is
    with string_parameters():
        helped = simulate_ssp(ssp, stop_time=STOP, step_size=DT,
                              parameter_set=ssp_parameter_set(ssp))
    n = scenario.n_steps
    np.testing.assert_allclose(bare["time"][:n] + DT, master["t"][1:], rtol=0, atol=1e-12)
    reals, integers = _outputs(system)
    result = {column: bare[f"{i}.{v}"][:n] for (i, v), column in {**reals, **integers}.items()}
    for (i, v) in (*reals, *integers):
        np.testing.assert_array_equal(bare[f"{i}.{v}"], helped[f"{i}.{v}"], err_msg=f"{i}.{v}")
    reference = jacobi_from_zero(scenario, system, traffic_dir, tmp_path)
    worst = _check(result, reference, system)
    print(f"fmpy simulate_ssp vs Jacobi from zero coupling data: {worst}")
    # Against the master's start: v1 and v3 start on the span, where fmpy's bridge
    # starts undeflected under them and unloaded for a step, a free vibration the
    # master's (static under the loads) does not have: measured 0.021 on w_mid.
    startup = _rel(result["w_mid"], master["w_mid"][1:])
    print(f"fmpy simulate_ssp vs master explicit Jacobi, w_mid: {startup:.3g}")
    assert 1e-3 < startup < 0.1, startup


def _read_ecos_csv(path: Path) -> dict[str, np.ndarray]:
    """ecos's CSV by variable (``bridge::contact[1].w``: the type suffix ``[REAL]`` cut),
    numbers only."""
    with path.open(newline="") as f:
        rows = list(csv.reader(f, skipinitialspace=True))
    names = [h.rsplit("[", 1)[0] if h.endswith("]") else h for h in rows[0]]
    kept = [j for j, h in enumerate(rows[0]) if not h.endswith("[STR]")]
    return {names[j]: np.array([float(row[j]) for row in rows[1:]]) for j in kept}


@needs_layer
def test_ecos_runs_the_traffic_package_as_the_master_explicit_jacobi(traffic_dir, system,
                                                                     master, tmp_path):
    program, env = _ecos(tmp_path)
    run_ = subprocess.run([str(program), "simulate", "--path", str(traffic_dir / SSP_FILE),
                           "--stepSize", repr(DT), "--stopTime", repr(STOP)], cwd=tmp_path,
                          env=env, capture_output=True, text=True, timeout=300)
    assert run_.returncode == 0, (run_.stdout[-2000:], run_.stderr)
    result = _read_ecos_csv(tmp_path / "CBV.csv")
    # ecos writes the values at t = 0, dt, ..., STOP - dt with six decimals.
    n = round(STOP / DT)
    np.testing.assert_allclose(result["time"], master["t"][:n], rtol=0, atol=1e-9)
    reals, integers = _outputs(system)
    for (instance, variable), column in {**reals, **integers}.items():
        np.testing.assert_allclose(result[f"{instance}::{variable}"], master[column][:n],
                                   rtol=1e-12, atol=5.0001e-7, err_msg=column)


# --- the command line -----------------------------------------------------------------------

def test_cbv_build_writes_the_system_files_of_a_scenario(tmp_path, capsys):
    from cli_helpers import assert_one_line_error, cbv

    scenario = tmp_path / "pair.toml"
    scenario.write_text('[simulation]\nstop_time = 0.3\n\n[[vehicles]]\nspeed = 8.0\n\n'
                        '[[vehicles]]\ndirection = "right-to-left"\nroad = { seed = 3 }\n')
    out_dir = tmp_path / "fmus"
    status, out, err = cbv(capsys, "build", "--out", str(out_dir), "--scenario", str(scenario),
                           "--set", "simulation.dt=0.002")
    assert status == 0, err
    for name in ("Bridge_K2.fmu", "CBV.ssp", "OspSystemStructure.xml", "road.csv", "road2.csv"):
        assert (out_dir / name).is_file() and name in out, name
    given = {p.name: p.value for p in ssp_parameter_set(out_dir / SSP_FILE).parameters}
    assert given["v1.speed"] == "8.0" and given["v2.direction"] == "right-to-left"
    assert given["v2.road_file"] == str(out_dir / "road2.csv")
    assert "<BaseStepSize>0.002</BaseStepSize>" in (out_dir / OSP_FILE).read_text()
    # A wrong scenario is refused before anything is built.
    status, _, err = cbv(capsys, "build", "--out", str(tmp_path / "none"), "--set",
                         "vehicles[1].speed=-1")
    assert status == 2 and not (tmp_path / "none").exists()
    assert_one_line_error(err, "vehicles[1].speed")
