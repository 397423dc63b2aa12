"""The report's tables besides Table I: parameters, runs, claims, the initial
state, the spread over road seeds, the time-step check and the flat road."""

from __future__ import annotations

import json
from collections.abc import Callable

import numpy as np

from cbv_cosim.paper.analysis import SETTLE_FRACTION, RunSet, common_cases, peak
from cbv_cosim.paper.claims import Claim
from cbv_cosim.paper.data import SCENARIOS
from cbv_cosim.paper.prose import fill
from cbv_cosim.paper.report import Cell, Table
from cbv_cosim.paper.runs import PaperRuns
from cbv_cosim.results import Results
from cbv_cosim.scenario import scenario_to_dict

UNITS = {
    "m_v": "kg", "m_t": "kg", "k_s": "N/m", "c_s": "N s/m", "speed": "m/s", "x_start": "m",
    "g": "m/s^2", "k_t": "N/m", "c_t": "N s/m", "footprint_length": "m", "radius": "m",
    "length": "m", "E": "Pa", "I": "m^4", "A": "m^2", "rho": "kg/m^3", "n_min": "cycle/m",
    "n_max": "cycle/m", "dx": "m", "n_c": "cycle/m", "dt": "s", "stop_time": "s",
}
VARYING = {
    ("tire", "model"): "NSST, NMST, RNMST",
    ("tire", "n_springs"): "1 (NSST), 250 (NMST, RNMST)",
    ("vehicle", "initial_state"): "static (main runs), unloaded (the paper's (23))",
}
PEAK_HEADERS = {"a_v": "peak |a_v| (m/s²)", "a_t": "peak |a_t| (m/s²)",
                "a_mid": "peak |a_mid| (m/s²)", "v_mid": "peak |v_mid| (m/s)",
                "w_mid": "peak |w_mid| (mm)", "Fz": "peak Fz (kN)", "daf": "DAF"}


def _value_text(v) -> str:
    if isinstance(v, float):
        return f"{v:g}"
    return str(v)


def parameter_table(runs: PaperRuns) -> Table:
    pt = {sc: scenario_to_dict(runs.main[(sc, "RNMST")].scenario) for sc in SCENARIOS
          if (sc, "RNMST") in runs.main}
    first = next(iter(pt.values()))
    rows = []
    for section, keys in first.items():
        for key, value in keys.items():
            if (section, key) in VARYING:
                text = VARYING[(section, key)]
            else:
                values = {sc: d[section].get(key) for sc, d in pt.items()}
                if len({json.dumps(v) for v in values.values()}) == 1:
                    text = _value_text(value)
                else:
                    text = "; ".join(f"{sc}: {_value_text(v)}" for sc, v in values.items())
            rows.append([f"`{section}.{key}`", text, UNITS.get(key, "")])
    for sc in pt:
        s = runs.main[(sc, "RNMST")].scenario
        rows.append([fill("tables.parameters.run_length", scenario=sc),
                     fill("tables.parameters.run_length.value", stop_time=s.stop_time,
                          steps=s.n_steps), "s"])
    return Table(["scenario key", "value", "unit"], rows,
                 caption=fill("tables.parameters.caption"))


def runs_table(runs: PaperRuns) -> Table:
    rows = []
    for case, r in sorted(runs.cases.items(), key=lambda kv: kv[0].key):
        c = r.coupling
        iters = c.get("iterations_mean")
        it_text = "" if iters is None else f"{iters:.2f} / {c.get('iterations_max')}"
        sep = float(np.count_nonzero(np.asarray(r["n_active"]) <= 0)
                    * r.scenario.simulation.dt)
        rows.append([f"`{case.key}`", case.purpose, c.get("method", case.method),
                     str(r.scenario.n_steps), f"{r.scenario.simulation.dt:g}",
                     f"{r.wall_time_s:.2f}", it_text, f"{r.daf:.3f}", f"{sep:.3f}"])
    return Table(["run (folder in runs/)", "role", "solver", "steps", "dt (s)", "wall (s)",
                  "iterations mean / max", "DAF", "separated (s)"], rows,
                 caption=fill("tables.runs.caption"))


def _verdict_cell(verdict: str) -> Cell:
    cls = {"confirmed": "confirmed", "partly confirmed": "partly"}.get(verdict, "not")
    return Cell(md=f"**{verdict}**", cls=cls)


def _seeds_text(verdict: str, others: list[str]) -> str:
    """How many of the other road seeds give the same verdict."""
    if not others:
        return ""
    same = sum(o == verdict for o in others)
    if same < len(others):
        return fill("tables.claims.seeds.differ", same=same, others=len(others),
                    verdicts=", ".join(others))
    return fill("tables.claims.seeds", same=same, others=len(others))


def claims_table(claims: list[Claim], seed_claims: dict[int, list[Claim]], seed: int) -> Table:
    rows = []
    for i, c in enumerate(claims, start=1):
        others = [next((o.verdict for o in v if o.key == c.key), None)
                  for _, v in sorted(seed_claims.items())]
        others = [o for o in others if o is not None]
        rows.append([str(i), c.paper, c.rule, "; ".join(c.evidence), _verdict_cell(c.verdict),
                     _seeds_text(c.verdict, others)])
    return Table(["#", "the paper says", "our rule", "our numbers", f"verdict (seed {seed})",
                  "other road seeds (monolithic)"], rows)


def initial_state_table(rows: list[dict]) -> Table:
    body = []
    for r in rows:
        body.append([
            r["scenario"], r["model"],
            f"{1e3 * r['u_v_min_static']:.2f} / {1e3 * r['u_v_min_unloaded']:.2f}",
            f"{r['v_v_peak_static']:.3g} / {r['v_v_peak_unloaded']:.3g}",
            f"{r['a_v_peak_static']:.3g} / {r['a_v_peak_unloaded']:.3g}",
            f"{r['a_t_peak_static']:.3g} / {r['a_t_peak_unloaded']:.3g}",
            f"{r['a_mid_peak_static']:.3g} / {r['a_mid_peak_unloaded']:.3g}",
            f"{1e-3 * r['Fz_peak_static']:.0f} / {1e-3 * r['Fz_peak_unloaded']:.0f}",
            f"{r['settle_time_s']:.2f}",
            f"{r['cells_changed']} of {r['cells']}",
        ])
    return Table(["pavement", "model", "min u_v (mm)", "peak |v_v| (m/s)", "peak |a_v| (m/s²)",
                  "peak |a_t| (m/s²)", "peak |a_mid| (m/s²)", "peak Fz (kN)",
                  "settled after (s)", "Table I cells changed > 5 %"], body,
                 caption=fill("tables.initial_state.caption",
                              settle_percent=100 * SETTLE_FRACTION))


def _case_table(runsets: list[RunSet], columns: tuple[str, ...],
                cell: Callable[[str, list[Results]], str], caption: str) -> Table:
    """One row per pavement and model that every set has; ``cell(column, runs)``."""
    body = [[sc, m] + [cell(col, results) for col in columns]
            for sc, m, results in common_cases(runsets)]
    return Table(["pavement", "model"] + [PEAK_HEADERS[c] for c in columns], body,
                 caption=caption)


def seed_spread_table(runs: PaperRuns) -> Table | None:
    """Range of the peaks over the road seeds."""
    if not runs.seeds:
        return None

    def cell(col: str, results: list[Results]) -> str:
        vals = [peak(r, col) for r in results]
        scale = 1e3 if col == "w_mid" else 1.0
        return f"{scale * min(vals):.3g} - {scale * max(vals):.3g}"

    sets = [runs.main] + [runs.seeds[k] for k in sorted(runs.seeds)]
    return _case_table(sets, ("a_v", "a_t", "a_mid", "w_mid"), cell,
                       fill("tables.seeds.caption", seeds=len(runs.seeds) + 1))


def dt_table(runs: PaperRuns) -> Table | None:
    """Peaks at the report's time step against half of it (monolithic both)."""
    if not runs.half_dt:
        return None

    def cell(col: str, results: list[Results]) -> str:
        a, b = (peak(r, col) for r in results)
        return f"{a:.4g} / {b:.4g} ({100 * (b - a) / a:+.1f} %)"

    dt = runs.some_scenario().simulation.dt
    return _case_table([runs.main, runs.half_dt], ("a_v", "a_t", "a_mid", "v_mid"), cell,
                       fill("tables.dt.caption", dt=dt, half_dt=dt / 2))


def flat_table(rows: list[dict]) -> Table:
    body = []
    for r in rows:
        scale = 1e-3 if r["column"] == "Fz" else 1.0
        paper = "" if r["paper"] is None else f"{scale * r['paper']:.4g}"
        body.append([r["scenario"], PEAK_HEADERS[r["column"]], f"{scale * r['flat']:.4g}",
                     f"{scale * r['rough']:.4g}", paper])
    return Table(["pavement (speed)", "quantity", "flat road", "rough road (ours)",
                  "paper (rough, RNMST)"], body, caption=fill("tables.flat.caption"))
