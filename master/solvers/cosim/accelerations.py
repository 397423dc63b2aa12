"""Coupling algorithms behind one small interface (STYLE.md: as scipy's OdeSolver).

A communication step is a fixed point ``x = H(x)`` on the coupling data ``x``
(the bridge kinematics for Gauss-Seidel, both directions for Jacobi). An
``Acceleration`` proposes the next iterate from the current one and its image;
the master's loop does not branch on which one it is.
"""

from __future__ import annotations

import numpy as np
from scipy.linalg.lapack import dgeqrf as _dgeqrf
from scipy.linalg.lapack import dormqr as _dormqr
from scipy.linalg.lapack import dtrtrs as _dtrtrs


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
        # The columns of V and W, newest first, in two preallocated column-major buffers
        # (the layout LAPACK and BLAS take as they are): no least-squares solve uses more
        # than len(x) columns, so no more are kept, and a new one is written in place.
        self._V = self._W = np.empty((0, 0), order="F")
        self._count = 0  # columns held
        self._new = 0  # of which made in this step
        self._window: list[int] = []  # columns each of the last `reuse` steps made
        self._last: tuple[np.ndarray, np.ndarray] | None = None
        self._rank = 1 << 30  # columns the last least-squares solve kept

    def start_step(self) -> None:
        self._new = 0
        self._last = None

    def next_iterate(self, x, x_tilde, scale):
        r = x_tilde - x
        n = r.size
        V, W = self._V, self._W
        if V.shape[0] != n:
            V = self._V = np.empty((n, n), order="F")
            W = self._W = np.empty((n, n), order="F")
            self._count = 0
        if self._last is not None:
            r_prev, xt_prev = self._last
            c = min(self._count, n - 1)
            if c:
                V[:, 1:c + 1] = V[:, :c]
                W[:, 1:c + 1] = W[:, :c]
            np.subtract(r, r_prev, out=V[:, 0])
            np.subtract(x_tilde, xt_prev, out=W[:, 0])
            self._count = c + 1
            self._new += 1
        self._last = (r, x_tilde)
        # The coupling data may have fewer independent directions than components (a
        # contact's position and speed do not iterate): start from one column more
        # than the last solve could use, the QR filter below trims the rest.
        k = min(self._count, self._rank + 1)
        if k == 0:
            return x + self.initial_relaxation * r
        # Least squares in scaled units (the coupling data mix metres, radians and rates),
        # for -alpha: the solve is linear in the right-hand side, so this is exact.
        alpha = self._least_squares(V[:, :k] / scale[:, None], r / scale)
        if alpha is None:
            return x + self.initial_relaxation * r
        self._rank = alpha.size
        return x_tilde - W[:, :alpha.size] @ alpha

    def _least_squares(self, V: np.ndarray, b: np.ndarray) -> np.ndarray | None:
        """``argmin |V[:, :k] alpha - b|`` for the most columns ``k`` (newest first) that
        pass the QR filter, or None if not even the newest does.

        QR filter: the oldest of nearly dependent columns goes, as preCICE's QR1 filter
        does, rather than let round-off set the step. One Householder QR serves every
        ``k``: the factors of the leading ``k`` columns are those of ``V[:, :k]``, and the
        reflectors past ``k`` leave the first ``k`` entries of ``Q^T b`` alone (LAPACK
        directly: at this size the numpy wrappers cost ten times the solve)."""
        qr, tau, _, info = _dgeqrf(V)
        if info != 0:
            return None
        diag = [abs(d) for d in qr.diagonal().tolist()]
        k = len(diag)
        while k and min(diag[:k]) <= self.qr_filter * max(diag[:k]):
            k -= 1
        if k == 0:
            return None
        qtb, _, info = _dormqr("L", "T", qr, tau, b[:, None], max(1, V.shape[1]))
        if info != 0:
            return None
        alpha, info = _dtrtrs(qr[:k, :k], qtb[:k, 0])
        return alpha if info == 0 else None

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
