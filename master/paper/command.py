"""``cbv paper``: the seed paper's two scenarios with its three tire models, and
its Table I and figures side by side with ours (CONTRACT.md, "CLI").

    cbv paper --out results/paper              # co-simulation (implicit coupling)
    cbv paper --out results/paper --method monolithic --jobs 2
    python -m cbv_cosim.paper --out DIR        # the same command on its own (__main__)

Data flow: cases (:mod:`.runs`) -> ``api.run`` per case, in parallel processes
with ``--jobs`` -> numbers (:mod:`.analysis`, :mod:`.claims`, :mod:`.findings`)
-> figures (:mod:`.figures`, :mod:`.figures_contact`) -> Table I files
(:mod:`.table1`) and the report (:mod:`.narrative` with the words of
``templates/``, rendered by :mod:`.report`). Written to DIR (names: :mod:`.outputs`):

- ``table1.md``, ``table1.csv``: every cell of the paper's Table I, ours beside its;
- ``fig*.png``, ``initial_state.png``, ``table1_overview.png``: the figures;
- ``report.md`` (figures linked) and ``report.html`` (figures embedded);
- ``claims.json``: the paper's qualitative claims with our verdicts and numbers;
- ``fig12_spring_forces_<pt>.csv``: the per-spring forces of Fig. 12;
- ``runs/<case>/``: each run's ``timeseries.csv``, ``summary.json``, ``road.csv``.

Beyond the paper, the report ends with a section of its own (:mod:`.beyond`): both
pavements crossed by a half car built from the paper's quarter car (:mod:`.half_car`,
four monolithic runs, ``runs/*_half_car_monolithic/``), with its table, findings and
the figures ``beyond_half_car_*.png`` (:mod:`.figures_half_car`).
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from pathlib import Path

import click

from cbv_cosim.paper.claims import Claim, evaluate_claims
from cbv_cosim.paper.data import MODELS
from cbv_cosim.paper.narrative import build_report
from cbv_cosim.paper.outputs import (
    CLAIMS_JSON,
    REPORT_HTML,
    REPORT_MD,
    write_claims,
    write_fig12_data,
    write_figures,
)
from cbv_cosim.paper.report import write_report
from cbv_cosim.paper.runs import (
    OTHER_SEEDS,
    QUICK_DT_CHECK,
    QUICK_FRACTION,
    QUICK_OTHER_SEEDS,
    PaperRuns,
    default_jobs,
    paper_cases,
    paper_scenario,
    run_cases,
)
from cbv_cosim.paper.table1 import write_table1

METHODS = ("implicit", "explicit", "monolithic")


@dataclass
class PaperOutput:
    out_dir: Path
    files: list[Path]
    claims: list[Claim]
    runs: PaperRuns
    wall_time_s: float
    run_time_s: float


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

    files = write_table1(runs, out_dir)
    captions = write_figures(runs, out_dir, method, jobs or default_jobs())
    files += [out_dir / name for name in captions]
    files += write_fig12_data(runs, out_dir)
    claims = evaluate_claims(runs.main, runs.start)
    seed_claims = {k: evaluate_claims(v) for k, v in runs.seeds.items()
                   if len(v) == len(runs.main)}
    files.append(write_claims(out_dir / CLAIMS_JSON, claims, seed_claims, seed))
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
    n_runs = len(out.runs.cases) + len(out.runs.half_car)
    click.echo(f"{n_runs} runs in {out.run_time_s:.1f} s, report in "
               f"{out.wall_time_s:.1f} s: {out.out_dir / REPORT_HTML}")
    for c in out.claims:
        click.echo(f"  {c.verdict:>16}: {c.paper}")
