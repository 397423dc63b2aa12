"""Co-simulation master: VehicleTire.fmu and Bridge.fmu coupled through fmpy
(MODEL.md section 8).

Each communication step is the fixed point of the coupling data. The implicit
loop reads as the algorithm: checkpoint both FMUs, predict the coupling data,
then repeat {advance both FMUs, exchange, test convergence, restore} until the
interface residual is below the tolerance; a converged step solves exactly the
monolithic Newmark equations. Explicit coupling advances once with the data
held from the previous step.

The master knows FMI, the CONTRACT.md variable names and coupling; it does not
import the FMUs' physics.
"""

from __future__ import annotations

import math
import os
import tempfile
import time
import warnings
from collections.abc import Callable
from pathlib import Path

import numpy as np

from .common.errors import ConvergenceError
from .coupling import make_acceleration
from .fmu_runner import FMICallException, FMUError, FmuRunner
from .results import Results
from .scenario import Scenario
from .vehicle_tire.road import RoadProfile, write_road_csv

VEHICLE_IN = ["contact.w", "contact.slope", "contact.w_rate", "contact.slope_rate"]
VEHICLE_OUT = ["contact.x", "contact.v", "contact.Fz", "contact.My"]
BRIDGE_IN = ["contact[1].x", "contact[1].v", "contact[1].Fz", "contact[1].My"]
BRIDGE_OUT = ["contact[1].w", "contact[1].slope", "contact[1].w_rate", "contact[1].slope_rate"]

# Recorded outputs and the result columns they become (CONTRACT.md).
VEHICLE_RECORD = {
    "contact.x": "x", "u_v": "u_v", "v_v": "v_v", "a_v": "a_v", "u_t": "u_t", "v_t": "v_t",
    "a_t": "a_t", "tire.Fz": "Fz", "contact.Fx": "Fx", "contact.My": "My",
    "contact.stiffness": "contact_stiffness", "contact.Fz": "Fz_bridge",
}
BRIDGE_RECORD = {"sensor.w": "w_mid", "sensor.v": "v_mid", "sensor.a": "a_mid",
                 "contact[1].w": "w_contact"}
PROGRESS_EVERY = 50


class CouplingError(ConvergenceError):
    """The coupling iteration did not converge, or an FMU failed during the run."""


def vehicle_parameters(s: Scenario, road_file: str) -> dict[str, object]:
    v, t = s.vehicle, s.tire
    return {
        "m_v": v.m_v, "m_t": v.m_t, "k_s": v.k_s, "c_s": v.c_s, "g": v.g,
        "k_t": t.k_t, "c_t": t.c_t, "speed": v.speed, "x_start": v.x_start,
        "tire_model": t.model, "n_springs": t.n_springs,
        "footprint_length": t.footprint_length, "tire_radius": t.radius,
        "spring_exponent": t.exponent, "road_file": road_file,
        "initial_state": v.initial_state, "bridge_length": s.bridge.length,
    }


def bridge_parameters(s: Scenario) -> dict[str, object]:
    b = s.bridge
    return {
        "length": b.length, "E": b.E, "I": b.I, "A": b.A, "rho": b.rho,
        "n_modes": b.modes, "damping_ratio": b.damping_ratio, "sensor.x": b.sensor,
    }


def _finite(values: np.ndarray, names: list[str], fmu: str, t: float) -> np.ndarray:
    """The outputs, unless one is NaN or infinite: then stop before it spreads."""
    if not math.isfinite(values.sum()):
        bad = ", ".join(f"{n} = {v}" for n, v in zip(names, values, strict=True)
                        if not math.isfinite(v))
        raise CouplingError(f"non-finite output of the {fmu} FMU at t = {t:.9g} s: {bad}", t)
    return values


class Coupled:
    """The two FMU instances and the signal sets the master exchanges."""

    def __init__(self, vehicle: FmuRunner, bridge: FmuRunner):
        self.vehicle, self.bridge = vehicle, bridge
        self.v_in, self.v_out = vehicle.signals(VEHICLE_IN), vehicle.signals(VEHICLE_OUT)
        self.b_in, self.b_out = bridge.signals(BRIDGE_IN), bridge.signals(BRIDGE_OUT)
        self.v_rec = vehicle.signals(list(VEHICLE_RECORD))
        self.v_rec_int = vehicle.integer_signals(["contact.n_active"])
        self.b_rec = bridge.signals(list(BRIDGE_RECORD))

    def step_vehicle(self, t: float, dt: float, y: np.ndarray) -> np.ndarray:
        self.vehicle.write(self.v_in, y)
        self.vehicle.do_step(t, dt)
        return _finite(self.vehicle.read(self.v_out), self.v_out.names, "vehicle", t + dt)

    def step_bridge(self, t: float, dt: float, z: np.ndarray) -> np.ndarray:
        self.bridge.write(self.b_in, z)
        self.bridge.do_step(t, dt)
        return _finite(self.bridge.read(self.b_out), self.b_out.names, "bridge", t + dt)

    def save(self):
        return self.vehicle.get_state(), self.bridge.get_state()

    def restore(self, states) -> None:
        self.vehicle.set_state(states[0])
        self.bridge.set_state(states[1])

    def free(self, states) -> None:
        self.vehicle.free_state(states[0])
        self.bridge.free_state(states[1])


class Scheme:
    """How one evaluation ``x -> H(x)`` of the coupling data advances both FMUs."""

    def initial(self, c: Coupled) -> np.ndarray:
        raise NotImplementedError

    def evaluate(self, c: Coupled, t: float, dt: float, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class VehicleFirst(Scheme):
    """Gauss-Seidel: the vehicle steps on the bridge kinematics ``x``, then the bridge."""

    def initial(self, c):
        return c.bridge.read(c.b_out)

    def evaluate(self, c, t, dt, x):
        return c.step_bridge(t, dt, c.step_vehicle(t, dt, x))


class BridgeFirst(Scheme):
    """Gauss-Seidel: the bridge steps on the contact load ``x``, then the vehicle."""

    def initial(self, c):
        return c.vehicle.read(c.v_out)

    def evaluate(self, c, t, dt, x):
        return c.step_vehicle(t, dt, c.step_bridge(t, dt, x))


class Jacobi(Scheme):
    """Both step at once on ``x = [bridge kinematics, contact load]``."""

    def initial(self, c):
        return np.concatenate([c.bridge.read(c.b_out), c.vehicle.read(c.v_out)])

    def evaluate(self, c, t, dt, x):
        z = c.step_vehicle(t, dt, x[:4])
        y = c.step_bridge(t, dt, x[4:])
        return np.concatenate([y, z])


def make_scheme(scheme: str, order: str) -> Scheme:
    if scheme == "jacobi":
        return Jacobi()
    return VehicleFirst() if order == "vehicle-first" else BridgeFirst()


def default_fmu_dir() -> Path:
    env = os.environ.get("CBV_FMU_DIR")
    if env:
        return Path(env)
    cache = os.environ.get("XDG_CACHE_HOME") or os.path.join(Path.home(), ".cache")
    return Path(cache) / "cbv-cosim" / "fmus"


def ensure_fmus(fmu_dir: Path | None) -> Path:
    """The folder holding up-to-date FMUs, building them if missing or stale."""
    from .build import build_fmus, fmus_are_stale

    fmu_dir = default_fmu_dir() if fmu_dir is None else Path(fmu_dir)
    if fmus_are_stale(fmu_dir):
        build_fmus(fmu_dir)
    return fmu_dir


def _initialize(c: Coupled, s: Scenario, road_file: str, stop_time: float) -> None:
    """Start both FMUs consistently: the bridge from the vehicle's initial load."""
    v, b = c.vehicle, c.bridge
    v.setup(0.0, stop_time)
    v.set_parameters(vehicle_parameters(s, road_file))
    v.enter_initialization()
    v.exit_initialization()
    b.setup(0.0, stop_time)
    b.set_parameters(bridge_parameters(s))
    b.enter_initialization()
    b.write(c.b_in, v.read(c.v_out))
    b.exit_initialization()
    v.write(c.v_in, b.read(c.b_out))


def solve_cosim(
    scenario: Scenario,
    road: RoadProfile | None,
    progress: Callable[[int, dict], None] | None = None,
    fmu_dir: str | Path | None = None,
) -> Results:
    """Run a scenario through the FMU pair with the scenario's coupling settings."""
    if fmu_dir is None:
        fmu_dir = ensure_fmus(None)
    else:
        # FMUs the caller chose are used as they are, never rebuilt over.
        fmu_dir = Path(fmu_dir)
        for name in ("VehicleTire.fmu", "Bridge.fmu"):
            if not (fmu_dir / name).is_file():
                raise FMUError(f"{fmu_dir / name} not found: build the FMUs first (cbv build)")
    with tempfile.TemporaryDirectory(prefix="cbv-run-") as work:
        road_file = ""
        if road is not None and scenario.road.type != "flat":
            road_file = str(Path(work) / "road.csv")
            write_road_csv(road_file, road.x, road.z)
        vehicle = bridge = None
        try:
            vehicle = FmuRunner(fmu_dir / "VehicleTire.fmu", "vehicle", Path(work) / "vehicle")
            bridge = FmuRunner(fmu_dir / "Bridge.fmu", "bridge", Path(work) / "bridge")
            results = _run(scenario, Coupled(vehicle, bridge), road_file, progress)
        finally:
            for runner in (vehicle, bridge):
                if runner is not None:
                    runner.close()
    if road is not None:
        results.road_x, results.road_z = road.x, road.z
    return results


def _run(s: Scenario, c: Coupled, road_file: str, progress) -> Results:
    cfg = s.coupling
    implicit = cfg.method == "implicit"
    dt, n_steps = s.simulation.dt, s.n_steps
    scheme = make_scheme(cfg.scheme, cfg.order)
    accel = make_acceleration(cfg.acceleration)
    max_iter = cfg.max_iterations if implicit else 1
    tol = cfg.tolerance

    names = ["t", *VEHICLE_RECORD.values(), "n_active", *BRIDGE_RECORD.values(),
             "iterations", "residual"]
    table = np.zeros((n_steps + 1, len(names)))
    n_v = len(VEHICLE_RECORD)

    def record(i: int, t: float, iterations: int, residual: float) -> None:
        row = table[i]
        row[0] = t
        row[1:1 + n_v] = c.vehicle.read(c.v_rec)
        row[1 + n_v] = c.vehicle.read_integers(c.v_rec_int)[0]
        row[2 + n_v:-2] = c.bridge.read(c.b_rec)
        row[-2], row[-1] = iterations, residual

    wall0 = time.perf_counter()
    t = 0.0
    unconverged = 0
    try:
        _initialize(c, s, road_file, s.stop_time)
        record(0, 0.0, 0, 0.0)
        x_prev = x_now = scheme.initial(c)
        scale = np.maximum(np.abs(x_now), np.finfo(float).tiny)
        total_iter = 0
        max_seen = 0
        for n in range(n_steps):
            t = n * dt
            checkpoint = c.save() if implicit else None
            accel.start_step()
            # Predictor: linear extrapolation of the accepted coupling data.
            x = 2.0 * x_now - x_prev if implicit and n > 0 else x_now.copy()
            residual = np.inf
            for k in range(1, max_iter + 1):
                if k > 1:
                    c.restore(checkpoint)
                x_tilde = scheme.evaluate(c, t, dt, x)
                if not implicit:
                    break
                np.maximum(scale, np.abs(x_tilde), out=scale)
                residual = float(np.max(np.abs(x_tilde - x) / scale))
                if residual <= tol:
                    break
                x = accel.next_iterate(x, x_tilde, scale)
            else:
                if not cfg.accept_unconverged:
                    raise CouplingError(
                        f"coupling did not converge at t = {t + dt:.9g} s: relative interface "
                        f"residual {residual:.3g} > tolerance {tol:g} after {max_iter} iterations",
                        t + dt,
                    )
                unconverged += 1
            accel.end_step()
            if checkpoint is not None:
                c.free(checkpoint)
            x_prev, x_now = x_now, x_tilde
            total_iter += k
            max_seen = max(max_seen, k)
            record(n + 1, (n + 1) * dt, k, residual if implicit else 0.0)
            if progress is not None and (n + 1) % PROGRESS_EVERY == 0:
                progress(PROGRESS_EVERY, {"iterations": k})
    except FMICallException as exc:  # a call the runner does not wrap (reads, writes)
        raise CouplingError(f"FMU call failed at t = {t + dt:.9g} s: {exc}", t + dt) from None
    if progress is not None and n_steps % PROGRESS_EVERY:
        progress(n_steps % PROGRESS_EVERY, {})
    if unconverged:
        warnings.warn(
            f"{unconverged} communication steps accepted without convergence", stacklevel=2
        )
    wall = time.perf_counter() - wall0

    columns = {name: table[:, j].copy() for j, name in enumerate(names)}
    iters = columns["iterations"][1:]
    coupling = {
        "method": cfg.method,
        "scheme": cfg.scheme,
        "acceleration": cfg.acceleration if implicit else "none",
        "tolerance": tol if implicit else None,
        "iterations_mean": float(iters.mean()) if iters.size else 0.0,
        "iterations_max": int(iters.max()) if iters.size else 0,
        "residual_max": float(columns["residual"][1:].max()) if implicit and iters.size else 0.0,
        "unconverged_steps": unconverged,
    }
    return Results(
        scenario=s,
        columns=columns,
        spring_offsets=np.zeros(0),
        coupling=coupling,
        wall_time_s=wall,
    )


__all__ = ["solve_cosim", "CouplingError", "FMUError", "ensure_fmus", "default_fmu_dir"]
