"""The figures of one run, as PNG files an engineer reads without the data.

Rendered with matplotlib's Agg canvas through ``matplotlib.figure.Figure``, not
pyplot: no global state, no GUI backend, safe in worker processes and tests.
Displacements are in mm, forces in kN; the time axis also shows the contact
position, and the interval the vehicle is on the bridge is marked. A run with
several vehicles (MODEL.md section 12) or a half car (section 14) has its own set,
:data:`TRAFFIC_PLOT_FILES` (and :data:`HALF_CAR_PLOT_FILES` with a half car): each
figure starts with a panel of the intervals each vehicle is on the span.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import matplotlib
import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import signal

from cbv_cosim.results.data import ContactPoint, Results, static_axle_loads
from cbv_cosim.roughness import ISO_CLASSES, target_psd
from cbv_cosim.scenario import RoadConfig

PLOT_FILES = ("response_vehicle.png", "response_bridge.png", "contact.png", "road.png")
# With several vehicles: the bridge with its quasi-static reference, every vehicle's
# contact force, a row per vehicle, and vehicle 1's road.
TRAFFIC_PLOT_FILES = ("response_bridge.png", "contact_forces.png", "vehicles.png", "road.png")
# With a half car (MODEL.md section 14), besides: its pitch acceleration and axle loads.
HALF_CAR_PLOT_FILES = ("half_car.png",)
ALL_PLOT_FILES = tuple(dict.fromkeys((*PLOT_FILES, *TRAFFIC_PLOT_FILES, *HALF_CAR_PLOT_FILES)))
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


# --- several vehicles (MODEL.md section 12), half cars (section 14) -----------------------

ARROWS = {"left-to-right": "\u2192", "right-to-left": "\u2190"}
REAR_STYLE = "--"  # a half car's rear axle, beside its front axle's solid line


def _tire_text(spec) -> str:
    models = dict.fromkeys(t.model for t in spec.tires)
    return "/".join(models)


def vehicle_label(results: Results, j: int) -> str:
    """``v2 (←, 10 m/s, RNMST)``: vehicle ``j`` (from 1), its direction, speed and tire;
    a half car ``v1 (→, 5 m/s, half car, NSST)`` (``NSST/NMST``: front/rear tires)."""
    spec = results.scenario.fleet[j - 1]
    v = spec.vehicle
    if spec.half_car is None:
        return f"v{j} ({ARROWS[v.direction]}, {v.speed:g} m/s, {spec.tire.model})"
    return f"v{j} ({ARROWS[v.direction]}, {v.speed:g} m/s, half car, {_tire_text(spec)})"


def contact_label(results: Results, contact: ContactPoint) -> str:
    """A contact's legend entry: the vehicle's label for a quarter car; for a half car's
    axles ``v1 front (→, 5 m/s, NSST)`` and ``v1 rear (...)``."""
    if contact.axle is None:
        return vehicle_label(results, contact.j)
    v = contact.spec.vehicle
    return f"{contact.name} ({ARROWS[v.direction]}, {v.speed:g} m/s, {contact.tire.model})"


def _colour(j: int, n: int):
    """Vehicle ``j``'s colour, the same in every figure."""
    if n <= 10:
        return f"C{(j - 1) % 10}"
    return matplotlib.colormaps["tab20"]((j - 1) % 20)


def _describe_traffic(results: Results) -> str:
    s = results.scenario
    n, halves = results.n_vehicles, len(results.half_car_prefixes)
    if n == 1:
        who = "1 half car" if halves else "1 vehicle"
    else:
        who = f"{n} vehicles" + (f" ({halves} half car{'s' if halves > 1 else ''})"
                                 if halves else "")
    return f"{who}, {_road_text(_lane_road(results))}, {s.coupling.method}"


def _span_panel(results: Results, ax: Axes) -> None:
    """One bar per vehicle over the time its contact centre is on the span (v1 on top);
    a half car's from its front axle's arrival to its rear axle's departure."""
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
    """``(contacts, samples)``: True where each contact of :attr:`Results.contacts` is
    on the span."""
    x = results.contact_positions()
    return (x >= 0.0) & (x <= results.scenario.bridge.length)


def plot_traffic_bridge(results: Results, path: Path) -> None:
    """Deflection (with the quasi-static reference of the DAF), velocity and acceleration
    at the bridge sensor under several vehicles (or a half car)."""
    s = results.scenario
    t = results["t"]
    fig, _, axes = _traffic_figure(results, 3, 7.5)
    w, v, a = axes
    w.plot(t, 1e3 * results["w_mid"], linewidth=0.8, color="C2", label="w at the sensor")
    quasi = ("quasi-static: $-\\sum_j$ W$_j$ G(s, x$_j$(t))" if not results.half_car_prefixes
             else "quasi-static: $-\\sum_k$ W$_k$ G(s, x$_k$(t)), every axle")
    w.plot(t, -1e3 * results.quasi_static_deflection(), color="k", linestyle="--",
           linewidth=0.8, label=quasi)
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
    """Every contact's force (faint while off the span; a half car's rear axle dashed),
    and the total load on the bridge against the static loads on the span."""
    t = results["t"]
    n = results.n_vehicles
    contacts = results.contacts
    fig, _, (fz, total) = _traffic_figure(results, 2, 6.5)
    on = _on_span_mask(results)
    for k, c in enumerate(contacts):
        force = 1e-3 * np.asarray(results[c.column("Fz")])
        colour, style = _colour(c.j, n), REAR_STYLE if c.axle == 2 else "-"
        fz.plot(t, force, linewidth=0.6, color=colour, alpha=0.3, linestyle=style)
        fz.plot(t, np.where(on[k], force, np.nan), linewidth=0.8, color=colour,
                linestyle=style, label=contact_label(results, c))
    loads = [c.static_load for c in contacts]
    what = "static axle loads" if results.half_car_prefixes else "static loads (m_v+m_t) g"
    for k, load in enumerate(sorted(set(loads))):
        fz.axhline(1e-3 * load, color="k", linestyle=":", linewidth=0.8,
                   label=what if k == 0 else None)
    fz.set_ylabel("Fz: vertical force (kN)")
    fz.set_ylim(bottom=min(0.0, fz.get_ylim()[0]))
    fz.legend(loc="lower right", fontsize="small", ncol=1 + (len(contacts) - 1) // 8)

    if all(c.column("Fz_bridge") in results.columns for c in contacts):
        load = sum(np.asarray(results[c.column("Fz_bridge")]) for c in contacts)
        total.plot(t, 1e-3 * load, linewidth=0.8, color="C2",
                   label="sum of Fz on the bridge (springs on the span)")
    on_weight = (np.asarray(loads)[:, None] * on).sum(axis=0)
    total.step(t, 1e-3 * on_weight, where="post", color="k", linestyle="--", linewidth=0.8,
               label="weights of the vehicles on the span" if not results.half_car_prefixes
               else "static axle loads on the span")
    total.set_ylabel("load on the bridge (kN)")
    total.legend(loc="lower right", fontsize="small")
    fig.suptitle(f"Tire contact: {_describe_traffic(results)}")
    fig.savefig(path, dpi=DPI)


def _mark_times(row, span, stop_time: float, colour="0.4") -> None:
    if span is not None:
        for t_mark in span:
            if 0.0 < t_mark < stop_time:
                for ax in row:
                    ax.axvline(t_mark, color=colour, linestyle=":", linewidth=1.0)


def plot_vehicles(results: Results, path: Path) -> None:
    """A row per vehicle: sprung mass and wheel displacement (a half car: body bounce
    ``u_b`` with its pitch ``theta`` on a second axis, and both wheels), its time on
    the span between dotted lines, separation shaded."""
    t = results["t"]
    n = results.n_vehicles
    height = 1.3 + 1.9 * n
    fig = Figure(figsize=(11, height))
    # A half car's pitch axis on the right of its left panel needs room before the next.
    wide = {"wspace": 0.4} if results.half_car_prefixes else {}
    axes = fig.subplots(n, 2, sharex=True, squeeze=False,
                        gridspec_kw={**MARGINS, "top": 1.0 - 0.85 / height,
                                     "bottom": 0.55 / height, "hspace": 0.3, **wide})
    for ax in axes.flat:
        ax.grid(True, alpha=0.3)
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    for j, (prefix, spec, span) in enumerate(zip(results.vehicle_prefixes,
                                                 results.scenario.fleet,
                                                 results.span_times(), strict=True), start=1):
        row = axes[j - 1]
        colour = _colour(j, n)
        row[0].set_title(vehicle_label(results, j), loc="left", fontsize="medium",
                         color=colour)
        if spec.half_car is None:
            row[0].plot(t, 1e3 * results.column(prefix, "u_v"), linewidth=0.8, color=colour)
            row[1].plot(t, 1e3 * results.column(prefix, "u_t"), linewidth=0.8, color=colour)
            row[0].set_ylabel("u_v: sprung mass (mm)", fontsize="small")
            row[1].set_ylabel("u_t: wheel (mm)", fontsize="small")
            _shade_separation(row[1], t, np.asarray(results.column(prefix, "n_active")) <= 0)
        else:
            _half_car_row(results, prefix, row, colour)
        _mark_times(row, span, results.scenario.stop_time)
    fig.suptitle(f"Vehicle response: {_describe_traffic(results)}")
    fig.savefig(path, dpi=DPI)


PITCH_COLOUR = "0.25"


def _half_car_row(results: Results, prefix: str, row, colour) -> None:
    """A half car's row of ``vehicles.png``: ``u_b`` (left axis) and ``theta`` (right
    axis, grey); the front (solid) and rear (dashed) wheels; either wheel's separation
    shaded."""
    t = results["t"]
    body, wheels = row
    body.plot(t, 1e3 * results.column(prefix, "u_b"), linewidth=0.8, color=colour,
              label="u_b: bounce")
    body.set_ylabel("u_b: body bounce (mm)", fontsize="small", color=colour)
    pitch = body.twinx()
    pitch.plot(t, 1e3 * results.column(prefix, "theta"), linewidth=0.8, color=PITCH_COLOUR,
               linestyle=REAR_STYLE, label="theta: pitch")
    pitch.set_ylabel("theta: pitch (mrad)", fontsize="small", color=PITCH_COLOUR)
    lines = body.get_lines() + pitch.get_lines()
    body.legend(lines, [line.get_label() for line in lines], loc="lower right",
                fontsize="x-small")
    separated = np.zeros(t.shape, dtype=bool)
    for k, name in ((1, "front"), (2, "rear")):
        wheels.plot(t, 1e3 * results.column(prefix, f"u_t{k}"), linewidth=0.8, color=colour,
                    linestyle="-" if k == 1 else REAR_STYLE, label=f"u_t{k}: {name} wheel")
        separated |= np.asarray(results.column(prefix, f"n_active{k}")) <= 0
    wheels.set_ylabel("u_t1, u_t2: wheels (mm)", fontsize="small")
    wheels.legend(loc="lower right", fontsize="x-small")
    _shade_separation(wheels, t, separated)


def plot_half_cars(results: Results, path: Path) -> None:
    """Per half car: its body's pitch acceleration ``theta_acc`` and its axle loads
    ``Fz1``, ``Fz2`` against the static axle loads, each axle's time on the span
    between dotted lines and its separation shaded."""
    t = results["t"]
    n = results.n_vehicles
    halves = [(j, p, spec) for j, (p, spec) in enumerate(
        zip(results.vehicle_prefixes, results.scenario.fleet, strict=True), start=1)
        if spec.half_car is not None]
    fig, _, axes = _traffic_figure(results, 2 * len(halves), 4.2 * len(halves))
    spans = results.contact_span_times()
    by_contact = {(c.j, c.axle): span for c, span in zip(results.contacts, spans, strict=True)}
    for h, (j, prefix, spec) in enumerate(halves):
        acc, fz = axes[2 * h], axes[2 * h + 1]
        colour = _colour(j, n)
        acc.plot(t, results.column(prefix, "theta_acc"), linewidth=0.8, color=colour,
                 label=f"theta_acc of {vehicle_label(results, j)}")
        acc.set_ylabel(f"{prefix}: theta_acc\npitch acc. (rad/s$^2$)", fontsize="small")
        acc.legend(loc="upper left", fontsize="small")
        for k, (name, load) in enumerate(zip(("front", "rear"), static_axle_loads(spec),
                                             strict=True), start=1):
            style = "-" if k == 1 else REAR_STYLE
            axle_colour = colour if k == 1 else PITCH_COLOUR
            fz.plot(t, 1e-3 * np.asarray(results.column(prefix, f"Fz{k}")), linewidth=0.8,
                    color=axle_colour, linestyle=style, label=f"Fz{k}: {name} axle")
            fz.axhline(1e-3 * load, color=axle_colour, linestyle=":", linewidth=0.9,
                       label=f"static {name} axle load {1e-3 * load:.4g} kN")
            _shade_separation(fz, t, np.asarray(results.column(prefix, f"n_active{k}")) <= 0,
                              label=False)
            _mark_times([fz], by_contact[(j, k)], results.scenario.stop_time, axle_colour)
        fz.set_ylabel(f"{prefix}: Fz1, Fz2\naxle loads (kN)", fontsize="small")
        fz.legend(loc="lower right", fontsize="x-small", ncol=2)
    fig.suptitle(f"Half car pitch and axle loads: {_describe_traffic(results)}")
    fig.savefig(path, dpi=DPI)


PLOTTERS: dict[str, Callable[[Results, Path], None]] = dict(
    zip(PLOT_FILES, (plot_vehicle, plot_bridge, plot_contact, plot_road), strict=True)
)
TRAFFIC_PLOTTERS: dict[str, Callable[[Results, Path], None]] = dict(
    zip(TRAFFIC_PLOT_FILES, (plot_traffic_bridge, plot_contact_forces, plot_vehicles, plot_road),
        strict=True)
)
HALF_CAR_PLOTTERS: dict[str, Callable[[Results, Path], None]] = dict(
    zip(HALF_CAR_PLOT_FILES, (plot_half_cars,), strict=True)
)


def _plotters(results: Results) -> dict[str, Callable[[Results, Path], None]]:
    if results.one_quarter_car:
        return PLOTTERS
    if results.half_car_prefixes:
        return {**TRAFFIC_PLOTTERS, **HALF_CAR_PLOTTERS}
    return TRAFFIC_PLOTTERS


def plot_files(results: Results) -> tuple[str, ...]:
    """The figures a run writes: :data:`PLOT_FILES` for one quarter car, else
    :data:`TRAFFIC_PLOT_FILES`, and :data:`HALF_CAR_PLOT_FILES` with a half car."""
    return tuple(_plotters(results))


def write_plots(results: Results, out_dir: Path) -> list[Path]:
    """Every figure of :func:`plot_files` into ``out_dir``."""
    paths = []
    for name, plot in _plotters(results).items():
        plot(results, out_dir / name)
        paths.append(out_dir / name)
    return paths
