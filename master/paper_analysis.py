"""Numbers of the paper report, computed from run results: Table I side by side,
amplitude spectra (MODEL.md section 9), the effect of the initial state, and
the paper's qualitative claims decided from our numbers.

Every claim has a stated rule with explicit thresholds; the verdict is what
the rule gives on the results at hand, never a fixed text.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field

import numpy as np

from .paper_data import (
    MODELS,
    PAPER_TEXT,
    QUANTITIES,
    SCENARIOS,
    STATS,
    TABLE_I_NOTES,
    paper_value,
)
from .results import Results

# (scenario, model) -> results of that run.
RunSet = Mapping[tuple[str, str], Results]

ACCELERATIONS = ("a_v", "a_t", "a_mid")
RATES = ("v_v", "v_t", "v_mid", "a_v", "a_t", "a_mid")
SHORT = {"u_v": "body displacement", "u_t": "wheel displacement", "v_v": "body velocity",
         "v_t": "wheel velocity", "a_v": "body acceleration", "a_t": "wheel acceleration",
         "w_mid": "bridge deflection", "v_mid": "bridge velocity",
         "a_mid": "bridge acceleration"}

# Thresholds of the claim rules.
CLOSE_FACTOR = 2.0  # "similar": peak values within a factor of 2 of each other
FAR_FACTOR = 2.0  # "far below": at least a factor of 2 smaller
LOW_BAND = (0.0, 10.0)  # Hz: bridge modes 1-2 and the body mode (6.7 Hz)
HIGH_BAND = (20.0, np.inf)  # Hz: bridge modes 4-5 and the wheel hop (49.8 Hz)
HF_CUT = 0.5  # "cuts the high-frequency content": at most half the band RMS of NSST
SETTLE_FRACTION = 0.05  # the start transient has settled below 5 % of its peak
SHORT_WAVE = 1.0  # cycle/m: "smoothness" is the roughness of waves shorter than 1 m


def peak(results: Results, column: str) -> float:
    """Largest absolute value of a column over the run."""
    return float(np.max(np.abs(results[column])))


# ----------------------------------------------------------------- Table I


def fmt(value: float | None) -> str:
    """Four significant digits, as the paper prints them; scientific when tiny."""
    if value is None:
        return "n/a"
    if value == 0.0:
        return "0"
    if abs(value) < 1e-3 or abs(value) >= 1e4:
        return f"{value:.4e}"
    return f"{value:.4g}"


def fmt_paper(value: float | None) -> str:
    """A paper value with the digits it was printed with."""
    if value is None:
        return "n/a"
    if value == 0.0:
        return "0"
    if abs(value) < 1e-3:
        return f"{value:.4e}"
    return f"{value:.6g}"


def table1_rows(main: RunSet, start: RunSet | None = None) -> list[dict]:
    """One row per cell of the paper's Table I: 2 scenarios x 3 models x 9
    quantities x (min, max), with the paper's value beside ours."""
    rows = []
    for sc in SCENARIOS:
        for model in MODELS:
            ours = main[(sc, model)].extrema()
            unl = start[(sc, model)].extrema() if start and (sc, model) in start else None
            for q in QUANTITIES:
                for stat in STATS:
                    paper = paper_value(sc, model, q.column, stat)
                    note = TABLE_I_NOTES.get((sc, model, q.column, stat))
                    value = ours[q.column][stat]
                    rows.append({
                        "scenario": sc,
                        "model": model,
                        "quantity": q.label,
                        "column": q.column,
                        "unit": q.unit,
                        "stat": stat,
                        "ours_static": value,
                        "ours_unloaded": None if unl is None else unl[q.column][stat],
                        "paper": paper,
                        "ratio_static_to_paper": (
                            value / paper if paper not in (None, 0.0) else None),
                        "paper_printed": "" if note is None else note.printed,
                        "paper_uncertain": bool(note and note.uncertain),
                        "note": "" if note is None else note.note,
                    })
    return rows


# ----------------------------------------------------------------- spectra


def amplitude_spectrum(y: np.ndarray, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum: a sinusoid of amplitude ``A`` gives a line
    of height ``A`` (mean removed, no window, as the paper's Figs 9-10)."""
    y = np.asarray(y, dtype=float)
    y = y - y.mean()
    n = y.size
    amp = 2.0 * np.abs(np.fft.rfft(y)) / n
    amp[0] /= 2.0
    if n % 2 == 0:
        amp[-1] /= 2.0
    return np.fft.rfftfreq(n, dt), amp


def band_rms(f: np.ndarray, amp: np.ndarray, band: tuple[float, float]) -> float:
    """RMS of the signal's part in ``band`` (Parseval: a line of height A has RMS A/sqrt 2)."""
    inside = (f >= band[0]) & (f < band[1])
    return float(np.sqrt(0.5 * np.sum(amp[inside] ** 2)))


def bands(results: Results, column: str) -> tuple[float, float]:
    f, amp = amplitude_spectrum(results[column], results.scenario.simulation.dt)
    return band_rms(f, amp, LOW_BAND), band_rms(f, amp, HIGH_BAND)


# ----------------------------------------------------------------- initial state


def settle_time(static: Results, unloaded: Results, column: str = "v_v") -> float:
    """Time after which the unloaded start's ``column`` stays within
    ``SETTLE_FRACTION`` of its largest departure from the static start's."""
    d = np.abs(np.asarray(unloaded[column]) - np.asarray(static[column]))
    if d.size == 0 or d.max() == 0.0:
        return 0.0
    above = np.nonzero(d > SETTLE_FRACTION * d.max())[0]
    t = np.asarray(static["t"])
    return float(t[above[-1]]) if above.size else 0.0


def initial_state_rows(main: RunSet, start: RunSet) -> list[dict]:
    """Static against unloaded start, per scenario and model."""
    rows = []
    for sc in SCENARIOS:
        for model in MODELS:
            if (sc, model) not in start:
                continue
            s, u = main[(sc, model)], start[(sc, model)]
            es, eu = s.extrema(), u.extrema()
            cells = [(q.column, stat) for q in QUANTITIES for stat in STATS]
            changed = sum(
                1 for col, stat in cells
                if abs(eu[col][stat] - es[col][stat])
                > 0.05 * max(abs(es[col][stat]), abs(eu[col][stat]), 1e-12)
            )
            rows.append({
                "scenario": sc, "model": model,
                "u_v_min_static": es["u_v"]["min"], "u_v_min_unloaded": eu["u_v"]["min"],
                "v_v_peak_static": peak(s, "v_v"), "v_v_peak_unloaded": peak(u, "v_v"),
                "a_v_peak_static": peak(s, "a_v"), "a_v_peak_unloaded": peak(u, "a_v"),
                "a_t_peak_static": peak(s, "a_t"), "a_t_peak_unloaded": peak(u, "a_t"),
                "a_mid_peak_static": peak(s, "a_mid"), "a_mid_peak_unloaded": peak(u, "a_mid"),
                "Fz_peak_static": peak(s, "Fz"), "Fz_peak_unloaded": peak(u, "Fz"),
                "settle_time_s": settle_time(s, u),
                "cells_changed": changed, "cells": len(cells),
            })
    return rows


# ----------------------------------------------------------------- claims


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


def _verdict(passed: list[bool]) -> str:
    if passed and all(passed):
        return "confirmed"
    if any(passed):
        return "partly confirmed"
    return "not confirmed"


def _ratio(a: float, b: float) -> float:
    return a / b if b else np.inf


def _claim_close(main: RunSet) -> Claim:
    passed, ev, nums = [], [], {}
    for sc in SCENARIOS:
        parts = []
        for col in RATES:
            r = _ratio(peak(main[(sc, "RNMST")], col), peak(main[(sc, "NMST")], col))
            ok = 1.0 / CLOSE_FACTOR <= r <= CLOSE_FACTOR
            passed.append(ok)
            nums[f"{sc}_{col}_rnmst_over_nmst"] = r
            parts.append(f"{SHORT[col]} {r:.2f}{'' if ok else ' (outside)'}")
        ev.append(f"{sc}, peak RNMST/NMST: " + ", ".join(parts))
    return Claim(
        "rnmst_nmst_similar",
        "RNMST and NMST give generally similar responses (abstract; Table I: RNMST/NMST "
        "peak ratios 0.69-0.93).",
        f"peak |velocity| and |acceleration| of body, wheel and bridge of RNMST within a "
        f"factor {CLOSE_FACTOR:g} of NMST's, in both scenarios (12 ratios)",
        _verdict(passed), ev, nums,
    )


def _claim_nsst_far(main: RunSet) -> Claim:
    passed, ev, nums = [], [], {}
    for sc in SCENARIOS:
        parts = []
        for col in ACCELERATIONS:
            p_nsst = peak(main[(sc, "NSST")], col)
            r_nmst = _ratio(p_nsst, peak(main[(sc, "NMST")], col))
            r_rnmst = _ratio(p_nsst, peak(main[(sc, "RNMST")], col))
            ok = r_nmst >= FAR_FACTOR and r_rnmst >= FAR_FACTOR
            passed.append(ok)
            nums[f"{sc}_{col}_nsst_over_nmst"] = r_nmst
            nums[f"{sc}_{col}_nsst_over_rnmst"] = r_rnmst
            parts.append(f"{SHORT[col]} {r_nmst:.2f} / {r_rnmst:.2f}{'' if ok else ' (no)'}")
        ev.append(f"{sc}, peak NSST/NMST and NSST/RNMST: " + ", ".join(parts))
    ev.append(
        "the paper's NSST/RNMST ratio of the largest bridge acceleration: "
        f"{PAPER_TEXT['pt1_bridge_acc_ratio_nsst_rnmst']:g} (PT1), "
        f"{PAPER_TEXT['pt2_bridge_acc_ratio_nsst_rnmst']:g} (PT2); ours "
        f"{nums['PT1_a_mid_nsst_over_rnmst']:.2f} and {nums['PT2_a_mid_nsst_over_rnmst']:.2f} "
        "(ratio of peak |a|)"
    )
    return Claim(
        "nsst_far_above",
        "NSST's accelerations are far above NMST's and RNMST's (Table I, sections IV-A, "
        "IV-B: factors 4.8 to 23).",
        f"peak |acceleration| of body, wheel and bridge of NSST at least {FAR_FACTOR:g} "
        "times that of both NMST and RNMST, in both scenarios (6 comparisons)",
        _verdict(passed), ev, nums,
    )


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
    return Claim(
        "rnmst_smallest",
        "RNMST gives smaller velocity and acceleration responses than NMST (and NSST) "
        "(sections IV-A, VI; every such cell of Table I).",
        "peak |velocity| and |acceleration| of body, wheel and bridge of RNMST not above "
        "NMST's, in both scenarios (12 comparisons)",
        _verdict(passed), ev, nums,
    )


def _claim_hf(main: RunSet) -> Claim:
    passed, ev, nums = [], [], {}
    for sc in SCENARIOS:
        parts = []
        for col in ACCELERATIONS:
            lo_r, hi_r = bands(main[(sc, "RNMST")], col)
            lo_s, hi_s = bands(main[(sc, "NSST")], col)
            lo, hi = _ratio(lo_r, lo_s), _ratio(hi_r, hi_s)
            ok = hi <= HF_CUT and 1.0 / CLOSE_FACTOR <= lo <= CLOSE_FACTOR
            passed.append(ok)
            nums[f"{sc}_{col}_low_rnmst_over_nsst"] = lo
            nums[f"{sc}_{col}_high_rnmst_over_nsst"] = hi
            parts.append(f"{SHORT[col]} {lo:.2f} / {hi:.2f}{'' if ok else ' (no)'}")
        ev.append(f"{sc}, RNMST/NSST band RMS below {LOW_BAND[1]:g} Hz / above "
                  f"{HIGH_BAND[0]:g} Hz: " + ", ".join(parts))
    return Claim(
        "rnmst_cuts_high_frequencies",
        "RNMST keeps the low-frequency content of the accelerations and cuts the "
        "high-frequency content markedly (section IV-C, Figs 9-10).",
        f"against NSST, the RMS of the acceleration spectrum above {HIGH_BAND[0]:g} Hz at "
        f"most {HF_CUT:g} times, and below {LOW_BAND[1]:g} Hz within a factor "
        f"{CLOSE_FACTOR:g}, for body, wheel and bridge in both scenarios",
        _verdict(passed), ev, nums,
    )


def _claim_hf_same(main: RunSet) -> Claim:
    passed, ev, nums = [], [], {}
    for sc in SCENARIOS:
        parts = []
        for col in ACCELERATIONS:
            hi = _ratio(bands(main[(sc, "RNMST")], col)[1], bands(main[(sc, "NMST")], col)[1])
            ok = 1.0 / CLOSE_FACTOR <= hi <= CLOSE_FACTOR
            passed.append(ok)
            nums[f"{sc}_{col}_high_rnmst_over_nmst"] = hi
            parts.append(f"{SHORT[col]} {hi:.2f}{'' if ok else ' (outside)'}")
        ev.append(f"{sc}, RNMST/NMST band RMS above {HIGH_BAND[0]:g} Hz: " + ", ".join(parts))
    return Claim(
        "rnmst_nmst_same_high_frequencies",
        "RNMST and NMST have approximately the same high-frequency content "
        "(section IV-C).",
        f"RMS of the acceleration spectrum above {HIGH_BAND[0]:g} Hz of RNMST within a "
        f"factor {CLOSE_FACTOR:g} of NMST's, body, wheel and bridge, both scenarios",
        _verdict(passed), ev, nums,
    )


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
    return Claim(
        "bridge_deflection_order",
        "On PT2 the bridge deflection is largest with NSST and smallest with RNMST "
        "(section IV-B, Fig. 8b).",
        "largest |w_mid| ordered NSST >= NMST >= RNMST on PT2",
        _verdict(passed), ev, nums,
    )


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
    return Claim(
        "separation",
        "On PT2 the tire separates from the road; contact force and contact stiffness "
        "drop to zero meanwhile (sections IV-B, IV-D, Fig. 11; at 0.2-0.4 s).",
        "on PT2 at least one tire model has time points with no spring in contact, and at "
        "all of them Fz = 0 and the contact stiffness = 0",
        _verdict(passed if passed else [False]), ev, nums,
    )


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
    return Claim(
        "body_lowest_after_midspan",
        "On PT1 the body's lowest position is reached past midspan, not at it "
        "(section IV-A, Fig. 5a-b).",
        "contact position at min u_v beyond L/2 for all three models on PT1",
        _verdict(passed), ev, nums,
    )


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
    return Claim(
        "start_transient_short",
        f"After the unloaded start the vehicle's velocity settles within {limit:g} s "
        "(section IV-A, Fig. 5c-d).",
        f"body velocity of the unloaded start stays within {100 * SETTLE_FRACTION:g} % of "
        f"its largest departure from the static start's after {limit:g} s, all models, PT1",
        _verdict(passed if passed else [False]), ev, nums,
    )


def road_statistics(results: Results) -> dict[str, float]:
    """Range over the bridge, and RMS of the short waves (shorter than 1/SHORT_WAVE m)."""
    x, z = np.asarray(results.road_x), np.asarray(results.road_z)
    L = results.scenario.bridge.length
    on = (x >= 0.0) & (x <= L)
    zb = z[on]
    dx = float(np.median(np.diff(x)))
    spec = np.fft.rfft(zb - zb.mean())
    n = np.fft.rfftfreq(zb.size, dx)
    short = np.fft.irfft(np.where(n >= SHORT_WAVE, spec, 0.0), zb.size)
    return {"min": float(zb.min()), "max": float(zb.max()), "std": float(zb.std()),
            "short_wave_rms": float(np.sqrt(np.mean(short**2)))}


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
    return Claim(
        "pt2_smoother",
        "PT2 is obviously smoother than PT1 (section III, Figs 3-4).",
        f"PT2 has both the smaller range over the bridge and the smaller RMS of the waves "
        f"shorter than {1 / SHORT_WAVE:g} m",
        _verdict([range_ok, short_ok]), ev, nums,
    )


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


def flat_road_rows(main: RunSet, flat: RunSet) -> list[dict]:
    """Rough against flat road, same vehicle (RNMST): how much of each peak the
    roughness causes."""
    rows = []
    for sc in SCENARIOS:
        if (sc, "RNMST") not in flat:
            continue
        rough, smooth = main[(sc, "RNMST")], flat[(sc, "RNMST")]
        for col in ("a_v", "a_t", "a_mid", "v_mid", "Fz"):
            rows.append({"scenario": sc, "column": col, "flat": peak(smooth, col),
                         "rough": peak(rough, col),
                         "paper": _paper_peak(sc, "RNMST", col)})
        rows.append({"scenario": sc, "column": "daf", "flat": smooth.daf, "rough": rough.daf,
                     "paper": None})
    return rows


def _paper_peak(sc: str, model: str, col: str) -> float | None:
    try:
        values = [paper_value(sc, model, col, s) for s in STATS]
    except KeyError:
        return None
    values = [abs(v) for v in values if v is not None]
    return max(values) if values else None
