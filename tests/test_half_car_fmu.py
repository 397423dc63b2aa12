"""The HalfCar FMU on its own, through fmpy: FMI conformance, its documented
variables, states, independence of instances, errors, and the FMU beside
VehicleTire.fmu in one process (where, decoupled, it is two of them)."""

from __future__ import annotations

import re
import shutil
from dataclasses import fields

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.validation import validate_fmu
from test_fmus import Instance, assert_refuses

from cbv_cosim.fmu_build.builder import package_dir
from cbv_cosim.half_car.half_car import HalfCar
from cbv_cosim.vehicle_tire.road import write_road_csv

NAME = "HalfCar"
DT = 1e-3
AXLES = (1, 2)
TIRE = ("model", "n_springs", "k_t", "c_t", "footprint_length", "radius", "exponent")
CONTRACT = {
    "parameter": {"m_b", "I_b", "a_1", "a_2", "k_s1", "c_s1", "m_t1", "k_s2", "c_s2", "m_t2",
                  "g", "speed", "x_start", "direction", "road_file", "initial_state",
                  "bridge_length", *(f"tire[{i}].{k}" for i in AXLES for k in TIRE)},
    "input": {f"contact[{i}].{k}" for i in AXLES for k in ("w", "slope", "w_rate", "slope_rate")},
    "output": {*(f"contact[{i}].{k}" for i in AXLES
                 for k in ("x", "v", "Fz", "My", "Fx", "stiffness", "n_active")),
               "tire[1].Fz", "tire[2].Fz", "u_b", "v_b", "a_b", "theta", "theta_rate",
               "theta_acc", "u_t1", "v_t1", "a_t1", "u_t2", "v_t2", "a_t2"},
}
README = package_dir("half_car") / "README.md"


@pytest.fixture(scope="module")
def unzipped(fmu_dir, tmp_path_factory):
    root = tmp_path_factory.mktemp("unzipped_half_car")
    return {name: extract(str(fmu_dir / f"{name}.fmu"), unzipdir=str(root / name))
            for name in (NAME, "VehicleTire")}


@pytest.fixture
def rough_road(tmp_path):
    """Both axles' line: the rear starts 4 m behind the front."""
    x = np.arange(-6.0, 12.0, 1e-3)
    z = 2e-3 * np.sin(2 * np.pi * x / 1.9) + 4e-4 * np.sin(2 * np.pi * x / 0.21)
    path = tmp_path / "rough.csv"
    write_road_csv(path, x, z)
    return path


def parameters(road) -> dict:
    return {"road_file": str(road), "x_start": -1.5, "I_b": 2.2e5, "a_1": 1.7, "a_2": 2.3,
            "m_t2": 7.0e3, **{f"tire[{i}].n_springs": 40 for i in AXLES},
            "tire[2].model": "NMST"}


def inputs(i: int, scale: float = 1.0) -> dict[str, float]:
    """A bridge that sags and sways under both contacts (smooth, nothing special; at
    ``scale = 1`` the wheels leave the road where the footprints roll onto the bridge)."""
    t = i * DT
    out = {}
    for j in AXLES:
        s, c = scale * np.sin(3.0 * t + j), scale * np.cos(3.0 * t + j)
        out.update({f"contact[{j}].w": -0.02 * s, f"contact[{j}].slope": 2e-3 * c,
                    f"contact[{j}].w_rate": -0.06 * c, f"contact[{j}].slope_rate": -6e-3 * s})
    return out


# -- FMI conformance and the documented variables ---------------------------------------
def test_validate_fmu_reports_no_problems(fmu_dir):
    assert validate_fmu(str(fmu_dir / f"{NAME}.fmu")) == []


def test_variables_are_the_documented_ones(fmu_dir):
    md = read_model_description(str(fmu_dir / f"{NAME}.fmu"))
    assert md.coSimulation.modelIdentifier == NAME
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    names = {c: {v.name for v in md.modelVariables if v.causality == c} for c in CONTRACT}
    assert names == CONTRACT
    assert len(md.modelVariables) == sum(len(v) for v in CONTRACT.values())
    for v in md.modelVariables:
        if v.causality == "parameter":
            assert (v.variability, v.initial) == ("fixed", "exact") and v.start is not None
        elif v.causality == "input":
            assert (v.variability, v.type, float(v.start)) == ("continuous", "Real", 0.0)
        else:
            assert v.initial == "calculated"
            assert v.variability == ("continuous" if v.type == "Real" else "discrete")
    # No direct feedthrough: outputs depend on no input.
    assert all(u.dependencies == [] for u in md.outputs)
    # The start values are the half car's own defaults and the paper's tire.
    start = {v.name: v.start for v in md.modelVariables}
    for f in fields(HalfCar):
        assert float(start[f.name]) == f.default, f.name
    for i in AXLES:
        assert start[f"tire[{i}].model"] == "RNMST" and start[f"tire[{i}].n_springs"] == "250"
        assert float(start[f"tire[{i}].k_t"]) == 1.08e9
    assert start["road_file"] == "" and start["initial_state"] == "static"
    assert start["direction"] == "left-to-right" and float(start["speed"]) == 5.0


def readme_variable_rows() -> dict[str, list[str]]:
    rows = {}
    for line in README.read_text(encoding="utf-8").splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0].startswith("`"):
            rows[cells[0].strip("`")] = cells[1:6]
    return rows


def test_readme_variable_table_is_the_model_description(fmu_dir):
    rows = readme_variable_rows()
    md = read_model_description(str(fmu_dir / f"{NAME}.fmu"))
    assert set(rows) == {v.name for v in md.modelVariables}
    for v in md.modelVariables:
        causality, variability, type_, unit, start = rows[v.name]
        assert (causality, variability, type_, unit) == (v.causality, v.variability, v.type,
                                                         v.unit or ""), v.name
        if v.start is None:
            assert start == "", v.name
        elif v.type == "String":
            assert start == f'"{v.start}"', v.name
        else:
            assert float(start) == float(v.start), v.name


# -- simulate_fmu and the README's reference result --------------------------------------
def test_simulate_fmu_runs_from_the_static_state(fmu_dir):
    result = simulate_fmu(str(fmu_dir / f"{NAME}.fmu"), stop_time=0.2, output_interval=DT)
    assert result["time"][-1] == pytest.approx(0.2)
    car = HalfCar()
    for i in AXLES:
        np.testing.assert_allclose(result[f"tire[{i}].Fz"], car.axle_loads[i - 1], rtol=1e-12)
        np.testing.assert_allclose(result[f"contact[{i}].x"],
                                   5.0 * result["time"] - (i - 1) * car.wheelbase, atol=1e-12)
    # The rear contact is 4 m behind, off the bridge: it loads nothing.
    assert np.all(result["contact[2].Fz"] == 0.0)
    assert np.max(np.abs(result["a_b"])) < 1e-9


def readme_reference() -> tuple[str, dict[str, list[float]]]:
    """The README's reference code and its table: variable -> the three values."""
    text = README.read_text(encoding="utf-8")
    code = re.search(r"<!-- example:reference -->\s*```python\n(.*?)```", text, re.S)
    assert code, "README has no reference example"
    section = text.split("## Reference result", 1)[1]
    table = {}
    for line in section.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 4 and cells[0].startswith("`"):
            table[cells[0].strip("`")] = [float(c) for c in cells[1:]]
    assert len(table) >= 6, table
    return code.group(1), table


def test_readme_reference_result_is_reproduced(fmu_dir, tmp_path, monkeypatch):
    code, table = readme_reference()
    shutil.copy(fmu_dir / f"{NAME}.fmu", tmp_path / f"{NAME}.fmu")
    monkeypatch.chdir(tmp_path)
    namespace: dict = {"__name__": "__readme__"}
    exec(compile(code, "fmus/half_car/README.md (reference)", "exec"), namespace)
    flat, road = namespace["flat"], namespace["road"]
    assert flat["time"][-1] == pytest.approx(1.0) and road["time"][-1] == pytest.approx(1.0)
    for name, (at_rest, start, end) in table.items():
        for value, printed in ((flat[name][0], at_rest), (flat[name][-1], at_rest),
                               (road[name][0], start), (road[name][-1], end)):
            # As printed: 6 significant digits (a value printed as 0 is below 1e-12).
            tolerance = 5e-6 * abs(printed) if printed != 0.0 else 1e-12
            assert abs(value - printed) <= tolerance * 1.0001, (name, value, printed)


# -- FMU states ------------------------------------------------------------------------
def test_state_restore_repeats_the_outputs_bit_for_bit(unzipped, rough_road):
    fmu = Instance(unzipped[NAME], NAME).start(parameters(rough_road), stop_time=1.0)
    for i in range(40):
        fmu.step(inputs(i))
    state = fmu.fmu.getFMUstate()
    blob = fmu.fmu.serializeFMUstate(state)
    t0 = fmu.t

    def run(instance):
        instance.t = t0
        rows = []
        for i in range(40, 70):
            instance.step(inputs(i))
            rows.append(instance.outputs())
        return np.array(rows)

    first = run(fmu)
    fmu.fmu.setFMUstate(state)
    np.testing.assert_array_equal(run(fmu), first)
    # Deserialized into the same instance.
    again = fmu.fmu.deSerializeFMUstate(blob)
    fmu.fmu.setFMUstate(again)
    fmu.fmu.freeFMUstate(again)
    np.testing.assert_array_equal(run(fmu), first)
    fmu.fmu.freeFMUstate(state)
    fmu.close()

    # A fresh instance, never initialized, with the road file gone: the serialized
    # state carries parameters, physics and the road profile.
    rough_road.unlink()
    fresh = Instance(unzipped[NAME], NAME, "fresh")
    fresh.fmu.setupExperiment(startTime=0.0)
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    np.testing.assert_array_equal(run(fresh), first)
    assert not any(status >= 2 for status, _ in fresh.messages), fresh.log()
    fresh.close()
    assert np.ptp(first[:, 0]) > 0  # contact[1].x moved: the run did something


def test_two_instances_in_one_process_are_independent(unzipped, rough_road):
    setups = [parameters(rough_road),
              {"tire[1].model": "NSST", "tire[2].model": "NMST", "tire[2].n_springs": 7,
               "speed": 8.0, "a_1": 1.2}]

    def alone(p):
        fmu = Instance(unzipped[NAME], NAME).start(p, stop_time=1.0)
        rows = []
        for i in range(30):
            fmu.step(inputs(i))
            rows.append(fmu.outputs())
        fmu.close()
        return np.array(rows)

    expected = [alone(p) for p in setups]
    pair = [Instance(unzipped[NAME], NAME, f"i{k}").start(p, stop_time=1.0)
            for k, p in enumerate(setups)]
    rows = [[], []]
    for i in range(30):
        for k, fmu in enumerate(pair):
            fmu.step(inputs(i))
            rows[k].append(fmu.outputs())
    for fmu in pair:
        fmu.close()
    np.testing.assert_array_equal(np.array(rows[0]), expected[0])
    np.testing.assert_array_equal(np.array(rows[1]), expected[1])
    assert not np.array_equal(expected[0], expected[1])


# -- errors ----------------------------------------------------------------------------
BAD = [
    ({"I_b": 0.0}, "I_b must be > 0, got 0.0"),
    ({"I_b": -1.0}, "I_b must be > 0, got -1.0"),
    ({"a_1": 0.0}, "a_1 must be > 0, got 0.0"),
    ({"a_1": -2.0}, "a_1 must be > 0, got -2.0"),
    ({"a_2": 0.0}, "a_2 must be > 0, got 0.0"),
    ({"a_2": -0.5}, "a_2 must be > 0, got -0.5"),
    ({"m_t2": float("nan")}, "m_t2 must be > 0, got nan"),
    ({"c_s1": -1.0}, "c_s1 must be >= 0, got -1.0"),
    ({"tire[2].model": "XYZ"}, "got 'XYZ'"),
    ({"direction": "up"}, "direction = 'up' must be left-to-right or right-to-left"),
]


@pytest.mark.parametrize("values, message", BAD)
def test_parameter_out_of_range_is_an_error(unzipped, values, message):
    """As VehicleTire's: an error status at exitInitializationMode, a log line naming
    the parameter (logged with fmi2Error), and every later call refused."""
    fmu = Instance(unzipped[NAME], NAME)
    assert_refuses(fmu, message, "exitInitializationMode", call=lambda: fmu.start(values))
    assert any(status == 3 and message in text for status, text in fmu.messages), fmu.log()


def test_simulate_fmu_stops_at_a_bad_parameter(fmu_dir):
    from fmpy.fmi1 import FMICallException

    messages = []
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        simulate_fmu(str(fmu_dir / f"{NAME}.fmu"), stop_time=0.1, output_interval=DT,
                     start_values={"a_1": -1.0}, debug_logging=True,
                     logger=lambda *a: messages.append(a[4].decode()))
    assert any("a_1 must be > 0" in m for m in messages)


@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_input_is_an_error_naming_variable_value_and_time(unzipped, bad):
    fmu = Instance(unzipped[NAME], NAME).start()
    for _ in range(5):
        fmu.step()
    fmu.set({"contact[2].slope": bad})
    assert_refuses(fmu, f"input contact[2].slope = {bad!r}", "t = 0.006")


def test_road_too_short_for_the_rear_axle_is_an_error(unzipped, tmp_path):
    path = tmp_path / "short.csv"
    write_road_csv(path, np.array([-1.0, 10.0]), np.zeros(2))  # the rear starts at -4 m
    fmu = Instance(unzipped[NAME], NAME)
    assert_refuses(fmu, str(path), "covers x = [-1, 10] m",
                   call=lambda: fmu.start({"road_file": str(path)}, stop_time=1.0))


# -- beside VehicleTire.fmu ------------------------------------------------------------
def test_beside_vehicle_tire_in_one_process_decoupled_is_two_quarter_cars(unzipped, rough_road):
    """Both FMUs loaded in one process, interleaved. With ``I_b = m_b a_1 a_2`` the half
    car is two quarter cars (MODEL.md section 14): two VehicleTire instances with the
    axles' sprung masses, the rear one a wheelbase behind, give its axles."""
    m_b, a_1, a_2 = 4.8e4, 1.7, 2.3
    l = a_1 + a_2
    axle = {1: {"k_s": 4.57e7, "c_s": 2.62e5, "m_t": 5.5e3, "m_v": m_b * a_2 / l},
            2: {"k_s": 5.2e7, "c_s": 3.0e5, "m_t": 6.5e3, "m_v": m_b * a_1 / l}}
    x_start = -0.5  # the front tire rolls onto the bridge at t = 0.1 s
    half = {"road_file": str(rough_road), "x_start": x_start, "m_b": m_b,
            "I_b": m_b * a_1 * a_2, "a_1": a_1, "a_2": a_2,
            **{f"{k}{i}": axle[i][k] for i in AXLES for k in ("k_s", "c_s", "m_t")},
            **{f"tire[{i}].n_springs": 40 for i in AXLES}}
    quarters = [{"road_file": str(rough_road), "x_start": x_start - (i - 1) * l,
                 "n_springs": 40, **axle[i]} for i in AXLES]
    hc = Instance(unzipped[NAME], NAME, "half").start(half, stop_time=1.0)
    qcs = [Instance(unzipped["VehicleTire"], "VehicleTire", f"q{i}").start(p, stop_time=1.0)
           for i, p in zip(AXLES, quarters, strict=True)]
    got, want = [], []
    for n in range(300):
        bridge = inputs(n, scale=0.02)
        hc.step(bridge)
        for i, qc in zip(AXLES, qcs, strict=True):
            qc.step({f"contact.{k}": bridge[f"contact[{i}].{k}"]
                     for k in ("w", "slope", "w_rate", "slope_rate")})
        u_b, theta = hc.real(["u_b", "theta"])
        row = [u_b + a_1 * theta, u_b - a_2 * theta]
        ref = []
        for i, qc in zip(AXLES, qcs, strict=True):
            row += list(hc.real([f"u_t{i}", f"tire[{i}].Fz", f"contact[{i}].Fz",
                                 f"contact[{i}].My", f"contact[{i}].x"]))
            ref += list(qc.real(["u_t", "tire.Fz", "contact.Fz", "contact.My", "contact.x"]))
        want.append([*(qc.real(["u_v"])[0] for qc in qcs), *ref])
        got.append(row)
    for fmu in (hc, *qcs):
        assert not any(status >= 2 for status, _ in fmu.messages), fmu.log()
        fmu.close()
    got, want = np.array(got), np.array(want)
    for j in range(want.shape[1]):
        scale = np.max(np.abs(want[:, j]))
        np.testing.assert_allclose(got[:, j], want[:, j], rtol=0, atol=1e-10 * scale,
                                   err_msg=str(j))
    assert np.ptp(want[:, 3]) > 1e3  # the road and bridge did move the front tire's load
    assert want[0, 4] == 0.0 and want[-1, 4] > 1e5  # and it came onto the bridge
