"""Simply supported Euler-Bernoulli beam by modal superposition (MODEL.md section 2).

Modes ``phi_k = sin(k pi x / L)``, modal mass ``mu L / 2``. Contacts load the
beam with a vertical force ``Fz`` (>= 0 pushes down) and a moment ``My`` about
the contact centre, and read back the deflection, slope and their total rates
at the moving contact point.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..common.errors import ModelError
from ..common.newmark import Newmark


@dataclass(frozen=True, slots=True)
class PointKinematics:
    w: float
    slope: float
    w_rate: float
    slope_rate: float


class ModalBeam:
    """Modal properties and shape functions of the simply supported beam."""

    def __init__(
        self,
        length: float = 25.0,
        E: float = 27.5e9,
        I: float = 0.12,
        A: float = 2.0,
        rho: float = 2400.0,
        n_modes: int = 5,
        damping_ratio: float = 0.02,
    ):
        for name, value in (("length", length), ("E", E), ("I", I), ("A", A), ("rho", rho)):
            if not (np.isfinite(value) and value > 0):
                raise ModelError(f"{name} must be > 0, got {value!r}")
        if int(n_modes) != n_modes or n_modes < 1:
            raise ModelError(f"n_modes must be a positive integer, got {n_modes!r}")
        if not (np.isfinite(damping_ratio) and 0 <= damping_ratio < 1):
            raise ModelError(f"damping_ratio must be in [0, 1), got {damping_ratio!r}")
        self.length = float(length)
        self.EI = float(E) * float(I)
        self.mu = float(rho) * float(A)
        self.n_modes = int(n_modes)
        self.damping_ratio = float(damping_ratio)
        self.k = np.arange(1, self.n_modes + 1, dtype=float)
        self.wavenumber = self.k * np.pi / self.length
        self.omega = self.wavenumber**2 * np.sqrt(self.EI / self.mu)
        self.modal_mass = np.full(self.n_modes, 0.5 * self.mu * self.length)
        self.modal_damping = 2.0 * self.damping_ratio * self.omega * self.modal_mass
        self.modal_stiffness = self.omega**2 * self.modal_mass

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)

    def speed_parameter(self, speed: float) -> float:
        """Speed parameter ``alpha = v / (2 f1 L) = Omega_1 / omega_1`` of a load
        crossing at ``speed`` (Fryba; ``S_1`` of MODEL.md section 11, with
        ``Omega_1 = pi v / L``): the moving-load DAF is about ``1 + alpha``."""
        return float(speed / (2.0 * self.frequencies_hz[0] * self.length))

    def static_midspan_deflection(self, P: float) -> float:
        """Truncated-series deflection at midspan under ``P`` at midspan (down negative)."""
        phi = self.shapes(0.5 * self.length)[0]
        return float(-(P * phi * phi / self.modal_stiffness).sum())

    def shapes(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``phi_k``, ``phi_k'``, ``phi_k''`` at ``x`` (scalar: shape (m,); array: (n, m)).

        The series is evaluated wherever asked, also just outside ``[0, L]``, so
        that a footprint straddling a support keeps a first-order patch (MODEL.md
        section 8).
        """
        arg = np.multiply.outer(x, self.wavenumber)
        s, c = np.sin(arg), np.cos(arg)
        kw = self.wavenumber
        return s, kw * c, -kw * kw * s

    def point_kinematics(self, x: float, speed: float, q, q_rate) -> PointKinematics:
        """Deflection, slope and their total time rates at a point moving at ``speed``."""
        phi, dphi, ddphi = self.shapes(x)
        return PointKinematics(
            w=float(phi @ q),
            slope=float(dphi @ q),
            w_rate=float(phi @ q_rate + speed * (dphi @ q)),
            slope_rate=float(dphi @ q_rate + speed * (ddphi @ q)),
        )

    def generalized_force(self, x: float, Fz: float, My: float) -> np.ndarray:
        """``Q_k = -(Fz phi_k(x) + My phi_k'(x))`` of one contact."""
        phi, dphi, _ = self.shapes(x)
        return -(Fz * phi + My * dphi)


@dataclass(slots=True)
class ContactLoad:
    """The load a contact puts on the bridge, held over a step at its end value."""

    x: float = 0.0
    v: float = 0.0
    Fz: float = 0.0
    My: float = 0.0


class ContactSet:
    """The loads of K contact points as one ``(4, K)`` array, rows ``x``, ``v``,
    ``Fz``, ``My``: what a bridge with several contacts steps on, with a few numpy
    products for all of them rather than a Python loop over each.

    A contact that is not connected (all zero) or off the span (the vehicle sends
    no load there) carries nothing: its zero ``Fz`` and ``My`` add nothing to the
    generalized force.
    """

    __slots__ = ("values",)

    def __init__(self, values):
        self.values = np.asarray(values, dtype=float).reshape(4, -1)

    @classmethod
    def of(cls, contacts) -> ContactSet:
        """The set of the :class:`ContactLoad` ``contacts``, in their order."""
        return cls([[getattr(c, n) for c in contacts] for n in ("x", "v", "Fz", "My")])

    def __len__(self) -> int:
        return self.values.shape[1]

    def __iter__(self):
        return (ContactLoad(*column) for column in self.values.T.tolist())


class BridgeModes:
    """The beam's modal coordinates advanced by Newmark (exact for the linear modes)."""

    def __init__(self, beam: ModalBeam):
        self.beam = beam
        m = beam.n_modes
        self.t = 0.0
        self.q = np.zeros(m)
        self.q_rate = np.zeros(m)
        self.q_acc = np.zeros(m)
        self._dt: float | None = None  # step size of the transition matrices below
        self._T = np.zeros((3 * m, 3 * m))
        self._B = np.zeros((3 * m, m))
        self._shape_cache: dict[float, np.ndarray] = {}
        self._set_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}

    def get_state(self) -> dict:
        return {"t": self.t, "q": self.q.copy(), "q_rate": self.q_rate.copy(),
                "q_acc": self.q_acc.copy()}

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        self.q = np.array(state["q"], dtype=float)
        self.q_rate = np.array(state["q_rate"], dtype=float)
        self.q_acc = np.array(state["q_acc"], dtype=float)

    def _shapes(self, x: float) -> np.ndarray:
        """``[phi_k, phi_k', phi_k'']`` at ``x`` as one (3, m) array, kept for reuse.

        A step's load and the kinematics handed back are at the same contact
        point, and the sensor never moves: each shape is evaluated once.
        """
        S = self._shape_cache.get(x)
        if S is None:
            if len(self._shape_cache) > 16:
                self._shape_cache.clear()
            S = np.array(self.beam.shapes(x))
            S.flags.writeable = False
            self._shape_cache[x] = S
        return S

    def _set_shapes(self, x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``[phi_k; phi_k'; phi_k'']`` at the K positions ``x`` as one (3K, m) array
        (rows: every contact's ``phi``, then every ``phi'``, then every ``phi''``),
        kept for reuse with its first 2K rows: a step's load and the kinematics
        handed back are at the same points, as are the iterations of an implicit
        master's step."""
        key = x.tobytes()
        shapes = self._set_cache.get(key)
        if shapes is None:
            if len(self._set_cache) > 8:
                self._set_cache.clear()
            S = np.concatenate(self.beam.shapes(x))
            S.flags.writeable = False
            shapes = self._set_cache[key] = (S, S[:2 * len(x)])
        return shapes

    def load(self, contacts) -> np.ndarray:
        """``Q_k = -(Fz phi_k(x) + My phi_k'(x))`` summed over the contacts (a list of
        :class:`ContactLoad` or a :class:`ContactSet`)."""
        if isinstance(contacts, ContactSet):
            values = contacts.values
            # [Fz_1..Fz_K, My_1..My_K] against [phi; phi'] of every contact: one product.
            return -(values[2:].reshape(-1) @ self._set_shapes(values[0])[1])
        Q = np.zeros(self.beam.n_modes)
        for c in contacts:
            if c.Fz != 0.0 or c.My != 0.0:
                S = self._shapes(c.x)
                Q -= c.Fz * S[0] + c.My * S[1]
        return Q

    def initialize(self, contacts=()) -> None:
        """At rest and undeformed, with the accelerations the initial loads give."""
        b = self.beam
        self.t = 0.0
        self.q = np.zeros(b.n_modes)
        self.q_rate = np.zeros(b.n_modes)
        self.q_acc = self.load(contacts) / b.modal_mass

    def _transition(self, dt: float) -> None:
        """The Newmark step (MODEL.md section 6) of the decoupled modes as
        ``[q, q', q'']_{n+1} = T [q, q', q'']_n + B Q_{n+1}``.

        Solved for the increment ``dq = q_{n+1} - q_n``,
        ``k_eff dq = Q - K q + (a1 M - c1 C) q' + (a2 M - c2 C) q''``, and the rates
        from ``dq`` as in ``Newmark.rates``: free of the cancellation that
        ``q_{n+1} - q_n`` would suffer. Two small products then replace a dozen
        array operations per step.
        """
        nm = Newmark(dt)
        b = self.beam
        M, C, K = b.modal_mass, b.modal_damping, b.modal_stiffness
        k_eff = nm.a0 * M + nm.c0 * C + K
        m = b.n_modes
        one, zero = np.ones(m), np.zeros(m)
        d = np.arange(m)
        # Columns: unit q, unit q', unit q'' (then the load), each with its dq.
        columns = (
            (one, zero, zero, -K / k_eff),
            (zero, one, zero, (nm.a1 * M - nm.c1 * C) / k_eff),
            (zero, zero, one, (nm.a2 * M - nm.c2 * C) / k_eff),
        )
        for j, (q, q_rate, q_acc, dq) in enumerate(columns):
            rows = (q + dq, *nm.rates(dq, zero, q_rate, q_acc))
            for i, row in enumerate(rows):
                self._T[i * m + d, j * m + d] = row
        dq = 1.0 / k_eff
        for i, row in enumerate((dq, *nm.rates(dq, zero, zero, zero))):
            self._B[i * m + d, d] = row
        self._dt = dt

    def step(self, dt: float, contacts) -> None:
        if dt != self._dt:
            self._transition(dt)
        m = self.beam.n_modes
        x = np.concatenate((self.q, self.q_rate, self.q_acc))
        x = self._T @ x + self._B @ self.load(contacts)
        # Fresh arrays each step: references kept by a caller stay as they were.
        self.q, self.q_rate, self.q_acc = x[:m], x[m:2 * m], x[2 * m:]
        self.t += dt

    def kinematics(self, x: float, speed: float) -> PointKinematics:
        """``ModalBeam.point_kinematics`` at the current state, with cached shapes."""
        S = self._shapes(x)
        w, slope, curvature = (S @ self.q).tolist()
        w_q_rate, slope_q_rate = (S[:2] @ self.q_rate).tolist()
        return PointKinematics(
            w=w,
            slope=slope,
            w_rate=w_q_rate + speed * slope,
            slope_rate=slope_q_rate + speed * curvature,
        )

    def contact_kinematics(self, contacts: ContactSet) -> list[float]:
        """``kinematics`` of every contact of the set, as one list by rows: the K
        deflections, the K slopes, then their K total rates each (``w_rate``,
        ``slope_rate``). Two products; the few sums in Python, which beats numpy
        calls on arrays this small."""
        x, v = contacts.values[:2]
        shapes, first = self._set_shapes(x)
        n = len(x)
        at_q = (shapes @ self.q).tolist()  # w, slope and curvature of every contact
        rates = (first @ self.q_rate).tolist()  # phi q' and phi' q' of every contact
        speeds = v.tolist() * 2
        # The rates with their convective parts v w' and v w''.
        return at_q[:2 * n] + [r + u * s for r, u, s in zip(rates, speeds, at_q[n:],
                                                                 strict=True)]

    def sensor(self, x: float) -> tuple[float, float, float]:
        """Deflection, velocity and acceleration at the fixed point ``x``."""
        phi = self._shapes(x)[0]
        return float(phi @ self.q), float(phi @ self.q_rate), float(phi @ self.q_acc)
