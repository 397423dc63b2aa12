"""Monolithic reference solver: quarter car, footprint and beam modes in one
Newmark system, iterated by Newton on the full Jacobian each step (MODEL.md
sections 2-7).

It uses the FMU folders' physics (quarter car, contact models, road sampling,
modal beam, Newmark), never a copy. The interface kinematics are the same linear
patch the co-simulation exchanges (MODEL.md section 8); ``patch = "exact"``
instead evaluates the beam under every spring, so the patch error can be measured.

Where a spring touches down with a positive compression rate its force jumps
(MODEL.md section 4); if a step's solution sits on such a jump, Newton cycles
between the two sides. With the linear patch that step is then solved by a block
iteration that reaches the solution of the law's closed graph (docs/MODEL.md,
"Choices beyond the model"); Newton stays the method of every other step.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from scipy.linalg import lapack

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.common.newmark import Newmark
from cbv_cosim.results import Results
from cbv_cosim.results.data import BRIDGE_COLUMNS, VEHICLE_COLUMNS, vehicle_column
from cbv_cosim.roughness import per_vehicle
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.driver import Progress, Stepper, integrate, iteration_figures
from cbv_cosim.system import (
    VEHICLE_MODEL,
    System,
    coupled_system,
    is_bridge_model,
    vehicle_names,
)
from cbv_cosim.vehicle_tire.contact import make_contact
from cbv_cosim.vehicle_tire.quarter_car import QuarterCar
from cbv_cosim.vehicle_tire.road import RoadProfile
from cbv_cosim.vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleOutputs, VehicleTire

NEWTON_TOL = 1e-13  # on every displacement unknown (m; modal coordinates in m too)
NEWTON_MAX_ITER = 60
# Fallback at a touchdown: the modal iterate (which fixes the four interface
# kinematics) must change by at most this, relative, between block iterations.
BLOCK_TOL = 1e-13
BLOCK_MAX_ITER = 300


class Wheel:
    """One vehicle of the monolithic system: its quarter car on its footprint, and
    where its two DOFs ``[u_v, u_t]`` sit in the system's unknowns."""

    def __init__(self, index: int, car: QuarterCar, footprint: Footprint, velocity: float,
                 x_start: float, initial_state: str):
        self.index = index
        self.dofs = (2 * index, 2 * index + 1)  # body, wheel
        self.car, self.footprint, self.contact = car, footprint, footprint.contact
        self.velocity, self.x_start = float(velocity), float(x_start)
        self.speed = abs(self.velocity)
        self.initial_state = initial_state
        self.vehicle = VehicleTire(car, footprint, self.speed, self.x_start,
                                   1 if self.velocity > 0 else -1)

    def x_c(self, t: float) -> float:
        return self.x_start + self.velocity * t


def build_models(system: System, roads) -> tuple[list[Wheel], ModalBeam]:
    """The physics objects of a coupled system: each vehicle's quarter car and
    footprint, and the beam, from the parameters its FMU instances would be given
    (one source for both solvers). ``roads``: the road of each vehicle, in order."""
    bridge = next(i for i in system if is_bridge_model(i.model))
    b = bridge.parameters
    beam = ModalBeam(b["length"], b["E"], b["I"], b["A"], b["rho"], b["n_modes"],
                     b["damping_ratio"])
    vehicles = [i for i in system if i.model == VEHICLE_MODEL]
    wheels = []
    for j, (instance, road) in enumerate(zip(vehicles, roads, strict=True)):
        v = instance.parameters
        car = QuarterCar(m_v=v["m_v"], m_t=v["m_t"], k_s=v["k_s"], c_s=v["c_s"], g=v["g"])
        contact = make_contact(v["tire_model"], v["k_t"], v["c_t"], v["n_springs"],
                               v["footprint_length"], v["spring_exponent"], v["tire_radius"])
        sign = -1.0 if v["direction"] == "right-to-left" else 1.0
        wheels.append(Wheel(j, car, Footprint(contact, road, v["bridge_length"]),
                            sign * v["speed"], v["x_start"], v["initial_state"]))
    return wheels, beam


class NewmarkSystem:
    """The monolithic system's matrices: each vehicle's DOFs ``[u_v, u_t]`` in turn,
    then the modal coordinates ``q`` (from index ``nv``)."""

    def __init__(self, wheels: list[Wheel], beam: ModalBeam, patch: str = "linear"):
        if patch not in ("linear", "exact"):
            raise ValueError(f"patch must be 'linear' or 'exact', got {patch!r}")
        self.wheels, self.beam, self.patch = wheels, beam, patch
        m = beam.n_modes
        self.nv = nv = 2 * len(wheels)
        n = nv + m
        self.M = np.zeros((n, n))
        self.C = np.zeros((n, n))
        self.K = np.zeros((n, n))
        self.Fg = np.zeros(n)
        for w in wheels:
            d = slice(w.dofs[0], w.dofs[1] + 1)
            self.M[d, d], self.C[d, d], self.K[d, d] = w.car.mass, w.car.damping, w.car.stiffness
            self.Fg[d] = w.car.gravity
        idx = np.arange(nv, n)
        self.M[idx, idx] = beam.modal_mass
        self.C[idx, idx] = beam.modal_damping
        self.K[idx, idx] = beam.modal_stiffness

    def patch_matrices(self, wheel: Wheel, x_c: float) -> tuple[np.ndarray, np.ndarray]:
        """``P = dh_i/dq`` and ``Pd = dh_i'/dq`` (the convective part) at contact ``x_c``.

        Linear patch: ``h_i = w(x_c) + w'(x_c) xi_i`` on the bridge (MODEL.md
        section 8); exact: ``h_i = w(x_c + xi_i)``. In both ``dh_i'/dq' = P``.
        """
        xi = wheel.contact.xi
        on = wheel.footprint.on_bridge(x_c)[:, None]
        v = wheel.velocity
        if self.patch == "linear":
            phi, dphi, ddphi = self.beam.shapes(x_c)
            P = on * (phi + xi[:, None] * dphi)
            Pd = on * (v * (dphi + xi[:, None] * ddphi))
        else:
            phi, dphi, _ = self.beam.shapes(x_c + xi)
            P = on * phi
            Pd = on * (v * dphi)
        return P, Pd


def _newton_cycles(du: np.ndarray, du_prev: np.ndarray | None) -> bool:
    """Whether Newton's last two corrections undo each other: the two-cycle of Newton
    across a jump of the spring law (each side's linearization points to the other)."""
    if du_prev is None:
        return False
    size = float(np.max(np.abs(du)))
    return size > 0.0 and float(np.max(np.abs(du + du_prev))) <= 0.1 * size


class _BlockStep:
    """One step solved by blocks, vehicles then bridge, on the linear patch (MODEL.md
    section 8): the fallback where Newton cycles across a touchdown jump.

    The vehicle block is :meth:`VehicleTire.step` itself, the safeguarded scalar solve
    that takes the closed graph of the spring law where it jumps, against the bridge
    kinematics at the contact centre of the current modal iterate (the four values
    the co-simulation exchanges), for every vehicle in turn. The bridge block is the
    exact solve of the decoupled modal rows under the resulting ``(Fz_bridge, My)``
    of all vehicles. It is the Gauss-Seidel fixed point of an implicit co-simulation
    step, relaxed by a fixed ``omega = 1/(1 + rho)``: ``rho`` bounds the loop gain,
    summed over the vehicles: each wheel's dynamic stiffness ``S`` (the most the
    vehicle can answer a road displacement with, when a touching spring pins the
    wheel to the road) plus four times the tire's tangent stiffness (the springs
    around it), times the largest modal compliance under one of its springs. The
    vehicles' answers are monotone and the bridge's compliance symmetric positive,
    so (up to the small convective terms of the rates) the block map's gain lies in
    ``[-rho_true, 0]``; the relaxed map then contracts for any
    ``rho_true < 2 rho + 1``, without a line search or a Jacobian. Its fixed point is
    the step's closed-graph solution, unique because the system is monotone.
    """

    def __init__(self, system: NewmarkSystem, A: np.ndarray, dt: float):
        self.system, self.dt = system, dt
        self.nv = system.nv
        self.A_q = np.diag(A)[self.nv:].copy()
        self.S = [w.vehicle.wheel_stiffness(dt) for w in system.wheels]
        self.c0 = Newmark(dt).c0

    def solve(self, i: int, U, V, Acc, hv: np.ndarray, b: np.ndarray, q: np.ndarray,
              patches: list, tangents: list[float]):
        """The step-end ``u`` (vehicles then modes), each vehicle's outputs and the
        number of block iterations; ``q`` starts the iteration, ``patches`` holds each
        vehicle's ``(x_c, P)``, ``tangents`` each tire's tangent stiffness
        ``-dFz/du_t - c0 dFz/dv_t`` near the solution."""
        dt, c0, nv, beam = self.dt, self.c0, self.nv, self.system.beam
        t = i * dt
        wheels = self.system.wheels
        starts, shapes = [], []
        for w, (x_c, _) in zip(wheels, patches, strict=True):
            body, wheel = w.dofs
            w.vehicle.set_state({
                "t": (i - 1) * dt, "clock": (0.0, dt, i - 1),  # t_new = i dt, as here
                "u": U[body:wheel + 1], "v": V[body:wheel + 1], "a": Acc[body:wheel + 1],
                "bridge": (0.0, 0.0, 0.0, 0.0), "outputs": None,
            })
            starts.append(w.vehicle.get_state())
            shapes.append(beam.shapes(x_c))
        b_q, hv_q, A_q = b[nv:], hv[nv:], self.A_q
        rho = 0.0
        for S, tangent, (_, P) in zip(self.S, tangents, patches, strict=True):
            compliance = float(np.max((P * P) @ (1.0 / A_q))) if P.any() else 0.0
            rho += (S + 4.0 * tangent) * compliance
        omega = 1.0 / (1.0 + rho)
        for k in range(1, BLOCK_MAX_ITER + 1):
            q_rate = c0 * q + hv_q
            q_new = b_q
            outs = []
            for w, start, (phi, dphi, ddphi) in zip(wheels, starts, shapes, strict=True):
                velocity = w.velocity
                slope = float(dphi @ q)
                kinematics = BridgeKinematics(
                    w=float(phi @ q), slope=slope,
                    w_rate=float(phi @ q_rate) + velocity * slope,
                    slope_rate=float(dphi @ q_rate) + velocity * float(ddphi @ q),
                )
                if k > 1:
                    w.vehicle.set_state(start)
                out = w.vehicle.step(dt, kinematics)
                outs.append(out)
                q_new = q_new - phi * out.Fz_bridge - dphi * out.My
            q_new = q_new / A_q
            change = float(np.max(np.abs(q_new - q)))
            if change <= BLOCK_TOL * float(np.max(np.abs(q_new))):
                # The bridge rows hold exactly under the load the vehicles report.
                return np.concatenate((*(w.vehicle.u for w in wheels), q_new)), outs, k
            q = q + omega * (q_new - q)
        raise ConvergenceError(
            f"monolithic block iteration at a touchdown did not converge at t = {t:.9g} s "
            f"(last modal change {change:.3g} m)", t
        )


def _contact_row(forces, on: np.ndarray, footprint: Footprint) -> tuple:
    """``Fz, Fx, My, stiffness, n_active, Fz_bridge`` and the spring forces of a step."""
    Fz_bridge, My = footprint.bridge_load(forces.Fz_i, on)
    return (forces.Fz, footprint.contact.horizontal_force(forces), My,
            forces.stiffness, forces.n_active, Fz_bridge, forces.f)


def _outputs_row(out: VehicleOutputs) -> tuple:
    return (out.Fz, out.Fx, out.My, out.stiffness, out.n_active, out.Fz_bridge,
            out.spring_forces)


# The columns of one vehicle among several, each prefixed by its name (v1.u_v, ...).
_WHEEL_COLUMNS = ("x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "Fz", "Fx", "My",
                  "contact_stiffness", "n_active", "Fz_bridge", "w_contact")
assert _WHEEL_COLUMNS == VEHICLE_COLUMNS  # noqa: S101 (the results' own order)


class MonolithicStepper(Stepper):
    """One Newmark step of the whole system, by Newton on the full Jacobian.

    A step where Newton cycles across a touchdown jump of the spring law is, with
    the linear patch, solved by :class:`_BlockStep` instead (``fallback_steps``
    counts them). With ``patch = "exact"`` the beam under each spring does not reduce
    to the four interface values the block iteration exchanges: there such a step
    raises :class:`ConvergenceError` naming its time, like any step that does not
    converge.
    """

    iterations = "newton"

    def __init__(self, scenario: Scenario, roads):
        sim = scenario.simulation
        self.patch, self.dt = sim.patch, sim.dt
        system = coupled_system(scenario)
        self.wheels, self.beam = build_models(system, per_vehicle(scenario, roads))
        self.single = len(self.wheels) == 1
        if self.single:
            self.columns = (
                "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "w_mid", "v_mid", "a_mid",
                "Fz", "Fx", "My", "contact_stiffness", "n_active", "Fz_bridge", "w_contact",
                "newton_iterations",
            )
        else:
            self.columns = ("t", *BRIDGE_COLUMNS, *(
                vehicle_column(name, c) for name in vehicle_names(scenario)
                for c in _WHEEL_COLUMNS), "newton_iterations")
        self.system = NewmarkSystem(self.wheels, self.beam, self.patch)
        self.nm = Newmark(self.dt)
        sys_ = self.system
        self.A = self.nm.a0 * sys_.M + self.nm.c0 * sys_.C + sys_.K
        self.block = _BlockStep(sys_, self.A, self.dt) if self.patch == "linear" else None
        self.fallback_steps = 0
        m, nv = self.beam.n_modes, sys_.nv
        # Sensor and contact-centre readings in one product per step.
        self.probe = np.zeros((nv + m, 1 + len(self.wheels)))
        bridge = next(i for i in system if is_bridge_model(i.model))
        self.probe[nv:, 0] = self.beam.shapes(bridge.parameters["sensor.x"])[0]
        first = self.wheels[0].contact
        self.spring_forces = np.zeros((scenario.n_steps + 1, first.n))

    def initialize(self) -> None:
        """MODEL.md sections 7 and 12: each vehicle as the VehicleTire subsystem sets it
        up, the bridge at rest with the accelerations of all initial loads."""
        m, nv = self.beam.n_modes, self.system.nv
        self.U, self.V, self.Acc = np.zeros(nv + m), np.zeros(nv + m), np.zeros(nv + m)
        rows, x_cs = [], []
        load = np.zeros(m)
        for w in self.wheels:
            vehicle = w.vehicle
            vehicle.initialize(w.initial_state)
            d = slice(w.dofs[0], w.dofs[1] + 1)
            self.U[d], self.V[d], self.Acc[d] = vehicle.u, vehicle.v, vehicle.a
            x_start, velocity = w.x_start, w.velocity
            r, r_rate = w.footprint.roughness(x_start, velocity)
            P, Pd = self.system.patch_matrices(w, x_start)
            forces = w.contact.evaluate(self.U[w.dofs[1]], self.V[w.dofs[1]],
                                        r + P @ self.U[nv:],
                                        r_rate + P @ self.V[nv:] + Pd @ self.U[nv:])
            load = load - P.T @ forces.Fz_i
            rows.append(_contact_row(forces, w.footprint.on_bridge(x_start), w.footprint))
            x_cs.append(x_start)
        self.Acc[nv:] = load / self.beam.modal_mass
        self.x_cs, self.rows = x_cs, rows
        self.it = 0

    def step(self, n: int) -> int:
        i = n + 1
        dt, nm, system = self.dt, self.nm, self.system
        c0, A, nv = nm.c0, self.A, system.nv
        M, C, Fg = system.M, system.C, system.Fg
        U, V, Acc = self.U, self.V, self.Acc
        t = i * dt
        wheels = self.wheels
        # Per vehicle: contact centre, roughness, patch and whether it touches the span.
        setup = []
        for w in wheels:
            x_c = w.x_start + w.velocity * t
            r, r_rate = w.footprint.roughness(x_c, w.velocity)
            P, Pd = system.patch_matrices(w, x_c)
            setup.append((w, x_c, r, r_rate, P, Pd, P.T, bool(P.any() or Pd.any())))
        hv, ha = nm.history(U, V, Acc)
        b = Fg - M @ ha - C @ hv
        u = U.copy()
        # With several vehicles, one wholly off the span is decoupled from the rest: it
        # steps on its own (the VehicleTire step on the rigid road), and its rows are
        # held fixed in Newton, so that it changes nothing of the others' iteration.
        apart = {} if self.single else {
            w.index: self._step_apart(w, i, u) for w, *_, coupled in setup if not coupled}
        du = du_prev = None
        tangents = [0.0] * len(wheels)
        for it in range(1, NEWTON_MAX_ITER + 1):  # noqa: B007 (read after the loop)
            q = u[nv:]
            v_all = c0 * u + hv
            R = A @ u - b
            J = A.copy()
            all_forces = []
            for w, _, r, r_rate, P, Pd, PT, coupled in setup:
                if w.index in apart:
                    body, iw = w.dofs
                    R[body:iw + 1] = 0.0
                    J[body:iw + 1] = 0.0
                    J[body, body] = J[iw, iw] = 1.0
                    all_forces.append(None)
                    continue
                iw = w.dofs[1]
                h = r + P @ q
                h_rate = r_rate + P @ v_all[nv:] + Pd @ q
                forces = w.contact.evaluate(u[iw], v_all[iw], h, h_rate)
                all_forces.append(forces)
                R[iw] -= forces.Fz
                J[iw, iw] += forces.stiffness + c0 * forces.damping
                if coupled:
                    g = forces.kz + c0 * forces.cz
                    R[nv:] += PT @ forces.Fz_i
                    J[iw, nv:] -= g @ P + forces.cz @ Pd
                    J[nv:, iw] -= PT @ g
                    J[nv:, nv:] += PT @ (g[:, None] * P + forces.cz[:, None] * Pd)
            du_prev = du
            # LAPACK directly: at 7x7 the wrapper of np.linalg.solve costs more than the solve.
            _, _, du, info = lapack.dgesv(J, -R, overwrite_a=1, overwrite_b=1)
            if info != 0:
                raise ConvergenceError(f"singular Newton matrix at t = {t:.9g} s", t)
            # Accept the iterate whose forces were just evaluated once the next
            # correction is negligible: state and forces stay exactly consistent.
            # Never the start value itself: a step whose whole increment is below the
            # tolerance would otherwise be dropped, freezing the state (small dt).
            if it > 1 and np.max(np.abs(du)) <= NEWTON_TOL:
                rows = [_outputs_row(apart[w.index]) if f is None else
                        _contact_row(f, w.footprint.on_bridge(x_c), w.footprint)
                        for f, (w, x_c, *_) in zip(all_forces, setup, strict=True)]
                break
            u += du
            if it > NEWTON_MAX_ITER - 2:  # the last two iterates: both sides of a cycle
                tangents = [tg if f is None else max(tg, f.stiffness + c0 * f.damping)
                            for tg, f in zip(tangents, all_forces, strict=True)]
        else:
            if self.block is None or not _newton_cycles(du, du_prev):
                raise ConvergenceError(
                    f"monolithic Newton iteration did not converge at t = {t:.9g} s "
                    f"(last correction {np.max(np.abs(du)):.3g} m)", t
                )
            patches = [(x_c, P) for _, x_c, _, _, P, *_ in setup]
            u, outs, block_iters = self.block.solve(i, U, V, Acc, hv, b, u[nv:], patches,
                                                    tangents)
            rows = [_outputs_row(out) for out in outs]
            it += block_iters
            self.fallback_steps += 1
        self.V, self.Acc = nm.rates(u, U, V, Acc)
        self.U = u
        if not np.all(np.isfinite(u)):
            raise ConvergenceError(f"non-finite state at t = {t:.9g} s", t)
        self.x_cs = [x_c for _, x_c, *_ in setup]
        self.rows, self.it = rows, it
        return it

    def _step_apart(self, w: Wheel, i: int, u: np.ndarray) -> VehicleOutputs:
        """Vehicle ``w``, wholly off the span, advanced to step ``i`` on its own; its
        step-end displacements go into ``u``."""
        body, wheel = w.dofs
        U, V, Acc, dt = self.U, self.V, self.Acc, self.dt
        w.vehicle.set_state({
            "t": (i - 1) * dt, "clock": (0.0, dt, i - 1),  # t_new = i dt, as here
            "u": U[body:wheel + 1], "v": V[body:wheel + 1], "a": Acc[body:wheel + 1],
            "bridge": (0.0, 0.0, 0.0, 0.0), "outputs": self._apart_outputs(w),
        })
        out = w.vehicle.step(dt, BridgeKinematics())
        u[body:wheel + 1] = w.vehicle.u
        return out

    def _apart_outputs(self, w: Wheel) -> VehicleOutputs:
        """The outputs of the last step's row of ``w`` (a state needs them, and they are
        only read back; evaluating them again would cost a contact evaluation)."""
        Fz, Fx, My, stiffness, n_active, Fz_bridge, f = self.rows[w.index]
        return VehicleOutputs(Fz, Fz_bridge, My, Fx, stiffness, n_active, f)

    def record(self, n: int, row: np.ndarray) -> None:
        probe, U, V, Acc = self.probe, self.U, self.V, self.Acc
        nv = self.system.nv
        for j, x_c in enumerate(self.x_cs, start=1):
            probe[nv:, j] = self.beam.shapes(x_c)[0]
        readings = U @ probe
        w_mid = readings[0]
        if self.single:
            Fz, Fx, My, stiffness, n_active, Fz_bridge, f = self.rows[0]
            row[:] = (
                n * self.dt, self.x_cs[0], U[0], V[0], Acc[0], U[1], V[1], Acc[1],
                w_mid, V @ probe[:, 0], Acc @ probe[:, 0],
                Fz, Fx, My, stiffness, n_active, Fz_bridge, readings[1], self.it,
            )
        else:
            values = [n * self.dt, w_mid, V @ probe[:, 0], Acc @ probe[:, 0]]
            for j, (w, x_c, contact) in enumerate(zip(self.wheels, self.x_cs, self.rows,
                                                      strict=True), start=1):
                body, wheel = w.dofs
                Fz, Fx, My, stiffness, n_active, Fz_bridge, f = contact
                values += (x_c, U[body], V[body], Acc[body], U[wheel], V[wheel], Acc[wheel],
                           Fz, Fx, My, stiffness, n_active, Fz_bridge, readings[j])
            values.append(self.it)
            row[:] = values
            f = self.rows[0][-1]
        self.spring_forces[n] = f

    def statistics(self, iterations: np.ndarray) -> dict:
        return {"method": "monolithic", "patch": self.patch, **iteration_figures(iterations),
                "fallback_steps": self.fallback_steps}

    def extras(self) -> dict:
        # Vehicle 1's springs (the only vehicle's in the one-vehicle form).
        return {"spring_offsets": self.wheels[0].contact.xi.copy(),
                "spring_forces": self.spring_forces}


def solve_monolithic(
    scenario: Scenario,
    road: RoadProfile | None | Sequence[RoadProfile | None],
    progress: Progress | None = None,
) -> Results:
    """Run a scenario through the monolithic Newmark/Newton solver
    (:class:`MonolithicStepper`); ``road``: the road profile, or one per vehicle."""
    roads = per_vehicle(scenario, road)
    results = integrate(MonolithicStepper(scenario, roads), scenario, progress)
    if roads[0] is not None:
        results.road_x, results.road_z = roads[0].x, roads[0].z
    return results
