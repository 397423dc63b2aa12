"""The report's section beyond the paper: the half car of :mod:`.half_car` on the
paper's two pavements, NSST against RNMST, beside the paper's quarter car.

:func:`rows` holds the numbers of the table, :func:`findings` the values the text
quotes (each sentence chosen by what the numbers say), :func:`add_section` puts
them into the report in the words of ``templates/beyond.txt``.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from cbv_cosim.paper import half_car
from cbv_cosim.paper.data import SCENARIOS
from cbv_cosim.paper.outputs import FIGURES
from cbv_cosim.paper.prose import fill, fill_items
from cbv_cosim.paper.report import Bullets, Heading, Image, Para, Report, Table
from cbv_cosim.paper.runs import PaperRuns
from cbv_cosim.results import Results
from cbv_cosim.results.data import influence_deflection

FIGURE_KEYS = ("half_car_pitch", "half_car_axles")
ROW_VEHICLES = ("half car", "quarter car")
DAF_SMALL = 0.05  # "barely": the DAFs of half and quarter car within 0.05 of each other


def _range(x: np.ndarray) -> tuple[float, float]:
    return float(np.min(x)), float(np.max(x))


def _peak(x: np.ndarray) -> float:
    return float(np.max(np.abs(x)))


def half_car_reference(r: Results) -> float:
    """The half car's static midspan deflection for its DAF: the largest deflection at
    the sensor under the two static axle loads moving quasi-statically (MODEL.md
    sections 12 and 14), an axle counting while it is on the span."""
    b = r.scenario.bridge
    total = np.zeros(len(r["t"]))
    for axle, w in zip(half_car.AXLES, half_car.axle_loads(r.scenario), strict=True):
        x = half_car.column(r, f"x{axle}")
        on = (x >= 0.0) & (x <= b.length)
        g = influence_deflection(b.sensor, np.clip(x, 0.0, b.length), b.length, b.E * b.I)
        total += w * np.where(on, g, 0.0)
    return float(total.max())


def half_car_daf(r: Results) -> float:
    reference = half_car_reference(r)
    return _peak(np.asarray(r["w_mid"])) / reference if reference > 0.0 else float("nan")


def _half_row(sc: str, model: str, r: Results) -> dict:
    loads = half_car.axle_loads(r.scenario)
    fz = [half_car.column(r, f"Fz{a}") for a in half_car.AXLES]
    return {
        "scenario": sc, "model": model, "vehicle": ROW_VEHICLES[0],
        "theta_acc": _range(half_car.column(r, "theta_acc")),
        "a_body": _range(half_car.column(r, "a_b")),
        "Fz": [_range(f) for f in fz], "W": list(loads),
        "load_factor": [_peak(f - w) / w for f, w in zip(fz, loads, strict=True)],
        "daf": half_car_daf(r), "wall_s": r.wall_time_s, "steps": r.scenario.n_steps,
    }


def _quarter_row(sc: str, model: str, r: Results) -> dict:
    v = r.scenario.vehicle
    w = (v.m_v + v.m_t) * v.g
    fz = np.asarray(r["Fz"])
    return {
        "scenario": sc, "model": model, "vehicle": ROW_VEHICLES[1], "theta_acc": None,
        "a_body": _range(np.asarray(r["a_v"])), "Fz": [_range(fz)], "W": [w],
        "load_factor": [_peak(fz - w) / w], "daf": r.daf,
    }


def rows(runs: PaperRuns) -> list[dict]:
    """Per pavement and tire model of the half car runs: the half car's row, then the
    quarter car's (the paper's main run of the same case) where there is one."""
    out = []
    for sc in SCENARIOS:
        for model in half_car.HALF_CAR_MODELS:
            if (sc, model) not in runs.half_car:
                continue
            out.append(_half_row(sc, model, runs.half_car[(sc, model)]))
            if (sc, model) in runs.main:
                out.append(_quarter_row(sc, model, runs.main[(sc, model)]))
    return out


def _pair(lo_hi: tuple[float, float] | None, scale: float = 1.0, fmt: str = ".3g") -> str:
    if lo_hi is None:
        return "–"
    return f"{scale * lo_hi[0]:{fmt}} / {scale * lo_hi[1]:{fmt}}"


def table(table_rows: list[dict]) -> Table:
    body = []
    for r in table_rows:
        fz = r["Fz"] + [None] * (2 - len(r["Fz"]))
        lf = " / ".join(f"{f:.2f}" for f in r["load_factor"])
        body.append([r["scenario"], r["model"], r["vehicle"], _pair(r["theta_acc"]),
                     _pair(r["a_body"]), _pair(fz[0], 1e-3, ".0f"), _pair(fz[1], 1e-3, ".0f"),
                     " / ".join(f"{1e-3 * w:.1f}" for w in r["W"]), lf, f"{r['daf']:.3f}"])
    return Table(["pavement", "model", "vehicle", "θ'' min / max (rad/s²)",
                  "body a min / max (m/s²)", "Fz front min / max (kN)",
                  "Fz rear min / max (kN)", "static W (kN)", "peak |Fz − W|/W", "DAF"],
                 body, caption=fill("beyond.table.caption"))


def _by(table_rows: list[dict], vehicle: str) -> dict[tuple[str, str], dict]:
    return {(r["scenario"], r["model"]): r for r in table_rows if r["vehicle"] == vehicle}


def _choose(section: str, ratios: list[float]) -> str:
    """``section.above`` if every ratio exceeds 1, ``.below`` if none does, else ``.mixed``."""
    if all(x > 1.0 for x in ratios):
        return f"{section}.above"
    if all(x < 1.0 for x in ratios):
        return f"{section}.below"
    return f"{section}.mixed"


def findings(table_rows: list[dict]) -> list[str]:
    """The section's findings, each a filled template chosen by the numbers."""
    half, quarter = _by(table_rows, ROW_VEHICLES[0]), _by(table_rows, ROW_VEHICLES[1])
    out = []
    # 1. Pitch: NSST against RNMST.
    pitch = {sc: _peak(np.array(half[(sc, "NSST")]["theta_acc"]))
             / _peak(np.array(half[(sc, "RNMST")]["theta_acc"]))
             for sc in SCENARIOS if (sc, "NSST") in half and (sc, "RNMST") in half}
    if pitch:
        ratios = list(pitch.values())
        out.append(fill(_choose("beyond.pitch", ratios),
                        parts=", ".join(f"{r:.2f} ({sc})" for sc, r in pitch.items()),
                        ratio_min=min(ratios), ratio_max=max(ratios)))
    # 2. How much of the vertical motion at an axle is pitch: a_1 |theta''| against |a_b|.
    a_1 = half_car.A_1
    share = {k: a_1 * _peak(np.array(r["theta_acc"])) / _peak(np.array(r["a_body"]))
             for k, r in half.items()}
    if share:
        k_max = max(share, key=share.get)
        out.append(fill("beyond.share", a_1=a_1, share_min=min(share.values()),
                        share_max=share[k_max], sc=k_max[0], model=k_max[1]))
    # 3. Body acceleration at the CG against the quarter car's.
    body = {k: _peak(np.array(r["a_body"])) / _peak(np.array(quarter[k]["a_body"]))
            for k, r in half.items() if k in quarter}
    if body:
        ratios = list(body.values())
        out.append(fill(_choose("beyond.body", ratios), ratio_min=min(ratios),
                        ratio_max=max(ratios),
                        parts=", ".join(f"{sc} {m} {r:.2f}" for (sc, m), r in body.items())))
    # 4. Axle loads: NSST against RNMST, and the half car's axles against the quarter car.
    factor = {k: max(r["load_factor"]) for k, r in half.items()}
    by_model = {m: max(f for (_, mm), f in factor.items() if mm == m)
                for m in half_car.HALF_CAR_MODELS if any(mm == m for _, mm in factor)}
    if len(by_model) == 2:
        ratio = by_model["NSST"] / by_model["RNMST"]
        out.append(fill(_choose("beyond.axles", [ratio]), nsst=by_model["NSST"],
                        rnmst=by_model["RNMST"], ratio=ratio))
    vs = {k: max(half[k]["load_factor"]) / quarter[k]["load_factor"][0]
          for k in half if k in quarter}
    if vs:
        ratios = list(vs.values())
        out.append(fill(_choose("beyond.axles_vs_quarter", ratios), ratio_min=min(ratios),
                        ratio_max=max(ratios)))
    # 5. The bridge: DAF of the half car against the quarter car's.
    daf = {k: half[k]["daf"] - quarter[k]["daf"] for k in half if k in quarter}
    if daf:
        diffs = list(daf.values())
        small = max(abs(d) for d in diffs) < DAF_SMALL
        out.append(fill("beyond.daf.small" if small else "beyond.daf.large",
                        diff_min=min(diffs), diff_max=max(diffs),
                        parts=", ".join(f"{sc} {m} {half[(sc, m)]['daf']:.3f} against "
                                        f"{quarter[(sc, m)]['daf']:.3f}"
                                        for (sc, m) in daf)))
    return out


def add_section(rep: Report, runs: PaperRuns, captions: dict[str, str], out_dir: Path) -> None:
    """The section beyond the paper (nothing without half car runs)."""
    if not runs.half_car:
        return
    table_rows = rows(runs)
    # The RNMST run's tire shows the spring count (NSST has one spring).
    any_run = max(runs.half_car.values(), key=lambda r: r.scenario.fleet[0].tire.n_springs)
    h = any_run.scenario.fleet[0].half_car
    tire = any_run.scenario.fleet[0].tire
    rep.add(Heading(2, fill("beyond.heading")))
    rep.add(Para(fill("beyond.marker"), cls="banner"))
    rep.add(Para(fill("beyond.vehicle", m_b=h.m_b, I_b=h.I_b, a_1=h.a_1, a_2=h.a_2,
                      index=h.I_b / (h.m_b * h.a_1 * h.a_2), m_t=h.m_t1, k_s=h.k_s1,
                      c_s=h.c_s1, k_t=tire.k_t, c_t=tire.c_t, n_springs=tire.n_springs,
                      wheelbase=h.wheelbase)))
    wall = sum(r.wall_time_s for r in runs.half_car.values())
    rep.add(Para(fill("beyond.runs", runs=len(runs.half_car), wall_s=wall,
                      method=runs.method)))
    rep.add(table(table_rows))
    rep.add(Heading(3, fill("beyond.findings.heading")), Bullets(findings(table_rows)))
    for key in FIGURE_KEYS:
        name = FIGURES[key]
        if name in captions:
            title = fill(f"beyond.figures.{key}")
            rep.add(Heading(3, title), Image(out_dir / name, captions[name], title))
    rep.add(Heading(3, fill("beyond.notes.heading")), Bullets(fill_items("beyond.notes")))
