"""Results of one run, whichever solver produced them (CONTRACT.md, "Results")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from cbv_cosim.scenario import Scenario

FLAT_ROAD_MARGIN = 1.0  # m

# The timeseries columns of CONTRACT.md, in order; solvers may add more after them.
TIMESERIES_COLUMNS = (
    "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t",
    "w_mid", "v_mid", "a_mid", "Fz", "Fx", "My", "contact_stiffness", "n_active",
)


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

    @property
    def static_midspan_deflection(self) -> float:
        """``(m_v + m_t) g L^3 / (48 EI)`` (MODEL.md section 9), positive."""
        v, b = self.scenario.vehicle, self.scenario.bridge
        return (v.m_v + v.m_t) * v.g * b.length**3 / (48.0 * b.E * b.I)

    @property
    def daf(self) -> float:
        """Dynamic amplification factor: max |w(L/2)| over the static midspan deflection."""
        return float(np.max(np.abs(self.columns["w_mid"])) / self.static_midspan_deflection)

    def road_profile(self) -> tuple[np.ndarray, np.ndarray]:
        """The road profile ``(x, z)`` of the run; for a solver that ran without one, a
        flat road over the vehicle's path (footprint included, ``FLAT_ROAD_MARGIN``
        beyond)."""
        if self.road_x is not None and self.road_z is not None:
            return np.asarray(self.road_x), np.asarray(self.road_z)
        s = self.scenario
        x_end = s.vehicle.x_start + s.vehicle.speed * s.stop_time
        half = 0.5 * s.tire.footprint_length + FLAT_ROAD_MARGIN
        x = np.array([min(s.vehicle.x_start, x_end) - half, max(s.vehicle.x_start, x_end) + half])
        return x, np.zeros(2)

    def extrema(self) -> dict[str, dict[str, float]]:
        return {
            name: {"min": float(np.min(col)), "max": float(np.max(col))}
            for name, col in self.columns.items()
            if name != "t"
        }
