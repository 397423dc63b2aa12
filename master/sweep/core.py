"""Parameter sweeps, the front door: every combination of some scenario keys, times
road seeds, on Dask (CONTRACT.md, "Sweep file (TOML) for `cbv sweep`").

The flow, one module each::

    sweep file -> tasks            plan.py       (checked once; each named by a hash)
    tasks -> Dask workers -> rows  execution.py  (worker.py: one task on a worker)
    rows -> DIR/parts -> results   store.py      (atomic parts, resumable, compacted)
    results -> statistics          stats.py      (stats.csv, convergence)
    statistics -> report           figures.py, report.py (report.md, report.html)

``run_sweep`` runs them all; ``cbv sweep`` and ``cbv sweep-report`` (which starts
from ``results.parquet`` alone) call the same pieces.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

from cbv_cosim.scenario import _fmt
from cbv_cosim.sweep.execution import (
    ALLOWED_FAILURES,
    INSTALL_HINT,
    TASK_RETRIES,
    Interrupted,
    MissingExtraError,
    SweepOutcome,
    dask_client,
    default_workers,
    prepare_fmus,
    require_extra,
    run_tasks,
)
from cbv_cosim.sweep.figures import write_figures
from cbv_cosim.sweep.plan import Sweep, SweepError, Task, load_sweep, plan_tasks, task_id
from cbv_cosim.sweep.report import report_html, report_markdown
from cbv_cosim.sweep.stats import axes_of, combinations, describe, statistics_table
from cbv_cosim.sweep.store import (
    PARTS_DIR,
    RESULTS_CSV,
    RESULTS_PARQUET,
    ResultStore,
    read_results,
    save_table,
    write_atomically,
)
from cbv_cosim.sweep.worker import EXTREMA_COLUMNS, MEASURES, FmuSource, run_task

__all__ = [
    "ALLOWED_FAILURES", "EXTREMA_COLUMNS", "INSTALL_HINT", "MEASURES", "PARTS_DIR",
    "RESULTS_CSV", "RESULTS_PARQUET", "TASK_RETRIES", "FmuSource", "Interrupted",
    "MissingExtraError", "ResultStore", "Sweep", "SweepError", "SweepOutcome", "Task",
    "dask_client", "default_workers", "load_sweep", "plan_tasks", "prepare_fmus",
    "read_results", "require_extra", "run_sweep", "run_task", "run_tasks", "save_table",
    "summary_lines", "task_id", "write_analysis",
]

STATS_CSV = "stats.csv"
STATS_PARQUET = "stats.parquet"
REPORT_MD = "report.md"
REPORT_HTML = "report.html"
FIGURES_DIR = "figures"
SUMMARY_ROWS = 20  # combinations shown in the summary table
SUMMARY_FAILURES = 3  # failed tasks quoted in the summary


def write_analysis(out_dir: str | Path) -> list[Path]:
    """From ``DIR/results.parquet`` alone: ``stats.csv`` and ``stats.parquet``, the
    figures in ``DIR/figures/``, ``report.html`` and ``report.md``; returns the files
    (figures apart)."""
    require_extra()
    out_dir = Path(out_dir)
    table, info = read_results(out_dir)
    axes = axes_of(table)
    stats = statistics_table(table)
    written = write_atomically({
        out_dir / STATS_CSV: lambda p: stats.to_csv(p, index=False),
        out_dir / STATS_PARQUET: lambda p: stats.to_parquet(p, index=False, engine="pyarrow"),
    })
    figures = write_figures(table, axes, out_dir / FIGURES_DIR)
    markdown = report_markdown(table, info, axes, stats, figures, out_dir)
    page = report_html(markdown, out_dir)
    return written + write_atomically({
        out_dir / REPORT_HTML: lambda p: p.write_text(page, encoding="utf-8"),
        out_dir / REPORT_MD: lambda p: p.write_text(markdown, encoding="utf-8"),
    })


def run_sweep(path: str | Path, out_dir: str | Path, *, scheduler: str | None = None,
              workers: int | None = None, progress: bool = False,
              fresh: bool = False) -> SweepOutcome:
    """Read a sweep file, check every task, run those without a row in ``out_dir``,
    write the table, the statistics and the report: the Python front door."""
    sweep = load_sweep(path)
    outcome = run_tasks(plan_tasks(sweep), out_dir, sweep=sweep, scheduler=scheduler,
                        workers=workers, progress=progress, fresh=fresh)
    outcome.written += write_analysis(out_dir)
    return outcome


# ---------------------------------------------------------------------------
# The summary on the terminal.


def _cell(value: Any) -> str:
    if isinstance(value, float):
        return f"{value:.4g}"
    return str(value)


def _text_table(header: Sequence[str], rows: Sequence[Sequence[Any]]) -> list[str]:
    cells = [list(header), *([_cell(v) for v in row] for row in rows)]
    widths = [max(len(r[j]) for r in cells) for j in range(len(header))]
    return ["  " + "  ".join(c.rjust(w) for c, w in zip(r, widths, strict=True)).rstrip()
            for r in cells]


def _headline(outcome: SweepOutcome) -> str:
    n, failed = len(outcome.table), len(outcome.failed)
    counts = f"{n - failed} ok, {failed} failed"
    if not outcome.computed:
        return (f"{n} tasks, each with its row from an earlier run (--fresh runs them "
                f"again): {counts}")
    line = f"{n} tasks on {outcome.n_workers} workers in {outcome.elapsed_s:.3g} s: {counts}"
    if outcome.reused:
        line += f"; {outcome.reused} rows from earlier runs, {outcome.computed} computed now"
    return line


def summary_lines(outcome: SweepOutcome, written: Sequence[Path] = ()) -> list[str]:
    """Tasks, time, then the DAF per combination of the axes (over the seeds)."""
    table, axes = outcome.table, outcome.axes
    lines = [_headline(outcome)]
    rows = []
    for combination in combinations(table):
        ok = combination.ok["daf"].to_numpy(dtype=float)
        s = describe(ok)
        stats = ([s["mean"], ok.min(), ok.max(), s["characteristic"]] if len(ok)
                 else ["-"] * 4)
        # Axis values in full (they name the case); the DAF to four digits.
        rows.append([*(str(v) for v in combination.values.values()),
                     f"{len(ok)}/{len(combination.rows)}",
                     *("-" if isinstance(v, float) and v != v else v for v in stats)])
    header = [*axes, "ok", "daf mean", "daf min", "daf max", "mean+1.645sd"]
    lines += _text_table(header, rows[:SUMMARY_ROWS])
    if len(rows) > SUMMARY_ROWS:
        lines.append(f"  ... {len(rows) - SUMMARY_ROWS} more combinations")
    for _, row in outcome.failed.head(SUMMARY_FAILURES).iterrows():
        labels = ", ".join([*(f"{a} = {_fmt(_plain(row[a]))}" for a in axes),
                            f"seed {row['seed']}"])
        lines.append(f"failed: task {row['task']} ({labels}): {row['error']}")
    failed = len(outcome.failed)
    if failed > SUMMARY_FAILURES:
        lines.append(f"failed: ... {failed - SUMMARY_FAILURES} more (the error column)")
    if written:
        folder = written[0].parent
        lines.append(f"results in {folder}: {', '.join(p.name for p in written)}")
    return lines


def _plain(value: Any) -> Any:
    """A numpy scalar from a table cell as the Python value it holds."""
    return value.item() if hasattr(value, "item") else value
