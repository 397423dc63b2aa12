"""The figures of one run, as PNG files an engineer reads without the data.

Rendered with matplotlib's Agg canvas through ``matplotlib.figure.Figure``, not
pyplot: no global state, no GUI backend, safe in worker processes and tests.
Displacements are in mm, forces in kN; the time axis also shows the contact
position, and the interval the vehicle is on the bridge is marked.
"""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from scipy import signal

from cbv_cosim.results.data import Results
from cbv_cosim.roughness import ISO_CLASSES, target_psd

PLOT_FILES = ("response_vehicle.png", "response_bridge.png", "contact.png", "road.png")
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
    x0, v, L = s.vehicle.x_start, s.vehicle.speed, s.bridge.length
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
    t = results["t"]
    sep = _separation(results)
    fig = Figure(figsize=(10, 9))
    axes = _time_axes(fig, 4, 1)
    fz, count, stiff, side = (ax for ax in axes[:, 0])

    fz.plot(t, 1e-3 * results["Fz"], linewidth=0.8, label="Fz, total on the wheel")
    if "Fz_bridge" in results.columns:
        fz.plot(t, 1e-3 * results["Fz_bridge"], linewidth=0.8, linestyle="--",
                label="Fz on the bridge (springs on the span)")
    weight = (s.vehicle.m_v + s.vehicle.m_t) * s.vehicle.g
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


def _target(results: Results, n: np.ndarray) -> tuple[np.ndarray, str] | None:
    road = results.scenario.road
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
    x, z = results.road_profile()
    fig = Figure(figsize=(10, 7.5))
    profile, spectrum = fig.subplots(2, 1, gridspec_kw={**MARGINS, "top": 0.95, "hspace": 0.3})
    profile.plot(x, 1e3 * z, linewidth=0.6, color="0.2")
    profile.axvspan(0.0, s.bridge.length, color="C0", alpha=0.08, label="bridge span")
    profile.set_xlabel("x (m)")
    profile.set_ylabel("road height r (mm)")
    profile.set_title(f"Road profile ({s.road.type}), rms {1e3 * np.std(z):.2f} mm")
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
            band = n <= 2.0 * s.road.n_max if s.road.type == "iso8608" else n > 0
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
    springs = "" if s.tire.model == "NSST" else f" {s.tire.n_springs} springs"
    road = s.road.type if s.road.type in ("flat", "file") else f"{s.road.type} {s.road.road_class}"
    return f"{s.tire.model}{springs}, {road}, v = {s.vehicle.speed:g} m/s, {s.coupling.method}"


PLOTTERS: dict[str, Callable[[Results, Path], None]] = dict(
    zip(PLOT_FILES, (plot_vehicle, plot_bridge, plot_contact, plot_road), strict=True)
)


def write_plots(results: Results, out_dir: Path) -> list[Path]:
    """Every figure of :data:`PLOT_FILES` into ``out_dir``."""
    paths = []
    for name, plot in PLOTTERS.items():
        plot(results, out_dir / name)
        paths.append(out_dir / name)
    return paths
