"""Monolithic reference solver: quarter car, footprint and beam modes in one
Newmark system, iterated by Newton on the full Jacobian each step (MODEL.md
sections 2-7).

It uses the FMU folders' physics (quarter car, contact models, road sampling,
modal beam, Newmark), never a copy. The interface kinematics are the same linear
patch the co-simulation exchanges (MODEL.md section 8); ``patch = "exact"``
instead evaluates the beam under every spring, so the patch error can be measured.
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
from .vehicle_tire.vehicle import Footprint, VehicleTire

NEWTON_TOL = 1e-13  # on every displacement unknown (m; modal coordinates in m too)
NEWTON_MAX_ITER = 60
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


def solve_monolithic(
    scenario: Scenario,
    road: RoadProfile | None,
    progress: Callable[[int, dict], None] | None = None,
) -> Results:
    """Run a scenario through the monolithic Newmark/Newton solver."""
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

    def record(i: int, t: float, x_c: float, forces, iters: int) -> None:
        probe[2:, 0] = sensor_phi
        probe[2:, 1] = beam.shapes(x_c)[0]
        w_mid, w_contact = U @ probe
        on_load = forces.Fz_i * footprint.on_bridge(x_c)
        table[i] = (
            t, x_c, U[0], V[0], Acc[0], U[1], V[1], Acc[1],
            w_mid, V @ probe[:, 0], Acc @ probe[:, 0],
            forces.Fz, contact.horizontal_force(forces), on_load @ xi,
            forces.stiffness, forces.n_active, on_load.sum(), w_contact, iters,
        )
        spring_forces[i] = forces.f

    record(0, 0.0, x_start, forces, 0)
    total_iters = 0
    max_iters = 0
    for i in range(1, n_steps + 1):
        t = i * dt
        x_c = x_start + speed * t
        r, r_rate = footprint.roughness(x_c, speed)
        P, Pd = system.patch_matrices(x_c)
        PT = P.T
        hv, ha = nm.history(U, V, Acc)
        b = Fg - M @ ha - C @ hv
        u = U.copy()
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
            # LAPACK directly: at 7x7 the wrapper of np.linalg.solve costs more than the solve.
            _, _, du, info = lapack.dgesv(J, -R, overwrite_a=1, overwrite_b=1)
            if info != 0:
                raise ConvergenceError(f"singular Newton matrix at t = {t:.9g} s", t)
            # Accept the iterate whose forces were just evaluated once the next
            # correction is negligible: state and forces stay exactly consistent.
            # Never the start value itself: a step whose whole increment is below the
            # tolerance would otherwise be dropped, freezing the state (small dt).
            if it > 1 and np.max(np.abs(du)) <= NEWTON_TOL:
                break
            u += du
        else:
            raise ConvergenceError(
                f"monolithic Newton iteration did not converge at t = {t:.9g} s "
                f"(last correction {np.max(np.abs(du)):.3g} m)", t
            )
        V, Acc = nm.rates(u, U, V, Acc)
        U = u
        total_iters += it
        max_iters = max(max_iters, it)
        if not np.all(np.isfinite(U)):
            raise ConvergenceError(f"non-finite state at t = {t:.9g} s", t)
        record(i, t, x_c, forces, it)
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
        },
        wall_time_s=time.perf_counter() - wall0,
    )
