"""``cbv bench``: the project's performance figures, each beside its target.

Every section is a function returning a small :class:`Table`; ``SECTIONS`` lists
them in the order they are printed. A further figure (FMU step costs,
co-simulation over monolithic ratios, ...) is one more function in that list.
"""

from __future__ import annotations

import statistics
from collections.abc import Callable
from dataclasses import dataclass, field, replace

from cbv_cosim.bench.continuous import continuous_step_ratios, eigen_analysis_seconds
from cbv_cosim.bench.fmus import contacts_overhead, fmu_step_costs, layer_overhead
from cbv_cosim.bench.road import profile_generation_seconds
from cbv_cosim.bench.speed import (
    BEFORE,
    ITERATIONS_BEFORE,
    TARGET_RATIOS,
    TARGETS_US,
    iqn_update_us,
    monolithic_us,
    nsst_smooth,
    reference_us,
)
from cbv_cosim.fmu_build.builder import native_limitation
from cbv_cosim.fmu_build.cache import ensure_fmus
from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import HalfCarConfig, Scenario, VehicleSpec, validate
from cbv_cosim.solvers.cosim.master import solve_cosim
from cbv_cosim.solvers.monolithic import solve_monolithic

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


def road_generation() -> Table:
    """PT1 road: 25 m at 1 mm, 12500 harmonics (MODEL.md section 5 asks O(M log M))."""
    figure, target = "PT1 profile generation (median)", 0.2
    return Table("Road profile", [Row(figure, profile_generation_seconds(), target)])


def pt1_scenario(method: str) -> Scenario:
    """The default scenario is the paper's PT1: class A, 5 m/s, dt 1 ms, RNMST 250 springs."""
    s = Scenario()
    return replace(s, coupling=replace(s.coupling, method=method))


def monolithic_pt1() -> Table:
    """Wall time of the monolithic reference on PT1, stepping only (road built once)."""
    figure = f"monolithic PT1 run (median of {MONOLITHIC_REPEATS})"
    target = 1.0
    scenario = pt1_scenario("monolithic")
    road = road_for_scenario(scenario)
    times = [solve_monolithic(scenario, road).wall_time_s for _ in range(MONOLITHIC_REPEATS)]
    note = f"{scenario.n_steps} steps, min {min(times):.3g} s"
    return Table("Monolithic solver", [Row(figure, statistics.median(times), target, note=note)])


def _speed_row(name: str, value: float, reference: float, note: str = "") -> list[Row]:
    """A step cost beside its absolute target, and its machine-corrected ratio to the
    figure before the work on speed beside the target ratio (bench/speed.py)."""
    rows = [Row(f"{name}", value, TARGETS_US[name], unit="us", note=note)]
    before, ref_before = BEFORE[name], BEFORE["reference"]
    if before > 0.0 and ref_before > 0.0:
        ratio = (value / reference) / (before / ref_before)
        rows.append(Row(f"{name}, over before (machine-corrected)", ratio,
                        round(TARGET_RATIOS[name], 3), unit="x",
                        note=f"before {before:.0f} us with reference {ref_before:.2f} us"))
    return rows


def step_costs() -> Table:
    """The speed issue's step costs: monolithic PT1 and the smooth NSST case, implicit
    PT1 with its iterations, one IQN-ILS update; each beside its absolute target (set on
    a faster machine) and as a ratio to the earlier figure, corrected for the machine by
    the reference workload measured in this run (bench/speed.py)."""
    title = "Step costs (microseconds; ratios corrected by the reference workload)"
    reference = reference_us()
    rows = [Row("reference workload", reference, unit="us",
                note="fixed mix of small numpy operations; measures the machine")]
    rows += _speed_row("monolithic PT1", monolithic_us(pt1_scenario("monolithic")), reference,
                       "RNMST 250 springs, rough road")
    rows += _speed_row("monolithic NSST smooth", monolithic_us(nsst_smooth()), reference,
                       "paper quarter car, 25 m at 5 m/s, 5 modes")
    s = pt1_scenario("implicit")
    res = solve_cosim(s, road_for_scenario(s), fmu_dir=ensure_fmus(None))
    iterations = res.coupling["iterations_mean"]
    rows += _speed_row("implicit PT1", 1e6 * res.wall_time_s / s.n_steps, reference,
                       f"Gauss-Seidel, IQN-ILS, {iterations:.4f} iterations per step")
    rows.append(Row("implicit PT1, iterations per step", iterations, ITERATIONS_BEFORE,
                    unit="it"))
    rows += _speed_row("IQN-ILS update", iqn_update_us(), reference,
                       "next_iterate on PT1's four coupling components")
    return Table(title, rows)


def fmu_steps() -> Table:
    """One doStep (with its setReal/getReal) of each FMU through fmpy, and a state round trip."""
    title = "FMU calls (median, microseconds)"
    costs = fmu_step_costs(ensure_fmus(None))
    reference = reference_us()
    rows = []
    for name, value in costs.items():
        if name in TARGETS_US:
            rows += _speed_row(name, value, reference)
        else:
            rows.append(Row(name, value, unit="us"))
    return Table(title, rows)


def native_layer() -> Table:
    """What the FMUs' native layer (for hosts without Python) costs a Python host."""
    title = "Native layer in a Python host (with / without, same run)"
    if native_limitation():
        return Table(title, [Row("native layer", None, note=native_limitation())])
    ratios = layer_overhead(ensure_fmus(None))
    return Table(title, [Row(name, value, 1.05, unit="x") for name, value in ratios.items()])


BENCH_CONTACTS = 4


def bridge_contacts() -> Table:
    """What contact points that carry no load cost the bridge: ``Bridge_K4.fmu`` with
    one contact loaded over ``Bridge.fmu``, the two alternated in this run."""
    title = "Bridge with K contact points (alternated, median of 5 rounds)"
    fmu_dir = ensure_fmus(None, contacts=BENCH_CONTACTS)
    ratio = contacts_overhead(fmu_dir, BENCH_CONTACTS, repeats=5)
    figure = f"bridge doStep, K = {BENCH_CONTACTS} with one contact loaded, over K = 1"
    return Table(title, [Row(figure, ratio, 1.3, unit="x",
                             note="setReal + doStep + getReal of contact[1] and the sensor")])



def continuous_bridge() -> Table:
    """The continuous deck (MODEL.md section 13): a Bridge step with 5 modes from the FE
    analysis or a modes file over one with the exact sines, alternated in this run; the
    eigen-analysis of the three-span deck at initialization."""
    title = "Continuous bridge, 20 30 20 m, 5 modes (alternated, median of 5 rounds)"
    ratios = continuous_step_ratios(ensure_fmus(None), repeats=5)
    return Table(title, [
        Row("bridge doStep, FE modes over exact sines", ratios["fe"], 1.3, unit="x"),
        Row("bridge doStep, modes file over exact sines", ratios["file"], 1.3, unit="x"),
        Row("eigen-analysis at initialization", eigen_analysis_seconds(), 0.5, unit="s",
            note="Hermite elements, mesh halved to 1e-6 in frequency"),
    ])


COSIM_REPEATS = 3
BENCH_ACCELERATIONS = ("none", "aitken", "iqn-ils")


def _cosim_table(title: str, scenario: Scenario) -> Table:
    """Monolithic, explicit and implicit wall times of one scenario, measured in one run.

    Repeats are interleaved (every method once, then again) so that a change in
    the machine's load hits all methods alike; the ratios use medians.
    """
    fmu_dir = ensure_fmus(None)
    road = road_for_scenario(scenario)
    variants = {
        "monolithic": replace(scenario.coupling, method="monolithic"),
        "explicit": replace(scenario.coupling, method="explicit"),
    }
    for acc in BENCH_ACCELERATIONS:
        variants[f"implicit {acc}"] = replace(
            scenario.coupling, method="implicit", acceleration=acc
        )
    times: dict[str, list[float]] = {name: [] for name in variants}
    iterations: dict[str, float] = {}
    for _ in range(COSIM_REPEATS):
        for name, coupling in variants.items():
            s = replace(scenario, coupling=coupling)
            if name == "monolithic":
                res = solve_monolithic(s, road)
            else:
                res = solve_cosim(s, road, fmu_dir=fmu_dir)
            times[name].append(res.wall_time_s)
            iterations[name] = res.coupling.get("iterations_mean") or 1.0
    med = {name: statistics.median(t) for name, t in times.items()}
    steps = scenario.n_steps
    mono = med["monolithic"]
    rows = [Row("monolithic wall time", mono, note=f"{1e6 * mono / steps:.0f} us/step")]
    rows.append(
        Row(
            "explicit wall time",
            med["explicit"],
            note=f"{1e6 * med['explicit'] / steps:.0f} us/step",
        )
    )
    for acc in BENCH_ACCELERATIONS:
        name = f"implicit {acc}"
        rows.append(
            Row(f"{name} wall time", med[name], note=f"{1e6 * med[name] / steps:.0f} us/step")
        )
    rows.append(Row("explicit / monolithic", med["explicit"] / mono, 1.5, unit="x"))
    rows.append(Row("implicit iqn-ils / monolithic", med["implicit iqn-ils"] / mono, 2.5, unit="x"))
    for acc in BENCH_ACCELERATIONS:
        target = 3.0 if acc == "iqn-ils" else None
        rows.append(
            Row(f"iterations per step, {acc}", iterations[f"implicit {acc}"], target, unit="it")
        )
    return Table(title, rows)


def cosim_pt1() -> Table:
    """The paper's PT1: RNMST 250 springs, dt 1 ms, 5 s simulated."""
    return _cosim_table("Co-simulation, PT1 (class A, 5 m/s, 5 s)", pt1_scenario("implicit"))


def cosim_pt2() -> Table:
    """The paper's PT2: filtered noise, class A, 20 m/s (the 1.25 s crossing)."""
    s = pt1_scenario("implicit")
    s = replace(
        s, vehicle=replace(s.vehicle, speed=20.0), road=replace(s.road, type="filtered_noise")
    )
    return _cosim_table("Co-simulation, PT2 (class A, 20 m/s, 1.25 s)", s)


TRAFFIC_VEHICLES = 4
TRAFFIC_HEADWAY = 6.0  # m between contact centres: a platoon, all on the span by 3.6 s
TRAFFIC_REPEATS = 2


def traffic_pt1() -> Table:
    """Four RNMST-250 vehicles on PT1 (a platoon at 6 m headway) against one, implicit
    co-simulation over the same 5 s, alternated in this run (MODEL.md section 12)."""
    title = (f"Traffic, PT1: {TRAFFIC_VEHICLES} RNMST-250 vehicles at {TRAFFIC_HEADWAY:g} m "
             "headway over one, implicit, 5 s")
    one = pt1_scenario("implicit")
    four = validate(replace(one, simulation=replace(one.simulation, stop_time=one.stop_time),
                            vehicles=tuple(
                                VehicleSpec(replace(one.vehicle, x_start=-TRAFFIC_HEADWAY * j),
                                            one.tire) for j in range(TRAFFIC_VEHICLES))))
    fmu_dir = ensure_fmus(None, contacts=TRAFFIC_VEHICLES)
    ensure_fmus(fmu_dir)
    times: dict[str, list[float]] = {"one": [], "four": []}
    iterations: dict[str, float] = {}
    for _ in range(TRAFFIC_REPEATS):
        for name, s in (("one", one), ("four", four)):
            res = solve_cosim(s, None if name == "four" else road_for_scenario(s),
                              fmu_dir=fmu_dir)
            times[name].append(res.wall_time_s)
            iterations[name] = res.coupling["iterations_mean"]
    med = {name: statistics.median(t) for name, t in times.items()}
    return Table(title, [
        Row("one vehicle, wall time", med["one"]),
        Row(f"{TRAFFIC_VEHICLES} vehicles, wall time", med["four"]),
        Row(f"{TRAFFIC_VEHICLES} vehicles / one, wall time", med["four"] / med["one"], 3.5,
            unit="x"),
        Row(f"{TRAFFIC_VEHICLES} vehicles / one, iterations per step",
            iterations["four"] / iterations["one"], 1.2, unit="x",
            note=f"{iterations['four']:.3f} / {iterations['one']:.3f}"),
    ])


HALF_CAR_REPEATS = 2


def half_car_pt1() -> Table:
    """A half car on PT1 (RNMST 250 springs per axle) against the quarter car, implicit
    co-simulation over the same 5 s, alternated in this run (MODEL.md section 14)."""
    title = "Half car, PT1: RNMST 250 per axle over the quarter car, implicit, 5 s"
    one = pt1_scenario("implicit")
    half = validate(replace(one, simulation=replace(one.simulation, stop_time=one.stop_time),
                            vehicles=(VehicleSpec(one.vehicle, one.tire,
                                                  half_car=HalfCarConfig()),)))
    fmu_dir = ensure_fmus(None, contacts=2)
    times: dict[str, list[float]] = {"quarter": [], "half": []}
    iterations: dict[str, float] = {}
    for _ in range(HALF_CAR_REPEATS):
        for name, s in (("quarter", one), ("half", half)):
            res = solve_cosim(s, road_for_scenario(s) if name == "quarter" else None,
                              fmu_dir=fmu_dir)
            times[name].append(res.wall_time_s)
            iterations[name] = res.coupling["iterations_mean"]
    med = {name: statistics.median(t) for name, t in times.items()}
    return Table(title, [
        Row("quarter car, wall time", med["quarter"]),
        Row("half car, wall time", med["half"]),
        Row("half car / quarter car, wall time", med["half"] / med["quarter"], 2.2, unit="x",
            note=f"iterations {iterations['half']:.3f} / {iterations['quarter']:.3f}"),
    ])


SECTIONS: list[Callable[[], Table]] = [
    road_generation,
    step_costs,
    monolithic_pt1,
    fmu_steps,
    native_layer,
    bridge_contacts,
    continuous_bridge,
    cosim_pt1,
    cosim_pt2,
    traffic_pt1,
    half_car_pt1,
]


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
