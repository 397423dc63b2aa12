"""cbv_cosim: co-simulation of a vehicle crossing a bridge (MODEL.md).

The front door is :func:`run`; the rest of the package is imported on first use
so that ``import cbv_cosim`` stays light (no numpy, matplotlib or fmpy).
"""

from __future__ import annotations

from importlib import import_module
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# Public name -> module that defines it.
_EXPORTS = {
    "run": "api",
    "save": "api",
    "load_scenario": "scenario",
    "scenario_from_dict": "scenario",
    "scenario_to_dict": "scenario",
    "Scenario": "scenario",
    "ScenarioError": "scenario",
    "Results": "results.data",
}

__all__ = [
    "Results", "Scenario", "ScenarioError", "load_scenario", "run", "save",
    "scenario_from_dict", "scenario_to_dict",
]

if TYPE_CHECKING:  # pragma: no cover
    from cbv_cosim.api import run, save
    from cbv_cosim.results import Results
    from cbv_cosim.scenario import (
        Scenario,
        ScenarioError,
        load_scenario,
        scenario_from_dict,
        scenario_to_dict,
    )


def __getattr__(name: str) -> Any:
    if name not in _EXPORTS:
        raise AttributeError(f"module 'cbv_cosim' has no attribute {name!r}")
    value = getattr(import_module(f".{_EXPORTS[name]}", __name__), name)
    globals()[name] = value  # later look-ups skip this function
    return value


def __dir__() -> list[str]:
    return sorted([*globals(), *_EXPORTS])
