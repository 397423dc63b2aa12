"""What the paper report's figures share: colours, the header layout, the contact
position axis and the PNG settings.

Rendered with ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, as
``plots.py``). One colour per tire model throughout.
"""

from __future__ import annotations

from pathlib import Path

from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cbv_cosim.paper.data import SCENARIOS
from cbv_cosim.results import Results

DPI = 110
COLOURS = {"NSST": "#d62728", "NMST": "#1f77b4", "RNMST": "#2ca02c"}
WIDTHS = {"NSST": 0.7, "NMST": 0.8, "RNMST": 0.9}


def label(model: str, results: Results) -> str:
    n = results.scenario.tire.n_springs
    return model if model == "NSST" else f"{model} ({n} springs)"


def span_axis(ax: Axes, results: Results) -> None:
    """Contact position on a top axis, and dotted lines where it enters and leaves."""
    s = results.scenario
    x0, v, L = s.vehicle.x_start, s.vehicle.speed, s.bridge.length
    top = ax.secondary_xaxis("top", functions=(lambda t: x0 + v * t, lambda x: (x - x0) / v))
    top.set_xlabel("contact position x (m)", fontsize="small")
    top.tick_params(labelsize="small")
    t_mid = (0.5 * L - x0) / v
    if 0.0 < t_mid < s.stop_time:
        ax.axvline(t_mid, color="0.5", linestyle=":", linewidth=0.8)


def save(fig: Figure, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


HEADER_IN = 1.55  # inches above the axes: title (2 lines), legend row, panel titles


def top(height: float, header: float = HEADER_IN) -> float:
    """Gridspec ``top`` that leaves ``header`` inches for the figure's header."""
    return 1.0 - header / height


def header(fig: Figure, title: str, handles=None, labels=None, ncol: int = 3) -> None:
    """Title centred at the top, the legend in one row under it."""
    height = fig.get_figheight()
    fig.suptitle(title, y=1.0 - 0.08 / height, va="top", fontsize="large")
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=ncol, fontsize="small",
                   bbox_to_anchor=(0.5, 1.0 - 0.62 / height), frameon=False)


def scenario_title(sc: str) -> str:
    return SCENARIOS[sc].title


def column_figure(height: float, hspace: float, header_in: float) -> tuple[Figure, list[Axes]]:
    """A figure 11 in wide with three panels over each other sharing the time axis."""
    fig = Figure(figsize=(11, height))
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw=dict(
        hspace=hspace, top=top(height, header_in), bottom=0.06, left=0.09, right=0.98))
    return fig, list(axes)
