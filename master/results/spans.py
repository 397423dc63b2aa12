"""Results of a continuous deck per span, and its support reactions (MODEL.md
section 13): what ``summary.json`` reports beside the sensor's DAF.

The bridge is linear, and the solvers record every contact's load (``x``,
``Fz_bridge``, ``My``, held as step-end values): replaying the same Newmark steps
of the deck's modes under those loads gives back its modal coordinates at every
time point (to the solver's tolerance: the sensor's column is the check). From them
the deflection at each span's midspan, and, for a deck with an FE model, the
reactions ``R_s = (M u'' + K u)_s - F_s`` with ``u`` by the mode-acceleration method
(the static solve of the loads, less the modes' inertia and damping), so that a few
modes give the static reactions exactly (Rayleigh damping adds ``(C u')_s``; modal
damping has no nodal matrix and adds nothing). The static
reference of a DAF is the largest deflection of the same loads moving
quasi-statically, with the deck's own influence line: the FE model's static solve
(by Maxwell's reciprocity, one solve per point of interest), or the modal sum
``sum_k phi_k(s) phi_k(x) / K_k`` for modes from a file.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np

from cbv_cosim.bridge.beam import BridgeModes, ContactLoad
from cbv_cosim.bridge.beams import make_beam
from cbv_cosim.bridge.continuous import hermite_basis
from cbv_cosim.scenario import Scenario
from cbv_cosim.system import BRIDGE_MODEL, model_parameters

Influence = Callable[[np.ndarray], np.ndarray]


def deck_beam(scenario: Scenario):
    """The beam the run's Bridge FMU (and the monolithic solver) built."""
    return make_beam(model_parameters(BRIDGE_MODEL, scenario))[0]


def is_continuous(scenario: Scenario) -> bool:
    """A deck of several spans (per-span results and reactions are reported)."""
    return len(scenario.bridge.span_lengths) > 1


def influence(beam, s: float) -> Influence:
    """``x -> G(s, x)``: the static deflection at ``s`` (positive downwards) under a unit
    downward load at ``x`` on the deck (the simply supported span's closed form is
    ``data.influence_deflection``)."""
    fe = getattr(beam, "fe", None)
    if fe is not None:
        # Maxwell: the deflection at s under a load at x is that at x under a load at s.
        u = fe.static_deflection(fe.load_vector(s, 1.0, 0.0))
        nodes = fe.nodes

        def line(x):
            x = np.asarray(x, dtype=float)
            i = np.clip(np.searchsorted(nodes, x, side="right") - 1, 0, len(nodes) - 2)
            h = nodes[i + 1] - nodes[i]
            N, _ = hermite_basis((x - nodes[i]) / h, h)  # (4, n), h per point
            element = np.stack([u[2 * i + k] for k in range(4)])
            return -(N * element).sum(axis=0)

        return line
    phi_s = beam.shapes(s)[0] / beam.modal_stiffness
    return lambda x: beam.shapes(np.asarray(x, dtype=float))[0] @ phi_s


def quasi_static(results, line: Influence) -> np.ndarray:
    """``sum_k W_k G(s, x_k(t))`` at the ``t`` column (a load counts while on the deck)."""
    L = results.scenario.bridge.length
    x = results.contact_positions()
    weights = np.array([c.static_load for c in results.contacts])
    on = (x >= 0.0) & (x <= L)
    g = line(np.clip(x, 0.0, L).ravel()).reshape(x.shape)
    return (weights[:, None] * np.where(on, g, 0.0)).sum(axis=0)


def replay(results, beam) -> tuple[np.ndarray, np.ndarray, np.ndarray, list]:
    """The deck's modal coordinates ``q``, ``q'``, ``q''`` at every time point (samples,
    modes), replayed under the recorded loads, and the loads of each time point."""
    t = np.asarray(results.columns["t"], dtype=float)
    contacts = results.contacts
    x = [np.asarray(results[c.column("x")], dtype=float) for c in contacts]
    Fz = [np.asarray(results[c.column("Fz_bridge")], dtype=float) for c in contacts]
    My = [np.asarray(results[c.column("My")], dtype=float) for c in contacts]
    V = [c.spec.vehicle.velocity for c in contacts]

    def loads(n: int) -> list[ContactLoad]:
        return [ContactLoad(x=float(xk[n]), v=v, Fz=float(f[n]), My=float(m[n]))
                for xk, f, m, v in zip(x, Fz, My, V, strict=True)]

    modes = BridgeModes(beam)
    m = beam.n_modes
    q, q_rate, q_acc = (np.zeros((t.size, m)) for _ in range(3))
    history = [loads(0)]
    modes.initialize(history[0])
    q_acc[0] = modes.q_acc
    dt = results.scenario.simulation.dt
    for n in range(1, t.size):
        history.append(loads(n))
        modes.step(dt, history[-1])
        q[n], q_rate[n], q_acc[n] = modes.q, modes.q_rate, modes.q_acc
    return q, q_rate, q_acc, history


def _extrema(values: np.ndarray) -> dict[str, float]:
    return {"min": float(np.min(values)), "max": float(np.max(values))}


def span_summary(results) -> dict[str, Any] | None:
    """``summary.json``'s ``spans`` (each span's midspan deflection extremes, static
    reference and DAF) and ``reactions`` (each support's extremes, FE decks only), or
    None for a single span."""
    scenario = results.scenario
    if not is_continuous(scenario):
        return None
    beam = deck_beam(scenario)
    q, q_rate, q_acc, history = replay(results, beam)
    supports = list(scenario.bridge.supports)
    spans = []
    for j, (a, b) in enumerate(zip(supports[:-1], supports[1:], strict=True), start=1):
        mid = 0.5 * (a + b)
        w = q @ beam.shapes(mid)[0]
        reference = float(np.max(quasi_static(results, influence(beam, mid))))
        peak = float(np.max(np.abs(w)))
        spans.append({"span": j, "from": a, "to": b, "midspan": mid, "w": _extrema(w),
                      "static_reference": reference,
                      "daf": peak / reference if reference > 0.0 else None})
    return {"spans": spans, "reactions": _reactions(scenario, beam, q, q_rate, q_acc,
                                                     history, supports)}


def reactions(results) -> tuple[np.ndarray, np.ndarray] | None:
    """The supports' positions and their reactions at every time point (samples,
    supports), up positive; None without an FE model (modes from a file)."""
    beam = deck_beam(results.scenario)
    if getattr(beam, "fe", None) is None:
        return None
    q, q_rate, q_acc, history = replay(results, beam)
    return _reaction_history(results.scenario, beam, q, q_rate, q_acc, history)


def _reactions(scenario, beam, q, q_rate, q_acc, history, supports) -> list | None:
    fe = getattr(beam, "fe", None)
    if fe is None:
        return None  # modes from a file: no FE model, no reaction (MODEL.md section 13)
    x, R = _reaction_history(scenario, beam, q, q_rate, q_acc, history)
    return [{"x": float(xs), **_extrema(R[:, k])} for k, xs in enumerate(x)]


def _reaction_history(scenario, beam, q, q_rate, q_acc, history):
    """Each support's reaction by the mode-acceleration method: the static
    reaction of the loads from the full FE stiffness, plus the inertia (and damping)
    of the modes used; the truncated modal expansion of ``K u`` alone converges slowly
    at a support, the static part carries what the modes left out."""
    fe = beam.fe
    Phi, s, f = fe.modes, fe.support_dofs, fe.free
    K, M = fe.K, fe.M
    # Static: R = K_sf K_ff^-1 F_f - F_s for the nodal load F (zero displacement at s).
    T = np.zeros((len(s), K.shape[0]))
    T[:, f] = np.linalg.solve(K[np.ix_(f, f)], K[np.ix_(f, s)]).T
    T[np.arange(len(s)), s] = -1.0
    F = np.array([sum(fe.load_vector(c.x, c.Fz, c.My) for c in loads) for loads in history])
    R = F @ T.T
    # Dynamic: u = u_static - Phi y, y_k = (m_k q_k'' + c_k q_k') / k_k; R += K_s u + M_s u''.
    y = (q_acc * beam.modal_mass + q_rate * beam.modal_damping) / beam.modal_stiffness
    R += q_acc @ (M[s] @ Phi).T - y @ (K[s] @ Phi).T
    rayleigh = scenario.bridge.rayleigh
    if rayleigh is not None:  # a nodal damping matrix: its force at the supports
        alpha, beta = rayleigh
        R += q_rate @ ((alpha * M[s] + beta * K[s]) @ Phi).T
    return fe.nodes[s // 2], R


__all__ = ["deck_beam", "influence", "is_continuous", "quasi_static", "reactions", "replay",
           "span_summary"]
