"""The modal beam against closed forms (MODEL.md sections 2 and 11)."""

from __future__ import annotations

import numpy as np
import pytest

from cbv_cosim.bridge.beam import BridgeModes, ContactLoad, ModalBeam

G = 9.81
WEIGHT = (4.8e4 + 1.2e4) * G  # the paper's quarter car, (m_v + m_t) g


def five_mode_midspan(P: float, beam: ModalBeam) -> float:
    """``2 P L^3 / (pi^4 EI) (1 + 3^-4 + 5^-4)``: the odd modes of the five-mode series.

    With ``K_k = (k pi / L)^4 EI L / 2`` and ``phi_k(L/2)^2 = 1`` for odd ``k`` (0 for
    even ``k``), ``w = -sum P phi_k^2 / K_k``; positive magnitude here.
    """
    return 2.0 * P * beam.length**3 / (np.pi**4 * beam.EI) * (1.0 + 3.0**-4 + 5.0**-4)


def test_first_frequency_table_ii():
    beam = ModalBeam()  # Table II: L = 25 m, E = 27.5 GPa, I = 0.12 m^4, A = 2 m^2, rho = 2400
    f1 = (np.pi / 25.0) ** 2 * np.sqrt(27.5e9 * 0.12 / (2400.0 * 2.0)) / (2.0 * np.pi)
    assert beam.frequencies_hz[0] == pytest.approx(f1, rel=1e-12)
    assert round(float(beam.frequencies_hz[0]), 3) == 2.084
    # omega_k = k^2 omega_1 for the simply supported beam.
    np.testing.assert_allclose(beam.omega, beam.k**2 * beam.omega[0], rtol=1e-12)


def test_static_midspan_closed_form():
    beam = ModalBeam()
    expected = five_mode_midspan(WEIGHT, beam)
    assert round(expected, 5) == 5.802e-2
    w = beam.static_midspan_deflection(WEIGHT)
    assert w < 0.0
    assert abs(-w - expected) / expected < 1e-6


def test_static_midspan_by_damped_modes_at_rest():
    """Heavy modal damping brings the Newmark-stepped modes to rest under a constant load."""
    beam = ModalBeam(damping_ratio=0.9)
    modes = BridgeModes(beam)
    load = [ContactLoad(x=0.5 * beam.length, v=0.0, Fz=WEIGHT, My=0.0)]
    modes.initialize(load)
    dt = 1e-3
    # Slowest decay exp(-zeta omega_1 t) = exp(-11.8 t): 4 s leaves 1e-20 of the transient.
    for _ in range(4000):
        modes.step(dt, load)
    w, w_rate, w_acc = modes.sensor(0.5 * beam.length)
    expected = five_mode_midspan(WEIGHT, beam)
    assert abs(-w - expected) / expected < 1e-6
    assert abs(w_rate) < 1e-9 and abs(w_acc) < 1e-7


def fryba_midspan(beam: ModalBeam, P: float, v: float, t: np.ndarray) -> np.ndarray:
    """Midspan deflection of the undamped modes under a constant force moving at ``v``."""
    w = np.zeros_like(t)
    for k, omega in zip(beam.k, beam.omega, strict=True):
        Omega = k * np.pi * v / beam.length
        S = Omega / omega
        q = -(2.0 * P / (beam.mu * beam.length * omega**2)) * (
            np.sin(Omega * t) - S * np.sin(omega * t)
        ) / (1.0 - S**2)
        w += np.sin(0.5 * k * np.pi) * q
    return w


def test_fryba_moving_constant_force():
    beam = ModalBeam(damping_ratio=0.0)
    modes = BridgeModes(beam)
    v, dt = 20.0, 1e-4
    n_steps = int(round(beam.length / v / dt))  # while the force is on the bridge
    modes.initialize([ContactLoad(x=0.0, v=v, Fz=WEIGHT, My=0.0)])
    t = dt * np.arange(n_steps + 1)
    w = np.zeros(n_steps + 1)
    for i in range(1, n_steps + 1):
        # Inputs are step-end values (MODEL.md section 8).
        modes.step(dt, [ContactLoad(x=v * t[i], v=v, Fz=WEIGHT, My=0.0)])
        w[i] = modes.sensor(0.5 * beam.length)[0]
    exact = fryba_midspan(beam, WEIGHT, v, t)
    peak = np.max(np.abs(exact))
    assert np.max(np.abs(w - exact)) < 5e-3 * peak


def test_point_kinematics_total_rate_along_a_moving_point():
    """``w_rate``/``slope_rate`` are d/dt of w(x_c(t), t) and w'(x_c(t), t) (convective term)."""
    beam = ModalBeam()
    rng = np.random.default_rng(1)
    amp = rng.uniform(-1e-2, 1e-2, beam.n_modes)
    freq = rng.uniform(5.0, 50.0, beam.n_modes)
    phase = rng.uniform(0.0, 2 * np.pi, beam.n_modes)
    x0, v = 7.3, 20.0

    def state(t):
        return amp * np.sin(freq * t + phase), amp * freq * np.cos(freq * t + phase)

    def at(t):
        q, q_rate = state(t)
        return beam.point_kinematics(x0 + v * t, v, q, q_rate)

    t0, h = 0.137, 1e-6
    k = at(t0)
    before, after = at(t0 - h), at(t0 + h)
    fd_w = (after.w - before.w) / (2 * h)
    fd_slope = (after.slope - before.slope) / (2 * h)
    assert k.w_rate == pytest.approx(fd_w, rel=1e-7)
    assert k.slope_rate == pytest.approx(fd_slope, rel=1e-7)
    # The convective part alone is not negligible here: without it the rate is wrong.
    q, q_rate = state(t0)
    phi = beam.shapes(x0 + v * t0)[0]
    assert abs(phi @ q_rate - fd_w) > 1e-3 * abs(fd_w)
    # What the Bridge FMU hands back (BridgeModes.kinematics, cached shapes) is the same.
    modes = BridgeModes(beam)
    modes.q, modes.q_rate = q, q_rate
    fmu = modes.kinematics(x0 + v * t0, v)
    for name in ("w", "slope", "w_rate", "slope_rate"):
        assert getattr(fmu, name) == pytest.approx(getattr(k, name), rel=1e-12), name


def test_generalized_force_of_split_load_vs_patch():
    """Springs' loads ``F_i`` at ``x_c + xi_i`` against ``Q_k = -(Fz phi_k + My phi_k')``.

    Taylor: ``phi(x_c + xi) = phi + xi phi' + R``, ``|R| <= xi^2/2 max|phi''|``: the patch is
    exact to first order, so its error is bounded by the remainder and is second order
    in the footprint length (halving ``Lc`` divides it by 4).
    """
    beam = ModalBeam()
    rng = np.random.default_rng(2)
    x_c, n = 9.1, 50
    F = rng.uniform(0.0, 1e4, n)  # one load shape, scaled to each footprint length
    errors = []
    for Lc in (0.5, 0.25, 0.125):
        xi = (np.arange(1, n + 1) - 0.5 * (n + 1)) * Lc / n
        exact = sum(beam.generalized_force(x_c + x, f, 0.0) for x, f in zip(xi, F, strict=True))
        patch = beam.generalized_force(x_c, F.sum(), F @ xi)
        error = np.abs(exact - patch)
        assert np.all(error <= 0.5 * (F @ xi**2) * beam.wavenumber**2)
        errors.append(error)
    for coarse, fine in zip(errors[:-1], errors[1:], strict=True):
        order = np.log2(coarse / fine)
        assert np.all((order > 1.95) & (order < 2.05)), order
