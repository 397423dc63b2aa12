"""Results of one run, whichever solver produced them (CONTRACT.md, "Results")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cbv_cosim.results import spans
from cbv_cosim.scenario import Scenario, VehicleSpec

FLAT_ROAD_MARGIN = 1.0  # m

# The timeseries columns of CONTRACT.md, in order; solvers may add more after them.
TIMESERIES_COLUMNS = (
    "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t",
    "w_mid", "v_mid", "a_mid", "Fz", "Fx", "My", "contact_stiffness", "n_active",
)
# With several vehicles (MODEL.md section 12) the bridge's columns come once, after
# "t", and each vehicle's columns follow with its prefix: v1.u_v, v2.Fz, ...
BRIDGE_COLUMNS = ("w_mid", "v_mid", "a_mid")
VEHICLE_COLUMNS = (
    "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t", "Fz", "Fx", "My", "contact_stiffness",
    "n_active", "Fz_bridge", "w_contact",
)


# A half car's columns (MODEL.md section 14): per axle k = 1 (front), 2 (rear) its
# contact's columns with the axle's number, then the body's bounce and pitch.
HALF_CAR_AXLE_COLUMNS = ("x", "u_t", "v_t", "a_t", "Fz", "Fx", "My", "contact_stiffness",
                         "n_active", "Fz_bridge", "w_contact")
HALF_CAR_COLUMNS = (
    "u_b", "v_b", "a_b", "theta", "theta_rate", "theta_acc",
    *(f"{c}{k}" for k in (1, 2) for c in HALF_CAR_AXLE_COLUMNS),
)


def vehicle_column(prefix: str | None, name: str) -> str:
    """The column of vehicle ``prefix`` (``v2``; None: the only vehicle) for ``name``."""
    return name if prefix is None else f"{prefix}.{name}"


def vehicle_columns(spec: VehicleSpec) -> tuple[str, ...]:
    """The unprefixed columns of one vehicle of a run with prefixed columns:
    :data:`VEHICLE_COLUMNS` for a quarter car, :data:`HALF_CAR_COLUMNS` for a half car."""
    return VEHICLE_COLUMNS if spec.half_car is None else HALF_CAR_COLUMNS


def static_axle_loads(spec: VehicleSpec) -> tuple[float, ...]:
    """The static load of each contact point, front first (N): ``((m_v + m_t) g,)`` for a
    quarter car; ``((m_b a_2/l + m_t1) g, (m_b a_1/l + m_t2) g)`` with ``l = a_1 + a_2``
    for a half car (MODEL.md section 14)."""
    g, h = spec.vehicle.g, spec.half_car
    if h is None:
        return ((spec.vehicle.m_v + spec.vehicle.m_t) * g,)
    l = h.wheelbase  # noqa: E741
    return ((h.m_b * h.a_2 / l + h.m_t1) * g, (h.m_b * h.a_1 / l + h.m_t2) * g)


def vehicle_weight(spec: VehicleSpec) -> float:
    """The weight of one vehicle (N), the sum of its static axle loads."""
    return float(sum(static_axle_loads(spec)))


AXLE_NAMES = ("front", "rear")


@dataclass(frozen=True)
class ContactPoint:
    """One tire contact of the run: vehicle ``j`` (from 1) with column ``prefix``, its
    ``axle`` (None for a quarter car, 1 front or 2 rear of a half car), its static
    load and its position behind the vehicle's front contact (``offset``, signed along
    x: ``-d (a_1 + a_2)`` for a half car's rear axle, else 0)."""

    j: int
    prefix: str | None
    axle: int | None
    spec: VehicleSpec
    static_load: float
    offset: float

    @property
    def suffix(self) -> str:
        """What the contact's column names end with: ``""`` or the axle's number."""
        return "" if self.axle is None else str(self.axle)

    def column(self, name: str) -> str:
        """This contact's column ``name`` (``Fz``: ``v2.Fz``, ``v1.Fz2``, or ``Fz``)."""
        return vehicle_column(self.prefix, f"{name}{self.suffix}")

    @property
    def tire(self):
        return self.spec.tires[0 if self.axle is None else self.axle - 1]

    @property
    def x_start(self) -> float:
        return self.spec.vehicle.x_start + self.offset

    @property
    def name(self) -> str:
        """``v2``, ``v1 front``, ``v1 rear`` (``v1`` for the only quarter car too)."""
        base = self.prefix or f"v{self.j}"
        return base if self.axle is None else f"{base} {AXLE_NAMES[self.axle - 1]}"


def influence_deflection(s: float, x, length: float, EI: float) -> np.ndarray:
    """``G(s, x)``: static deflection (positive downwards) at ``s`` of the simply supported
    beam under a unit load at ``x`` (MODEL.md section 12); ``x`` may be an array."""
    L = length
    x = np.asarray(x, dtype=float)
    left = x * (L - s) * (2.0 * L * s - s * s - x * x)  # load left of s
    right = s * (L - x) * (2.0 * L * x - x * x - s * s)  # the mirror image: load right of s
    return np.where(x <= s, left, right) / (6.0 * EI * L)


@dataclass
class Results:
    scenario: Scenario
    columns: dict[str, np.ndarray]
    spring_offsets: np.ndarray = field(default_factory=lambda: np.zeros(0))
    spring_forces: np.ndarray | None = None  # (steps + 1, n): force along each spring
    road_x: np.ndarray | None = None
    road_z: np.ndarray | None = None
    coupling: dict = field(default_factory=dict)
    wall_time_s: float = 0.0

    def __getitem__(self, name: str) -> np.ndarray:
        return self.columns[name]

    # --- vehicles ---------------------------------------------------------------------

    @property
    def one_quarter_car(self) -> bool:
        """A run of one quarter car: unprefixed columns and the single-vehicle files.
        Any other run (several vehicles, or one half car) has prefixed columns."""
        fleet = self.scenario.fleet
        return len(fleet) == 1 and fleet[0].half_car is None

    @property
    def vehicle_prefixes(self) -> tuple[str | None, ...]:
        """The column prefix of each vehicle, in the fleet's order: ``(None,)`` for one
        quarter car (unprefixed columns), else ``("v1", ..., "vN")`` (a lone half car
        too: ``("v1",)``)."""
        if self.one_quarter_car:
            return (None,)
        return tuple(f"v{j}" for j in range(1, self.n_vehicles + 1))

    @property
    def n_vehicles(self) -> int:
        return len(self.scenario.fleet)

    @property
    def half_car_prefixes(self) -> tuple[str, ...]:
        """The prefixes of the half cars of the run, in order."""
        return tuple(p for p, spec in zip(self.vehicle_prefixes, self.scenario.fleet,
                                          strict=True) if spec.half_car is not None)

    @property
    def contacts(self) -> tuple[ContactPoint, ...]:
        """Every tire contact of the run, vehicle by vehicle, front first (the bridge's
        contact points in order)."""
        out = []
        for j, (prefix, spec) in enumerate(zip(self.vehicle_prefixes, self.scenario.fleet,
                                               strict=True), start=1):
            loads = static_axle_loads(spec)
            if spec.half_car is None:
                out.append(ContactPoint(j, prefix, None, spec, loads[0], 0.0))
                continue
            back = -spec.vehicle.sign * spec.wheelbase
            out.extend((ContactPoint(j, prefix, 1, spec, loads[0], 0.0),
                        ContactPoint(j, prefix, 2, spec, loads[1], back)))
        return tuple(out)

    def column(self, prefix: str | None, name: str) -> np.ndarray:
        """Column ``name`` of the vehicle with ``prefix`` (:attr:`vehicle_prefixes`)."""
        return self.columns[vehicle_column(prefix, name)]

    def vehicle_positions(self) -> np.ndarray:
        """``x_j(t) = x_start_j + V_j t`` at the ``t`` column, shape (vehicles, samples):
        of each vehicle's (front) contact."""
        t = np.asarray(self.columns["t"], dtype=float)
        return np.array([spec.vehicle.x_start + spec.vehicle.velocity * t
                         for spec in self.scenario.fleet])

    def contact_positions(self) -> np.ndarray:
        """The position of every contact of :attr:`contacts` at the ``t`` column, shape
        (contacts, samples): a half car's rear ``x_1 - d (a_1 + a_2)``."""
        t = np.asarray(self.columns["t"], dtype=float)
        return np.array([c.x_start + c.spec.vehicle.velocity * t for c in self.contacts])

    def _interval_on_span(self, x0: float, V: float) -> tuple[float, float] | None:
        L, t_end = self.scenario.bridge.length, self.scenario.stop_time
        t0, t1 = sorted(((0.0 - x0) / V, (L - x0) / V))
        t0, t1 = (0.0 if t0 <= 0.0 else t0), min(t1, t_end)  # never -0.0
        return (t0, t1) if t0 <= t1 else None

    def contact_span_times(self) -> tuple[tuple[float, float] | None, ...]:
        """Per contact of :attr:`contacts`, the interval ``(t_on, t_off)`` it is on the
        span, clipped to the run; None for a contact never on it."""
        return tuple(self._interval_on_span(c.x_start, c.spec.vehicle.velocity)
                     for c in self.contacts)

    def span_times(self) -> tuple[tuple[float, float] | None, ...]:
        """Per vehicle, the interval ``(t_on, t_off)`` its contact centre is on the span
        (a half car: from its front axle's arrival to its rear axle's departure),
        clipped to the run ``[0, stop_time]``; None for a vehicle never on it."""
        out: list[tuple[float, float] | None] = []
        spans = self.contact_span_times()
        for j in range(1, self.n_vehicles + 1):
            own = [s for c, s in zip(self.contacts, spans, strict=True)
                   if c.j == j and s is not None]
            out.append((min(s[0] for s in own), max(s[1] for s in own)) if own else None)
        return tuple(out)

    # --- the DAF ----------------------------------------------------------------------

    @property
    def static_midspan_deflection(self) -> float:
        """``(m_v + m_t) g L^3 / (48 EI)`` (MODEL.md section 9), positive: of the first
        vehicle (the only one of a single-vehicle run), its whole weight at midspan
        (a half car's ``(m_b + m_t1 + m_t2) g``)."""
        b = self.scenario.bridge
        return vehicle_weight(self.scenario.fleet[0]) * b.length**3 / (48.0 * b.E * b.I)

    def quasi_static_deflection(self) -> np.ndarray:
        """``sum_k W_k G(s, x_k(t))`` at the ``t`` column (MODEL.md section 12): the
        deflection at the sensor ``s`` under the static loads of every contact moving
        quasi-statically, positive downwards: a quarter car's weight at its contact, a
        half car's axle loads at its two axles (the rear ``a_1 + a_2`` behind the front);
        a load counts while ``0 <= x_k <= L``."""
        b = self.scenario.bridge
        if not b.is_exact_sine:  # the deck's own influence line (MODEL.md section 13)
            return spans.quasi_static(self, spans.influence(spans.deck_beam(self.scenario),
                                                             b.sensor))
        x = self.contact_positions()
        weights = np.array([c.static_load for c in self.contacts])
        on = (x >= 0.0) & (x <= b.length)
        g = influence_deflection(b.sensor, np.clip(x, 0.0, b.length), b.length, b.E * b.I)
        return (weights[:, None] * np.where(on, g, 0.0)).sum(axis=0)

    @property
    def static_reference(self) -> float:
        """The DAF's denominator, positive: :attr:`static_midspan_deflection` for one
        quarter car (MODEL.md section 9), else (several vehicles, or a half car) the
        largest quasi-static deflection at the sensor over the run, ``max_t`` of
        :meth:`quasi_static_deflection` (section 12)."""
        if self.one_quarter_car and self.scenario.bridge.is_exact_sine:
            return self.static_midspan_deflection
        q = self.quasi_static_deflection()
        return float(q.max()) if q.size else 0.0

    @property
    def daf(self) -> float:
        """Dynamic amplification factor: max |w_mid| over :attr:`static_reference`
        (nan when no load is ever on the span)."""
        peak = np.max(np.abs(self.columns["w_mid"]))
        if self.one_quarter_car and self.scenario.bridge.is_exact_sine:
            return float(peak / self.static_midspan_deflection)
        reference = self.static_reference
        return float(peak / reference) if reference > 0.0 else math.nan

    # --- road and extrema -------------------------------------------------------------

    def road_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """The road profile ``(x, z)`` of the run (of vehicle 1's lane); for a solver that
        ran without one, a flat road over every contact's path (a half car's rear axle
        too; footprint included, ``FLAT_ROAD_MARGIN`` beyond)."""
        if self.road_x is not None and self.road_z is not None:
            return np.asarray(self.road_x), np.asarray(self.road_z)
        s = self.scenario
        lo, hi, half = math.inf, -math.inf, 0.0
        for c in self.contacts:
            x0 = c.x_start
            x_end = x0 + c.spec.vehicle.velocity * s.stop_time
            lo, hi = min(lo, x0, x_end), max(hi, x0, x_end)
            half = max(half, 0.5 * c.tire.footprint_length + FLAT_ROAD_MARGIN)
        return np.array([lo - half, hi + half]), np.zeros(2)

    def extrema(self) -> dict[str, dict[str, float]]:
        return {
            name: {"min": float(np.min(col)), "max": float(np.max(col))}
            for name, col in self.columns.items()
            if name != "t"
        }
