"""Tire contact models NSST, NMST and RNMST (MODEL.md section 4).

One interface, three footprint geometries. Every model is a row of ``n``
springs (stiffness ``k_t/n``, damping ``c_t/n``) at offsets ``xi_i`` from the
contact centre; they differ only in the direction of the springs:

- NSST: one vertical spring at the centre;
- NMST: ``n`` parallel vertical springs under a flat base;
- RNMST: ``n`` radial springs of a disk of radius ``lo``, spring ``i`` at the
  angle ``theta_i`` with ``sin(theta_i) = xi_i / lo``.

The radial compression ``delta_i = lo - (lo + u_t - h_i) / cos(theta_i)`` reduces
to the vertical ``h_i - u_t`` when ``cos = 1`` and ``lo = 0``, so one evaluation
serves all three; the models only set up ``xi``, ``cos`` and ``sin``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import ModelError

TIRE_MODELS = ("NSST", "NMST", "RNMST")


class ContactForces:
    """Result of one evaluation of the footprint.

    ``f`` are the spring forces along each spring, ``Fz_i = f cos(theta)`` their
    vertical parts on the wheel (up positive), ``kz = dFz_i/dh_i = -dFz_i/du_t``
    and ``cz = dFz_i/dh_i' = -dFz_i/du_t'`` their sensitivities, ``delta`` the
    compressions. ``n_active`` springs are in contact = carrying load: a compressed
    spring whose damper would pull has let go (f = 0, no stiffness), as the contact
    stiffness and ``Fz`` say.

    A Newton iterate on the linear law needs only the totals: there ``delta``, ``kz``
    and ``cz`` are made on first use from the springs that push. ``Fz_is_sum``: ``Fz``
    is ``Fz_i``'s sum as numpy sums it, which the load on the bridge can reuse.
    """

    __slots__ = ("f", "Fz_i", "Fz", "stiffness", "damping", "n_active", "Fz_is_sum",
                 "_delta", "_kz", "_cz", "_law")

    def __init__(self, f: np.ndarray, Fz_i: np.ndarray, Fz: float, stiffness: float,
                 damping: float, n_active: int, Fz_is_sum: bool,
                 delta: np.ndarray | None = None, kz: np.ndarray | None = None,
                 cz: np.ndarray | None = None, law: tuple | None = None):
        self.f = f
        self.Fz_i = Fz_i
        self.Fz = Fz
        self.stiffness = stiffness
        self.damping = damping
        self.n_active = n_active
        self.Fz_is_sum = Fz_is_sum
        self._delta = delta
        self._kz = kz
        self._cz = cz
        # (model, touch heights, u_t) of the linear law, for the above: under it a spring
        # pushes exactly where its Fz_i > 0.
        self._law = law

    @property
    def delta(self) -> np.ndarray:
        if self._delta is None:
            model, touch, u_t = self._law
            delta = touch - u_t
            if model._radial:
                delta *= model.inv_cos
            self._delta = delta
        return self._delta

    @property
    def kz(self) -> np.ndarray:
        if self._kz is None:
            self._kz = self._law[0].kn * (self.Fz_i > 0.0)
        return self._kz

    @property
    def cz(self) -> np.ndarray:
        if self._cz is None:
            self._cz = self._law[0].cn * (self.Fz_i > 0.0)
        return self._cz


@dataclass(frozen=True, slots=True)
class RoadUnderSprings:
    """Road heights ``h``, rates ``h_rate`` under the springs, with what one time step's
    Newton iteration on the wheel can compute once (:meth:`ContactModel.prepare`).

    For the linear law (``p = 1``) the vertical force of spring ``i`` on the wheel is
    ``Fz_i = g_i - (k_t u_t + c_t v_t)/n`` while ``u_t < touch_i`` (compressed) and
    ``Fz_i > 0`` (pushing): ``touch_i = h_i - lo (1 - cos_i)`` is the wheel height at
    which the spring just touches, ``g_i = (k_t touch_i + c_t h_rate_i)/n``.
    """

    h: np.ndarray
    h_rate: np.ndarray
    touch: np.ndarray | None = None
    g: np.ndarray | None = None
    # (touch, g) of a footprint of one spring as floats: its Newton in scalar arithmetic.
    point: tuple[float, float] | None = None


@dataclass(frozen=True, slots=True)
class PatchRoad:
    """What the roughness fixes of the spring law on a linear patch
    (:meth:`ContactModel.patch_road`): ``touch = r - lo (1 - cos)`` (the wheel height
    at which a spring touches the undeformed bridge), the rate ``r'`` and, for the
    linear law, ``g = (k_t touch + c_t r')/n``."""

    touch: np.ndarray
    rate: np.ndarray
    g: np.ndarray | None = None


def spring_offsets(n: int, footprint_length: float) -> np.ndarray:
    """Cell midpoints ``xi_i = (i - (n+1)/2) Lc/n``, ``i = 1..n`` (``n = 1`` gives 0)."""
    i = np.arange(1, n + 1, dtype=float)
    return (i - 0.5 * (n + 1)) * (footprint_length / n)


class ContactModel:
    """Common evaluation of a footprint of springs with unilateral contact."""

    name = ""

    def __init__(
        self,
        k_t: float,
        c_t: float,
        n_springs: int,
        footprint_length: float,
        exponent: float = 1.0,
        radius: float = 0.0,
    ):
        if not (np.isfinite(k_t) and k_t > 0):
            raise ModelError(f"k_t must be > 0, got {k_t!r}")
        if not (np.isfinite(c_t) and c_t >= 0):
            raise ModelError(f"c_t must be >= 0, got {c_t!r}")
        if exponent not in (1.0, 1.5):
            raise ModelError(f"spring exponent must be 1 or 1.5, got {exponent!r}")
        if int(n_springs) != n_springs or n_springs < 1:
            raise ModelError(f"n_springs must be a positive integer, got {n_springs!r}")
        if not (np.isfinite(footprint_length) and footprint_length >= 0):
            raise ModelError(f"footprint_length must be >= 0, got {footprint_length!r}")
        self.k_t = float(k_t)
        self.c_t = float(c_t)
        self.n = int(n_springs)
        self.footprint_length = float(footprint_length)
        self.exponent = float(exponent)
        self.kn = self.k_t / self.n
        self.cn = self.c_t / self.n
        self.xi = spring_offsets(self.n, self.footprint_length)
        self.lo = 0.0
        self.cos_theta = np.ones(self.n)
        self.sin_theta = np.zeros(self.n)
        self._setup(float(radius))
        self.inv_cos = 1.0 / self.cos_theta
        self._radial = bool(np.any(self.sin_theta != 0.0))
        # Wheel-height offset at which a radial spring starts touching a flat road.
        self._gap = self.lo * (1.0 - self.cos_theta) if self._radial else None

    def _setup(self, radius: float) -> None:
        """Set ``xi``, ``cos_theta``, ``sin_theta`` and ``lo`` of the geometry."""

    def patch_length(self, n_active: float) -> float:
        """Length of the road covered by ``n_active`` adjacent springs in contact,
        ``n_active Lc / n`` (each spring stands for a cell of width ``Lc / n`` around
        its offset ``xi_i = (i - (n+1)/2) Lc/n``, MODEL.md section 4)."""
        return n_active * self.footprint_length / self.n

    def compression(self, u_t: float, h: np.ndarray) -> np.ndarray:
        """Spring compressions ``delta_i`` (positive = compressed)."""
        return self.lo - (self.lo + u_t - h) * self.inv_cos

    def evaluate(self, u_t: float, v_t: float, h: np.ndarray, h_rate: np.ndarray) -> ContactForces:
        """Spring forces and their sensitivities for wheel state and road heights.

        ``h``, ``h_rate``: road height (roughness plus bridge deflection) under each
        spring and its total time rate.
        """
        if self._radial:
            delta = self.lo + (h - (u_t + self.lo)) * self.inv_cos
            delta_rate = (h_rate - v_t) * self.inv_cos
        else:
            delta = h - u_t
            delta_rate = h_rate - v_t
        active = delta > 0.0
        if self.exponent == 1.0:
            f = self.kn * delta
            k_delta = self.kn
        else:
            d = np.where(active, delta, 0.0)
            root = np.sqrt(d)
            f = self.kn * d * root
            k_delta = 1.5 * self.kn * root
        if self.cn:
            f += self.cn * delta_rate
        # Separation, and a damper cannot pull the road: f >= 0 (MODEL.md section 4).
        pushing = active & (f > 0.0)
        f = np.where(pushing, f, 0.0)
        # dFz_i/dh_i = cos * df/ddelta * ddelta/dh = df/ddelta: the cosines cancel.
        kz = k_delta * pushing
        cz = self.cn * pushing
        if self._radial:
            Fz_i = f * self.cos_theta
            Fz = float(f @ self.cos_theta)
        else:
            Fz_i = f
            Fz = float(f.sum())
        n = int(np.count_nonzero(pushing))
        return ContactForces(f, Fz_i, Fz, float(kz.sum()), self.cn * float(n), n,
                             not self._radial, delta, kz, cz)

    # -- one time step: the road is fixed while Newton moves the wheel ------------
    def prepare(self, h: np.ndarray, h_rate: np.ndarray) -> RoadUnderSprings:
        """What the spring law needs of the road, computed once per time step."""
        if self.exponent != 1.0:
            return RoadUnderSprings(h, h_rate)
        touch = h - self._gap if self._radial else h
        g = touch * self.kn
        if self.cn:
            g += h_rate * self.cn
        return RoadUnderSprings(h, h_rate, touch, g)

    def prepare_point(self, h: float, h_rate: float) -> RoadUnderSprings:
        """:meth:`prepare` of a footprint of one spring (``n = 1``: ``xi = 0``, vertical)
        from its road height and rate as floats; on arrays of one element each numpy
        call costs more than the law, so the linear law keeps its floats too."""
        hs, rates = np.array((h,)), np.array((h_rate,))
        if self.exponent != 1.0:
            return RoadUnderSprings(hs, rates)
        g = h * self.kn
        if self.cn:
            g += h_rate * self.cn
        return RoadUnderSprings(hs, rates, hs, np.array((g,)), (h, g))

    def vertical_force(self, road: RoadUnderSprings, u_t: float, v_t: float, patch=None):
        """``(Fz, -dFz/du_t, -dFz/dv_t)``: the totals a Newton iteration on the wheel needs.

        Equal to ``evaluate(...)``'s ``Fz``, ``stiffness`` and ``damping`` (to
        rounding), without per-spring arrays. ``patch = (u_t', v_t')``: take the
        springs that push at that wheel state instead (linear law only), the
        piece of the piecewise-linear force a Newton step should follow.
        """
        if road.g is None:
            forces = self.evaluate(u_t, v_t, road.h, road.h_rate)
            return forces.Fz, forces.stiffness, forces.damping
        s = self.kn * u_t + self.cn * v_t
        if road.point is not None:
            touch, g = road.point
            if patch is None:
                pushing = touch > u_t and g > s
            else:
                pushing = touch > patch[0] and g > self.kn * patch[0] + self.cn * patch[1]
            return (g - s, self.kn, self.cn) if pushing else (0.0, 0.0, 0.0)
        if patch is None:
            pushing = road.touch > u_t
            pushing &= road.g > s
        else:
            pushing = road.touch > patch[0]
            pushing &= road.g > self.kn * patch[0] + self.cn * patch[1]
        n = int(np.count_nonzero(pushing))
        return float(road.g.dot(pushing)) - n * s, self.kn * n, self.cn * n

    def forces(self, road: RoadUnderSprings, u_t: float, v_t: float) -> ContactForces:
        """``evaluate(u_t, v_t, road.h, road.h_rate)`` on a prepared road."""
        if road.g is None:
            return self.evaluate(u_t, v_t, road.h, road.h_rate)
        if road.point is not None:
            touch, g = road.point
            pull = g - (self.kn * u_t + self.cn * v_t)
            n = 1 if touch > u_t and pull > 0.0 else 0
            Fz = pull if n else 0.0
            Fz_i = np.array((Fz,))
            return ContactForces(Fz_i, Fz_i, Fz, self.kn * n, self.cn * n, n, True,
                                 law=(self, road.touch, u_t))
        pull = road.g - (self.kn * u_t + self.cn * v_t)
        pushing = road.touch > u_t
        pushing &= pull > 0.0
        Fz_i = np.zeros(self.n)
        np.putmask(Fz_i, pushing, pull)
        f = Fz_i * self.inv_cos if self._radial else Fz_i
        # Pushing means Fz_i > 0, so f > 0: n counts the springs in contact.
        n = int(np.count_nonzero(pushing))
        return ContactForces(f, Fz_i, float(np.add.reduce(Fz_i)), self.kn * n, self.cn * n, n,
                             True, law=(self, road.touch, u_t))

    # -- the linear patch as data: h_i = r_i + on_i (a + b xi_i) ------------------
    def patch_road(self, r: np.ndarray, r_rate: np.ndarray) -> PatchRoad:
        """The parts of the spring law that the roughness fixes, for a solver that moves
        the bridge's patch ``(a, b)`` in its iteration (MODEL.md section 8: ``a = w``,
        ``b = w'`` at the contact centre). Element by element: ``r`` and ``r_rate`` may
        hold many steps, one per row."""
        touch = r - self._gap if self._radial else r
        g = self.kn * touch + self.cn * r_rate if self.exponent == 1.0 else None
        return PatchRoad(touch, r_rate, g)

    def patch_forces(self, road: PatchRoad, on: np.ndarray | float, on_xi: np.ndarray | None,
                     u_t: float, v_t: float, a: float, a_rate: float, b: float, b_rate: float,
                     out: np.ndarray) -> bool:
        """Each spring's ``Fz_i`` and sensitivities (as :meth:`evaluate`, to rounding)
        into the rows of ``out`` (3, n), on the road ``h_i = r_i + on_i (a + b xi_i)``
        with rate ``r_i' + on_i (a' + b' xi_i)``; ``road`` is one step's
        :meth:`patch_road`.

        Returns whether the law is linear: then row 1 holds each spring's 0/1 of
        pushing (its ``kz`` is ``kn`` times that, its ``cz`` ``cn`` times) and row 2 is
        not written; otherwise rows 1 and 2 hold ``kz`` and ``cz``.

        ``on`` is 1.0 (every spring on the bridge; ``on_xi`` unused), 0.0 (none) or the
        springs' 0/1 mask with ``on_xi = on xi``. A few operations on whole preallocated
        arrays: on arrays this small the per-call cost of numpy is most of the work, so
        the common cases take the fewest calls.
        """
        Fz_i, kz, cz = out
        kn, cn = self.kn, self.cn
        partial = isinstance(on, np.ndarray)
        full = not partial and on == 1.0
        # kz first holds the touch heights (less the shift below).
        if full:
            np.multiply(self.xi, b, out=kz)
            kz += road.touch
            shift, rate_shift = a, a_rate
        elif not partial:
            kz[:] = road.touch
            shift = rate_shift = 0.0
        else:
            np.multiply(on_xi, b, out=kz)
            kz += road.touch
            np.multiply(on, a, out=cz)
            kz += cz
            shift = rate_shift = 0.0
        if road.g is not None:
            # The linear law, Fz_i = g_i + kn on_i (a + b xi_i) + cn on_i (a' + b' xi_i)
            # - kn u_t - cn v_t (the cosines cancel, as in prepare()).
            const = kn * (shift - u_t) + cn * (rate_shift - v_t)
            if full:
                np.multiply(self.xi, kn * b + cn * b_rate, out=Fz_i)
                Fz_i += road.g
                Fz_i += const
            elif not partial:
                np.add(road.g, const, out=Fz_i)
            else:
                np.multiply(on_xi, kn * b + cn * b_rate, out=Fz_i)
                Fz_i += road.g
                np.multiply(on, kn * a + cn * a_rate, out=cz)
                Fz_i += cz
                Fz_i += const
            # Pushing = touching and not pulled, as 0/1 straight into the buffers.
            np.greater(kz, u_t - shift, out=kz)
            np.greater(Fz_i, 0.0, out=cz)
            kz *= cz
            Fz_i *= kz
            return True
        if full:
            np.multiply(self.xi, b_rate, out=cz)
            cz += road.rate
        elif not partial:
            cz[:] = road.rate
        else:
            np.multiply(on_xi, b_rate, out=cz)
            cz += road.rate
            cz += on * a_rate
        delta = (kz + (shift - u_t)) * self.inv_cos
        delta_rate = (cz + (rate_shift - v_t)) * self.inv_cos
        d = np.maximum(delta, 0.0)
        root = np.sqrt(d)
        f = kn * d * root + cn * delta_rate
        pushing = (delta > 0.0) & (f > 0.0)
        np.multiply(f, pushing, out=Fz_i)
        if self._radial:
            Fz_i *= self.cos_theta
        np.multiply(root, 1.5 * kn * pushing, out=kz)
        np.multiply(pushing, cn, out=cz)
        return False

    def along_springs(self, Fz_i: np.ndarray) -> tuple[np.ndarray, float]:
        """The spring forces ``f = Fz_i / cos`` (a new array) and ``Fx = -sum f sin``
        from the vertical parts ``Fz_i`` (:meth:`patch_forces`)."""
        if not self._radial:
            return Fz_i.copy(), 0.0
        f = Fz_i * self.inv_cos
        return f, float(-(f @ self.sin_theta))

    def patch_force(self, road: PatchRoad, on: float, u_t: float, v_t: float, a: float,
                    a_rate: float) -> tuple[float, float, float]:
        """:meth:`patch_forces` of a single spring at the centre (NSST: ``xi = 0``, so
        ``b`` drops out): ``(Fz, kz, cz)`` as floats, for ``road`` of one step holding
        one-element arrays. Scalar arithmetic: numpy calls cost more than the law."""
        touch = float(road.touch[0]) + on * a
        rate = float(road.rate[0]) + on * a_rate
        delta = touch - u_t  # NSST's spring is vertical: the compression itself
        if delta <= 0.0:
            return 0.0, 0.0, 0.0
        if self.exponent == 1.0:
            f = self.kn * delta + self.cn * (rate - v_t)
            k_delta = self.kn
        else:
            root = delta ** 0.5
            f = self.kn * delta * root + self.cn * (rate - v_t)
            k_delta = 1.5 * self.kn * root
        if f <= 0.0:
            return 0.0, 0.0, 0.0
        return f, k_delta, self.cn

    # -- touchdown: the closed graph of the spring law where it jumps -------------
    def touch_heights(self, road: RoadUnderSprings) -> np.ndarray:
        """Wheel heights ``u_t`` at which each spring just touches (``delta_i = 0``)."""
        if road.touch is not None:
            return road.touch
        return road.h - self._gap if self._radial else road.h

    def touchdown_jumps(self, road: RoadUnderSprings, v_t: float, springs: np.ndarray):
        """Vertical forces ``(c_t/n) delta_i' cos(theta_i)`` that the springs ``springs``
        (indices) would carry just after touching at wheel velocity ``v_t``.

        At ``delta_i = 0`` the law of MODEL.md section 4 jumps from 0 to this value when
        ``delta_i' > 0`` (the cosines cancel: ``delta_i' cos = h_i' - v_t``); a
        non-positive value is no jump (the damper would pull, the spring stays at 0).
        """
        return self.cn * (road.h_rate[springs] - v_t)

    def touching(self, forces: ContactForces, road: RoadUnderSprings, v_t: float,
                 springs: np.ndarray, theta: float) -> ContactForces:
        """``forces`` with the springs ``springs`` (indices) at ``delta = 0`` carrying
        ``theta`` (in [0, 1]) of their touchdown jump each.

        The closed graph of the spring law: a spring exactly at ``delta = 0`` with
        ``delta' > 0`` may carry any force in ``[0, (c_t/n) delta']``. All springs
        that touch at the same wheel height take the same fraction, so the choice is
        symmetric and determined by the balance alone. Carrying load, they count as in
        contact, with the one-sided sensitivities of the compressed side (``kn`` for
        ``p = 1``, 0 for ``p = 3/2`` at ``delta = 0``; ``cn``).
        """
        theta = min(max(float(theta), 0.0), 1.0)
        jump = np.maximum(self.touchdown_jumps(road, v_t, springs), 0.0)
        f = forces.f.copy()
        delta = forces.delta.copy()
        kz = forces.kz.copy()
        cz = forces.cz.copy()
        Fz_touch = theta * jump
        delta[springs] = 0.0
        if self._radial:
            f[springs] = Fz_touch * self.inv_cos[springs]
            Fz_i = forces.Fz_i.copy()
            Fz_i[springs] = Fz_touch
        else:
            f[springs] = Fz_touch
            Fz_i = f
        carrying = Fz_touch > 0.0
        kz[springs] = (self.kn if self.exponent == 1.0 else 0.0) * carrying
        cz[springs] = self.cn * carrying
        n_pushing = int(np.count_nonzero(f > 0.0))
        return ContactForces(f, Fz_i, float(Fz_i.sum()), float(kz.sum()), self.cn * n_pushing,
                             n_pushing, True, delta, kz, cz)

    def horizontal_force(self, forces: ContactForces) -> float:
        """``Fx = -sum f_i sin(theta_i)``: a spring ahead of the centre pushes the wheel back."""
        if not self._radial:
            return 0.0
        return float(-np.add.reduce(forces.f * self.sin_theta))


class NSST(ContactModel):
    """Single-point, single vertical spring."""

    name = "NSST"

    def __init__(self, k_t, c_t, n_springs=1, footprint_length=0.0, exponent=1.0, radius=0.0):
        # A single point: the footprint parameters do not apply.
        super().__init__(k_t, c_t, 1, 0.0, exponent, radius)


class NMST(ContactModel):
    """Parallel vertical springs under a flat base of length ``Lc``."""

    name = "NMST"


class RNMST(ContactModel):
    """Radial springs on a disk of radius ``lo``: a Hertz-like, stiffening contact."""

    name = "RNMST"

    def _setup(self, radius: float) -> None:
        if not (np.isfinite(radius) and radius > 0):
            raise ModelError(f"tire radius must be > 0 for RNMST, got {radius!r}")
        if not self.footprint_length < 2.0 * radius:
            raise ModelError(
                f"RNMST needs footprint_length < 2*tire_radius, got "
                f"{self.footprint_length!r} >= {2.0 * radius!r}"
            )
        self.lo = radius
        self.sin_theta = self.xi / radius
        self.cos_theta = np.sqrt(radius * radius - self.xi * self.xi) / radius


def make_contact(
    model: str,
    k_t: float,
    c_t: float,
    n_springs: int,
    footprint_length: float,
    exponent: float = 1.0,
    radius: float = 0.2,
) -> ContactModel:
    """The contact model named ``model`` (``NSST``, ``NMST`` or ``RNMST``)."""
    classes = {"NSST": NSST, "NMST": NMST, "RNMST": RNMST}
    if model not in classes:
        raise ModelError(f"tire model must be one of {', '.join(TIRE_MODELS)}, got {model!r}")
    return classes[model](k_t, c_t, n_springs, footprint_length, exponent, radius)
