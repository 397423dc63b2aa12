"""Tire contact models on their own (MODEL.md section 4)."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.optimize import brentq

from cbv_cosim.common.errors import ModelError
from cbv_cosim.vehicle_tire.contact import NMST, NSST, RNMST, make_contact, spring_offsets

K_T = 1.08e9
C_T = 2.9e3
LC = 0.25
LO = 0.2
EPS = np.finfo(float).eps
WEIGHT = (4.8e4 + 1.2e4) * 9.81

MODELS = [("NSST", 1), ("NMST", 25), ("RNMST", 25)]
EXPONENTS = [1.0, 1.5]


def contact(model, n, exponent=1.0, c_t=C_T, Lc=LC):
    k_t = K_T if exponent == 1.0 else K_T / np.sqrt(1e-3)  # Hertz: same force at 1 mm
    return make_contact(model, k_t, c_t, n, Lc, exponent, LO)


def test_spring_offsets_are_cell_midpoints():
    np.testing.assert_array_equal(spring_offsets(1, 0.25), [0.0])
    np.testing.assert_allclose(spring_offsets(4, 1.0), [-0.375, -0.125, 0.125, 0.375], atol=1e-15)
    xi = spring_offsets(250, 0.25)
    np.testing.assert_allclose(np.diff(xi), 1e-3, rtol=1e-9)
    np.testing.assert_allclose(xi, -xi[::-1], atol=1e-15)
    assert xi[0] == pytest.approx(-0.125 + 0.5e-3, rel=1e-12)
    # NSST is one point whatever footprint it is given.
    np.testing.assert_array_equal(NSST(K_T, C_T, 7, 0.3).xi, [0.0])


@pytest.mark.parametrize("n", [1, 5, 251])
def test_rnmst_unloaded_reference_only_centre_touches_odd(n):
    c = RNMST(K_T, C_T, n, LC, 1.0, LO)
    zero = np.zeros(n)
    delta = c.compression(0.0, zero)
    centre = n // 2
    assert delta[centre] == 0.0  # touching, unstressed
    assert np.all(np.delete(delta, centre) < 0.0)
    res = c.evaluate(0.0, 0.0, zero, zero)
    assert res.Fz == 0.0 and res.n_active == 0
    # Pressed by less than the geometric gap of the nearest neighbour: the centre alone.
    gap = LO - np.sqrt(LO**2 - c.xi[centre + 1] ** 2) if n > 1 else 1.0
    res = c.evaluate(-0.5 * gap, 0.0, zero, zero)
    assert res.n_active == 1 and res.f[centre] > 0.0


@pytest.mark.parametrize("n", [2, 6, 250])
def test_rnmst_unloaded_reference_none_touches_even(n):
    c = RNMST(K_T, C_T, n, LC, 1.0, LO)
    zero = np.zeros(n)
    assert np.all(c.compression(0.0, zero) < 0.0)
    assert c.evaluate(0.0, 0.0, zero, zero).n_active == 0


def test_nmst_unloaded_reference_all_touch_flat_road():
    c = NMST(K_T, C_T, 9, LC)
    zero = np.zeros(9)
    np.testing.assert_array_equal(c.compression(0.0, zero), 0.0)
    assert c.evaluate(0.0, 0.0, zero, zero).Fz == 0.0


def rough_state(n, seed=3):
    """A wheel pressed about 1 mm into an uneven road moving under it."""
    rng = np.random.default_rng(seed)
    h = rng.uniform(-3e-4, 3e-4, n)
    h_rate = rng.uniform(-1e-2, 1e-2, n)
    return -1e-3, 2e-3, h, h_rate


@pytest.mark.parametrize("exponent", EXPONENTS)
@pytest.mark.parametrize("model,n", MODELS)
def test_contact_stiffness_is_minus_dFz_du_t(model, n, exponent):
    c = contact(model, n, exponent)
    u_t, v_t, h, h_rate = rough_state(c.n)
    res = c.evaluate(u_t, v_t, h, h_rate)
    assert res.n_active >= 1
    eps = 1e-9
    # No spring within eps of a kink (contact edge or damper pulling): the FD is smooth.
    delta = c.compression(u_t, h)
    assert np.all(np.abs(delta) > 100 * eps) and np.all(res.f[res.f > 0] > 1.0)
    up = c.evaluate(u_t + eps, v_t, h, h_rate).Fz
    down = c.evaluate(u_t - eps, v_t, h, h_rate).Fz
    fd = -(up - down) / (2 * eps)
    assert res.stiffness == pytest.approx(fd, rel=1e-6)
    np.testing.assert_allclose(res.stiffness, res.kz.sum(), rtol=1e-14)
    # And -dFz/du_t' (the damping) likewise.
    up = c.evaluate(u_t, v_t + 1e-3, h, h_rate).Fz
    down = c.evaluate(u_t, v_t - 1e-3, h, h_rate).Fz
    assert res.damping == pytest.approx(-(up - down) / 2e-3, rel=1e-6)


@pytest.mark.parametrize("exponent", EXPONENTS)
@pytest.mark.parametrize("model,n", MODELS)
def test_spring_force_never_pulls(model, n, exponent):
    # A heavy damper: on rebound k delta + c delta' < 0 somewhere, which must give 0.
    c = contact(model, n, exponent, c_t=1e7)
    rng = np.random.default_rng(4)
    pulled = 0
    for _ in range(200):
        u_t = rng.uniform(-2e-3, 1e-3)
        v_t = rng.uniform(-1.0, 1.0)
        h = rng.uniform(-1e-3, 1e-3, c.n)
        h_rate = rng.uniform(-0.1, 0.1, c.n)
        res = c.evaluate(u_t, v_t, h, h_rate)
        assert np.all(res.f >= 0.0) and res.Fz >= 0.0
        delta = c.compression(u_t, h)
        np.testing.assert_array_equal(res.f[delta <= 0.0], 0.0)
        pulling = (res.f == 0.0) & (delta > 0.0)
        assert np.all(res.kz[pulling] == 0.0) and np.all(res.cz[pulling] == 0.0)
        # A spring that lets go is not in contact: n_active counts the springs carrying load.
        assert res.n_active == np.count_nonzero(res.f > 0.0)
        pulled += int(pulling.sum())
    assert pulled > 0  # the damper-cannot-pull branch was exercised


def test_rnmst_horizontal_force_sign():
    c = RNMST(K_T, C_T, 11, LC, 1.0, LO)
    ahead = np.where(c.xi > 0, 0.05, -1.0)  # only the springs ahead of the centre touch
    res = c.evaluate(0.0, 0.0, ahead, np.zeros(c.n))
    assert res.n_active == 5
    Fx = c.horizontal_force(res)
    assert Fx < 0.0  # pushes the wheel back (-x)
    assert Fx == pytest.approx(-(res.f * c.xi / LO).sum(), rel=1e-12)
    res = c.evaluate(0.0, 0.0, ahead[::-1], np.zeros(c.n))
    assert c.horizontal_force(res) == pytest.approx(-Fx, rel=1e-12)
    # A symmetric footprint on a flat road: no net horizontal force.
    res = c.evaluate(-2e-3, 0.0, np.zeros(c.n), np.zeros(c.n))
    assert abs(c.horizontal_force(res)) < 1e-9 * res.Fz
    # Vertical springs have no horizontal component.
    nm = NMST(K_T, C_T, 11, LC)
    assert nm.horizontal_force(nm.evaluate(0.0, 0.0, ahead, np.zeros(11))) == 0.0


def test_rnmst_vertical_part_and_radial_compression():
    c = RNMST(K_T, 0.0, 7, LC, 1.0, LO)
    h = np.full(7, 1e-3)
    res = c.evaluate(-1e-3, 0.0, h, np.zeros(7))
    cos = np.sqrt(LO**2 - c.xi**2) / LO
    delta = LO - (LO - 2e-3) / cos
    np.testing.assert_allclose(res.delta, delta, rtol=1e-12)
    np.testing.assert_allclose(res.Fz_i, np.maximum(c.kn * delta, 0) * cos, rtol=1e-12)


def test_rnmst_static_patch_hertz_like_closed_form():
    """RNMST, n = 250, flat road, carrying the weight: half-length and deflection.

    Continuous-spring, small-angle limit: the springs have density ``n/Lc`` and
    stiffness ``k_t/n`` each, i.e. ``k_t/Lc`` per metre of footprint. With the wheel
    centre lowered by ``d`` (``u_t = -d``), ``1/cos = 1 + xi^2/(2 lo^2) + ...`` gives the
    compression ``delta(xi) = lo - (lo - d)/cos ~ d - xi^2/(2 lo)`` (dropping
    ``d xi^2/lo^2``, of relative size ``d/lo``), positive for ``|xi| < a``,
    ``a = sqrt(2 lo d)``. The vertical load, with ``cos ~ 1``, is
    ``Fz = (k_t/Lc) int_{-a}^{a} (d - xi^2/(2 lo)) dxi = (k_t/Lc) (2 a d - a^3/(3 lo))
    = (4/3) (k_t/Lc) a d = (4/3) (k_t/Lc) sqrt(2 lo) d^{3/2}``.
    Setting ``Fz = W``: ``d = (3 W Lc / (4 k_t sqrt(2 lo)))^{2/3}``, ``a = sqrt(2 lo d)``.
    """
    n = 250
    c = RNMST(K_T, C_T, n, LC, 1.0, LO)
    zero = np.zeros(n)
    d = (3.0 * WEIGHT * LC / (4.0 * K_T * np.sqrt(2.0 * LO))) ** (2.0 / 3.0)
    a = np.sqrt(2.0 * LO * d)
    assert a < 0.5 * LC  # the patch lies inside the footprint
    # The discrete footprint's equilibrium, solved independently of the vehicle code.
    u_t = brentq(lambda u: c.evaluate(u, 0.0, zero, zero).Fz - WEIGHT, -0.1, 0.0, xtol=1e-15)
    res = c.evaluate(u_t, 0.0, zero, zero)
    assert res.Fz == pytest.approx(WEIGHT, rel=1e-9)
    assert abs(-u_t - d) / d < 0.02
    # Discrete half-length: the edge lies between the outermost active spring and its
    # inactive neighbour, so take the outermost active |xi| plus half a spacing.
    active = res.delta > 0.0
    half_length = np.max(np.abs(c.xi[active])) + 0.5 * LC / n
    assert abs(half_length - a) / a < 0.02


def test_rnmst_needs_footprint_shorter_than_diameter():
    with pytest.raises(ModelError):
        RNMST(K_T, C_T, 10, 0.5, 1.0, 0.2)
    with pytest.raises(ModelError):
        make_contact("radial", K_T, C_T, 10, 0.25)


@pytest.mark.parametrize("model,n", MODELS)
@pytest.mark.parametrize("exponent", EXPONENTS)
@pytest.mark.parametrize("where", ["on", "off", "straddling"])
def test_patch_forces_equal_evaluate(model, n, exponent, where):
    """The linear patch as data (what the monolithic Newton iterates on) gives each
    spring's Fz_i, kz and cz of evaluate() on the same heights, to rounding, whether
    the footprint is on the bridge, off it or straddling a support; with springs
    pushing, let go by their dampers and lifted off."""
    c = contact(model, n, exponent)
    rng = np.random.default_rng(7)
    r = 1e-3 * rng.standard_normal(n)
    r_rate = 5e-3 * rng.standard_normal(n)
    a, a_rate, b, b_rate = -2e-3, 3e-3, 1e-3, -4e-2
    mask = {"on": np.ones(n), "off": np.zeros(n),
            "straddling": (np.arange(n) >= n // 2).astype(float)}[where]
    on = {"on": 1.0, "off": 0.0}.get(where, mask)
    h = r + mask * (a + b * c.xi)
    h_rate = r_rate + mask * (a_rate + b_rate * c.xi)
    road = c.patch_road(r, r_rate)
    out = np.empty((3, n))
    seen = set()
    for u_t in np.linspace(h.min() - 2e-3, h.max() + 1e-4, 9):
        for v_t in (-0.5, 0.0, 0.4):
            ref = c.evaluate(u_t, v_t, h, h_rate)
            if c.patch_forces(road, on, mask * c.xi, u_t, v_t, a, a_rate, b, b_rate, out):
                out[1:] = out[1] * c.kn, out[1] * c.cn  # the linear law's pushing springs
            # Both cancel k_t/n times heights (and the radius): rounding of that size.
            scale = c.kn * (abs(u_t) + np.abs(h).max() + c.lo) + c.cn * (abs(v_t) + 1.0)
            np.testing.assert_allclose(out[0], ref.Fz_i, rtol=0, atol=16 * EPS * scale)
            np.testing.assert_allclose(out[1], ref.kz, rtol=1e-12, atol=1e-6 * c.kn)
            np.testing.assert_array_equal(out[2], ref.cz)
            seen.add((ref.n_active > 0, ref.n_active < n))
            if n == 1:
                single = c.patch_force(road, float(mask[0]), u_t, v_t, a, a_rate)
                np.testing.assert_allclose(single, (out[0, 0], out[1, 0], out[2, 0]),
                                           rtol=1e-13, atol=1e-12 * scale)
    assert (True, True) in seen or n == 1  # some springs pushing, some not
    assert any(pushing for pushing, _ in seen)
