"""The paper's Table I with ours beside it: the report's tables (the paper's layout)
and the files ``table1.md`` and ``table1.csv``."""

from __future__ import annotations

import csv
from pathlib import Path

from cbv_cosim.paper.analysis import fmt, fmt_paper, table1_rows
from cbv_cosim.paper.data import (
    MODELS,
    QUANTITIES,
    SCENARIOS,
    STATS,
    TABLE_I_NOTES,
    UNIT_MISPRINTS,
    paper_value,
)
from cbv_cosim.paper.outputs import TABLE_CSV, TABLE_MD
from cbv_cosim.paper.prose import fill
from cbv_cosim.paper.report import Bullets, Cell, Heading, Para, Report, Table, to_markdown
from cbv_cosim.paper.runs import PaperRuns


def _agreement(ours: float, paper: float | None, row_scale: float) -> str:
    """CSS class of a cell: how far ours is from the paper's, relative to the paper's
    value (or, for a paper value of zero, to the row's magnitude)."""
    if paper is None:
        return "na"
    ref = max(abs(paper), 0.05 * row_scale, 1e-30)
    rel = abs(ours - paper) / ref
    return "good" if rel <= 0.2 else "fair" if rel <= 1.0 else "poor"


def _cell(sc: str, m: str, column: str, stat: str, ours: float, scale: float) -> Cell:
    """``ours (paper)``; the HTML cell has the paper's value below ours."""
    paper = paper_value(sc, m, column, stat)
    note = TABLE_I_NOTES.get((sc, m, column, stat))
    mark = "*" if note is not None else ""
    uncertain = " (uncertain)" if note is not None and note.uncertain else ""
    return Cell(
        md=f"{fmt(ours)} ({fmt_paper(paper)}{mark})",
        html=(f"<strong>{fmt(ours)}</strong><span class='paper'>paper "
              f"{fmt_paper(paper)}{mark}{uncertain}</span>"),
        cls="num " + _agreement(ours, paper, scale),
    )


def table1_tables(runs: PaperRuns, start: bool = False) -> list[Table]:
    """The paper's layout: rows are quantities, columns model x (min, max); every cell
    ``ours (paper)``."""
    source = runs.start if start else runs.main
    caption = "table1.caption.unloaded" if start else "table1.caption.static"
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
                row += [_cell(sc, m, q.column, s, ext[s], scale) for s in STATS]
            rows.append(row)
        tables.append(Table(header, rows, caption=fill(caption, scenario=sc,
                                                       title=SCENARIOS[sc].title)))
    return tables


def transcription_notes() -> list[str]:
    """How each doubtful cell of the paper's Table I was read."""
    labels = {q.column: q.label for q in QUANTITIES}
    items = []
    for (sc, m, col, stat), note in TABLE_I_NOTES.items():
        items.append(fill("table1.note.uncertain" if note.uncertain else "table1.note",
                          scenario=sc, model=m, quantity=labels[col], stat=stat,
                          printed=note.printed, value=fmt_paper(paper_value(sc, m, col, stat)),
                          note=note.note.rstrip(".")))
    for col, text in UNIT_MISPRINTS.items():
        items.append(fill("table1.unit_misprint", quantity=labels[col], text=text))
    return items


def write_table1(runs: PaperRuns, out_dir: Path) -> list[Path]:
    """``table1.csv`` (every cell, ours beside the paper's) and ``table1.md``."""
    rows = table1_rows(runs.main, runs.start)
    csv_path = out_dir / TABLE_CSV
    with open(csv_path, "w", newline="", encoding="utf-8") as fh:
        writer = csv.DictWriter(fh, fieldnames=list(rows[0]))
        writer.writeheader()
        for row in rows:
            writer.writerow({k: ("" if v is None else repr(v) if isinstance(v, float) else v)
                             for k, v in row.items()})
    report = Report(fill("table1.title"))
    report.add(Para(fill("table1.intro")))
    report.add(Heading(2, fill("table1.static")), *table1_tables(runs))
    if runs.start:
        report.add(Heading(2, fill("table1.unloaded")), *table1_tables(runs, start=True))
    report.add(Heading(2, fill("table1.notes")), Bullets(transcription_notes()))
    md_path = out_dir / TABLE_MD
    md_path.write_text(to_markdown(report), encoding="utf-8")
    return [md_path, csv_path]
