"""The paper's model figures (Ko et al. 2016, Figs. 3, 4, 5, 8, 9, 10), each from one call.

:mod:`gaitopt.views.figures_data` computes the numbers behind each figure; the ``plot_figN``
functions here draw them into a new :class:`matplotlib.figure.Figure`; :func:`make_figure`
does both by name and :func:`write_figure` writes a PNG atomically. The data functions are
re-exported here, so this module is the one place to reach for a figure.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, write_atomic
from gaitopt.core.robot import RobotParams
from gaitopt.views.figures_data import (
    FIG4_CASES,
    FIG5_COMBOS,
    FIG5_TPS,
    FIG10_TP,
    NAMES,
    QUICK_ENV,
    SETTLED_TOL,
    fig3_data,
    fig4_data,
    fig5_data,
    figure_data,
    is_settled,
    lateral_swing,
    quick_mode,
    step_velocity,
    trajectory_data,
)
from gaitopt.views.plotting import plot_climb
from gaitopt.views.report import signed_pair

__all__ = ["FIG4_CASES", "FIG5_COMBOS", "FIG5_TPS", "FIG10_TP", "NAMES", "PLOTTERS", "QUICK_ENV",
           "SETTLED_TOL", "fig3_data", "fig4_data", "fig5_data", "figure_data", "is_settled",
           "lateral_swing", "make_figure", "plot_fig3", "plot_fig4", "plot_fig5",
           "plot_trajectories", "quick_mode", "step_velocity", "trajectory_data", "write_figure"]

def _plot_series(ax, x: np.ndarray, y: np.ndarray, settled: np.ndarray, **kw: Any) -> None:
    kw.setdefault("ls", "-")
    line, = ax.plot(x, y, **kw)
    c = line.get_color()
    ax.plot(x[settled], y[settled], "o", color=c, ms=5)
    ax.plot(x[~settled], y[~settled], "o", mfc="white", color=c, ms=5)


def _open_marker(steps: int) -> Line2D:
    """Legend entry for the open markers of runs that have not settled."""
    return Line2D([], [], ls="", marker="o", color="0.3", mfc="white",
                  label=f"not settled in {steps} steps")


def _log_ticks(ax, x: np.ndarray) -> None:
    """Log x axis with plain-number ticks at about a factor 2 apart spanning ``x``."""
    ax.set_xscale("log")
    lo, hi = float(np.min(x)), float(np.max(x))
    n = max(2, min(6, round(math.log2(hi / lo)) + 1))
    ticks = np.geomspace(lo, hi, n)
    ax.set_xticks(ticks, [f"{t:.3g}" for t in ticks])
    ax.minorticks_off()


def plot_fig3(data: dict[str, Any]) -> Figure:
    """Draw :func:`fig3_data`: speed (top) and swing (bottom) versus F (left) and C (right)."""
    fig = Figure(figsize=(10, 7), layout="constrained")
    axs = fig.subplots(2, 2, sharey="row")
    fit = np.isclose(data["scales"], 1.0)
    cols = (("F", "F_N", "N", "Coulomb friction F", "C", "C_Nsm", "N s/m"),
            ("C", "C_Nsm", "N s/m", "viscous damping C", "F", "F_N", "N"))
    for col, (mode, key, unit, title, other, okey, ounit) in enumerate(cols):
        x = data[key]
        fixed = f"{other} = {data[okey][fit][0]:g} {ounit}" if fit.any() else f"{other} fitted"
        for row, (q, ylabel) in enumerate((("speed", "steady climbing speed (mm/s)"),
                                           ("swing", "lateral swing (mm)"))):
            ax = axs[row, col]
            _plot_series(ax, x, 1e3 * data[mode][q], data[mode]["settled"], color="tab:blue",
                         label=f"{mode} varied, {fixed}")
            _plot_series(ax, x, 1e3 * data["FC"][q], data["FC"]["settled"], color="tab:orange",
                         label="F & C scaled together")
            if fit.any():
                ax.axvline(x[fit][0], color="0.5", ls=":", lw=1)
            _log_ticks(ax, x)
            ax.set_xlabel(f"{mode} ({unit})" + ("  (dotted: fitted value)" if fit.any() else ""))
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", lw=0.4, alpha=0.5)
        axs[0, col].set_title(f"versus {title}")
        h, lab = axs[0, col].get_legend_handles_labels()
        axs[0, col].legend(handles=[hh for hh, ll in zip(h, lab) if not ll.startswith("_")]
                           + [_open_marker(data["steps"])], fontsize=8, loc="lower right")
    fig.suptitle("Fig. 3: resistance against speed and lateral swing (peak-to-peak COM x over the "
                 f"last stride)\nAm = 0°, Om = −5°, φm = 180°, tp = 1 s, upright start, "
                 f"{data['steps']} steps", fontsize=11)
    return fig


def plot_fig4(data: dict[str, Any]) -> Figure:
    """Draw :func:`fig4_data`: vertical step velocity against step, one line per theta_b(0)."""
    cases = data["cases"]
    ncol = 2 if len(cases) > 1 else 1
    nrow = math.ceil(len(cases) / ncol)
    fig = Figure(figsize=(5.2 * ncol, 3.6 * nrow + 0.8), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    th = data["theta_b0_deg"]
    lim = max(abs(th).max(), 1e-9)
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    norm, cmap = Normalize(-lim, lim), colormaps["coolwarm"]
    for ax, case in zip(axs, cases):
        sv = 1e3 * data["step_velocity"][case][:, :, 1]
        steps = np.arange(1, sv.shape[1] + 1)
        for k in range(0, sv.shape[1], 4):  # shade odd strides
            ax.axvspan(k + 0.5, k + 2.5, color="0.93", zorder=0)
        for t, row in zip(th, sv):
            ax.plot(steps, row, "-o", ms=3.5, lw=1.2, color=cmap(norm(t)))
        strides = 1e3 * data["stride_velocity"][case][:, :, 1]
        s1 = np.nanmax(sv[:, 0]) - np.nanmin(sv[:, 0])
        s3 = np.nanmax(strides[:, 2]) - np.nanmin(strides[:, 2])
        ax.text(0.98, 0.03, f"spread over θb(0): step 1 {s1:.1f} mm/s,\nstride 3 {s3:.2g} mm/s",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
                bbox={"fc": "white", "ec": "0.7", "alpha": 0.9})
        ax.set_title(f"Om = {case[0]:g}°, tp = {case[1]:g} s", fontsize=10)
        ax.set_xlabel("step (shaded: strides 1, 3, ...)")
        ax.set_ylabel("step velocity vy (mm/s)")
        ax.set_xticks(steps)
        ax.grid(True, lw=0.4, alpha=0.5)
    for ax in axs[len(cases):]:
        ax.set_visible(False)
    fig.colorbar(ScalarMappable(norm, cmap), ax=list(axs[:len(cases)]),
                 label="initial body orientation θb(0) (deg)")
    fig.suptitle("Fig. 4: convergence from tilted starts (Am = 0, φm = 180°): vertical foothold "
                 "advance per step / (tp/2)", fontsize=11)
    return fig


def plot_fig5(data: dict[str, Any]) -> Figure:
    """Draw :func:`fig5_data`: vx (top) and vy (bottom) versus the scale, one column per tp."""
    tps, combos, x = data["tps"], data["combos"], data["scales"]
    fig = Figure(figsize=(3.6 * len(tps) + 2.2, 6.6), layout="constrained")
    axs = fig.subplots(2, len(tps), sharex=True, sharey="row", squeeze=False)
    colors = {Om: c for Om, c in zip(sorted({c[1] for c in combos}),
                                     ("tab:blue", "tab:orange", "tab:green", "tab:purple"))}
    styles = {Am: s for Am, s in zip(sorted({c[0] for c in combos}), ("-", "--", ":", "-."))}
    for i, tp in enumerate(tps):
        for comp, name in ((0, "vx, across"), (1, "vy, up")):
            ax = axs[comp, i]
            for j, (Am, Om) in enumerate(combos):
                _plot_series(ax, x, 1e3 * data["velocity"][i, j, :, comp],
                             data["settled"][i, j], color=colors[Om], ls=styles[Am],
                             label=f"Am = {Am:g}°, Om = {Om:g}°")
            ax.axhline(0, color="k", lw=0.6)
            ax.axvline(1, color="0.5", ls=":", lw=1)
            _log_ticks(ax, x)
            ax.grid(True, which="both", lw=0.4, alpha=0.5)
            if i == 0:
                ax.set_ylabel(f"steady COM {name} (mm/s)")
        axs[0, i].set_title(f"tp = {tp:g} s", fontsize=10)
        axs[1, i].set_xlabel("resistant force: F & C × fitted")
    h, lab = axs[0, 0].get_legend_handles_labels()
    keep = [(hh, ll) for hh, ll in zip(h, lab) if not ll.startswith("_")]
    keep.append((_open_marker(data["steps"]), f"not settled in {data['steps']} steps"))
    fig.legend(*zip(*keep), loc="outside right center", fontsize=8)
    fig.suptitle(f"Fig. 5: steady COM velocity (φm = 180°, {data['steps']} steps; fitted "
                 f"F = {data['F']:g} N, C = {data['C']:g} N s/m, dotted)", fontsize=11)
    return fig


def plot_trajectories(data: dict[str, Any]) -> Figure:
    """Draw :func:`trajectory_data` with :func:`gaitopt.views.plotting.plot_climb`, shared
    limits."""
    runs = data["runs"]
    pts = np.vstack([np.vstack([r.com, r.footholds]) for _, r in runs])
    span = np.ptp(pts, axis=0) + 0.3  # + room for the bodies drawn around the COM
    n = len(runs)
    aspect = span[1] / span[0]  # height / width of each panel's data
    if aspect < 0.5:  # much wider than tall: panels stacked
        shape, panel = (n, 1), min(9.0, 11.0 / (n * aspect))
        size = (panel + 1.0, n * panel * aspect + 1.6)
    else:
        shape, panel = (1, n), min(14.0 / n, 7.0 / aspect)
        size = (n * panel + 1.0, 0.85 * panel * aspect + 2.4)
    fig = Figure(figsize=size, layout="constrained")
    axs = fig.subplots(*shape, squeeze=False).ravel()
    for ax, (label, res) in zip(axs, runs):
        sub = label
        if res.success:
            sub += f"\nv = {signed_pair(res.velocity)} m/s, heading {res.heading_deg:.0f}°"
        else:
            sub += f"\n{res.message}"
        plot_climb(res, ax=ax, bodies=4, title=sub)
        ax.get_legend().remove()
    lo = np.min([ax.dataLim.min for ax in axs], axis=0)
    hi = np.max([ax.dataLim.max for ax in axs], axis=0)
    pad = 0.03 * (hi - lo).max()
    for ax in axs:
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    handles, labels = axs[0].get_legend_handles_labels()
    handles += [Line2D([], [], color="0.3", lw=2.5), Line2D([], [], color="0.3", lw=1.2, ls="--")]
    labels += ["attached arm (body drawn at four instants)", "swinging arm"]
    fig.legend(handles, labels, loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle(data["title"] + "\nfootholds numbered by step", fontsize=10)
    return fig


PLOTTERS: dict[str, Callable[[dict[str, Any]], Figure]] = {
    "fig3": plot_fig3, "fig4": plot_fig4, "fig5": plot_fig5,
    "fig8": plot_trajectories, "fig9": plot_trajectories, "fig10": plot_trajectories}


def make_figure(name: str, robot: RobotParams | None = None, steps: int = 8,
                quick: bool | None = None) -> Figure:
    """Simulate and draw figure ``name``; see :func:`figure_data` for the arguments."""
    data = figure_data(name, robot, steps, quick)  # raises InputError for an unknown name
    return PLOTTERS[name](data)


def write_figure(name: str, path: str | Path, robot: RobotParams | None = None,
                 steps: int = 8, quick: bool | None = None, dpi: int = 120) -> Path:
    """Make figure ``name`` and write it as a PNG, atomically; returns the path.

    Raises
    ------
    InputError
        For an unknown name, a path not ending in .png or in a missing folder, or bad steps.
    """
    if name not in NAMES:
        raise InputError(f"figure name must be one of {', '.join(NAMES)}, got {name!r}")
    out = check_output_path(path, "output", (".png",))
    fig = make_figure(name, robot, steps, quick)
    # bbox "tight": a panel title wider than its equal-aspect axes (fig9 at tp = 1 s) stays whole
    write_atomic(out, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png", bbox_inches="tight"))
    return out
