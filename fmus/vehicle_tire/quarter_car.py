"""Quarter car, 2 DOF: sprung mass ``u_v`` over the wheel ``u_t`` (MODEL.md section 3).

``M u'' + C u' + K u = F_g + [0, Fz]``, with ``u = [u_v, u_t]`` up positive from
the unloaded reference.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import ModelError


@dataclass(frozen=True, slots=True)
class QuarterCar:
    m_v: float = 4.8e4
    m_t: float = 1.2e4
    k_s: float = 9.14e7
    c_s: float = 5.24e5
    g: float = 9.81

    def __post_init__(self):
        for name in ("m_v", "m_t", "k_s"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ModelError(f"{name} must be > 0, got {value!r}")
        for name in ("c_s", "g"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ModelError(f"{name} must be >= 0, got {value!r}")

    @property
    def mass(self) -> np.ndarray:
        return np.diag([self.m_v, self.m_t])

    @property
    def damping(self) -> np.ndarray:
        return self.c_s * np.array([[1.0, -1.0], [-1.0, 1.0]])

    @property
    def stiffness(self) -> np.ndarray:
        return self.k_s * np.array([[1.0, -1.0], [-1.0, 1.0]])

    @property
    def gravity(self) -> np.ndarray:
        return -self.g * np.array([self.m_v, self.m_t])

    @property
    def weight(self) -> float:
        return (self.m_v + self.m_t) * self.g

    @property
    def body_frequency(self) -> float:
        """Angular frequency of the body on its suspension over a fixed wheel,
        ``omega_v = sqrt(k_s / m_v)`` (rad/s; MODEL.md section 3 with ``u_t = 0``)."""
        return float(np.sqrt(self.k_s / self.m_v))

    @property
    def body_damping_ratio(self) -> float:
        """Damping ratio of the body mode over a fixed wheel,
        ``zeta_v = c_s / (2 sqrt(k_s m_v))`` (MODEL.md section 3 with ``u_t = 0``)."""
        return float(self.c_s / (2.0 * np.sqrt(self.k_s * self.m_v)))

    @property
    def body_time_constant(self) -> float:
        """Decay time constant of the body mode's amplitude over a fixed wheel,
        ``tau_v = 1 / (zeta_v omega_v)`` (s): the free vibration decays as
        ``exp(-t / tau_v)``."""
        return 1.0 / (self.body_damping_ratio * self.body_frequency)

    def static_body(self, u_t: float) -> float:
        """Sprung-mass position in equilibrium over a wheel at ``u_t``."""
        return u_t - self.m_v * self.g / self.k_s

    def natural_frequencies(self, k_t: float) -> np.ndarray:
        """Undamped natural frequencies (Hz) on a linear tire of stiffness ``k_t``."""
        K = self.stiffness + np.diag([0.0, k_t])
        w2 = np.linalg.eigvals(np.linalg.solve(self.mass, K))
        return np.sort(np.sqrt(np.abs(w2.real))) / (2.0 * np.pi)
