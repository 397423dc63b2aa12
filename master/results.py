"""Results of one run, whichever solver produced them (CONTRACT.md, "Results")."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from .scenario import Scenario

# The timeseries columns of CONTRACT.md, in order; solvers may add more after them.
TIMESERIES_COLUMNS = (
    "t", "x", "u_v", "v_v", "a_v", "u_t", "v_t", "a_t",
    "w_mid", "v_mid", "a_mid", "Fz", "Fx", "My", "contact_stiffness", "n_active",
)


@dataclass
class Results:
    scenario: Scenario
    columns: dict[str, np.ndarray]
    spring_offsets: np.ndarray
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

    def extrema(self) -> dict[str, dict[str, float]]:
        return {
            name: {"min": float(np.min(col)), "max": float(np.max(col))}
            for name, col in self.columns.items()
            if name != "t"
        }
