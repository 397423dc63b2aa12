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

import time
from collections.abc import Callable

import numpy as np
from scipy.linalg import lapack

from .bridge.beam import ModalBeam
from .common.errors import ConvergenceError
from .common.newmark import Newmark
from .results import Results
from .scenario import Scenario
from .vehicle_tire.contact import make_contact
from .vehicle_tire.quarter_car import QuarterCar
from .vehicle_tire.road import RoadProfile
from .vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleOutputs, VehicleTire

NEWTON_TOL = 1e-13  # on every displacement unknown (m; modal coordinates in m too)
NEWTON_MAX_ITER = 60
# Fallback at a touchdown: the modal iterate (which fixes the four interface
# kinematics) must change by at most this, relative, between block iterations.
BLOCK_TOL = 1e-13
BLOCK_MAX_ITER = 300
PROGRESS_EVERY = 100


def build_models(scenario: Scenario, road: RoadProfile | None):
    """The physics objects of a scenario: quarter car, footprint, beam."""
    v, t, b = scenario.vehicle, scenario.tire, scenario.bridge
    car = QuarterCar(m_v=v.m_v, m_t=v.m_t, k_s=v.k_s, c_s=v.c_s, g=v.g)
    contact = make_contact(
        t.model, t.k_t, t.c_t, t.n_springs, t.footprint_length, t.exponent, t.radius
    )
    beam = ModalBeam(b.length, b.E, b.I, b.A, b.rho, b.modes, b.damping_ratio)
    return car, Footprint(contact, road, b.length), beam


class CoupledSystem:
    """Vehicle DOFs ``[u_v, u_t]`` followed by the modal coordinates ``q``."""

    def __init__(self, car: QuarterCar, footprint: Footprint, beam: ModalBeam, speed: float,
                 x_start: float, patch: str = "linear"):
        if patch not in ("linear", "exact"):
            raise ValueError(f"patch must be 'linear' or 'exact', got {patch!r}")
        self.car, self.footprint, self.beam = car, footprint, beam
        self.contact = footprint.contact
        self.speed, self.x_start, self.patch = float(speed), float(x_start), patch
        m = beam.n_modes
        n = 2 + m
        self.M = np.zeros((n, n))
        self.C = np.zeros((n, n))
        self.K = np.zeros((n, n))
        self.M[:2, :2], self.C[:2, :2], self.K[:2, :2] = car.mass, car.damping, car.stiffness
        idx = np.arange(2, n)
        self.M[idx, idx] = beam.modal_mass
        self.C[idx, idx] = beam.modal_damping
        self.K[idx, idx] = beam.modal_stiffness
        self.Fg = np.zeros(n)
        self.Fg[:2] = car.gravity

    def patch_matrices(self, x_c: float) -> tuple[np.ndarray, np.ndarray]:
        """``P = dh_i/dq`` and ``Pd = dh_i'/dq`` (the convective part) at contact ``x_c``.

        Linear patch: ``h_i = w(x_c) + w'(x_c) xi_i`` on the bridge (MODEL.md
        section 8); exact: ``h_i = w(x_c + xi_i)``. In both ``dh_i'/dq' = P``.
        """
        xi = self.contact.xi
        on = self.footprint.on_bridge(x_c)[:, None]
        v = self.speed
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
    """One step solved by blocks, vehicle then bridge, on the linear patch (MODEL.md
    section 8): the fallback where Newton cycles across a touchdown jump.

    The vehicle block is :meth:`VehicleTire.step` itself, the safeguarded scalar solve
    that takes the closed graph of the spring law where it jumps, against the bridge
    kinematics at the contact centre of the current modal iterate (the four values
    the co-simulation exchanges). The bridge block is the exact solve of the
    decoupled modal rows under the resulting ``(Fz_bridge, My)``. It is the Gauss-
    Seidel fixed point of an implicit co-simulation step, relaxed by a fixed
    ``omega = 1/(1 + rho)``: ``rho`` bounds the loop gain, the wheel's dynamic
    stiffness ``S`` (the most the vehicle can answer a road displacement with, when
    a touching spring pins the wheel to the road) plus four times the tire's tangent
    stiffness (the springs around it), times the largest modal compliance under a
    spring. The vehicle's answer is monotone and the bridge's compliance symmetric
    positive, so (up to the small convective terms of the rates) the block map's
    gain lies in ``[-rho_true, 0]``; the relaxed map then contracts for any
    ``rho_true < 2 rho + 1``, without a line search or a Jacobian. Its fixed point is
    the step's closed-graph solution, unique because the system is monotone.
    """

    def __init__(self, vehicle: VehicleTire, system: CoupledSystem, A: np.ndarray, dt: float):
        self.vehicle, self.system, self.dt = vehicle, system, dt
        self.A_q = np.diag(A)[2:].copy()
        self.S = vehicle.wheel_stiffness(dt)
        self.c0 = Newmark(dt).c0

    def solve(self, i: int, x_c: float, U, V, Acc, hv: np.ndarray, b: np.ndarray,
              q: np.ndarray, P: np.ndarray, tangent: float):
        """The step-end ``u`` (vehicle then modes), the vehicle's outputs and the
        number of block iterations; ``q`` starts the iteration, ``tangent`` is the tire's
        tangent stiffness ``-dFz/du_t - c0 dFz/dv_t`` near the solution."""
        vehicle, dt, c0 = self.vehicle, self.dt, self.c0
        t = i * dt
        vehicle.set_state({
            "t": (i - 1) * dt, "clock": (0.0, dt, i - 1),  # t_new = i dt, as here
            "u": U[:2], "v": V[:2], "a": Acc[:2], "bridge": (0.0, 0.0, 0.0, 0.0),
            "outputs": None,
        })
        start = vehicle.get_state()
        phi, dphi, ddphi = self.system.beam.shapes(x_c)
        speed = self.system.speed
        b_q, hv_q, A_q = b[2:], hv[2:], self.A_q
        compliance = float(np.max((P * P) @ (1.0 / A_q))) if P.any() else 0.0
        omega = 1.0 / (1.0 + (self.S + 4.0 * tangent) * compliance)
        for k in range(1, BLOCK_MAX_ITER + 1):
            q_rate = c0 * q + hv_q
            slope = float(dphi @ q)
            kinematics = BridgeKinematics(
                w=float(phi @ q), slope=slope,
                w_rate=float(phi @ q_rate) + speed * slope,
                slope_rate=float(dphi @ q_rate) + speed * float(ddphi @ q),
            )
            if k > 1:
                vehicle.set_state(start)
            out = vehicle.step(dt, kinematics)
            q_new = (b_q - phi * out.Fz_bridge - dphi * out.My) / A_q
            change = float(np.max(np.abs(q_new - q)))
            if change <= BLOCK_TOL * float(np.max(np.abs(q_new))):
                # The bridge rows hold exactly under the load the vehicle reports.
                return np.concatenate((vehicle.u, q_new)), out, k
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


def solve_monolithic(
    scenario: Scenario,
    road: RoadProfile | None,
    progress: Callable[[int, dict], None] | None = None,
) -> Results:
    """Run a scenario through the monolithic Newmark/Newton solver.

    Each step is Newton on the full system with the exact Jacobian. A step where
    Newton cycles across a touchdown jump of the spring law is, with the linear
    patch, solved by :class:`_BlockStep` instead (``results.coupling["fallback_steps"]``
    counts them). With ``patch = "exact"`` the beam under each spring does not reduce
    to the four interface values the block iteration exchanges: there such a step
    raises :class:`ConvergenceError` naming its time, like any step that does not
    converge.
    """
    wall0 = time.perf_counter()
    sim, veh = scenario.simulation, scenario.vehicle
    car, footprint, beam = build_models(scenario, road)
    contact = footprint.contact
    system = CoupledSystem(car, footprint, beam, veh.speed, veh.x_start, sim.patch)
    m = beam.n_modes
    xi = contact.xi
    dt = sim.dt
    n_steps = scenario.n_steps
    nm = Newmark(dt)
    c0 = nm.c0
    M, C, K, Fg = system.M, system.C, system.K, system.Fg
    A = nm.a0 * M + nm.c0 * C + K
    speed, x_start = veh.speed, veh.x_start
    sensor_phi = beam.shapes(scenario.bridge.sensor)[0]

    # Initial state (MODEL.md section 7): the vehicle as the VehicleTire subsystem
    # sets it up, the bridge at rest with the accelerations of the initial load.
    vehicle = VehicleTire(car, footprint, speed, x_start)
    vehicle.initialize(veh.initial_state)
    U = np.zeros(2 + m)
    V = np.zeros(2 + m)
    Acc = np.zeros(2 + m)
    U[:2], V[:2], Acc[:2] = vehicle.u, vehicle.v, vehicle.a
    r, r_rate = footprint.roughness(x_start, speed)
    P, Pd = system.patch_matrices(x_start)
    forces = contact.evaluate(U[1], V[1], r + P @ U[2:], r_rate + P @ V[2:] + Pd @ U[2:])
    Acc[2:] = -(P.T @ forces.Fz_i) / beam.modal_mass

    names = (
        "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "w_mid", "v_mid", "a_mid",
        "Fz", "Fx", "My", "contact_stiffness", "n_active", "Fz_bridge", "w_contact",
        "newton_iterations",
    )
    table = np.zeros((n_steps + 1, len(names)))
    spring_forces = np.zeros((n_steps + 1, contact.n))
    # Sensor and contact-centre readings in one product per step.
    probe = np.zeros((2 + m, 2))
    probe[2:, 0] = sensor_phi

    def record(i: int, t: float, x_c: float, row: tuple, iters: int) -> None:
        probe[2:, 1] = beam.shapes(x_c)[0]
        w_mid, w_contact = U @ probe
        Fz, Fx, My, stiffness, n_active, Fz_bridge, f = row
        table[i] = (
            t, x_c, U[0], V[0], Acc[0], U[1], V[1], Acc[1],
            w_mid, V @ probe[:, 0], Acc @ probe[:, 0],
            Fz, Fx, My, stiffness, n_active, Fz_bridge, w_contact, iters,
        )
        spring_forces[i] = f

    record(0, 0.0, x_start, _contact_row(forces, footprint.on_bridge(x_start), footprint), 0)
    total_iters = 0
    max_iters = 0
    fallback_steps = 0
    block = _BlockStep(vehicle, system, A, dt) if sim.patch == "linear" else None
    for i in range(1, n_steps + 1):
        t = i * dt
        x_c = x_start + speed * t
        r, r_rate = footprint.roughness(x_c, speed)
        P, Pd = system.patch_matrices(x_c)
        PT = P.T
        hv, ha = nm.history(U, V, Acc)
        b = Fg - M @ ha - C @ hv
        u = U.copy()
        du = du_prev = None
        tangent = 0.0
        for it in range(1, NEWTON_MAX_ITER + 1):  # noqa: B007 (read after the loop)
            q = u[2:]
            v_all = c0 * u + hv
            h = r + P @ q
            h_rate = r_rate + P @ v_all[2:] + Pd @ q
            forces = contact.evaluate(u[1], v_all[1], h, h_rate)
            R = A @ u - b
            R[1] -= forces.Fz
            R[2:] += PT @ forces.Fz_i
            g = forces.kz + c0 * forces.cz
            J = A.copy()
            J[1, 1] += forces.stiffness + c0 * forces.damping
            J[1, 2:] -= g @ P + forces.cz @ Pd
            J[2:, 1] -= PT @ g
            J[2:, 2:] += PT @ (g[:, None] * P + forces.cz[:, None] * Pd)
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
                row = _contact_row(forces, footprint.on_bridge(x_c), footprint)
                break
            u += du
            if it > NEWTON_MAX_ITER - 2:  # the last two iterates: both sides of a cycle
                tangent = max(tangent, forces.stiffness + c0 * forces.damping)
        else:
            if block is None or not _newton_cycles(du, du_prev):
                raise ConvergenceError(
                    f"monolithic Newton iteration did not converge at t = {t:.9g} s "
                    f"(last correction {np.max(np.abs(du)):.3g} m)", t
                )
            u, out, block_iters = block.solve(i, x_c, U, V, Acc, hv, b, u[2:], P, tangent)
            row = _outputs_row(out)
            it += block_iters
            fallback_steps += 1
        V, Acc = nm.rates(u, U, V, Acc)
        U = u
        total_iters += it
        max_iters = max(max_iters, it)
        if not np.all(np.isfinite(U)):
            raise ConvergenceError(f"non-finite state at t = {t:.9g} s", t)
        record(i, t, x_c, row, it)
        if progress is not None and i % PROGRESS_EVERY == 0:
            progress(PROGRESS_EVERY, {"newton": it})
    if progress is not None and n_steps % PROGRESS_EVERY:
        progress(n_steps % PROGRESS_EVERY, {})

    return Results(
        scenario=scenario,
        columns={name: table[:, j].copy() for j, name in enumerate(names)},
        spring_offsets=xi.copy(),
        spring_forces=spring_forces,
        road_x=None if road is None else road.x,
        road_z=None if road is None else road.z,
        coupling={
            "method": "monolithic",
            "patch": sim.patch,
            "iterations_mean": total_iters / max(n_steps, 1),
            "iterations_max": max_iters,
            "fallback_steps": fallback_steps,
        },
        wall_time_s=time.perf_counter() - wall0,
    )
