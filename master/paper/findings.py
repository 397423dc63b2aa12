"""The numbers the report's text quotes, computed from the runs.

Each function returns the values of one passage of the report (the placeholders
of its template sections, see :mod:`.narrative` and ``templates/``), in the units
the text gives them in (mm, kN, MN/m, %); ``None`` or an empty list where the runs
at hand do not support the passage.
"""

from __future__ import annotations

import numpy as np

from cbv_cosim.paper import models
from cbv_cosim.paper.analysis import common_cases, peak, road_statistics
from cbv_cosim.paper.data import MODELS, PAPER_TEXT, SCENARIOS, STATS, paper_value
from cbv_cosim.paper.runs import PaperRuns

DECAY_WINDOWS = ((0.0, 0.1), (0.1, 0.5), (0.5, 1.0), (1.0, np.inf))  # s


def speed_parameter(runs: PaperRuns, sc: str) -> float:
    """v/(2 f1 L) at the speed of pavement ``sc``."""
    return models.beam(runs.some_scenario()).speed_parameter(SCENARIOS[sc].speed)


def cosim_agreement(runs: PaperRuns) -> list[dict]:
    """Co-simulation against the monolithic run of the same scenario (the Fig. 12
    runs): the largest differences in u_v and a_mid, per pavement."""
    if runs.method == "monolithic":
        return []
    parts = []
    for sc, mono in runs.fig12.items():
        cosim = runs.main.get((sc, mono.scenario.tire.model))
        if cosim is None or len(cosim["t"]) != len(mono["t"]):
            continue
        du = float(np.max(np.abs(np.asarray(cosim["u_v"]) - np.asarray(mono["u_v"]))))
        da = float(np.max(np.abs(np.asarray(cosim["a_mid"]) - np.asarray(mono["a_mid"]))))
        parts.append({"scenario": sc, "du": du, "da": da})
    return parts


def road(runs: PaperRuns) -> dict:
    """Range of both roads over the bridge (mm) and PT2's cut-off."""
    pt = {sc: road_statistics(runs.main[(sc, "NSST")]) for sc in SCENARIOS
          if (sc, "NSST") in runs.main}
    return {
        "pt1_min_mm": 1e3 * pt["PT1"]["min"], "pt1_max_mm": 1e3 * pt["PT1"]["max"],
        "pt2_min_mm": 1e3 * pt["PT2"]["min"], "pt2_max_mm": 1e3 * pt["PT2"]["max"],
        "n_c": runs.main[("PT2", "NSST")].scenario.road.n_c,
    }


def seed_spread(runs: PaperRuns) -> dict | None:
    """Spread of the peak accelerations over the seeds against the factor to the paper."""
    sets = [runs.main] + [runs.seeds[k] for k in sorted(runs.seeds)]
    spread, to_paper = [], []
    for sc, m, results in common_cases(sets):
        for col in ("a_v", "a_t", "a_mid"):
            vals = [peak(r, col) for r in results]
            spread.append(max(vals) / min(vals))
            paper = max(abs(v) for v in (paper_value(sc, m, col, st) for st in STATS)
                        if v is not None)
            to_paper.append(min(vals) / paper)
    if not spread:
        return None
    return {"realisations": len(sets), "spread_max": max(spread),
            "spread_median": np.median(spread), "to_paper_min": min(to_paper),
            "to_paper_max": max(to_paper), "to_paper_median": np.median(to_paper)}


def dt_change(runs: PaperRuns) -> float:
    """Largest relative change of a peak when the time step is halved."""
    changes = [abs(peak(h, c) / peak(runs.main[k], c) - 1.0)
               for k, h in runs.half_dt.items() if k in runs.main
               for c in ("a_v", "a_t", "a_mid", "v_mid")]
    return max(changes) if changes else 0.0


def unloaded_body_max_mm(runs: PaperRuns) -> float | None:
    """Our unloaded runs' largest body displacement (mm), where the paper's Table I
    gives 0 in every column (which only the unloaded start gives); else None."""
    max_zero = all(paper_value(sc, m, "u_v", "max") == 0.0 for sc in SCENARIOS
                   for m in MODELS)
    if not max_zero:
        return None
    return 1e3 * max(r.extrema()["u_v"]["max"] for r in runs.start.values())


def penetration(runs: PaperRuns) -> list[dict]:
    """The unloaded start on a rough road begins with the tire pressed into it: the
    road height at x_start (mm) and NSST's first contact force (kN)."""
    parts = []
    for sc in SCENARIOS:
        r = runs.start.get((sc, "NSST"))
        if r is None or r.road_x is None:
            continue
        x0 = r.scenario.vehicle.x_start
        z0 = float(np.interp(x0, r.road_x, r.road_z))
        fz0 = float(np.asarray(r["Fz"])[0])
        parts.append({"scenario": sc, "z0_mm": 1e3 * z0, "fz0_kn": 1e-3 * fz0})
    return parts


def start_decay(runs: PaperRuns) -> list[dict]:
    """The largest difference in body velocity between the two starts (m/s), PT1,
    per model over the windows DECAY_WINDOWS."""
    parts = []
    for m in MODELS:
        if ("PT1", m) not in runs.start or ("PT1", m) not in runs.main:
            continue
        a, b = runs.main[("PT1", m)], runs.start[("PT1", m)]
        t = np.asarray(a["t"])
        d = np.abs(np.asarray(b["v_v"]) - np.asarray(a["v_v"]))
        values = [float(d[(t >= lo) & (t < hi)].max()) for lo, hi in DECAY_WINDOWS
                  if np.any((t >= lo) & (t < hi))]
        parts.append({"model": m, "values": values})
    return parts


def body_mode(runs: PaperRuns) -> dict:
    """The body mode's damping and decay, and the bridge's damping ratio."""
    s = runs.some_scenario()
    car = models.quarter_car(s)
    return {"body_damping": car.body_damping_ratio,
            "body_time_constant": car.body_time_constant,
            "bridge_damping": s.bridge.damping_ratio}


def roughness(runs: PaperRuns, flat: list[dict]) -> dict:
    """What the roughness does to the bridge acceleration, and the tire force it
    implies: k_t times the RMS of the short waves of PT1."""
    s = runs.some_scenario()
    nsst = runs.main.get(("PT1", "NSST"))
    sigma = road_statistics(nsst)["short_wave_rms"] if nsst is not None else float("nan")
    k_t = s.tire.k_t
    weight = models.quarter_car(s).weight
    parts = []
    for sc in SCENARIOS:
        row = next((r for r in flat if r["scenario"] == sc and r["column"] == "a_mid"), None)
        if row is None or not row["flat"] or row["paper"] is None:
            continue
        parts.append({"scenario": sc, "flat": row["flat"], "rough": row["rough"],
                      "rough_to_flat": row["rough"] / row["flat"], "paper": row["paper"],
                      "paper_to_flat": row["paper"] / row["flat"]})
    return {
        "alpha_pt1": speed_parameter(runs, "PT1"), "alpha_pt2": speed_parameter(runs, "PT2"),
        "parts": parts, "sigma_mm": 1e3 * sigma, "k_t": k_t,
        "force_kn": 1e-3 * k_t * sigma, "force_percent": 100 * k_t * sigma / weight,
        "weight_kn": 1e-3 * weight,
    }


def contact_patch(runs: PaperRuns) -> dict | None:
    """RNMST's patch: springs in contact, patch length, contact stiffness and Fx."""
    facts = {}
    for sc in SCENARIOS:
        r = runs.main.get((sc, "RNMST"))
        if r is None:
            continue
        on = np.asarray(r["n_active"]) > 0
        active = np.asarray(r["n_active"])[on]
        facts[f"{sc}_active_median"] = float(np.median(active)) if active.size else 0.0
        facts[f"{sc}_patch_mm"] = 1e3 * models.contact(r.scenario).patch_length(
            facts[f"{sc}_active_median"])
        stiff = np.asarray(r["contact_stiffness"])[on]
        facts[f"{sc}_stiffness_median"] = float(np.median(stiff)) if stiff.size else 0.0
        facts[f"{sc}_Fx_peak"] = float(np.max(np.abs(np.asarray(r["Fx"]))))
    if not facts:
        return None
    tire = runs.main[("PT1", "RNMST")].scenario.tire
    paper_low, paper_high = PAPER_TEXT["fig11_stiffness_range"]
    return {
        "lo": tire.radius, "lc_mm": 1e3 * tire.footprint_length, "n_springs": tire.n_springs,
        "pt1_active": facts.get("PT1_active_median", 0),
        "pt2_active": facts.get("PT2_active_median", 0),
        "pt1_patch_mm": facts.get("PT1_patch_mm", 0),
        "pt1_stiffness_mn": 1e-6 * facts.get("PT1_stiffness_median", 0),
        "pt2_stiffness_mn": 1e-6 * facts.get("PT2_stiffness_median", 0),
        "k_t_mn": 1e-6 * runs.some_scenario().tire.k_t,
        "paper_low_mn": paper_low / 1e6, "paper_high_mn": paper_high / 1e6,
        "paper_factor": facts.get("PT2_stiffness_median", 0) / paper_high,
        "pt1_fx_kn": 1e-3 * facts.get("PT1_Fx_peak", 0),
        "pt2_fx_kn": 1e-3 * facts.get("PT2_Fx_peak", 0),
    }


def paper_deflection(runs: PaperRuns) -> dict:
    """The paper's RNMST midspan deflection on PT1 against the static one, and our DAFs."""
    s = runs.some_scenario()
    w_static = runs.main[("PT1", "RNMST")].static_midspan_deflection
    p_rnmst = abs(paper_value("PT1", "RNMST", "w_mid", "min"))
    car = models.quarter_car(s)
    return {"paper_w": p_rnmst, "paper_to_static": p_rnmst / w_static,
            "mass": car.m_v + car.m_t, "static_w": w_static,
            "alpha_pt1": speed_parameter(runs, "PT1"),
            "dafs": [{"model": m, "daf": runs.main[("PT1", m)].daf} for m in MODELS],
            "weight_kn": 1e-3 * car.weight}


def lowest_offsets(runs: PaperRuns) -> list[dict]:
    """Lowest positions, RNMST minus NMST (mm), the paper's and ours, per pavement."""
    def diff(source, sc: str, col: str) -> float:
        return 1e3 * (source("RNMST", sc, col) - source("NMST", sc, col))

    def paper(m, sc, col):
        return paper_value(sc, m, col, "min")

    def ours(m, sc, col):
        return runs.main[(sc, m)].extrema()[col]["min"]

    return [{"scenario": sc, "paper_body_mm": diff(paper, sc, "u_v"),
             "paper_bridge_mm": diff(paper, sc, "w_mid"), "ours_body_mm": diff(ours, sc, "u_v"),
             "ours_bridge_mm": diff(ours, sc, "w_mid")} for sc in SCENARIOS]
