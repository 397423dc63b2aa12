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

import numpy as np
from scipy.linalg import lapack

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.common.newmark import Newmark
from cbv_cosim.results import Results
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.driver import Progress, Stepper, integrate, iteration_figures
from cbv_cosim.system import System, coupled_system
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


def build_models(system: System, road: RoadProfile | None):
    """The physics objects of a coupled system: quarter car, footprint, beam, from
    the parameters its FMU instances would be given (one source for both solvers)."""
    v = system.instance("vehicle").parameters
    b = system.instance("bridge").parameters
    car = QuarterCar(m_v=v["m_v"], m_t=v["m_t"], k_s=v["k_s"], c_s=v["c_s"], g=v["g"])
    contact = make_contact(v["tire_model"], v["k_t"], v["c_t"], v["n_springs"],
                           v["footprint_length"], v["spring_exponent"], v["tire_radius"])
    beam = ModalBeam(b["length"], b["E"], b["I"], b["A"], b["rho"], b["n_modes"],
                     b["damping_ratio"])
    return car, Footprint(contact, road, v["bridge_length"]), beam


class NewmarkSystem:
    """The monolithic system's matrices: vehicle DOFs ``[u_v, u_t]``, then the modal
    coordinates ``q``."""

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

    def __init__(self, vehicle: VehicleTire, system: NewmarkSystem, A: np.ndarray, dt: float):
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


class MonolithicStepper(Stepper):
    """One Newmark step of the whole system, by Newton on the full Jacobian.

    A step where Newton cycles across a touchdown jump of the spring law is, with
    the linear patch, solved by :class:`_BlockStep` instead (``fallback_steps``
    counts them). With ``patch = "exact"`` the beam under each spring does not reduce
    to the four interface values the block iteration exchanges: there such a step
    raises :class:`ConvergenceError` naming its time, like any step that does not
    converge.
    """

    columns = (
        "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "w_mid", "v_mid", "a_mid",
        "Fz", "Fx", "My", "contact_stiffness", "n_active", "Fz_bridge", "w_contact",
        "newton_iterations",
    )
    iterations = "newton"

    def __init__(self, scenario: Scenario, road: RoadProfile | None):
        sim = scenario.simulation
        self.patch, self.dt = sim.patch, sim.dt
        system = coupled_system(scenario)
        v = system.instance("vehicle").parameters
        self.speed, self.x_start = v["speed"], v["x_start"]
        self.initial_state = v["initial_state"]
        car, self.footprint, self.beam = build_models(system, road)
        self.contact = self.footprint.contact
        self.system = NewmarkSystem(car, self.footprint, self.beam, self.speed, self.x_start,
                                    self.patch)
        self.nm = Newmark(self.dt)
        sys_ = self.system
        self.A = self.nm.a0 * sys_.M + self.nm.c0 * sys_.C + sys_.K
        self.vehicle = VehicleTire(car, self.footprint, self.speed, self.x_start)
        self.block = _BlockStep(self.vehicle, sys_, self.A, self.dt) if self.patch == "linear" \
            else None
        self.fallback_steps = 0
        m = self.beam.n_modes
        # Sensor and contact-centre readings in one product per step.
        self.probe = np.zeros((2 + m, 2))
        self.probe[2:, 0] = self.beam.shapes(system.instance("bridge").parameters["sensor.x"])[0]
        self.spring_forces = np.zeros((scenario.n_steps + 1, self.contact.n))

    def initialize(self) -> None:
        """MODEL.md section 7: the vehicle as the VehicleTire subsystem sets it up, the
        bridge at rest with the accelerations of the initial load."""
        vehicle, footprint, contact = self.vehicle, self.footprint, self.contact
        m = self.beam.n_modes
        vehicle.initialize(self.initial_state)
        self.U, self.V, self.Acc = np.zeros(2 + m), np.zeros(2 + m), np.zeros(2 + m)
        self.U[:2], self.V[:2], self.Acc[:2] = vehicle.u, vehicle.v, vehicle.a
        x_start, speed = self.x_start, self.speed
        r, r_rate = footprint.roughness(x_start, speed)
        P, Pd = self.system.patch_matrices(x_start)
        forces = contact.evaluate(self.U[1], self.V[1], r + P @ self.U[2:],
                                  r_rate + P @ self.V[2:] + Pd @ self.U[2:])
        self.Acc[2:] = -(P.T @ forces.Fz_i) / self.beam.modal_mass
        self.x_c = x_start
        self.row = _contact_row(forces, footprint.on_bridge(x_start), footprint)
        self.it = 0

    def step(self, n: int) -> int:
        i = n + 1
        dt, nm, system, contact, footprint = self.dt, self.nm, self.system, self.contact, \
            self.footprint
        c0, A = nm.c0, self.A
        M, C, Fg = system.M, system.C, system.Fg
        U, V, Acc = self.U, self.V, self.Acc
        t = i * dt
        x_c = self.x_start + self.speed * t
        r, r_rate = footprint.roughness(x_c, self.speed)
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
            if self.block is None or not _newton_cycles(du, du_prev):
                raise ConvergenceError(
                    f"monolithic Newton iteration did not converge at t = {t:.9g} s "
                    f"(last correction {np.max(np.abs(du)):.3g} m)", t
                )
            u, out, block_iters = self.block.solve(i, x_c, U, V, Acc, hv, b, u[2:], P, tangent)
            row = _outputs_row(out)
            it += block_iters
            self.fallback_steps += 1
        self.V, self.Acc = nm.rates(u, U, V, Acc)
        self.U = u
        if not np.all(np.isfinite(u)):
            raise ConvergenceError(f"non-finite state at t = {t:.9g} s", t)
        self.x_c, self.row, self.it = x_c, row, it
        return it

    def record(self, n: int, row: np.ndarray) -> None:
        probe, U = self.probe, self.U
        probe[2:, 1] = self.beam.shapes(self.x_c)[0]
        w_mid, w_contact = U @ probe
        Fz, Fx, My, stiffness, n_active, Fz_bridge, f = self.row
        row[:] = (
            n * self.dt, self.x_c, U[0], self.V[0], self.Acc[0], U[1], self.V[1], self.Acc[1],
            w_mid, self.V @ probe[:, 0], self.Acc @ probe[:, 0],
            Fz, Fx, My, stiffness, n_active, Fz_bridge, w_contact, self.it,
        )
        self.spring_forces[n] = f

    def statistics(self, iterations: np.ndarray) -> dict:
        return {"method": "monolithic", "patch": self.patch, **iteration_figures(iterations),
                "fallback_steps": self.fallback_steps}

    def extras(self) -> dict:
        return {"spring_offsets": self.contact.xi.copy(), "spring_forces": self.spring_forces}


def solve_monolithic(
    scenario: Scenario,
    road: RoadProfile | None,
    progress: Progress | None = None,
) -> Results:
    """Run a scenario through the monolithic Newmark/Newton solver (:class:`MonolithicStepper`)."""
    results = integrate(MonolithicStepper(scenario, road), scenario, progress)
    if road is not None:
        results.road_x, results.road_z = road.x, road.z
    return results
