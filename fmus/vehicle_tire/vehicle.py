"""The vehicle-tire subsystem stepped on its own: quarter car plus footprint,
with the bridge kinematics at the contact centre as inputs (MODEL.md section 8).

This is the physics the VehicleTire FMU wraps; the monolithic solver uses the
same quarter car and contact models but couples them to the beam in one system.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import ConvergenceError, ModelError
from ..common.newmark import Newmark
from .contact import ContactForces, ContactModel
from .quarter_car import QuarterCar
from .road import RoadProfile

NEWTON_TOL = 1e-13  # metres on the wheel displacement: far below any physical scale
NEWTON_MAX_ITER = 60


@dataclass(slots=True)
class BridgeKinematics:
    """Bridge deflection, slope and their total rates at the contact centre."""

    w: float = 0.0
    slope: float = 0.0
    w_rate: float = 0.0
    slope_rate: float = 0.0


class Footprint:
    """Road under each spring: roughness plus the bridge's linear patch."""

    def __init__(self, contact: ContactModel, road: RoadProfile | None, bridge_length: float):
        if not (np.isfinite(bridge_length) and bridge_length > 0):
            raise ModelError(f"bridge_length must be > 0, got {bridge_length!r}")
        self.contact = contact
        self.road = road
        self.bridge_length = float(bridge_length)
        # Shared read-only arrays for the common cases of heights(): flat road,
        # footprint wholly on or wholly off the bridge (no per-step allocation).
        n = contact.n
        self._zero = _frozen(np.zeros(n))
        self._all_on = _frozen(np.ones(n, dtype=bool))
        self._all_off = _frozen(np.zeros(n, dtype=bool))

    def on_bridge(self, x_c: float) -> np.ndarray:
        xs = x_c + self.contact.xi
        return (xs >= 0.0) & (xs <= self.bridge_length)

    def roughness(self, x_c: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Road height under each spring and its rate ``v r'`` (springs' undeformed tips)."""
        if self.road is None:
            return self._zero, self._zero
        r, slope = self.road.sample(x_c + self.contact.xi)
        return r, speed * slope

    def heights(self, x_c: float, speed: float, bridge: BridgeKinematics):
        """``h_i = r_i + w + slope xi_i`` (on the bridge only) and its total rate."""
        r, r_rate = self.roughness(x_c, speed)
        xi = self.contact.xi
        first, last = x_c + xi[0], x_c + xi[-1]
        if first >= 0.0 and last <= self.bridge_length:
            on = self._all_on
            h = r + (bridge.w + bridge.slope * xi)
            h_rate = r_rate + (bridge.w_rate + bridge.slope_rate * xi)
        elif last < 0.0 or first > self.bridge_length:
            on = self._all_off
            h, h_rate = r, r_rate
        else:
            on = self.on_bridge(x_c)
            h = r + np.where(on, bridge.w + bridge.slope * xi, 0.0)
            h_rate = r_rate + np.where(on, bridge.w_rate + bridge.slope_rate * xi, 0.0)
        return h, h_rate, on

    def bridge_load(self, Fz_i: np.ndarray, on: np.ndarray) -> tuple[float, float]:
        """``(Fz, My)`` of the springs on the bridge, ``on`` as returned by :meth:`heights`."""
        if on is self._all_off:
            return 0.0, 0.0
        on_load = Fz_i if on is self._all_on else np.where(on, Fz_i, 0.0)
        return float(on_load.sum()), float(on_load @ self.contact.xi)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


@dataclass(slots=True)
class VehicleOutputs:
    """What one evaluation at the current state hands to the bridge and the user."""

    Fz: float  # total vertical force on the wheel
    Fz_bridge: float  # vertical load on the bridge (springs on the bridge)
    My: float  # moment about the contact centre of the load on the bridge
    Fx: float
    stiffness: float
    n_active: int
    spring_forces: np.ndarray


class VehicleTire:
    """Quarter car on its footprint, advanced by Newmark with Newton iteration."""

    def __init__(
        self,
        car: QuarterCar,
        footprint: Footprint,
        speed: float,
        x_start: float = 0.0,
    ):
        if not (np.isfinite(speed) and speed > 0):
            raise ModelError(f"speed must be > 0, got {speed!r}")
        if not np.isfinite(x_start):
            raise ModelError(f"x_start must be finite, got {x_start!r}")
        self.car = car
        self.footprint = footprint
        self.contact = footprint.contact
        self.speed = float(speed)
        self.x_start = float(x_start)
        self.M = car.mass
        self.C = car.damping
        self.K = car.stiffness
        self.Fg = car.gravity
        self.t = 0.0
        self.u = np.zeros(2)
        self.v = np.zeros(2)
        self.a = np.zeros(2)
        self.bridge = BridgeKinematics()
        self.outputs: VehicleOutputs | None = None
        self._dt: float | None = None  # step size of the cached Newmark coefficients
        self._coefficients: tuple[float, ...] = ()
        # t = t0 + k dt since the step size last changed, not a running sum: the
        # road's slope jumps at its grid points, and x_c lands on them (5 mm steps
        # on a 1 mm grid), so x_c must round exactly as everywhere else (n dt).
        self._clock: tuple[float, float | None, int] = (0.0, None, 0)

    # -- state -----------------------------------------------------------------
    @property
    def x_c(self) -> float:
        return self.x_start + self.speed * self.t

    def get_state(self) -> dict:
        b = self.bridge
        return {
            "t": self.t,
            "clock": self._clock,
            "u": self.u.copy(),
            "v": self.v.copy(),
            "a": self.a.copy(),
            "bridge": (b.w, b.slope, b.w_rate, b.slope_rate),
            "outputs": self.outputs,  # never mutated once made: shared, not copied
        }

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        t0, dt, k = state.get("clock", (self.t, None, 0))
        self._clock = (float(t0), None if dt is None else float(dt), int(k))
        self.u = np.array(state["u"], dtype=float)
        self.v = np.array(state["v"], dtype=float)
        self.a = np.array(state["a"], dtype=float)
        self.bridge = BridgeKinematics(*state["bridge"])
        outputs = state.get("outputs")
        self.outputs = self._evaluate() if outputs is None else outputs

    # -- physics ---------------------------------------------------------------
    def _forces(self, u_t: float, v_t: float, h, h_rate) -> ContactForces:
        return self.contact.evaluate(u_t, v_t, h, h_rate)

    def _evaluate(self) -> VehicleOutputs:
        h, h_rate, on = self.footprint.heights(self.x_c, self.speed, self.bridge)
        forces = self.contact.forces(self.contact.prepare(h, h_rate), self.u[1], self.v[1])
        return self._outputs(forces, on)

    def _outputs(self, forces: ContactForces, on: np.ndarray) -> VehicleOutputs:
        Fz_bridge, My = self.footprint.bridge_load(forces.Fz_i, on)
        return VehicleOutputs(
            Fz=forces.Fz,
            Fz_bridge=Fz_bridge,
            My=My,
            Fx=self.contact.horizontal_force(forces),
            stiffness=forces.stiffness,
            n_active=forces.n_active,
            spring_forces=forces.f,
        )

    def _accelerations(self, Fz: float) -> np.ndarray:
        F = self.Fg - self.C @ self.v - self.K @ self.u
        F[1] += Fz
        return F / np.diag(self.M)

    def static_wheel(self, h: np.ndarray) -> float:
        """Wheel position where the springs carry the vehicle's weight on heights ``h``.

        The spring law is monotone in ``u_t``, so Newton safeguarded by a bracket
        always converges (MODEL.md section 7).
        """
        weight = self.car.weight
        zero = np.zeros_like(h)
        # Bracket: at the highest road point nothing is compressed (F = 0 < W);
        # low enough, the centre spring alone carries W.
        hi = float(h.max())
        kn, p = self.contact.kn, self.contact.exponent
        lo = float(h.min()) - (weight / kn) ** (1.0 / p) - 1e-9
        u = hi - (weight / self.contact.k_t) ** (1.0 / p)
        u = min(max(u, lo), hi)
        for _ in range(200):
            res = self._forces(u, 0.0, h, zero)
            g = res.Fz - weight
            if g > 0:
                lo = u
            else:
                hi = u
            step = g / res.stiffness if res.stiffness > 0 else np.inf
            u_new = u + step
            if not (lo < u_new < hi):
                u_new = 0.5 * (lo + hi)
            if abs(u_new - u) <= NEWTON_TOL:
                return u_new
            u = u_new
        raise ConvergenceError("static equilibrium of the tire did not converge", 0.0)

    def initialize(self, initial_state: str = "static", bridge: BridgeKinematics | None = None):
        """Set the state at ``t = 0`` and its consistent accelerations."""
        self.t = 0.0
        self._clock = (0.0, None, 0)
        self.bridge = bridge or BridgeKinematics()
        self.v = np.zeros(2)
        if initial_state == "static":
            h, _, _ = self.footprint.heights(self.x_c, self.speed, self.bridge)
            u_t = self.static_wheel(h)
            self.u = np.array([self.car.static_body(u_t), u_t])
        elif initial_state == "unloaded":
            self.u = np.zeros(2)
        else:
            raise ModelError(f"initial_state must be 'static' or 'unloaded', got {initial_state!r}")
        self.outputs = self._evaluate()
        self.a = self._accelerations(self.outputs.Fz)

    def _newmark(self, dt: float) -> tuple[float, ...]:
        """Newmark coefficients and the matrix ``A = a0 M + c0 C + K`` as scalars.

        Two DOF: plain floats beat 2x2 numpy arrays several times over, and the
        coefficients are kept while the step size stays the same.
        """
        if dt != self._dt:
            nm = Newmark(dt)
            car = self.car
            coupling = nm.c0 * car.c_s + car.k_s
            self._coefficients = (
                nm.a0, nm.a1, nm.a2, nm.c0, nm.c1, nm.c2,
                nm.a0 * car.m_v + coupling, -coupling, nm.a0 * car.m_t + coupling,
            )
            self._dt = dt
        return self._coefficients

    def step(self, dt: float, bridge: BridgeKinematics) -> VehicleOutputs:
        """Advance by ``dt`` with the bridge kinematics held as step-end values."""
        a0, a1, a2, c0, c1, c2, A00, A01, A11 = self._newmark(dt)
        t0, clock_dt, k = self._clock
        if dt != clock_dt:
            t0, clock_dt, k = self.t, dt, 0
        t_new = t0 + (k + 1) * dt
        x_new = self.x_start + self.speed * t_new
        h, h_rate, on = self.footprint.heights(x_new, self.speed, bridge)
        road = self.contact.prepare(h, h_rate)
        (un0, un1), (vn0, vn1), (an0, an1) = self.u.tolist(), self.v.tolist(), self.a.tolist()
        # Newmark history: step-end v = c0 u + hv, a = a0 u + ha (common/newmark.py).
        hv0 = -c0 * un0 + c1 * vn0 + c2 * an0
        hv1 = -c0 * un1 + c1 * vn1 + c2 * an1
        ha0 = -a0 * un0 - a1 * vn0 - a2 * an0
        ha1 = -a0 * un1 - a1 * vn1 - a2 * an1
        # Residual R(u) = A u - b - [0, Fz(u)], b = Fg - M ha - C hv (MODEL.md section 3).
        car = self.car
        damper = car.c_s * (hv0 - hv1)
        b0 = -car.m_v * car.g - car.m_v * ha0 - damper
        b1 = -car.m_t * car.g - car.m_t * ha1 + damper
        u0, u1 = un0, un1
        # The first Newton step follows the springs in contact at the constant-
        # acceleration prediction of the wheel: usually the converged patch, so
        # the second iterate is accepted.
        u_pred = un1 + dt * vn1 + 0.5 * dt * dt * an1
        patch = (u_pred, c0 * u_pred + hv1)
        for it in range(NEWTON_MAX_ITER):
            v_t = c0 * u1 + hv1
            if it == 0:
                Fz, kz, cz = self.contact.vertical_force(road, u1, v_t, patch)
            else:
                # From the second iterate on the step has usually converged (the law
                # is piecewise linear): evaluate in full, ready to be accepted.
                forces = self.contact.forces(road, u1, v_t)
                Fz, kz, cz = forces.Fz, forces.stiffness, forces.damping
            r0 = A00 * u0 + A01 * u1 - b0
            r1 = A01 * u0 + A11 * u1 - b1 - Fz
            j11 = A11 + kz + c0 * cz
            det = A00 * j11 - A01 * A01
            du1 = -(A00 * r1 - A01 * r0) / det
            du0 = -(r0 + A01 * du1) / A00
            # Accept the iterate whose forces were just evaluated once the next
            # correction is negligible: state and forces stay exactly consistent.
            # Never the start value itself: a step whose whole increment is below the
            # tolerance would otherwise be dropped, freezing the state (small dt).
            if it and abs(du1) <= NEWTON_TOL and abs(du0) <= NEWTON_TOL:
                break
            u0 += du0
            u1 += du1
        else:
            raise ConvergenceError(
                f"tire contact Newton iteration did not converge at t = {t_new:.9g} s", t_new
            )
        self.t = t_new
        self._clock = (t0, clock_dt, k + 1)
        self.u = np.array((u0, u1))
        self.v = np.array((c0 * (u0 - un0) + c1 * vn0 + c2 * an0,
                           c0 * (u1 - un1) + c1 * vn1 + c2 * an1))
        self.a = np.array((a0 * (u0 - un0) - a1 * vn0 - a2 * an0,
                           a0 * (u1 - un1) - a1 * vn1 - a2 * an1))
        self.bridge = bridge
        self.outputs = self._outputs(forces, on)
        return self.outputs
