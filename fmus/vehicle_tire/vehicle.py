"""The vehicle-tire subsystem stepped on its own: quarter car plus footprint,
with the bridge kinematics at the contact centre as inputs (MODEL.md section 8).

This is the physics the VehicleTire FMU wraps; the monolithic solver uses the
same quarter car and contact models but couples them to the beam in one system.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple

import numpy as np

from ..common.errors import ModelError
from ..common.newmark import Newmark
from .contact import ContactForces, ContactModel
from .quarter_car import QuarterCar
from .road import RoadProfile
from .wheel import WheelSolver

# Steps whose road under the footprint is sampled at once (about 1 MB at 250 springs).
STEPS_AHEAD = 256

DIRECTIONS = {"left-to-right": 1, "right-to-left": -1}  # MODEL.md section 12


def direction_sign(direction: str) -> int:
    """``d`` of a direction of travel (+1 left to right, -1 right to left)."""
    if direction not in DIRECTIONS:
        raise ModelError(f"direction = {direction!r} must be {' or '.join(DIRECTIONS)}")
    return DIRECTIONS[direction]


def check_travel(speed: float, x_start: float, direction: int) -> None:
    """Raise unless a vehicle's speed, start position and direction sign are valid."""
    if not (np.isfinite(speed) and speed > 0):
        raise ModelError(f"speed must be > 0, got {speed!r}")
    if not np.isfinite(x_start):
        raise ModelError(f"x_start must be finite, got {x_start!r}")
    if direction not in (1, -1):
        raise ModelError(f"direction must be +1 or -1, got {direction!r}")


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
        self._flat = _frozen(np.zeros((2, n)))
        self._all_on = _frozen(np.ones(n, dtype=bool))
        self._all_off = _frozen(np.zeros(n, dtype=bool))
        self._cells = None if road is None else road.cells(contact.xi)
        self._ends = (float(contact.xi[0]), float(contact.xi[-1]))
        self.single = n == 1  # one spring: point() serves it
        self._sampled: tuple[tuple[float, float], np.ndarray] | None = None
        # Roughness sampled ahead for the centres of the coming steps (sample_ahead):
        # row m of the block for the centre that _ahead maps to m.
        self._ahead: dict[float, int] = {}
        self._ahead_velocity = 0.0
        self._block = np.empty((0, 2, n))
        self._sampled_point: tuple[tuple[float, float], tuple[float, float]] | None = None
        # The bridge's patch a + b xi as columns (a, a') and (b, b'): heights and their
        # rates are rows of one (2, n) array, each operation doing both.
        self._a = np.zeros((2, 1))
        self._b = np.zeros((2, 1))

    def on_bridge(self, x_c: float) -> np.ndarray:
        xs = x_c + self.contact.xi
        return (xs >= 0.0) & (xs <= self.bridge_length)

    def roughness(self, x_c: float, velocity: float) -> tuple[np.ndarray, np.ndarray]:
        """Road height under each spring and its rate ``V r'`` (springs' undeformed tips),
        ``V`` the signed velocity of the contact centre (MODEL.md section 12)."""
        rough = self._roughness(x_c, velocity)
        return rough[0], rough[1]

    def _roughness(self, x_c: float, velocity: float) -> np.ndarray:
        """:meth:`roughness` as the rows of one read-only (2, n) array."""
        if self.road is None:
            return self._flat
        m = self._ahead.get(x_c)
        if m is not None and velocity == self._ahead_velocity:
            return self._block[m]
        # An implicit master repeats each step at the same position: sample once.
        key = (x_c, velocity)
        if self._sampled is not None and self._sampled[0] == key:
            return self._sampled[1]
        rough = np.empty((2, self.contact.n))
        self.road.sample_along(x_c, self.contact.xi, self._cells, velocity, rough)
        rough.setflags(write=False)
        self._sampled = (key, rough)
        return rough

    def knows(self, x_c: float, velocity: float) -> bool:
        """Whether the roughness at centre ``x_c`` is sampled ahead already."""
        return x_c in self._ahead and velocity == self._ahead_velocity

    def roughness_along(self, centres: np.ndarray, velocity: float
                        ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`roughness` at each of the contact centres ``centres``, as rows of two
        (steps, n) arrays: the same arithmetic, element by element."""
        if self.road is None:
            zero = np.zeros((centres.size, self.contact.n))
            return zero, zero
        r, slope = self.road.sample(centres[:, None] + self.contact.xi,
                                    1 if velocity > 0 else -1)
        return r, velocity * slope

    def sample_ahead(self, centres: np.ndarray, velocity: float) -> None:
        """Sample the roughness under the springs for each of the coming steps' contact
        centres ``centres`` at once (:meth:`roughness` of each, the same arithmetic on a
        (steps, n) array): the centre moves by a known amount each step, and one
        sampling of a block costs a step about what one footprint's sampling did."""
        if self.road is None:
            return
        block = np.empty((centres.size, 2, self.contact.n))
        block[:, 0], block[:, 1] = self.roughness_along(centres, velocity)
        block.setflags(write=False)
        self._block = block
        self._ahead = {x: m for m, x in enumerate(centres.tolist())}
        self._ahead_velocity = velocity

    def point(self, x_c: float, velocity: float,
              bridge: BridgeKinematics) -> tuple[float, float, np.ndarray]:
        """:meth:`heights` of a footprint of one spring (at ``xi = 0``), as floats: the
        same formulas in scalar arithmetic."""
        x = x_c + self._ends[0]
        key = (x_c, velocity)
        if self.road is None:
            r = rate = 0.0
        elif self._sampled_point is not None and self._sampled_point[0] == key:
            r, rate = self._sampled_point[1]
        else:
            r, rate = self.road.sample_point(x, velocity)
            self._sampled_point = (key, (r, rate))
        if x < 0.0 or x > self.bridge_length:
            return r, rate, self._all_off
        xi = self._ends[0]
        return ((xi * bridge.slope + bridge.w) + r, (xi * bridge.slope_rate + bridge.w_rate) + rate,
                self._all_on)

    def heights(self, x_c: float, velocity: float, bridge: BridgeKinematics):
        """``h_i = r_i + w + slope xi_i`` (on the bridge only) and its total rate."""
        rough = self._roughness(x_c, velocity)
        xi = self.contact.xi
        first, last = x_c + self._ends[0], x_c + self._ends[1]
        if last < 0.0 or first > self.bridge_length:
            return rough[0], rough[1], self._all_off
        a, b = self._a, self._b
        a[0, 0], a[1, 0] = bridge.w, bridge.w_rate
        b[0, 0], b[1, 0] = bridge.slope, bridge.slope_rate
        patch = xi * b
        patch += a
        if first >= 0.0 and last <= self.bridge_length:
            on = self._all_on
        else:
            on = self.on_bridge(x_c)
            patch = np.where(on, patch, 0.0)
        patch += rough
        return patch[0], patch[1], on

    def bridge_load(self, Fz_i: np.ndarray, on: np.ndarray,
                    total: float | None = None) -> tuple[float, float]:
        """``(Fz, My)`` of the springs on the bridge, ``on`` as returned by :meth:`heights`;
        ``total``: ``Fz_i``'s sum, when known."""
        if on is self._all_off:
            return 0.0, 0.0
        if total is not None and self.single:
            return total, 0.0 + total * self._ends[0]  # numpy's dot of one element
        if on is self._all_on:
            on_load = Fz_i
            if total is None:
                total = float(np.add.reduce(Fz_i))
        else:
            on_load = np.where(on, Fz_i, 0.0)
            total = float(np.add.reduce(on_load))
        return total, float(on_load.dot(self.contact.xi))


def _state_array(values) -> np.ndarray:
    """A saved ``u``, ``v`` or ``a``: kept if read-only (a state of this physics, never
    changed), else copied (a caller's array, or deserialized values)."""
    if isinstance(values, np.ndarray) and not values.flags.writeable:
        return values
    return np.array(values, dtype=float)


def _frozen(a: np.ndarray) -> np.ndarray:
    a.flags.writeable = False
    return a


class VehicleOutputs(NamedTuple):
    """What one evaluation at the current state hands to the bridge and the user.

    A tuple, so that a serialized FMU state carries it (fmu_state.encode_state): at a
    touchdown the forces are not a function of the state alone (the touching springs'
    share of their jump is the balance of the step), so they are restored, not
    re-evaluated.
    """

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
        direction: int = 1,
    ):
        check_travel(speed, x_start, direction)
        self.car = car
        self.footprint = footprint
        self.contact = footprint.contact
        self.wheel = WheelSolver(self.contact)
        self.speed = float(speed)
        self.x_start = float(x_start)
        # Signed: x_c = x_start + V t, and every rate of the contact uses V (MODEL.md 12).
        self.velocity = float(direction) * self.speed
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
        return self.x_start + self.velocity * self.t

    def get_state(self) -> dict:
        b = self.bridge
        return {
            "t": self.t,
            "clock": self._clock,
            # Read-only after each step (step() makes them so): shared, not copied.
            "u": self.u if not self.u.flags.writeable else self.u.copy(),
            "v": self.v if not self.v.flags.writeable else self.v.copy(),
            "a": self.a if not self.a.flags.writeable else self.a.copy(),
            "bridge": (b.w, b.slope, b.w_rate, b.slope_rate),
            "outputs": self.outputs,  # never mutated once made: shared, not copied
        }

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        t0, dt, k = state.get("clock", (self.t, None, 0))
        self._clock = (float(t0), None if dt is None else float(dt), int(k))
        self.u, self.v, self.a = (_state_array(state[k]) for k in ("u", "v", "a"))
        self.bridge = BridgeKinematics(*state["bridge"])
        outputs = state.get("outputs")
        if outputs is None:
            self.outputs = self._evaluate()
        elif isinstance(outputs, VehicleOutputs):
            self.outputs = outputs
        else:  # deserialized: a list of the fields
            Fz, Fz_bridge, My, Fx, stiffness, n_active, spring_forces = outputs
            self.outputs = VehicleOutputs(float(Fz), float(Fz_bridge), float(My), float(Fx),
                                          float(stiffness), int(n_active),
                                          np.asarray(spring_forces, dtype=float))

    # -- physics ---------------------------------------------------------------
    def _forces(self, u_t: float, v_t: float, h, h_rate) -> ContactForces:
        return self.contact.evaluate(u_t, v_t, h, h_rate)

    def _evaluate(self) -> VehicleOutputs:
        h, h_rate, on = self.footprint.heights(self.x_c, self.velocity, self.bridge)
        forces = self.contact.forces(self.contact.prepare(h, h_rate), self.u[1], self.v[1])
        return self._outputs(forces, on)

    def _outputs(self, forces: ContactForces, on: np.ndarray) -> VehicleOutputs:
        Fz_bridge, My = self.footprint.bridge_load(
            forces.Fz_i, on, forces.Fz if forces.Fz_is_sum else None)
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
        """Wheel position where the springs carry the vehicle's weight on heights ``h``
        (MODEL.md section 7)."""
        return self.wheel.static(h, self.car.weight)

    def initialize(self, initial_state: str = "static", bridge: BridgeKinematics | None = None):
        """Set the state at ``t = 0`` and its consistent accelerations."""
        self.t = 0.0
        self._clock = (0.0, None, 0)
        self.bridge = bridge or BridgeKinematics()
        self.v = np.zeros(2)
        if initial_state == "static":
            h, _, _ = self.footprint.heights(self.x_c, self.velocity, self.bridge)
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
        coefficients are kept while the step size stays the same. Also the
        condensation of the body row (:meth:`step`): ``A01/A00`` and the wheel's
        dynamic stiffness ``S = A11 - A01^2/A00``, written as a sum of positive terms.
        """
        if dt != self._dt:
            nm = Newmark(dt)
            car = self.car
            coupling = nm.c0 * car.c_s + car.k_s
            A00 = nm.a0 * car.m_v + coupling
            S = nm.a0 * car.m_t + coupling * (nm.a0 * car.m_v) / A00
            self._coefficients = (
                nm.a0, nm.a1, nm.a2, nm.c0, nm.c1, nm.c2,
                A00, -coupling, -coupling / A00, S,
            )
            self._dt = dt
        return self._coefficients

    def wheel_stiffness(self, dt: float) -> float:
        """``S = A11 - A01^2/A00``: the force per metre of wheel displacement that one
        Newmark step of ``dt`` takes from the road with the body row condensed."""
        return self._newmark(dt)[-1]

    def step(self, dt: float, bridge: BridgeKinematics) -> VehicleOutputs:
        """Advance by ``dt`` with the bridge kinematics held as step-end values.

        The body row of the Newmark equations is linear, ``A00 u_v + A01 u_t = b0``,
        so the step condenses to one equation in the wheel displacement,
        ``R(u_t) = S u_t - bb - Fz(u_t) = 0`` with ``S = A11 - A01^2/A00 > 0``. The
        tire force never grows when the wheel rises (compressions and their rates
        fall with ``u_t``), so ``R`` is strictly increasing: the root is unique.
        Without touchdown jumps ``R`` is also concave (each spring force is a convex
        function of ``u_t``), and Newton converges from the left in a few steps.

        ``R`` is discontinuous where a spring touches with ``delta' > 0``: its force
        jumps from 0 to ``(c_t/n) delta'``. If the root falls into such a jump,
        Newton cycles between the two sides; there the closed graph of the law (a
        spring exactly at ``delta = 0`` carries any force in ``[0, (c_t/n) delta']``)
        still has exactly one solution, which :meth:`WheelSolver.solve` finds.
        """
        a0, a1, a2, c0, c1, c2, A00, A01, ratio, S = self._newmark(dt)
        t0, clock_dt, k = self._clock
        if dt != clock_dt:
            t0, clock_dt, k = self.t, dt, 0
        t_new = t0 + (k + 1) * dt
        x_new = self.x_start + self.velocity * t_new
        if self.footprint.single:
            h, h_rate, on = self.footprint.point(x_new, self.velocity, bridge)
            road = self.contact.prepare_point(h, h_rate)
        else:
            footprint = self.footprint
            if footprint.road is not None and not footprint.knows(x_new, self.velocity):
                # The centres of this and the coming steps, as x_new is computed.
                ahead = t0 + np.arange(k + 1, k + 1 + STEPS_AHEAD) * dt
                footprint.sample_ahead(self.x_start + self.velocity * ahead, self.velocity)
            h, h_rate, on = footprint.heights(x_new, self.velocity, bridge)
            road = self.contact.prepare(h, h_rate)
        (un0, un1), (vn0, vn1), (an0, an1) = self.u.tolist(), self.v.tolist(), self.a.tolist()
        # Newmark history: step-end v = c0 u + hv, a = a0 u + ha (common/newmark.py).
        hv0 = -c0 * un0 + c1 * vn0 + c2 * an0
        hv1 = -c0 * un1 + c1 * vn1 + c2 * an1
        ha0 = -a0 * un0 - a1 * vn0 - a2 * an0
        ha1 = -a0 * un1 - a1 * vn1 - a2 * an1
        # Residual A u - b - [0, Fz(u)], b = Fg - M ha - C hv (MODEL.md section 3),
        # condensed on the wheel: bb = b1 - (A01/A00) b0.
        car = self.car
        damper = car.c_s * (hv0 - hv1)
        b0 = -car.m_v * car.g - car.m_v * ha0 - damper
        b1 = -car.m_t * car.g - car.m_t * ha1 + damper
        u1, forces = self.wheel.solve(road, S, b1 - ratio * b0, c0, hv1,
                                       un1, un1 + dt * vn1 + 0.5 * dt * dt * an1, t_new)
        u0 = (b0 - A01 * u1) / A00
        self.t = t_new
        self._clock = (t0, clock_dt, k + 1)
        # One array for the three: they are replaced each step, never changed in place.
        state = np.array((u0, u1,
                          c0 * (u0 - un0) + c1 * vn0 + c2 * an0,
                          c0 * (u1 - un1) + c1 * vn1 + c2 * an1,
                          a0 * (u0 - un0) - a1 * vn0 - a2 * an0,
                          a0 * (u1 - un1) - a1 * vn1 - a2 * an1))
        state.setflags(write=False)
        self.u, self.v, self.a = state[:2], state[2:4], state[4:]
        self.bridge = bridge
        self.outputs = self._outputs(forces, on)
        return self.outputs
