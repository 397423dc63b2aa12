"""Accelerations of the coupling fixed point, on maps whose fixed point is known."""

import numpy as np
import pytest

from cbv_cosim.solvers.cosim.accelerations import BY_NAME as ACCELERATIONS
from cbv_cosim.solvers.cosim.accelerations import IQNILS, make_acceleration


def _linear_map(seed: int, n: int = 4, gain: float = 0.8):
    """H(x) = G x + c with spectral radius ``gain`` < 1: the fixed point is (I - G)^-1 c."""
    rng = np.random.default_rng(seed)
    Q, _ = np.linalg.qr(rng.normal(size=(n, n)))
    G = Q @ np.diag(gain * np.linspace(-1.0, 1.0, n)) @ Q.T
    c = rng.normal(size=n)
    return (lambda x: G @ x + c), np.linalg.solve(np.eye(n) - G, c)


def _iterate(accel, H, x0, tol=1e-12, max_iter=2000):
    x = x0.copy()
    scale = np.ones_like(x0)
    accel.start_step()
    for k in range(1, max_iter + 1):
        xt = H(x)
        if np.max(np.abs(xt - x)) <= tol:
            accel.end_step()
            return xt, k
        x = accel.next_iterate(x, xt, scale)
    raise AssertionError("no convergence")


@pytest.mark.parametrize("name", sorted(ACCELERATIONS))
def test_each_acceleration_finds_the_fixed_point(name):
    H, x_star = _linear_map(1)
    x, _ = _iterate(make_acceleration(name), H, np.zeros(4))
    np.testing.assert_allclose(x, x_star, rtol=0, atol=1e-10)


def test_iqn_ils_is_exact_on_a_linear_map_after_n_plus_one_images():
    # On an affine map in n dimensions the secant information of n + 1 images
    # spans the Jacobian: the next iterate is the fixed point (up to round-off).
    n = 4
    H, x_star = _linear_map(2, n=n, gain=0.95)
    _, k = _iterate(IQNILS(reuse=0), H, np.zeros(n))
    assert k <= n + 2
    _, k_plain = _iterate(make_acceleration("none"), H, np.zeros(n))
    assert k_plain > 3 * k


def test_iqn_ils_reuse_carries_the_jacobian_into_the_next_step():
    H, _ = _linear_map(3, gain=0.9)
    accel = IQNILS(reuse=4)
    _iterate(accel, H, np.zeros(4))
    # A new step of the same map from another start converges in one quasi-Newton update.
    _, k = _iterate(accel, H, np.ones(4))
    assert k <= 2


def test_aitken_beats_plain_iteration_on_a_stiff_scalar_map():
    H = lambda x: -0.9 * x + 1.0  # noqa: E731 - oscillating, slowly converging fixed point
    _, k_plain = _iterate(make_acceleration("none"), H, np.zeros(1))
    _, k_aitken = _iterate(make_acceleration("aitken"), H, np.zeros(1))
    assert k_aitken <= 3 < k_plain
