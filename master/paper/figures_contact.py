"""The figures of the paper report on the tire contact: contact stiffness and force
(the paper's Fig. 11), the per-spring forces (Fig. 12) and the two initial states.

Forces in kN, stiffness in MN/m. Every function writes one PNG and returns its
caption.
"""

from __future__ import annotations

from collections.abc import Mapping
from pathlib import Path

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from cbv_cosim.paper import figure_style as fs
from cbv_cosim.paper.analysis import RunSet, fig12_instants
from cbv_cosim.paper.data import MODELS, SCENARIOS
from cbv_cosim.paper.figure_style import COLOURS, WIDTHS
from cbv_cosim.results import Results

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
        hspace=0.12, wspace=0.25, top=fs.top(10.5, 1.9), bottom=0.06, left=0.1, right=0.98,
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
                       linewidth=WIDTHS[model], label=fs.label(model, r))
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
        stiff.set_title(f"{sc}: {fs.scenario_title(sc)}", fontsize="medium", pad=30)
        stiff.set_ylabel("contact stiffness -dFz/du_t (MN/m)")
        force.set_ylabel("contact force Fz (kN)")
        sep.set_yticks(range(len(runs)), ticks, fontsize="small")
        sep.set_ylim(-0.6, len(runs) - 0.4)
        sep.set_xlabel("time t (s)")
        for ax in (stiff, force, sep):
            ax.grid(True, alpha=0.3)
        fs.span_axis(stiff, any_run)
        force.legend(loc="upper right", fontsize="x-small")
        stiff.legend(loc="center right", fontsize="x-small",
                     handles=stiff.get_legend_handles_labels()[0][-1:])
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fs.header(fig, "Contact stiffness and contact force (compare with the paper's Fig. 11, PT2)\n"
                   "bottom: intervals with no spring in contact (separation), total time in the "
                   "labels", handles[:-1], labels[:-1])
    fs.save(fig, path)
    return ("Vertical contact stiffness -dFz/du_t and contact force Fz of the three tire "
            "models on both pavements (static start); the paper's Fig. 11 shows PT2. The bars "
            "mark separation (no spring in contact), during which force and stiffness are "
            "zero; the labels give the total time separated.")


# ----------------------------------------------------------------- footprint

def fig_footprint(runs: Mapping[str, Results], path: Path, method: str) -> str:
    """Paper Fig. 12: per-spring forces across the footprint, vertical and horizontal."""
    height = 4.6 * max(1, len(runs)) + 1.2
    fig = Figure(figsize=(13, height))
    axes = fig.subplots(len(runs), 2, squeeze=False, gridspec_kw=dict(
        hspace=0.55, wspace=0.2, top=fs.top(height, 1.55), bottom=0.07, left=0.07, right=0.98))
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
    fs.header(fig, "RNMST spring forces across the footprint at three instants "
                   f"(compare with the paper's Fig. 12)\nfrom {source}; springs outside the "
                   "view carry no force")
    fs.save(fig, path)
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
        hspace=0.15, wspace=0.2, top=fs.top(10.5, 1.75), bottom=0.06, left=0.08, right=0.98))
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
        axes[0, j].set_title(f"{sc}: {fs.scenario_title(sc)}\nfirst {shown:g} s", fontsize="medium")
        axes[-1, j].set_xlabel("time t (s)")
    handles, labels = axes[0, 0].get_legend_handles_labels()
    fs.header(fig, "Initial state: static equilibrium (solid) against the paper's unloaded "
                   "start (23), dashed", handles, labels, ncol=6)
    fs.save(fig, path)
    return ("The first second of each run from the static start (solid; MODEL.md section 7) "
            "and from the paper's unloaded start (23), dashed: the vehicle is released with "
            "unstressed springs and drops onto the road. The drop drives the wheel's impact "
            "force and the largest accelerations of the unloaded runs.")
