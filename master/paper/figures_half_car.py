"""The figures of the section beyond the paper: the half car's pitch and bounce
acceleration and its axle loads against time, NSST against RNMST, per pavement.
Every function writes one PNG and returns its caption."""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cbv_cosim.paper import figure_style as fs
from cbv_cosim.paper import half_car
from cbv_cosim.paper.data import SCENARIOS
from cbv_cosim.paper.figure_style import COLOURS, WIDTHS
from cbv_cosim.results import Results

RunsByCase = Mapping[tuple[str, str], Results]


def _models(runs: RunsByCase, sc: str) -> dict[str, Results]:
    return {m: runs[(sc, m)] for m in half_car.HALF_CAR_MODELS if (sc, m) in runs}


def _span_marks(ax: Axes, r: Results) -> None:
    """Dotted lines where each axle enters and leaves the span."""
    t = np.asarray(r["t"])
    L = r.scenario.bridge.length
    for axle in half_car.AXLES:
        x = half_car.column(r, f"x{axle}")
        for edge in (0.0, L):
            i = int(np.searchsorted(x, edge))
            if 0 < i < len(t):
                ax.axvline(t[i], color="0.5", linestyle=":", linewidth=0.8)


def _panel(ax: Axes, runs: Mapping[str, Results], column: str, scale: float = 1.0) -> None:
    for model, r in runs.items():
        ax.plot(np.asarray(r["t"]), scale * half_car.column(r, column), color=COLOURS[model],
                linewidth=WIDTHS[model], label=fs.label(model, r))
    _span_marks(ax, next(iter(runs.values())))
    ax.grid(True, alpha=0.3)


def _grid(rows: int) -> tuple[Figure, np.ndarray]:
    height = 3.2 * rows + 1.6
    fig = Figure(figsize=(13, height))
    axes = fig.subplots(rows, 2, squeeze=False, gridspec_kw=dict(
        hspace=0.32, wspace=0.18, top=fs.top(height, 1.35), bottom=0.08, left=0.07,
        right=0.98))
    return fig, axes


def fig_half_car_pitch(runs: RunsByCase, path: Path) -> str:
    """Pitch acceleration (left) and bounce acceleration at the CG (right) per pavement."""
    scenarios = [sc for sc in SCENARIOS if _models(runs, sc)]
    fig, axes = _grid(len(scenarios))
    for row, sc in enumerate(scenarios):
        models = _models(runs, sc)
        _panel(axes[row, 0], models, "theta_acc")
        axes[row, 0].set_ylabel("θ'' (rad/s$^2$)")
        axes[row, 0].set_title(f"{sc}: pitch acceleration", fontsize="medium")
        _panel(axes[row, 1], models, "a_b")
        axes[row, 1].set_ylabel("a_b (m/s$^2$)")
        axes[row, 1].set_title(f"{sc}: bounce acceleration at the centre of gravity",
                               fontsize="medium")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fs.header(fig, "Beyond the paper: half car built from the paper's quarter car, body "
                   "pitch and bounce", handles, labels)
    fs.save(fig, path)
    return ("Beyond the paper: the half car's body pitch acceleration θ'' (front up "
            "positive) and bounce acceleration at its centre of gravity on both pavements, "
            "NSST against RNMST (static start). Dotted lines: an axle enters or leaves "
            "the span.")


def fig_half_car_axles(runs: RunsByCase, path: Path) -> str:
    """Front (left) and rear (right) axle load per pavement, with the static load."""
    scenarios = [sc for sc in SCENARIOS if _models(runs, sc)]
    fig, axes = _grid(len(scenarios))
    for row, sc in enumerate(scenarios):
        models = _models(runs, sc)
        loads = half_car.axle_loads(next(iter(models.values())).scenario)
        for col, (axle, name) in enumerate(zip(half_car.AXLES, ("front", "rear"), strict=True)):
            ax = axes[row, col]
            _panel(ax, models, f"Fz{axle}", 1e-3)
            ax.axhline(1e-3 * loads[col], color="k", linestyle="--", linewidth=0.8,
                       label="static axle load")
            ax.set_ylabel(f"Fz{axle} (kN)")
            ax.set_title(f"{sc}: {name} axle load", fontsize="medium")
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fs.header(fig, "Beyond the paper: half car axle loads (total vertical tire force per "
                   "axle)", handles, labels)
    fs.save(fig, path)
    return ("Beyond the paper: the half car's front and rear axle loads (total vertical "
            "tire force) on both pavements, NSST against RNMST, with the static axle load "
            "(dashed). Dotted lines: an axle enters or leaves the span.")
