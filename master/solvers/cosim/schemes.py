"""How one evaluation ``x -> H(x)`` of the coupling data advances the FMUs
(MODEL.md sections 8 and 12): Gauss-Seidel in either order, or Jacobi.

The instances form two groups: the bridge, and the vehicles (which do not depend
on each other within a step). ``x`` is what the scheme iterates on: the bridge's
outputs to the vehicles (vehicles first), the vehicles' outputs to the bridge
(bridge first), or both, the bridge's first (Jacobi), stacked over the vehicles in
system order. The master's loop does not branch on which scheme runs.
"""

from __future__ import annotations

import numpy as np

from cbv_cosim.solvers.cosim.coupled import Coupled
from cbv_cosim.system import is_bridge_model


def _groups(c: Coupled) -> tuple[tuple[str, ...], tuple[str, ...]]:
    """The bridge instances and the vehicle instances of the system, in system order."""
    bridges = tuple(i.name for i in c.system if is_bridge_model(i.model))
    vehicles = tuple(i.name for i in c.system if not is_bridge_model(i.model))
    return bridges, vehicles


class Scheme:
    """One evaluation of the coupling map; ``initial`` gives its data at the start."""

    def initial(self, c: Coupled) -> np.ndarray:
        raise NotImplementedError

    def evaluate(self, c: Coupled, t: float, dt: float, x: np.ndarray) -> np.ndarray:
        raise NotImplementedError


class GaussSeidel(Scheme):
    """The first group steps on ``x`` (the other group's outputs), then the other group
    on the first's fresh outputs; ``x`` is the second group's new outputs."""

    bridge_first = True

    def initial(self, c):
        bridges, vehicles = _groups(c)
        self.first, self.second = (bridges, vehicles) if self.bridge_first \
            else (vehicles, bridges)
        self.iterated = c.indices(self.second)
        self.y = c.all_outputs()
        return self.y[self.iterated].copy()

    def evaluate(self, c, t, dt, x):
        y = self.y
        y[self.iterated] = x
        for group in (self.first, self.second):
            for name in group:
                y[c.slots[name]] = c.step_from(name, t, dt, y)
        return y[self.iterated].copy()


class VehicleFirst(GaussSeidel):
    """Gauss-Seidel: the vehicles step on the bridge kinematics ``x``, then the bridge."""

    bridge_first = False


class BridgeFirst(GaussSeidel):
    """Gauss-Seidel: the bridge steps on the contact loads ``x``, then the vehicles."""

    bridge_first = True


class Jacobi(Scheme):
    """Every instance steps at once on ``x = [bridge kinematics, contact loads]``."""

    def initial(self, c):
        bridges, vehicles = _groups(c)
        self.order = (*bridges, *vehicles)
        self.iterated = c.indices(self.order)
        self.y = np.empty(c.size_all)
        return c.all_outputs()[self.iterated]

    def evaluate(self, c, t, dt, x):
        y_in = np.empty_like(self.y)
        y_in[self.iterated] = x
        y = self.y
        for name in self.order:
            y[c.slots[name]] = c.step_from(name, t, dt, y_in)
        return y[self.iterated].copy()


SCHEMES = {("jacobi", "vehicle-first"): Jacobi, ("jacobi", "bridge-first"): Jacobi,
           ("gauss-seidel", "vehicle-first"): VehicleFirst,
           ("gauss-seidel", "bridge-first"): BridgeFirst}


def make_scheme(scheme: str, order: str) -> Scheme:
    """The scheme of ``coupling.scheme`` and ``coupling.order`` (Jacobi has no order)."""
    return SCHEMES[(scheme, order)]()


__all__ = ["BridgeFirst", "GaussSeidel", "Jacobi", "SCHEMES", "Scheme", "VehicleFirst",
           "make_scheme"]
