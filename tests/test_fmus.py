"""The two FMUs on their own, through fmpy (no master of ours): FMI conformance,
states, the closed forms of MODEL.md section 11, independence of instances and
errors that never take the host down."""

from __future__ import annotations

import numpy as np
import pytest
from fmpy import extract, read_model_description, simulate_fmu
from fmpy.fmi1 import FMICallException
from fmpy.fmi2 import (
    FMU2Slave,
    defaultCallbacks,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
    fmi2String,
    fmi2ValueReference,
)
from fmpy.validation import validate_fmu

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.fmu_build.builder import package_dir
from cbv_cosim.fmu_build.reference import (
    BRIDGE,
    VEHICLE,
    bridge_reference,
    read_reference,
    vehicle_reference,
)
from cbv_cosim.vehicle_tire.contact import spring_offsets
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar
from cbv_cosim.vehicle_tire.road import write_road_csv

CONTRACT = {
    "VehicleTire": {
        "parameter": {"m_v", "m_t", "k_s", "c_s", "k_t", "c_t", "g", "speed", "x_start",
                      "tire_model", "n_springs", "footprint_length", "tire_radius",
                      "spring_exponent", "road_file", "initial_state", "bridge_length",
                      "direction"},
        "input": {"contact.w", "contact.slope", "contact.w_rate", "contact.slope_rate"},
        "output": {"contact.x", "contact.v", "contact.Fz", "contact.My", "contact.Fx",
                   "contact.stiffness", "contact.n_active", "u_v", "v_v", "a_v", "u_t", "v_t",
                   "a_t", "tire.Fz"},
    },
    "Bridge": {
        "parameter": {"length", "E", "I", "A", "rho", "n_modes", "damping_ratio", "sensor.x",
                      # continuous decks and other modes (MODEL.md section 13)
                      "spans", "segments", "modes_file", "mode_shapes", "damping_ratios",
                      "rayleigh", "sensor_span"},
        "input": {"contact[1].x", "contact[1].v", "contact[1].Fz", "contact[1].My"},
        "output": {"contact[1].w", "contact[1].slope", "contact[1].w_rate",
                   "contact[1].slope_rate", "sensor.w", "sensor.v", "sensor.a"},
    },
}
VEHICLE_IN = ["contact.w", "contact.slope", "contact.w_rate", "contact.slope_rate"]
BRIDGE_IN = ["contact[1].x", "contact[1].v", "contact[1].Fz", "contact[1].My"]
DT = 1e-3


@pytest.fixture(scope="module")
def unzipped(fmu_dir, tmp_path_factory):
    """Each FMU extracted once; instances share the folder, as FMI allows."""
    root = tmp_path_factory.mktemp("unzipped")
    return {name: extract(str(fmu_dir / f"{name}.fmu"), unzipdir=str(root / name))
            for name in CONTRACT}


class Instance:
    """One FMU instance driven through fmpy's FMU2Slave, with its log kept."""

    def __init__(self, unzipdir: str, name: str, instance: str = "test"):
        self.md = read_model_description(unzipdir)
        self.vars = {v.name: v for v in self.md.modelVariables}
        self.messages: list[tuple[int, str]] = []
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=name, instanceName=instance)

        def logger(env, instance_name, status, category, message):
            self.messages.append((int(status), message.decode()))

        self._callbacks = fmi2CallbackFunctions()
        self._callbacks.logger = fmi2CallbackLoggerTYPE(logger)
        self._callbacks.allocateMemory = defaultCallbacks.allocateMemory
        self._callbacks.freeMemory = defaultCallbacks.freeMemory
        self.fmu.instantiate(callbacks=self._callbacks, loggingOn=True)
        self.t = 0.0

    def set(self, values: dict[str, object]) -> None:
        for name, value in values.items():
            var = self.vars[name]
            vr = [var.valueReference]
            if var.type == "Real":
                self.fmu.setReal(vr, [float(value)])
            elif var.type == "Integer":
                self.fmu.setInteger(vr, [int(value)])
            else:
                self.fmu.setString(vr, [str(value)])

    def start(self, parameters: dict | None = None, stop_time: float | None = None) -> Instance:
        self.fmu.setupExperiment(startTime=0.0, stopTime=stop_time)
        self.set(parameters or {})
        self.fmu.enterInitializationMode()
        self.fmu.exitInitializationMode()
        return self

    def real(self, names) -> np.ndarray:
        return np.array(self.fmu.getReal([self.vars[n].valueReference for n in names]))

    def outputs(self) -> np.ndarray:
        """Every output, Real and Integer, in description order."""
        out = []
        for v in self.md.modelVariables:
            if v.causality == "output":
                get = self.fmu.getReal if v.type == "Real" else self.fmu.getInteger
                out.append(float(get([v.valueReference])[0]))
        return np.array(out)

    def step(self, inputs: dict[str, float] | None = None, dt: float = DT) -> None:
        if inputs:
            self.fmu.setReal([self.vars[n].valueReference for n in inputs], list(inputs.values()))
        self.fmu.doStep(self.t, dt)
        self.t += dt

    def log(self) -> str:
        return "\n".join(text for _, text in self.messages)

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


def vehicle_inputs(i: int) -> dict[str, float]:
    """A bridge that sags and sways under the wheel (smooth, nothing special)."""
    t = i * DT
    s, c = np.sin(3.0 * t), np.cos(3.0 * t)
    return {"contact.w": -0.02 * s, "contact.slope": 2e-3 * c,
            "contact.w_rate": -0.06 * c, "contact.slope_rate": -6e-3 * s}


def bridge_inputs(i: int) -> dict[str, float]:
    t = (i + 1) * DT  # step-end values
    return {"contact[1].x": 5.0 * t, "contact[1].v": 5.0,
            "contact[1].Fz": 5.9e5 + 2e4 * np.sin(60.0 * t),
            "contact[1].My": 80.0 * np.cos(90.0 * t)}


INPUTS = {"VehicleTire": vehicle_inputs, "Bridge": bridge_inputs}


@pytest.fixture
def rough_road(tmp_path):
    x = np.arange(-1.0, 12.0, 1e-3)
    z = 2e-3 * np.sin(2 * np.pi * x / 1.9) + 4e-4 * np.sin(2 * np.pi * x / 0.21)
    path = tmp_path / "rough.csv"
    write_road_csv(path, x, z)
    return path


def parameters_for(name: str, road) -> dict:
    if name == "VehicleTire":
        return {"tire_model": "RNMST", "n_springs": 40, "road_file": str(road), "x_start": -0.5}
    return {"n_modes": 4, "damping_ratio": 0.01, "sensor.x": 9.0}


# -- FMI conformance ---------------------------------------------------------------------
@pytest.mark.parametrize("name", list(CONTRACT))
def test_validate_fmu_reports_no_problems(fmu_dir, name):
    assert validate_fmu(str(fmu_dir / f"{name}.fmu")) == []


@pytest.mark.parametrize("name", list(CONTRACT))
def test_variables_are_the_contract(fmu_dir, name):
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
    assert md.coSimulation.modelIdentifier == name
    assert md.coSimulation.canGetAndSetFMUstate and md.coSimulation.canSerializeFMUstate
    names = {c: {v.name for v in md.modelVariables if v.causality == c} for c in CONTRACT[name]}
    expected = CONTRACT[name]
    assert names == expected
    for v in md.modelVariables:
        if v.causality == "parameter":
            assert (v.variability, v.initial) == ("fixed", "exact") and v.start is not None
        elif v.causality == "output":
            assert v.initial == "calculated"
            assert v.variability == ("continuous" if v.type == "Real" else "discrete")


def test_start_values_are_the_model_defaults(fmu_dir):
    md = read_model_description(str(fmu_dir / "VehicleTire.fmu"))
    start = {v.name: v.start for v in md.modelVariables}
    assert start["tire_model"] == "RNMST" and start["n_springs"] == "250"
    assert float(start["speed"]) == 5.0 and float(start["m_v"]) == 4.8e4
    assert start["road_file"] == "" and start["initial_state"] == "static"
    md = read_model_description(str(fmu_dir / "Bridge.fmu"))
    start = {v.name: v.start for v in md.modelVariables}
    assert float(start["length"]) == 25.0 and start["n_modes"] == "5"
    assert float(start["sensor.x"]) < 0.0  # documented: negative means midspan


@pytest.mark.parametrize("name, folder", [("VehicleTire", "vehicle_tire"), ("Bridge", "bridge")])
def test_readme_variable_table_is_the_model_description(fmu_dir, name, folder):
    readme = (package_dir(folder) / "README.md").read_text(encoding="utf-8")
    rows = {}
    for line in readme.splitlines():
        cells = [c.strip() for c in line.strip().strip("|").split("|")]
        if len(cells) == 7 and cells[0].startswith("`"):
            rows[cells[0].strip("`")] = cells[1:6]
    md = read_model_description(str(fmu_dir / f"{name}.fmu"))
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


def test_outputs_in_initialization_mode_are_those_of_the_exit(unzipped):
    """InitialUnknowns: a tool may read them before exitInitializationMode."""
    vehicle = Instance(unzipped["VehicleTire"], "VehicleTire", "vehicle")
    bridge = Instance(unzipped["Bridge"], "Bridge", "bridge")
    for fmu in (vehicle, bridge):
        fmu.fmu.setupExperiment(startTime=0.0, stopTime=1.0)
        fmu.fmu.enterInitializationMode()
    vehicle.set({"tire_model": "NMST", "n_springs": 9, "x_start": 0.05})
    load = vehicle.real(["contact.x", "contact.v", "contact.Fz", "contact.My"])
    assert load[2] > 0.0
    bridge.set(dict(zip(BRIDGE_IN, load, strict=True)))
    early = [vehicle.outputs(), bridge.outputs()]
    assert early[1][-1] < 0.0  # sensor.a: the load accelerates the bridge down
    for fmu in (vehicle, bridge):
        fmu.fmu.exitInitializationMode()
    np.testing.assert_array_equal(vehicle.outputs(), early[0])
    np.testing.assert_array_equal(bridge.outputs(), early[1])
    vehicle.close()
    bridge.close()


def test_fmus_are_stale_when_missing_or_built_from_other_sources(fmu_dir, tmp_path):
    import shutil
    import zipfile

    from cbv_cosim.fmu_build.builder import fmus_are_stale

    assert not fmus_are_stale(fmu_dir)
    assert fmus_are_stale(tmp_path / "nothing here")
    copy = tmp_path / "copy"
    shutil.copytree(fmu_dir, copy)
    with zipfile.ZipFile(fmu_dir / "Bridge.fmu") as src, \
            zipfile.ZipFile(copy / "Bridge.fmu", "w") as dst:
        for item in src.infolist():
            data = src.read(item)
            dst.writestr(item, b"0" * 64 + b"\n" if item.filename.endswith("source.sha256")
                         else data)
    assert fmus_are_stale(copy)


# -- FMU states ----------------------------------------------------------------------------
@pytest.mark.parametrize("name", list(CONTRACT))
def test_state_restore_repeats_the_outputs_bit_for_bit(unzipped, rough_road, name):
    inputs = INPUTS[name]
    fmu = Instance(unzipped[name], name).start(parameters_for(name, rough_road), stop_time=1.0)
    for i in range(40):
        fmu.step(inputs(i))
    state = fmu.fmu.getFMUstate()
    blob = fmu.fmu.serializeFMUstate(state)
    t0 = fmu.t

    def run():
        fmu.t = t0
        rows = []
        for i in range(40, 70):
            fmu.step(inputs(i))
            rows.append(fmu.outputs())
        return np.array(rows)

    first = run()
    fmu.fmu.setFMUstate(state)
    again = run()
    np.testing.assert_array_equal(again, first)
    fmu.fmu.freeFMUstate(state)
    fmu.close()

    # A fresh instance, never initialized, with the road file gone: the serialized
    # state carries parameters, physics and road profile.
    rough_road.unlink()
    fresh = Instance(unzipped[name], name, "fresh")
    fresh.fmu.setupExperiment(startTime=0.0)
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    fmu = fresh
    np.testing.assert_array_equal(run(), first)
    assert not any(status >= 2 for status, _ in fresh.messages), fresh.log()
    fresh.close()


def test_restoring_a_state_leaves_the_error_state(unzipped):
    fmu = Instance(unzipped["VehicleTire"], "VehicleTire").start({"tire_model": "NSST"})
    for i in range(3):
        fmu.step(vehicle_inputs(i))
    state = fmu.fmu.getFMUstate()
    with pytest.raises(FMICallException):
        fmu.step({"contact.w": float("nan")})
    fmu.fmu.setFMUstate(state)
    fmu.t = 3 * DT
    fmu.step(vehicle_inputs(3))  # stepping again
    fmu.fmu.freeFMUstate(state)
    fmu.close()


# -- closed forms (MODEL.md section 11), each FMU alone in fmpy.simulate_fmu ----------------
def fryba_midspan(beam: ModalBeam, P: float, v: float, t: np.ndarray) -> np.ndarray:
    w = np.zeros_like(t)
    for k, omega in zip(beam.k, beam.omega, strict=True):
        S = k * np.pi * v / beam.length / omega
        q = -(2.0 * P / (beam.mu * beam.length * omega**2)) * (
            np.sin(k * np.pi * v / beam.length * t) - S * np.sin(omega * t)) / (1.0 - S**2)
        w += np.sin(0.5 * k * np.pi) * q
    return w


def test_bridge_under_moving_constant_force_matches_fryba(fmu_dir):
    P, v, dt = 5.886e5, 20.0, 1e-4
    beam = ModalBeam(damping_ratio=0.0)
    stop = beam.length / v  # while the force is on the bridge
    t = dt * np.arange(int(round(stop / dt)) + 1)
    signals = np.zeros(t.size, dtype=[("time", float)] + [(n, float) for n in BRIDGE_IN])
    signals["time"] = t
    # fmpy sets an input at the step's start; the FMU takes it as the step-end value.
    signals["contact[1].x"] = v * (t + dt)
    signals["contact[1].v"] = v
    signals["contact[1].Fz"] = P
    result = simulate_fmu(str(fmu_dir / "Bridge.fmu"), stop_time=stop, output_interval=dt,
                          input=signals, start_values={"damping_ratio": 0.0},
                          output=["sensor.w"])
    exact = fryba_midspan(beam, P, v, result["time"])
    peak = np.max(np.abs(exact))
    assert np.max(np.abs(result["sensor.w"] - exact)) < 5e-3 * peak


def harmonic_road_file(path, amplitude, wavelength, x0, x1):
    x = np.arange(x0, x1, 1e-3)
    write_road_csv(path, x, amplitude * np.sin(2 * np.pi * x / wavelength))
    return path


def quarter_car_amplitudes(f: float, k_t: float, c_t: float) -> np.ndarray:
    """|u_v| and |u_t| per unit road amplitude: the 2-DOF frequency response with the
    road entering through the tire spring and damper on the wheel (MODEL.md section 3)."""
    car = QuarterCar()
    w = 2.0 * np.pi * f
    M = car.mass
    C = car.damping + np.diag([0.0, c_t])
    K = car.stiffness + np.diag([0.0, k_t])
    base = np.array([0.0, k_t + 1j * w * c_t])
    return np.abs(np.linalg.solve(-w * w * M + 1j * w * C + K, base))


def steady_amplitude(t: np.ndarray, y: np.ndarray, f: float, t_from: float) -> float:
    """Least-squares ``c + A cos + B sin`` at ``f`` over whole periods after ``t_from``."""
    periods = np.floor((t[-1] - t_from) * f)
    keep = (t >= t[-1] - periods / f - 1e-9)
    w = 2 * np.pi * f * t[keep]
    X = np.column_stack([np.ones_like(w), np.cos(w), np.sin(w)])
    c = np.linalg.lstsq(X, y[keep], rcond=None)[0]
    return float(np.hypot(c[1], c[2]))


@pytest.mark.parametrize(
    "model, n, speed, wavelength",
    [("NSST", 1, 5.0, 2.5),  # 2 Hz, below the body mode
     ("NMST", 25, 1.0, 0.4)],  # 2.5 Hz; a footprint of 0.25 m averages the road by ~0.47
)
def test_vehicle_on_harmonic_road_matches_quarter_car_response(fmu_dir, tmp_path, model, n,
                                                               speed, wavelength):
    amplitude, stop = 1e-4, 12.0  # small: the springs never separate
    road = harmonic_road_file(tmp_path / "harmonic.csv", amplitude, wavelength, -1.0,
                              speed * stop + 1.0)
    result = simulate_fmu(
        str(fmu_dir / "VehicleTire.fmu"), stop_time=stop, output_interval=DT,
        start_values={"tire_model": model, "n_springs": n, "road_file": str(road),
                      "speed": speed},
        output=["u_v", "u_t", "contact.n_active"],
    )
    assert result["time"][-1] == pytest.approx(stop)
    assert np.all(result["contact.n_active"] == n)  # all in contact: linear
    f = speed / wavelength
    xi = spring_offsets(n, 0.25 if model == "NMST" else 0.0)
    average = abs(np.mean(np.cos(2 * np.pi * xi / wavelength)))
    expected = amplitude * average * quarter_car_amplitudes(f, 1.08e9, 2.9e3)
    measured = [steady_amplitude(result["time"], result[c], f, t_from=6.0) for c in ("u_v", "u_t")]
    # MODEL.md asks for 1 %; Newmark at 1 ms and the 1 mm road grid give ~1e-5.
    np.testing.assert_allclose(measured, expected, rtol=1e-3)


# -- instances are independent -------------------------------------------------------------
@pytest.mark.parametrize("name", list(CONTRACT))
def test_two_instances_in_one_process_are_independent(unzipped, rough_road, name):
    inputs = INPUTS[name]
    other = ({"tire_model": "NMST", "n_springs": 7, "speed": 8.0} if name == "VehicleTire"
             else {"length": 30.0, "n_modes": 3})
    setups = [parameters_for(name, rough_road), other]

    def alone(parameters):
        fmu = Instance(unzipped[name], name).start(parameters, stop_time=1.0)
        rows = []
        for i in range(30):
            fmu.step(inputs(i))
            rows.append(fmu.outputs())
        fmu.close()
        return np.array(rows)

    expected = [alone(p) for p in setups]
    pair = [Instance(unzipped[name], name, f"i{k}").start(p, stop_time=1.0)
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


# -- errors: a status and a message, the host survives, the FMU refuses to go on ----------
def assert_refuses(fmu: Instance, *fragments: str, call=None) -> None:
    """``call`` (default: a doStep) fails with an error status and logs ``fragments``;
    from then on the instance refuses to step, with a logged message, every time."""
    with pytest.raises(FMICallException) as info:
        (call or fmu.step)()
    assert info.value.status >= 2
    for fragment in fragments:
        assert fragment in fmu.log(), fmu.log()
    for _ in range(2):
        n = len(fmu.messages)
        with pytest.raises(FMICallException) as info:
            fmu.step()
        assert info.value.status == 3  # fmi2Error, never OK from a failed instance
        assert "refused: the instance failed earlier" in "\n".join(
            text for _, text in fmu.messages[n:])
    fmu.close()


@pytest.mark.parametrize("name, inputs", [("VehicleTire", VEHICLE_IN), ("Bridge", BRIDGE_IN)])
@pytest.mark.parametrize("bad", [float("nan"), float("inf")])
def test_non_finite_input_is_an_error_naming_variable_value_and_time(unzipped, name, inputs, bad):
    fmu = Instance(unzipped[name], name).start()
    for _ in range(5):
        fmu.step()
    fmu.set({inputs[1]: bad})
    assert_refuses(fmu, f"input {inputs[1]} = {bad!r}", "t = 0.006")


VEHICLE_BAD = [
    ({"m_v": -1.0}, "m_v must be > 0, got -1.0"),
    ({"k_t": 0.0}, "k_t must be > 0"),
    ({"speed": 0.0}, "speed must be > 0"),
    ({"footprint_length": 0.5, "tire_radius": 0.2}, "footprint_length < 2*tire_radius, got 0.5"),
    ({"tire_model": "XYZ"}, "got 'XYZ'"),
    ({"n_springs": 0}, "n_springs must be a positive integer, got 0"),
    ({"spring_exponent": 2.0}, "spring exponent must be 1 or 1.5, got 2.0"),
    ({"initial_state": "flying"}, "got 'flying'"),
    ({"bridge_length": -3.0}, "bridge_length must be > 0"),
]
BRIDGE_BAD = [
    ({"E": -1.0}, "E must be > 0, got -1.0"),
    ({"n_modes": 0}, "n_modes must be a positive integer, got 0"),
    ({"damping_ratio": 1.5}, "damping_ratio must be in [0, 1), got 1.5"),
    ({"sensor.x": 30.0}, "sensor.x = 30.0 m is not on the bridge"),
]


@pytest.mark.parametrize("name, parameters, message",
                         [("VehicleTire", p, m) for p, m in VEHICLE_BAD]
                         + [("Bridge", p, m) for p, m in BRIDGE_BAD])
def test_parameter_out_of_range_is_an_error(unzipped, name, parameters, message):
    fmu = Instance(unzipped[name], name)
    assert_refuses(fmu, message, "exitInitializationMode",
                   call=lambda: fmu.start(parameters))  # an error status where it is found
    assert any(status == 3 for status, _ in fmu.messages)


ROAD_FILES = [
    (None, "cannot be read"),
    ("a,b\n0,0\n1,0\n", "header must be 'x,z'"),
    ("x,z\n0,0\n1,abc\n", "malformed"),
    ("x,z\n-1,0\n1,nan\n9,0\n", "non-finite value in row 2"),
    ("x,z\n-1,0\n5,0\n3,0\n9,0\n", "x is not increasing at row 3"),
    ("x,z\n-1,0\n2,0\n", "covers x = [-1, 2] m but the footprint travels over [-0.125, 5.125] m"),
    ("x,z\n0,0\n", "needs at least two points"),
]


@pytest.mark.parametrize("text, message", ROAD_FILES)
def test_bad_road_file_is_an_error_naming_file_and_problem(unzipped, tmp_path, text, message):
    path = tmp_path / "road.csv"
    if text is not None:
        path.write_text(text)
    fmu = Instance(unzipped["VehicleTire"], "VehicleTire")
    assert_refuses(fmu, str(path), message, call=lambda: fmu.start(
        {"road_file": str(path), "tire_model": "NMST", "n_springs": 5}, stop_time=1.0))


def test_road_ending_early_without_stop_time_is_an_error_at_that_step(unzipped, tmp_path):
    path = harmonic_road_file(tmp_path / "short.csv", 1e-4, 1.0, -1.0, 0.6)
    fmu = Instance(unzipped["VehicleTire"], "VehicleTire").start(
        {"road_file": str(path), "tire_model": "NSST"})  # no stop time: only the start checked
    for _ in range(100):  # 0.5 m at 5 m/s
        fmu.step()
    with pytest.raises(FMICallException):
        for _ in range(100):
            fmu.step()
    assert "footprint reaches" in fmu.log() and str(path) in fmu.log()
    fmu.close()


def test_fixed_parameter_after_initialization_and_wrong_time_are_errors(unzipped):
    fmu = Instance(unzipped["Bridge"], "Bridge").start()
    fmu.step()
    assert_refuses(fmu, "parameter length is fixed after initialization",
                   call=lambda: fmu.set({"length": 30.0}))
    fmu = Instance(unzipped["Bridge"], "Bridge").start()
    fmu.step()
    fmu.t = 0.5
    assert_refuses(fmu, "doStep from t = 0.5 s, but the FMU is at t = 0.001 s")
    fmu = Instance(unzipped["Bridge"], "Bridge").start()
    with pytest.raises(FMICallException):
        fmu.step(dt=0.0)
    assert "step size 0.0 is not positive" in fmu.log()
    fmu.close()


def test_simulate_fmu_stops_at_a_bad_parameter(fmu_dir):
    """fmpy stops at the call that reports the error: exitInitializationMode."""
    messages = []
    with pytest.raises(FMICallException, match="fmi2ExitInitializationMode"):
        simulate_fmu(str(fmu_dir / "VehicleTire.fmu"), stop_time=0.1, output_interval=DT,
                     start_values={"m_v": -1.0}, debug_logging=True,
                     logger=lambda *a: messages.append(a[4].decode()))
    assert any("m_v must be > 0" in m for m in messages)


def test_non_converged_step_is_discarded_and_can_be_retried(monkeypatch):
    """In process, on the slave class itself: a ConvergenceError keeps the state."""
    from cbv_cosim.common.errors import ConvergenceError
    from cbv_cosim.vehicle_tire.fmu import VehicleTireSlave

    slave = VehicleTireSlave(instance_name="direct", resources=".")
    slave.setup_experiment(0.0, None, None)
    slave.enter_initialization_mode()
    slave.exit_initialization_mode()
    assert slave.do_step(0.0, DT)
    vr = {v.name: k for k, v in slave.vars.items()}
    outputs = [vr[name] for name in ("contact.x", "contact.Fz", "u_v", "v_v", "u_t", "a_t")]
    before = slave.get_real(outputs)
    real_step = slave.vehicle.step

    def failing(dt, bridge):
        raise ConvergenceError("tire contact Newton iteration did not converge", DT + dt)

    monkeypatch.setattr(slave.vehicle, "step", failing)
    assert not slave.do_step(DT, DT)
    assert "a smaller step may succeed" in slave.log_queue[-1].msg
    assert slave.get_real(outputs) == before
    monkeypatch.setattr(slave.vehicle, "step", real_step)
    assert slave.do_step(DT, DT / 2)  # not in the error state


def test_state_bytes_round_trip_exactly():
    from cbv_cosim.common.fmu_state import decode_state, encode_state

    state = {"t": 0.1 + 0.2, "k": 7, "neg": -0.0, "nan": float("nan"), "s": "röad,x", "none": None,
             "a": np.array([1 / 3, -2.5e-300, np.inf]), "m": np.arange(6.0).reshape(2, 3),
             "nested": [(1.5, "x"), {"b": np.array([True, False])}], "skip": object()}
    back = decode_state(encode_state(state))
    assert back["t"] == 0.1 + 0.2 and back["k"] == 7 and np.signbit(back["neg"])
    assert np.isnan(back["nan"]) and back["s"] == "röad,x" and back["none"] is None
    np.testing.assert_array_equal(back["a"], state["a"])
    np.testing.assert_array_equal(back["m"], state["m"])
    assert back["nested"][0] == [1.5, "x"] and back["nested"][1]["b"].tolist() == [True, False]
    assert back["skip"] is None  # in-process objects are not serialized
    with pytest.raises(ValueError):
        decode_state(b"not a state")


# -- reference results ---------------------------------------------------------------------
def _compare_reference(result: np.ndarray, path, every: int) -> None:
    ref = read_reference(path)
    got = result[::every]
    assert got.size == ref.size
    for name in ref.dtype.names:
        scale = max(np.max(np.abs(ref[name])), 1e-300)
        np.testing.assert_allclose(got[name], ref[name], rtol=0, atol=1e-9 * scale, err_msg=name)


def test_vehicle_reference_result(fmu_dir):
    folder = package_dir("vehicle_tire")
    result = vehicle_reference(fmu_dir / "VehicleTire.fmu", folder / "harmonic_road.csv")
    _compare_reference(result, folder / "VehicleTire_ref.csv", VEHICLE["every"])


def test_bridge_reference_result(fmu_dir):
    _compare_reference(bridge_reference(fmu_dir / "Bridge.fmu"),
                       package_dir("bridge") / "Bridge_ref.csv", BRIDGE["every"])


def test_a_string_that_is_not_utf8_is_refused_every_time(unzipped):
    fmu = Instance(unzipped["VehicleTire"], "VehicleTire")
    fmu.fmu.setupExperiment(startTime=0.0)
    vr = (fmi2ValueReference * 1)(fmu.vars["tire_model"].valueReference)
    bad = (fmi2String * 1)(b"\xff\xfe\xfa")
    for _ in range(3):
        n = len(fmu.messages)
        with pytest.raises(FMICallException) as info:
            fmu.fmu.fmi2SetString(fmu.fmu.component, vr, 1, bad)
        assert info.value.status == 3  # fmi2Error: never fatal, never OK
        assert "not UTF-8 text (byte 0xff at position 0)" in fmu.messages[n][1]
    # Nothing was set: the instance initializes and steps with the start value.
    fmu.set({"road_file": ""})
    fmu.fmu.enterInitializationMode()
    fmu.fmu.exitInitializationMode()
    fmu.step()
    assert fmu.fmu.getString([fmu.vars["tire_model"].valueReference]) == [b"RNMST"]
    fmu.close()


def test_a_failed_instance_answers_error_to_every_call_that_would_go_on(unzipped):
    fmu = Instance(unzipped["Bridge"], "Bridge")
    with pytest.raises(FMICallException):
        fmu.start({"E": -1.0})
    for call in (fmu.fmu.exitInitializationMode, lambda: fmu.fmu.setReal([0], [26.0]),
                 lambda: fmu.fmu.doStep(0.0, DT)):
        n = len(fmu.messages)
        with pytest.raises(FMICallException) as info:
            call()
        assert info.value.status == 3
        assert "refused: the instance failed earlier (Bridge: exitInitializationMode" in \
            fmu.messages[n][1]
    fmu.fmu.reset()  # and reset brings it back
    fmu.start()
    fmu.step()
    fmu.close()
