"""Cost of the FMU calls a co-simulation master makes every step, through fmpy.

One step is ``fmi2SetReal`` (the four coupling inputs), ``fmi2DoStep`` and
``fmi2GetReal`` (every Real output), called the way the master calls them:
fmpy's mirror of the C API with value-reference and value buffers made once
(``FMU2Slave.fmi2SetReal`` & co.). A state round trip is ``fmi2GetFMUstate``
plus ``fmi2SetFMUstate`` plus ``fmi2FreeFMUstate``, what an implicit master
pays per iteration. Figures are medians over many steps, in microseconds.
"""

from __future__ import annotations

import ctypes
import shutil
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np
from fmpy import extract, read_model_description
from fmpy.fmi2 import FMU2Slave, fmi2Real, fmi2ValueReference

from cbv_cosim.fmu_build.builder import build_fmus
from cbv_cosim.fmu_build.native import without_layer
from cbv_cosim.vehicle_tire.road import write_road_csv

STEPS = 3000
WARMUP = 200
STATE_ROUNDS = 2000
DT = 1e-3


def _instance(fmu: Path, unzip_dir: Path, parameters: dict[str, object],
              unzipped: str | None = None):
    """An initialized instance of ``fmu``, extracted into ``unzip_dir`` (or the folder
    ``unzipped`` holding it extracted already)."""
    md = read_model_description(str(fmu))
    if unzipped is None:
        unzipped = extract(str(fmu), unzipdir=str(unzip_dir))
    slave = FMU2Slave(guid=md.guid, unzipDirectory=unzipped,
                      modelIdentifier=md.coSimulation.modelIdentifier,
                      instanceName=unzip_dir.name)
    slave.instantiate(loggingOn=True)
    variables = {v.name: v for v in md.modelVariables}
    for name, value in parameters.items():
        vr = [variables[name].valueReference]
        kind = variables[name].type
        if kind == "Real":
            slave.setReal(vr, [float(value)])
        elif kind == "Integer":
            slave.setInteger(vr, [int(value)])
        else:
            slave.setString(vr, [str(value)])
    slave.setupExperiment(startTime=0.0, stopTime=(STEPS + WARMUP) * DT)
    slave.enterInitializationMode()
    slave.exitInitializationMode()
    return slave, variables


def _buffers(variables, names):
    vr = (fmi2ValueReference * len(names))(*(variables[n].valueReference for n in names))
    return vr, (fmi2Real * len(names))(), len(names)


def _step_cost(slave, variables, inputs: dict[str, np.ndarray],
               outputs: list[str] | None = None) -> float:
    """Median microseconds of set inputs + doStep + get ``outputs`` (default: all
    Real outputs)."""
    in_vr, in_buf, n_in = _buffers(variables, list(inputs))
    if outputs is None:
        outputs = [v.name for v in variables.values()
                   if v.causality == "output" and v.type == "Real"]
    out_vr, out_buf, n_out = _buffers(variables, outputs)
    values = np.column_stack(list(inputs.values()))
    view = np.ctypeslib.as_array(in_buf)
    c = slave.component
    set_real, do_step, get_real = slave.fmi2SetReal, slave.fmi2DoStep, slave.fmi2GetReal
    costs = []
    clock = time.perf_counter_ns
    for i in range(STEPS + WARMUP):
        view[:] = values[i]
        t0 = clock()
        set_real(c, in_vr, n_in, in_buf)
        do_step(c, i * DT, DT, 1)
        get_real(c, out_vr, n_out, out_buf)
        costs.append(clock() - t0)
    return statistics.median(costs[WARMUP:]) * 1e-3


def _state_cost(slave) -> float:
    """Median microseconds of one get + set + free of the FMU state."""
    c = slave.component
    state = ctypes.c_void_p()
    costs = []
    clock = time.perf_counter_ns
    for _ in range(STATE_ROUNDS):
        t0 = clock()
        slave.fmi2GetFMUstate(c, ctypes.byref(state))
        slave.fmi2SetFMUstate(c, state)
        slave.fmi2FreeFMUstate(c, ctypes.byref(state))
        costs.append(clock() - t0)
    return statistics.median(costs) * 1e-3


def fmu_step_costs(fmu_dir: Path | None = None) -> dict[str, float]:
    """Median cost in microseconds of one FMU step and of one state round trip.

    ``fmu_dir``: where ``VehicleTire.fmu`` and ``Bridge.fmu`` are; ``None``
    builds them into a temporary folder first. The vehicle runs over a rough
    road file and a sagging bridge, so that road sampling and contact changes
    are in the figure.
    """
    work = Path(tempfile.mkdtemp(prefix="cbv-bench-"))
    try:
        if fmu_dir is None:
            fmu_dir = work / "fmus"
            build_fmus(fmu_dir)
        fmu_dir = Path(fmu_dir)
        x = np.arange(-1.0, 5.0 * (STEPS + WARMUP) * DT + 1.0, 1e-3)
        z = 2e-3 * np.sin(2 * np.pi * x / 1.7) + 5e-4 * np.sin(2 * np.pi * x / 0.23)
        road_file = work / "road.csv"
        write_road_csv(road_file, x, z)
        t = DT * np.arange(1, STEPS + WARMUP + 1)
        sag = -0.05 * np.sin(np.pi * t / t[-1])
        vehicle_inputs = {
            "contact.w": sag, "contact.slope": 1e-3 * np.cos(np.pi * t / t[-1]),
            "contact.w_rate": np.gradient(sag, DT), "contact.slope_rate": np.zeros_like(t),
        }
        bridge_inputs = _bridge_inputs(t)
        results: dict[str, float] = {}
        for n in (25, 250):
            slave, variables = _instance(
                fmu_dir / "VehicleTire.fmu", work / f"vehicle{n}",
                {"tire_model": "RNMST", "n_springs": n, "road_file": str(road_file)},
            )
            results[f"vehicle RNMST {n} springs"] = _step_cost(slave, variables, vehicle_inputs)
            if n == 250:
                results["vehicle state get+set"] = _state_cost(slave)
            slave.terminate()
            slave.freeInstance()
        slave, variables = _instance(fmu_dir / "Bridge.fmu", work / "bridge", {"n_modes": 5})
        results["bridge 5 modes"] = _step_cost(slave, variables, bridge_inputs)
        results["bridge state get+set"] = _state_cost(slave)
        slave.terminate()
        slave.freeInstance()
        return results
    finally:
        shutil.rmtree(work, ignore_errors=True)


def _bridge_inputs(t: np.ndarray) -> dict[str, np.ndarray]:
    """One vehicle's load on contact[1], crossing at 5 m/s."""
    return {
        "contact[1].x": 5.0 * t, "contact[1].v": np.full_like(t, 5.0),
        "contact[1].Fz": 5.9e5 + 1e4 * np.sin(40 * t), "contact[1].My": 50.0 * np.sin(90 * t),
    }


def contacts_overhead(fmu_dir: Path, contacts: int, repeats: int = 5) -> float:
    """Cost of a step of ``Bridge_K<contacts>.fmu`` with only ``contact[1]`` connected
    (the others at their start values: not loaded) over that of ``Bridge.fmu``, both
    with the same calls (set contact[1]'s inputs, doStep, get contact[1]'s outputs and
    the sensor's): measured alternately in this run, fresh instances each round, the
    ratio of the medians over ``repeats`` rounds."""
    fmu_dir = Path(fmu_dir)
    work = Path(tempfile.mkdtemp(prefix="cbv-bench-contacts-"))
    try:
        t = DT * np.arange(1, STEPS + WARMUP + 1)
        inputs = _bridge_inputs(t)
        outputs = [f"contact[1].{n}" for n in ("w", "slope", "w_rate", "slope_rate")]
        outputs += ["sensor.w", "sensor.v", "sensor.a"]
        models = {"one": "Bridge", "many": f"Bridge_K{int(contacts)}"}
        folders = {key: extract(str(fmu_dir / f"{model}.fmu"), unzipdir=str(work / key))
                   for key, model in models.items()}
        costs: dict[str, list[float]] = {key: [] for key in models}
        for r in range(repeats):
            for key in models:
                slave, variables = _instance(fmu_dir / f"{models[key]}.fmu",
                                             work / f"{key}{r}", {"n_modes": 5},
                                             unzipped=folders[key])
                costs[key].append(_step_cost(slave, variables, inputs, outputs))
                slave.terminate()
                slave.freeInstance()
        return statistics.median(costs["many"]) / statistics.median(costs["one"])
    finally:
        shutil.rmtree(work, ignore_errors=True)


def layer_overhead(fmu_dir: Path, repeats: int = 2) -> dict[str, float]:
    """Cost with the native layer over cost with pythonfmu's own binary, per call
    kind, in a Python host: both variants measured alternately in this run, the
    ratio of their medians over ``repeats`` rounds."""
    work = Path(tempfile.mkdtemp(prefix="cbv-bench-plain-"))
    try:
        for name in ("VehicleTire.fmu", "Bridge.fmu"):
            without_layer(Path(fmu_dir) / name, work / name)
        runs: dict[str, list[dict[str, float]]] = {"layer": [], "plain": []}
        for _ in range(repeats):
            runs["layer"].append(fmu_step_costs(Path(fmu_dir)))
            runs["plain"].append(fmu_step_costs(work))
        return {name: statistics.median(r[name] for r in runs["layer"])
                / statistics.median(r[name] for r in runs["plain"])
                for name in runs["layer"][0]}
    finally:
        shutil.rmtree(work, ignore_errors=True)


__all__ = ["contacts_overhead", "fmu_step_costs", "layer_overhead"]
