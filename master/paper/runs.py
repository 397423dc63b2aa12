"""The runs behind ``cbv paper``: which cases, their scenarios, running them (in
parallel processes if asked) and storing each one's results.

Every case is one ``api.run`` of a validated :class:`Scenario`. The paper's two
pavements times its three tire models are run from both initial states
(MODEL.md section 7: our static start and the paper's unloaded start (23)).
Two further kinds of run support the report: per-spring forces for Fig. 12 come
from the monolithic solver (the co-simulation interface does not carry them),
and a flat-road run per speed separates the moving-load response from the
roughness-driven one. Beyond the paper, both pavements are also crossed by a half
car built from the quarter car (:mod:`.half_car`, monolithic).
"""

from __future__ import annotations

import dataclasses
import os
import sys
from collections.abc import Callable, Iterable
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np
from tqdm import tqdm

from cbv_cosim import api
from cbv_cosim.errors import RunError, describe
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.paper import half_car
from cbv_cosim.paper.data import MODELS, N_SPRINGS, SCENARIOS
from cbv_cosim.results import Results
from cbv_cosim.results.files import SUMMARY, write_summary_json
from cbv_cosim.scenario import Scenario, ScenarioError, validate

INITIAL_STATES = ("static", "unloaded")
# --quick: the first 40 % of each crossing at the same time step. Each quick run is
# then the beginning of its full run, step for step (a larger time step would be a
# different calculation, with its own convergence behaviour).
QUICK_FRACTION = 0.4
QUICK_OTHER_SEEDS = 1
QUICK_DT_CHECK = ("RNMST",)  # --quick: the time-step check for one model only
OTHER_SEEDS = 3  # further road realisations, monolithic, for the spread of the peaks


class PaperRunError(RunError):
    """One of the paper's runs failed; the message names the run and the cause."""


@dataclass(frozen=True)
class Case:
    scenario: str  # "PT1" or "PT2"
    model: str  # "NSST", "NMST", "RNMST"
    initial_state: str = "static"
    method: str = "implicit"
    road: str = "paper"  # "paper": the scenario's pavement; "flat": reference run
    # "main", "start" (unloaded), "fig12", "flat", "seeds", "dt", "half_car" (beyond the paper)
    purpose: str = "main"
    seed_offset: int = 0  # added to the report's road seed ("seeds": other realisations)
    dt_factor: float = 1.0  # times the scenario's time step ("dt": the time-step check)
    vehicle: str = "quarter_car"  # or "half_car" (:mod:`.half_car`)

    @property
    def key(self) -> str:
        parts = [self.scenario.lower(), self.model.lower(), self.initial_state]
        if self.road == "flat":
            parts.append("flat")
        if self.seed_offset:
            parts.append(f"seed+{self.seed_offset}")
        if self.dt_factor != 1.0:
            parts.append(f"dt_x{self.dt_factor:g}")
        if self.vehicle != "quarter_car":
            parts.append(self.vehicle)
        if self.purpose in ("fig12", "seeds", "flat", "dt", "half_car"):
            parts.append(self.method)
        return "_".join(parts)


def paper_scenario(case: Case, *, base: Scenario | None = None, seed: int = 0,
                   quick: bool = False) -> Scenario:
    """The validated scenario of a case: MODEL.md section 10 defaults plus the
    paper's pavement, speed, tire model and spring count (a half car case: the half
    car built from that quarter car, :func:`.half_car.half_car_scenario`)."""
    base = Scenario() if base is None else base
    p = SCENARIOS[case.scenario]
    road = dataclasses.replace(base.road, type="flat" if case.road == "flat" else p.road_type,
                               road_class=p.road_class, seed=seed + case.seed_offset)
    sim = base.simulation
    sim = dataclasses.replace(sim, dt=sim.dt * case.dt_factor)
    if quick:
        crossing = (base.bridge.length - base.vehicle.x_start) / p.speed
        sim = dataclasses.replace(sim, stop_time=QUICK_FRACTION * crossing)
    s = dataclasses.replace(
        base,
        vehicle=dataclasses.replace(base.vehicle, speed=p.speed,
                                    initial_state=case.initial_state),
        tire=dataclasses.replace(base.tire, model=case.model, n_springs=N_SPRINGS[case.model]),
        road=road,
        simulation=sim,
        coupling=dataclasses.replace(base.coupling, method=case.method),
    )
    if case.vehicle == "half_car":
        return half_car.half_car_scenario(validate(s))
    return validate(s)


def paper_cases(method: str, other_seeds: int = OTHER_SEEDS,
                dt_check: tuple[str, ...] = MODELS) -> list[Case]:
    """All runs of ``cbv paper`` with the given coupling method.

    Besides the paper's cases (``method``), supporting runs with the monolithic
    solver: Fig. 12's per-spring forces, flat-road references and
    ``other_seeds`` further road realisations of the main cases (how much of a
    difference from the paper a different random road can explain), and the main
    cases at half the time step (the paper does not state its step).
    """
    cases = [
        Case(sc, model, state, method, purpose="main" if state == "static" else "start")
        for sc in SCENARIOS for state in INITIAL_STATES for model in MODELS
    ]
    if method != "monolithic":
        cases += [Case(sc, "RNMST", "static", "monolithic", purpose="fig12") for sc in SCENARIOS]
    # Reference: the same vehicle on a flat road (moving-load response only).
    cases += [Case(sc, "RNMST", "static", "monolithic", road="flat", purpose="flat")
              for sc in SCENARIOS]
    cases += [Case(sc, model, "static", "monolithic", purpose="seeds", seed_offset=k)
              for k in range(1, other_seeds + 1) for sc in SCENARIOS for model in MODELS]
    cases += [Case(sc, model, "static", "monolithic", purpose="dt", dt_factor=0.5)
              for sc in SCENARIOS for model in dt_check]
    cases += half_car_cases()
    return cases


def half_car_cases() -> list[Case]:
    """Beyond the paper: both pavements with the half car, NSST and RNMST, monolithic."""
    return [Case(sc, model, "static", "monolithic", purpose="half_car", vehicle="half_car")
            for sc in SCENARIOS for model in half_car.HALF_CAR_MODELS]


def fig12_case(method: str, scenario: str) -> Case:
    """The case whose per-spring forces Fig. 12 shows (always a monolithic run)."""
    if method == "monolithic":
        return Case(scenario, "RNMST", "static", "monolithic", purpose="main")
    return Case(scenario, "RNMST", "static", "monolithic", purpose="fig12")


def _keeps_spring_forces(case: Case) -> bool:
    return case.model == "RNMST" and case.method == "monolithic" and case.road == "paper" \
        and case.initial_state == "static" and case.vehicle == "quarter_car"


def run_case(case: Case, scenario: Scenario, out_dir: Path | None,
             fmu_dir: str | Path | None) -> tuple[Case, Results]:
    """One run, its files written to ``out_dir`` (a worker process calls this)."""
    try:
        if case.vehicle == "half_car":
            results = half_car.run(scenario)
        else:
            results = api.run(scenario, fmu_dir=fmu_dir)
    except ScenarioError:
        raise  # a solver that is not available: nothing ran, the message says why
    except Exception as exc:
        message, _ = describe(exc)
        raise PaperRunError(f"run {case.key} ({case.method}) failed: {message}",
                            getattr(exc, "time", None)) from exc
    if out_dir is not None:
        save_run(case, results, out_dir)
    if not _keeps_spring_forces(case):
        results.spring_forces = None  # 10 MB a run: only Fig. 12's runs carry them back
    return case, results


def save_run(case: Case, results: Results, out_dir: Path) -> None:
    """The paper's runs in the layout of ``cbv run`` (CONTRACT.md); supporting runs as
    ``summary.json`` and a compressed ``timeseries.npz`` (the CSV costs 0.4 s a run)."""
    if case.purpose in ("main", "start"):
        api.save(results, out_dir, plots=False)
        return
    out_dir.mkdir(parents=True, exist_ok=True)
    write_summary_json(out_dir / SUMMARY, results)
    np.savez_compressed(out_dir / "timeseries.npz",
                        **{k: np.asarray(v) for k, v in results.columns.items()})


def prepare_fmus(methods: Iterable[str], fmu_dir: str | Path | None) -> str | Path | None:
    """Build (or find) the FMUs once, before worker processes would race to do it."""
    if not any(api.solver_for(m)[1] for m in set(methods)):
        return fmu_dir
    return ensure_fmus(None if fmu_dir is None else Path(fmu_dir))


def run_cases(
    cases: list[Case],
    scenarios: dict[Case, Scenario],
    runs_dir: Path | None,
    *,
    jobs: int = 1,
    fmu_dir: str | Path | None = None,
    progress: bool = True,
    on_done: Callable[[Case, Results], None] | None = None,
) -> dict[Case, Results]:
    """Run every case; ``jobs > 1`` runs them in that many processes.

    A tqdm bar counts finished runs, weighted by their time steps so that it
    moves evenly across short (20 m/s) and long (5 m/s) crossings.
    """
    fmu_dir = prepare_fmus((c.method for c in cases), fmu_dir)
    # Longest first: the pool's last runs are then the short ones.
    order = sorted(cases, key=lambda c: -scenarios[c].n_steps)
    total = sum(scenarios[c].n_steps for c in order)
    out: dict[Case, Results] = {}

    def folder(case: Case) -> Path | None:
        return None if runs_dir is None else runs_dir / case.key

    pool = ProcessPoolExecutor(max_workers=min(jobs, len(order))) if jobs > 1 else None
    try:
        # Submitted before the bar exists: no tqdm thread is alive when workers fork.
        futures = ([pool.submit(run_case, c, scenarios[c], folder(c), fmu_dir) for c in order]
                   if pool is not None else [])
        with tqdm(total=total, unit="step", desc="cbv paper", file=sys.stderr,
                  disable=not progress, dynamic_ncols=True, unit_scale=True) as bar:

            def done(case: Case, results: Results) -> None:
                out[case] = results
                bar.update(scenarios[case].n_steps)
                bar.set_postfix_str(f"{len(out)}/{len(order)} runs, last {case.key}")
                if on_done is not None:
                    on_done(case, results)

            if pool is None:
                for case in order:
                    done(*run_case(case, scenarios[case], folder(case), fmu_dir))
            else:
                for future in as_completed(futures):
                    done(*future.result())
    finally:
        if pool is not None:
            pool.shutdown(cancel_futures=True)
    return out


def default_jobs() -> int:
    return max(1, os.cpu_count() or 1)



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
    # The paper's runs and their supporting runs (the half car's are not among them).
    cases: dict[Case, Results] = field(default_factory=dict)
    half_car: dict[tuple[str, str], Results] = field(default_factory=dict)  # beyond the paper

    def reference(self, sc: str, model: str) -> Results | None:
        """The main run of a case (the report's time step)."""
        return self.main.get((sc, model))

    def some_scenario(self) -> Scenario:
        """The scenario of any main run (the parameters all of them share)."""
        return next(iter(self.main.values())).scenario

    @classmethod
    def sort(cls, method: str, results: dict[Case, Results]) -> PaperRuns:
        runs = cls(method, cases={c: r for c, r in results.items() if c.vehicle == "quarter_car"})
        for case, r in results.items():
            key = (case.scenario, case.model)
            if case.vehicle == "half_car":
                runs.half_car[key] = r
            elif case.purpose == "main":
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
