"""The half car stepped on its own: body and two axles over their footprints, with
the bridge kinematics at each contact centre as inputs (MODEL.md sections 8 and 14).

This is the physics the HalfCar FMU wraps. Each axle's tire is the quarter car's:
the same contact models, footprint, road sampling and wheel solve
(``vehicle_tire``); only the body between the axles is the half car's own.
"""

from __future__ import annotations

import numpy as np

from ..common.errors import ConvergenceError, ModelError
from ..common.newmark import Newmark
from ..vehicle_tire.vehicle import BridgeKinematics, Footprint, VehicleOutputs, check_travel
from ..vehicle_tire.wheel import NEWTON_TOL, WheelSolver
from .half_car import HalfCar

# Rounds of the two wheel solves in turn (MODEL.md section 14: two or three suffice).
MAX_ROUNDS = 50

BODY, WHEELS = slice(0, 2), slice(2, 4)


class HalfCarTire:
    """Half car on two footprints, advanced by Newmark; ``x_start`` is the front
    contact's position at t = 0, the rear follows ``a_1 + a_2`` behind."""

    def __init__(self, car: HalfCar, footprints: tuple[Footprint, Footprint], speed: float,
                 x_start: float = 0.0, direction: int = 1):
        check_travel(speed, x_start, direction)
        self.car = car
        self.footprints = tuple(footprints)
        self.contacts = tuple(f.contact for f in self.footprints)
        self.wheels = tuple(WheelSolver(c) for c in self.contacts)
        self.speed = float(speed)
        self.velocity = float(direction) * self.speed
        self.x_start = float(x_start)
        # Contact offsets from the front contact, along x (the rear is behind).
        self.offsets = (0.0, -float(direction) * car.wheelbase)
        self.M, self.C, self.K, self.Fg = car.mass, car.damping, car.stiffness, car.gravity
        self.t = 0.0
        self.u = np.zeros(4)
        self.v = np.zeros(4)
        self.a = np.zeros(4)
        self.bridge = (BridgeKinematics(), BridgeKinematics())
        self.outputs: tuple[VehicleOutputs, VehicleOutputs] | None = None
        self._dt: float | None = None
        self._coefficients: tuple = ()
        self._clock: tuple[float, float | None, int] = (0.0, None, 0)  # as VehicleTire's

    # -- state -----------------------------------------------------------------
    def x_contact(self, i: int, t: float | None = None) -> float:
        """Position of contact ``i`` (0 front, 1 rear) at ``t`` (default: now)."""
        t = self.t if t is None else t
        return self.x_start + self.velocity * t + self.offsets[i]

    def get_state(self) -> dict:
        return {
            "t": self.t, "clock": self._clock, "u": self.u.copy(), "v": self.v.copy(),
            "a": self.a.copy(),
            "bridge": [(b.w, b.slope, b.w_rate, b.slope_rate) for b in self.bridge],
            "outputs": self.outputs,  # never mutated once made: shared, not copied
        }

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        t0, dt, k = state.get("clock", (self.t, None, 0))
        self._clock = (float(t0), None if dt is None else float(dt), int(k))
        self.u = np.array(state["u"], dtype=float)
        self.v = np.array(state["v"], dtype=float)
        self.a = np.array(state["a"], dtype=float)
        self.bridge = tuple(BridgeKinematics(*b) for b in state["bridge"])
        outputs = state.get("outputs")
        if outputs is None:
            self.outputs = self._evaluate()
        else:
            self.outputs = tuple(o if isinstance(o, VehicleOutputs) else VehicleOutputs(
                float(o[0]), float(o[1]), float(o[2]), float(o[3]), float(o[4]), int(o[5]),
                np.asarray(o[6], dtype=float)) for o in outputs)

    # -- physics ---------------------------------------------------------------
    def _output(self, i: int, forces, on) -> VehicleOutputs:
        footprint = self.footprints[i]
        Fz_bridge, My = footprint.bridge_load(forces.Fz_i, on,
                                              forces.Fz if forces.Fz_is_sum else None)
        return VehicleOutputs(Fz=forces.Fz, Fz_bridge=Fz_bridge, My=My,
                              Fx=footprint.contact.horizontal_force(forces),
                              stiffness=forces.stiffness, n_active=forces.n_active,
                              spring_forces=forces.f)

    def _evaluate(self) -> tuple[VehicleOutputs, VehicleOutputs]:
        out = []
        for i, footprint in enumerate(self.footprints):
            h, h_rate, on = footprint.heights(self.x_contact(i), self.velocity, self.bridge[i])
            c = footprint.contact
            forces = c.forces(c.prepare(h, h_rate), self.u[2 + i], self.v[2 + i])
            out.append(self._output(i, forces, on))
        return tuple(out)

    def _accelerations(self, Fz: tuple[float, float]) -> np.ndarray:
        F = self.Fg - self.C @ self.v - self.K @ self.u
        F[2] += Fz[0]
        F[3] += Fz[1]
        return F / np.diag(self.M)

    def initialize(self, initial_state: str = "static",
                   bridge: tuple[BridgeKinematics, BridgeKinematics] | None = None) -> None:
        """The state at ``t = 0`` (MODEL.md section 14: each tire under its axle load)
        and its consistent accelerations."""
        self.t = 0.0
        self._clock = (0.0, None, 0)
        self.bridge = tuple(bridge) if bridge is not None else (BridgeKinematics(),
                                                                 BridgeKinematics())
        self.v = np.zeros(4)
        if initial_state == "static":
            u_t = []
            for i, (footprint, wheel, load) in enumerate(zip(
                    self.footprints, self.wheels, self.car.axle_loads, strict=True)):
                h, _, _ = footprint.heights(self.x_contact(i), self.velocity, self.bridge[i])
                u_t.append(wheel.static(h, load))
            self.u = np.array([*self.car.static_body(*u_t), *u_t])
        elif initial_state == "unloaded":
            self.u = np.zeros(4)
        else:
            raise ModelError(f"initial_state must be 'static' or 'unloaded', got {initial_state!r}")
        self.outputs = self._evaluate()
        self.a = self._accelerations((self.outputs[0].Fz, self.outputs[1].Fz))

    def _newmark(self, dt: float) -> tuple:
        """Newmark coefficients and the condensation of the body rows: ``A``'s blocks
        give ``u_B = G_b - G u_W`` and the wheels' Schur complement ``S`` (2x2)."""
        if dt != self._dt:
            nm = Newmark(dt)
            A = nm.a0 * self.M + nm.c0 * self.C + self.K
            A_BB, A_BW, A_WB = A[BODY, BODY], A[BODY, WHEELS], A[WHEELS, BODY]
            G = np.linalg.solve(A_BB, A_BW)
            S = A[WHEELS, WHEELS] - A_WB @ G
            self._coefficients = (nm, A_BB, A_WB, G, S)
            self._dt = dt
        return self._coefficients

    def wheel_stiffness(self, dt: float) -> tuple[float, float]:
        """Each wheel's ``S_ii``: the force per metre of its displacement that one Newmark
        step of ``dt`` takes from the road with the body condensed (the other wheel held)."""
        S = self._newmark(dt)[4]
        return float(S[0, 0]), float(S[1, 1])

    def step(self, dt: float, bridge) -> tuple[VehicleOutputs, VehicleOutputs]:
        """Advance by ``dt`` with each contact's bridge kinematics held as step-end values.

        The body rows are condensed (``_newmark``); the two wheel rows
        ``S u_W - b_W = F(u_W)`` are solved in turn, each the quarter car's monotone
        scalar problem given the other wheel (MODEL.md section 14), until neither
        wheel moves by more than the Newton tolerance.
        """
        nm, A_BB, A_WB, G, S = self._newmark(dt)
        t0, clock_dt, k = self._clock
        if dt != clock_dt:
            t0, clock_dt, k = self.t, dt, 0
        t_new = t0 + (k + 1) * dt
        roads, ons = [], []
        for i, footprint in enumerate(self.footprints):
            x_c = self.x_contact(i, t_new)
            if footprint.single:
                h, h_rate, on = footprint.point(x_c, self.velocity, bridge[i])
                roads.append(footprint.contact.prepare_point(h, h_rate))
            else:
                h, h_rate, on = footprint.heights(x_c, self.velocity, bridge[i])
                roads.append(footprint.contact.prepare(h, h_rate))
            ons.append(on)
        u_n, v_n, a_n = self.u, self.v, self.a
        hv, ha = nm.history(u_n, v_n, a_n)
        b = self.Fg - self.M @ ha - self.C @ hv
        b_B = np.linalg.solve(A_BB, b[BODY])
        b_W = b[WHEELS] - A_WB @ b_B
        u_pred = u_n[WHEELS] + dt * v_n[WHEELS] + 0.5 * dt * dt * a_n[WHEELS]
        u_w = u_n[WHEELS].copy()
        starts = [u_n[2], u_n[3]]
        preds = [u_pred[0], u_pred[1]]
        forces = [None, None]
        c0 = nm.c0
        for _ in range(MAX_ROUNDS):
            change = 0.0
            for i in (0, 1):
                j = 1 - i
                bb = float(b_W[i] - S[i, j] * u_w[j])
                u_i, forces[i] = self.wheels[i].solve(roads[i], float(S[i, i]), bb, c0,
                                                      float(hv[2 + i]), starts[i], preds[i],
                                                      t_new)
                change = max(change, abs(u_i - u_w[i]))
                u_w[i] = u_i
                starts[i] = preds[i] = u_i
            if change <= NEWTON_TOL:
                break
        else:
            raise ConvergenceError(
                f"half-car wheel rounds did not converge at t = {t_new:.9g} s", t_new)
        u = np.empty(4)
        u[WHEELS] = u_w
        u[BODY] = b_B - G @ u_w
        self.v, self.a = nm.rates(u, u_n, v_n, a_n)
        self.u = u
        self.t = t_new
        self._clock = (t0, clock_dt, k + 1)
        self.bridge = tuple(bridge)
        self.outputs = (self._output(0, forces[0], ons[0]), self._output(1, forces[1], ons[1]))
        return self.outputs
