"""The wheel's step equation, shared by every vehicle with a tire on a footprint:
``R(u) = S u - bb - Fz(u, c0 u + hv) = 0`` in the wheel displacement ``u`` (MODEL.md
sections 4, 6 and "Choices beyond the model": the closed graph at a touchdown).

The quarter car (:class:`~.vehicle.VehicleTire`) condenses its body row into it;
the half car solves one per axle in turn (MODEL.md section 14).
"""

from __future__ import annotations

import numpy as np

from ..common.errors import ConvergenceError
from .contact import ContactForces, ContactModel, RoadUnderSprings

NEWTON_TOL = 1e-13  # metres on the wheel displacement: far below any physical scale
# Newton plus, at a touchdown, the bisection of its bracket (33 halvings from 1 mm).
NEWTON_MAX_ITER = 100


class WheelSolver:
    """The safeguarded Newton solve of one wheel's step on its contact model."""

    def __init__(self, contact: ContactModel):
        self.contact = contact

    def static(self, h: np.ndarray, weight: float) -> float:
        """Wheel position where the springs carry ``weight`` on the heights ``h``.

        The spring law is monotone in ``u_t``, so Newton safeguarded by a bracket
        always converges (MODEL.md section 7).
        """
        contact = self.contact
        zero = np.zeros_like(h)
        # Bracket: at the highest road point nothing is compressed (F = 0 < W);
        # low enough, the centre spring alone carries W.
        hi = float(h.max())
        kn, p = contact.kn, contact.exponent
        lo = float(h.min()) - (weight / kn) ** (1.0 / p) - 1e-9
        u = hi - (weight / contact.k_t) ** (1.0 / p)
        u = min(max(u, lo), hi)
        for _ in range(200):
            res = contact.evaluate(u, 0.0, h, zero)
            g = res.Fz - weight
            if g == 0.0:  # exact (NSST, or every spring touching, from the first guess)
                return u
            if g > 0:
                lo = u
            else:
                hi = u
            step = g / res.stiffness if res.stiffness > 0 else np.inf
            u_new = u + step
            if not (lo < u_new < hi):
                u_new = 0.5 * (lo + hi)
            if abs(u_new - u) <= NEWTON_TOL:
                return u_new
            u = u_new
        raise ConvergenceError("static equilibrium of the tire did not converge", 0.0)

    def solve(self, road: RoadUnderSprings, S: float, bb: float, c0: float, hv: float,
              u_start: float, u_pred: float, t_new: float) -> tuple[float, ContactForces]:
        """The root of ``R(u) = S u - bb - Fz(u, c0 u + hv)``: the wheel displacement at the
        step end and the contact forces there, consistent with each other.

        Newton, safeguarded by a bracket ``lo < root < hi`` (``R(lo) < 0 < R(hi)``, kept
        from the evaluated iterates): a Newton step that leaves the bracket, or that
        crosses the root without at least halving the step before it (the two-cycle of
        Newton across a jump), is replaced by a bisection, or first by a test of the
        touchdown between the ends (:meth:`_touchdown`). Far from a jump this is plain
        Newton: the iterates approach the root from one side (``R`` concave), each
        correction much smaller than the last, and the safeguards do not act.
        """
        contact = self.contact
        # The first Newton step follows the springs in contact at the constant-
        # acceleration prediction of the wheel: usually the converged patch, so
        # the second iterate is accepted.
        Fz, kz, cz = contact.vertical_force(road, u_start, c0 * u_start + hv,
                                            (u_pred, c0 * u_pred + hv))
        u = u_start - (S * u_start - bb - Fz) / (S + kz + c0 * cz)
        lo, hi = -np.inf, np.inf
        f_lo = f_hi = None
        last_R = 0.0
        last_step = np.inf
        tested = np.nan  # touch height already tested (not tested twice)
        for _ in range(1, NEWTON_MAX_ITER):
            # From the second iterate on the step has usually converged (the law is
            # piecewise linear): evaluate in full, ready to be accepted.
            forces = contact.forces(road, u, c0 * u + hv)
            R = S * u - bb - forces.Fz
            du = -R / (S + forces.stiffness + c0 * forces.damping)
            # Accept the iterate whose forces were just evaluated once the next
            # correction is negligible: state and forces stay exactly consistent.
            # Never the start value itself: a step whose whole increment is below the
            # tolerance would otherwise be dropped, freezing the state (small dt).
            if abs(du) <= NEWTON_TOL:
                return u, forces
            if R < 0.0:
                lo, f_lo = u, forces
            else:
                hi, f_hi = u, forces
            u_next = u + du
            crossed = R * last_R < 0.0 and abs(du) > 0.5 * abs(last_step)
            if f_lo is not None and f_hi is not None and (crossed or not lo < u_next < hi):
                found = self._touchdown(road, S, bb, c0, hv, lo, hi, f_lo, f_hi, tested)
                if found is not None:
                    tested, R_touch, forces_touch, is_root = found
                    if is_root:
                        return tested, forces_touch
                    # Not the root, but a valid new bracket end at the touch height.
                    if R_touch < 0.0:
                        lo, f_lo = tested, forces_touch
                    else:
                        hi, f_hi = tested, forces_touch
                if hi - lo <= NEWTON_TOL:
                    # Narrower than the tolerance without |R| small: the root is on a
                    # jump that the test above could not single out (several touch
                    # heights within the tolerance, which needs a spring pitch below
                    # 1e-13 m of road): the bracket end, its touching springs
                    # sharing the balance as far as their jumps allow.
                    return self._at_bracket_end(road, S, bb, c0, hv, lo, hi, f_lo, f_hi)
                u_next = 0.5 * (lo + hi)
            last_R, last_step = R, u_next - u
            u = u_next
        raise ConvergenceError(
            f"tire contact Newton iteration did not converge at t = {t_new:.9g} s", t_new
        )

    def _switching(self, road, lo, hi, f_lo, f_hi) -> tuple[np.ndarray, np.ndarray]:
        """Springs that push at ``lo`` but not at ``hi`` because they lose contact in
        ``(lo, hi]`` (indices), and all touch heights."""
        touch = self.contact.touch_heights(road)
        springs = np.flatnonzero((f_lo.f > 0.0) & ~(f_hi.f > 0.0) & (touch > lo) & (touch <= hi))
        return springs, touch

    def _touchdown(self, road, S, bb, c0, hv, lo, hi, f_lo, f_hi, tested):
        """Test whether the root sits on the touchdown jump inside ``(lo, hi]``.

        Contact only ends as the wheel rises (compressions and rates fall with
        ``u_t``), so the springs that push at ``lo`` but not at ``hi`` are the
        candidates; those whose compression reaches 0 in ``(lo, hi]`` with a positive
        rate jump there. When they all touch at one height ``t`` (one spring, or
        springs at the same road height), ``R`` on either side of ``t`` is known:
        ``R(t+) = R_open(t)`` (they carry nothing at ``delta = 0``) and
        ``R(t-) = R_open(t) - J``, ``J`` their summed jumps. If ``R(t-) <= 0 <= R(t+)``,
        the closed graph puts the root exactly at ``u_t = t`` with the springs carrying
        ``theta = R_open(t)/J`` of their jumps each, so that ``R = 0``: the wheel sits
        at the height where they touch, independent of how the iteration got there
        (the co-simulation and the monolithic fallback land on the same state).

        Returns ``None`` (nothing to test: bisect) or ``(t, R(t+), forces, is_root)``:
        the root with its forces, or else the touch height as a new bracket end with
        the forces of the open law there.
        """
        springs, touch = self._switching(road, lo, hi, f_lo, f_hi)
        if springs.size == 0:
            return None
        heights = touch[springs]
        t = float(heights.max())
        if t == tested or float(heights.min()) != t:
            return None
        R_open, J, theta, forces = self._touching_balance(road, S, bb, c0, hv, t, springs)
        if 0.0 <= R_open <= max(J, 0.0):
            return t, 0.0, self.contact.touching(forces, road, c0 * t + hv, springs, theta), True
        return t, R_open, forces, False

    def _touching_balance(self, road, S, bb, c0, hv, t, springs):
        """At the wheel height ``t`` where ``springs`` touch: ``R(t+)`` (they carry
        nothing), their summed jump ``J``, the fraction ``theta = R(t+)/J`` of it that
        balances the step, and the forces of the open law with ``springs`` at 0."""
        contact = self.contact
        v_t = c0 * t + hv
        # Under the open law a spring at delta = 0 carries nothing: set the touching
        # ones to 0 exactly (the general evaluation may see delta = +-1 ulp there).
        forces = contact.touching(contact.forces(road, t, v_t), road, v_t, springs, 0.0)
        R_open = S * t - bb - forces.Fz
        J = float(np.maximum(contact.touchdown_jumps(road, v_t, springs), 0.0).sum())
        theta = R_open / J if J > 0.0 else 0.0
        return R_open, J, theta, forces

    def _at_bracket_end(self, road, S, bb, c0, hv, lo, hi, f_lo, f_hi):
        """Last resort of :meth:`solve` on a bracket narrower than the tolerance."""
        springs, touch = self._switching(road, lo, hi, f_lo, f_hi)
        if springs.size == 0:
            return hi, f_hi
        t = float(touch[springs].max())
        _, _, theta, forces = self._touching_balance(road, S, bb, c0, hv, t, springs)
        return t, self.contact.touching(forces, road, c0 * t + hv, springs, theta)
