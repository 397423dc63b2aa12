"""The seed paper's qualitative claims, each decided from our numbers.

Every claim has a stated rule with explicit thresholds; the verdict is what
the rule gives on the results at hand, never a fixed text.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from cbv_cosim.paper.analysis import (
    HIGH_BAND,
    LOW_BAND,
    SETTLE_FRACTION,
    SHORT,
    SHORT_WAVE,
    RunSet,
    bands,
    peak,
    road_statistics,
    settle_time,
)
from cbv_cosim.paper.data import MODELS, PAPER_TEXT, SCENARIOS
from cbv_cosim.paper.prose import fill

ACCELERATIONS = ("a_v", "a_t", "a_mid")
RATES = ("v_v", "v_t", "v_mid", "a_v", "a_t", "a_mid")

# Thresholds of the claim rules.
CLOSE_FACTOR = 2.0  # "similar": peak values within a factor of 2 of each other
FAR_FACTOR = 2.0  # "far below": at least a factor of 2 smaller
HF_CUT = 0.5  # "cuts the high-frequency content": at most half the band RMS of NSST
# ... as the rules' words (templates/claims.txt) give them.
THRESHOLDS = {"close_factor": CLOSE_FACTOR, "far_factor": FAR_FACTOR, "hf_cut": HF_CUT,
              "low_band": LOW_BAND[1], "high_band": HIGH_BAND[0],
              "settle_percent": 100 * SETTLE_FRACTION,
              "settling_limit": PAPER_TEXT["pt1_settling_time_s"],
              "short_wave_m": 1 / SHORT_WAVE}

# A rule's test of one scenario and column: (passed, numbers, evidence text).
Check = Callable[[str, str], tuple[bool, dict[str, float], str]]

@dataclass
class Claim:
    key: str
    paper: str  # what the paper says, and where
    rule: str  # how we decide it
    verdict: str  # "confirmed", "partly confirmed", "not confirmed"
    evidence: list[str] = field(default_factory=list)
    numbers: dict[str, float] = field(default_factory=dict)

    @property
    def confirmed(self) -> bool:
        return self.verdict == "confirmed"


def _claim(key: str, passed: list[bool], evidence: list[str],
           numbers: dict[str, float]) -> Claim:
    """Claim ``key``, its words from the templates (``claims.<key>.paper``, ``.rule``)."""
    return Claim(key, fill(f"claims.{key}.paper", **THRESHOLDS),
                 fill(f"claims.{key}.rule", **THRESHOLDS), _verdict(passed), evidence, numbers)


def _verdict(passed: list[bool]) -> str:
    if passed and all(passed):
        return "confirmed"
    if any(passed):
        return "partly confirmed"
    return "not confirmed"


def _ratio(a: float, b: float) -> float:
    return a / b if b else np.inf


def _close(r: float) -> bool:
    return 1.0 / CLOSE_FACTOR <= r <= CLOSE_FACTOR


def _by_column(columns: tuple[str, ...], label: str,
               check: Check) -> tuple[list[bool], list[str], dict[str, float]]:
    """``check`` on every scenario and column: the verdicts, one evidence line a
    scenario (``"<sc>, <label>: "`` and the columns' texts) and the numbers."""
    passed, ev, nums = [], [], {}
    for sc in SCENARIOS:
        parts = []
        for col in columns:
            ok, numbers, text = check(sc, col)
            passed.append(ok)
            nums.update(numbers)
            parts.append(text)
        ev.append(f"{sc}, {label}: " + ", ".join(parts))
    return passed, ev, nums


def _claim_close(main: RunSet) -> Claim:
    def check(sc: str, col: str) -> tuple[bool, dict[str, float], str]:
        r = _ratio(peak(main[(sc, "RNMST")], col), peak(main[(sc, "NMST")], col))
        ok = _close(r)
        text = f"{SHORT[col]} {r:.2f}{'' if ok else ' (outside)'}"
        return ok, {f"{sc}_{col}_rnmst_over_nmst": r}, text

    passed, ev, nums = _by_column(RATES, "peak RNMST/NMST", check)
    return _claim("rnmst_nmst_similar", passed, ev, nums)


def _claim_nsst_far(main: RunSet) -> Claim:
    def check(sc: str, col: str) -> tuple[bool, dict[str, float], str]:
        p_nsst = peak(main[(sc, "NSST")], col)
        r_nmst = _ratio(p_nsst, peak(main[(sc, "NMST")], col))
        r_rnmst = _ratio(p_nsst, peak(main[(sc, "RNMST")], col))
        ok = r_nmst >= FAR_FACTOR and r_rnmst >= FAR_FACTOR
        text = f"{SHORT[col]} {r_nmst:.2f} / {r_rnmst:.2f}{'' if ok else ' (no)'}"
        return ok, {f"{sc}_{col}_nsst_over_nmst": r_nmst,
                    f"{sc}_{col}_nsst_over_rnmst": r_rnmst}, text

    passed, ev, nums = _by_column(ACCELERATIONS, "peak NSST/NMST and NSST/RNMST", check)
    ev.append(
        "the paper's NSST/RNMST ratio of the largest bridge acceleration: "
        f"{PAPER_TEXT['pt1_bridge_acc_ratio_nsst_rnmst']:g} (PT1), "
        f"{PAPER_TEXT['pt2_bridge_acc_ratio_nsst_rnmst']:g} (PT2); ours "
        f"{nums['PT1_a_mid_nsst_over_rnmst']:.2f} and {nums['PT2_a_mid_nsst_over_rnmst']:.2f} "
        "(ratio of peak |a|)"
    )
    return _claim("nsst_far_above", passed, ev, nums)


def _claim_rnmst_smallest(main: RunSet) -> Claim:
    passed, ev, nums = [], [], {}
    for sc in SCENARIOS:
        smaller = []
        for col in RATES:
            r = _ratio(peak(main[(sc, "RNMST")], col), peak(main[(sc, "NMST")], col))
            nums[f"{sc}_{col}_rnmst_over_nmst"] = r
            passed.append(r <= 1.0)
            if r <= 1.0:
                smaller.append(SHORT[col])
        ev.append(f"{sc}: RNMST below NMST in {len(smaller)} of {len(RATES)} peaks"
                  + (f" ({', '.join(smaller)})" if smaller else ""))
    return _claim("rnmst_smallest", passed, ev, nums)


def _claim_hf(main: RunSet) -> Claim:
    def check(sc: str, col: str) -> tuple[bool, dict[str, float], str]:
        lo_r, hi_r = bands(main[(sc, "RNMST")], col)
        lo_s, hi_s = bands(main[(sc, "NSST")], col)
        lo, hi = _ratio(lo_r, lo_s), _ratio(hi_r, hi_s)
        ok = hi <= HF_CUT and _close(lo)
        text = f"{SHORT[col]} {lo:.2f} / {hi:.2f}{'' if ok else ' (no)'}"
        return ok, {f"{sc}_{col}_low_rnmst_over_nsst": lo,
                    f"{sc}_{col}_high_rnmst_over_nsst": hi}, text

    passed, ev, nums = _by_column(
        ACCELERATIONS, f"RNMST/NSST band RMS below {LOW_BAND[1]:g} Hz / above "
                       f"{HIGH_BAND[0]:g} Hz", check)
    return _claim("rnmst_cuts_high_frequencies", passed, ev, nums)


def _claim_hf_same(main: RunSet) -> Claim:
    def check(sc: str, col: str) -> tuple[bool, dict[str, float], str]:
        hi = _ratio(bands(main[(sc, "RNMST")], col)[1], bands(main[(sc, "NMST")], col)[1])
        ok = _close(hi)
        text = f"{SHORT[col]} {hi:.2f}{'' if ok else ' (outside)'}"
        return ok, {f"{sc}_{col}_high_rnmst_over_nmst": hi}, text

    passed, ev, nums = _by_column(ACCELERATIONS,
                                  f"RNMST/NMST band RMS above {HIGH_BAND[0]:g} Hz", check)
    return _claim("rnmst_nmst_same_high_frequencies", passed, ev, nums)


def _claim_bridge_order(main: RunSet) -> Claim:
    nums = {f"{sc}_{m}_w_mid_peak_mm": 1e3 * peak(main[(sc, m)], "w_mid")
            for sc in SCENARIOS for m in MODELS}
    ev, passed = [], []
    for sc in SCENARIOS:
        vals = [nums[f"{sc}_{m}_w_mid_peak_mm"] for m in MODELS]
        ok = vals[0] >= vals[1] >= vals[2]
        if sc == "PT2":
            passed.append(ok)
        spread = max(vals) - min(vals)
        ev.append(f"{sc}: largest midspan deflection NSST {vals[0]:.3f}, NMST {vals[1]:.3f}, "
                  f"RNMST {vals[2]:.3f} mm (spread {spread:.3f} mm)"
                  + ("" if sc == "PT2" else ", for reference"))
    return _claim("bridge_deflection_order", passed, ev, nums)


def _claim_separation(main: RunSet) -> Claim:
    ev, nums, passed = [], {}, []
    for sc in SCENARIOS:
        parts = []
        for m in MODELS:
            r = main[(sc, m)]
            sep = np.asarray(r["n_active"]) <= 0
            dt = r.scenario.simulation.dt
            nums[f"{sc}_{m}_separated_s"] = float(sep.sum() * dt)
            if sep.any():
                zero = bool(np.all(np.asarray(r["Fz"])[sep] == 0.0)
                            and np.all(np.asarray(r["contact_stiffness"])[sep] == 0.0))
                parts.append(f"{m} {sep.sum() * dt:.3f} s"
                             + ("" if zero else " (force or stiffness not zero!)"))
                if sc == "PT2":
                    passed.append(zero)
            else:
                parts.append(f"{m} none")
        ev.append(f"{sc}, time in separation: " + ", ".join(parts))
    return _claim("separation", passed or [False], ev, nums)


def _claim_late_minimum(main: RunSet) -> Claim:
    ev, nums, passed = [], {}, []
    parts = []
    for m in MODELS:
        r = main[("PT1", m)]
        i = int(np.argmin(r["u_v"]))
        x = float(r["x"][i])
        L = r.scenario.bridge.length
        nums[f"PT1_{m}_x_at_min_u_v"] = x
        passed.append(x > 0.5 * L)
        parts.append(f"{m} x = {x:.2f} m")
    ev.append(f"PT1, contact position at the lowest body position: {', '.join(parts)} "
              f"(midspan {0.5 * main[('PT1', 'NSST')].scenario.bridge.length:g} m)")
    return _claim("body_lowest_after_midspan", passed, ev, nums)


def _claim_settling(main: RunSet, start: RunSet) -> Claim:
    ev, nums, passed = [], {}, []
    limit = PAPER_TEXT["pt1_settling_time_s"]
    parts = []
    for m in MODELS:
        if ("PT1", m) not in start:
            continue
        ts = settle_time(main[("PT1", m)], start[("PT1", m)])
        nums[f"PT1_{m}_settle_s"] = ts
        passed.append(ts < limit)
        parts.append(f"{m} {ts:.2f} s")
    ev.append("PT1, unloaded start: body velocity within "
              f"{100 * SETTLE_FRACTION:g} % (of its largest departure) of the static start's "
              f"after {', '.join(parts)}")
    return _claim("start_transient_short", passed or [False], ev, nums)


def _claim_smoother(main: RunSet) -> Claim:
    s1 = road_statistics(main[("PT1", "NSST")])
    s2 = road_statistics(main[("PT2", "NSST")])
    nums = {f"{k}_{q}": v for k, s in (("PT1", s1), ("PT2", s2)) for q, v in s.items()}
    range_ok = (s2["max"] - s2["min"]) < (s1["max"] - s1["min"])
    short_ok = s2["short_wave_rms"] < s1["short_wave_rms"]
    ev = [
        f"over the bridge, PT1 spans {1e3 * s1['min']:.2f} to {1e3 * s1['max']:.2f} mm "
        f"(std {1e3 * s1['std']:.2f} mm), PT2 {1e3 * s2['min']:.2f} to "
        f"{1e3 * s2['max']:.2f} mm (std {1e3 * s2['std']:.2f} mm); the paper: -10 to 10 mm "
        "and -4 to 5 mm",
        f"RMS of the waves shorter than {1 / SHORT_WAVE:g} m: PT1 "
        f"{1e3 * s1['short_wave_rms']:.3f} mm, PT2 {1e3 * s2['short_wave_rms']:.3f} mm",
    ]
    return _claim("pt2_smoother", [range_ok, short_ok], ev, nums)


def evaluate_claims(main: RunSet, start: RunSet | None = None) -> list[Claim]:
    """The paper's qualitative claims, each decided by its rule on our results.

    ``main``: static-start runs of both scenarios and all models (with road
    profiles); ``start``: unloaded-start runs (for the start-transient claim).
    """
    claims = [
        _claim_close(main),
        _claim_nsst_far(main),
        _claim_rnmst_smallest(main),
        _claim_hf(main),
        _claim_hf_same(main),
        _claim_bridge_order(main),
        _claim_separation(main),
        _claim_late_minimum(main),
    ]
    if start:
        claims.append(_claim_settling(main, start))
    claims.append(_claim_smoother(main))
    return claims
