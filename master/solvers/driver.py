"""One fixed-step driver for both solvers, in the shape of ``scipy.integrate``'s
``OdeSolver``: a :class:`Stepper` knows how to start and advance its system by
one step; :func:`integrate` owns the loop and everything around it (recording,
progress, timing, statistics and the :class:`~cbv_cosim.results.Results`).
"""

from __future__ import annotations

import time
from collections.abc import Callable
from typing import Any

import numpy as np

from cbv_cosim.errors import Interrupted
from cbv_cosim.interrupts import deferred_signals
from cbv_cosim.results import Results
from cbv_cosim.scenario import Scenario

Progress = Callable[[int, dict], None]
PROGRESS_EVERY = 50  # steps between progress reports


class Stepper:
    """A solver's system advanced step by step: the contract of :func:`integrate`.

    - ``columns``: the result columns :meth:`record` fills, in order (``"t"`` first).
    - ``iterations``: the name of the per-step iteration count in progress reports.
    - :meth:`initialize` sets the state at ``t = 0``; then :meth:`record` is called
      for time point 0.
    - :meth:`step` advances from ``t_n = n dt`` to ``t_{n+1}`` and returns the number
      of iterations it took; then :meth:`record` is called for time point ``n + 1``.
      A step that fails raises a run error naming the time
      (:class:`~cbv_cosim.errors.RunError` or the physics'
      :class:`~cbv_cosim.common.errors.ConvergenceError`).
    - :meth:`statistics` gives the solver's figures for ``Results.coupling`` from the
      iteration counts of every step; :meth:`extras` further ``Results`` fields.
    """

    columns: tuple[str, ...] = ("t",)
    iterations: str = "iterations"

    def initialize(self) -> None:
        raise NotImplementedError

    def step(self, n: int) -> int:
        raise NotImplementedError

    def record(self, n: int, row: np.ndarray) -> None:
        raise NotImplementedError

    def statistics(self, iterations: np.ndarray) -> dict[str, Any]:
        return iteration_figures(iterations)

    def extras(self) -> dict[str, Any]:
        return {}


def iteration_figures(iterations: np.ndarray) -> dict[str, Any]:
    """Mean and largest iterations per step (0 for a run of no steps)."""
    return {
        "iterations_mean": float(iterations.mean()) if iterations.size else 0.0,
        "iterations_max": int(iterations.max()) if iterations.size else 0,
    }


def integrate(stepper: Stepper, scenario: Scenario, progress: Progress | None = None) -> Results:
    """Run ``stepper`` over the scenario's ``n_steps`` steps of ``dt`` and return the
    results: one row per time point, wall time of initialization and stepping.

    SIGINT and SIGTERM are taken between steps (:func:`deferred_signals`): the step
    under way finishes, then :class:`~cbv_cosim.errors.Interrupted` is raised with
    the time reached, and the stepper's owner frees its FMUs as on any error."""
    n_steps, dt = scenario.n_steps, scenario.simulation.dt
    table = np.zeros((n_steps + 1, len(stepper.columns)))
    iterations: list[int] = []
    wall0 = time.perf_counter()
    with deferred_signals() as received:
        stepper.initialize()
        stepper.record(0, table[0])
        for n in range(n_steps):
            if received:
                raise Interrupted(n * dt)
            k = stepper.step(n)
            iterations.append(k)
            stepper.record(n + 1, table[n + 1])
            if progress is not None and (n + 1) % PROGRESS_EVERY == 0:
                progress(PROGRESS_EVERY, {stepper.iterations: k})
        if received:
            raise Interrupted(n_steps * dt)
    if progress is not None and n_steps % PROGRESS_EVERY:
        progress(n_steps % PROGRESS_EVERY, {})
    wall = time.perf_counter() - wall0
    return Results(
        scenario=scenario,
        columns={name: table[:, j].copy() for j, name in enumerate(stepper.columns)},
        coupling=stepper.statistics(np.array(iterations, dtype=np.int64)),
        wall_time_s=wall,
        **stepper.extras(),
    )


__all__ = ["PROGRESS_EVERY", "Progress", "Stepper",
           "integrate", "iteration_figures"]
