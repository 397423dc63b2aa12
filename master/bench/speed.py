"""The step costs the speed targets are set on (``cbv bench``, "Step costs"): the
monolithic solver on PT1 and on the smooth-road NSST comparison case, the implicit
co-simulation of PT1 and its iterations, one IQN-ILS update, each in microseconds.

The targets were set as fractions of the figures measured before the work on speed,
on a machine about three times faster than some this runs on. So beside each
absolute figure the bench gives its ratio to that earlier figure, corrected for the
machine: both are divided by the time of one fixed reference workload (small numpy
operations and float arithmetic, the mix these steps are made of) measured in the
same run as the figure. The earlier figures and their reference time were measured
together, on a quiet machine (:data:`BEFORE`).
"""

from __future__ import annotations

import statistics
import time
from dataclasses import replace

import numpy as np

from cbv_cosim.roughness import road_for_scenario
from cbv_cosim.scenario import Scenario
from cbv_cosim.solvers.cosim.accelerations import IQNILS
from cbv_cosim.solvers.monolithic import solve_monolithic

# Before the work on speed: the same measurements on the code of that time (commit
# 8e5eb6d), in microseconds, the mean of two runs on a quiet machine, each with the
# reference workload timed between its figures.
BEFORE = {
    "reference": 10.48,
    "monolithic PT1": 562.1,
    "monolithic NSST smooth": 378.7,
    "implicit PT1": 1289.1,
    "IQN-ILS update": 46.7,
    "vehicle RNMST 250 springs": 178.3,
    "bridge 5 modes": 104.2,
}
# The targets: at most this fraction of the earlier figure (the absolute
# targets over the figures it measured them against), and the absolute targets.
TARGET_RATIOS = {
    "monolithic PT1": 70 / 190,
    "monolithic NSST smooth": 45 / 115,
    "implicit PT1": 220 / 400,
    "IQN-ILS update": 6 / 19,
    "vehicle RNMST 250 springs": 35 / 52,
    "bridge 5 modes": 13 / 25,
}
TARGETS_US = {"monolithic PT1": 70.0, "monolithic NSST smooth": 45.0, "implicit PT1": 220.0,
              "IQN-ILS update": 6.0, "vehicle RNMST 250 springs": 35.0, "bridge 5 modes": 13.0}
ITERATIONS_BEFORE = 3.2064  # PT1, implicit Gauss-Seidel with IQN-ILS


def reference_us(repeats: int = 5) -> float:
    """Microseconds of the reference workload: a fixed mix of operations on small
    arrays (7, 5 and 250 elements), tiny products and float arithmetic."""
    rng = np.random.default_rng(0)
    u, A = rng.standard_normal(7), rng.standard_normal((7, 7))
    B, q = rng.standard_normal((3, 5)), rng.standard_normal(5)
    xi, out = rng.standard_normal(250), np.empty(250)
    rounds = 2000
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        for k in range(rounds):
            v = A.dot(u) - u
            w, s, c = B.dot(q).tolist()
            np.multiply(xi, w, out=out)
            out += s
            pushing = out > c
            x = float(v[1]) * 1.5 + k * 1e-3
            out[0] = x + float(np.count_nonzero(pushing))
        times.append((time.perf_counter() - start) / rounds * 1e6)
    return statistics.median(times)


def nsst_smooth() -> Scenario:
    """The comparison case: the paper's quarter car on NSST, 25 m at 5 m/s, 5 modes, a
    smooth road."""
    s = Scenario()
    return replace(s, tire=replace(s.tire, model="NSST"), road=replace(s.road, type="flat"))


def monolithic_us(scenario: Scenario, repeats: int = 3) -> float:
    """Microseconds per step of the monolithic solver (the fastest of ``repeats`` runs)."""
    road = road_for_scenario(scenario) if scenario.road.type != "flat" else None
    return min(1e6 * solve_monolithic(scenario, road).wall_time_s / scenario.n_steps
               for _ in range(repeats))


def iqn_update_us(steps: int = 3000, seed: int = 0) -> float:
    """Microseconds per ``IQNILS.next_iterate`` on PT1's coupling data: four components
    of which two iterate (the contact's position and speed do not), three updates a
    step against a slowly changing affine map, columns reused as in a run."""
    rng = np.random.default_rng(seed)
    n = 4
    scale = np.array([25.0, 5.0, 6e5, 2e3])
    gain = np.zeros((n, n))
    gain[2:, 2:] = np.array([[-0.6, 0.1], [0.05, -0.3]])
    accel = IQNILS()
    x = scale * 0.5
    total, calls = 0.0, 0
    clock = time.perf_counter
    for step in range(steps):
        drift = scale * (0.5 + 0.1 * np.sin(1e-2 * step) + 1e-3 * rng.standard_normal(n))
        drift[:2] = scale[:2] * (step, 1.0)
        accel.start_step()
        for _ in range(3):
            x_tilde = drift + gain.dot(x - drift)
            start = clock()
            x = accel.next_iterate(x, x_tilde, scale)
            total += clock() - start
            calls += 1
        accel.end_step()
    return 1e6 * total / calls


__all__ = ["BEFORE", "ITERATIONS_BEFORE", "TARGETS_US", "TARGET_RATIOS", "iqn_update_us",
           "monolithic_us", "nsst_smooth", "reference_us"]
