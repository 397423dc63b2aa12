"""The Python front door: one call from a scenario to its results.

    import cbv_cosim
    results = cbv_cosim.run({"coupling": {"method": "monolithic"}})
    cbv_cosim.save(results, "results/pt1")

``run`` validates the scenario (whatever form it comes in), builds the road
profile and hands both to the solver that ``coupling.method`` names.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from cbv_cosim import budget
from cbv_cosim.results import Results
from cbv_cosim.results.files import write_results
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import Scenario, load_scenario, scenario_from_dict, validate
from cbv_cosim.solvers.cosim.master import solve_cosim
from cbv_cosim.solvers.driver import Progress
from cbv_cosim.solvers.monolithic import solve_monolithic

Solver = Callable[..., Results]

# Which solver each coupling.method runs, and whether it takes FMUs.
SOLVERS: dict[str, tuple[Solver, bool]] = {
    "monolithic": (solve_monolithic, False),
    "implicit": (solve_cosim, True),
    "explicit": (solve_cosim, True),
}


def as_scenario(scenario: Scenario | Mapping[str, Any] | str | Path) -> Scenario:
    """A validated Scenario from a Scenario, a ``{section: {key: value}}`` dict or a TOML path."""
    if isinstance(scenario, Scenario):
        return validate(scenario)
    if isinstance(scenario, Mapping):
        return scenario_from_dict(scenario)
    if isinstance(scenario, str | Path):
        return load_scenario(scenario)
    raise TypeError(f"run() takes a Scenario, a dict or a TOML path, not {type(scenario).__name__}")


def build_road(scenario: Scenario):
    """The road profile of the run (MODEL.md section 5)."""
    return road_for_scenario(scenario)


def solver_for(method: str) -> tuple[Solver, bool]:
    """The solve function for ``coupling.method`` and whether it uses FMUs."""
    return SOLVERS[method]


def run(
    scenario: Scenario | Mapping[str, Any] | str | Path,
    *,
    progress: Progress | None = None,
    fmu_dir: str | Path | None = None,
) -> Results:
    """Run one scenario and return its :class:`Results`.

    ``progress(steps_done_increment, info)`` is called as the run advances;
    ``fmu_dir`` holds prebuilt FMUs for co-simulation (default: built as needed).
    """
    scenario = as_scenario(scenario)
    budget.check(scenario)  # a run that cannot fit in memory is refused before it starts
    solve, uses_fmus = solver_for(scenario.coupling.method)
    road = build_road(scenario)
    kwargs: dict[str, Any] = {"progress": progress}
    if uses_fmus:
        kwargs["fmu_dir"] = fmu_dir
    start = time.perf_counter()
    # Overflow or NaN inside a step is caught as a non-finite state or output, an
    # error naming the time (both solvers check every step): no raw numpy warning.
    with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
        results = solve(scenario, road, **kwargs)
    elapsed = time.perf_counter() - start
    if results.road_x is None and road is not None:
        results.road_x, results.road_z = road.x, road.z
    if not results.wall_time_s:
        # Solvers time their own stepping (FMU builds excluded); this is the fallback.
        results.wall_time_s = elapsed
    results.coupling.setdefault("method", scenario.coupling.method)
    return results


def save(results: Results, out_dir: str | Path, plots: bool = True) -> list[Path]:
    """Write the result files of CONTRACT.md to ``out_dir`` (all of them or none)."""
    return write_results(results, Path(out_dir), plots=plots)
