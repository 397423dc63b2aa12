"""Co-simulation master: the FMU instances of the coupled system through fmpy
(MODEL.md section 8).

Each communication step is the fixed point of the coupling data. The implicit
loop reads as the algorithm: checkpoint the FMUs, predict the coupling data,
then repeat {advance the FMUs, exchange, test convergence, restore} until the
interface residual is below the tolerance; a converged step solves exactly the
monolithic Newmark equations. Explicit coupling advances once with the data
held from the previous step.

The master knows FMI, the CONTRACT.md variable names and coupling; it does not
import the FMUs' physics. The system it runs is data (:mod:`cbv_cosim.system`).
"""

from __future__ import annotations

import tempfile
import warnings
from pathlib import Path

import numpy as np

from cbv_cosim.errors import InputError
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.interrupts import check_interrupted, deferred_signals
from cbv_cosim.results import Results
from cbv_cosim.results.data import vehicle_column
from cbv_cosim.roughness import per_vehicle
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.cosim.accelerations import make_acceleration
from cbv_cosim.solvers.cosim.coupled import Coupled, CouplingError
from cbv_cosim.solvers.cosim.fmu_runner import FMICallException, FMUError, FmuRunner
from cbv_cosim.solvers.cosim.schemes import make_scheme
from cbv_cosim.solvers.driver import Progress, Stepper, integrate, iteration_figures
from cbv_cosim.system import (
    BRIDGE_MODEL,
    HALF_CAR_MODEL,
    VEHICLE_MODEL,
    VEHICLE_MODELS,
    System,
    coupled_system,
    is_bridge_model,
)
from cbv_cosim.vehicle_tire.road import RoadProfile, write_road_csv

# Recorded outputs of each model and the result columns they become (CONTRACT.md).
RECORD = {
    VEHICLE_MODEL: {
        "contact.x": "x", "u_v": "u_v", "v_v": "v_v", "a_v": "a_v", "u_t": "u_t",
        "v_t": "v_t", "a_t": "a_t", "tire.Fz": "Fz", "contact.Fx": "Fx", "contact.My": "My",
        "contact.stiffness": "contact_stiffness", "contact.Fz": "Fz_bridge",
    },
    BRIDGE_MODEL: {"sensor.w": "w_mid", "sensor.v": "v_mid", "sensor.a": "a_mid",
                   "contact[1].w": "w_contact"},
}
RECORD_INTEGERS = {VEHICLE_MODEL: {"contact.n_active": "n_active"}, BRIDGE_MODEL: {}}
# A half car's outputs and their columns (HALF_CAR_COLUMNS, MODEL.md section 14).
RECORD[HALF_CAR_MODEL] = {
    **{n: n for n in ("u_b", "v_b", "a_b", "theta", "theta_rate", "theta_acc")},
    **{k: v for i in (1, 2) for k, v in (
        (f"contact[{i}].x", f"x{i}"), (f"u_t{i}", f"u_t{i}"), (f"v_t{i}", f"v_t{i}"),
        (f"a_t{i}", f"a_t{i}"), (f"tire[{i}].Fz", f"Fz{i}"), (f"contact[{i}].Fx", f"Fx{i}"),
        (f"contact[{i}].My", f"My{i}"), (f"contact[{i}].stiffness", f"contact_stiffness{i}"),
        (f"contact[{i}].Fz", f"Fz_bridge{i}"))},
}
RECORD_INTEGERS[HALF_CAR_MODEL] = {f"contact[{i}].n_active": f"n_active{i}" for i in (1, 2)}


def _records(system: System, instance) -> tuple[dict[str, str], dict[str, str]]:
    """The Real and Integer outputs recorded from ``instance`` and their columns: as
    RECORD for a lone quarter car; otherwise (MODEL.md sections 12 and 14) each
    vehicle's columns carry its name (``v2.u_v``), and the bridge's ``contact[j].w`` is
    the column of the vehicle port it feeds (``v2.w_contact``, ``v3.w_contact1``)."""
    single = [i.name for i in system if i.model in VEHICLE_MODELS] == ["vehicle"]
    model = BRIDGE_MODEL if is_bridge_model(instance.model) else instance.model
    reals, integers = dict(RECORD[model]), dict(RECORD_INTEGERS[model])
    if single:
        return reals, integers
    if model == BRIDGE_MODEL:
        reals = {k: v for k, v in reals.items() if not k.startswith("contact[")}
        for c in system.outputs(instance.name):
            if c.output.endswith("].w"):
                port = c.input[:-len(".w")]  # "contact" or "contact[k]"
                suffix = port[len("contact["):-1] if port.endswith("]") else ""
                reals[c.output] = vehicle_column(c.target, f"w_contact{suffix}")
        return reals, integers
    return ({k: vehicle_column(instance.name, v) for k, v in reals.items()},
            {k: vehicle_column(instance.name, v) for k, v in integers.items()})


class CosimStepper(Stepper):
    """One communication step of the coupled FMUs, explicit or implicit."""

    iterations = "iterations"

    def __init__(self, scenario: Scenario, coupled: Coupled):
        cfg = scenario.coupling
        self.s, self.c, self.cfg = scenario, coupled, cfg
        self.implicit = cfg.method == "implicit"
        self.dt = scenario.simulation.dt
        self.scheme = make_scheme(cfg.scheme, cfg.order)
        self.accel = make_acceleration(cfg.acceleration)
        self.max_iter = cfg.max_iterations if self.implicit else 1
        self.unconverged = 0
        self.residual = self.residual_max = 0.0
        self.k = 0
        # Columns: "t", then per instance its Real records, then its Integer records.
        self._reads = []
        columns = ["t"]
        for instance in coupled.system:
            runner = coupled.runners[instance.name]
            reals, integers = _records(coupled.system, instance)
            self._reads.append((runner, runner.signals(list(reals)),
                                runner.integer_signals(list(integers)) if integers else None))
            columns += [*reals.values(), *integers.values()]
        self.columns = (*columns, "iterations", "residual")

    def initialize(self) -> None:
        self.c.initialize(self.s.stop_time)
        self.x_prev = self.x_now = self.scheme.initial(self.c)
        self.scale = np.maximum(np.abs(self.x_now), np.finfo(float).tiny)

    def step(self, n: int) -> int:
        c, dt, accel, implicit = self.c, self.dt, self.accel, self.implicit
        t = n * dt
        try:
            checkpoint = c.save() if implicit else None
            accel.start_step()
            # Predictor: linear extrapolation of the accepted coupling data.
            x = 2.0 * self.x_now - self.x_prev if implicit and n > 0 else self.x_now.copy()
            residual = np.inf
            for k in range(1, self.max_iter + 1):  # noqa: B007 (read after the loop)
                if k > 1:
                    c.restore(checkpoint)
                x_tilde = self.scheme.evaluate(c, t, dt, x)
                if not implicit:
                    break
                np.maximum(self.scale, np.abs(x_tilde), out=self.scale)
                change = x_tilde - x
                np.abs(change, out=change)
                change /= self.scale
                residual = float(change.max())
                if residual <= self.cfg.tolerance:
                    break
                x = accel.next_iterate(x, x_tilde, self.scale)
            else:
                self._unconverged(t + dt, residual)
            accel.end_step()
            if checkpoint is not None:
                c.free(checkpoint)
        except FMICallException as exc:  # a call the runner does not wrap (reads, writes)
            raise CouplingError(f"FMU call failed at t = {t + dt:.9g} s: {exc}", t + dt) from None
        self.x_prev, self.x_now = self.x_now, x_tilde
        self.k, self.residual = k, residual if implicit else 0.0
        self.residual_max = max(self.residual_max, self.residual)
        return k

    def _unconverged(self, t: float, residual: float) -> None:
        cfg = self.cfg
        if not cfg.accept_unconverged:
            raise CouplingError(
                f"coupling did not converge at t = {t:.9g} s: relative interface residual "
                f"{residual:.3g} > tolerance {cfg.tolerance:g} after {cfg.max_iterations} "
                "iterations", t)
        self.unconverged += 1

    def record(self, n: int, row: np.ndarray) -> None:
        row[0] = n * self.dt
        j = 1
        for runner, reals, integers in self._reads:
            row[j:j + reals.n] = runner.read(reals)
            j += reals.n
            if integers is not None:
                row[j:j + integers.n] = runner.read_integers(integers)
                j += integers.n
        row[j], row[j + 1] = self.k, self.residual

    def statistics(self, iterations: np.ndarray) -> dict:
        cfg, implicit = self.cfg, self.implicit
        if self.unconverged:
            warnings.warn(f"{self.unconverged} communication steps accepted without "
                          "convergence", stacklevel=4)
        return {
            "method": cfg.method,
            "scheme": cfg.scheme,
            "acceleration": cfg.acceleration if implicit else "none",
            "tolerance": cfg.tolerance if implicit else None,
            **iteration_figures(iterations),
            "residual_max": self.residual_max,
            "unconverged_steps": self.unconverged,
        }


def solve_cosim(
    scenario: Scenario,
    road: RoadProfile | None,
    progress: Progress | None = None,
    fmu_dir: str | Path | None = None,
) -> Results:
    """Run a scenario through its FMUs with the scenario's coupling settings."""
    contacts = scenario.contact_points
    if fmu_dir is None:
        fmu_dir = ensure_fmus(None, contacts=contacts)
    else:
        # FMUs the caller chose are used as they are, never rebuilt over.
        fmu_dir = Path(fmu_dir)
    roads = per_vehicle(scenario, road)
    with tempfile.TemporaryDirectory(prefix="cbv-run-") as work:
        # One file per lane: vehicles on the same road read the same file.
        files: dict[int, str] = {}
        road_files = []
        for spec, profile in zip(scenario.fleet, roads, strict=True):
            if profile is None or scenario.road_of(spec).type == "flat":
                road_files.append("")
                continue
            if id(profile) not in files:
                files[id(profile)] = str(Path(work) / f"road{len(files) or ''}.csv")
                write_road_csv(files[id(profile)], profile.x, profile.z)
            road_files.append(files[id(profile)])
        system = coupled_system(scenario, road_files)
        runners: dict[str, FmuRunner] = {}
        # Signals wait from the first FMU call to the last (FMU code is never cut short).
        with deferred_signals():
            try:
                for instance in system:
                    runners[instance.name] = FmuRunner(_fmu(fmu_dir, instance.model),
                                                       instance.name, Path(work) / instance.name)
                    check_interrupted(0.0)
                stepper = CosimStepper(scenario, Coupled(system, runners))
                results = integrate(stepper, scenario, progress)
            finally:
                for runner in runners.values():
                    runner.close()
    if roads[0] is not None:
        results.road_x, results.road_z = roads[0].x, roads[0].z
    return results


def _fmu(fmu_dir: Path, model: str) -> Path:
    path = fmu_dir / f"{model}.fmu"
    if not path.is_file():
        raise InputError(f"{path} not found: build the FMUs first (cbv build)")
    return path


__all__ = ["CosimStepper", "CouplingError", "FMUError", "RECORD", "System", "solve_cosim"]
