"""The ``cbv`` command (CONTRACT.md, "CLI").

Every failure ends the same way: one line ``cbv: error: ...`` on stderr, no
traceback, exit status 2 for a bad command line or scenario and 1 for a run
that failed, and no result files (``write_results`` writes all or nothing).
Set ``CBV_TRACEBACK=1`` to see the traceback of an unexpected error.
"""

from __future__ import annotations

import os
import signal
import sys
import threading
import traceback
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import click
import numpy as np

from cbv_cosim import api, budget
from cbv_cosim.bench.profile import profile
from cbv_cosim.bench.sections import run_bench
from cbv_cosim.errors import EXIT_INPUT, Interrupted, describe, one_line
from cbv_cosim.fmu_build.builder import build_fmus, native_limitation
from cbv_cosim.interop.system_files import write_system_files
from cbv_cosim.paper.command import paper_command
from cbv_cosim.progress import ProgressBar
from cbv_cosim.results.data import BRIDGE_COLUMNS, vehicle_column
from cbv_cosim.results.files import check_writable
from cbv_cosim.scenario import load_scenario
from cbv_cosim.sweep import core as sweeps

EXIT_USAGE = EXIT_INPUT  # the command line or the scenario is wrong: nothing was run
EXIT_INTERRUPTED = 130


def error_status(exc: BaseException) -> tuple[str, int]:
    """The message and exit status of an exception that ends a command."""
    if isinstance(exc, click.UsageError) and exc.ctx is not None:
        return f"{exc.format_message()} (see '{exc.ctx.command_path} --help')", exc.exit_code
    if isinstance(exc, click.ClickException):
        return exc.format_message(), exc.exit_code
    return describe(exc)


def _terminate_as_interrupt():
    """Let SIGTERM end a command as Ctrl-C does (cleanly, status 130): the previous
    SIGINT and SIGTERM handlers, to restore, or None where none can be set (not the
    main thread)."""
    if threading.current_thread() is not threading.main_thread():
        return None

    def interrupt(signum, frame):  # noqa: ARG001
        raise KeyboardInterrupt

    return signal.getsignal(signal.SIGINT), signal.signal(signal.SIGTERM, interrupt)


def _finished() -> None:
    if threading.current_thread() is threading.main_thread():
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        signal.signal(signal.SIGTERM, signal.SIG_IGN)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """A Python warning as one tidy line: ``cbv: warning: ...``."""
    click.echo(f"cbv: warning: {one_line(message)}", err=True)


class _Stopped(Exception):
    """A KeyboardInterrupt carried past click, which would print a blank line for it."""


class CbvGroup(click.Group):
    """A click group that reports every error as one line on stderr."""

    def invoke(self, ctx: click.Context) -> Any:
        try:
            return super().invoke(ctx)
        except KeyboardInterrupt as exc:
            raise _Stopped(exc) from None

    def main(self, args: Sequence[str] | None = None, prog_name: str | None = None,
             complete_var: str | None = None, standalone_mode: bool = True, **extra: Any):
        previous = _terminate_as_interrupt()
        try:
            with warnings.catch_warnings():
                warnings.showwarning = _one_line_warning
                status = super().main(args, prog_name or "cbv", complete_var,
                                      standalone_mode=False, **extra)
        except (click.exceptions.Abort, KeyboardInterrupt, _Stopped) as exc:
            cause = exc.args[0] if isinstance(exc, _Stopped) else exc
            where = str(cause) if isinstance(cause, Interrupted) else "interrupted"
            click.echo(f"cbv: {where}", err=True)
            status = EXIT_INTERRUPTED
        except Exception as exc:  # the last resort: still one line, never a traceback
            if os.environ.get("CBV_TRACEBACK"):
                traceback.print_exc()
            message, status = error_status(exc)
            click.echo(f"cbv: error: {one_line(message)}", err=True)
        finally:
            if previous is not None:
                signal.signal(signal.SIGINT, previous[0])
                signal.signal(signal.SIGTERM, previous[1])
        status = status if isinstance(status, int) else 0
        if standalone_mode:
            sys.exit(status)
        return status


@click.group(cls=CbvGroup, context_settings={"help_option_names": ["-h", "--help"]})
@click.version_option(package_name="cbv-cosim", prog_name="cbv")
def main() -> None:
    """Co-simulation of a vehicle crossing a bridge: FMUs, master, monolithic reference."""


@main.command()
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              default=Path("build/fmus"), show_default=True, help="Folder for the FMUs.")
@click.option("--contacts", "contacts", multiple=True, type=click.IntRange(min=1),
              metavar="K", help="Also write Bridge_K<K>.fmu, the bridge with K contact "
              "points (repeatable; 1 is Bridge.fmu, always written).")
@click.option("--scenario", "scenario_file", metavar="SCENARIO.toml",
              type=click.Path(dir_okay=False, path_type=Path),
              help="Write the system files of this scenario (its vehicles, parameters, "
              "roads, step and stop time) instead of PT1's; builds the bridge it needs.")
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override a key of the system files' scenario (repeatable).")
def build(out_dir: Path, contacts: tuple[int, ...], scenario_file: Path | None,
          overrides: tuple[str, ...]) -> None:
    """Write VehicleTire.fmu and Bridge.fmu (and the system description files)."""
    # The scenario first: a wrong one is refused before anything is built.
    scenario = load_scenario(scenario_file, overrides) if scenario_file or overrides else None
    if scenario is not None:
        contacts = (*contacts, scenario.contact_points)
    written = dict(build_fmus(out_dir, contacts) or {})
    if native_limitation():
        click.echo(f"cbv build: note: {native_limitation()}", err=True)
    # The system files embed the FMUs just built: write them after every build.
    written.update(write_system_files(out_dir, scenario=scenario))
    for name, path in written.items():
        click.echo(f"{name}: {path}")


@main.command()
@click.argument("scenario_file", metavar="SCENARIO.toml",
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Folder for the results  [default: results/<scenario name>]")
@click.option("--set", "overrides", multiple=True, metavar="SECTION.KEY=VALUE",
              help="Override a scenario key, e.g. --set tire.model=NSST (repeatable).")
@click.option("--no-plots", is_flag=True, help="Write the data files only.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar, no summary.")
@click.option("--fmu-dir", type=click.Path(file_okay=False, path_type=Path),
              help="Prebuilt FMUs for co-simulation  [default: built as needed].")
def run(scenario_file: Path, out_dir: Path | None, overrides: tuple[str, ...],
        no_plots: bool, quiet: bool, fmu_dir: Path | None) -> None:
    """Run one scenario and write its results."""
    scenario = load_scenario(scenario_file, overrides)
    out_dir = out_dir if out_dir is not None else Path("results") / scenario_file.stem
    check_writable(out_dir)  # before the run, not after it
    size = budget.check(scenario)
    if size.seconds > budget.LONG_RUN_S and not quiet:
        click.echo(f"cbv: {size.steps} steps, about {budget.duration_text(size.seconds)} "
                   "(estimate); Ctrl-C stops it cleanly", err=True)
    with ProgressBar(scenario, enabled=not quiet) as bar:
        results = api.run(scenario, progress=bar, fmu_dir=fmu_dir)
    written = api.save(results, out_dir, plots=not no_plots)
    _finished()  # the results are there: from now on a signal cannot undo the run
    if not quiet:
        for line in summary_lines(results, out_dir, written):
            click.echo(line)


# The columns the run summary shows: (column, unit, scale from SI).
SUMMARY_COLUMNS = (
    ("u_v", "mm", 1e3), ("u_t", "mm", 1e3), ("w_mid", "mm", 1e3),
    ("a_v", "m/s^2", 1.0), ("a_t", "m/s^2", 1.0), ("a_mid", "m/s^2", 1.0),
    ("Fz", "kN", 1e-3), ("n_active", "", 1.0),
)


def summary_lines(results, out_dir: Path, written: Sequence[Path]) -> list[str]:
    """What an engineer checks first: DAF, extrema of the key columns, cost, files;
    for a half car (MODEL.md section 14) its bounce and pitch, then each axle."""
    half_car_columns = (
        ("u_b", "mm", 1e3), ("a_b", "m/s^2", 1.0), ("theta", "mrad", 1e3),
        ("theta_acc", "rad/s^2", 1.0),
        ("u_t1", "mm", 1e3), ("u_t2", "mm", 1e3), ("Fz1", "kN", 1e-3), ("Fz2", "kN", 1e-3),
        ("n_active1", "", 1.0), ("n_active2", "", 1.0),
    )
    s = results.scenario
    road = s.road.type
    if road not in ("flat", "file"):
        road += f" class {s.road.road_class}"
    prefixes = results.vehicle_prefixes
    extrema = results.extrema()
    width = 24 if results.half_car_prefixes else 18  # v1.theta_acc (rad/s^2)

    def row(column: str, unit: str, scale: float) -> list[str]:
        if column not in extrema:
            return []
        label = f"{column} ({unit})" if unit else column
        lo, hi = scale * extrema[column]["min"], scale * extrema[column]["max"]
        return [f"  {label:<{width}}{lo:>12.4g}{hi:>12.4g}"]

    def separation(column: str, who: str) -> list[str]:
        separated = int(np.count_nonzero(np.asarray(results[column]) <= 0))
        if not separated:
            return []
        return [f"{who}separation: {separated} of {s.n_steps + 1} time points with no contact"]

    if prefixes == (None,):
        springs = "" if s.tire.model == "NSST" else f" with {s.tire.n_springs} springs"
        head = [f"{s.tire.model}{springs}, {road}, v = {s.vehicle.speed:g} m/s, "
                f"dt = {s.simulation.dt:g} s, {s.n_steps} steps, {s.coupling.method}",
                f"DAF {results.daf:.4f}  (static midspan deflection "
                f"{1e3 * results.static_midspan_deflection:.2f} mm)"]
    else:
        who = f"{len(prefixes)} vehicles" if len(prefixes) > 1 else "1 vehicle"
        head = [f"{who}, {road}, dt = {s.simulation.dt:g} s, "
                f"{s.n_steps} steps, {s.coupling.method}",
                f"DAF {results.daf:.4f}  (largest quasi-static deflection at the sensor "
                f"{1e3 * results.static_reference:.2f} mm)"]
    lines = [*head, f"  {'':<{width}}{'min':>12}{'max':>12}"]
    for prefix in prefixes:
        spec = s.fleet[0] if prefix is None else s.fleet[int(prefix[1:]) - 1]
        if prefix is not None:
            arrow = "->" if spec.vehicle.sign > 0 else "<-"
            if spec.half_car is None:
                lines.append(f"  {prefix} ({arrow}, {spec.vehicle.speed:g} m/s, "
                             f"{spec.tire.model})")
            else:
                front, rear = spec.tires
                lines.append(f"  {prefix} ({arrow}, {spec.vehicle.speed:g} m/s, half car, "
                             f"{front.model} front, {rear.model} rear)")
        if spec.half_car is not None:
            for name, unit, scale in half_car_columns:
                lines += row(vehicle_column(prefix, name), unit, scale)
            for k, axle in ((1, "front"), (2, "rear")):
                lines += separation(vehicle_column(prefix, f"n_active{k}"),
                                    f"{prefix} {axle} axle ")
            continue
        for name, unit, scale in SUMMARY_COLUMNS:
            if prefix is None or name not in BRIDGE_COLUMNS:
                column = name if name in BRIDGE_COLUMNS else vehicle_column(prefix, name)
                lines += row(column, unit, scale)
        lines += separation(vehicle_column(prefix, "n_active"),
                            "" if prefix is None else f"{prefix} ")
    if prefixes != (None,):
        for name, unit, scale in SUMMARY_COLUMNS:
            if name in BRIDGE_COLUMNS:
                lines += row(name, unit, scale)
    c = results.coupling
    if c.get("iterations_mean") is not None:
        kind = "Newton" if c.get("method") == "monolithic" else "coupling"
        lines.append(f"{kind} iterations per step: mean {c['iterations_mean']:.3g}, "
                     f"max {c.get('iterations_max')}")
    lines.append(f"wall time {results.wall_time_s:.3g} s")
    lines.append(f"results in {out_dir}: {', '.join(p.name for p in written)}")
    return lines


@main.command()
@click.argument("sweep_file", metavar="SWEEP.toml",
                type=click.Path(dir_okay=False, path_type=Path))
@click.option("--out", "out_dir", type=click.Path(file_okay=False, path_type=Path),
              help="Folder for results.parquet, stats and report  [default: results/<sweep name>]")
@click.option("--scheduler", metavar="ADDRESS",
              help="Run on this Dask scheduler, e.g. tcp://host:8786  [default: a local cluster]")
@click.option("--workers", type=click.IntRange(min=1),
              help="Worker processes of the local cluster  [default: one per core]")
@click.option("--fresh", is_flag=True,
              help="Run every task again, forgetting the rows earlier runs left in the folder.")
@click.option("--quiet", "-q", is_flag=True, help="No progress bar, no summary.")
def sweep(sweep_file: Path, out_dir: Path | None, scheduler: str | None,
          workers: int | None, fresh: bool, quiet: bool) -> None:
    """Run every combination of a sweep file's axes, times its seeds, on Dask.

    Writes one row per task to DIR/results.parquet (and results.csv), the statistics
    over the seeds to DIR/stats.csv and a report to DIR/report.html and report.md.
    Rows reach DIR/parts as tasks end: run the same command again after an
    interruption and only the tasks without an ok row run. Failed tasks are rows
    with status "error"; the command then exits with status 1.
    """
    if scheduler and workers:
        raise click.UsageError("--workers sizes the local cluster; with --scheduler, "
                               "start workers with 'dask worker ADDRESS'")
    plan = sweeps.load_sweep(sweep_file)
    tasks = sweeps.plan_tasks(plan)  # every task checked: nothing ran
    sweeps.require_extra()
    fmus = sweeps.prepare_fmus(tasks)  # solvers installed; FMUs built once, here
    out_dir = out_dir if out_dir is not None else Path("results") / sweep_file.stem
    out_dir.mkdir(parents=True, exist_ok=True)  # an unwritable folder fails before the runs
    # Interrupted, it says how many rows are on disk (errors.Interrupted: status 130).
    outcome = sweeps.run_tasks(tasks, out_dir, sweep=plan, fmus=fmus, scheduler=scheduler,
                               workers=workers, progress=not quiet, fresh=fresh)
    written = [*outcome.written, *sweeps.write_analysis(out_dir)]
    if not quiet:
        for line in sweeps.summary_lines(outcome, written):
            click.echo(line)
    failed = outcome.failed
    if len(failed):
        first = failed.iloc[0]
        raise click.ClickException(
            f"{len(failed)} of {len(outcome.table)} tasks failed (first: task {first['task']}: "
            f"{first['error']}); all rows are in {written[0]}"
        )


@main.command("sweep-report")
@click.argument("result_dir", metavar="DIR", type=click.Path(file_okay=False, path_type=Path))
@click.option("--quiet", "-q", is_flag=True, help="Print nothing.")
def sweep_report(result_dir: Path, quiet: bool) -> None:
    """Rebuild a sweep's statistics and report from DIR/results.parquet alone.

    Writes DIR/stats.csv, stats.parquet, report.html, report.md and DIR/figures/.
    """
    written = sweeps.write_analysis(result_dir)
    if not quiet:
        click.echo(f"report in {result_dir}: {', '.join(p.name for p in written)}")


main.add_command(paper_command)


@main.command()
@click.option("--profile", "show_profile", is_flag=True,
              help="Instead: where the time of one PT1 step goes, per solver (cProfile).")
def bench(show_profile: bool) -> None:
    """Print the performance figures beside their targets."""
    if show_profile:
        profile(click.echo)
        return
    run_bench(click.echo)


if __name__ == "__main__":
    main()
