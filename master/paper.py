"""``cbv paper``: the seed paper's two scenarios with its three tire models, and
its Table I and figures side by side with ours (CONTRACT.md, "CLI").

    cbv paper --out results/paper              # co-simulation (implicit coupling)
    cbv paper --out results/paper --method monolithic --jobs 2
    python -m cbv_cosim.paper --out DIR        # the same command on its own

Data flow: cases (``paper_runs``) -> ``api.run`` per case, in parallel processes
with ``--jobs`` -> numbers (``paper_analysis``) -> figures (``paper_figures``)
-> Table I files and the report (``paper_report``). Written to DIR:

- ``table1.md``, ``table1.csv``: every cell of the paper's Table I, ours beside its;
- ``fig*.png``, ``initial_state.png``, ``table1_overview.png``: the figures;
- ``report.md`` (figures linked) and ``report.html`` (figures embedded);
- ``claims.json``: the paper's qualitative claims with our verdicts and numbers;
- ``fig12_spring_forces_<pt>.csv``: the per-spring forces of Fig. 12;
- ``runs/<case>/``: each run's ``timeseries.csv``, ``summary.json``, ``road.csv``.
"""

from __future__ import annotations

import csv
import datetime as _dt
import json
import math
import sys
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import click
import numpy as np

from .paper_analysis import (
    CLOSE_FACTOR,
    HIGH_BAND,
    LOW_BAND,
    SETTLE_FRACTION,
    Claim,
    evaluate_claims,
    flat_road_rows,
    fmt,
    fmt_paper,
    initial_state_rows,
    peak,
    road_statistics,
    table1_rows,
)
from .paper_data import (
    MODELS,
    PAPER_TEXT,
    QUANTITIES,
    SCENARIOS,
    STATS,
    TABLE_I_NOTES,
    UNIT_MISPRINTS,
    paper_value,
)
from .paper_report import Bullets, Cell, Heading, Image, Para, Report, Table, write_report
from .paper_runs import (
    OTHER_SEEDS,
    QUICK_DT_CHECK,
    QUICK_FRACTION,
    QUICK_OTHER_SEEDS,
    Case,
    default_jobs,
    fig12_case,
    paper_cases,
    paper_scenario,
    run_cases,
)
from .results import Results
from .scenario import Scenario, scenario_to_dict

METHODS = ("implicit", "explicit", "monolithic")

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
}
TABLE_MD, TABLE_CSV = "table1.md", "table1.csv"
REPORT_MD, REPORT_HTML, CLAIMS_JSON = "report.md", "report.html", "claims.json"


@dataclass
class PaperRuns:
    """The results of ``cbv paper`` sorted by role."""

    method: str
    main: dict[tuple[str, str], Results] = field(default_factory=dict)  # static start
    start: dict[tuple[str, str], Results] = field(default_factory=dict)  # unloaded start
    fig12: dict[str, Results] = field(default_factory=dict)  # per-spring forces
    flat: dict[tuple[str, str], Results] = field(default_factory=dict)
    seeds: dict[int, dict[tuple[str, str], Results]] = field(default_factory=dict)
    half_dt: dict[tuple[str, str], Results] = field(default_factory=dict)  # dt / 2, monolithic
    cases: dict[Case, Results] = field(default_factory=dict)

    def reference(self, sc: str, model: str) -> Results | None:
        """The main run of a case (the report's time step)."""
        return self.main.get((sc, model))

    @classmethod
    def sort(cls, method: str, results: dict[Case, Results]) -> PaperRuns:
        runs = cls(method, cases=results)
        for case, r in results.items():
            key = (case.scenario, case.model)
            if case.purpose == "main":
                runs.main[key] = r
            elif case.purpose == "start":
                runs.start[key] = r
            elif case.purpose == "flat":
                runs.flat[key] = r
            elif case.purpose == "seeds":
                runs.seeds.setdefault(case.seed_offset, {})[key] = r
            elif case.purpose == "dt":
                runs.half_dt[key] = r
        for sc in SCENARIOS:
            case = fig12_case(method, sc)
            if case in results:
                runs.fig12[sc] = results[case]
        return runs


@dataclass
class PaperOutput:
    out_dir: Path
    files: list[Path]
    claims: list[Claim]
    runs: PaperRuns
    wall_time_s: float
    run_time_s: float


# ----------------------------------------------------------------- the command


def make_paper(
    out_dir: str | Path,
    *,
    method: str = "implicit",
    jobs: int | None = None,
    quick: bool = False,
    seed: int = 0,
    fmu_dir: str | Path | None = None,
    other_seeds: int | None = None,
    progress: bool = True,
) -> PaperOutput:
    """Run the paper's cases and write Table I, the figures and the report to ``out_dir``."""
    if method not in METHODS:
        raise click.BadParameter(f"method must be one of {', '.join(METHODS)}, got {method!r}")
    wall0 = time.perf_counter()
    out_dir = Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    if other_seeds is None:
        other_seeds = QUICK_OTHER_SEEDS if quick else OTHER_SEEDS
    cases = paper_cases(method, other_seeds, QUICK_DT_CHECK if quick else MODELS)
    scenarios = {c: paper_scenario(c, seed=seed, quick=quick) for c in cases}
    results = run_cases(cases, scenarios, out_dir / "runs", jobs=jobs or default_jobs(),
                        fmu_dir=fmu_dir, progress=progress)
    run_time = time.perf_counter() - wall0
    runs = PaperRuns.sort(method, results)

    files = [*_write_table1(runs, out_dir)]
    captions = _write_figures(runs, out_dir, method, jobs or default_jobs())
    files += [out_dir / name for name in captions]
    files += _write_fig12_data(runs, out_dir)
    claims = evaluate_claims(runs.main, runs.start)
    seed_claims = {k: evaluate_claims(v) for k, v in runs.seeds.items()
                   if len(v) == len(runs.main)}
    (out_dir / CLAIMS_JSON).write_text(json.dumps(_claims_json(claims, seed_claims, seed),
                                                  indent=2, allow_nan=False) + "\n")
    files.append(out_dir / CLAIMS_JSON)
    elapsed = time.perf_counter() - wall0
    report = build_report(runs, claims, seed_claims, captions, out_dir, method=method,
                          quick=quick, seed=seed, jobs=jobs or default_jobs(),
                          run_time=run_time, elapsed=elapsed)
    write_report(report, out_dir / REPORT_MD, out_dir / REPORT_HTML)
    files += [out_dir / REPORT_MD, out_dir / REPORT_HTML]
    return PaperOutput(out_dir, files, claims, runs, time.perf_counter() - wall0, run_time)


@click.command("paper")
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("results/paper"), show_default=True, help="Folder for the report.")
@click.option("--method", type=click.Choice(METHODS), default="implicit", show_default=True,
              help="coupling.method of the paper's runs (supporting runs are monolithic).")
@click.option("--jobs", "-j", type=click.IntRange(min=1), default=None,
              help="Parallel processes  [default: the number of CPUs].")
@click.option("--quick", is_flag=True,
              help=f"Shortened variant for tests: the first {100 * QUICK_FRACTION:g} % of "
                   "each crossing, fewer supporting runs.")
@click.option("--seed", type=click.IntRange(min=0), default=0, show_default=True,
              help="Road seed of the paper's runs.")
@click.option("--fmu-dir", type=click.Path(file_okay=False, path_type=Path),
              help="Prebuilt FMUs for co-simulation  [default: built as needed].")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar, no summary.")
def paper_command(out_dir: Path, method: str, jobs: int | None, quick: bool, seed: int,
                  fmu_dir: Path | None, quiet: bool) -> None:
    """The seed paper's scenarios, its Table I side by side with ours, its figures and a
    report (DIR/report.html)."""
    out = make_paper(out_dir, method=method, jobs=jobs, quick=quick, seed=seed,
                     fmu_dir=fmu_dir, progress=not quiet)
    if quiet:
        return
    click.echo(f"{len(out.runs.cases)} runs in {out.run_time_s:.1f} s, report in "
               f"{out.wall_time_s:.1f} s: {out.out_dir / REPORT_HTML}")
    for c in out.claims:
        click.echo(f"  {c.verdict:>16}: {c.paper}")


# ----------------------------------------------------------------- Table I


def _agreement(ours: float, paper: float | None, row_scale: float) -> str:
    """CSS class of a cell: how far ours is from the paper's, relative to the paper's
    value (or, for a paper value of zero, to the row's magnitude)."""
    if paper is None:
        return "na"
    ref = max(abs(paper), 0.05 * row_scale, 1e-30)
    rel = abs(ours - paper) / ref
    return "good" if rel <= 0.2 else "fair" if rel <= 1.0 else "poor"


def table1_tables(runs: PaperRuns, start: bool = False) -> list[Table]:
    """The paper's layout: rows are quantities, columns model x (min, max); every cell
    ``ours (paper)``."""
    source = runs.start if start else runs.main
    tables = []
    for sc in SCENARIOS:
        header = ["quantity", "unit"] + [f"{m} {s}" for m in MODELS for s in STATS]
        rows = []
        for q in QUANTITIES:
            row: list[str | Cell] = [q.label, q.unit]
            for m in MODELS:
                if (sc, m) not in source:
                    row += ["", ""]
                    continue
                ext = source[(sc, m)].extrema()[q.column]
                paper_cells = [paper_value(sc, m, q.column, s) for s in STATS]
                scale = max([abs(v) for v in paper_cells if v is not None] or [0.0])
                for s in STATS:
                    ours, paper = ext[s], paper_value(sc, m, q.column, s)
                    note = TABLE_I_NOTES.get((sc, m, q.column, s))
                    mark = "*" if note is not None else ""
                    uncertain = " (uncertain)" if note is not None and note.uncertain else ""
                    row.append(Cell(
                        md=f"{fmt(ours)} ({fmt_paper(paper)}{mark})",
                        html=(f"<strong>{fmt(ours)}</strong><span class='paper'>paper "
                              f"{fmt_paper(paper)}{mark}{uncertain}</span>"),
                        cls="num " + _agreement(ours, paper, scale),
                    ))
            rows.append(row)
        start_text = ("the paper's unloaded start (23)" if start
                      else "static start (MODEL.md section 7)")
        tables.append(Table(header, rows, caption=(
            f"Table I, {sc}: {SCENARIOS[sc].title}; ours, {start_text} "
            "(the paper's value in brackets; * see the transcription notes)")))
    return tables


def _write_table1(runs: PaperRuns, out_dir: Path) -> list[Path]:
    rows = table1_rows(runs.main, runs.start)
    csv_path = out_dir / TABLE_CSV
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                             for k, v in row.items()})
    report = Report("Table I of the seed paper, ours beside the paper's")
    report.add(Para(
        "Minimum and maximum of displacement, velocity and acceleration of the vehicle "
        "body, the tire (wheel) and the bridge at midspan, per tire model and pavement. "
        "Each cell: **ours (paper)**. Units are SI as in the paper."))
    report.add(Heading(2, "Static start (the project's default)"), *table1_tables(runs))
    if runs.start:
        report.add(Heading(2, "Unloaded start, the paper's (23)"),
                   *table1_tables(runs, start=True))
    report.add(Heading(2, "Transcription notes"), Bullets(_transcription_notes()))
    md_path = out_dir / TABLE_MD
    from .paper_report import to_markdown

    md_path.write_text(to_markdown(report), encoding="utf-8")
    return [md_path, csv_path]


def _transcription_notes() -> list[str]:
    items = []
    for (sc, m, col, stat), note in TABLE_I_NOTES.items():
        value = paper_value(sc, m, col, stat)
        items.append(f"{sc} {m}, {QUANTITIES[[q.column for q in QUANTITIES].index(col)].label} "
                     f"{stat}: printed `{note.printed}`, taken as {fmt_paper(value)}"
                     f"{' (uncertain)' if note.uncertain else ''}: {note.note.rstrip('.')}.")
    for col, text in UNIT_MISPRINTS.items():
        label = next(q.label for q in QUANTITIES if q.column == col)
        items.append(f"Row '{label}': unit {text}.")
    return items


# ----------------------------------------------------------------- figures


def figure_tasks(runs: PaperRuns, out_dir: Path, method: str) -> list[tuple[str, str, tuple]]:
    """``(figure key, paper_figures function name, arguments)`` of every figure."""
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
    return tasks


def draw_figure(function: str, args: tuple) -> str:
    """One figure (a worker process calls this); returns its caption."""
    from . import paper_figures

    return getattr(paper_figures, function)(*args)


def _write_figures(runs: PaperRuns, out_dir: Path, method: str, jobs: int = 1) -> dict[str, str]:
    """Every figure, in ``jobs`` processes; ``{file name: caption}`` in report order."""
    tasks = figure_tasks(runs, out_dir, method)
    if jobs <= 1:
        captions = [draw_figure(fn, args) for _, fn, args in tasks]
    else:
        from concurrent.futures import ProcessPoolExecutor

        with ProcessPoolExecutor(max_workers=jobs) as pool:
            futures = [pool.submit(draw_figure, fn, args) for _, fn, args in tasks]
            captions = [f.result() for f in futures]
    return {FIGURES[key]: caption for (key, _, _), caption in zip(tasks, captions, strict=True)}


def _write_fig12_data(runs: PaperRuns, out_dir: Path) -> list[Path]:
    from .paper_figures import footprint_table

    paths = []
    for sc, r in runs.fig12.items():
        header, table = footprint_table(r)
        path = out_dir / f"fig12_spring_forces_{sc.lower()}.csv"
        np.savetxt(path, table, delimiter=",", header=",".join(header), comments="",
                   fmt="%.10g")
        paths.append(path)
    return paths


# ----------------------------------------------------------------- claims


def _claims_json(claims: list[Claim], seed_claims: dict[int, list[Claim]], seed: int) -> dict:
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


# ----------------------------------------------------------------- report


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
        rows.append([f"run length {sc}", f"{s.stop_time:g} ({s.n_steps} steps)", "s"])
    return Table(["scenario key", "value", "unit"], rows,
                 caption="Parameters of the runs (MODEL.md section 10 unless stated); "
                         "the paper's Table II")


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
                 caption="Every run: role main = static start, start = unloaded start, "
                         "fig12 = per-spring forces, flat = flat-road reference, seeds = "
                         "other road realisations, dt = half the time step. Iterations are "
                         "Newton iterations (monolithic) or coupling iterations "
                         "(co-simulation) per step.")


def _verdict_cell(verdict: str) -> Cell:
    cls = {"confirmed": "confirmed", "partly confirmed": "partly"}.get(verdict, "not")
    return Cell(md=f"**{verdict}**", cls=cls)


def claims_table(claims: list[Claim], seed_claims: dict[int, list[Claim]], seed: int) -> Table:
    rows = []
    for i, c in enumerate(claims, start=1):
        others = [next((o.verdict for o in v if o.key == c.key), None)
                  for _, v in sorted(seed_claims.items())]
        others = [o for o in others if o is not None]
        if others:
            same = sum(o == c.verdict for o in others)
            seeds_text = f"{same} of {len(others)} other seeds agree"
            if same < len(others):
                seeds_text += " (" + ", ".join(others) + ")"
        else:
            seeds_text = ""
        rows.append([str(i), c.paper, c.rule, "; ".join(c.evidence), _verdict_cell(c.verdict),
                     seeds_text])
    return Table(["#", "the paper says", "our rule", "our numbers", f"verdict (seed {seed})",
                  "other road seeds (monolithic)"], rows)


def _agreement_text(runs: PaperRuns) -> str:
    """Co-simulation against the monolithic run of the same scenario (the Fig. 12 runs)."""
    if runs.method == "monolithic":
        return ""
    parts = []
    for sc, mono in runs.fig12.items():
        cosim = runs.main.get((sc, mono.scenario.tire.model))
        if cosim is None or len(cosim["t"]) != len(mono["t"]):
            continue
        du = float(np.max(np.abs(np.asarray(cosim["u_v"]) - np.asarray(mono["u_v"]))))
        da = float(np.max(np.abs(np.asarray(cosim["a_mid"]) - np.asarray(mono["a_mid"]))))
        parts.append(f"{sc} {du:.2g} m in u_v and {da:.2g} m/s² in a_mid")
    if not parts:
        return ""
    return ("Check of the co-simulation: its RNMST runs differ from the monolithic runs of the "
            "same scenarios by at most " + "; ".join(parts) + " (MODEL.md section 8: a "
            "converged implicit coupling solves the monolithic equations).")


def _initial_state_table(rows: list[dict]) -> Table:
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
                 caption="Static start / unloaded start. 'Settled after': the unloaded "
                         "run's body velocity stays within "
                         f"{100 * SETTLE_FRACTION:g} % (of its largest departure) of the static "
                         "run's from then on.")


def _seed_spread_table(runs: PaperRuns) -> Table | None:
    if not runs.seeds:
        return None
    body = []
    for sc in SCENARIOS:
        for m in MODELS:
            sets = [runs.main] + [runs.seeds[k] for k in sorted(runs.seeds)]
            if any((sc, m) not in s for s in sets):
                continue
            row = [sc, m]
            for col in ("a_v", "a_t", "a_mid", "w_mid"):
                vals = [peak(s[(sc, m)], col) for s in sets]
                scale = 1e3 if col == "w_mid" else 1.0
                row.append(f"{scale * min(vals):.3g} - {scale * max(vals):.3g}")
            body.append(row)
    seeds = len(runs.seeds) + 1
    return Table(["pavement", "model", "peak |a_v| (m/s²)", "peak |a_t| (m/s²)",
                  "peak |a_mid| (m/s²)", "peak |w_mid| (mm)"], body,
                 caption=f"Range of the peaks over {seeds} road realisations (seeds), static "
                         "start, monolithic.")


def _dt_table(runs: PaperRuns) -> Table | None:
    """Peaks at the report's time step against half of it (monolithic both)."""
    if not runs.half_dt:
        return None
    body = []
    for sc in SCENARIOS:
        for m in MODELS:
            half = runs.half_dt.get((sc, m))
            full = runs.reference(sc, m)
            if half is None or full is None:
                continue
            row = [sc, m]
            for col in ("a_v", "a_t", "a_mid", "v_mid"):
                a, b = peak(full, col), peak(half, col)
                row.append(f"{a:.4g} / {b:.4g} ({100 * (b - a) / a:+.1f} %)")
            body.append(row)
    dt = some_scenario(runs).simulation.dt
    return Table(["pavement", "model", "peak |a_v| (m/s²)", "peak |a_t| (m/s²)",
                  "peak |a_mid| (m/s²)", "peak |v_mid| (m/s)"], body,
                 caption=f"Time-step check: peaks at dt = {dt:g} s / at dt = {dt / 2:g} s "
                         "(monolithic, static start), and the change.")


def _seed_spread_text(runs: PaperRuns) -> str:
    """Spread of the peak accelerations over the seeds against the factor to the paper."""
    sets = [runs.main] + [runs.seeds[k] for k in sorted(runs.seeds)]
    spread, to_paper = [], []
    for sc in SCENARIOS:
        for m in MODELS:
            if any((sc, m) not in s for s in sets):
                continue
            for col in ("a_v", "a_t", "a_mid"):
                vals = [peak(s[(sc, m)], col) for s in sets]
                spread.append(max(vals) / min(vals))
                paper = max(abs(v) for v in (paper_value(sc, m, col, st) for st in STATS)
                            if v is not None)
                to_paper.append(min(vals) / paper)
    if not spread:
        return ""
    return (f"Over {len(sets)} road realisations the peak accelerations vary by up to a factor "
            f"{max(spread):.2f} (median {np.median(spread):.2f}); the smallest of our peaks "
            f"is {min(to_paper):.2f} to {max(to_paper):.0f} times the paper's value "
            f"(median {np.median(to_paper):.1f}).")


def _dt_change(runs: PaperRuns) -> float:
    """Largest relative change of a peak when the time step is halved."""
    changes = [abs(peak(h, c) / peak(runs.main[k], c) - 1.0)
               for k, h in runs.half_dt.items() if k in runs.main
               for c in ("a_v", "a_t", "a_mid", "v_mid")]
    return max(changes) if changes else 0.0


def _flat_table(rows: list[dict]) -> Table:
    names = {"a_v": "peak |a_v| (m/s²)", "a_t": "peak |a_t| (m/s²)",
             "a_mid": "peak |a_mid| (m/s²)", "v_mid": "peak |v_mid| (m/s)",
             "Fz": "peak Fz (kN)", "daf": "DAF"}
    body = []
    for r in rows:
        scale = 1e-3 if r["column"] == "Fz" else 1.0
        paper = "" if r["paper"] is None else f"{scale * r['paper']:.4g}"
        body.append([r["scenario"], names[r["column"]], f"{scale * r['flat']:.4g}",
                     f"{scale * r['rough']:.4g}", paper])
    return Table(["pavement (speed)", "quantity", "flat road", "rough road (ours)",
                  "paper (rough, RNMST)"], body,
                 caption="RNMST vehicle, static start: the same crossing on a flat road "
                         "(moving-load response only) and on the paper's pavement.")


def _contact_facts(runs: PaperRuns) -> dict[str, float]:
    facts = {}
    for sc in SCENARIOS:
        r = runs.main.get((sc, "RNMST"))
        if r is None:
            continue
        on = np.asarray(r["n_active"]) > 0
        n = r.scenario.tire.n_springs
        active = np.asarray(r["n_active"])[on]
        facts[f"{sc}_active_median"] = float(np.median(active)) if active.size else 0.0
        facts[f"{sc}_patch_mm"] = 1e3 * facts[f"{sc}_active_median"] \
            * r.scenario.tire.footprint_length / n
        stiff = np.asarray(r["contact_stiffness"])[on]
        facts[f"{sc}_stiffness_median"] = float(np.median(stiff)) if stiff.size else 0.0
        fz = np.asarray(r["Fx"])
        facts[f"{sc}_Fx_peak"] = float(np.max(np.abs(fz)))
    return facts


def build_report(runs: PaperRuns, claims: list[Claim], seed_claims: dict[int, list[Claim]],
                 captions: dict[str, str], out_dir: Path, *, method: str, quick: bool,
                 seed: int, jobs: int, run_time: float, elapsed: float) -> Report:
    rep = Report("The seed paper side by side: Chen, Jin and Xuan, IEEE T-ITS 2021")
    some = next(iter(runs.main.values())).scenario
    stamp = _dt.datetime.now().strftime("%Y-%m-%d %H:%M")
    rep.add(Para(
        f"Generated by `cbv paper` on {stamp}: the paper's two pavements (PT1: ISO 8608 "
        "class A at 5 m/s; PT2: filtered white noise class A at 20 m/s), each with its three "
        f"tire models NSST, NMST and RNMST, through `coupling.method = \"{method}\"`, road "
        f"seed {seed}. {len(runs.cases)} runs took {run_time:.1f} s on {jobs} process"
        f"{'es' if jobs > 1 else ''}; figures and report {elapsed - run_time:.1f} s more."))
    if quick:
        rep.add(Para(
            f"Shortened variant (`--quick`): only the first {100 * QUICK_FRACTION:g} % of each "
            f"crossing ({some.stop_time:g} s of the last pavement), one further road seed, the "
            "time-step check for RNMST only. "
            "Its numbers test the pipeline and are not comparable with the paper's (the "
            "vehicle never reaches midspan); run `cbv paper` without `--quick` for the report.",
            cls="banner"))

    # At a glance.
    rep.add(Heading(2, "At a glance"))
    rep.add(Bullets([f"**{c.verdict}**: {c.paper}" for c in claims]))
    rep.add(Image(out_dir / FIGURES["table1"], captions[FIGURES["table1"]], "Table I overview"))

    # What was run.
    rep.add(Heading(2, "What was run"))
    rep.add(Para(
        "Every run is one `cbv_cosim.run` of a validated scenario; the paper's runs use "
        f"the `{method}` solver, the supporting runs (per-spring forces for Fig. 12, flat-road "
        "references, further road seeds, the half-step check) the monolithic Newmark/Newton "
        "solver, which solves "
        "the same equations (MODEL.md section 8). Each run's files are in `runs/<run>/` "
        "(`timeseries.csv`, `summary.json`, `road.csv`)."))
    agreement = _agreement_text(runs)
    if agreement:
        rep.add(Para(agreement))
    rep.add(parameter_table(runs), runs_table(runs))

    # Table I.
    rep.add(Heading(2, "Table I"))
    rep.add(Para(
        "Each cell: **ours** and the paper's value below it (HTML) or in brackets (Markdown). "
        "Cell colour: green within 20 % of the paper's value, yellow within 100 %, red "
        "beyond; grey where the paper's cell is unreadable. The same data are in "
        f"`{TABLE_MD}` and `{TABLE_CSV}`."))
    rep.add(Heading(3, "Static start (the project's default)"), *table1_tables(runs))
    if runs.start:
        rep.add(Heading(3, "Unloaded start, as the paper's (23)"),
                *table1_tables(runs, start=True))
    rep.add(Heading(3, "Transcription notes on the paper's Table I"),
            Bullets(_transcription_notes()))

    # Figures.
    rep.add(Heading(2, "Figures"))
    order = [("fig03", "Fig. 3: road PT1"), ("fig04", "Fig. 4: road PT2"),
             ("fig05", "Fig. 5: vehicle and tire, PT1"), ("fig06", "Fig. 6: bridge, PT1"),
             ("fig07", "Fig. 7: vehicle and tire, PT2"), ("fig08", "Fig. 8: bridge, PT2"),
             ("fig09", "Fig. 9: amplitude spectra, PT1"),
             ("fig10", "Fig. 10: amplitude spectra, PT2"),
             ("fig11", "Fig. 11: contact stiffness and force"),
             ("fig12", "Fig. 12: forces across the footprint")]
    for key, title in order:
        name = FIGURES[key]
        if name in captions:
            rep.add(Heading(3, title), Image(out_dir / name, captions[name], title))

    # Claims.
    rep.add(Heading(2, "The paper's qualitative claims, decided from our numbers"))
    rep.add(Para(
        "Each claim is tested by the stated rule on our static-start runs (the start claim "
        f"on the unloaded runs); 'similar' means within a factor {CLOSE_FACTOR:g}. Spectral "
        f"bands: below {LOW_BAND[1]:g} Hz (bridge modes 1-2, body mode) and above "
        f"{HIGH_BAND[0]:g} Hz (bridge modes 4-5, wheel hop). The last column repeats the "
        "verdict on other road realisations."))
    rep.add(claims_table(claims, seed_claims, seed))

    # Differences.
    rep.add(Heading(2, "Where and why our numbers differ from the paper's"))
    _differences(rep, runs, claims, captions, out_dir)
    return rep


def _differences(rep: Report, runs: PaperRuns, claims: list[Claim], captions: dict[str, str],
                 out_dir: Path) -> None:
    by_key = {c.key: c for c in claims}
    rep.add(Heading(3, "1. The road is another realisation"))
    pt = {sc: road_statistics(runs.main[(sc, "NSST")]) for sc in SCENARIOS
          if (sc, "NSST") in runs.main}
    rep.add(Para(
        "The paper's random phases (PT1) and noise (PT2) are unknown; ours come from a "
        "seeded generator (MODEL.md section 5), so only the statistics of the roads can "
        "agree, not the individual peaks. Over the bridge our PT1 spans "
        f"{1e3 * pt['PT1']['min']:.1f} to {1e3 * pt['PT1']['max']:.1f} mm (paper: -10 to 10 "
        f"mm) and PT2 {1e3 * pt['PT2']['min']:.1f} to {1e3 * pt['PT2']['max']:.1f} mm (paper: "
        "-4 to 5 mm). PT2's PSD tends to PT1's at short waves (both G(n0) (n0/n)^2), so the "
        "two pavements differ in their long waves, which the vehicle follows quasi-statically, "
        "and in the speed that maps wavelengths to frequencies. The paper's PT2 filter "
        "parameter \"0.005\" is unexplained; we use the cut-off `road.n_c` = "
        f"{runs.main[('PT2', 'NSST')].scenario.road.n_c:g} cycle/m."))
    spread = _seed_spread_table(runs)
    if spread is not None:
        rep.add(Para(_seed_spread_text(runs)), spread)
    dt_check = _dt_table(runs)
    if dt_check is not None:
        change = _dt_change(runs)
        rep.add(Para(
            "The paper does not state its time step. Halving ours changes the peak "
            f"accelerations and velocities by at most {100 * change:.1f} % (below): the time "
            "step is not the cause of larger differences from the paper's values."
            if change < 0.25 else
            "The paper does not state its time step. Halving ours changes some peaks by up "
            f"to {100 * change:.0f} % (below): those peaks are not converged in the time "
            "step."), dt_check)

    if runs.start:
        rep.add(Heading(3, "2. Initial state: static equilibrium against the paper's drop"))
        rows = initial_state_rows(runs.main, runs.start)
        max_zero = all(paper_value(sc, m, "u_v", "max") == 0.0 for sc in SCENARIOS
                       for m in MODELS)
        u_max = {k: r.extrema()["u_v"]["max"] for k, r in runs.start.items()}
        rep.add(Para(
            "The paper starts from zero displacement and velocity with gravity on (its (23)): "
            "the vehicle is released with unstressed springs and drops onto the road. Our "
            "default is static equilibrium (MODEL.md section 7). "
            + ("Its Table I gives 0 for the largest body displacement in every column, which "
               "only such a start gives (the body starts at 0 and sinks); our unloaded runs "
               f"give at most {1e3 * max(u_max.values()):.3f} mm there. " if max_zero else "")
            + _penetration_text(runs)
            + "We ran both; the table and the figure below show the difference."))
        rep.add(_initial_state_table(rows))
        settle = by_key.get("start_transient_short")
        if settle is not None:
            rep.add(Para(
                f"The paper says the start transient is over within "
                f"{PAPER_TEXT['pt1_settling_time_s']:g} s; ours takes "
                + ", ".join(f"{m} {settle.numbers.get(f'PT1_{m}_settle_s', float('nan')):.2f} s"
                            for m in MODELS)
                + " on PT1 (verdict: " + settle.verdict + "). " + _decay_text(runs)))
        if FIGURES["start"] in captions:
            rep.add(Image(out_dir / FIGURES["start"], captions[FIGURES["start"]],
                          "initial state"))

    rep.add(Heading(3, "3. What the roughness does to the accelerations"))
    flat = flat_road_rows(runs.main, runs.flat)
    if flat:
        rep.add(_flat_table(flat))
    s = some_scenario(runs)
    sigma = _short_wave_sigma(runs)
    k_t = s.tire.k_t
    weight = (s.vehicle.m_v + s.vehicle.m_t) * s.vehicle.g
    rep.add(Para(_roughness_text(runs, flat, sigma, k_t, weight)))

    facts = _contact_facts(runs)
    if facts:
        rep.add(Heading(3, "4. The RNMST contact patch"))
        rn = runs.main[("PT1", "RNMST")].scenario
        lc = 1e3 * rn.tire.footprint_length
        rep.add(Para(
            "With MODEL.md section 4's geometry (radial springs of free length lo = "
            f"{rn.tire.radius:g} m, Lc = {lc:g} mm) only the springs whose ray reaches the road "
            "touch it, a chord of about 2 sqrt(2 lo delta_0) for a compression delta_0 of the "
            "centre spring (the patch grows with the load). In our runs the median number of "
            "RNMST springs in "
            f"contact is {facts.get('PT1_active_median', 0):.0f} (PT1) and "
            f"{facts.get('PT2_active_median', 0):.0f} (PT2) of {rn.tire.n_springs}, a patch of "
            f"about {facts.get('PT1_patch_mm', 0):.0f} mm against NMST's {lc:g} mm. A shorter "
            "patch averages the roughness over a shorter length, so RNMST filters short waves "
            "less than NMST does"
            + (" (in our runs RNMST is not below NMST in every peak: see the claims)"
               if not by_key["rnmst_smallest"].confirmed else "")
            + ". Its vertical contact stiffness is "
            f"correspondingly lower: median {1e-6 * facts.get('PT1_stiffness_median', 0):.0f} "
            f"MN/m (PT1) and {1e-6 * facts.get('PT2_stiffness_median', 0):.0f} MN/m (PT2), "
            f"against k_t = {1e-6 * k_t:.0f} MN/m for NSST and NMST in full contact; the "
            "paper's Fig. 11 gives "
            f"{PAPER_TEXT['fig11_stiffness_range'][0] / 1e6:.0f}-"
            f"{PAPER_TEXT['fig11_stiffness_range'][1] / 1e6:.0f} MN/m for a stiffness it does "
            "not define further, "
            f"{facts.get('PT2_stiffness_median', 0) / PAPER_TEXT['fig11_stiffness_range'][1]:.1f}"
            " times below our RNMST median on PT2. The "
            "largest horizontal force Fx is "
            f"{1e-3 * facts.get('PT1_Fx_peak', 0):.1f} kN (PT1) and "
            f"{1e-3 * facts.get('PT2_Fx_peak', 0):.1f} kN (PT2)."))

    rep.add(Heading(3, "5. Garbled equations, and how MODEL.md reads them"))
    rep.add(Bullets([
        "(14)-(15) normalise the modes with the total mass m_b and put m_b where the mass per "
        "length belongs; MODEL.md section 2 uses mu = rho A, modal mass mu L/2, which gives "
        "the first frequency 2.084 Hz with Table II's values.",
        "Newmark's beta and gamma are printed swapped (Table II: beta = 0.5, gamma = 0.25; "
        "(26)-(27) and Appendix A follow the swap); we use beta = 1/4, gamma = 1/2.",
        "(2) and (6), the radial deformation, have inconsistent signs; MODEL.md section 4: "
        "delta_i = lo - (lo + u_t - h_i)/cos(theta_i).",
        "(5), the Hertz spring, is dimensionally inconsistent; we run its linear reading "
        "(p = 1; p = 3/2 is the other, `tire.exponent`).",
        "(17) mixes the radial compression and the vertical wheel displacement; MODEL.md "
        "section 4 projects each spring force on the vertical, f_i cos(theta_i), and keeps "
        "separation as f_i >= 0.",
        "(18)'s right-hand side adds sin(theta) and cos(theta) to lengths and road rates; "
        "(33)-(34) print the wrong symbols; the monolithic Newmark system of MODEL.md "
        "sections 2-6 replaces them.",
        "(36)-(37): n_i = i dh with dh the frequency spacing and N = L/(2 dx) harmonics; "
        "MODEL.md takes N = L/(2 dx) = 12500 band midpoints on [0.01, 20] cycle/m.",
        "(38), PT2's filter a/(s + a) with \"the parameter 0.005\": MODEL.md reads PT2 as "
        "the spatial Ornstein-Uhlenbeck road with the one-sided PSD "
        "G(n0) n0^2/(n^2 + n_c^2).",
        "The time step is not stated; we use dt = "
        f"{s.simulation.dt:g} s.",
    ]))

    rep.add(Heading(3, "6. Inside the paper's own numbers"))
    static = s.vehicle.m_v + s.vehicle.m_t
    w_static = runs.main[("PT1", "RNMST")].static_midspan_deflection
    p_rnmst = abs(paper_value("PT1", "RNMST", "w_mid", "min"))
    ours_daf = ", ".join(f"{m} {runs.main[('PT1', m)].daf:.3f}" for m in MODELS)
    rep.add(Bullets([
        f"Its RNMST midspan deflection on PT1, {p_rnmst:g} m, is "
        f"{p_rnmst / w_static:.3f} times the static deflection under the vehicle's weight "
        f"({static:.0f} kg: {w_static:.5f} m). At v/(2 f1 L) = "
        f"{_alpha(s, 'PT1'):.3f} the moving-load DAF is at least about 1, and every tire "
        "model must carry the full weight in equilibrium, so a value below 1 suggests the "
        f"paper's RNMST passed less than the weight to the bridge. Ours (PT1): DAF {ours_daf}.",
        "Its PT2 NSST body acceleration minimum is -9.8000 m/s², free fall: the first instant "
        "of the unloaded start, which the other columns of the same table do not show.",
        "Section IV-D gives the contact force as 'randomly distributed in (-0.65e7, 0.65e7) "
        f"N', ten times the static load of {1e-3 * weight:.0f} kN and negative, which a "
        "unilateral contact cannot produce.",
        _offset_text(runs),
        "Fig. 6's caption names pavement type 2; its text and Table I place it on PT1, as we "
        "do.",
        "The row 'Displacement of tire' is labelled (m/s).",
    ]))


def _alpha(s: Scenario, sc: str) -> float:
    """Speed parameter v/(2 f1 L) of a pavement's speed."""
    from .bridge.beam import ModalBeam

    b = s.bridge
    f1 = ModalBeam(b.length, b.E, b.I, b.A, b.rho, b.modes, b.damping_ratio).frequencies_hz[0]
    return SCENARIOS[sc].speed / (2.0 * f1 * b.length)


def _roughness_text(runs: PaperRuns, flat: list[dict], sigma: float, k_t: float,
                    weight: float) -> str:
    """How the rough-road peaks compare with the flat-road ones and the paper's."""
    parts = []
    for sc in SCENARIOS:
        row = next((r for r in flat if r["scenario"] == sc and r["column"] == "a_mid"), None)
        if row is None or not row["flat"] or row["paper"] is None:
            continue
        parts.append(
            f"on {sc} the RNMST bridge acceleration peaks at {row['flat']:.3g} m/s² on the flat "
            f"road and {row['rough']:.3g} m/s² on the rough one ({row['rough'] / row['flat']:.1f} "
            f"times), while the paper gives {row['paper']:.3g} m/s² "
            f"({row['paper'] / row['flat']:.2f} times our flat-road value)")
    text = ("On a flat road the vehicle excites the bridge only through the moving-load "
            "transient, whose free vibration at f1 has the relative size v/(2 f1 L) "
            f"({_alpha(some_scenario(runs), 'PT1'):.3f} on PT1, "
            f"{_alpha(some_scenario(runs), 'PT2'):.3f} on PT2). ")
    if parts:
        text += "In our runs " + "; ".join(parts) + ". "
    text += (
        "The roughness input sets the rough-road level: the waves shorter than 1 m of our "
        f"class A road have an RMS of {1e3 * sigma:.2f} mm over the bridge, and the tire "
        f"stiffness k_t = {k_t:.3g} N/m turns that into a force of k_t sigma = "
        f"{1e-3 * k_t * sigma:.0f} kN, {100 * k_t * sigma / weight:.0f} % of the static load "
        f"{1e-3 * weight:.0f} kN, at frequencies v n of 5-100 Hz (PT1) and more (PT2), where "
        "the wheel hop (49.8 Hz) and the bridge's modes 3-5 respond. Table II's quarter car "
        "on a class A road therefore has dynamic tire forces of that size. Where the paper's "
        "accelerations lie near or below our flat-road level, its roughness must have "
        "entered much more weakly than its stated class and k_t imply; we have found no "
        "reading of its equations that reconciles this, and report it as a discrepancy."
    )
    return text


def _offset_text(runs: PaperRuns) -> str:
    """RNMST against NMST in the paper's displacements and in ours."""
    def diff(source, sc: str, col: str) -> float:
        return source("RNMST", sc, col) - source("NMST", sc, col)

    def paper(m, sc, col):
        return paper_value(sc, m, col, "min")

    def ours(m, sc, col):
        return runs.main[(sc, m)].extrema()[col]["min"]

    parts = []
    for sc in SCENARIOS:
        parts.append(
            f"{sc}: paper {1e3 * diff(paper, sc, 'u_v'):+.1f} mm (body) and "
            f"{1e3 * diff(paper, sc, 'w_mid'):+.1f} mm (bridge), ours "
            f"{1e3 * diff(ours, sc, 'u_v'):+.1f} mm and {1e3 * diff(ours, sc, 'w_mid'):+.1f} mm")
    return ("Lowest positions, RNMST minus NMST (positive: RNMST higher): " + "; ".join(parts)
            + ". Every model carries the same weight, so the bridge deflections should agree "
              "closely, and a contact that must compress further to carry the weight (RNMST, "
              "whose patch grows with the load) puts the body lower, not higher.")


def some_scenario(runs: PaperRuns) -> Scenario:
    return next(iter(runs.main.values())).scenario


def _penetration_text(runs: PaperRuns) -> str:
    """The unloaded start on a rough road begins with the tire pressed into it."""
    parts = []
    for sc in SCENARIOS:
        r = runs.start.get((sc, "NSST"))
        if r is None or r.road_x is None:
            continue
        x0 = r.scenario.vehicle.x_start
        z0 = float(np.interp(x0, r.road_x, r.road_z))
        fz0 = float(np.asarray(r["Fz"])[0])
        parts.append(f"{sc} {1e3 * z0:+.2f} mm (NSST starts with Fz = {1e-3 * fz0:.0f} kN)")
    if not parts:
        return ""
    return ("On a rough road the unstressed tire of that start does not just touch the road: "
            "it starts pressed into it (or lifted off) by the road height at x_start, "
            + ", ".join(parts) + ". ")


def _decay_text(runs: PaperRuns) -> str:
    """How the start difference decays, from the PT1 runs."""
    s = some_scenario(runs)
    windows = ((0.0, 0.1), (0.1, 0.5), (0.5, 1.0), (1.0, np.inf))
    parts = []
    for m in MODELS:
        if ("PT1", m) not in runs.start or ("PT1", m) not in runs.main:
            continue
        a, b = runs.main[("PT1", m)], runs.start[("PT1", m)]
        t = np.asarray(a["t"])
        d = np.abs(np.asarray(b["v_v"]) - np.asarray(a["v_v"]))
        values = [float(d[(t >= lo) & (t < hi)].max()) for lo, hi in windows
                  if np.any((t >= lo) & (t < hi))]
        parts.append(f"{m} " + ", ".join(f"{v:.3g}" for v in values))
    text = ("The largest difference in body velocity between the two starts, in m/s over "
            "0-0.1 s, 0.1-0.5 s, 0.5-1 s and after 1 s: " + "; ".join(parts) + ". ")
    return text + (
        "The body mode on its own (6.7 Hz, damping ratio c_s/(2 sqrt(k_s m_v)) = "
        f"{_body_damping(s):.3f}) would decay with a time constant of "
        f"{_body_time_constant(s):.2f} s; the drop also sets the coupled vehicle-bridge modes "
        f"ringing, whose bridge part has a damping ratio of {s.bridge.damping_ratio:g}.")


def _body_damping(s: Scenario) -> float:
    v = s.vehicle
    return v.c_s / (2.0 * math.sqrt(v.k_s * v.m_v))


def _body_time_constant(s: Scenario) -> float:
    v = s.vehicle
    omega = math.sqrt(v.k_s / v.m_v)
    return 1.0 / (_body_damping(s) * omega)


def _short_wave_sigma(runs: PaperRuns) -> float:
    r = runs.main.get(("PT1", "NSST"))
    return road_statistics(r)["short_wave_rms"] if r is not None else float("nan")


# ----------------------------------------------------------------- python -m


def main(argv: Sequence[str] | None = None) -> int:
    """``python -m cbv_cosim.paper``: the command on its own, errors as one line."""
    try:
        paper_command.main(args=argv, prog_name="cbv paper", standalone_mode=False)
    except click.ClickException as exc:
        exc.show()
        return exc.exit_code
    except click.exceptions.Abort:
        click.echo("cbv paper: interrupted", err=True)
        return 130
    except Exception as exc:  # one line, not a traceback
        click.echo(f"cbv paper: error: {' '.join(str(exc).split()) or type(exc).__name__}",
                   err=True)
        return 1
    return 0


if __name__ == "__main__":
    sys.exit(main())
