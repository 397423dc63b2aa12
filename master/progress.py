"""Progress of a run on the terminal: the adapter between a solver's ``progress``
callback and a tqdm bar.

Solvers call ``progress(steps_done_increment, info)``; ``info`` may carry
per-step figures such as ``{"iterations": 4}`` (co-simulation) or
``{"newton": 2}`` (monolithic), shown beside the simulated time. The bar goes to
stderr, only on a terminal, and only once the run has taken a second (tqdm's
``delay``), so short runs and scripts see nothing.
"""

from __future__ import annotations

import os
import shutil
import sys
from typing import IO, Any

from tqdm import tqdm

from cbv_cosim.scenario import Scenario

DEFAULT_WIDTH = 100
# How the figures of ``info`` are labelled on the bar.
LABELS = {"iterations": "iter/step", "newton": "newton/step"}


class ProgressBar:
    """A callable ``progress(n, info)`` over a tqdm bar; use as a context manager."""

    def __init__(self, scenario: Scenario, *, enabled: bool = True, file: IO[str] | None = None):
        self.dt = scenario.simulation.dt
        self.stop_time = scenario.stop_time
        self.steps = 0
        stream = sys.stderr if file is None else file
        # A terminal that reports no width (a fresh pseudo-terminal) would get no bar
        # at all from tqdm: give it a width.
        width = shutil.get_terminal_size((DEFAULT_WIDTH, 24)).columns
        self.bar = tqdm(
            total=scenario.n_steps,
            unit="step",
            file=stream,
            delay=1.0,
            disable=not (enabled and _is_terminal(stream)),
            dynamic_ncols=_has_width(stream),
            ncols=None if _has_width(stream) else width,
            nrows=None if _has_width(stream) else 24,
            leave=False,
        )

    def __call__(self, n: int, info: dict[str, Any] | None = None) -> None:
        self.steps += n
        self.bar.set_postfix_str(self.postfix(info or {}), refresh=False)
        self.bar.update(n)

    def postfix(self, info: dict[str, Any]) -> str:
        parts = [f"t = {self.steps * self.dt:.3f}/{self.stop_time:g} s"]
        for key, value in info.items():
            if isinstance(value, int | float) and not isinstance(value, bool):
                parts.append(f"{LABELS.get(key, key)} {value:g}")
        return ", ".join(parts)

    def close(self) -> None:
        self.bar.close()

    def __enter__(self) -> ProgressBar:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _has_width(stream: IO[str]) -> bool:
    try:
        return os.get_terminal_size(stream.fileno()).columns > 0
    except (AttributeError, ValueError, OSError):
        return False


def _is_terminal(stream: IO[str]) -> bool:
    try:
        return stream.isatty()
    except (AttributeError, ValueError):  # closed or not a file
        return False
