"""The figures of one run, as PNG files an engineer reads without the data.

Rendered with matplotlib's Agg canvas through ``matplotlib.figure.Figure``, not
pyplot: no global state, no GUI backend, safe in worker processes and tests.
Displacements are in mm, forces in kN; the time axis also shows the contact
position, and the interval the vehicle is on the bridge is marked. A run with
several vehicles (MODEL.md section 12) has its own set, :data:`TRAFFIC_PLOT_FILES`:
each figure starts with a panel of the intervals each vehicle is on the span.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import signal

from cbv_cosim.results.data import Results, vehicle_column
from cbv_cosim.roughness import ISO_CLASSES, target_psd
from cbv_cosim.scenario import RoadConfig

PLOT_FILES = ("response_vehicle.png", "response_bridge.png", "contact.png", "road.png")
# With several vehicles: the bridge with its quasi-static reference, every vehicle's
# contact force, a row per vehicle, and vehicle 1's road.
TRAFFIC_PLOT_FILES = ("response_bridge.png", "contact_forces.png", "vehicles.png", "road.png")
ALL_PLOT_FILES = tuple(dict.fromkeys((*PLOT_FILES, *TRAFFIC_PLOT_FILES)))
DPI = 100
SEPARATION_COLOUR = "tab:red"


# Fixed margins rather than constrained layout: the layout solver would double the
# drawing time of a figure (each plot stays well under half a second this way).
MARGINS = dict(left=0.09, right=0.91, bottom=0.07, top=0.88, hspace=0.12, wspace=0.22)


def _time_axes(fig: Figure, rows: int, cols: int) -> np.ndarray:
    axes = fig.subplots(rows, cols, sharex=True, squeeze=False, gridspec_kw=MARGINS)
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    return axes


def _mark_span(results: Results, axes: np.ndarray) -> None:
    """Dotted lines where the contact centre enters and leaves the bridge; the contact
    position on a top axis, so a peak can be placed on the span."""
    s = results.scenario
    vehicle = s.fleet[0].vehicle
    x0, v, L = vehicle.x_start, vehicle.velocity, s.bridge.length
    t_end = s.stop_time
    for t_mark in ((0.0 - x0) / v, (L - x0) / v):
        if 0.0 < t_mark < t_end:
            for ax in axes.flat:
                ax.axvline(t_mark, color="0.4", linestyle=":", linewidth=1.0)
    for ax in axes[0]:
        top = ax.secondary_xaxis("top", functions=(lambda t: x0 + v * t, lambda x: (x - x0) / v))
        top.set_xlabel("contact position x (m)")


def _separation(results: Results) -> np.ndarray:
    return np.asarray(results["n_active"]) <= 0


def _shade_separation(ax: Axes, t: np.ndarray, sep: np.ndarray, label: bool = False) -> None:
    if sep.any():
        ax.fill_between(
            t, 0, 1, where=sep, transform=ax.get_xaxis_transform(), color=SEPARATION_COLOUR,
            alpha=0.15, linewidth=0, label="separation (no spring in contact)" if label else None,
        )


def plot_vehicle(results: Results, path: Path) -> None:
    """Sprung mass and wheel: displacement, velocity, acceleration (3 x 2)."""
    t = results["t"]
    fig = Figure(figsize=(11, 8))
    axes = _time_axes(fig, 3, 2)
    rows = (("u", 1e3, "displacement (mm)"), ("v", 1.0, "velocity (m/s)"),
            ("a", 1.0, "acceleration (m/s$^2$)"))
    for col, (suffix, title) in enumerate((("v", "sprung mass"), ("t", "wheel (unsprung mass)"))):
        axes[0, col].set_title(title)
        for row, (quantity, scale, label) in enumerate(rows):
            name = f"{quantity}_{suffix}"
            axes[row, col].plot(t, scale * results[name], linewidth=0.8, color=f"C{col}")
            axes[row, col].set_ylabel(f"{name}: {label}")
    sep = _separation(results)
    for ax in axes[:, 1]:
        _shade_separation(ax, t, sep)
    _mark_span(results, axes)
    fig.suptitle(f"Vehicle response: {_describe(results)}")
    fig.savefig(path, dpi=DPI)


def plot_bridge(results: Results, path: Path) -> None:
    """Deflection, velocity and acceleration at the bridge sensor, with the static
    midspan deflection for reading the DAF off the plot."""
    s = results.scenario
    t = results["t"]
    fig = Figure(figsize=(10, 7.5))
    axes = _time_axes(fig, 3, 1)
    w, v, a = (ax for ax in axes[:, 0])
    w.plot(t, 1e3 * results["w_mid"], linewidth=0.8, color="C2")
    if np.isclose(s.bridge.sensor, 0.5 * s.bridge.length):
        w.axhline(-1e3 * results.static_midspan_deflection, color="k", linestyle="--",
                  linewidth=0.8, label="static midspan deflection (m_v+m_t) g L$^3$/48EI")
        w.legend(loc="lower right", fontsize="small")
    w.set_ylabel("w: deflection (mm)")
    v.plot(t, 1e3 * results["v_mid"], linewidth=0.8, color="C2")
    v.set_ylabel("velocity (mm/s)")
    a.plot(t, results["a_mid"], linewidth=0.8, color="C2")
    a.set_ylabel("acceleration (m/s$^2$)")
    _mark_span(results, axes)
    where = f"Bridge at x = {s.bridge.sensor:g} m (DAF {results.daf:.3f})"
    fig.suptitle(f"{where}: {_describe(results)}")
    fig.savefig(path, dpi=DPI)


def plot_contact(results: Results, path: Path) -> None:
    """Contact force, springs in contact and contact stiffness, horizontal force and
    moment; separation shaded in every panel."""
    s = results.scenario
    vehicle = s.fleet[0].vehicle
    t = results["t"]
    sep = _separation(results)
    fig = Figure(figsize=(10, 9))
    axes = _time_axes(fig, 4, 1)
    fz, count, stiff, side = (ax for ax in axes[:, 0])

    fz.plot(t, 1e-3 * results["Fz"], linewidth=0.8, label="Fz, total on the wheel")
    if "Fz_bridge" in results.columns:
        fz.plot(t, 1e-3 * results["Fz_bridge"], linewidth=0.8, linestyle="--",
                label="Fz on the bridge (springs on the span)")
    weight = (vehicle.m_v + vehicle.m_t) * vehicle.g
    fz.axhline(1e-3 * weight, color="k", linestyle=":", linewidth=0.8,
               label="static load (m_v+m_t) g")
    fz.set_ylabel("Fz: vertical force (kN)")
    _shade_separation(fz, t, sep, label=True)
    fz.legend(loc="lower right", fontsize="small")

    count.step(t, results["n_active"], where="post", linewidth=0.8, color="C4")
    count.set_ylabel("n_active: springs\nin contact")
    count.set_ylim(bottom=0)
    stiff.plot(t, 1e-6 * results["contact_stiffness"], linewidth=0.8, color="C5")
    stiff.set_ylabel("contact stiffness\n-dFz/du_t (MN/m)")
    stiff.set_ylim(bottom=0)
    for ax in (count, stiff):
        _shade_separation(ax, t, sep)

    side.plot(t, 1e-3 * results["Fx"], linewidth=0.8, color="C1")
    side.set_ylabel("Fx: horizontal force (kN)", color="C1")
    moment = side.twinx()
    moment.plot(t, 1e-3 * results["My"], linewidth=0.8, color="C3")
    moment.set_ylabel("My: moment on the bridge (kN m)", color="C3")
    _shade_separation(side, t, sep)

    _mark_span(results, axes)
    fig.suptitle(f"Tire contact: {_describe(results)}")
    fig.savefig(path, dpi=DPI)


def road_psd(x: np.ndarray, z: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One-sided Welch PSD of a profile: ``n`` in cycle/m, ``G(n)`` in m^3 (m^2 per cycle/m).

    The sampling rate is samples per metre, so scipy's density comes out per
    cycle/m directly. A non-uniform profile (a measured file) is resampled first.
    """
    dx = float(np.median(np.diff(x)))
    if not np.allclose(np.diff(x), dx, rtol=1e-6):
        grid = np.arange(x[0], x[-1], dx)
        z = np.interp(grid, x, z)
    # Four segments with 50 % overlap (7 averages): low enough in n to show the
    # slope near n0 = 0.1 cycle/m, smooth enough to read against the target.
    nperseg = max(16, z.size // 4)
    n, G = signal.welch(z, fs=1.0 / dx, nperseg=min(nperseg, z.size), detrend="constant")
    return n[1:], G[1:]


def _lane_road(results: Results) -> RoadConfig:
    """The road of vehicle 1's lane: the road of :meth:`Results.road_profile`."""
    return results.scenario.road_of(results.scenario.fleet[0])


def _target(results: Results, n: np.ndarray) -> tuple[np.ndarray, str] | None:
    road = _lane_road(results)
    if road.type not in ("iso8608", "filtered_noise"):
        return None
    G0 = ISO_CLASSES[road.road_class]
    target = target_psd(road.type, G0, n, road.n_c, n_min=road.n_min, n_max=road.n_max)
    label = f"target, class {road.road_class}: G(n0) = {G0 * 1e6:g}e-6 m$^3$"
    if road.type == "filtered_noise":
        label += f", n_c = {road.n_c:g} cycle/m"
    return target, label


def plot_road(results: Results, path: Path) -> None:
    """The profile used (bridge span shaded) and its PSD against the target (log-log)."""
    s = results.scenario
    road = _lane_road(results)
    x, z = results.road_profile()
    fig = Figure(figsize=(10, 7.5))
    profile, spectrum = fig.subplots(2, 1, gridspec_kw={**MARGINS, "top": 0.95, "hspace": 0.3})
    profile.plot(x, 1e3 * z, linewidth=0.6, color="0.2")
    profile.axvspan(0.0, s.bridge.length, color="C0", alpha=0.08, label="bridge span")
    profile.set_xlabel("x (m)")
    profile.set_ylabel("road height r (mm)")
    lane = "" if results.n_vehicles == 1 else " of v1's lane"
    profile.set_title(f"Road profile{lane} ({road.type}), rms {1e3 * np.std(z):.2f} mm")
    profile.legend(loc="upper right", fontsize="small")
    profile.grid(True, alpha=0.3)

    spectrum.set_xlabel("spatial frequency n (cycle/m)")
    spectrum.set_ylabel("PSD G(n) (m$^3$ = m$^2$ per cycle/m)")
    spectrum.grid(True, which="both", alpha=0.3)
    if x.size < 32 or not np.any(z):
        spectrum.text(0.5, 0.5, "flat road: no roughness", ha="center", va="center",
                      transform=spectrum.transAxes)
    else:
        n, G = road_psd(x, z)
        target = _target(results, n)
        if target is not None:
            # Up to twice the generated band: beyond it the estimate is window leakage.
            band = n <= 2.0 * road.n_max if road.type == "iso8608" else n > 0
            n, G, G_target = n[band], G[band], target[0][band]
        keep = G > 0
        spectrum.loglog(n[keep], G[keep], linewidth=0.8, label="profile used (Welch)")
        if target is not None:
            shown = G_target > 0
            spectrum.loglog(n[shown], G_target[shown], "k--", linewidth=1.0, label=target[1])
            spectrum.set_ylim(bottom=1e-3 * G_target[shown].min())
        spectrum.legend(loc="lower left", fontsize="small")
    fig.savefig(path, dpi=DPI)


def _describe(results: Results) -> str:
    s = results.scenario
    vehicle, tire = s.fleet[0].vehicle, s.fleet[0].tire
    springs = "" if tire.model == "NSST" else f" {tire.n_springs} springs"
    road = _road_text(_lane_road(results))
    return f"{tire.model}{springs}, {road}, v = {vehicle.speed:g} m/s, {s.coupling.method}"


def _road_text(road: RoadConfig) -> str:
    return road.type if road.type in ("flat", "file") else f"{road.type} {road.road_class}"


# --- several vehicles (MODEL.md section 12) ---------------------------------------------

ARROWS = {"left-to-right": "\u2192", "right-to-left": "\u2190"}


def vehicle_label(results: Results, j: int) -> str:
    """``v2 (←, 10 m/s, RNMST)``: vehicle ``j`` (from 1), its direction, speed and tire."""
    v, tire = results.scenario.fleet[j - 1].vehicle, results.scenario.fleet[j - 1].tire
    return f"v{j} ({ARROWS[v.direction]}, {v.speed:g} m/s, {tire.model})"


def _colour(j: int, n: int):
    """Vehicle ``j``'s colour, the same in every figure."""
    if n <= 10:
        return f"C{(j - 1) % 10}"
    return matplotlib.colormaps["tab20"]((j - 1) % 20)


def _describe_traffic(results: Results) -> str:
    s = results.scenario
    return (f"{results.n_vehicles} vehicles, {_road_text(_lane_road(results))}, "
            f"{s.coupling.method}")


def _span_panel(results: Results, ax: Axes) -> None:
    """One bar per vehicle over the time its contact centre is on the span (v1 on top)."""
    n = results.n_vehicles
    for j, span in enumerate(results.span_times(), start=1):
        if span is not None:
            ax.broken_barh([(span[0], span[1] - span[0])], (j - 0.35, 0.7),
                           color=_colour(j, n), alpha=0.8)
    ax.set_ylim(n + 0.6, 0.4)
    ax.set_yticks(range(1, n + 1),
                  [f"v{j} {ARROWS[s.vehicle.direction]}"
                   for j, s in enumerate(results.scenario.fleet, start=1)],
                  fontsize="small" if n <= 12 else "x-small")
    ax.set_ylabel("on the span")
    ax.grid(True, axis="x", alpha=0.3)
    ax.set_xlim(0.0, results.scenario.stop_time)


def _traffic_figure(results: Results, rows: int, height: float) -> tuple[Figure, Axes,
                                                                           np.ndarray]:
    """A figure of ``rows`` time panels (``height`` inches together) below a panel of
    the vehicles' intervals on the span, a bar per vehicle."""
    span_height = 0.25 * results.n_vehicles + 0.3
    total = height + span_height
    fig = Figure(figsize=(10, total))
    axes = fig.subplots(rows + 1, 1, sharex=True, squeeze=False, gridspec_kw={
        **MARGINS, "top": 1.0 - 0.8 / total, "bottom": 0.55 / total,
        "height_ratios": [span_height, *([height / rows] * rows)]})
    for ax in axes[1:, 0]:
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel("time t (s)")
    _span_panel(results, axes[0, 0])
    return fig, axes[0, 0], axes[1:, 0]


def _on_span_mask(results: Results) -> np.ndarray:
    """``(vehicles, samples)``: True where the contact centre is on the span."""
    x = results.vehicle_positions()
    return (x >= 0.0) & (x <= results.scenario.bridge.length)


def plot_traffic_bridge(results: Results, path: Path) -> None:
    """Deflection (with the quasi-static reference of the DAF), velocity and acceleration
    at the bridge sensor under several vehicles."""
    s = results.scenario
    t = results["t"]
    fig, _, axes = _traffic_figure(results, 3, 7.5)
    w, v, a = axes
    w.plot(t, 1e3 * results["w_mid"], linewidth=0.8, color="C2", label="w at the sensor")
    w.plot(t, -1e3 * results.quasi_static_deflection(), color="k", linestyle="--",
           linewidth=0.8, label="quasi-static: $-\\sum_j$ W$_j$ G(s, x$_j$(t))")
    w.axhline(-1e3 * results.static_reference, color="k", linestyle=":", linewidth=0.8,
              label="its largest value (the DAF's reference)")
    w.legend(loc="upper center", fontsize="small")
    w.set_ylabel("w: deflection (mm)")
    v.plot(t, 1e3 * results["v_mid"], linewidth=0.8, color="C2")
    v.set_ylabel("velocity (mm/s)")
    a.plot(t, results["a_mid"], linewidth=0.8, color="C2")
    a.set_ylabel("acceleration (m/s$^2$)")
    where = f"Bridge at x = {s.bridge.sensor:g} m (DAF {results.daf:.3f})"
    fig.suptitle(f"{where}: {_describe_traffic(results)}")
    fig.savefig(path, dpi=DPI)


def plot_contact_forces(results: Results, path: Path) -> None:
    """Every vehicle's contact force (faint while off the span), and the total load on
    the bridge against the weights on the span."""
    t = results["t"]
    n = results.n_vehicles
    fig, _, (fz, total) = _traffic_figure(results, 2, 6.5)
    on = _on_span_mask(results)
    weights = []
    for j, prefix in enumerate(results.vehicle_prefixes, start=1):
        v = results.scenario.fleet[j - 1].vehicle
        weights.append((v.m_v + v.m_t) * v.g)
        force = 1e-3 * np.asarray(results.column(prefix, "Fz"))
        colour = _colour(j, n)
        fz.plot(t, force, linewidth=0.6, color=colour, alpha=0.3)
        fz.plot(t, np.where(on[j - 1], force, np.nan), linewidth=0.8, color=colour,
                label=vehicle_label(results, j))
    for k, weight in enumerate(sorted(set(weights))):
        fz.axhline(1e-3 * weight, color="k", linestyle=":", linewidth=0.8,
                   label="static loads (m_v+m_t) g" if k == 0 else None)
    fz.set_ylabel("Fz: vertical force (kN)")
    fz.set_ylim(bottom=min(0.0, fz.get_ylim()[0]))
    fz.legend(loc="lower right", fontsize="small", ncol=1 + (n - 1) // 8)

    if all(vehicle_column(p, "Fz_bridge") in results.columns for p in results.vehicle_prefixes):
        load = sum(np.asarray(results.column(p, "Fz_bridge")) for p in results.vehicle_prefixes)
        total.plot(t, 1e-3 * load, linewidth=0.8, color="C2",
                   label="sum of Fz on the bridge (springs on the span)")
    on_weight = (np.asarray(weights)[:, None] * on).sum(axis=0)
    total.step(t, 1e-3 * on_weight, where="post", color="k", linestyle="--", linewidth=0.8,
               label="weights of the vehicles on the span")
    total.set_ylabel("load on the bridge (kN)")
    total.legend(loc="lower right", fontsize="small")
    fig.suptitle(f"Tire contact: {_describe_traffic(results)}")
    fig.savefig(path, dpi=DPI)


def plot_vehicles(results: Results, path: Path) -> None:
    """A row per vehicle: sprung mass and wheel displacement, its time on the span
    between dotted lines, separation shaded."""
    t = results["t"]
    n = results.n_vehicles
    height = 1.3 + 1.9 * n
    fig = Figure(figsize=(11, height))
    axes = fig.subplots(n, 2, sharex=True, squeeze=False,
                        gridspec_kw={**MARGINS, "top": 1.0 - 0.85 / height,
                                     "bottom": 0.55 / height, "hspace": 0.3})
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    for j, (prefix, span) in enumerate(zip(results.vehicle_prefixes, results.span_times(),
                                           strict=True), start=1):
        row = axes[j - 1]
        colour = _colour(j, n)
        row[0].plot(t, 1e3 * results.column(prefix, "u_v"), linewidth=0.8, color=colour)
        row[1].plot(t, 1e3 * results.column(prefix, "u_t"), linewidth=0.8, color=colour)
        row[0].set_ylabel("u_v: sprung mass (mm)", fontsize="small")
        row[1].set_ylabel("u_t: wheel (mm)", fontsize="small")
        row[0].set_title(vehicle_label(results, j), loc="left", fontsize="medium",
                         color=colour)
        _shade_separation(row[1], t, np.asarray(results.column(prefix, "n_active")) <= 0)
        if span is not None:
            for t_mark in span:
                if 0.0 < t_mark < results.scenario.stop_time:
                    for ax in row:
                        ax.axvline(t_mark, color="0.4", linestyle=":", linewidth=1.0)
    fig.suptitle(f"Vehicle response: {_describe_traffic(results)}")
    fig.savefig(path, dpi=DPI)


PLOTTERS: dict[str, Callable[[Results, Path], None]] = dict(
    zip(PLOT_FILES, (plot_vehicle, plot_bridge, plot_contact, plot_road), strict=True)
)
TRAFFIC_PLOTTERS: dict[str, Callable[[Results, Path], None]] = dict(
    zip(TRAFFIC_PLOT_FILES, (plot_traffic_bridge, plot_contact_forces, plot_vehicles, plot_road),
        strict=True)
)


def plot_files(results: Results) -> tuple[str, ...]:
    """The figures a run writes: :data:`PLOT_FILES` for one vehicle, else
    :data:`TRAFFIC_PLOT_FILES`."""
    return PLOT_FILES if results.n_vehicles == 1 else TRAFFIC_PLOT_FILES


def write_plots(results: Results, out_dir: Path) -> list[Path]:
    """Every figure of :func:`plot_files` into ``out_dir``."""
    plotters = PLOTTERS if results.n_vehicles == 1 else TRAFFIC_PLOTTERS
    paths = []
    for name, plot in plotters.items():
        plot(results, out_dir / name)
        paths.append(out_dir / name)
    return paths
