"""Newmark-beta time stepping, average-acceleration form (MODEL.md section 6).

One module, bundled into both FMUs and used by the monolithic solver, so that
every subsystem advances with exactly the same discrete equations.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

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
    # The coefficients, computed once: every step of every solver reads them.
    a0: float = field(init=False, repr=False, compare=False)
    a1: float = field(init=False, repr=False, compare=False)
    a2: float = field(init=False, repr=False, compare=False)
    c0: float = field(init=False, repr=False, compare=False)
    c1: float = field(init=False, repr=False, compare=False)
    c2: float = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        beta, gamma, dt = self.beta, self.gamma, self.dt
        for name, value in (
            ("a0", 1.0 / (beta * dt * dt)),
            ("a1", 1.0 / (beta * dt)),
            ("a2", 0.5 / beta - 1.0),
            ("c0", gamma / (beta * dt)),
            ("c1", 1.0 - gamma / beta),
            ("c2", dt * (1.0 - 0.5 * gamma / beta)),
        ):
            object.__setattr__(self, name, value)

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

    # -- the same, as one product on the stacked state [u_n; v_n; a_n] -------------
    # For a solver of many DOF: one product per step instead of a dozen array
    # operations. Each entry sums three terms, whatever the number of DOF, so the
    # rounding of one DOF does not depend on the others.
    def history_coefficients(self) -> np.ndarray:
        """``H`` (2 x 3) with ``H [u_n; v_n; a_n] = [hv; ha]`` (:meth:`history`)."""
        return np.array(((-self.c0, self.c1, self.c2), (-self.a0, -self.a1, -self.a2)))

    def rates_coefficients(self) -> np.ndarray:
        """``R`` (2 x 3) with ``R [u - u_n; v_n; a_n] = [v; a]`` (:meth:`rates`)."""
        return np.array(((self.c0, self.c1, self.c2), (self.a0, -self.a1, -self.a2)))
