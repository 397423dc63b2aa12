"""Newmark-beta time stepping, average-acceleration form (MODEL.md section 6).

One module, bundled into both FMUs and used by the monolithic solver, so that
every subsystem advances with exactly the same discrete equations.
"""

from __future__ import annotations

from dataclasses import dataclass

# Standard notation: beta = 1/4, gamma = 1/2 (the paper prints the names swapped).
BETA = 0.25
GAMMA = 0.5


@dataclass(frozen=True, slots=True)
class Newmark:
    """Coefficients of one Newmark step of size ``dt``.

    With the step-end displacement ``u`` as the unknown,
    ``a = a0 (u - u_n) - a1 v_n - a2 a_n`` and
    ``v = c0 (u - u_n) + c1 v_n + c2 a_n``.
    """

    dt: float
    beta: float = BETA
    gamma: float = GAMMA

    @property
    def a0(self) -> float:
        return 1.0 / (self.beta * self.dt * self.dt)

    @property
    def a1(self) -> float:
        return 1.0 / (self.beta * self.dt)

    @property
    def a2(self) -> float:
        return 0.5 / self.beta - 1.0

    @property
    def c0(self) -> float:
        return self.gamma / (self.beta * self.dt)

    @property
    def c1(self) -> float:
        return 1.0 - self.gamma / self.beta

    @property
    def c2(self) -> float:
        return self.dt * (1.0 - 0.5 * self.gamma / self.beta)

    def rates(self, u, u_n, v_n, a_n):
        """Step-end velocity and acceleration implied by the displacement ``u``."""
        du = u - u_n
        v = self.c0 * du + self.c1 * v_n + self.c2 * a_n
        a = self.a0 * du - self.a1 * v_n - self.a2 * a_n
        return v, a

    def history(self, u_n, v_n, a_n):
        """The parts of the step-end velocity and acceleration that do not depend on ``u``.

        ``v = c0 u + hv`` and ``a = a0 u + ha``: a linear subsystem then solves
        ``(a0 M + c0 C + K) u = F - M ha - C hv`` in one go.
        """
        hv = -self.c0 * u_n + self.c1 * v_n + self.c2 * a_n
        ha = -self.a0 * u_n - self.a1 * v_n - self.a2 * a_n
        return hv, ha
