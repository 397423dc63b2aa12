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

    def on_bridge(self, x_c: float) -> np.ndarray:
        xs = x_c + self.contact.xi
        return (xs >= 0.0) & (xs <= self.bridge_length)

    def roughness(self, x_c: float, speed: float) -> tuple[np.ndarray, np.ndarray]:
        """Road height under each spring and its rate ``v r'`` (springs' undeformed tips)."""
        if self.road is None:
            zero = np.zeros(self.contact.n)
            return zero, zero
        r, slope = self.road.sample(x_c + self.contact.xi)
        return r, speed * slope

    def heights(self, x_c: float, speed: float, bridge: BridgeKinematics):
        """``h_i = r_i + w + slope xi_i`` (on the bridge only) and its total rate."""
        r, r_rate = self.roughness(x_c, speed)
        on = self.on_bridge(x_c)
        xi = self.contact.xi
        h = r + np.where(on, bridge.w + bridge.slope * xi, 0.0)
        h_rate = r_rate + np.where(on, bridge.w_rate + bridge.slope_rate * xi, 0.0)
        return h, h_rate, on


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

    # -- state -----------------------------------------------------------------
    @property
    def x_c(self) -> float:
        return self.x_start + self.speed * self.t

    def get_state(self) -> dict:
        b = self.bridge
        return {
            "t": self.t,
            "u": self.u.copy(),
            "v": self.v.copy(),
            "a": self.a.copy(),
            "bridge": (b.w, b.slope, b.w_rate, b.slope_rate),
        }

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        self.u = np.array(state["u"], dtype=float)
        self.v = np.array(state["v"], dtype=float)
        self.a = np.array(state["a"], dtype=float)
        self.bridge = BridgeKinematics(*state["bridge"])
        self.outputs = self._evaluate()

    # -- physics ---------------------------------------------------------------
    def _forces(self, u_t: float, v_t: float, h, h_rate) -> ContactForces:
        return self.contact.evaluate(u_t, v_t, h, h_rate)

    def _evaluate(self) -> VehicleOutputs:
        h, h_rate, on = self.footprint.heights(self.x_c, self.speed, self.bridge)
        forces = self._forces(self.u[1], self.v[1], h, h_rate)
        return self._outputs(forces, on)

    def _outputs(self, forces: ContactForces, on: np.ndarray) -> VehicleOutputs:
        on_load = np.where(on, forces.Fz_i, 0.0)
        return VehicleOutputs(
            Fz=forces.Fz,
            Fz_bridge=float(on_load.sum()),
            My=float(on_load @ self.contact.xi),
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

    def step(self, dt: float, bridge: BridgeKinematics) -> VehicleOutputs:
        """Advance by ``dt`` with the bridge kinematics held as step-end values."""
        nm = Newmark(dt)
        t_new = self.t + dt
        x_new = self.x_start + self.speed * t_new
        h, h_rate, on = self.footprint.heights(x_new, self.speed, bridge)
        hv, ha = nm.history(self.u, self.v, self.a)
        M, C, K = self.M, self.C, self.K
        # Linear part of the residual R(u) = A u - b - [0, Fz(u)].
        A = nm.a0 * M + nm.c0 * C + K
        b = self.Fg - M @ ha - C @ hv
        u = self.u.copy()
        for _ in range(NEWTON_MAX_ITER):
            v_t = nm.c0 * u[1] + hv[1]
            forces = self._forces(u[1], v_t, h, h_rate)
            r0 = A[0, 0] * u[0] + A[0, 1] * u[1] - b[0]
            r1 = A[1, 0] * u[0] + A[1, 1] * u[1] - b[1] - forces.Fz
            j11 = A[1, 1] + forces.stiffness + nm.c0 * forces.damping
            det = A[0, 0] * j11 - A[0, 1] * A[1, 0]
            du1 = -(A[0, 0] * r1 - A[1, 0] * r0) / det
            du0 = -(r0 + A[0, 1] * du1) / A[0, 0]
            # Accept the iterate whose forces were just evaluated once the next
            # correction is negligible: state and forces stay exactly consistent.
            if abs(du1) <= NEWTON_TOL and abs(du0) <= NEWTON_TOL:
                break
            u[0] += du0
            u[1] += du1
        else:
            raise ConvergenceError(
                f"tire contact Newton iteration did not converge at t = {t_new:.9g} s", t_new
            )
        v, a = nm.rates(u, self.u, self.v, self.a)
        self.t, self.u, self.v, self.a = t_new, u, v, a
        self.bridge = bridge
        self.outputs = self._outputs(forces, on)
        return self.outputs
