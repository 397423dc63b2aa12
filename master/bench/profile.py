"""Where the time of one PT1 step goes (``cbv bench --profile``): the monolithic
solver and the implicit co-simulation run a short stretch of the paper's PT1 under
``cProfile``, and each prints its most expensive functions in microseconds per
step, so that work on speed starts from numbers.
"""

from __future__ import annotations

import cProfile
import pstats
from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.cosim.master import solve_cosim
from cbv_cosim.solvers.monolithic import solve_monolithic

PROFILE_STEPS = 1000  # 1 s of PT1 at 1 ms
TOP = 15


def _pt1(method: str, steps: int) -> Scenario:
    s = Scenario()
    coupling = replace(s.coupling, method=method)
    return replace(s, coupling=coupling,
                   simulation=replace(s.simulation, stop_time=steps * s.simulation.dt))


def _lines(stats: pstats.Stats, steps: int, top: int) -> list[str]:
    """The ``top`` functions by own time: us per step (own, and with what they call)."""
    rows = sorted(stats.stats.items(), key=lambda kv: kv[1][2], reverse=True)[:top]
    out = [f"  {'own us/step':>12}  {'total us/step':>13}  {'calls/step':>10}  function"]
    for (path, line, name), (_, calls, own, total, _) in rows:
        where = f"{Path(path).parent.name}/{Path(path).name}:{line}" if line else path
        out.append(f"  {1e6 * own / steps:12.1f}  {1e6 * total / steps:13.1f}  "
                   f"{calls / steps:10.2f}  {name} ({where})")
    return out


def _run(s: Scenario, road, fmu_dir):
    if s.coupling.method == "monolithic":
        return solve_monolithic(s, road)
    return solve_cosim(s, road, fmu_dir=fmu_dir)


def profile(echo: Callable[[str], None] = print, steps: int = PROFILE_STEPS,
            top: int = TOP, fmu_dir: Path | None = None) -> None:
    """Profile ``steps`` steps of PT1 with each solver and print the top functions."""
    fmu_dir = ensure_fmus(fmu_dir)
    for method in ("monolithic", "implicit"):
        s = _pt1(method, steps)
        road = road_for_scenario(s)
        _run(s, road, fmu_dir)  # warm: imports, FMU loading, caches
        profiler = cProfile.Profile()
        profiler.enable()
        results = _run(s, road, fmu_dir)
        profiler.disable()
        stats = pstats.Stats(profiler)
        per_step = 1e6 * results.wall_time_s / steps
        echo(f"PT1, {method}: {per_step:.0f} us per step over {steps} steps "
             f"(under the profiler; {results.coupling.get('iterations_mean', 0):.3g} "
             "iterations per step)")
        for line in _lines(stats, steps, top):
            echo(line)
        echo("")


__all__ = ["profile"]
