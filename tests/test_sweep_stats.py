"""The statistics of a sweep's table (``stats.py``), against numpy and scipy on
synthetic tables, and the confidence interval's coverage over many draws."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as scipy_stats

from cbv_cosim.sweep import stats

pd = pytest.importorskip("pandas")


def synthetic_table(values: dict[tuple[float, str], np.ndarray], failed: int = 0) -> pd.DataFrame:
    """A results table with axes ``vehicle.speed`` and ``tire.model``: one row per
    value (a seed), ``daf`` and ``w_mid_max`` = the value, ``w_mid_min`` = its negative;
    the first ``failed`` seeds of each combination are error rows with other numbers."""
    rows = []
    for (speed, model), sample in values.items():
        for seed, value in enumerate(sample):
            bad = seed < failed
            rows.append({"task": len(rows), "vehicle.speed": speed, "tire.model": model,
                         "seed": seed, "status": "error" if bad else "ok",
                         "error": "boom" if bad else None,
                         "daf": 99.0 if bad else value, "w_mid_min": -value,
                         "w_mid_max": value, "wall_time_s": 0.1})
    return pd.DataFrame(rows)


def test_statistics_are_numpy_s_over_the_ok_rows():
    rng = np.random.default_rng(1)
    samples = {(5.0, "NSST"): rng.normal(1.1, 0.05, 13), (5.0, "RNMST"): rng.gamma(3.0, 0.1, 7),
               (10.0, "NSST"): rng.normal(1.3, 0.2, 30)}
    table = synthetic_table(samples, failed=2)
    out = stats.statistics_table(table)
    assert list(out.columns) == ["vehicle.speed", "tire.model", "measure", *stats.STATISTICS]
    assert list(out["measure"].unique()) == ["daf", "w_mid_min", "w_mid_max"]  # wall time: no
    assert len(out) == 3 * 3
    for (speed, model), sample in samples.items():
        x = sample[2:]  # the ok rows
        n = len(x)
        row = out[(out["vehicle.speed"] == speed) & (out["tire.model"] == model)
                  & (out["measure"] == "daf")].iloc[0]
        assert row["count"] == n
        assert row["mean"] == pytest.approx(np.mean(x), rel=1e-12)
        assert row["sd"] == pytest.approx(np.std(x, ddof=1), rel=1e-12)
        for p in (5, 50, 95):
            assert row[f"p{p}"] == pytest.approx(np.percentile(x, p), rel=1e-12)
        half = scipy_stats.t.ppf(0.975, n - 1) * np.std(x, ddof=1) / math.sqrt(n)
        assert row["ci_low"] == pytest.approx(np.mean(x) - half, rel=1e-12)
        assert row["ci_high"] == pytest.approx(np.mean(x) + half, rel=1e-12)
        assert row["characteristic"] == pytest.approx(np.mean(x) + 1.645 * np.std(x, ddof=1))
        # A minimum's characteristic value is on its adverse side: the lower fractile.
        low = out[(out["vehicle.speed"] == speed) & (out["tire.model"] == model)
                  & (out["measure"] == "w_mid_min")].iloc[0]
        assert low["characteristic"] == pytest.approx(-np.mean(x) - 1.645 * np.std(x, ddof=1))


def test_one_seed_has_no_spread_and_no_seed_no_statistics():
    assert stats.describe([1.2])["mean"] == 1.2
    assert math.isnan(stats.describe([1.2])["sd"]) and math.isnan(stats.describe([1.2])["ci_low"])
    empty = stats.describe([math.nan])
    assert empty["count"] == 0 and all(math.isnan(empty[k]) for k in stats.STATISTICS[1:])
    table = synthetic_table({(5.0, "NSST"): np.array([1.0, 1.1])}, failed=2)  # no ok row
    out = stats.statistics_table(table)
    assert out.loc[0, "count"] == 0 and math.isnan(out.loc[0, "mean"])


def test_a_table_without_axes_is_one_combination():
    table = synthetic_table({(5.0, "NSST"): np.array([1.0, 1.2, 1.1])}).drop(
        columns=["vehicle.speed", "tire.model"])
    out = stats.statistics_table(table)
    assert list(out.columns[:1]) == ["measure"] and len(out) == 3
    assert out.loc[0, "mean"] == pytest.approx(1.1)


def test_the_interval_covers_the_true_mean_at_its_nominal_rate():
    # 4000 combinations of 8 seeds each from a known normal: the 95 % interval must
    # contain the true mean in 95 % of them, within three binomial standard errors.
    rng = np.random.default_rng(20240605)
    draws, n, mu = 4000, 8, 1.08
    samples = {(float(i), "NSST"): rng.normal(mu, 0.04, n) for i in range(draws)}
    out = stats.statistics_table(synthetic_table(samples))
    daf = out[out["measure"] == "daf"]
    covered = ((daf["ci_low"] <= mu) & (mu <= daf["ci_high"])).mean()
    error = 3 * math.sqrt(stats.CONFIDENCE * (1 - stats.CONFIDENCE) / draws)
    assert abs(covered - stats.CONFIDENCE) < error, covered


def test_convergence_is_the_statistics_of_the_first_n_seeds():
    rng = np.random.default_rng(3)
    x = 1.05 + 0.03 * rng.standard_normal(25)
    run = stats.convergence(x)
    assert list(run.n) == list(range(1, 26))
    assert math.isnan(run.ci_low[0]) and math.isnan(run.ci_high[0])
    for k in (2, 5, 25):
        first = stats.describe(x[:k])
        assert run.mean[k - 1] == pytest.approx(first["mean"], rel=1e-12)
        assert run.ci_low[k - 1] == pytest.approx(first["ci_low"], rel=1e-9)
        assert run.ci_high[k - 1] == pytest.approx(first["ci_high"], rel=1e-9)
