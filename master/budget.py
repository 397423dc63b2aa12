"""The size of a run, checked before it starts: steps, road samples, springs and
modes, an estimate of the memory they need and of the time the run will take.

A run whose memory cannot be met is refused with one line naming the key that
makes it so and the estimate (:func:`check`), instead of a MemoryError after
minutes of work; a long run says how long before it starts (the CLI prints
:attr:`Budget.seconds`). The estimates are coarse on purpose: an order of
magnitude is what decides whether a run can be had at all.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass

from cbv_cosim.errors import InputError
from cbv_cosim.scenario import Scenario

# Bytes per unit of each size, from what the solvers and the writer hold at once:
# a row of the result table (the table and its columns; the CSV is written in chunks),
# a road sample or harmonic (generation works on complex FFT buffers), a spring
# (the contact model's per-spring arrays), a mode squared (modal matrices, the
# monolithic Jacobian) and, for the monolithic solver, a recorded spring force.
ROW_BYTES = 400
ROAD_SAMPLE_BYTES = 100
HARMONIC_BYTES = 100
SPRING_BYTES = 400
MODE2_BYTES = 80
ROAD_MARGIN = 2.0  # m of road beyond the vehicle's path
# Seconds per step, coarse: a base cost and a cost per spring, times the coupling
# iterations of an implicit step (measured: PT1 monolithic about 200-500 us per
# step, implicit co-simulation 400-1300 us, depending on the machine).
STEP_BASE_S = 100e-6
STEP_PER_SPRING_S = 1.5e-6
IMPLICIT_FACTOR = 3.5
LONG_RUN_S = 60.0  # the CLI announces a run estimated to take longer


@dataclass(frozen=True)
class Budget:
    steps: int
    road_samples: int
    springs: int
    modes: int
    memory_bytes: float
    seconds: float
    largest: tuple[str, float]  # the key whose size costs most memory, and that cost

    def describe(self) -> str:
        return (f"{self.steps} steps, {self.road_samples} road samples, {self.springs} "
                f"springs, {self.modes} modes")


def _gib(n_bytes: float) -> str:
    return f"{n_bytes / 2**30:.3g} GiB"


def available_memory() -> float:
    """Bytes the machine can give now (MemAvailable on Linux, else all memory)."""
    try:
        with open("/proc/meminfo", encoding="ascii") as fh:
            for line in fh:
                if line.startswith("MemAvailable:"):
                    return float(line.split()[1]) * 1024
    except OSError:
        pass
    try:
        return float(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):
        return math.inf


def estimate(s: Scenario) -> Budget:
    """The sizes and the estimated memory and time of a run of ``s``: every vehicle's
    tires and columns, and each lane's road over its vehicles' paths."""
    steps = s.n_steps
    fleet = s.fleet
    contacts = s.contact_points
    lanes: dict = {}
    for spec in fleet:
        reach = abs(spec.vehicle.speed * s.stop_time) + spec.wheelbase + max(
            t.footprint_length for t in spec.tires)
        road = s.road_of(spec)
        lanes[road] = max(lanes.get(road, 0.0), reach + 2 * ROAD_MARGIN)
    samples = sum(0 if road.type in ("flat", "file") else math.ceil(path / road.dx)
                  for road, path in lanes.items())
    harmonics = sum(road.n_harmonics or math.ceil(s.bridge.length / (2 * road.dx))
                    for road in lanes if road.type == "iso8608")
    springs = sum(1 if t.model == "NSST" else t.n_springs for spec in fleet for t in spec.tires)
    modes = s.bridge.modes
    path = max(lanes.values())
    # A long road comes from a long run, a dense one from a small road.dx.
    road_key = ("simulation.stop_time" if s.simulation.stop_time is not None
                and path > 100 * s.bridge.length else "road.dx")
    # The monolithic system's matrices (A, the Jacobian and its LU) over every DOF.
    unknowns = sum(4 if spec.half_car is not None else 2 for spec in fleet) + modes
    costs = {
        "simulation.dt": (steps + 1) * ROW_BYTES * contacts,
        road_key: samples * ROAD_SAMPLE_BYTES,
        "road.n_harmonics": harmonics * HARMONIC_BYTES,
        "tire.n_springs": springs * SPRING_BYTES
        + ((steps + 1) * springs * 8 if s.coupling.method == "monolithic" else 0),
        "bridge.modes": float(modes) ** 2 * MODE2_BYTES,
        "vehicles": 4.0 * unknowns**2 * 8,
    }
    if s.simulation.dt >= 1e-4:  # many steps from a long run rather than a small step
        costs["simulation.stop_time"] = costs.get("simulation.stop_time", 0.0) + costs.pop(
            "simulation.dt")
    largest = max(costs.items(), key=lambda kv: kv[1])
    per_step = STEP_BASE_S * contacts + STEP_PER_SPRING_S * springs
    if s.coupling.method == "implicit":
        per_step *= IMPLICIT_FACTOR
    return Budget(steps, samples, springs, modes, float(sum(costs.values())), steps * per_step,
                  largest)


MAX_FMU_CONTACTS = 256  # co-simulation: a Bridge FMU with as many contact points


def check(s: Scenario, available: float | None = None) -> Budget:
    """The run's budget, or an :class:`InputError` naming the key whose size cannot be
    met in the machine's memory (nothing has run)."""
    if s.coupling.method != "monolithic" and s.contact_points > MAX_FMU_CONTACTS:
        raise InputError(
            f"vehicles: {len(s.fleet)} vehicles put {s.contact_points} contact points on the "
            f"bridge; a co-simulation builds a Bridge FMU with as many and runs an FMU "
            f"instance per vehicle, at most {MAX_FMU_CONTACTS} contact points: set "
            'coupling.method = "monolithic" or run fewer vehicles', "vehicles")
    budget = estimate(s)
    memory = available_memory() if available is None else available
    if budget.memory_bytes > memory:
        key, cost = budget.largest
        share = "" if cost > 0.9 * budget.memory_bytes else f" ({_gib(cost)} of it for this)"
        raise InputError(
            f"{key} = {_value(s, key)}: the run needs an estimated {_gib(budget.memory_bytes)} "
            f"of memory{share}, more than the {_gib(memory)} available ({budget.describe()})",
            key)
    return budget


def _value(s: Scenario, key: str) -> str:
    if key == "vehicles":
        return f"{len(s.fleet)} vehicles"
    section, name = key.split(".")
    value = getattr(getattr(s, section), name)
    return repr(value) if value is not None else "its default"


def duration_text(seconds: float) -> str:
    """A duration as a person reads it: 40 s, 12 min, 2.3 h, 3.1 days."""
    if seconds < 120:
        return f"{seconds:.0f} s"
    if seconds < 7200:
        return f"{seconds / 60:.0f} min"
    if seconds < 172800:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


__all__ = ["Budget", "LONG_RUN_S", "MAX_FMU_CONTACTS", "available_memory", "check",
           "duration_text", "estimate"]
