"""Half car, 4 DOF: a rigid body in bounce and pitch on two axles (MODEL.md section 14).

``M u'' + C u' + K u = F_g + [0, 0, Fz_1, Fz_2]`` with ``u = [u_b, theta, u_t1, u_t2]``
up positive from the unloaded reference; ``theta`` positive when the front rises.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import ModelError


@dataclass(frozen=True, slots=True)
class HalfCar:
    """Body ``m_b``, ``I_b``; front axle ``a_1`` ahead of the CG, rear ``a_2`` behind;
    per axle ``i``: suspension ``k_si``, ``c_si`` and wheel mass ``m_ti``. Defaults: the
    paper's quarter car split over two axles 4 m apart (each axle half of it), with
    ``I_b = 0.8 m_b a_1 a_2`` (a dynamic index of 0.8)."""

    m_b: float = 4.8e4
    I_b: float = 1.536e5
    a_1: float = 2.0
    a_2: float = 2.0
    k_s1: float = 4.57e7
    c_s1: float = 2.62e5
    m_t1: float = 6.0e3
    k_s2: float = 4.57e7
    c_s2: float = 2.62e5
    m_t2: float = 6.0e3
    g: float = 9.81

    def __post_init__(self):
        for name in ("m_b", "I_b", "a_1", "a_2", "k_s1", "m_t1", "k_s2", "m_t2"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value > 0):
                raise ModelError(f"{name} must be > 0, got {value!r}")
        for name in ("c_s1", "c_s2", "g"):
            value = getattr(self, name)
            if not (np.isfinite(value) and value >= 0):
                raise ModelError(f"{name} must be >= 0, got {value!r}")

    @property
    def wheelbase(self) -> float:
        return self.a_1 + self.a_2

    @property
    def shares(self) -> tuple[float, float]:
        """The body mass each axle carries at rest: ``m_b a_2/l`` (front), ``m_b a_1/l``."""
        return self.m_b * self.a_2 / self.wheelbase, self.m_b * self.a_1 / self.wheelbase

    @property
    def axle_loads(self) -> tuple[float, float]:
        """Static axle loads ``W_i = (share_i + m_ti) g`` (N)."""
        front, rear = self.shares
        return (front + self.m_t1) * self.g, (rear + self.m_t2) * self.g

    def _directions(self) -> tuple[np.ndarray, np.ndarray]:
        return (np.array([1.0, self.a_1, -1.0, 0.0]), np.array([1.0, -self.a_2, 0.0, -1.0]))

    @property
    def mass(self) -> np.ndarray:
        return np.diag([self.m_b, self.I_b, self.m_t1, self.m_t2])

    @property
    def damping(self) -> np.ndarray:
        e1, e2 = self._directions()
        return self.c_s1 * np.outer(e1, e1) + self.c_s2 * np.outer(e2, e2)

    @property
    def stiffness(self) -> np.ndarray:
        e1, e2 = self._directions()
        return self.k_s1 * np.outer(e1, e1) + self.k_s2 * np.outer(e2, e2)

    @property
    def gravity(self) -> np.ndarray:
        return -self.g * np.array([self.m_b, 0.0, self.m_t1, self.m_t2])

    def static_body(self, u_t1: float, u_t2: float) -> tuple[float, float]:
        """``(u_b, theta)`` in equilibrium over the wheels at ``u_t1``, ``u_t2``: each
        suspension carries its axle's share of the body."""
        front, rear = self.shares
        z1 = u_t1 - front * self.g / self.k_s1
        z2 = u_t2 - rear * self.g / self.k_s2
        l = self.wheelbase
        return (self.a_2 * z1 + self.a_1 * z2) / l, (z1 - z2) / l

    def natural_frequencies(self, k_t1: float, k_t2: float) -> np.ndarray:
        """Undamped natural frequencies (Hz) on linear tires ``k_t1``, ``k_t2``, ascending."""
        K = self.stiffness + np.diag([0.0, 0.0, k_t1, k_t2])
        m = np.sqrt(np.diag(self.mass))
        w2 = np.linalg.eigvalsh(K / np.outer(m, m))
        return np.sqrt(np.abs(w2)) / (2.0 * np.pi)
