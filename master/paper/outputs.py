"""The files ``cbv paper`` writes besides Table I and the report: their names, the
figures (drawn in parallel processes), Fig. 12's per-spring forces and the claims."""

from __future__ import annotations

import importlib
import json
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

from cbv_cosim.paper.analysis import footprint_table
from cbv_cosim.paper.claims import Claim
from cbv_cosim.paper.data import MODELS
from cbv_cosim.paper.runs import PaperRuns
from cbv_cosim.results import Results

FIGURES = {
    "fig03": "fig03_road_pt1.png",
    "fig04": "fig04_road_pt2.png",
    "fig05": "fig05_vehicle_pt1.png",
    "fig06": "fig06_bridge_pt1.png",
    "fig07": "fig07_vehicle_pt2.png",
    "fig08": "fig08_bridge_pt2.png",
    "fig09": "fig09_spectra_pt1.png",
    "fig10": "fig10_spectra_pt2.png",
    "fig11": "fig11_contact.png",
    "fig12": "fig12_footprint_forces.png",
    "start": "initial_state.png",
    "table1": "table1_overview.png",
    # Beyond the paper (:mod:`.beyond`): the half car.
    "half_car_pitch": "beyond_half_car_pitch.png",
    "half_car_axles": "beyond_half_car_axle_loads.png",
}
TABLE_MD, TABLE_CSV = "table1.md", "table1.csv"
REPORT_MD, REPORT_HTML, CLAIMS_JSON = "report.md", "report.html", "claims.json"

# The modules of the figure functions (imported where a figure is drawn: matplotlib).
FIGURE_MODULES = ("cbv_cosim.paper.figures", "cbv_cosim.paper.figures_contact",
                  "cbv_cosim.paper.figures_half_car")


# ----------------------------------------------------------------- figures


def figure_tasks(runs: PaperRuns, out_dir: Path, method: str) -> list[tuple[str, str, tuple]]:
    """``(figure key, figure function name, arguments)`` of every figure."""
    def by_model(sc: str) -> dict[str, Results]:
        return {m: runs.main[(sc, m)] for m in MODELS if (sc, m) in runs.main}

    def path(key: str) -> Path:
        return out_dir / FIGURES[key]

    tasks = [("table1", "fig_table1", (runs.main, path("table1")))]
    for sc, fig_road, fig_v, fig_b, fig_s, nums in (
        ("PT1", "fig03", "fig05", "fig06", "fig09", (5, 6, 9)),
        ("PT2", "fig04", "fig07", "fig08", "fig10", (7, 8, 10)),
    ):
        models = by_model(sc)
        tasks += [
            (fig_road, "fig_road", (sc, models["NSST"], path(fig_road))),
            (fig_v, "fig_vehicle", (sc, models, path(fig_v), nums[0])),
            (fig_b, "fig_bridge", (sc, models, path(fig_b), nums[1])),
            (fig_s, "fig_spectra", (sc, models, path(fig_s), nums[2])),
        ]
    tasks.append(("fig11", "fig_contact", (runs.main, path("fig11"))))
    tasks.append(("fig12", "fig_footprint", (runs.fig12, path("fig12"), method)))
    if runs.start:
        tasks.append(("start", "fig_initial_state", (runs.main, runs.start, path("start"))))
    if runs.half_car:
        tasks.append(("half_car_pitch", "fig_half_car_pitch", (runs.half_car,
                                                               path("half_car_pitch"))))
        tasks.append(("half_car_axles", "fig_half_car_axles", (runs.half_car,
                                                               path("half_car_axles"))))
    return tasks


def draw_figure(function: str, args: tuple) -> str:
    """One figure (a worker process calls this); returns its caption."""
    for name in FIGURE_MODULES:
        module = importlib.import_module(name)
        if hasattr(module, function):
            return getattr(module, function)(*args)
    raise ValueError(f"no figure function {function!r} in {', '.join(FIGURE_MODULES)}")


def write_figures(runs: PaperRuns, out_dir: Path, method: str, jobs: int = 1) -> dict[str, str]:
    """Every figure, in ``jobs`` processes; ``{file name: caption}`` in report order."""
    tasks = figure_tasks(runs, out_dir, method)
    if jobs <= 1:
        captions = [draw_figure(fn, args) for _, fn, args in tasks]
    else:
        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(draw_figure, fn, args) for _, fn, args in tasks]
            captions = [f.result() for f in futures]
    return {FIGURES[key]: caption for (key, _, _), caption in zip(tasks, captions, strict=True)}


def write_fig12_data(runs: PaperRuns, out_dir: Path) -> list[Path]:
    """``fig12_spring_forces_<pt>.csv``: the per-spring forces Fig. 12 shows."""
    paths = []
    for sc, r in runs.fig12.items():
        header, table = footprint_table(r)
        path = out_dir / f"fig12_spring_forces_{sc.lower()}.csv"
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="",
                   fmt="%.10g")
        paths.append(path)
    return paths


# ----------------------------------------------------------------- claims


def claims_json(claims: list[Claim], seed_claims: dict[int, list[Claim]], seed: int) -> dict:
    """``claims.json``: every claim with its verdict, numbers and other seeds' verdicts."""
    def clean(v: float) -> float | None:
        return float(v) if math.isfinite(v) else None

    return {
        "seed": seed,
        "claims": [
            {
                "key": c.key, "paper": c.paper, "rule": c.rule, "verdict": c.verdict,
                "evidence": c.evidence,
                "numbers": {k: clean(v) for k, v in c.numbers.items()},
                "verdict_other_seeds": {
                    str(seed + k): next(o.verdict for o in other if o.key == c.key)
                    for k, other in seed_claims.items()
                    if any(o.key == c.key for o in other)
                },
            }
            for c in claims
        ],
    }


def write_claims(path: Path, claims: list[Claim], seed_claims: dict[int, list[Claim]],
                 seed: int) -> Path:
    path.write_text(json.dumps(claims_json(claims, seed_claims, seed), indent=2,
                               allow_nan=False) + "\n")
    return path
