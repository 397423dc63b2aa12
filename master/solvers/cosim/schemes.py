"""How one evaluation ``x -> H(x)`` of the coupling data advances the FMUs
(MODEL.md section 8): Gauss-Seidel in either order, or Jacobi.

``x`` is what the scheme iterates on: the bridge's outputs to the vehicle
(vehicle first), the vehicle's outputs to the bridge (bridge first), or both,
bridge's first (Jacobi). The master's loop does not branch on which scheme runs.
"""

from __future__ import annotations

import numpy as np

from cbv_cosim.solvers.cosim.coupled import Coupled


class Scheme:
    """One evaluation of the coupling map; ``initial`` gives its data at the start."""

    def initial(self, c: Coupled) -> np.ndarray:
        raise NotImplementedError

    def evaluate(self, c: Coupled, t: float, dt: float, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class VehicleFirst(Scheme):
    """Gauss-Seidel: the vehicle steps on the bridge kinematics ``x``, then the bridge."""

    def initial(self, c):
        return c.outputs("bridge")

    def evaluate(self, c, t, dt, x):
        return c.step("bridge", t, dt, c.step("vehicle", t, dt, x))


class BridgeFirst(Scheme):
    """Gauss-Seidel: the bridge steps on the contact load ``x``, then the vehicle."""

    def initial(self, c):
        return c.outputs("vehicle")

    def evaluate(self, c, t, dt, x):
        return c.step("vehicle", t, dt, c.step("bridge", t, dt, x))


class Jacobi(Scheme):
    """Both step at once on ``x = [bridge kinematics, contact load]``."""

    def initial(self, c):
        return np.concatenate([c.outputs("bridge"), c.outputs("vehicle")])

    def evaluate(self, c, t, dt, x):
        n = c.size("bridge")
        z = c.step("vehicle", t, dt, x[:n])
        y = c.step("bridge", t, dt, x[n:])
        return np.concatenate([y, z])


SCHEMES = {("jacobi", "vehicle-first"): Jacobi, ("jacobi", "bridge-first"): Jacobi,
           ("gauss-seidel", "vehicle-first"): VehicleFirst,
           ("gauss-seidel", "bridge-first"): BridgeFirst}


def make_scheme(scheme: str, order: str) -> Scheme:
    """The scheme of ``coupling.scheme`` and ``coupling.order`` (Jacobi has no order)."""
    return SCHEMES[(scheme, order)]()


__all__ = ["BridgeFirst", "Jacobi", "SCHEMES", "Scheme", "VehicleFirst", "make_scheme"]
