"""The Bridge FMU with K contact points (``Bridge_K<K>.fmu``): its build, its cache,
its model description and states, and its physics through fmpy against the sum of
single-force closed forms (MODEL.md section 11) and against ``Bridge.fmu``."""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import warnings
import zipfile
from pathlib import Path

import numpy as np
import pytest
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference
from fmpy.validation import validate_fmu

# The package's own imports stay one block however ruff classifies cbv_cosim.
# isort: split
from cli_helpers import cbv

from cbv_cosim.bridge.beam import BridgeModes, ContactLoad, ContactSet, ModalBeam
from cbv_cosim.fmu_build import builder, cache
from cbv_cosim.system import bridge_model

HERE = Path(__file__).resolve().parent
K = 3
MODEL = bridge_model(K)  # "Bridge_K3"
QUANTITIES_IN = ("x", "v", "Fz", "My")
QUANTITIES_OUT = ("w", "slope", "w_rate", "slope_rate")


@pytest.fixture(scope="module")
def k3_build(fmu_dir, tmp_path_factory):
    """A copy of the session's FMU folder made complete for K = 3 by ``ensure_fmus``,
    and the builds that took (what ``build_fmus`` was asked for)."""
    folder = tmp_path_factory.mktemp("fmus_k3")
    shutil.copytree(fmu_dir, folder, dirs_exist_ok=True)
    calls = []

    def recording(*args, **kwargs):
        calls.append((args, kwargs))
        return builder.build_fmus(*args, **kwargs)

    with pytest.MonkeyPatch.context() as patch:
        patch.setattr(cache, "build_fmus", recording)
        assert cache.ensure_fmus(folder, contacts=K) == folder
    return folder, calls


@pytest.fixture(scope="module")
def k3_dir(k3_build):
    return k3_build[0]


@pytest.fixture(scope="module")
def unzipped(k3_dir, tmp_path_factory):
    root = tmp_path_factory.mktemp("unzipped_k")
    return {name: extract(str(k3_dir / f"{name}.fmu"), unzipdir=str(root / name))
            for name in ("Bridge", MODEL)}


class Bridge:
    """One instance of a Bridge FMU through fmpy's FMU2Slave."""

    def __init__(self, unzipdir: str, instance: str = "bridge"):
        self.md = read_model_description(unzipdir)
        self.vr = {v.name: v.valueReference for v in self.md.modelVariables}
        self.fmu = FMU2Slave(guid=self.md.guid, unzipDirectory=unzipdir,
                             modelIdentifier=self.md.coSimulation.modelIdentifier,
                             instanceName=instance)
        self.fmu.instantiate(loggingOn=True)
        self.outputs = [v.name for v in self.md.modelVariables if v.causality == "output"]
        self.t = 0.0

    def start(self, parameters: dict[str, float], inputs: dict[str, float]) -> Bridge:
        self.fmu.setupExperiment(startTime=0.0)
        self.fmu.enterInitializationMode()
        for name, value in parameters.items():
            if name == "n_modes":
                self.fmu.setInteger([self.vr[name]], [int(value)])
            else:
                self.fmu.setReal([self.vr[name]], [float(value)])
        self.set(inputs)
        self.fmu.exitInitializationMode()
        return self

    def set(self, inputs: dict[str, float]) -> None:
        self.fmu.setReal([self.vr[n] for n in inputs], [float(v) for v in inputs.values()])

    def step(self, inputs: dict[str, float], dt: float) -> None:
        self.set(inputs)
        self.fmu.doStep(self.t, dt)
        self.t += dt

    def get(self, names=None) -> np.ndarray:
        names = self.outputs if names is None else names
        return np.array(self.fmu.getReal([self.vr[n] for n in names]))

    def close(self) -> None:
        self.fmu.terminate()
        self.fmu.freeInstance()


# -- build and cache --------------------------------------------------------------------
def test_ensure_fmus_builds_only_the_missing_bridge(k3_build, fmu_dir):
    folder, calls = k3_build
    assert [kwargs["models"] for _, kwargs in calls] == [[MODEL]]
    for name in ("VehicleTire.fmu", "Bridge.fmu"):  # untouched
        assert (folder / name).read_bytes() == (fmu_dir / name).read_bytes()
    assert builder.stale_fmus(folder, (K,)) == []
    assert builder.damaged_fmus(folder, (K,)) == []


def test_ensure_fmus_rebuilds_a_stale_or_damaged_k3_alone(k3_dir, tmp_path, monkeypatch):
    folder = tmp_path / "fmus"
    shutil.copytree(k3_dir, folder)
    built = []
    real = builder.build_fmus

    def recording(out_dir, contacts=(), models=None):
        built.append(list(models))
        return real(out_dir, contacts, models=models)

    monkeypatch.setattr(cache, "build_fmus", recording)
    cache.ensure_fmus(folder, contacts=K)
    cache.ensure_fmus(folder)  # K = 1: the existing callers
    assert built == []  # everything up to date: nothing built
    fmu = folder / f"{MODEL}.fmu"

    # Built from other sources: its stored hash differs.
    _rewrite(fmu, lambda name, data: b"0" * 64 + b"\n" if name.endswith("source.sha256")
             else data)
    assert builder.stale_fmus(folder, (K,)) == [MODEL]
    assert builder.stale_fmus(folder) == []  # the default set does not see it
    cache.ensure_fmus(folder, contacts=K)
    assert built == [[MODEL]]

    # Changed inside a valid zip after the build: rebuilt with a warning.
    _rewrite(fmu, lambda name, data: data.replace(b"def step(", b"def broken(", 1)
             if name.endswith("bridge/beam.py") else data)
    with pytest.warns(UserWarning, match=f"{MODEL}.fmu.*rebuilding"):
        cache.ensure_fmus(folder, contacts=K)
    assert built == [[MODEL], [MODEL]]
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        cache.ensure_fmus(folder, contacts=K)
    assert built == [[MODEL], [MODEL]]


def _rewrite(fmu, edit) -> None:
    original = fmu.with_suffix(".orig")
    fmu.rename(original)
    with zipfile.ZipFile(original) as src, zipfile.ZipFile(fmu, "w") as dst:
        for item in src.infolist():
            dst.writestr(item, edit(item.filename, src.read(item.filename)))
    original.unlink()


def test_cbv_build_contacts_writes_the_bridge_beside_the_others(tmp_path, capsys):
    out = tmp_path / "built"
    status, stdout, stderr = cbv(capsys, "build", "--contacts", str(K), "--out", str(out))
    assert status == 0, stderr
    fmus = sorted(p.name for p in out.glob("*.fmu"))
    assert fmus == ["Bridge.fmu", f"{MODEL}.fmu", "HalfCar.fmu", "VehicleTire.fmu"]
    assert f"{MODEL}: {out / f'{MODEL}.fmu'}" in stdout
    assert builder.stale_fmus(out, (K,)) == []
    assert builder.damaged_fmus(out, (K,)) == []
    assert read_model_description(str(out / f"{MODEL}.fmu")).coSimulation.modelIdentifier \
        == MODEL


# -- the model description and states ---------------------------------------------------
def test_k3_model_description_is_valid_and_numbers_the_contacts(k3_dir):
    path = k3_dir / f"{MODEL}.fmu"
    assert validate_fmu(str(path)) == []
    md = read_model_description(str(path))
    one = read_model_description(str(k3_dir / "Bridge.fmu"))
    assert md.coSimulation.modelIdentifier == MODEL and md.guid != one.guid
    names = [v.name for v in md.modelVariables]
    parameters = [v.name for v in one.modelVariables if v.causality == "parameter"]
    expected = (
        parameters
        + [f"contact[{k}].{q}" for k in range(1, K + 1) for q in QUANTITIES_IN]
        + [f"contact[{k}].{q}" for k in range(1, K + 1) for q in QUANTITIES_OUT]
        + ["sensor.w", "sensor.v", "sensor.a"]
    )
    assert names == expected
    assert [v.valueReference for v in md.modelVariables] == list(range(len(names)))
    by_name = {v.name: v for v in one.modelVariables}
    for v in md.modelVariables:  # each variable as the one-contact bridge has it
        twin = by_name[re.sub(r"^contact\[\d+\]", "contact[1]", v.name)]
        assert (v.causality, v.variability, v.type, v.start, v.unit) == \
            (twin.causality, twin.variability, twin.type, twin.start, twin.unit)
    with zipfile.ZipFile(path) as fmu:  # a package of its own
        assert f"resources/cbv_bridge_k{K}/bridge/beam.py" in fmu.namelist()
        assert not any(n.startswith("resources/cbv_bridge/") for n in fmu.namelist())


def k3_inputs(i: int, dt: float = 1e-3) -> dict[str, float]:
    t = (i + 1) * dt  # step-end values
    return {
        "contact[1].x": 5.0 * t, "contact[1].v": 5.0,
        "contact[1].Fz": 5.9e5 + 2e4 * np.sin(60.0 * t), "contact[1].My": 80.0 * np.cos(90.0 * t),
        "contact[2].x": 3.0 + 8.0 * t, "contact[2].v": 8.0,
        "contact[2].Fz": 3.1e5, "contact[2].My": -40.0 * np.sin(70.0 * t),
        "contact[3].x": 24.9 + 5.0 * t, "contact[3].v": 5.0,  # leaves the span: no load
        "contact[3].Fz": 0.0, "contact[3].My": 0.0,
    }


def test_k3_state_get_set_and_serialization_repeat_bit_for_bit(unzipped):
    parameters = {"n_modes": 4, "damping_ratio": 0.01, "sensor.x": 9.0}
    fmu = Bridge(unzipped[MODEL]).start(parameters, k3_inputs(-1))
    for i in range(40):
        fmu.step(k3_inputs(i), 1e-3)
    state = fmu.fmu.getFMUstate()
    blob = fmu.fmu.serializeFMUstate(state)
    t0 = fmu.t

    def run(instance):
        instance.t = t0
        rows = []
        for i in range(40, 70):
            instance.step(k3_inputs(i), 1e-3)
            rows.append(instance.get())
        return np.array(rows)

    first = run(fmu)
    fmu.fmu.setFMUstate(state)
    np.testing.assert_array_equal(run(fmu), first)
    fmu.fmu.freeFMUstate(state)
    fmu.close()

    fresh = Bridge(unzipped[MODEL], "fresh")
    fresh.fmu.setupExperiment(startTime=0.0)
    restored = fresh.fmu.deSerializeFMUstate(blob)
    fresh.fmu.setFMUstate(restored)
    fresh.fmu.freeFMUstate(restored)
    np.testing.assert_array_equal(run(fresh), first)
    fresh.close()


@pytest.mark.skipif(bool(builder.native_limitation()),
                    reason=builder.native_limitation() or "-")
def test_k3_runs_in_a_plain_c_host_as_in_fmpy(unzipped, tmp_path):
    """The native layer of Bridge_K3.fmu: a C host (no Python, no LD_PRELOAD) steps it
    under constant loads on contacts 2 and 3 as fmpy does, to rounding."""
    compiler = shutil.which(os.environ.get("CC", "cc")) or shutil.which("gcc")
    if compiler is None:
        pytest.skip("no C compiler to build the host")
    host = tmp_path / "fmi2_host"
    subprocess.run([compiler, "-O1", "-Wall", "-Werror", "-o", str(host),
                    str(HERE / "fmi2_host.c"), "-ldl"], check=True, capture_output=True)
    folder = unzipped[MODEL]
    md = read_model_description(folder)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    parameters = {"damping_ratio": 0.01}
    loads = {"contact[2].x": 10.0, "contact[2].v": 4.0, "contact[2].Fz": 5.0e5,
             "contact[3].x": 20.0, "contact[3].My": 1.0e4}
    recorded = ["contact[1].slope", "contact[2].w", "contact[2].slope_rate",
                "contact[3].w_rate", "sensor.w", "sensor.a"]
    lines = [f"fmu bridge {folder} {MODEL} {md.guid}"]
    lines += [f"param bridge R {vr[n]} {value!r}" for n, value in {**parameters,
                                                                   **loads}.items()]
    lines += [f"record bridge {vr[n]}" for n in recorded]
    config = tmp_path / "system.txt"
    config.write_text("\n".join(lines) + "\n")
    env = {k: v for k, v in os.environ.items()
           if k not in ("LD_PRELOAD", "PYTHONPATH", "PYTHONHOME", "VIRTUAL_ENV")}
    run = subprocess.run([str(host), str(config), "0.2", "0.001"], capture_output=True,
                         text=True, env=env, timeout=120)
    assert run.returncode == 0, run.stderr
    c_rows = np.array([[float(x) for x in line.split()] for line in run.stdout.splitlines()])

    fmu = Bridge(folder).start(parameters, loads)
    rows = []
    for _ in range(200):
        fmu.step({}, 1e-3)
        rows.append([fmu.t, *fmu.get(recorded)])
    fmu.close()
    rows = np.array(rows)
    assert c_rows.shape == rows.shape
    assert np.all(np.max(np.abs(rows[:, 1:]), axis=0) > 0)
    scale = np.max(np.abs(rows), axis=0)
    assert np.max(np.abs(c_rows - rows) / scale) <= 1e-12


# -- physics ----------------------------------------------------------------------------
def test_k3_with_only_contact_1_connected_is_the_one_contact_bridge(unzipped):
    """Both FMUs in one process (each its own package in sys.modules); contacts 2 and 3
    unconnected (every input at its start value 0)."""
    parameters = {"n_modes": 6, "damping_ratio": 0.015, "sensor.x": 10.0, "length": 30.0}
    names = [f"contact[1].{q}" for q in QUANTITIES_OUT] + ["sensor.w", "sensor.v", "sensor.a"]

    def inputs(i):
        t = (i + 1) * 1e-3
        return {"contact[1].x": -0.3 + 12.0 * t, "contact[1].v": 12.0,
                "contact[1].Fz": 5.9e5 + 2e4 * np.sin(60.0 * t),
                "contact[1].My": 900.0 * np.cos(90.0 * t)}

    one = Bridge(unzipped["Bridge"], "one").start(parameters, inputs(-1))
    many = Bridge(unzipped[MODEL], "many").start(parameters, inputs(-1))
    a, b = [one.get(names)], [many.get(names)]
    for i in range(2600):  # across the span and off it
        one.step(inputs(i), 1e-3)
        many.step(inputs(i), 1e-3)
        a.append(one.get(names))
        b.append(many.get(names))
    a, b = np.array(a), np.array(b)
    scale = np.max(np.abs(a), axis=0)
    assert np.all(scale > 0)
    assert np.max(np.abs(b - a) / scale) <= 1e-14
    one.close()
    many.close()


def fryba_midspan(beam: ModalBeam, P: float, v: float, t: np.ndarray) -> np.ndarray:
    """MODEL.md section 11: the undamped modes under a constant force ``P`` entering at
    ``x = 0`` at ``t = 0`` with speed ``v``, at midspan (0 before it enters)."""
    w = np.zeros_like(t)
    for k, omega in zip(beam.k, beam.omega, strict=True):
        Omega = k * np.pi * v / beam.length
        S = Omega / omega
        q = -(2.0 * P / (beam.mu * beam.length * omega**2)) * (
            np.sin(Omega * t) - S * np.sin(omega * t)) / (1.0 - S**2)
        w += np.sin(0.5 * k * np.pi) * q
    return np.where(t >= 0.0, w, 0.0)


# (P, v, entry time): contact k at x = v (t - t_entry), i.e. x0 = -v t_entry.
FORCES = ((5.886e5, 20.0, 0.0), (3.0e5, 15.0, 0.1), (1.5e5, 25.0, 0.3))
FRYBA_DT = 4e-5  # Newmark: 8.3e-6 of the peak at dt = 2e-4, 2.1e-6 at 1e-4, 3.3e-7 here


def test_k3_under_three_moving_forces_is_the_sum_of_fryba_closed_forms(unzipped):
    beam = ModalBeam(damping_ratio=0.0)
    dt = FRYBA_DT
    stop = min(t0 + beam.length / v for _, v, t0 in FORCES)  # until the first leaves
    n = int(round(stop / dt))
    steps = np.arange(n + 1)
    entry = [int(round(t0 / dt)) for _, _, t0 in FORCES]
    # Inputs are step-end values (MODEL.md section 8): row i holds the values at t_i,
    # set before the step that ends at t_i. A force is off the span before it enters.
    columns = []
    for (P, v, _), i0 in zip(FORCES, entry, strict=True):
        x = v * dt * (steps - i0)
        columns += [x, np.full(n + 1, v), np.where(x >= 0.0, P, 0.0), np.zeros(n + 1)]
    table = np.column_stack(columns)
    names = [f"contact[{k}].{q}" for k in range(1, K + 1) for q in QUANTITIES_IN]
    fmu = Bridge(unzipped[MODEL]).start({"damping_ratio": 0.0},
                                        dict(zip(names, table[0], strict=True)))
    c, slave = fmu.fmu.component, fmu.fmu
    in_vr = (fmi2ValueReference * len(names))(*(fmu.vr[m] for m in names))
    out_vr = (fmi2ValueReference * 1)(fmu.vr["sensor.w"])
    buffer, out = (fmi2Real * len(names))(), (fmi2Real * 1)()
    view = np.ctypeslib.as_array(buffer)
    w = np.zeros(n + 1)
    for i in range(1, n + 1):
        view[:] = table[i]
        assert slave.fmi2SetReal(c, in_vr, len(names), buffer) == 0
        assert slave.fmi2DoStep(c, (i - 1) * dt, dt, 1) == 0
        slave.fmi2GetReal(c, out_vr, 1, out)
        w[i] = out[0]
    fmu.close()
    t = dt * steps
    exact = sum(fryba_midspan(beam, P, v, t - t0) for P, v, t0 in FORCES)
    peak = np.max(np.abs(exact))
    error = np.max(np.abs(w - exact)) / peak
    assert error < 1e-6, error


def test_contact_set_is_the_loop_over_contacts():
    """The vectorized path of several contacts against the per-contact one, with
    contacts on, just off and far off the span, loaded or not."""
    beam = ModalBeam(n_modes=7, damping_ratio=0.03)
    loads = [ContactLoad(3.2, 5.0, 4.0e5, 120.0), ContactLoad(-0.2, 5.0, 1.0e4, -30.0),
             ContactLoad(0.0, 0.0, 0.0, 0.0), ContactLoad(31.0, 9.0, 0.0, 0.0)]
    rng = np.random.default_rng(7)
    loop, vector = BridgeModes(beam), BridgeModes(beam)
    loop.initialize(loads)
    vector.initialize(ContactSet.of(loads))
    for _ in range(50):
        loads = [ContactLoad(c.x + c.v * 1e-3, c.v, c.Fz * (1 + 0.01 * rng.standard_normal()),
                             c.My) for c in loads]
        loop.step(1e-3, loads)
        vector.step(1e-3, ContactSet.of(loads))
        scale = np.max(np.abs(loop.q))
        assert np.max(np.abs(vector.q - loop.q)) <= 1e-14 * scale
        got = np.reshape(vector.contact_kinematics(ContactSet.of(loads)), (4, len(loads)))
        want = np.array([[getattr(loop.kinematics(c.x, c.v), q) for c in loads]
                         for q in QUANTITIES_OUT])
        error = np.abs(got - want) / np.max(np.abs(want), axis=1, keepdims=True)
        assert np.max(error) <= 1e-14, error
    assert [c.Fz for c in ContactSet.of(loads)] == [c.Fz for c in loads]
