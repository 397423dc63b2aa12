"""Simply supported Euler-Bernoulli beam by modal superposition (MODEL.md section 2).

Modes ``phi_k = sin(k pi x / L)``, modal mass ``mu L / 2``. Contacts load the
beam with a vertical force ``Fz`` (>= 0 pushes down) and a moment ``My`` about
the contact centre, and read back the deflection, slope and their total rates
at the moving contact point.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import cos, sin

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
        # point_shapes's factors, as shapes forms them: kw * cos and (-kw * kw) * sin.
        self._kw = self.wavenumber.tolist()
        self._neg_kw2 = (-self.wavenumber * self.wavenumber).tolist()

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

    def point_shapes(self, x: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`shapes` at one point as three lists: what the per-step arithmetic in
        Python floats reads. ``math``'s sin and cos are the C library's, which numpy
        uses too unless it has its own for the CPU (AVX-512): then within an ulp."""
        phi, dphi, ddphi = [], [], []
        for kw, curvature in zip(self._kw, self._neg_kw2, strict=True):
            arg = x * kw
            s = sin(arg)
            phi.append(s)
            dphi.append(kw * cos(arg))
            ddphi.append(curvature * s)
        return phi, dphi, ddphi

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
    """The beam's modal coordinates advanced by Newmark (exact for the linear modes).

    The state is one array ``[q, q', q'']``, made afresh by each step and never
    changed in place, so that the states taken of it share it (``q``, ``q_rate`` and
    ``q_acc`` hand out copies). A step is a few matrix products (the transition, the
    shapes against the modes), each one ``ndarray.dot`` call, whose rounding the
    results keep; what lies between them (the load, the rates' convective parts, a
    sensor's sums) is arithmetic on Python floats, numpy's elementwise bits at a
    fraction of a call's cost. The loads come as :class:`ContactLoad` objects, as one
    flat list (:meth:`step_flat`, :meth:`respond`: the Bridge FMU's inputs) or as a
    :class:`ContactSet`, whose load is one product over all its contacts.
    """

    def __init__(self, beam: ModalBeam):
        self.beam = beam
        self._m = m = beam.n_modes
        self.t = 0.0
        self._no_load = (0.0,) * m
        self._X = np.zeros(3 * m)
        self._at_q, self._at_q_rate = np.empty(3), np.empty(2)
        self._dt: float | None = None  # step size of the transition matrices below
        self._T = np.zeros((3 * m, 3 * m))
        self._B = np.zeros((3 * m, m))
        self._shape_cache: dict[float, tuple] = {}
        self._set_cache: dict[bytes, tuple[np.ndarray, np.ndarray]] = {}
        self._shape_lists = getattr(beam, "point_shapes", None) or self._listed_shapes

    # -- state ---------------------------------------------------------------------
    @property
    def q(self) -> np.ndarray:
        return self._X[0 * self._m:1 * self._m].copy()

    @q.setter
    def q(self, value) -> None:
        self._set_part(0, value)

    @property
    def q_rate(self) -> np.ndarray:
        return self._X[1 * self._m:2 * self._m].copy()

    @q_rate.setter
    def q_rate(self, value) -> None:
        self._set_part(1, value)

    @property
    def q_acc(self) -> np.ndarray:
        return self._X[2 * self._m:3 * self._m].copy()

    @q_acc.setter
    def q_acc(self, value) -> None:
        self._set_part(2, value)

    def _set_part(self, i: int, value) -> None:
        m = self._m
        X = self._X.copy()
        X[i * m:(i + 1) * m] = value
        self._X = X

    def get_state(self) -> dict:
        return {"t": self.t, "x": self._X}  # never changed in place: shared, not copied

    def set_state(self, state: dict) -> None:
        self.t = float(state["t"])
        if "x" in state:
            self._X = np.asarray(state["x"], dtype=float)
        else:
            self._X = np.concatenate([np.asarray(state[k], dtype=float)
                                      for k in ("q", "q_rate", "q_acc")])

    # -- shapes --------------------------------------------------------------------
    def _listed_shapes(self, x: float) -> tuple[list[float], list[float], list[float]]:
        phi, dphi, ddphi = self.beam.shapes(x)
        return phi.tolist(), dphi.tolist(), ddphi.tolist()

    def _shapes(self, x: float) -> tuple:
        """``S = [phi_k; phi_k'; phi_k'']`` at ``x`` (a (3, m) array), ``S[:2]``, and
        ``phi_k`` and ``phi_k'`` as lists, kept for reuse (and never changed).

        A step's load and the kinematics handed back are at the same contact
        point, as are the iterations of an implicit master's step, and the sensor
        never moves: each shape is evaluated once. (The per-step paths look the
        cache up themselves and call :meth:`_new_shapes` on a miss.)
        """
        return self._shape_cache.get(x) or self._new_shapes(x)

    def _new_shapes(self, x: float) -> tuple:
        # Room for the points of a step of many contacts and of its iterations.
        if len(self._shape_cache) > 64:
            self._shape_cache.clear()
        phi, dphi, ddphi = self._shape_lists(x)
        S = np.array((phi, dphi, ddphi))
        entry = self._shape_cache[x] = (S, S[:2], phi, dphi)
        return entry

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

    # -- loads ---------------------------------------------------------------------
    def _contact_load(self, contacts) -> list[float] | None:
        """The generalized force of :class:`ContactLoad` objects; None if none is loaded."""
        return self._flat_load([v for c in contacts for v in (c.x, c.v, c.Fz, c.My)])

    def _flat_load(self, loads) -> list[float] | None:
        """The generalized force of the flat loads ``[x_1, v_1, Fz_1, My_1, x_2, ..]``
        (None if none is loaded): from zero, each loaded contact's
        ``Fz phi_k(x) + My phi_k'(x)`` taken off in turn, numpy's bits in floats."""
        Q = None
        cache = self._shape_cache
        for j in range(0, len(loads), 4):
            Fz, My = loads[j + 2], loads[j + 3]
            if Fz != 0.0 or My != 0.0:
                x = loads[j]
                _, _, phi, dphi = cache.get(x) or self._new_shapes(x)
                Q = [Qk - (Fz * p + My * d)
                     for Qk, p, d in zip(Q or self._no_load, phi, dphi, strict=True)]
        return Q

    def load(self, contacts) -> np.ndarray:
        """``Q_k = -(Fz phi_k(x) + My phi_k'(x))`` summed over the contacts (a list of
        :class:`ContactLoad` or a :class:`ContactSet`)."""
        if isinstance(contacts, ContactSet):
            values = contacts.values
            # [Fz_1..Fz_K, My_1..My_K] against [phi; phi'] of every contact: one product.
            return -(values[2:].reshape(-1) @ self._set_shapes(values[0])[1])
        return np.array(self._contact_load(contacts) or self._no_load)

    # -- time stepping -------------------------------------------------------------
    def initialize(self, contacts=()) -> None:
        """At rest and undeformed, with the accelerations the initial loads give."""
        if isinstance(contacts, ContactSet):
            self._start(self.load(contacts).tolist())
        else:
            self._start(self._contact_load(contacts))

    def initialize_flat(self, loads) -> None:
        """:meth:`initialize` under the flat loads of :meth:`step_flat`."""
        self._start(self._flat_load(loads))

    def _start(self, Q: list[float] | None) -> None:
        self.t = 0.0
        acc = [Qk / M for Qk, M in zip(Q or self._no_load, self.beam.modal_mass.tolist(),
                                       strict=True)]
        self._X = np.array([*self._no_load, *self._no_load, *acc])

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
        self._B_rows = self._B.sum(axis=1).tolist()
        self._dt = dt

    def _advance(self, dt: float, Q) -> None:
        """One step under the step-end generalized force ``Q`` (None: no load)."""
        if dt != self._dt:
            self._transition(dt)
        X = self._T.dot(self._X)
        if Q is not None:
            X += self._B.dot(Q)
        self._X = X
        self.t += dt

    def step(self, dt: float, contacts) -> None:
        """One step under the step-end loads (a list of :class:`ContactLoad` or a
        :class:`ContactSet`)."""
        if isinstance(contacts, ContactSet):
            self._advance(dt, self.load(contacts))
        else:
            self._advance(dt, self._contact_load(contacts))

    def step_flat(self, dt: float, loads) -> None:
        """:meth:`step` under the loads of K contacts as one flat sequence
        ``[x_1, v_1, Fz_1, My_1, x_2, ...]`` (the Bridge FMU's inputs, in its order)."""
        self._advance(dt, self._flat_load(loads))

    def respond(self, dt: float | None, loads, sensor_x: float | None) -> list[float]:
        """:meth:`step_flat` (unless ``dt`` is None), then ``w``, ``slope``, ``w_rate``,
        ``slope_rate`` at each contact of the flat loads, one contact after the other,
        and (``sensor_x`` given) the deflection, velocity and acceleration at the fixed
        point ``sensor_x``: the Bridge FMU's doStep, its inputs in and its outputs out.

        :meth:`kinematics` and :meth:`sensor` are this, which is one body rather than
        calls to them: a Python call costs about what the arithmetic of a few modes
        does.
        """
        cache, new = self._shape_cache, self._new_shapes
        if dt is not None:
            Q = None  # _flat_load, inline: one call less per step
            for j in range(0, len(loads), 4):
                Fz, My = loads[j + 2], loads[j + 3]
                if Fz != 0.0 or My != 0.0:
                    x = loads[j]
                    _, _, phi, dphi = cache.get(x) or new(x)
                    Q = [Qk - (Fz * p + My * d)
                         for Qk, p, d in zip(Q or self._no_load, phi, dphi, strict=True)]
            if dt != self._dt:
                self._transition(dt)
            values = self._T.dot(self._X).tolist()
            if Q is not None:
                # + B Q: B has one number per row, so B Q is those numbers times Q.
                values = [v + b * Qk for v, b, Qk in zip(values, self._B_rows, Q * 3,
                                                         strict=True)]
            self._X = X = np.array(values)
            self.t += dt
        else:
            X = self._X
            values = None
        m = self._m
        q, q_rate = X[:m], X[m:2 * m]
        at_q, at_q_rate = self._at_q, self._at_q_rate  # the products' outputs, reused
        out: list[float] = []
        for j in range(0, len(loads), 4):
            x = loads[j]
            S, first, _, _ = cache.get(x) or new(x)
            w, slope, curvature = S.dot(q, at_q).tolist()
            w_q_rate, slope_q_rate = first.dot(q_rate, at_q_rate).tolist()
            # The rates with their convective parts v w' and v w''.
            speed = loads[j + 1]
            out += (w, slope, w_q_rate + speed * slope, slope_q_rate + speed * curvature)
        if sensor_x is not None:
            phi = (cache.get(sensor_x) or new(sensor_x))[2]
            values = values or X.tolist()
            # The sums in turn, as numpy's dot (OpenBLAS) takes them up to 15 terms: the
            # same bits for the usual few modes, within an ulp beyond.
            w = w_rate = w_acc = 0.0
            for p, q_k, v_k, a_k in zip(phi, values[:m], values[m:2 * m], values[2 * m:],
                                        strict=True):
                w += p * q_k
                w_rate += p * v_k
                w_acc += p * a_k
            out += (w, w_rate, w_acc)
        return out

    # -- kinematics ----------------------------------------------------------------
    def kinematics(self, x: float, speed: float) -> PointKinematics:
        """``ModalBeam.point_kinematics`` at the current state, with cached shapes."""
        return PointKinematics(*self.respond(None, (x, speed, 0.0, 0.0), None))

    def contact_kinematics(self, contacts: ContactSet) -> list[float]:
        """``kinematics`` of every contact of the set, as one list by rows: the K
        deflections, the K slopes, then their K total rates each (``w_rate``,
        ``slope_rate``). Two products; the few sums in Python, which beats numpy
        calls on arrays this small."""
        x, v = contacts.values[:2]
        shapes, first = self._set_shapes(x)
        n = len(x)
        X, m = self._X, self._m
        at_q = shapes.dot(X[:m]).tolist()  # w, slope and curvature of every contact
        rates = first.dot(X[m:2 * m]).tolist()  # phi q' and phi' q' of every contact
        speeds = v.tolist() * 2
        # The rates with their convective parts v w' and v w''.
        return at_q[:2 * n] + [r + u * s for r, u, s in zip(rates, speeds, at_q[n:],
                                                                 strict=True)]

    def sensor(self, x: float) -> tuple[float, float, float]:
        """Deflection, velocity and acceleration at the fixed point ``x``."""
        w, w_rate, w_acc = self.respond(None, (), x)
        return w, w_rate, w_acc
