"""``cbv bench``: the project's performance figures, each beside its target.

Every section is a function returning a small :class:`Table`; ``SECTIONS`` lists
them in the order they are printed. A further figure (FMU step costs,
co-simulation over monolithic ratios, ...) is one more function in that list.
A section that cannot run (a module not installed yet) reports why in its table
instead of stopping the others.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from .scenario import Scenario, ScenarioError

MONOLITHIC_REPEATS = 5


@dataclass
class Row:
    figure: str
    value: float | None  # None: not measured (see note)
    target: float | None = None  # the value must stay at or below it
    unit: str = "s"
    note: str = ""

    @property
    def status(self) -> str:
        if self.value is None:
            return self.note or "n/a"
        if self.target is None:
            return self.note
        verdict = "ok" if self.value <= self.target else "OVER TARGET"
        return f"{verdict}; {self.note}" if self.note else verdict


@dataclass
class Table:
    title: str
    rows: list[Row] = field(default_factory=list)

    def lines(self) -> list[str]:
        width = max([36, *(len(r.figure) for r in self.rows)])  # aligned across tables
        out = [self.title, f"  {'figure':<{width}}  {'value':>10}  {'target':>10}  status"]
        for r in self.rows:
            value = "-" if r.value is None else f"{r.value:.4g} {r.unit}"
            target = "-" if r.target is None else f"{r.target:g} {r.unit}"
            out.append(f"  {r.figure:<{width}}  {value:>10}  {target:>10}  {r.status}")
        return out


def _unavailable(figure: str, exc: Exception, target: float | None) -> Row:
    missing = getattr(exc, "name", None)
    return Row(figure, None, target, note=f"not available ({missing or exc})")


def road_generation() -> Table:
    """PT1 road: 25 m at 1 mm, 12500 harmonics (MODEL.md section 5 asks O(M log M))."""
    figure, target = "PT1 profile generation (median)", 0.2
    try:
        from .bench_road import profile_generation_seconds
    except ImportError as exc:
        return Table("Road profile", [_unavailable(figure, exc, target)])
    return Table("Road profile", [Row(figure, profile_generation_seconds(), target)])


def pt1_scenario(method: str) -> Scenario:
    """The default scenario is the paper's PT1: class A, 5 m/s, dt 1 ms, RNMST 250 springs."""
    s = Scenario()
    return replace(s, coupling=replace(s.coupling, method=method))


def monolithic_pt1() -> Table:
    """Wall time of the monolithic reference on PT1, stepping only (road built once)."""
    figure = f"monolithic PT1 run (median of {MONOLITHIC_REPEATS})"
    target = 1.0
    try:
        from .api import build_road, solver_for

        scenario = pt1_scenario("monolithic")
        solve, _ = solver_for("monolithic")
        road = build_road(scenario)
    except (ImportError, ScenarioError) as exc:
        return Table("Monolithic solver", [_unavailable(figure, exc, target)])
    times = [solve(scenario, road).wall_time_s for _ in range(MONOLITHIC_REPEATS)]
    note = f"{scenario.n_steps} steps, min {min(times):.3g} s"
    return Table("Monolithic solver", [Row(figure, statistics.median(times), target, note=note)])


SECTIONS: list[Callable[[], Table]] = [road_generation, monolithic_pt1]


def run_bench(echo: Callable[[str], None] = print) -> list[Table]:
    """Run every section and print its table as soon as it is measured."""
    tables = []
    for section in SECTIONS:
        table = section()
        for line in table.lines():
            echo(line)
        echo("")
        tables.append(table)
    return tables
