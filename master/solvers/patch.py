"""The linear patch as data, for the monolithic Newton (MODEL.md section 8 and
"Choices beyond the model": the structure of the monolithic step).

On the linear patch the road under spring ``i`` of a contact is
``h_i = r_i + on_i (w + w' xi_i)``, ``w = phi q`` and ``w' = phi' q`` at the contact
centre: the bridge enters every spring through two numbers, and each contact's
``n x m`` patch matrix ``P = on (phi + xi phi')`` is the rank-2 operator
``[on, on xi] [phi; phi']``. Newton's bridge terms are therefore the shapes
``B = [phi; phi'; phi'']`` at the centre against a few weighted sums of the spring
forces and sensitivities, ``sum_i on_i xi_i^k (.)_i`` for ``k = 0, 1, 2``, which one
product with the rows ``[1, on, on xi, on xi^2]`` gives.

Everything about a contact point that does not depend on the iteration (its
centre, the roughness and its rate under each spring, which springs are on the
span, the shapes) is known for the whole run in advance: :class:`PointTrack`
computes it for a block of steps at once, with whole-array operations, and hands
out one step's slice.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from cbv_cosim.bridge.beam import ModalBeam
from cbv_cosim.solvers.bodies import Point
from cbv_cosim.vehicle_tire.contact import PatchRoad

BLOCK_STEPS = 256  # steps of per-step data computed at once (about 2.5 MB at 250 springs)


@dataclass(slots=True)
class PointStep:
    """One contact point's data at one step: its centre ``x_c``, the shapes ``B``
    (3, m) there, the road with the roughness's part of the spring law, and where the
    footprint is: ``on`` 1.0 (wholly on the span), 0.0 (wholly off) or each spring's
    0/1 (straddling a support), with the weight rows ``X = [1, on, on xi, on xi^2]``."""

    x_c: float
    B: np.ndarray
    road: PatchRoad
    on: float | np.ndarray
    on_xi: np.ndarray | None
    X: np.ndarray

    @property
    def coupled(self) -> bool:
        """Whether any spring stands on the span."""
        return isinstance(self.on, np.ndarray) or self.on == 1.0


class PointTrack:
    """A contact point's :class:`PointStep` for every step, computed a block at a time."""

    def __init__(self, point: Point, beam: ModalBeam, dt: float):
        self.point, self.beam, self.dt = point, beam, dt
        contact = point.contact
        self.contact = contact
        xi = contact.xi
        n = contact.n
        self.single = n == 1
        one = np.ones(n)
        self._X_on = np.vstack((one, one, xi, xi * xi))
        self._X_off = np.vstack((one, np.zeros((3, n))))
        self.out = np.empty((3, n))  # Fz_i, kz, cz of the current iterate
        self._pushing = 0
        self._first = self._stop = 0

    def sums(self, d: PointStep, u_t: float, v_t: float, a: float, a_rate: float, b: float,
             b_rate: float) -> tuple[float, ...]:
        """The spring sums Newton needs at wheel ``(u_t, v_t)`` on the patch ``(a, b)`` with
        rates ``(a_rate, b_rate)``: ``Fz, kz, cz`` summed over all springs, then
        ``F_k, K_k, C_k = sum on xi^k (Fz_i, kz_i, cz_i)`` for ``k = 0, 1`` and
        ``K_2, C_2``. The springs' forces stay in :attr:`out` (for :meth:`springs`)."""
        contact = self.contact
        if self.single:
            Fz, kz, cz = contact.patch_force(d.road, d.on, u_t, v_t, a, a_rate)
            on = d.on
            self._pushing = 1 if Fz > 0.0 else 0
            return Fz, kz, cz, on * Fz, on * kz, on * cz, 0.0, 0.0, 0.0, 0.0, 0.0
        out = self.out
        if contact.patch_forces(d.road, d.on, d.on_xi, u_t, v_t, a, a_rate, b, b_rate, out):
            (Fz, n0), (F0, n1), (F1, n2), (_, n3) = d.X.dot(out[:2].T).tolist()
            kn, cn = contact.kn, contact.cn
            self._pushing = round(n0)
            return (Fz, kn * n0, cn * n0, F0, kn * n1, cn * n1, F1, kn * n2, cn * n2,
                    kn * n3, cn * n3)
        (Fz, kz, cz), (F0, K0, C0), (F1, K1, C1), (_, K2, C2) = d.X.dot(out.T).tolist()
        self._pushing = -1  # count when asked
        return Fz, kz, cz, F0, K0, C0, F1, K1, C1, K2, C2

    def springs(self, Fz: float) -> tuple[np.ndarray, float, int]:
        """The spring forces ``f``, ``Fx`` and the springs in contact of the last
        :meth:`sums` (``Fz``: its total)."""
        if self.single:
            return np.array((Fz,)), 0.0, self._pushing
        Fz_i = self.out[0]
        f, Fx = self.contact.along_springs(Fz_i)
        pushing = self._pushing
        return f, Fx, pushing if pushing >= 0 else int(np.count_nonzero(Fz_i > 0.0))

    def _fill(self, i: int) -> None:
        """Compute the block of steps ``i .. i + BLOCK_STEPS - 1``, as the footprint and
        the beam compute one step (the same arithmetic, element by element)."""
        p, footprint = self.point, self.point.footprint
        xi = self.contact.xi
        t = np.arange(i, i + BLOCK_STEPS) * self.dt
        x_c = p.body.x_start + p.velocity * t + p.offset
        r, r_rate = footprint.roughness_along(x_c, p.velocity)
        xs = x_c[:, None] + xi
        on = (xs >= 0.0) & (xs <= footprint.bridge_length)
        self._full = on.all(axis=1).tolist()
        self._any = on.any(axis=1).tolist()
        self._on = on.astype(float)
        self._road = self.contact.patch_road(r, r_rate)
        phi, dphi, ddphi = self.beam.shapes(x_c)
        self._B = np.stack((phi, dphi, ddphi), axis=1)
        self._x_c = x_c.tolist()
        self._first, self._stop = i, i + BLOCK_STEPS

    def at(self, i: int) -> PointStep:
        """The data of step ``i`` (time ``i dt``)."""
        if not self._first <= i < self._stop:
            self._fill(i)
        j = i - self._first
        road = self._road
        g = None if road.g is None else road.g[j]
        step_road = PatchRoad(road.touch[j], road.rate[j], g)
        if self._full[j]:
            on, on_xi, X = 1.0, None, self._X_on
        elif not self._any[j]:
            on, on_xi, X = 0.0, None, self._X_off
        else:
            on = self._on[j]
            on_xi = on * self.contact.xi
            X = np.vstack((self._X_on[0], on, on_xi, on_xi * self.contact.xi))
        return PointStep(self._x_c[j], self._B[j], step_road, on, on_xi, X)


__all__ = ["BLOCK_STEPS", "PointStep", "PointTrack"]
