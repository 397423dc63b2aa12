"""Results of one run, whichever solver produced them (CONTRACT.md, "Results")."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from cbv_cosim.scenario import Scenario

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
    def vehicle_prefixes(self) -> tuple[str | None, ...]:
        """The column prefix of each vehicle, in the fleet's order: ``(None,)`` for one
        vehicle (unprefixed columns), else ``("v1", ..., "vN")``."""
        n = len(self.scenario.fleet)
        return (None,) if n == 1 else tuple(f"v{j}" for j in range(1, n + 1))

    @property
    def n_vehicles(self) -> int:
        return len(self.scenario.fleet)

    def column(self, prefix: str | None, name: str) -> np.ndarray:
        """Column ``name`` of the vehicle with ``prefix`` (:attr:`vehicle_prefixes`)."""
        return self.columns[vehicle_column(prefix, name)]

    def vehicle_positions(self) -> np.ndarray:
        """``x_j(t) = x_start_j + V_j t`` at the ``t`` column, shape (vehicles, samples)."""
        t = np.asarray(self.columns["t"], dtype=float)
        return np.array([spec.vehicle.x_start + spec.vehicle.velocity * t
                         for spec in self.scenario.fleet])

    def span_times(self) -> tuple[tuple[float, float] | None, ...]:
        """Per vehicle, the interval ``(t_on, t_off)`` its contact centre is on the span,
        clipped to the run ``[0, stop_time]``; None for a vehicle never on it."""
        L, t_end = self.scenario.bridge.length, self.scenario.stop_time
        out: list[tuple[float, float] | None] = []
        for spec in self.scenario.fleet:
            x0, V = spec.vehicle.x_start, spec.vehicle.velocity
            t0, t1 = sorted(((0.0 - x0) / V, (L - x0) / V))
            t0, t1 = (0.0 if t0 <= 0.0 else t0), min(t1, t_end)  # never -0.0
            out.append((t0, t1) if t0 <= t1 else None)
        return tuple(out)

    # --- the DAF ----------------------------------------------------------------------

    @property
    def static_midspan_deflection(self) -> float:
        """``(m_v + m_t) g L^3 / (48 EI)`` (MODEL.md section 9), positive: of the first
        vehicle (the only one of a single-vehicle run)."""
        v, b = self.scenario.fleet[0].vehicle, self.scenario.bridge
        return (v.m_v + v.m_t) * v.g * b.length**3 / (48.0 * b.E * b.I)

    def quasi_static_deflection(self) -> np.ndarray:
        """``sum_j W_j G(s, x_j(t))`` at the ``t`` column (MODEL.md section 12): the
        deflection at the sensor ``s`` under the vehicles' weights moving
        quasi-statically, positive downwards; a vehicle counts while
        ``0 <= x_j <= L``."""
        b = self.scenario.bridge
        x = self.vehicle_positions()
        weights = np.array([(s.vehicle.m_v + s.vehicle.m_t) * s.vehicle.g
                            for s in self.scenario.fleet])
        on = (x >= 0.0) & (x <= b.length)
        g = influence_deflection(b.sensor, np.clip(x, 0.0, b.length), b.length, b.E * b.I)
        return (weights[:, None] * np.where(on, g, 0.0)).sum(axis=0)

    @property
    def static_reference(self) -> float:
        """The DAF's denominator, positive: :attr:`static_midspan_deflection` for one
        vehicle (MODEL.md section 9), else the largest quasi-static deflection at the
        sensor over the run, ``max_t`` of :meth:`quasi_static_deflection` (section 12)."""
        if self.n_vehicles == 1:
            return self.static_midspan_deflection
        q = self.quasi_static_deflection()
        return float(q.max()) if q.size else 0.0

    @property
    def daf(self) -> float:
        """Dynamic amplification factor: max |w_mid| over :attr:`static_reference`
        (nan for several vehicles none of which is ever on the span)."""
        peak = np.max(np.abs(self.columns["w_mid"]))
        if self.n_vehicles == 1:
            return float(peak / self.static_midspan_deflection)
        reference = self.static_reference
        return float(peak / reference) if reference > 0.0 else math.nan

    # --- road and extrema -------------------------------------------------------------

    def road_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """The road profile ``(x, z)`` of the run (of vehicle 1's lane); for a solver that
        ran without one, a flat road over every vehicle's path (footprint included,
        ``FLAT_ROAD_MARGIN`` beyond)."""
        if self.road_x is not None and self.road_z is not None:
            return np.asarray(self.road_x), np.asarray(self.road_z)
        s = self.scenario
        lo, hi, half = math.inf, -math.inf, 0.0
        for spec in s.fleet:
            x0 = spec.vehicle.x_start
            x_end = x0 + spec.vehicle.velocity * s.stop_time
            lo, hi = min(lo, x0, x_end), max(hi, x0, x_end)
            half = max(half, 0.5 * spec.tire.footprint_length + FLAT_ROAD_MARGIN)
        return np.array([lo - half, hi + half]), np.zeros(2)

    def extrema(self) -> dict[str, dict[str, float]]:
        return {
            name: {"min": float(np.min(col)), "max": float(np.max(col))}
            for name, col in self.columns.items()
            if name != "t"
        }
