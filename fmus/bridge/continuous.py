"""Continuous beams and modes from a file (MODEL.md section 13).

The bridge stays modal: what this module gives is the modes of a deck of several
pinned spans with piecewise constant ``EI`` and ``mu``, by a finite-element
eigen-analysis (Hermite beam elements), or read from a CSV file that any FE
program can export. Both are held as piecewise cubics, behind the interface of
:class:`~.beam.ModalBeam` (``n_modes``, ``length``, ``modal_mass``,
``modal_damping``, ``modal_stiffness``, ``omega``, ``frequencies_hz``,
``shapes``), so that :class:`~.beam.BridgeModes`, the Bridge FMU and the
monolithic solver use them unchanged. numpy only: the FMU needs nothing else.
"""

from __future__ import annotations

import math
from bisect import bisect_right
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from ..common.errors import ModelError
from .beam import PointKinematics

# Mesh refinement (MODEL.md section 13): the mesh starts at this many elements per
# span and is halved until every frequency used changes by less than FE_TOLERANCE.
FE_START_ELEMENTS = 8
FE_TOLERANCE = 1e-6
FE_MAX_DOFS = 6000  # a mesh beyond this means the modes asked for cannot converge here
# Relative tolerance on a deck length that two sources give (spans and length,
# spans and a modes file's last x).
LENGTH_TOLERANCE = 1e-9
# A modes file's first x must be 0 and its last the deck length within this (m per m).
FILE_END_TOLERANCE = 1e-6
MIN_FILE_ROWS = 4  # a cubic needs four samples


# -- the deck ---------------------------------------------------------------------------

@dataclass(frozen=True)
class Deck:
    """Spans end to end, pinned at ``supports``; ``EI`` and ``mu`` piecewise constant
    on the ``segments`` ``(x_end, EI, mu)`` (the last ends at the deck's end)."""

    spans: tuple[float, ...]
    segments: tuple[tuple[float, float, float], ...]

    @property
    def length(self) -> float:
        return float(sum(self.spans))

    @property
    def supports(self) -> np.ndarray:
        return np.concatenate(([0.0], np.cumsum(self.spans)))

    @classmethod
    def uniform(cls, spans, EI: float, mu: float) -> Deck:
        spans = tuple(float(s) for s in spans)
        return cls(spans, ((float(sum(spans)), float(EI), float(mu)),))

    def breakpoints(self) -> np.ndarray:
        """Supports and segment ends, sorted: every one is a node of the mesh."""
        points = np.unique(np.concatenate((self.supports,
                                           [s[0] for s in self.segments[:-1]])))
        # A segment end at a support up to rounding is that support: no sliver element.
        kept = [points[0]]
        for x in points[1:]:
            if x - kept[-1] > LENGTH_TOLERANCE * self.length:
                kept.append(x)
        kept[-1] = points[-1]
        return np.array(kept)

    def section(self, x) -> tuple[np.ndarray, np.ndarray]:
        """``EI`` and ``mu`` at ``x`` (an element's midpoint)."""
        ends = np.array([s[0] for s in self.segments])
        i = np.minimum(np.searchsorted(ends, x), len(ends) - 1)
        table = np.array([s[1:] for s in self.segments])
        return table[i, 0], table[i, 1]


def check_deck(spans, segments, name_spans: str = "spans",
               name_segments: str = "segments") -> Deck:
    """A :class:`Deck`, or a :class:`ModelError` naming the bad value."""
    spans = tuple(spans)
    if not spans:
        raise ModelError(f"{name_spans} is empty: give the span lengths in m")
    for j, s in enumerate(spans, start=1):
        if not (math.isfinite(s) and s > 0):
            raise ModelError(f"{name_spans}: span {j} = {s!r} m must be > 0")
    deck = Deck(spans, tuple(tuple(map(float, s)) for s in segments))
    L = deck.length
    last = 0.0
    for j, (x_end, EI, mu) in enumerate(deck.segments, start=1):
        where = f"{name_segments}: segment {j}"
        if not (math.isfinite(x_end) and x_end > last):
            raise ModelError(f"{where} ends at x = {x_end!r} m, which must be > {last:g} m "
                             "(segments in increasing x)")
        for what, value in (("EI", EI), ("mu", mu)):
            if not (math.isfinite(value) and value > 0):
                raise ModelError(f"{where}: {what} = {value!r} must be > 0")
        last = x_end
    if abs(last - L) > LENGTH_TOLERANCE * L:
        raise ModelError(f"{name_segments}: the last segment ends at x = {last:g} m, not at "
                         f"the deck's end {L:g} m")
    # The last segment ends exactly at the deck's end, whatever its rounding.
    deck = Deck(spans, (*deck.segments[:-1], (L, *deck.segments[-1][1:])))
    return deck


# -- finite elements --------------------------------------------------------------------

def element_matrices(h: np.ndarray, EI: np.ndarray, mu: np.ndarray
                     ) -> tuple[np.ndarray, np.ndarray]:
    """Hermite beam elements' stiffness and consistent mass, ``(n, 4, 4)`` each, DOFs
    ``(w_1, theta_1, w_2, theta_2)``."""
    h = h[:, None, None]
    k = np.array([[12, 6, -12, 6], [6, 4, -6, 2], [-12, -6, 12, -6], [6, 2, -6, 4]], float)
    m = np.array([[156, 22, 54, -13], [22, 4, 13, -3], [54, 13, 156, -22],
                  [-13, -3, -22, 4]], float)
    # Powers of h: w rows/columns carry h^0, theta ones h^1.
    p = np.array([0, 1, 0, 1])
    hp = h ** (p[:, None] + p[None, :])
    K = EI[:, None, None] / h**3 * k * hp
    M = mu[:, None, None] * h / 420.0 * m * hp
    return K, M


@dataclass(frozen=True)
class FEModel:
    """The beam's FE model and its lowest modes, scaled as MODEL.md section 13 says.

    ``nodes`` (N,); ``K``, ``M`` the full ``(2N, 2N)`` matrices (DOFs ``w_i, theta_i``
    in node order, supports included); ``free`` the unconstrained DOFs; ``modes``
    ``(2N, m)`` the nodal ``w, theta`` of each mode (zero ``w`` at the supports);
    ``omega`` (m,), ``modal_mass`` (m,) for the modes as scaled; ``support_dofs``
    the ``w`` DOF of every support."""

    deck: Deck
    nodes: np.ndarray
    K: np.ndarray
    M: np.ndarray
    free: np.ndarray
    support_dofs: np.ndarray
    modes: np.ndarray
    omega: np.ndarray
    modal_mass: np.ndarray

    def load_vector(self, x: float, Fz: float, My: float) -> np.ndarray:
        """Consistent nodal load (up positive) of a force ``Fz`` (down) and a moment
        ``My`` at ``x``: ``-(Fz N(x) + My N'(x))``, zero off the deck."""
        F = np.zeros(2 * len(self.nodes))
        if not 0.0 <= x <= self.nodes[-1]:
            return F
        i = min(max(int(np.searchsorted(self.nodes, x, side="right")) - 1, 0),
                len(self.nodes) - 2)
        h = self.nodes[i + 1] - self.nodes[i]
        N, dN = hermite_basis((x - self.nodes[i]) / h, h)
        F[2 * i:2 * i + 4] = -(Fz * N + My * dN)
        return F

    def static_deflection(self, F: np.ndarray) -> np.ndarray:
        """Nodal displacements under the nodal load ``F`` (the static solve)."""
        u = np.zeros(len(F))
        f = self.free
        u[f] = np.linalg.solve(self.K[np.ix_(f, f)], F[f])
        return u


def hermite_basis(s, h: float) -> tuple[np.ndarray, np.ndarray]:
    """Hermite shape functions and their x-derivatives at ``s = (x - x_i)/h``."""
    N = np.array([1 - 3 * s**2 + 2 * s**3, h * (s - 2 * s**2 + s**3),
                  3 * s**2 - 2 * s**3, h * (-s**2 + s**3)])
    dN = np.array([-6 * s + 6 * s**2, h * (1 - 4 * s + 3 * s**2),
                   6 * s - 6 * s**2, h * (-2 * s + 3 * s**2)]) / h
    return N, dN


def mesh(deck: Deck, h: float) -> np.ndarray:
    """Nodes at every breakpoint, each interval between them in equal elements no
    longer than ``h``."""
    points = deck.breakpoints()
    parts = []
    for a, b in zip(points[:-1], points[1:], strict=True):
        n = max(1, math.ceil((b - a) / h - 1e-9))
        parts.append(a + (b - a) * np.arange(n) / n)
    return np.concatenate((*parts, points[-1:]))


def assemble(deck: Deck, nodes: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The full stiffness and mass matrices of the mesh ``nodes``."""
    h = np.diff(nodes)
    EI, mu = deck.section(0.5 * (nodes[:-1] + nodes[1:]))
    Ke, Me = element_matrices(h, EI, mu)
    n = 2 * len(nodes)
    dofs = 2 * np.arange(len(h))[:, None] + np.arange(4)[None, :]
    rows = np.broadcast_to(dofs[:, :, None], Ke.shape)
    cols = np.broadcast_to(dofs[:, None, :], Ke.shape)
    K, M = np.zeros((n, n)), np.zeros((n, n))
    np.add.at(K, (rows, cols), Ke)
    np.add.at(M, (rows, cols), Me)
    return K, M


def generalized_eigh(K: np.ndarray, M: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``K Phi = M Phi diag(lam)``, ``Phi^T M Phi = 1``, eigenvalues ascending.

    Solved as the symmetric problem of ``M Phi = K Phi diag(1/lam)``: Cholesky
    ``K = R R^T``, then ``eigh(R^-1 M R^-T)`` (what ``scipy.linalg.eigh(M, K)`` does,
    in numpy). With ``K`` factored rather than ``M`` the lowest modes are the largest
    eigenvalues, found to the rounding of the largest: their relative error is that of
    a double, where factoring ``M`` would leave ``eps lam_max / lam`` (1e-6 and more
    for the first mode of a mesh of a few hundred elements).
    """
    R_inv = np.linalg.inv(np.linalg.cholesky(K))
    A = R_inv @ M @ R_inv.T
    inv_lam, Y = np.linalg.eigh(0.5 * (A + A.T))
    inv_lam, Y = inv_lam[::-1], Y[:, ::-1]
    Phi = (R_inv.T @ Y) / np.sqrt(inv_lam)  # Phi^T M Phi = Y^T A Y / inv_lam = 1
    return 1.0 / inv_lam, Phi


def fe_modes(deck: Deck, n_modes: int, elements_per_span: int | None = None) -> FEModel:
    """The lowest ``n_modes`` modes of the deck, converged (MODEL.md section 13), or on
    a mesh of ``elements_per_span`` elements per shortest span as given (then
    ``n_modes`` may be every mode of that mesh)."""
    h_start = min(deck.spans) / (elements_per_span or FE_START_ELEMENTS)
    previous = None
    h = h_start
    while True:
        nodes = mesh(deck, h)
        K, M = assemble(deck, nodes)
        on_support = np.isin(nodes, deck.supports)
        support_dofs = 2 * np.flatnonzero(on_support)
        free = np.setdiff1d(np.arange(2 * len(nodes)), support_dofs)
        if len(free) > FE_MAX_DOFS:
            raise ModelError(
                f"the modes of the bridge do not converge to {FE_TOLERANCE:g} within "
                f"{FE_MAX_DOFS} degrees of freedom (n_modes = {n_modes} too many?)")
        if len(free) >= n_modes:
            lam, Phi = generalized_eigh(K[np.ix_(free, free)], M[np.ix_(free, free)])
            omega = np.sqrt(np.maximum(lam[:n_modes], 0.0))
            if elements_per_span is not None:
                break
            if previous is not None and np.all(np.abs(omega - previous)
                                               <= FE_TOLERANCE * omega):
                break
            previous = omega
        elif elements_per_span is not None:
            raise ModelError(f"n_modes = {n_modes} is more than the {len(free)} modes of "
                             f"a mesh of {elements_per_span} elements per span")
        h *= 0.5
    modes = np.zeros((2 * len(nodes), n_modes))
    modes[free] = Phi[:, :n_modes]
    modes, scale = _scaled(modes, modes[0::2])
    return FEModel(deck, nodes, K, M, free, support_dofs, modes, omega, 1.0 / scale**2)


def _scaled(values: np.ndarray, deflections: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """``values / c`` per mode with ``c`` the largest ``|deflection|``, signed so that the
    first deflection above 1e-3 of it is positive (MODEL.md section 13); and ``|c|``."""
    peak = np.abs(deflections).max(axis=0)
    if not np.all(peak > 0) or not np.all(np.isfinite(peak)):
        raise ModelError("a mode shape is zero or not finite everywhere")
    first = np.argmax(np.abs(deflections) > 1e-3 * peak, axis=0)
    sign = np.sign(deflections[first, np.arange(deflections.shape[1])])
    return values * (sign / peak), peak


# -- piecewise cubic shapes ---------------------------------------------------------------

def hermite_cubics(nodes: np.ndarray, w: np.ndarray, theta: np.ndarray) -> np.ndarray:
    """Power-basis coefficients ``(n_elements, 4, m)`` of each element's Hermite cubic
    ``phi = c0 + c1 s + c2 s^2 + c3 s^3``, ``s = x - x_i``, from nodal ``w``, ``theta``."""
    h = np.diff(nodes)[:, None]
    w1, w2, t1, t2 = w[:-1], w[1:], theta[:-1], theta[1:]
    slope = (w2 - w1) / h
    c2 = (3.0 * slope - 2.0 * t1 - t2) / h
    c3 = (t1 + t2 - 2.0 * slope) / (h * h)
    return np.stack((w1, t1, c2, c3), axis=1)


def natural_spline(x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Coefficients ``(n - 1, 4, m)`` of the natural cubic spline through ``(x, y)``
    (``y`` ``(n, m)``): ``C2``, zero second derivative at both ends."""
    n = len(x)
    h = np.diff(x)
    # Second derivatives S_1..S_{n-2} (S_0 = S_{n-1} = 0): a tridiagonal system, by Thomas.
    d = np.diff(y, axis=0) / h[:, None]
    rhs = 6.0 * (d[1:] - d[:-1])
    diag = 2.0 * (h[:-1] + h[1:])
    S = np.zeros_like(y, dtype=float)
    if n > 2:
        c = np.zeros(n - 2)
        r = np.zeros_like(rhs)
        c[0], r[0] = h[1] / diag[0], rhs[0] / diag[0]
        for i in range(1, n - 2):
            denom = diag[i] - h[i] * c[i - 1]
            c[i] = h[i + 1] / denom
            r[i] = (rhs[i] - h[i] * r[i - 1]) / denom
        S[n - 2] = r[-1]
        for i in range(n - 4, -1, -1):
            S[i + 1] = r[i] - c[i] * S[i + 2]
    hh = h[:, None]
    c1 = d - hh * (2.0 * S[:-1] + S[1:]) / 6.0
    return np.stack((y[:-1], c1, 0.5 * S[:-1], (S[1:] - S[:-1]) / (6.0 * hh)), axis=1)


class PiecewiseModalBeam:
    """Modes held as piecewise cubics on ``breaks``, with their frequencies, modal
    masses and damping ratios: :class:`~.beam.ModalBeam`'s interface.

    ``shapes(x)`` locates the piece (``bisect`` for a scalar, ``searchsorted`` for an
    array) and evaluates ``phi``, ``phi'``, ``phi''`` of every mode as one product of
    ``(1, s, s^2, s^3)`` with the piece's ``(4, 3m)`` table. The first and last pieces
    go on beyond the deck's ends (MODEL.md sections 8 and 13).
    """

    def __init__(self, breaks, coefficients, omega, modal_mass, damping_ratios,
                 fe: FEModel | None = None, spans: tuple[float, ...] | None = None):
        breaks = np.asarray(breaks, dtype=float)
        c = np.asarray(coefficients, dtype=float)  # (pieces, 4, m)
        self.n_modes = m = c.shape[2]
        self.length = float(breaks[-1] - breaks[0])
        self.omega = np.asarray(omega, dtype=float).copy()
        self.modal_mass = np.asarray(modal_mass, dtype=float).copy()
        self.damping_ratios = np.asarray(damping_ratios, dtype=float).copy()
        self.modal_damping = 2.0 * self.damping_ratios * self.omega * self.modal_mass
        self.modal_stiffness = self.omega**2 * self.modal_mass
        self.fe = fe
        self.spans = tuple(spans) if spans is not None else (self.length,)
        self._breaks = breaks
        self._break_list = breaks[1:-1].tolist()
        self._break_starts = breaks[:-1].tolist()
        zero = np.zeros_like(c[:, 0])
        # Rows: the powers 1, s, s^2, s^3; columns: phi, phi', phi'' of every mode.
        table = np.empty((len(c), 4, 3 * m))
        table[:, 0] = np.concatenate((c[:, 0], c[:, 1], 2.0 * c[:, 2]), axis=1)
        table[:, 1] = np.concatenate((c[:, 1], 2.0 * c[:, 2], 6.0 * c[:, 3]), axis=1)
        table[:, 2] = np.concatenate((c[:, 2], 3.0 * c[:, 3], zero), axis=1)
        table[:, 3] = np.concatenate((c[:, 3], zero, zero), axis=1)
        self._table = table

    @property
    def frequencies_hz(self) -> np.ndarray:
        return self.omega / (2.0 * np.pi)

    @property
    def supports(self) -> np.ndarray:
        return self._breaks[0] + np.concatenate(([0.0], np.cumsum(self.spans)))

    def shapes(self, x) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``phi_k``, ``phi_k'``, ``phi_k''`` at ``x`` (scalar: shape (m,); array: (n, m))."""
        m = self.n_modes
        if np.ndim(x) == 0:
            x = float(x)
            i = bisect_right(self._break_list, x)  # the piece, 0 .. pieces - 1
            s = x - self._breaks[i]
            row = np.array((1.0, s, s * s, s * s * s)) @ self._table[i]
            return row[:m], row[m:2 * m], row[2 * m:]
        x = np.asarray(x, dtype=float)
        i = np.searchsorted(self._breaks[1:-1], x, side="right")
        s = x - self._breaks[i]
        powers = np.stack((np.ones_like(s), s, s * s, s * s * s), axis=-1)
        out = np.einsum("...j,...jk->...k", powers, self._table[i])
        return out[..., :m], out[..., m:2 * m], out[..., 2 * m:]

    def point_shapes(self, x: float) -> tuple[list[float], list[float], list[float]]:
        """:meth:`shapes` at one point as three lists (the same arithmetic)."""
        m = self.n_modes
        i = bisect_right(self._break_list, x)
        s = x - self._break_starts[i]
        row = (np.array((1.0, s, s * s, s * s * s)) @ self._table[i]).tolist()
        return row[:m], row[m:2 * m], row[2 * m:]

    def point_kinematics(self, x: float, speed: float, q, q_rate) -> PointKinematics:
        """Deflection, slope and their total time rates at a point moving at ``speed``."""
        phi, dphi, ddphi = self.shapes(x)
        return PointKinematics(
            w=float(phi @ q), slope=float(dphi @ q),
            w_rate=float(phi @ q_rate + speed * (dphi @ q)),
            slope_rate=float(dphi @ q_rate + speed * (ddphi @ q)),
        )

    def generalized_force(self, x: float, Fz: float, My: float) -> np.ndarray:
        """``Q_k = -(Fz phi_k(x) + My phi_k'(x))`` of one contact."""
        phi, dphi, _ = self.shapes(x)
        return -(Fz * phi + My * dphi)


def damping_ratios(omega: np.ndarray, ratios=None, rayleigh=None,
                   default: float = 0.0) -> np.ndarray:
    """``zeta_k``: ``ratios`` one per mode, else Rayleigh's ``(alpha, beta)``
    (``zeta_k = alpha/(2 omega_k) + beta omega_k/2``), else ``default`` for every mode."""
    if ratios is not None:
        return np.asarray(ratios, dtype=float)
    if rayleigh is not None:
        alpha, beta = rayleigh
        return alpha / (2.0 * omega) + beta * omega / 2.0
    return np.full(len(omega), float(default))


def fe_beam(deck: Deck, n_modes: int, zeta=0.0, ratios=None, rayleigh=None,
            elements_per_span: int | None = None) -> PiecewiseModalBeam:
    """The deck's modes by finite elements as a :class:`PiecewiseModalBeam`."""
    fe = fe_modes(deck, n_modes, elements_per_span)
    coefficients = hermite_cubics(fe.nodes, fe.modes[0::2], fe.modes[1::2])
    return PiecewiseModalBeam(fe.nodes, coefficients, fe.omega, fe.modal_mass,
                              damping_ratios(fe.omega, ratios, rayleigh, zeta), fe=fe,
                              spans=deck.spans)


# -- modes files ------------------------------------------------------------------------

@dataclass(frozen=True)
class ModeTable:
    """Modes sampled along the deck line: ``x`` (n,), ``phi`` (n, modes), each mode's
    frequency (Hz) and modal mass (kg; 1 for mass-normalised shapes)."""

    x: np.ndarray
    phi: np.ndarray
    frequency_hz: np.ndarray
    modal_mass: np.ndarray
    name: str = ""


FREQUENCY_ROW = "frequency_hz"
MODAL_MASS_ROW = "modal_mass_kg"


def read_modes_file(path: str | Path) -> ModeTable:
    """Read a modes CSV (MODEL.md section 13; the format in fmus/bridge/README.md): a
    header ``x,phi_1,..,phi_n``, a row ``frequency_hz,f_1,..``, optionally a row
    ``modal_mass_kg,M_1,..``, then rows ``x,phi_1(x),..``; ``#`` starts a comment line.
    Errors name the file and the line."""
    name = f"modes file {str(path)!r}"
    try:
        lines = Path(path).read_text(encoding="utf-8").lstrip("\ufeff").splitlines()
    except OSError as exc:
        raise ModelError(f"{name}: cannot be read ({exc.strerror or exc})") from None
    except UnicodeDecodeError:
        raise ModelError(f"{name}: not UTF-8 text; save it as UTF-8 CSV") from None
    rows = [(n, [f.strip() for f in line.split(",")]) for n, line in enumerate(lines, 1)
            if line.strip() and not line.lstrip().startswith("#")]
    if not rows or rows[0][1][0].lower() != "x" or len(rows[0][1]) < 2:
        raise ModelError(f"{name}: the header must be 'x,phi_1,...,phi_n'")
    n_modes = len(rows[0][1]) - 1
    labels: dict[str, np.ndarray] = {}
    data, lines_of = [], []
    for line, fields in rows[1:]:
        if len(fields) != n_modes + 1:
            raise ModelError(f"{name}: line {line} has {len(fields)} fields, the header "
                             f"{n_modes + 1}")
        label = fields[0].lower()
        if label in (FREQUENCY_ROW, MODAL_MASS_ROW):
            if data:
                raise ModelError(f"{name}: line {line}: the {label} row must come before "
                                 "the shape rows")
            values = _numbers(fields[1:], name, line)
            if not np.all(values > 0):
                raise ModelError(f"{name}: line {line}: every {label} must be > 0")
            labels[label] = values
            continue
        data.append(_numbers(fields, name, line))
        lines_of.append(line)
    if FREQUENCY_ROW not in labels:
        raise ModelError(f"{name}: no '{FREQUENCY_ROW}' row (each mode's frequency in Hz)")
    if len(data) < MIN_FILE_ROWS:
        raise ModelError(f"{name}: {len(data)} rows of x and shapes, at least "
                         f"{MIN_FILE_ROWS} needed")
    table = np.array(data)
    x = table[:, 0]
    steps = np.diff(x)
    if not np.all(steps > 0):
        j = int(np.argmax(steps <= 0)) + 1
        raise ModelError(f"{name}: line {lines_of[j]}: x = {x[j]:g} m must be greater than "
                         f"the previous row's {x[j - 1]:g} m")
    mass = labels.get(MODAL_MASS_ROW, np.ones(n_modes))
    return ModeTable(x, table[:, 1:], labels[FREQUENCY_ROW], mass, name)


def _numbers(fields: list[str], name: str, line: int) -> np.ndarray:
    try:
        values = np.array([float(f) for f in fields])
    except ValueError:
        raise ModelError(f"{name}: line {line}: not a number in {','.join(fields)!r}"
                         ) from None
    if not np.all(np.isfinite(values)):
        raise ModelError(f"{name}: line {line}: a value is not finite")
    return values


def write_modes_file(path: str | Path, x, phi, frequency_hz, modal_mass=None) -> None:
    """Write a modes CSV that :func:`read_modes_file` reads back bit for bit."""
    phi = np.asarray(phi, dtype=float)
    n = phi.shape[1]
    lines = ["x," + ",".join(f"phi_{k}" for k in range(1, n + 1)),
             FREQUENCY_ROW + "," + ",".join(repr(float(f)) for f in frequency_hz)]
    if modal_mass is not None:
        lines.append(MODAL_MASS_ROW + "," + ",".join(repr(float(m)) for m in modal_mass))
    lines += [",".join(repr(float(v)) for v in (xi, *row)) for xi, row in zip(x, phi,
                                                                               strict=True)]
    Path(path).write_text("\n".join(lines) + "\n", encoding="utf-8")


def file_beam(table: ModeTable, n_modes: int, length: float, zeta=0.0, ratios=None,
              rayleigh=None, spans: tuple[float, ...] | None = None) -> PiecewiseModalBeam:
    """The first ``n_modes`` modes of ``table`` on a deck of ``length``, by natural
    cubic splines, as a :class:`PiecewiseModalBeam`."""
    name = table.name or "modes file"
    if table.phi.shape[1] < n_modes:
        raise ModelError(f"{name}: {table.phi.shape[1]} modes, n_modes = {n_modes} asked for")
    x = table.x
    if abs(x[0]) > FILE_END_TOLERANCE * length or \
            abs(x[-1] - length) > FILE_END_TOLERANCE * length:
        raise ModelError(f"{name}: x runs from {x[0]:g} to {x[-1]:g} m, the deck from 0 to "
                         f"{length:g} m")
    phi, scale = _scaled(table.phi[:, :n_modes], table.phi[:, :n_modes])
    omega = 2.0 * np.pi * table.frequency_hz[:n_modes]
    modal_mass = table.modal_mass[:n_modes] / scale**2
    breaks = x.copy()
    breaks[0], breaks[-1] = 0.0, length  # the deck's own ends, whatever the rounding
    return PiecewiseModalBeam(breaks, natural_spline(breaks, phi), omega, modal_mass,
                              damping_ratios(omega, ratios, rayleigh, zeta), spans=spans)
