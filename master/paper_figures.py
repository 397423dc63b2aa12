"""The figures of the paper report, one per seed-paper figure they compare with.

Rendered with ``matplotlib.figure.Figure`` on the Agg canvas (no pyplot, as
``plots.py``). One colour per tire model throughout; displacements in mm,
velocities in m/s, accelerations in m/s^2, forces in kN, stiffness in MN/m.
Every function writes one PNG and returns its caption.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from .bridge.beam import ModalBeam
from .paper_analysis import (
    HIGH_BAND,
    LOW_BAND,
    SHORT,
    RunSet,
    amplitude_spectrum,
    band_rms,
    peak,
    road_statistics,
)
from .paper_data import MODELS, QUANTITIES, SCENARIOS, paper_value
from .plots import road_psd
from .results import Results
from .vehicle_tire.quarter_car import QuarterCar

DPI = 110
COLOURS = {"NSST": "#d62728", "NMST": "#1f77b4", "RNMST": "#2ca02c"}
WIDTHS = {"NSST": 0.7, "NMST": 0.8, "RNMST": 0.9}
ZOOM_FRACTION = 0.06  # width of a zoomed inset, as a fraction of the run
BRIDGE_MARK = "0.35"
VEHICLE_MARK = "#9467bd"


def _label(model: str, results: Results) -> str:
    n = results.scenario.tire.n_springs
    return model if model == "NSST" else f"{model} ({n} springs)"


def _span_axis(ax: Axes, results: Results) -> None:
    """Contact position on a top axis, and dotted lines where it enters and leaves."""
    s = results.scenario
    x0, v, L = s.vehicle.x_start, s.vehicle.speed, s.bridge.length
    top = ax.secondary_xaxis("top", functions=(lambda t: x0 + v * t, lambda x: (x - x0) / v))
    top.set_xlabel("contact position x (m)", fontsize="small")
    top.tick_params(labelsize="small")
    t_mid = (0.5 * L - x0) / v
    if 0.0 < t_mid < s.stop_time:
        ax.axvline(t_mid, color="0.5", linestyle=":", linewidth=0.8)


def _inset(ax: Axes, t: np.ndarray, curves: list[tuple[np.ndarray, dict]], centre: float,
           width: float) -> None:
    """A zoomed copy of the panel in its empty upper part (the y range is doubled
    upwards so that the inset hides no data)."""
    lo = min(float(np.min(y)) for y, _ in curves)
    hi = max(float(np.max(y)) for y, _ in curves)
    span = hi - lo if hi > lo else 1.0
    ax.set_ylim(lo - 0.05 * span, hi + 1.0 * span)
    # Ticks only where there are data: the upper half belongs to the inset.
    ticks = ax.get_yticks()
    ax.set_yticks([y for y in ticks if lo - 0.05 * span <= y <= hi + 0.05 * span])
    t0 = max(float(t[0]), centre - 0.5 * width)
    t1 = min(float(t[-1]), t0 + width)
    t0 = max(float(t[0]), t1 - width)
    left = centre > 0.5 * (t[0] + t[-1])
    box = [0.1, 0.53, 0.42, 0.44] if left else [0.55, 0.53, 0.42, 0.44]
    inset = ax.inset_axes(box)
    sel = (t >= t0) & (t <= t1)
    ylo, yhi = np.inf, -np.inf
    for y, style in curves:
        inset.plot(t[sel], y[sel], **style)
        ylo, yhi = min(ylo, float(y[sel].min())), max(yhi, float(y[sel].max()))
    pad = 0.08 * (yhi - ylo if yhi > ylo else 1.0)
    inset.set_xlim(t0, t1)
    inset.set_ylim(ylo - pad, yhi + pad)
    inset.tick_params(labelsize="x-small")
    inset.grid(True, alpha=0.3)
    inset.set_facecolor("#fbfbfb")
    ax.indicate_inset_zoom(inset, edgecolor="0.3", alpha=0.6)


def _zoom_centre(t: np.ndarray, curves: dict[str, np.ndarray], kind: str) -> float:
    """Where the inset looks: the lowest point (displacements), else NSST's largest
    departure from RNMST (where the tire models differ most)."""
    if kind == "u":
        ref = curves.get("NSST", next(iter(curves.values())))
        return float(t[int(np.argmin(ref))])
    if "NSST" in curves and "RNMST" in curves:
        return float(t[int(np.argmax(np.abs(curves["NSST"] - curves["RNMST"])))])
    ref = next(iter(curves.values()))
    return float(t[int(np.argmax(np.abs(ref)))])


def _save(fig: Figure, path: Path) -> None:
    fig.savefig(path, dpi=DPI)


HEADER_IN = 1.55  # inches above the axes: title (2 lines), legend row, panel titles


def _top(height: float, header: float = HEADER_IN) -> float:
    """Gridspec ``top`` that leaves ``header`` inches for the figure's header."""
    return 1.0 - header / height


def _header(fig: Figure, title: str, handles=None, labels=None, ncol: int = 3) -> None:
    """Title centred at the top, the legend in one row under it."""
    height = fig.get_figheight()
    fig.suptitle(title, y=1.0 - 0.08 / height, va="top", fontsize="large")
    if handles:
        fig.legend(handles, labels, loc="upper center", ncol=ncol, fontsize="small",
                   bbox_to_anchor=(0.5, 1.0 - 0.62 / height), frameon=False)


def _scenario_title(sc: str) -> str:
    return SCENARIOS[sc].title


# ----------------------------------------------------------------- roads


def fig_road(sc: str, results: Results, path: Path) -> str:
    """Paper Figs 3-4: the profile and its PSD against the target."""
    from .road import ISO_CLASSES, target_psd, target_variance

    s = results.scenario
    x, z = np.asarray(results.road_x), np.asarray(results.road_z)
    G0 = ISO_CLASSES[s.road.road_class]
    stats = road_statistics(results)
    sigma = float(np.sqrt(target_variance(s.road.type, G0, s.road.n_c,
                                          n_min=s.road.n_min, n_max=s.road.n_max)))
    fig = Figure(figsize=(10, 7.5))
    prof, spec = fig.subplots(2, 1, gridspec_kw=dict(hspace=0.35, top=_top(7.5, 1.0),
                                                      bottom=0.08, left=0.1, right=0.97))
    prof.plot(x, 1e3 * z, color="0.2", linewidth=0.6)
    prof.axvspan(0.0, s.bridge.length, color="C0", alpha=0.08, label="bridge span")
    prof.set_xlabel("x along the bridge (m)")
    prof.set_ylabel("road height r (mm)")
    prof.set_title(f"(a) profile, seed {s.road.seed}: range over the bridge "
                   f"{1e3 * stats['min']:.1f} to {1e3 * stats['max']:.1f} mm, std "
                   f"{1e3 * stats['std']:.2f} mm (target std {1e3 * sigma:.2f} mm over an "
                   "infinite road)", fontsize="medium")
    prof.legend(loc="upper right", fontsize="small")
    prof.grid(True, alpha=0.3)

    n, G = road_psd(x, z)
    target = target_psd(s.road.type, G0, n, s.road.n_c, n_min=s.road.n_min,
                        n_max=s.road.n_max)
    keep = G > 0
    spec.loglog(n[keep], G[keep], color="C0", linewidth=0.8, label="generated profile (Welch)")
    shown = target > 0
    tl = f"target, class {s.road.road_class}: G(n0) = {G0 * 1e6:g}e-6 m$^3$"
    if s.road.type == "filtered_noise":
        tl += f", n_c = {s.road.n_c:g} cycle/m"
    else:
        tl += f", band {s.road.n_min:g}-{s.road.n_max:g} cycle/m"
    spec.loglog(n[shown], target[shown], "k--", linewidth=1.1, label=tl)
    spec.axvline(0.1, color="0.6", linestyle=":", linewidth=0.8)
    spec.text(0.1, 0.97, " n0 = 0.1", transform=spec.get_xaxis_transform(), fontsize="small",
              va="top", color="0.4")
    spec.set_ylim(bottom=max(1e-14, 1e-3 * target[shown].min()))
    right = 2.5 * s.road.n_max if s.road.type == "iso8608" else float(n[-1]) * 1.2
    spec.set_xlim(0.08, right)
    spec.set_xlabel("spatial frequency n (cycle/m)")
    spec.set_ylabel("one-sided PSD G(n) (m$^3$)")
    spec.set_title("(b) one-sided PSD against the target", fontsize="medium")
    spec.grid(True, which="both", alpha=0.3)
    spec.legend(loc="lower left", fontsize="small")
    _header(fig, f"Road of {sc}: {_scenario_title(sc)}\n(compare with the paper's Fig. "
                 f"{3 if sc == 'PT1' else 4})")
    _save(fig, path)
    return (f"Road profile of {sc} and its one-sided PSD (Welch, 1 mm grid) against the "
            f"target G(n) of MODEL.md section 5; the paper's Fig. {3 if sc == 'PT1' else 4}. "
            "Our random phases (seed) are not the paper's, so only the statistics compare.")


# ----------------------------------------------------------------- responses


VEHICLE_ROWS = (("u", 1e3, "displacement (mm)"), ("v", 1.0, "velocity (m/s)"),
                ("a", 1.0, "acceleration (m/s$^2$)"))


def _response_panel(ax: Axes, runs: Mapping[str, Results], column: str, scale: float,
                    kind: str) -> None:
    any_run = next(iter(runs.values()))
    t = np.asarray(any_run["t"])
    curves, ys = [], {}
    for model, r in runs.items():
        y = scale * np.asarray(r[column])
        ys[model] = y
        style = dict(color=COLOURS[model], linewidth=WIDTHS[model])
        ax.plot(t, y, label=_label(model, r), **style)
        curves.append((y, style))
    width = ZOOM_FRACTION * (t[-1] - t[0])
    _inset(ax, t, curves, _zoom_centre(t, ys, kind), width)
    ax.grid(True, alpha=0.3)


def fig_vehicle(sc: str, runs: Mapping[str, Results], path: Path, fig_no: int) -> str:
    """Paper Figs 5 and 7: body and wheel, three tire models overlaid."""
    fig = Figure(figsize=(13, 11.5))
    axes = fig.subplots(3, 2, sharex=True, gridspec_kw=dict(hspace=0.18, wspace=0.2,
                                                             top=_top(11.5, 1.9), bottom=0.06,
                                                             left=0.07, right=0.98))
    for col, (suffix, title) in enumerate((("v", "vehicle body (sprung mass)"),
                                           ("t", "tire (wheel, unsprung mass)"))):
        for row, (kind, scale, unit) in enumerate(VEHICLE_ROWS):
            ax = axes[row, col]
            _response_panel(ax, runs, f"{kind}_{suffix}", scale, kind)
            ax.set_ylabel(f"{kind}_{suffix}: {unit}")
        axes[0, col].set_title(title, pad=30, fontweight="bold")
        _span_axis(axes[0, col], next(iter(runs.values())))
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    _header(fig, f"Vehicle and tire response on {sc}: {_scenario_title(sc)}\n"
                 f"(compare with the paper's Fig. {fig_no}; insets zoom where the models "
                 "differ most)", handles, labels)
    _save(fig, path)
    return (f"Body and wheel displacement, velocity and acceleration on {sc} for the three "
            f"tire models (static start); the paper's Fig. {fig_no}. Each inset enlarges "
            f"{100 * ZOOM_FRACTION:g} % of the run where the models differ most (lowest "
            "point for displacements); the dotted line is the contact centre at midspan.")


def fig_bridge(sc: str, runs: Mapping[str, Results], path: Path, fig_no: int) -> str:
    """Paper Figs 6 and 8: midspan deflection, velocity and acceleration."""
    fig = Figure(figsize=(11, 10.5))
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw=dict(hspace=0.15, top=_top(10.5, 1.45),
                                                             bottom=0.06, left=0.09,
                                                             right=0.98))
    any_run = next(iter(runs.values()))
    rows = (("w_mid", 1e3, "u", "midspan deflection w (mm)"),
            ("v_mid", 1.0, "v", "midspan velocity (m/s)"),
            ("a_mid", 1.0, "a", "midspan acceleration (m/s$^2$)"))
    for ax, (col, scale, kind, label) in zip(axes, rows, strict=True):
        _response_panel(ax, runs, col, scale, kind)
        ax.set_ylabel(label)
    axes[0].axhline(-1e3 * any_run.static_midspan_deflection, color="k", linestyle="--",
                    linewidth=0.8, label="static, (m_v+m_t) g L$^3$/48EI")
    _span_axis(axes[0], any_run)
    axes[-1].set_xlabel("time t (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    _header(fig, f"Bridge response at midspan on {sc}: {_scenario_title(sc)}\n"
                 f"(compare with the paper's Fig. {fig_no})", handles, labels, ncol=4)
    _save(fig, path)
    note = (" (the paper's caption of Fig. 6 says pavement type 2; its text and Table I "
            "place it on PT1)" if fig_no == 6 else "")
    return (f"Midspan deflection, velocity and acceleration of the bridge on {sc}, three "
            f"tire models (static start); the paper's Fig. {fig_no}{note}. Dashed: the static "
            "midspan deflection under the vehicle's weight.")


# ----------------------------------------------------------------- spectra


def _mark_frequencies(ax: Axes, results: Results, labels: bool) -> None:
    s = results.scenario
    b, v, t = s.bridge, s.vehicle, s.tire
    beam = ModalBeam(b.length, b.E, b.I, b.A, b.rho, b.modes, b.damping_ratio)
    car = QuarterCar(v.m_v, v.m_t, v.k_s, v.c_s, v.g)
    for k, f in enumerate(beam.frequencies_hz, start=1):
        ax.axvline(f, color=BRIDGE_MARK, linestyle="--", linewidth=0.8)
        if labels:
            ax.text(f, 1.01, f"f{k}", transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize="x-small", color=BRIDGE_MARK)
    for name, f in zip(("body", "wheel hop"), car.natural_frequencies(t.k_t), strict=True):
        ax.axvline(f, color=VEHICLE_MARK, linestyle="-.", linewidth=1.0)
        if labels:
            ax.text(f, 1.07, name, transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize="x-small", color=VEHICLE_MARK)


def fig_spectra(sc: str, runs: Mapping[str, Results], path: Path, fig_no: int) -> str:
    """Paper Figs 9 and 10: single-sided amplitude spectra of the accelerations."""
    fig = Figure(figsize=(11, 11.5))
    axes = fig.subplots(3, 1, sharex=True, gridspec_kw=dict(hspace=0.32, top=_top(11.5, 1.3),
                                                             bottom=0.06, left=0.09,
                                                             right=0.98))
    any_run = next(iter(runs.values()))
    dt = any_run.scenario.simulation.dt
    rows = (("a_v", "vehicle body acceleration"), ("a_t", "wheel acceleration"),
            ("a_mid", "bridge midspan acceleration"))
    for i, (ax, (col, title)) in enumerate(zip(axes, rows, strict=True)):
        for model, r in runs.items():
            f, amp = amplitude_spectrum(r[col], dt)
            hi = band_rms(f, amp, HIGH_BAND)
            lo = band_rms(f, amp, LOW_BAND)
            sel = f > 0
            ax.loglog(f[sel], amp[sel], color=COLOURS[model], linewidth=0.6, alpha=0.9,
                      label=f"{model}: RMS {lo:.3g} below {LOW_BAND[1]:g} Hz, "
                            f"{hi:.3g} above {HIGH_BAND[0]:g} Hz")
        ax.axvspan(HIGH_BAND[0], 0.5 / dt, color="0.9", zorder=0)
        _mark_frequencies(ax, any_run, labels=True)
        ax.set_title(f"({'abc'[i]}) {title}", fontsize="medium", pad=22)
        ax.set_ylabel("amplitude (m/s$^2$)")
        ax.grid(True, which="both", alpha=0.25)
        ax.legend(loc="lower left", fontsize="x-small")
        duration = float(any_run["t"][-1] - any_run["t"][0])
        ax.set_xlim(0.8 / max(duration, dt), 0.5 / dt)  # from the lowest resolved line
    axes[-1].set_xlabel("frequency (Hz)")
    _header(fig, f"Amplitude spectra of the accelerations on {sc}: {_scenario_title(sc)}\n"
                 f"(compare with the paper's Fig. {fig_no}; grey dashed: bridge omega_k/2pi, "
                 "purple: quarter-car natural frequencies; shaded: the high band)")
    _save(fig, path)
    return (f"Single-sided amplitude spectra of body, wheel and midspan accelerations on {sc} "
            f"(whole run, static start); the paper's Fig. {fig_no}. Grey dashed lines: the "
            "bridge's omega_k/2pi (f1-f5); purple dash-dot: the quarter car's natural "
            "frequencies on the linear tire stiffness k_t. The legend gives the RMS of each "
            f"signal below {LOW_BAND[1]:g} Hz and above {HIGH_BAND[0]:g} Hz (shaded).")


# ----------------------------------------------------------------- contact


def _intervals(t: np.ndarray, flag: np.ndarray, dt: float) -> list[tuple[float, float]]:
    edges = np.diff(np.concatenate([[0], flag.astype(int), [0]]))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    return [(float(t[a]) - 0.5 * dt, float(t[b - 1] - t[a]) + dt)
            for a, b in zip(starts, ends, strict=True)]


def fig_contact(main: RunSet, path: Path) -> str:
    """Paper Fig. 11: contact stiffness and contact force, separation marked."""
    fig = Figure(figsize=(13, 10.5))
    axes = fig.subplots(3, 2, sharex="col", gridspec_kw=dict(
        hspace=0.12, wspace=0.25, top=_top(10.5, 1.9), bottom=0.06, left=0.1, right=0.98,
        height_ratios=(3, 3, 1)))
    for j, sc in enumerate(SCENARIOS):
        stiff, force, sep = axes[:, j]
        runs = {m: main[(sc, m)] for m in MODELS if (sc, m) in main}
        any_run = next(iter(runs.values()))
        v = any_run.scenario.vehicle
        weight = (v.m_v + v.m_t) * v.g
        ticks = []
        for k, (model, r) in enumerate(runs.items()):
            t = np.asarray(r["t"])
            dt = r.scenario.simulation.dt
            stiff.plot(t, 1e-6 * np.asarray(r["contact_stiffness"]), color=COLOURS[model],
                       linewidth=WIDTHS[model], label=_label(model, r))
            force.plot(t, 1e-3 * np.asarray(r["Fz"]), color=COLOURS[model],
                       linewidth=WIDTHS[model])
            flag = np.asarray(r["n_active"]) <= 0
            bars = _intervals(t, flag, dt)
            if bars:
                sep.broken_barh(bars, (k - 0.35, 0.7), color=COLOURS[model])
            ticks.append(f"{model}: {float(flag.sum() * dt):.3f} s")
        force.axhline(1e-3 * weight, color="k", linestyle=":", linewidth=0.8,
                      label="static load (m_v+m_t) g")
        k_t = any_run.scenario.tire.k_t
        stiff.axhline(1e-6 * k_t, color="0.4", linestyle="--", linewidth=0.8,
                      label="k_t (linear tire, full contact)")
        stiff.set_ylim(-0.03 * 1e-6 * k_t, 1.12 * 1e-6 * k_t)
        stiff.set_title(f"{sc}: {_scenario_title(sc)}", fontsize="medium", pad=30)
        stiff.set_ylabel("contact stiffness -dFz/du_t (MN/m)")
        force.set_ylabel("contact force Fz (kN)")
        sep.set_yticks(range(len(runs)), ticks, fontsize="small")
        sep.set_ylim(-0.6, len(runs) - 0.4)
        sep.set_xlabel("time t (s)")
        for ax in (stiff, force, sep):
            ax.grid(True, alpha=0.3)
        _span_axis(stiff, any_run)
        force.legend(loc="upper right", fontsize="x-small")
        stiff.legend(loc="center right", fontsize="x-small",
                     handles=stiff.get_legend_handles_labels()[0][-1:])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    _header(fig, "Contact stiffness and contact force (compare with the paper's Fig. 11, PT2)\n"
                 "bottom: intervals with no spring in contact (separation), total time in the "
                 "labels", handles[:-1], labels[:-1])
    _save(fig, path)
    return ("Vertical contact stiffness -dFz/du_t and contact force Fz of the three tire "
            "models on both pavements (static start); the paper's Fig. 11 shows PT2. The bars "
            "mark separation (no spring in contact), during which force and stiffness are "
            "zero; the labels give the total time separated.")


# ----------------------------------------------------------------- footprint


def fig12_instants(results: Results) -> dict[str, int]:
    """Time indices Fig. 12 shows: contact centre at midspan, the largest Fz, and the
    largest |Fx| (the most asymmetric footprint)."""
    s = results.scenario
    t = np.asarray(results["t"])
    t_mid = (0.5 * s.bridge.length - s.vehicle.x_start) / s.vehicle.speed
    return {
        "at midspan": int(np.argmin(np.abs(t - t_mid))),
        "largest Fz": int(np.argmax(results["Fz"])),
        "largest |Fx|": int(np.argmax(np.abs(results["Fx"]))),
    }


def footprint_table(results: Results) -> tuple[list[str], np.ndarray]:
    """Per-spring force, vertical and horizontal parts at the Fig. 12 instants:
    header and rows ``[i, xi, f, Fz_i, Fx_i] per instant``."""
    s = results.scenario
    xi = np.asarray(results.spring_offsets)
    lo = s.tire.radius
    sin = xi / lo if s.tire.model == "RNMST" else np.zeros_like(xi)
    cos = np.sqrt(1.0 - sin * sin)
    cols = [np.arange(1, xi.size + 1), xi]
    header = ["spring", "xi_m"]
    for name, i in fig12_instants(results).items():
        f = np.asarray(results.spring_forces[i])
        tag = name.replace(" ", "_").replace("|", "")
        header += [f"f_{tag}_N", f"Fz_{tag}_N", f"Fx_{tag}_N"]
        cols += [f, f * cos, -f * sin]
    return header, np.column_stack(cols)


def fig_footprint(runs: Mapping[str, Results], path: Path, method: str) -> str:
    """Paper Fig. 12: per-spring forces across the footprint, vertical and horizontal."""
    height = 4.6 * max(1, len(runs)) + 1.2
    fig = Figure(figsize=(13, height))
    axes = fig.subplots(len(runs), 2, squeeze=False, gridspec_kw=dict(
        hspace=0.55, wspace=0.2, top=_top(height, 1.55), bottom=0.07, left=0.07, right=0.98))
    styles = ("-", "--", ":")
    for row, (sc, r) in enumerate(runs.items()):
        xi = np.asarray(r.spring_offsets)
        lo = r.scenario.tire.radius
        sin = xi / lo
        cos = np.sqrt(1.0 - sin * sin)
        node = np.arange(1, xi.size + 1)
        instants = fig12_instants(r)
        active = np.zeros(xi.size, bool)
        for i in instants.values():
            active |= np.asarray(r.spring_forces[i]) > 0
        idx = np.nonzero(active)[0]
        first, last = (idx[0], idx[-1]) if idx.size else (0, xi.size - 1)
        pad = max(5, (last - first) // 2)
        view = (max(1, first + 1 - pad), min(xi.size, last + 1 + pad))
        vert, horiz = axes[row]
        for style, (name, i) in zip(styles, instants.items(), strict=True):
            f = np.asarray(r.spring_forces[i])
            x_c, t = float(r["x"][i]), float(r["t"][i])
            label = (f"{name}: t = {t:.3f} s, x = {x_c:.2f} m, {int((f > 0).sum())} springs, "
                     f"Fz {1e-3 * r['Fz'][i]:.0f} kN, Fx {1e-3 * r['Fx'][i]:.2f} kN")
            vert.plot(node, 1e-3 * f * cos, style, color=COLOURS["RNMST"], linewidth=1.1,
                      label=label)
            horiz.plot(node, 1e-3 * (-f * sin), style, color="#8c564b", linewidth=1.1,
                       label=name)
        d = float(xi[1] - xi[0]) if xi.size > 1 else 1.0
        for ax in (vert, horiz):
            ax.set_xlim(*view)
            ax.axvline(0.5 * (xi.size + 1), color="0.5", linestyle=":", linewidth=0.8)
            ax.grid(True, alpha=0.3)
            ax.set_xlabel(f"spring (node) i of {xi.size}; centre at {0.5 * (xi.size + 1):g}")
            _offset_axis(ax, xi.size, d)
        horiz.axhline(0.0, color="0.3", linewidth=0.6)
        vert.set_ylabel("vertical part f_i cos(theta_i) (kN)")
        horiz.set_ylabel("horizontal part -f_i sin(theta_i) (kN)")
        vert.set_title(f"{sc}: vertical component", fontsize="medium", pad=30)
        horiz.set_title(f"{sc}: horizontal component (the paper's Fig. 12)", fontsize="medium",
                        pad=30)
        top = max(1e-3 * float(np.max(np.asarray(r.spring_forces)[list(instants.values())])),
                  1e-9)
        vert.set_ylim(-0.03 * top, 1.55 * top)
        vert.legend(loc="upper left", fontsize="x-small")
        horiz.legend(loc="upper right", fontsize="x-small")
    source = ("the same run" if method == "monolithic"
              else "a monolithic run of the same scenario (the co-simulation does not output "
                   "per-spring forces)")
    _header(fig, "RNMST spring forces across the footprint at three instants "
                 f"(compare with the paper's Fig. 12)\nfrom {source}; springs outside the "
                 "view carry no force")
    _save(fig, path)
    return ("Forces of the RNMST springs across the footprint (250 springs over 0.25 m), "
            "vertical and horizontal components, at three instants per pavement: contact "
            "centre at midspan, the largest Fz and the largest |Fx|; the paper's Fig. 12. "
            f"Computed from {source}. Only the springs near the centre touch the road: the "
            "view is cut to them. Signs are those of the force on the wheel (a spring ahead "
            "of the centre pushes it back); on the road the reactions are opposite, the "
            "paper's convention (right side positive).")


def _offset_axis(ax: Axes, n: int, d: float) -> None:
    """Spring offset xi in mm on a top axis over the spring index."""
    centre = 0.5 * (n + 1)
    top = ax.secondary_xaxis("top", functions=(lambda i: 1e3 * (i - centre) * d,
                                               lambda x: x / (1e3 * d) + centre))
    top.set_xlabel("offset xi from the contact centre (mm)", fontsize="small")


# ----------------------------------------------------------------- initial state


def fig_initial_state(main: RunSet, start: RunSet, path: Path) -> str:
    """Static start against the paper's unloaded start (23), early part of each run."""
    fig = Figure(figsize=(13, 10.5))
    axes = fig.subplots(3, 2, sharex="col", gridspec_kw=dict(
        hspace=0.15, wspace=0.2, top=_top(10.5, 1.75), bottom=0.06, left=0.08, right=0.98))
    rows = (("u_v", 1e3, "body displacement u_v (mm)"),
            ("v_v", 1.0, "body velocity v_v (m/s)"),
            ("Fz", 1e-3, "contact force Fz (kN)"))
    for j, sc in enumerate(SCENARIOS):
        shown = None
        for model in MODELS:
            if (sc, model) not in main or (sc, model) not in start:
                continue
            for state, runs, style in (("static", main, "-"), ("unloaded", start, "--")):
                r = runs[(sc, model)]
                t = np.asarray(r["t"])
                window = min(1.0, float(t[-1]))
                sel = t <= window
                shown = window
                for ax, (col, scale, _) in zip(axes[:, j], rows, strict=True):
                    ax.plot(t[sel], scale * np.asarray(r[col])[sel], style,
                            color=COLOURS[model], linewidth=0.9,
                            label=f"{model}, {state} start")
        for ax, (_, _, label) in zip(axes[:, j], rows, strict=True):
            ax.set_ylabel(label)
            ax.grid(True, alpha=0.3)
        axes[0, j].set_title(f"{sc}: {_scenario_title(sc)}\nfirst {shown:g} s", fontsize="medium")
        axes[-1, j].set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    _header(fig, "Initial state: static equilibrium (solid) against the paper's unloaded "
                 "start (23), dashed", handles, labels, ncol=6)
    _save(fig, path)
    return ("The first second of each run from the static start (solid; MODEL.md section 7) "
            "and from the paper's unloaded start (23), dashed: the vehicle is released with "
            "unstressed springs and drops onto the road. The drop drives the wheel's impact "
            "force and the largest accelerations of the unloaded runs.")


# ----------------------------------------------------------------- Table I at a glance


def fig_table1(main: RunSet, path: Path) -> str:
    """Peak |value| of every Table I quantity: ours (solid) beside the paper's (light)."""
    fig = Figure(figsize=(13, 9))
    axes = fig.subplots(2, 1, gridspec_kw=dict(hspace=0.5, top=_top(9, 1.3), bottom=0.1,
                                                left=0.07, right=0.98))
    width = 0.13
    for ax, sc in zip(axes, SCENARIOS, strict=True):
        x = np.arange(len(QUANTITIES))
        for k, model in enumerate(MODELS):
            ours = [peak(main[(sc, model)], q.column) for q in QUANTITIES]
            paper = []
            for q in QUANTITIES:
                vals = [paper_value(sc, model, q.column, s) for s in ("min", "max")]
                vals = [abs(v) for v in vals if v is not None]
                paper.append(max(vals) if vals else np.nan)
            base = x + (k - 1) * 2.3 * width
            ax.bar(base - 0.5 * width, ours, width, color=COLOURS[model], label=f"{model}, ours")
            ax.bar(base + 0.5 * width, paper, width, color=COLOURS[model], alpha=0.3,
                   hatch="//", edgecolor=COLOURS[model], label=f"{model}, paper")
        ax.set_yscale("log")
        ax.set_axisbelow(True)
        ax.set_xticks(x, [SHORT[q.column].replace(" ", "\n") + f"\n({q.unit})"
                          for q in QUANTITIES], fontsize="small")
        ax.set_ylabel("largest |value| over the run")
        ax.set_title(f"{sc}: {_scenario_title(sc)}", fontsize="medium")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    _header(fig, "Table I at a glance: largest |min|, |max| per quantity, ours (static start, "
                 "solid) beside the paper's (hatched); log scale", handles, labels, ncol=6)
    _save(fig, path)
    return ("Largest absolute value of each Table I quantity, ours (static start, solid bars) "
            "beside the paper's (hatched), on a log scale: a bar pair of equal height is a "
            "match.")
