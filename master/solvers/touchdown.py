"""The monolithic system's matrices, and its fallback at a touchdown (MODEL.md
sections 3, 4 and 8; docs/MODEL.md, "Choices beyond the model").

Where a spring touches down with a positive compression rate its force jumps; if a
step's solution sits on such a jump, Newton cycles between the two sides
(:func:`newton_cycles`). With the linear patch that step is solved by
:class:`BlockStep`, a block iteration that reaches the solution of the law's closed
graph.
"""

from __future__ import annotations

import numpy as np

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.common.newmark import Newmark
from cbv_cosim.solvers.bodies import Body, Point
from cbv_cosim.vehicle_tire.vehicle import BridgeKinematics

# Fallback at a touchdown: the modal iterate (which fixes the four interface
# kinematics) must change by at most this, relative, between block iterations.
BLOCK_TOL = 1e-13
BLOCK_MAX_ITER = 300


class NewmarkSystem:
    """The monolithic system's matrices: each vehicle's DOFs in turn (a quarter car's
    ``[u_v, u_t]``, a half car's ``[u_b, theta, u_t1, u_t2]``), then the modal
    coordinates ``q`` (from index ``nv``)."""

    def __init__(self, bodies: list[Body], beam: ModalBeam, patch: str = "linear"):
        if patch not in ("linear", "exact"):
            raise ValueError(f"patch must be 'linear' or 'exact', got {patch!r}")
        self.bodies, self.beam, self.patch = bodies, beam, patch
        self.points = [p for body in bodies for p in body.points]
        m = beam.n_modes
        self.nv = nv = sum(body.size for body in bodies)
        n = nv + m
        self.M = np.zeros((n, n))
        self.C = np.zeros((n, n))
        self.K = np.zeros((n, n))
        self.Fg = np.zeros(n)
        for body in bodies:
            d, car = body.dofs, body.physics
            self.M[d, d], self.C[d, d], self.K[d, d] = car.mass, car.damping, car.stiffness
            self.Fg[d] = car.gravity
        idx = np.arange(nv, n)
        self.M[idx, idx] = beam.modal_mass
        self.C[idx, idx] = beam.modal_damping
        self.K[idx, idx] = beam.modal_stiffness

    def patch_matrices(self, point: Point, x_c: float) -> tuple[np.ndarray, np.ndarray]:
        """``P = dh_i/dq`` and ``Pd = dh_i'/dq`` (the convective part) at contact ``x_c``.

        Linear patch: ``h_i = w(x_c) + w'(x_c) xi_i`` on the bridge (MODEL.md
        section 8); exact: ``h_i = w(x_c + xi_i)``. In both ``dh_i'/dq' = P``.
        """
        xi = point.contact.xi
        on = point.footprint.on_bridge(x_c)[:, None]
        v = point.velocity
        if self.patch == "linear":
            phi, dphi, ddphi = self.beam.shapes(x_c)
            P = on * (phi + xi[:, None] * dphi)
            Pd = on * (v * (dphi + xi[:, None] * ddphi))
        else:
            phi, dphi, _ = self.beam.shapes(x_c + xi)
            P = on * phi
            Pd = on * (v * dphi)
        return P, Pd


def newton_cycles(du: np.ndarray, du_prev: np.ndarray | None) -> bool:
    """Whether Newton's last two corrections undo each other: the two-cycle of Newton
    across a jump of the spring law (each side's linearization points to the other)."""
    if du_prev is None:
        return False
    size = float(np.max(np.abs(du)))
    return size > 0.0 and float(np.max(np.abs(du + du_prev))) <= 0.1 * size


class BlockStep:
    """One step solved by blocks, vehicles then bridge, on the linear patch (MODEL.md
    section 8): the fallback where Newton cycles across a touchdown jump.

    The vehicle block is each vehicle's own step (:meth:`VehicleTire.step`, or the
    half car's), the safeguarded scalar solve that takes the closed graph of the
    spring law where it jumps, against the bridge kinematics at each contact centre
    of the current modal iterate (the four values per contact the co-simulation
    exchanges). The bridge block is the exact solve of the decoupled modal rows under
    the resulting ``(Fz_bridge, My)`` of all contacts. It is the Gauss-Seidel fixed
    point of an implicit co-simulation step, relaxed by a fixed
    ``omega = 1/(1 + rho)``: ``rho`` bounds the loop gain, summed over the contacts:
    each wheel's dynamic stiffness ``S`` (the most the vehicle can answer a road
    displacement with, when a touching spring pins the wheel to the road) plus four
    times the tire's tangent stiffness (the springs around it), times the largest
    modal compliance under one of its springs. The vehicles' answers are monotone
    and the bridge's compliance symmetric positive, so (up to the small convective
    terms of the rates) the block map's gain lies in ``[-rho_true, 0]``; the relaxed
    map then contracts for any ``rho_true < 2 rho + 1``, without a line search or a
    Jacobian. Its fixed point is the step's closed-graph solution, unique because
    the system is monotone.
    """

    def __init__(self, system: NewmarkSystem, A: np.ndarray, dt: float):
        self.system, self.dt = system, dt
        self.nv = system.nv
        self.A_q = np.diag(A)[self.nv:].copy()
        self.S = [s for body in system.bodies for s in body.wheel_stiffnesses(dt)]
        self.c0 = Newmark(dt).c0

    def solve(self, i: int, U, V, Acc, hv: np.ndarray, b: np.ndarray, q: np.ndarray,
              patches: list, tangents: list[float]):
        """The step-end ``u`` (vehicles then modes), each contact's outputs and the
        number of block iterations; ``q`` starts the iteration, ``patches`` holds each
        contact's ``(x_c, P)``, ``tangents`` each tire's tangent stiffness
        ``-dFz/du_t - c0 dFz/dv_t`` near the solution."""
        dt, c0, nv, beam = self.dt, self.c0, self.nv, self.system.beam
        t = i * dt
        bodies, points = self.system.bodies, self.system.points
        starts = []
        for body in bodies:
            body.set_state(i, dt, U, V, Acc, None)
            starts.append(body.vehicle.get_state())
        shapes = [beam.shapes(x_c) for x_c, _ in patches]
        b_q, hv_q, A_q = b[nv:], hv[nv:], self.A_q
        rho = 0.0
        for S, tangent, (_, P) in zip(self.S, tangents, patches, strict=True):
            compliance = float(np.max((P * P) @ (1.0 / A_q))) if P.any() else 0.0
            rho += (S + 4.0 * tangent) * compliance
        omega = 1.0 / (1.0 + rho)
        for k in range(1, BLOCK_MAX_ITER + 1):
            q_rate = c0 * q + hv_q
            kinematics = []
            for point, (phi, dphi, ddphi) in zip(points, shapes, strict=True):
                velocity = point.velocity
                slope = float(dphi @ q)
                kinematics.append(BridgeKinematics(
                    w=float(phi @ q), slope=slope,
                    w_rate=float(phi @ q_rate) + velocity * slope,
                    slope_rate=float(dphi @ q_rate) + velocity * float(ddphi @ q),
                ))
            outs = []
            for body, start in zip(bodies, starts, strict=True):
                if k > 1:
                    body.vehicle.set_state(start)
                outs += body.step(dt, [kinematics[p.index] for p in body.points])
            q_new = b_q
            for (phi, dphi, _), out in zip(shapes, outs, strict=True):
                q_new = q_new - phi * out.Fz_bridge - dphi * out.My
            q_new = q_new / A_q
            change = float(np.max(np.abs(q_new - q)))
            if change <= BLOCK_TOL * float(np.max(np.abs(q_new))):
                # The bridge rows hold exactly under the load the vehicles report.
                return np.concatenate((*(body.vehicle.u for body in bodies), q_new)), outs, k
            q = q + omega * (q_new - q)
        raise ConvergenceError(
            f"monolithic block iteration at a touchdown did not converge at t = {t:.9g} s "
            f"(last modal change {change:.3g} m)", t
        )


__all__ = ["BLOCK_MAX_ITER", "BLOCK_TOL", "BlockStep", "NewmarkSystem", "newton_cycles"]
