"""The figures of the paper report that show roads, responses and spectra, one per
seed-paper figure they compare with (the contact figures: :mod:`.figures_contact`).

Displacements in mm, velocities in m/s, accelerations in m/s^2. Every function
writes one PNG and returns its caption.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cbv_cosim.paper import figure_style as fs
from cbv_cosim.paper import models
from cbv_cosim.paper.analysis import (
    HIGH_BAND,
    LOW_BAND,
    SHORT,
    RunSet,
    amplitude_spectrum,
    band_rms,
    peak,
    road_statistics,
)
from cbv_cosim.paper.data import MODELS, QUANTITIES, SCENARIOS, paper_value
from cbv_cosim.paper.figure_style import COLOURS, WIDTHS
from cbv_cosim.results import Results
from cbv_cosim.results.plots import road_psd
from cbv_cosim.roughness import ISO_CLASSES, target_psd, target_variance

ZOOM_FRACTION = 0.06  # width of a zoomed inset, as a fraction of the run
BRIDGE_MARK = "0.35"
VEHICLE_MARK = "#9467bd"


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


# ----------------------------------------------------------------- roads


def fig_road(sc: str, results: Results, path: Path) -> str:
    """Paper Figs 3-4: the profile and its PSD against the target."""
    s = results.scenario
    x, z = np.asarray(results.road_x), np.asarray(results.road_z)
    G0 = ISO_CLASSES[s.road.road_class]
    stats = road_statistics(results)
    sigma = float(np.sqrt(target_variance(s.road.type, G0, s.road.n_c,
                                          n_min=s.road.n_min, n_max=s.road.n_max)))
    fig = Figure(figsize=(10, 7.5))
    prof, spec = fig.subplots(2, 1, gridspec_kw=dict(hspace=0.35, top=fs.top(7.5, 1.0),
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
    fs.header(fig, f"Road of {sc}: {fs.scenario_title(sc)}\n(compare with the paper's Fig. "
                   f"{3 if sc == 'PT1' else 4})")
    fs.save(fig, path)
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
        ax.plot(t, y, label=fs.label(model, r), **style)
        curves.append((y, style))
    width = ZOOM_FRACTION * (t[-1] - t[0])
    _inset(ax, t, curves, _zoom_centre(t, ys, kind), width)
    ax.grid(True, alpha=0.3)


def fig_vehicle(sc: str, runs: Mapping[str, Results], path: Path, fig_no: int) -> str:
    """Paper Figs 5 and 7: body and wheel, three tire models overlaid."""
    fig = Figure(figsize=(13, 11.5))
    axes = fig.subplots(3, 2, sharex=True, gridspec_kw=dict(hspace=0.18, wspace=0.2,
                                                             top=fs.top(11.5, 1.9), bottom=0.06,
                                                             left=0.07, right=0.98))
    for col, (suffix, title) in enumerate((("v", "vehicle body (sprung mass)"),
                                           ("t", "tire (wheel, unsprung mass)"))):
        for row, (kind, scale, unit) in enumerate(VEHICLE_ROWS):
            ax = axes[row, col]
            _response_panel(ax, runs, f"{kind}_{suffix}", scale, kind)
            ax.set_ylabel(f"{kind}_{suffix}: {unit}")
        axes[0, col].set_title(title, pad=30, fontweight="bold")
        fs.span_axis(axes[0, col], next(iter(runs.values())))
    for ax in axes[-1]:
        ax.set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fs.header(fig, f"Vehicle and tire response on {sc}: {fs.scenario_title(sc)}\n"
                   f"(compare with the paper's Fig. {fig_no}; insets zoom where the models "
                   "differ most)", handles, labels)
    fs.save(fig, path)
    return (f"Body and wheel displacement, velocity and acceleration on {sc} for the three "
            f"tire models (static start); the paper's Fig. {fig_no}. Each inset enlarges "
            f"{100 * ZOOM_FRACTION:g} % of the run where the models differ most (lowest "
            "point for displacements); the dotted line is the contact centre at midspan.")


def fig_bridge(sc: str, runs: Mapping[str, Results], path: Path, fig_no: int) -> str:
    """Paper Figs 6 and 8: midspan deflection, velocity and acceleration."""
    fig, axes = fs.column_figure(10.5, hspace=0.15, header_in=1.45)
    any_run = next(iter(runs.values()))
    rows = (("w_mid", 1e3, "u", "midspan deflection w (mm)"),
            ("v_mid", 1.0, "v", "midspan velocity (m/s)"),
            ("a_mid", 1.0, "a", "midspan acceleration (m/s$^2$)"))
    for ax, (col, scale, kind, label) in zip(axes, rows, strict=True):
        _response_panel(ax, runs, col, scale, kind)
        ax.set_ylabel(label)
    axes[0].axhline(-1e3 * any_run.static_midspan_deflection, color="k", linestyle="--",
                    linewidth=0.8, label="static, (m_v+m_t) g L$^3$/48EI")
    fs.span_axis(axes[0], any_run)
    axes[-1].set_xlabel("time t (s)")
    handles, labels = axes[0].get_legend_handles_labels()
    fs.header(fig, f"Bridge response at midspan on {sc}: {fs.scenario_title(sc)}\n"
                   f"(compare with the paper's Fig. {fig_no})", handles, labels, ncol=4)
    fs.save(fig, path)
    note = (" (the paper's caption of Fig. 6 says pavement type 2; its text and Table I "
            "place it on PT1)" if fig_no == 6 else "")
    return (f"Midspan deflection, velocity and acceleration of the bridge on {sc}, three "
            f"tire models (static start); the paper's Fig. {fig_no}{note}. Dashed: the static "
            "midspan deflection under the vehicle's weight.")


# ----------------------------------------------------------------- spectra


def _mark_frequencies(ax: Axes, results: Results, labels: bool) -> None:
    s = results.scenario
    for k, f in enumerate(models.beam(s).frequencies_hz, start=1):
        ax.axvline(f, color=BRIDGE_MARK, linestyle="--", linewidth=0.8)
        if labels:
            ax.text(f, 1.01, f"f{k}", transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize="x-small", color=BRIDGE_MARK)
    car = models.quarter_car(s)
    for name, f in zip(("body", "wheel hop"), car.natural_frequencies(s.tire.k_t), strict=True):
        ax.axvline(f, color=VEHICLE_MARK, linestyle="-.", linewidth=1.0)
        if labels:
            ax.text(f, 1.07, name, transform=ax.get_xaxis_transform(), ha="center",
                    va="bottom", fontsize="x-small", color=VEHICLE_MARK)


def fig_spectra(sc: str, runs: Mapping[str, Results], path: Path, fig_no: int) -> str:
    """Paper Figs 9 and 10: single-sided amplitude spectra of the accelerations."""
    fig, axes = fs.column_figure(11.5, hspace=0.32, header_in=1.3)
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
    fs.header(fig, f"Amplitude spectra of the accelerations on {sc}: {fs.scenario_title(sc)}\n"
                   f"(compare with the paper's Fig. {fig_no}; grey dashed: bridge omega_k/2pi, "
                   "purple: quarter-car natural frequencies; shaded: the high band)")
    fs.save(fig, path)
    return (f"Single-sided amplitude spectra of body, wheel and midspan accelerations on {sc} "
            f"(whole run, static start); the paper's Fig. {fig_no}. Grey dashed lines: the "
            "bridge's omega_k/2pi (f1-f5); purple dash-dot: the quarter car's natural "
            "frequencies on the linear tire stiffness k_t. The legend gives the RMS of each "
            f"signal below {LOW_BAND[1]:g} Hz and above {HIGH_BAND[0]:g} Hz (shaded).")


# ----------------------------------------------------------------- Table I at a glance


def fig_table1(main: RunSet, path: Path) -> str:
    """Peak |value| of every Table I quantity: ours (solid) beside the paper's (light)."""
    fig = Figure(figsize=(13, 9))
    axes = fig.subplots(2, 1, gridspec_kw=dict(hspace=0.5, top=fs.top(9, 1.3), bottom=0.1,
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
        ax.set_title(f"{sc}: {fs.scenario_title(sc)}", fontsize="medium")
        ax.grid(True, axis="y", which="both", alpha=0.3)
    handles, labels = axes[0].get_legend_handles_labels()
    fs.header(fig, "Table I at a glance: largest |min|, |max| per quantity, ours (static start, "
                   "solid) beside the paper's (hatched); log scale", handles, labels, ncol=6)
    fs.save(fig, path)
    return ("Largest absolute value of each Table I quantity, ours (static start, solid bars) "
            "beside the paper's (hatched), on a log scale: a bar pair of equal height is a "
            "match.")
