"""Numbers of the paper report, computed from run results: Table I side by side,
amplitude spectra (MODEL.md section 9), the effect of the initial state, the
roads, the flat-road reference and Fig. 12's per-spring forces. The claims
decided from them are in :mod:`.claims`.
"""

from __future__ import annotations

from collections.abc import Iterator, Mapping

import numpy as np

from cbv_cosim.paper.data import (
    MODELS,
    QUANTITIES,
    SCENARIOS,
    STATS,
    TABLE_I_NOTES,
    paper_value,
)
from cbv_cosim.results import Results

# (scenario, model) -> results of that run.
RunSet = Mapping[tuple[str, str], Results]

SHORT = {"u_v": "body displacement", "u_t": "wheel displacement", "v_v": "body velocity",
         "v_t": "wheel velocity", "a_v": "body acceleration", "a_t": "wheel acceleration",
         "w_mid": "bridge deflection", "v_mid": "bridge velocity",
         "a_mid": "bridge acceleration"}

LOW_BAND = (0.0, 10.0)  # Hz: bridge modes 1-2 and the body mode (6.7 Hz)
HIGH_BAND = (20.0, np.inf)  # Hz: bridge modes 4-5 and the wheel hop (49.8 Hz)
SETTLE_FRACTION = 0.05  # the start transient has settled below 5 % of its peak
SHORT_WAVE = 1.0  # cycle/m: "smoothness" is the roughness of waves shorter than 1 m


def peak(results: Results, column: str) -> float:
    """Largest absolute value of a column over the run."""
    return float(np.max(np.abs(results[column])))


def common_cases(runsets: list[RunSet]) -> Iterator[tuple[str, str, list[Results]]]:
    """``(scenario, model, [its run in each set])`` for every case all the sets have."""
    for sc in SCENARIOS:
        for m in MODELS:
            if all((sc, m) in s for s in runsets):
                yield sc, m, [s[(sc, m)] for s in runsets]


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


# ----------------------------------------------------------------- Fig. 12


def fig12_instants(results: Results) -> dict[str, int]:
    """Time indices Fig. 12 shows: contact centre at midspan, the largest Fz, and the
    largest |Fx| (the most asymmetric footprint)."""
    s = results.scenario
    t = np.asarray(results["t"])
    t_mid = (0.5 * s.bridge.length - s.vehicle.x_start) / s.vehicle.speed
    return {
        "at midspan": int(np.argmin(np.abs(t - t_mid))),
        "largest Fz": int(np.argmax(results["Fz"])),
        "largest |Fx|": int(np.argmax(np.abs(results["Fx"]))),
    }


def footprint_table(results: Results) -> tuple[list[str], np.ndarray]:
    """Per-spring force, vertical and horizontal parts at the Fig. 12 instants:
    header and rows ``[i, xi, f, Fz_i, Fx_i] per instant``."""
    s = results.scenario
    xi = np.asarray(results.spring_offsets)
    lo = s.tire.radius
    sin = xi / lo if s.tire.model == "RNMST" else np.zeros_like(xi)
    cos = np.sqrt(1.0 - sin * sin)
    cols = [np.arange(1, xi.size + 1), xi]
    header = ["spring", "xi_m"]
    for name, i in fig12_instants(results).items():
        f = np.asarray(results.spring_forces[i])
        tag = name.replace(" ", "_").replace("|", "")
        header += [f"f_{tag}_N", f"Fz_{tag}_N", f"Fx_{tag}_N"]
        cols += [f, f * cos, -f * sin]
    return header, np.column_stack(cols)
