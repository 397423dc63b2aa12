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
iteration that reaches the solution of the law's closed graph (:mod:`.touchdown`;
docs/MODEL.md, "Choices beyond the model"); Newton stays the method of every other
step. The linear patch's per-step data and spring sums are :mod:`.patch`.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np
from scipy.linalg import lapack

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.bridge.beams import make_beam
from cbv_cosim.common.errors import ConvergenceError
from cbv_cosim.common.newmark import Newmark
from cbv_cosim.results import Results
from cbv_cosim.results.data import (
    BRIDGE_COLUMNS,
    HALF_CAR_COLUMNS,
    VEHICLE_COLUMNS,
    vehicle_column,
)
from cbv_cosim.roughness import per_vehicle
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.bodies import Body, build_bodies
from cbv_cosim.solvers.driver import Progress, Stepper, integrate, iteration_figures
from cbv_cosim.solvers.patch import PointTrack
from cbv_cosim.solvers.touchdown import BlockStep, NewmarkSystem, newton_cycles
from cbv_cosim.system import (
    System,
    coupled_system,
    is_bridge_model,
    vehicle_names,
)
from cbv_cosim.vehicle_tire.road import RoadProfile
from cbv_cosim.vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleOutputs

NEWTON_TOL = 1e-13  # on every displacement unknown (m; modal coordinates in m too)
NEWTON_MAX_ITER = 60
def build_models(system: System, roads) -> tuple[list[Body], ModalBeam]:
    """The physics objects of a coupled system: each vehicle (:class:`Body`, with its
    tire contact points) and the beam, from the parameters its FMU instances would be
    given (one source for both solvers). ``roads``: the road of each vehicle, in order."""
    bridge = next(i for i in system if is_bridge_model(i.model))
    b = bridge.parameters
    beam, _ = make_beam(b)  # the FMU's beam: sines, FE or a modes file (MODEL.md 2, 13)
    return build_bodies(system, roads), beam


def _contact_row(forces, on: np.ndarray, footprint: Footprint) -> tuple:
    """``Fz, Fx, My, stiffness, n_active, Fz_bridge`` and the spring forces of a step."""
    Fz_bridge, My = footprint.bridge_load(forces.Fz_i, on)
    return (forces.Fz, footprint.contact.horizontal_force(forces), My,
            forces.stiffness, forces.n_active, Fz_bridge, forces.f)


def _outputs_row(out: VehicleOutputs) -> tuple:
    return (out.Fz, out.Fx, out.My, out.stiffness, out.n_active, out.Fz_bridge,
            out.spring_forces)


def _quarter_car_values(body: Body, U, V, Acc, rows, x_cs, readings) -> tuple:
    """A quarter car's VEHICLE_COLUMNS."""
    p = body.points[0]
    iv, iw = body.start, p.dof
    Fz, Fx, My, stiffness, n_active, Fz_bridge, _ = rows[p.index]
    return (x_cs[p.index], U[iv], V[iv], Acc[iv], U[iw], V[iw], Acc[iw],
            Fz, Fx, My, stiffness, n_active, Fz_bridge, readings[1 + p.index])


def _half_car_values(body: Body, U, V, Acc, rows, x_cs, readings) -> tuple:
    """A half car's HALF_CAR_COLUMNS: body, then each axle's columns."""
    ib, it = body.start, body.start + 1
    values = [U[ib], V[ib], Acc[ib], U[it], V[it], Acc[it]]
    for p in body.points:
        Fz, Fx, My, stiffness, n_active, Fz_bridge, _ = rows[p.index]
        values += (x_cs[p.index], U[p.dof], V[p.dof], Acc[p.dof], Fz, Fx, My, stiffness,
                   n_active, Fz_bridge, readings[1 + p.index])
    return tuple(values)


class MonolithicStepper(Stepper):
    """One Newmark step of the whole system, by Newton on the full Jacobian.

    A step where Newton cycles across a touchdown jump of the spring law is, with
    the linear patch, solved by :class:`~.touchdown.BlockStep` instead (``fallback_steps``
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
        self.bodies, self.beam = build_models(system, per_vehicle(scenario, roads))
        names = vehicle_names(scenario)
        self.single = names == ("vehicle",)  # a lone quarter car: today's columns
        if self.single:
            self.columns = (
                "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "w_mid", "v_mid", "a_mid",
                "Fz", "Fx", "My", "contact_stiffness", "n_active", "Fz_bridge", "w_contact",
                "newton_iterations",
            )
        else:
            self.columns = ("t", *BRIDGE_COLUMNS, *(
                vehicle_column(name, c) for name, body in zip(names, self.bodies, strict=True)
                for c in (HALF_CAR_COLUMNS if body.half_car else VEHICLE_COLUMNS)),
                "newton_iterations")
        self.system = NewmarkSystem(self.bodies, self.beam, self.patch)
        self.points = self.system.points
        self.nm = Newmark(self.dt)
        sys_ = self.system
        self.A = self.nm.a0 * sys_.M + self.nm.c0 * sys_.C + sys_.K
        self.block = BlockStep(sys_, self.A, self.dt) if self.patch == "linear" else None
        self.fallback_steps = 0
        m, nv = self.beam.n_modes, sys_.nv
        # Sensor and contact-centre readings in one product per step.
        self.probe = np.zeros((nv + m, 1 + len(self.points)))
        bridge = next(i for i in system if is_bridge_model(i.model))
        self.probe[nv:, 0] = self.beam.shapes(bridge.parameters["sensor.x"])[0]
        # The linear patch's per-step data, computed ahead a block of steps at a time.
        self.tracks = ([PointTrack(p, self.beam, self.dt) for p in self.points]
                       if self.patch == "linear" else None)
        n_all = nv + m
        # Fortran order: LAPACK factors it in place, without a transposed copy.
        self._J = np.empty((n_all, n_all), order="F")
        self._A_F = np.asfortranarray(self.A)  # copied into J each iteration
        # A lone quarter car's rows [e_wheel; B] on (u_t, q), and a last row and column
        # that carry the right-hand side through the same product.
        self._Bx = np.zeros((5, 2 + m))
        self._Bx[0, 0] = self._Bx[4, 1 + m] = 1.0
        self._H = self.nm.history_coefficients()
        self._Rates = self.nm.rates_coefficients()
        self._predict = np.array((1.0, self.dt, 0.5 * self.dt * self.dt))
        self.data = None
        first = self.points[0].contact
        self.spring_forces = np.zeros((scenario.n_steps + 1, first.n))

    def initialize(self) -> None:
        """MODEL.md sections 7, 12 and 14: each vehicle as its own subsystem sets it up,
        the bridge at rest with the accelerations of all initial loads."""
        m, nv = self.beam.n_modes, self.system.nv
        self.U, self.V, self.Acc = np.zeros(nv + m), np.zeros(nv + m), np.zeros(nv + m)
        for body in self.bodies:
            vehicle = body.vehicle
            vehicle.initialize(body.initial_state)
            d = body.dofs
            self.U[d], self.V[d], self.Acc[d] = vehicle.u, vehicle.v, vehicle.a
        rows, x_cs = [], []
        load = np.zeros(m)
        for p in self.points:
            x_start = p.x_c(0.0)
            r, r_rate = p.footprint.roughness(x_start, p.velocity)
            P, Pd = self.system.patch_matrices(p, x_start)
            forces = p.contact.evaluate(self.U[p.dof], self.V[p.dof], r + P @ self.U[nv:],
                                        r_rate + P @ self.V[nv:] + Pd @ self.U[nv:])
            load = load - P.T @ forces.Fz_i
            rows.append(_contact_row(forces, p.footprint.on_bridge(x_start), p.footprint))
            x_cs.append(x_start)
        self.Acc[nv:] = load / self.beam.modal_mass
        self.x_cs, self.rows, self.data = x_cs, rows, None
        self.it = 0

    def step(self, n: int) -> int:
        i = n + 1
        dt, system = self.dt, self.system
        nv = system.nv
        Fg = system.Fg
        U, V, Acc = self.U, self.V, self.Acc
        t = i * dt
        if self.tracks is not None:
            data = [track.at(i) for track in self.tracks]
            coupled = [d.coupled for d in data]
            x_cs = [d.x_c for d in data]
        else:
            data = self._exact_setup(t)
            coupled = [d[-1] for d in data]
            x_cs = [d[1] for d in data]
        state = np.array((U, V, Acc))
        hv, ha = self._H.dot(state)
        b = Fg - system.M.dot(ha) - system.C.dot(hv)
        # Newton starts from the constant-acceleration prediction (as the wheel solve of
        # the vehicle FMU does): the springs in contact there are usually those of the
        # solution, so that the second iterate is accepted.
        u = self._predict.dot(state)  # U + dt V + dt^2/2 Acc
        # With several vehicles, one wholly off the span is decoupled from the rest: it
        # steps on its own (its subsystem's step on the rigid road), and its rows are
        # held fixed in Newton, so that it changes nothing of the others' iteration.
        apart: dict[int, VehicleOutputs] = {}
        if not self.single:
            for body in self.bodies:
                if not any(coupled[p.index] for p in body.points):
                    for p, out in zip(body.points, self._step_apart(body, i, u), strict=True):
                        apart[p.index] = out
        held = [body for body in self.bodies if body.points[0].index in apart]
        newton = self._newton_linear if self.tracks is not None else self._newton_exact
        u, rows, it, du, du_prev, tangents = newton(t, u, hv, b, data, apart, held)
        if rows is None:
            if self.block is None or not newton_cycles(du, du_prev):
                raise ConvergenceError(
                    f"monolithic Newton iteration did not converge at t = {t:.9g} s "
                    f"(last correction {np.max(np.abs(du)):.3g} m)", t
                )
            patches = [(x_c, system.patch_matrices(p, x_c)[0])
                       for p, x_c in zip(self.points, x_cs, strict=True)]
            u, outs, block_iters = self.block.solve(i, U, V, Acc, hv, b, u[nv:], patches,
                                                    tangents)
            rows = [_outputs_row(out) for out in outs]
            it += block_iters
            self.fallback_steps += 1
        self.V, self.Acc = self._Rates.dot(np.array((u - U, V, Acc)))
        self.U = u
        if not math.isfinite(sum(u.tolist())):
            raise ConvergenceError(f"non-finite state at t = {t:.9g} s", t)
        self.x_cs, self.data = x_cs, data
        self.rows, self.it = rows, it
        return it

    def _hold(self, R: np.ndarray, J: np.ndarray, held) -> None:
        for body in held:
            d = body.dofs
            R[d] = 0.0
            J[d] = 0.0
            J[d, d] = np.eye(body.size)

    def _newton_linear(self, t, u, hv, b, data, apart, held):
        """Newton on the linear patch (:mod:`.patch`). Returns ``u``, the accepted rows
        (None: not converged), the iterations, the last two corrections and each
        contact's largest tangent stiffness near the end.

        Each contact reads the modes through its shapes ``B = [phi; phi'; phi'']`` at its
        centre, and adds to the Newton system ``B^T G B`` (G: 2 x 3 of weighted spring
        sums), a row and a column ``B^T g`` and its load ``B^T f``: stacked over the
        contacts in contact, a handful of products per iteration for all of them. Every
        sum in them runs over the modes or the contacts in contact only, so a vehicle
        stepped on its own changes nothing of the others' arithmetic. A lone quarter
        car, whose wheel row sits next to the modes, takes the four rows
        ``[e_wheel; B]`` and one 4 x 4 block instead (fewer, larger products).
        """
        A, A_F, c0, nv = self.A, self._A_F, self.nm.c0, self.system.nv
        active = [(track, d, track.point.dof, track.point.velocity)
                  for track, d in zip(self.tracks, data, strict=True)
                  if track.point.index not in apart]
        tangents = [0.0] * len(self.points)
        n_act = len(active)
        lone = n_act == 1 and active[0][2] == nv - 1
        if lone:
            iw = nv - 1
            Bx_aug = self._Bx
            Bx_aug[1:4, 1:-1] = active[0][1].B
            Bx = Bx_aug[:4, :-1]
            Bx3 = Bx[:3]
            J_subT = self._J.T[iw:, iw:]
            known = Bx.dot(hv[iw:]).tolist()  # hv of the wheel, B hv of the modes
            known_wheels = known[:1]
            known = known[1:]
        else:
            if n_act == 0:
                B = np.zeros((0, self.beam.n_modes))
            elif n_act == 1:
                B = active[0][1].B
            else:
                B = np.concatenate([d.B for _, d, *_ in active])
            BT = B.T
            G = np.zeros((3 * n_act, 3 * n_act))
            FW = np.zeros((3 * n_act, 1 + n_act))  # [f | g of each contact] against B^T
            wheels = [iw for _, _, iw, _ in active]
            known = B.dot(hv[nv:]).tolist()  # B hv of the modes: q_rate = c0 q + hv
            known_wheels = [float(hv[iw]) for iw in wheels]
            Jqq = self._J[nv:, nv:]
        J = self._J
        du = du_prev = None
        sums: list[tuple] = []
        for it in range(1, NEWTON_MAX_ITER + 1):  # noqa: B007 (read after the loop)
            if lone:
                u_t, w, slope, curvature = Bx.dot(u[iw:]).tolist()
                seen = (w, slope, curvature)
                wheel_u = (u_t,)
            else:
                seen = B.dot(u[nv:]).tolist()  # w, w', w'' at each contact centre
                wheel_u = [float(u[iw]) for iw in wheels]
            sums = []
            loads, tangent_list = [], []
            for k, (track, d, _, v) in enumerate(active):
                j = 3 * k
                w, slope, curvature = seen[j:j + 3]
                u_t = wheel_u[k]
                v_t = c0 * u_t + known_wheels[k]
                Fz, kz, cz, F0, K0, C0, F1, K1, C1, K2, C2 = track.sums(
                    d, u_t, v_t, w, c0 * w + known[j] + v * slope, slope,
                    c0 * slope + known[j + 1] + v * curvature)
                tangent = kz + c0 * cz
                # P = [on, on xi] [phi; phi'] and Pd = v [on, on xi] [phi'; phi''] (MODEL.md 8).
                G0, G1, G2 = K0 + c0 * C0, K1 + c0 * C1, K2 + c0 * C2
                g1, c1, c2 = G1 + v * C0, v * C1, v * C2
                if lone:
                    # [CM | r]: the 3 x 4 block and the load, one product below.
                    CM = np.array(((tangent, -G0, -g1, -c1, -Fz), (-G0, G0, g1, c1, F0),
                                   (-G1, G1, G2 + c1, c2, F1)))
                else:
                    G[j:j + 2, j:j + 3] = ((G0, g1, c1), (G1, G2 + c1, c2))
                    FW[j, 0], FW[j + 1, 0] = F0, F1
                    FW[j, 1 + k], FW[j + 1, 1 + k] = G0, G1
                    loads.append(Fz)
                    tangent_list.append(tangent)
                sums.append((track.point.index, Fz, kz, F0, F1, tangent))
            np.copyto(J, A_F)
            R = b - A.dot(u)  # minus the residual: the right-hand side of J du = -R
            if lone:
                # Transposed, so that the rows added are the Fortran-ordered J's columns.
                update = CM.dot(Bx_aug).T.dot(Bx3)
                J_subT += update[:-1]
                R[iw:] -= update[-1]
            elif n_act:
                GB = G.dot(B)
                Jqq += BT.dot(GB)
                cols = BT.dot(FW)
                R[nv:] -= cols[:, 0]
                J[wheels, nv:] -= GB[0::3]
                J[nv:, wheels] -= cols[:, 1:]
                J[wheels, wheels] += tangent_list
                R[wheels] += loads
            if held:
                self._hold(R, J, held)
            du_prev = du
            # LAPACK directly: at 7x7 the wrapper of np.linalg.solve costs more than the solve.
            _, _, du, info = lapack.dgesv(J, R, overwrite_a=1, overwrite_b=1)
            if info != 0:
                raise ConvergenceError(f"singular Newton matrix at t = {t:.9g} s", t)
            # Accept the iterate whose forces were just evaluated once the next
            # correction is negligible: state and forces stay exactly consistent.
            # Never the start value itself: a step whose whole increment is below the
            # tolerance would otherwise be dropped, freezing the state (small dt).
            if it > 1 and max(map(abs, du.tolist())) <= NEWTON_TOL:
                return u, self._linear_rows(sums, apart), it, du, du_prev, tangents
            u += du
            if it > NEWTON_MAX_ITER - 2:  # the last two iterates: both sides of a cycle
                for k, *_, tangent in sums:
                    tangents[k] = max(tangents[k], tangent)
        return u, None, it, du, du_prev, tangents

    def _linear_rows(self, sums, apart) -> list[tuple]:
        """Each contact's record row at the accepted iterate (``sums`` of
        :meth:`_newton_linear`, the springs' forces in each track's buffer)."""
        rows: list[tuple | None] = [None] * len(self.points)
        for k, out in apart.items():
            rows[k] = _outputs_row(out)
        for k, Fz, kz, F0, F1, _ in sums:
            f, Fx, n_active = self.tracks[k].springs(Fz)
            rows[k] = (Fz, Fx, F1, kz, n_active, F0, f)
        return rows

    def _exact_setup(self, t: float) -> list[tuple]:
        """Per contact for the exact patch: centre, roughness, patch and whether it
        touches the span."""
        setup = []
        for p in self.points:
            x_c = p.x_c(t)
            r, r_rate = p.footprint.roughness(x_c, p.velocity)
            P, Pd = self.system.patch_matrices(p, x_c)
            setup.append((p, x_c, r, r_rate, P, Pd, P.T, bool(P.any() or Pd.any())))
        return setup

    def _newton_exact(self, t, u, hv, b, setup, apart, held):
        """Newton with each contact's full patch matrices (the exact patch: the beam under
        every spring). Returns as :meth:`_newton_linear`."""
        A, nv, c0 = self.A, self.system.nv, self.nm.c0
        du = du_prev = None
        tangents = [0.0] * len(self.points)
        for it in range(1, NEWTON_MAX_ITER + 1):  # noqa: B007 (read after the loop)
            q = u[nv:]
            v_all = c0 * u + hv
            R = A @ u - b
            J = A.copy()
            self._hold(R, J, held)
            all_forces = []
            for p, _, r, r_rate, P, Pd, PT, coupled in setup:
                if p.index in apart:
                    all_forces.append(None)
                    continue
                iw = p.dof
                h = r + P @ q
                h_rate = r_rate + P @ v_all[nv:] + Pd @ q
                forces = p.contact.evaluate(u[iw], v_all[iw], h, h_rate)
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
            _, _, du, info = lapack.dgesv(J, -R, overwrite_a=1, overwrite_b=1)
            if info != 0:
                raise ConvergenceError(f"singular Newton matrix at t = {t:.9g} s", t)
            if it > 1 and np.max(np.abs(du)) <= NEWTON_TOL:
                rows = [_outputs_row(apart[p.index]) if f is None else
                        _contact_row(f, p.footprint.on_bridge(x_c), p.footprint)
                        for f, (p, x_c, *_) in zip(all_forces, setup, strict=True)]
                return u, rows, it, du, du_prev, tangents
            u += du
            if it > NEWTON_MAX_ITER - 2:
                tangents = [tg if f is None else max(tg, f.stiffness + c0 * f.damping)
                            for tg, f in zip(tangents, all_forces, strict=True)]
        return u, None, it, du, du_prev, tangents

    def _step_apart(self, body: Body, i: int, u: np.ndarray) -> list[VehicleOutputs]:
        """Vehicle ``body``, wholly off the span, advanced to step ``i`` on its own; its
        step-end displacements go into ``u``."""
        # Its last outputs are only read back: evaluating them again would cost a
        # contact evaluation per tire.
        last = [VehicleOutputs(Fz, Fz_bridge, My, Fx, stiffness, n_active, f)
                for Fz, Fx, My, stiffness, n_active, Fz_bridge, f
                in (self.rows[p.index] for p in body.points)]
        body.set_state(i, self.dt, self.U, self.V, self.Acc, last)
        outs = body.step(self.dt, [BridgeKinematics() for _ in body.points])
        u[body.dofs] = body.vehicle.u
        return outs

    def record(self, n: int, row: np.ndarray) -> None:
        probe, U, V, Acc = self.probe, self.U, self.V, self.Acc
        nv = self.system.nv
        if self.data is not None and self.tracks is not None:
            for k, d in enumerate(self.data, start=1):
                probe[nv:, k] = d.B[0]
        else:
            for k, x_c in enumerate(self.x_cs, start=1):
                probe[nv:, k] = self.beam.shapes(x_c)[0]
        if self.single:
            (w_mid, w_contact), (v_mid, _), (a_mid, _) = np.array((U, V, Acc)).dot(probe).tolist()
            Fz, Fx, My, stiffness, n_active, Fz_bridge, f = self.rows[0]
            u_v, u_t = U[:2].tolist()
            v_v, v_t = V[:2].tolist()
            a_v, a_t = Acc[:2].tolist()
            row[:] = (
                n * self.dt, self.x_cs[0], u_v, v_v, a_v, u_t, v_t, a_t,
                w_mid, v_mid, a_mid,
                Fz, Fx, My, stiffness, n_active, Fz_bridge, w_contact, self.it,
            )
        else:
            readings = U @ probe
            w_mid = readings[0]
            values = [n * self.dt, w_mid, V @ probe[:, 0], Acc @ probe[:, 0]]
            for body in self.bodies:
                part = _half_car_values if body.half_car else _quarter_car_values
                values += part(body, U, V, Acc, self.rows, self.x_cs, readings)
            values.append(self.it)
            row[:] = values
            f = self.rows[0][-1]
        self.spring_forces[n] = f

    def statistics(self, iterations: np.ndarray) -> dict:
        return {"method": "monolithic", "patch": self.patch, **iteration_figures(iterations),
                "fallback_steps": self.fallback_steps}

    def extras(self) -> dict:
        # The first contact's springs (the only vehicle's in the one-vehicle form).
        return {"spring_offsets": self.points[0].contact.xi.copy(),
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
