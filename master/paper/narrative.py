"""The report as a document: the numbers of :mod:`.findings` and the tables of
:mod:`.tables` and :mod:`.table1` put into the words of ``templates/*.txt``."""

from __future__ import annotations

import datetime as _dt
from pathlib import Path

from cbv_cosim.paper import beyond, findings
from cbv_cosim.paper.analysis import (
    HIGH_BAND,
    LOW_BAND,
    flat_road_rows,
    initial_state_rows,
)
from cbv_cosim.paper.claims import CLOSE_FACTOR, Claim
from cbv_cosim.paper.data import MODELS, PAPER_TEXT
from cbv_cosim.paper.outputs import FIGURES, TABLE_CSV, TABLE_MD
from cbv_cosim.paper.prose import fill, fill_items, sentences
from cbv_cosim.paper.report import Bullets, Heading, Image, Para, Report
from cbv_cosim.paper.runs import QUICK_FRACTION, PaperRuns
from cbv_cosim.paper.table1 import table1_tables, transcription_notes
from cbv_cosim.paper.tables import (
    claims_table,
    dt_table,
    flat_table,
    initial_state_table,
    parameter_table,
    runs_table,
    seed_spread_table,
)

# The paper's figures in report order (their titles: templates, report.figures.<key>).
FIGURE_ORDER = ("fig03", "fig04", "fig05", "fig06", "fig07", "fig08", "fig09", "fig10",
                "fig11", "fig12")


def _parts(section: str, parts: list[dict], sep: str = ", ") -> str:
    """``section`` filled once a part, joined."""
    return sep.join(fill(section, **p) for p in parts)


def build_report(runs: PaperRuns, claims: list[Claim], seed_claims: dict[int, list[Claim]],
                 captions: dict[str, str], out_dir: Path, *, method: str, quick: bool,
                 seed: int, jobs: int, run_time: float, elapsed: float) -> Report:
    rep = Report(fill("report.title"))
    rep.add(Para(fill("report.intro", stamp=_dt.datetime.now().strftime("%Y-%m-%d %H:%M"),
                      method=method, seed=seed, runs=len(runs.cases) + len(runs.half_car),
                      run_time=run_time,
                      jobs=jobs, plural="es" if jobs > 1 else "",
                      report_time=elapsed - run_time)))
    if quick:
        rep.add(Para(fill("report.quick", quick_percent=100 * QUICK_FRACTION,
                          stop_time=runs.some_scenario().stop_time), cls="banner"))

    rep.add(Heading(2, fill("report.glance.heading")))
    rep.add(Bullets([fill("report.glance.item", verdict=c.verdict, paper=c.paper)
                     for c in claims]))
    rep.add(Image(out_dir / FIGURES["table1"], captions[FIGURES["table1"]],
                  fill("report.glance.figure")))

    rep.add(Heading(2, fill("report.runs.heading")))
    rep.add(Para(fill("report.runs", method=method)))
    agreement = findings.cosim_agreement(runs)
    if agreement:
        rep.add(Para(fill("report.agreement",
                          parts=_parts("report.agreement.part", agreement, "; "))))
    rep.add(parameter_table(runs), runs_table(runs))

    rep.add(Heading(2, fill("report.table1.heading")))
    rep.add(Para(fill("report.table1", table_md=TABLE_MD, table_csv=TABLE_CSV)))
    rep.add(Heading(3, fill("report.table1.static")), *table1_tables(runs))
    if runs.start:
        rep.add(Heading(3, fill("report.table1.unloaded")), *table1_tables(runs, start=True))
    rep.add(Heading(3, fill("report.table1.notes")), Bullets(transcription_notes()))

    rep.add(Heading(2, fill("report.figures.heading")))
    for key in FIGURE_ORDER:
        name = FIGURES[key]
        if name in captions:
            title = fill(f"report.figures.{key}")
            rep.add(Heading(3, title), Image(out_dir / name, captions[name], title))

    rep.add(Heading(2, fill("report.claims.heading")))
    rep.add(Para(fill("report.claims", close_factor=CLOSE_FACTOR, low_band=LOW_BAND[1],
                      high_band=HIGH_BAND[0])))
    rep.add(claims_table(claims, seed_claims, seed))

    rep.add(Heading(2, fill("report.differences.heading")))
    by_key = {c.key: c for c in claims}
    _road(rep, runs)
    if runs.start:
        _initial_state(rep, runs, by_key.get("start_transient_short"), captions, out_dir)
    _roughness(rep, runs)
    _contact_patch(rep, runs, by_key["rnmst_smallest"])
    rep.add(Heading(3, fill("equations.heading")),
            Bullets(fill_items("equations", dt=runs.some_scenario().simulation.dt)))
    _inside(rep, runs)
    beyond.add_section(rep, runs, captions, out_dir)
    return rep


def _road(rep: Report, runs: PaperRuns) -> None:
    """1. The road is another realisation; the seeds and the time step."""
    rep.add(Heading(3, fill("road.heading")))
    rep.add(Para(fill("road", **findings.road(runs))))
    spread = seed_spread_table(runs)
    if spread is not None:
        values = findings.seed_spread(runs)
        rep.add(Para(fill("road.seeds", **values) if values else ""), spread)
    dt_check = dt_table(runs)
    if dt_check is not None:
        change = findings.dt_change(runs)
        section = "road.dt.small" if change < 0.25 else "road.dt.large"
        rep.add(Para(fill(section, change_percent=100 * change)), dt_check)


def _initial_state(rep: Report, runs: PaperRuns, settle: Claim | None,
                   captions: dict[str, str], out_dir: Path) -> None:
    """2. Static equilibrium against the paper's drop."""
    rep.add(Heading(3, fill("start.heading")))
    u_max = findings.unloaded_body_max_mm(runs)
    pressed = findings.penetration(runs)
    rep.add(Para(sentences(
        fill("start.drop"),
        fill("start.max_zero", u_max_mm=u_max) if u_max is not None else "",
        fill("start.penetration", parts=_parts("start.penetration.part", pressed))
        if pressed else "",
        fill("start.both"),
    )))
    rep.add(initial_state_table(initial_state_rows(runs.main, runs.start)))
    if settle is not None:
        times = [{"model": m, "settle_s": settle.numbers.get(f"PT1_{m}_settle_s", float("nan"))}
                 for m in MODELS]
        decay = [{"model": p["model"],
                  "values": ", ".join(fill("start.decay.value", value=v) for v in p["values"])}
                 for p in findings.start_decay(runs)]
        rep.add(Para(sentences(
            fill("start.settling", paper_s=PAPER_TEXT["pt1_settling_time_s"],
                 parts=_parts("start.settling.part", times), verdict=settle.verdict),
            fill("start.decay", parts=_parts("start.decay.part", decay, "; ")),
            fill("start.body_mode", **findings.body_mode(runs)),
        )))
    if FIGURES["start"] in captions:
        rep.add(Image(out_dir / FIGURES["start"], captions[FIGURES["start"]],
                      fill("start.figure")))


def _roughness(rep: Report, runs: PaperRuns) -> None:
    """3. What the roughness does to the accelerations."""
    rep.add(Heading(3, fill("roughness.heading")))
    flat = flat_road_rows(runs.main, runs.flat)
    if flat:
        rep.add(flat_table(flat))
    values = findings.roughness(runs, flat)
    rep.add(Para(sentences(
        fill("roughness.flat", **values),
        fill("roughness.runs", parts=_parts("roughness.runs.part", values["parts"], "; "))
        if values["parts"] else "",
        fill("roughness.input", **values),
    )))


def _contact_patch(rep: Report, runs: PaperRuns, rnmst_smallest: Claim) -> None:
    """4. The RNMST contact patch."""
    values = findings.contact_patch(runs)
    if values is None:
        return
    not_below = "" if rnmst_smallest.confirmed else " " + fill("patch.not_below")
    rep.add(Heading(3, fill("patch.heading")))
    rep.add(Para(fill("patch.geometry", not_below=not_below, **values)))


def _inside(rep: Report, runs: PaperRuns) -> None:
    """6. Inside the paper's own numbers."""
    values = findings.paper_deflection(runs)
    rep.add(Heading(3, fill("inside.heading")))
    rep.add(Bullets([
        fill("inside.daf", **{**values, "dafs": _parts("inside.daf.part", values["dafs"])}),
        fill("inside.free_fall"),
        fill("inside.contact_force", weight_kn=values["weight_kn"]),
        fill("inside.offset", parts=_parts("inside.offset.part",
                                           findings.lowest_offsets(runs), "; ")),
        fill("inside.fig6"),
        fill("inside.unit"),
    ]))
