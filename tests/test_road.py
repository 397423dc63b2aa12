"""Road profiles (MODEL.md sections 5 and 11): the fast PT1 sum against the direct
one, variances against their closed forms, Welch periodograms against the target
PSDs, seeding, measured files and the flat road.

Every statistical tolerance below is a derived standard deviation times 4 (plus a
derived deterministic bias where there is one); the seeds are fixed so that the
tests are repeatable, not so that they pass.
"""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import signal

from cbv_cosim.bench.road import profile_generation_seconds
from cbv_cosim.common.errors import ModelError
from cbv_cosim.roughness import (
    ISO_CLASSES,
    N0,
    filtered_noise_heights,
    footprint_extent,
    harmonic_frequencies,
    iso8608_heights,
    road_for_scenario,
    target_psd,
    target_variance,
)
from cbv_cosim.scenario import RoadConfig, Scenario, TireConfig
from cbv_cosim.vehicle_tire.road import write_road_csv

G0_A = ISO_CLASSES["A"]
N_SIGMA = 4.0


def _direct_sum(x, G0, n_min, n_max, n_harmonics, seed):
    """MODEL.md section 5 as written: an N-by-M cosine table (reference only)."""
    n = harmonic_frequencies(n_min, n_max, n_harmonics)
    dn = (n_max - n_min) / n_harmonics
    phi = np.random.default_rng(seed).uniform(0.0, 2.0 * np.pi, n_harmonics)
    amplitude = np.sqrt(2.0 * G0 * (n / N0) ** -2 * dn)
    return np.cos(2.0 * np.pi * np.outer(x, n) + phi) @ amplitude


def _rel_err(fast, ref):
    return np.max(np.abs(fast - ref)) / np.sqrt(np.mean(ref**2))


# ---------------------------------------------------------------- PT1, fast path


def test_czt_equals_direct_sum_small_case():
    x0, m, dx = -1.3, 400, 0.013
    fast = iso8608_heights(x0, m, dx, G0_A, n_harmonics=257, seed=3)
    ref = _direct_sum(x0 + dx * np.arange(m), G0_A, 0.01, 20.0, 257, seed=3)
    assert _rel_err(fast, ref) < 1e-10


def test_czt_equals_direct_sum_paper_size():
    # The paper's grid and N, checked on a subset that includes the far end, where
    # the chirp phases are largest.
    x0, m, dx, n_h = -1.125, 27251, 1e-3, 12500
    fast = iso8608_heights(x0, m, dx, G0_A, n_harmonics=n_h, seed=0)
    j = np.r_[0:m:137, m - 1]
    ref = _direct_sum(x0 + dx * j, G0_A, 0.01, 20.0, n_h, seed=0)
    assert _rel_err(fast[j], ref) < 1e-10


def test_pt1_road_depends_on_x_not_on_grid():
    a = iso8608_heights(0.0, 3000, 1e-3, G0_A, seed=5)
    b = iso8608_heights(0.5, 2000, 1e-3, G0_A, seed=5)
    assert _rel_err(b, a[500:2500]) < 1e-10


# ---------------------------------------------------------------- PT1, statistics

# One long PT1 record serves the variance and the PSD tests. N = 1e5 puts the lines
# dn = 2e-4 cycle/m apart, so the record X = 5000 m is shorter than the comb's
# period 1/dn: the Welch segments see a continuous spectrum, never a repeated record.
PT1_N, PT1_DX, PT1_M = 100_000, 0.02, 250_000  # Nyquist 25 cycle/m > n_max = 20


@pytest.fixture(scope="module")
def pt1_record():
    return iso8608_heights(0.0, PT1_M, PT1_DX, G0_A, n_harmonics=PT1_N, seed=11)


def _pt1_power(n_harmonics):
    n = harmonic_frequencies(0.01, 20.0, n_harmonics)
    dn = (20.0 - 0.01) / n_harmonics
    return n, dn, 2.0 * G0_A * (n / N0) ** -2 * dn  # A_i^2


def _grid_mean_gain(s, dx, m):
    """|(1/m) sum_j exp(2 pi i s j dx)|^2: what a grid mean leaves of a sinusoid."""
    return (np.sin(np.pi * s * dx * m) / (m * np.sin(np.pi * s * dx))) ** 2


def _pt1_mean_square_std(n, dn, a2, dx, m):
    """Std over the phases of the grid mean of r^2 for r = sum_i A_i cos(theta_i).

    r^2 = sum A_i^2/2 + sum_i (A_i^2/2) cos(2 theta_i)
          + sum_{i<k} A_i A_k [cos(theta_i - theta_k) + cos(theta_i + theta_k)].
    Each cosine has its own phase combination, so the terms are uncorrelated; the
    grid mean of one at frequency s has variance (amplitude^2 / 2) * gain(s). Pairs
    with the same i + k (sum terms) or k - i (difference terms) share s, so the
    double sum is two convolutions of A^2 with itself.
    """
    nh = n.size
    conv = signal.fftconvolve(a2, a2)  # sum over i + k = q of A_i^2 A_k^2
    diag = np.zeros(2 * nh - 1)
    diag[::2] = a2**2  # the i = k part of conv
    s_sum = 2.0 * n[0] + dn * np.arange(2 * nh - 1)
    var_sum = np.sum(0.5 * _grid_mean_gain(s_sum, dx, m) * (0.5 * conv - 0.25 * diag))
    corr = signal.fftconvolve(a2, a2[::-1])[nh:]  # sum over k - i = q >= 1
    var_diff = np.sum(0.5 * _grid_mean_gain(dn * np.arange(1, nh), dx, m) * corr)
    return math.sqrt(var_sum + var_diff)


def test_pt1_variance(pt1_record):
    # Ensemble variance of the generated process: sum G(n_i) dn, exactly. The
    # sample mean square fluctuates around it by a derived std (about 5e-4
    # relative here: the random-phase sum is nearly deterministic).
    n, dn, a2 = _pt1_power(PT1_N)
    var_n = 0.5 * a2.sum()
    std = _pt1_mean_square_std(n, dn, a2, PT1_DX, PT1_M)
    assert abs(np.mean(pt1_record**2) - var_n) <= N_SIGMA * std
    # The midpoint rule misses the closed form by -dn^2/(12 n_min^2) (Euler-Maclaurin
    # for n^-2); here that is 3e-5, below the 4-sigma band.
    closed = target_variance("iso8608", G0_A)
    bias = -(dn**2) / (12.0 * 0.01**2)
    assert abs(np.mean(pt1_record**2) / closed - 1.0) <= N_SIGMA * std / var_n + abs(bias)


@pytest.mark.parametrize("n_harmonics", [12500, 1000])
def test_pt1_midpoint_sum_against_closed_form(n_harmonics):
    # Euler-Maclaurin for G ~ n^-2: sum G(n_i) dn = closed (1 - dn^2/(12 n_min^2))
    # + O((dn/n_min)^4); the next term is 0.35 (dn/n_min)^2 of the first.
    _, dn, a2 = _pt1_power(n_harmonics)
    leading = -(dn**2) / (12.0 * 0.01**2)
    err = 0.5 * a2.sum() / target_variance("iso8608", G0_A) - 1.0
    assert abs(err - leading) <= 0.5 * (dn / 0.01) ** 2 * abs(leading)


# ---------------------------------------------------------------- PT2, statistics

# OU with a = exp(-2 pi n_c dx). Var(mean of r_j^2 over M points) = (2 var^2 / M)
# sum_h a^(2|h|) = (2 var^2 / M)(1 + a^2)/(1 - a^2) for a Gaussian record: relative
# std sqrt(2 (1 + a^2) / (M (1 - a^2))), which for dx -> 0 is sqrt(1/(pi n_c X)).
# dx = 1 m is legitimate only because the discretization is exact.
PT2_NC, PT2_DX, PT2_M = 0.011, 1.0, 2_000_000


@pytest.fixture(scope="module")
def pt2_coarse():
    return filtered_noise_heights(0.0, PT2_M, PT2_DX, G0_A, n_c=PT2_NC, seed=7)


def test_pt2_variance(pt2_coarse):
    a = math.exp(-2.0 * math.pi * PT2_NC * PT2_DX)
    rel_std = math.sqrt(2.0 * (1.0 + a * a) / (PT2_M * (1.0 - a * a)))  # 0.5 %
    closed = target_variance("filtered_noise", G0_A, n_c=PT2_NC)
    assert abs(np.mean(pt2_coarse**2) / closed - 1.0) <= N_SIGMA * rel_std


def test_pt2_lag_one_correlation_is_exact(pt2_coarse):
    # Lag-one sample correlation of an AR(1) has std sqrt((1 - a^2)/M) (Bartlett):
    # 2.5e-4 here, while Euler's 1 - 2 pi n_c dx would sit 2.3e-3 away from a.
    r = pt2_coarse
    a = math.exp(-2.0 * math.pi * PT2_NC * PT2_DX)
    rho = np.dot(r[:-1], r[1:]) / np.dot(r, r)
    assert abs(rho - a) <= N_SIGMA * math.sqrt((1.0 - a * a) / PT2_M)


# ---------------------------------------------------------------- PSDs (Welch)


def _welch_rel_std_factor(nperseg):
    """c in rel var = c / (K B) for Welch (Hann, 50 % overlap) on Gaussian noise.

    Cov(|X|^2, |Y|^2) = |Cov(X, Y)|^2 for complex Gaussian DFT coefficients. Summed
    over all bins of a segment, Parseval gives nperseg sum w^4 / (sum w^2)^2 (35/18
    for Hann: neighbouring bins are correlated); the two half-overlapping neighbours
    add 2 nperseg sum w^2 w_shift^2 / (sum w^2)^2 (2/6). Bins and segments cut off
    by the band edges only lower this, so c is an upper bound.
    """
    w = signal.get_window("hann", nperseg)
    w2 = w * w
    shifted = np.roll(w2, nperseg // 2)
    return nperseg * (np.sum(w2 * w2) + 2.0 * np.sum(w2 * shifted)) / np.sum(w2) ** 2


def _check_welch(r, dx, nperseg, target, curvature, edges, alias_bias=None):
    """Band averages of the Welch PSD against the target, within 4 sigma + bias.

    sigma = sqrt(c / (K B_eff)) with B_eff = (sum G)^2 / sum G^2 over the band's
    bins (B for a flat band). The Hann window smooths the PSD by
    (1/2) G'' mu_2 df^2 with mu_2 = 1/3 bin^2, a relative bias curvature * df^2 / 6
    with curvature = G''/G, added to the tolerance like the sampling bias
    ``alias_bias`` (relative, per bin) of PT2.
    """
    f, p = signal.welch(
        r, fs=1.0 / dx, window="hann", nperseg=nperseg, detrend=False, scaling="density"
    )
    k = (r.size - nperseg) // (nperseg // 2) + 1
    c = _welch_rel_std_factor(nperseg)
    df = f[1] - f[0]
    for lo, hi in zip(edges[:-1], edges[1:], strict=True):
        band = (f >= lo) & (f < hi)
        g = target(f[band])
        b_eff = g.sum() ** 2 / np.sum(g * g)
        sigma = math.sqrt(c / (k * b_eff))
        bias = np.max(np.abs(curvature(f[band]))) * df**2 / 6.0
        if alias_bias is not None:
            bias += np.max(np.abs(alias_bias(f[band])))
        ratio = p[band].mean() / g.mean()
        assert abs(ratio - 1.0) <= N_SIGMA * sigma + bias, (lo, hi, ratio, sigma)


def test_pt1_psd(pt1_record):
    # PT1 is a random-phase sum, not Gaussian: a Welch band average is a Hermitian
    # form z^H M z in the line amplitudes z_i = A_i exp(i phi_i); with fixed |z_i|
    # its variance is the Gaussian one minus sum |M_ii|^2 A_i^4, so the Gaussian
    # sigma is an upper bound. Bands stay inside [n_min, n_max] away from the cut-offs.
    edges = np.geomspace(0.05, 19.0, 10)
    _check_welch(
        pt1_record,
        PT1_DX,
        10_000,  # 200 m segments, df = 5e-3 cycle/m, K = 49
        lambda n: target_psd("iso8608", G0_A, n),
        lambda n: 6.0 / n**2,
        edges,
    )


def test_pt2_psd():
    dx, m = 0.02, 4_000_000  # 80 km
    r = filtered_noise_heights(0.0, m, dx, G0_A, n_c=PT2_NC, seed=8)
    nc2 = PT2_NC**2
    a = math.exp(-2.0 * math.pi * PT2_NC * dx)

    def alias_bias(n):
        # The sampled OU is an AR(1): one-sided PSD 2 dx var (1 - a^2)/|1 - a e^{-2 pi i n dx}|^2,
        # the target plus its aliases; ~ (pi^2/3)(n dx)^2, 1e-3 at 1 cycle/m.
        var = target_variance("filtered_noise", G0_A, n_c=PT2_NC)
        g_ar1 = 2.0 * dx * var * (1.0 - a * a) / np.abs(1.0 - a * np.exp(-2j * np.pi * n * dx)) ** 2
        return g_ar1 / target_psd("filtered_noise", G0_A, n, n_c=PT2_NC) - 1.0

    edges = np.geomspace(0.003, 1.0, 9)
    _check_welch(
        r,
        dx,
        50_000,  # 1000 m segments, df = 1e-3 cycle/m = n_c / 11, K = 159
        lambda n: target_psd("filtered_noise", G0_A, n, n_c=PT2_NC),
        lambda n: (6.0 * n**2 - 2.0 * nc2) / (n**2 + nc2) ** 2,
        edges,
        alias_bias,
    )


def test_target_psd_integrates_to_target_variance():
    n = np.geomspace(1e-6, 1e6, 400_001)
    for kind in ("iso8608", "filtered_noise"):
        g = target_psd(kind, G0_A, n)
        integral = np.trapezoid(g * n, np.log(n))
        assert integral == pytest.approx(target_variance(kind, G0_A), rel=1e-3)


# ---------------------------------------------------------------- seeds


@pytest.mark.parametrize(
    "make",
    [
        lambda seed: iso8608_heights(0.0, 2000, 1e-3, G0_A, seed=seed),
        lambda seed: filtered_noise_heights(0.0, 2000, 1e-3, G0_A, seed=seed),
    ],
    ids=["iso8608", "filtered_noise"],
)
def test_seed_names_the_road(make):
    assert np.array_equal(make(4), make(4))
    assert not np.allclose(make(4), make(5))


def test_scenario_road_is_reproducible():
    a = road_for_scenario(Scenario())
    b = road_for_scenario(Scenario())
    c = road_for_scenario(Scenario(road=RoadConfig(seed=1)))
    assert np.array_equal(a.z, b.z)
    assert not np.allclose(a.z, c.z)


# ---------------------------------------------------------------- road_for_scenario


def test_default_scenario_road():
    sc = Scenario()
    x_min, x_max = footprint_extent(sc)
    assert (x_min, x_max) == pytest.approx((-1.125, 26.125))
    road = road_for_scenario(sc)
    assert road.start == pytest.approx(x_min) and road.end >= x_max
    assert np.allclose(np.diff(road.x), 1e-3)
    # Default N is the paper's L / (2 dx) = 12500.
    ref = iso8608_heights(x_min, road.x.size, 1e-3, G0_A, n_harmonics=12500, seed=0)
    assert np.array_equal(road.z, ref)


def test_nsst_extent_has_no_footprint():
    sc = Scenario(tire=TireConfig(model="NSST"))
    assert footprint_extent(sc) == pytest.approx((-1.0, 26.0))


def test_filtered_noise_scenario():
    road = road_for_scenario(Scenario(road=RoadConfig(type="filtered_noise", dx=0.01)))
    road.require_covers(*footprint_extent(Scenario()))  # raises if short
    assert np.allclose(np.diff(road.x), 0.01)


def test_flat_road_is_zeros():
    sc = Scenario(road=RoadConfig(type="flat"))
    road = road_for_scenario(sc)
    road.require_covers(*footprint_extent(sc))
    h, s = road.sample(np.linspace(0.0, 25.0, 11))
    assert not h.any() and not s.any()


@pytest.mark.parametrize(
    "road, match",
    [
        (RoadConfig(type="bumpy"), "road type"),
        (RoadConfig(road_class="Z"), "road class"),
        (RoadConfig(type="file"), "road.file"),
    ],
)
def test_bad_road_config(road, match):
    with pytest.raises(ModelError, match=match):
        road_for_scenario(Scenario(road=road))


# ---------------------------------------------------------------- road files


def _file_scenario(path):
    return Scenario(road=RoadConfig(type="file", file=str(path)))


def test_road_file_round_trip(tmp_path):
    x = np.linspace(-2.0, 28.0, 3001)
    z = 1e-3 * np.sin(x)
    write_road_csv(tmp_path / "road.csv", x, z)
    road = road_for_scenario(_file_scenario(tmp_path / "road.csv"))
    assert np.array_equal(road.x, x) and np.array_equal(road.z, z)
    assert "road.csv" in road.name


@pytest.mark.parametrize(
    "text, match",
    [
        ("x,z\n-2,0\n10,nan\n28,0\n", "non-finite value in row 2"),
        ("x,z\n-2,0\n10,0\n10,0\n28,0\n", "not increasing at row 3"),
        ("x,z\n-2,0\n12,0\n11,0\n28,0\n", "not increasing at row 3"),
        ("x,height\n-2,0\n28,0\n", "header must be 'x,z'"),
        ("x,z\n-2,0\n20,0\n", "footprint travels over"),
        ("x,z\n-0.1,0\n28,0\n", "footprint travels over"),
        ("x,z\n-2,0\n10,abc\n28,0\n", "malformed"),
        # numpy warns about the empty table before the reader raises.
        pytest.param("x,z\n", "no data rows", marks=pytest.mark.filterwarnings("ignore:loadtxt")),
    ],
    ids=[
        "nan",
        "repeated-x",
        "decreasing-x",
        "header",
        "too-short",
        "starts-late",
        "malformed",
        "empty",
    ],
)
def test_bad_road_file(tmp_path, text, match):
    path = tmp_path / "bad_road.csv"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(ModelError, match=match) as info:
        road_for_scenario(_file_scenario(path))
    assert "bad_road.csv" in str(info.value)


def test_missing_road_file(tmp_path):
    with pytest.raises(ModelError, match="cannot be read"):
        road_for_scenario(_file_scenario(tmp_path / "nowhere.csv"))


# ---------------------------------------------------------------- timing


def test_profile_generation_time():
    seconds = profile_generation_seconds(repeats=7)
    print(f"PT1, 25 m at 1 mm, N = 12500: {1e3 * seconds:.2f} ms (target <= 200 ms)")
    assert seconds > 0.0
