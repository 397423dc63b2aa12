"""Coupling algorithms behind one small interface (STYLE.md: as scipy's OdeSolver).

A communication step is a fixed point ``x = H(x)`` on the coupling data ``x``
(the bridge kinematics for Gauss-Seidel, both directions for Jacobi). An
``Acceleration`` proposes the next iterate from the current one and its image;
the master's loop does not branch on which one it is.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgels as _dgels
from scipy.linalg.lapack import dgeqrf as _dgeqrf


class Acceleration:
    """The interface: ``next_iterate`` proposes the next coupling data from ``x`` and its
    image ``x_tilde`` (``scale``: the data's magnitudes, for relative measures)."""

    name = ""

    def start_step(self) -> None:
        """A new communication step begins."""

    def next_iterate(self, x: np.ndarray, x_tilde: np.ndarray, scale: np.ndarray) -> np.ndarray:
        raise NotImplementedError

    def end_step(self) -> None:
        """The step was accepted."""


class Plain(Acceleration):
    """No acceleration: the next iterate is the image, ``x <- H(x)``."""

    name = "none"

    def next_iterate(self, x, x_tilde, scale):
        return x_tilde.copy()


class Aitken(Acceleration):
    """Aitken's dynamic under-relaxation ``x <- x + omega r``, omega from the last two residuals."""

    name = "aitken"

    def __init__(self, initial_relaxation: float = 1.0):
        self.initial_relaxation = initial_relaxation
        self.omega = initial_relaxation
        self._r_prev: np.ndarray | None = None

    def start_step(self) -> None:
        self.omega = self.initial_relaxation
        self._r_prev = None

    def next_iterate(self, x, x_tilde, scale):
        r = (x_tilde - x) / scale
        if self._r_prev is not None:
            dr = r - self._r_prev
            denom = float(dr @ dr)
            if denom > 0.0:
                self.omega = -self.omega * float(self._r_prev @ dr) / denom
        self._r_prev = r
        return x + self.omega * (x_tilde - x)


class IQNILS(Acceleration):
    """Interface quasi-Newton with inverse least-squares Jacobian (Degroote et al.).

    Differences of residuals ``V`` and of images ``W`` span the secant
    information; ``x <- H(x) + W alpha`` with ``alpha = argmin |V alpha + r|``.
    Columns of the last ``reuse`` accepted steps are kept: the interface
    Jacobian changes slowly from step to step, so the first iteration of a step
    is already a quasi-Newton one. At most ``len(x)`` columns, newest first.
    """

    name = "iqn-ils"

    def __init__(self, reuse: int = 8, initial_relaxation: float = 1.0, qr_filter: float = 1e-10):
        self.reuse = reuse
        self.initial_relaxation = initial_relaxation
        self.qr_filter = qr_filter
        # Column i of V and W as row i of one buffer, [V_i | W_i], newest first: no
        # least-squares solve uses more than len(x) columns, so no more are kept, and a
        # new one is written in place (cheaper than building matrices from lists).
        self._VW = np.empty((0, 0))
        self._count = 0  # columns held
        self._new = 0  # of which made in this step
        self._window: list[int] = []  # columns each of the last `reuse` steps made
        self._last: np.ndarray | None = None  # [r, x_tilde] of the last call
        self._rank = 1 << 30  # columns the last least-squares solve kept

    def start_step(self) -> None:
        self._new = 0
        self._last = None

    def next_iterate(self, x, x_tilde, scale):
        r = x_tilde - x
        n = r.size
        VW = self._VW
        if VW.shape[1] != 2 * n:
            VW = self._VW = np.empty((n, 2 * n))
            self._count = 0
        last = np.concatenate((r, x_tilde))
        if self._last is not None:
            c = min(self._count, n - 1)
            if c:
                VW[1:c + 1] = VW[:c]
            np.subtract(last, self._last, out=VW[0])
            self._count = c + 1
            self._new += 1
        self._last = last
        # The coupling data may have fewer independent directions than components (a
        # contact's position and speed do not iterate): start from one column more
        # than the last solve could use, the QR filter below trims the rest.
        k = min(self._count, self._rank + 1)
        if k == 0:
            return x + self.initial_relaxation * r
        # Least squares in scaled units (the coupling data mix metres, radians and rates)
        # for -alpha: argmin |V alpha + r| = -argmin |V alpha - r|.
        alpha = self._least_squares((VW[:k, :n] / scale).T, r / scale)
        if alpha is None:
            return x + self.initial_relaxation * r
        self._rank = alpha.size
        return x_tilde - VW[:alpha.size, n:].T.dot(alpha)

    def _least_squares(self, V: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """``argmin |V[:, :k] alpha - b|`` for the most columns ``k`` (newest first) that
        pass the QR filter, or None if not even the newest does.

        QR filter: the oldest of nearly dependent columns goes, as preCICE's QR1 filter
        does, rather than let round-off set the step. The factors of the leading ``k``
        columns are those of ``V[:, :k]``, so one Householder QR gives the diagonal the
        filter reads; ``dgels`` then solves with the ``k`` kept (its own QR of them, the
        same arithmetic). LAPACK directly: at this size the numpy wrappers cost ten times
        the solve."""
        qr, _, _, info = _dgeqrf(V)
        if info != 0:
            return None
        diag = [abs(d) for d in qr.diagonal().tolist()]
        k = len(diag)
        while k and min(diag[:k]) <= self.qr_filter * max(diag[:k]):
            k -= 1
        if k == 0:
            return None
        _, alpha, info = _dgels(V[:, :k], b)
        return alpha[:k] if info == 0 else None

    def end_step(self) -> None:
        if self.reuse > 0 and self._new:
            self._window.insert(0, self._new)
            del self._window[self.reuse:]
            self._count = min(self._count, sum(self._window))
        elif self.reuse == 0:
            self._count = 0
        self._new = 0


# coupling.acceleration -> its class.
BY_NAME: dict[str, type[Acceleration]] = {"none": Plain, "aitken": Aitken, "iqn-ils": IQNILS}


def make_acceleration(name: str) -> Acceleration:
    return BY_NAME[name]()
