"""Figures of a climb: COM trajectory, footholds and the body drawn at a few instants."""

from __future__ import annotations

from typing import Literal

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Polygon

from gaitopt import model
from gaitopt.core.freeform import FreeFormGait
from gaitopt.sim.results import ScheduleResult, SimResult
from gaitopt.sim.sinusoid import arm_state
from gaitopt.views.report import result_robot, signed_pair

LEFT_COLOR = "tab:blue"
RIGHT_COLOR = "tab:red"


def draw_body(ax: Axes, com: np.ndarray, theta_b: float, u_left: float, u_right: float,
              theta_m: float, result: SimResult | ScheduleResult, attached: int,
              alpha: float = 1.0) -> None:
    """Draw the body rectangle and both arms at one instant (world frame, m).

    The geometry is :func:`gaitopt.model.kinematics.body_pose` (section 3); the attached arm
    is drawn solid, the swinging one dashed.
    """
    pose = model.body_pose(result_robot(result), com, theta_b, u_left, u_right, theta_m)
    ax.add_patch(Polygon(pose["corners"], closed=True, facecolor="0.85", edgecolor="0.3",
                         alpha=alpha, zorder=2))
    for j, (side, color) in enumerate(((model.LEFT, LEFT_COLOR), (model.RIGHT, RIGHT_COLOR))):
        pts = np.array([pose["shoulders"][j], pose["hands"][j]])
        ax.plot(pts[:, 0], pts[:, 1], color=color, lw=2.5 if side == attached else 1.2,
                ls="-" if side == attached else "--", alpha=alpha, zorder=3)


def wall_axes(ax: Axes | None, figsize: tuple[float, float]) -> tuple[Figure, Axes]:
    """The figure and axes to draw a climb into: ``ax`` and its (root) figure, or a new
    figure of ``figsize`` (inches) with one axes."""
    if ax is not None:
        fig = ax.figure
        return (fig if isinstance(fig, Figure) else fig.figure), ax  # a subfigure's root
    fig = Figure(figsize=figsize, layout="constrained")
    return fig, fig.add_subplot()


def label_wall(ax: Axes, adjustable: Literal["box", "datalim"] = "datalim") -> None:
    """The wall's frame on ``ax``: equal scales, x across and y up the wall (m), a grid."""
    ax.set_aspect("equal", adjustable=adjustable)
    ax.set_xlabel("x, across the wall (m)")
    ax.set_ylabel("y, up the wall (m)")
    ax.grid(True, lw=0.4, alpha=0.5)


def plot_climb(result: SimResult, ax: Axes | None = None, bodies: int = 4,
               title: str | None = None) -> Figure:
    """COM trajectory with footholds and the body at a few instants (cf. the paper's Figs. 8-10).

    Parameters
    ----------
    result : SimResult
        A simulation.
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure is made when omitted.
    bodies : int
        Number of instants (spread over the run) at which the body and arms are drawn.
    title : str, optional
        Axes title; default: the gait and its steady velocity.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = wall_axes(ax, (6.4, 7.2))
    ax.plot(result.com[:, 0], result.com[:, 1], color="k", lw=1.2, label="COM", zorder=4)
    fh = result.footholds
    ax.plot(fh[0::2, 0], fh[0::2, 1], "o", color=LEFT_COLOR, ms=7, label="left-hand footholds",
            zorder=5)
    ax.plot(fh[1::2, 0], fh[1::2, 1], "s", color=RIGHT_COLOR, ms=7,
            label="right-hand footholds", zorder=5)
    for i, xy in enumerate(fh):
        ax.annotate(str(i), xy, textcoords="offset points", xytext=(5, 4), fontsize=7, color="0.3")
    if bodies > 0 and len(result.t):
        idx = np.unique(np.linspace(0, len(result.t) - 1, bodies).round().astype(int))
        arms = arm_state(result, result.t[idx])
        for j, i in enumerate(idx):
            draw_body(ax, result.com[i], result.theta_b[i], arms["uL"][j], arms["uR"][j],
                      arms["thm"][j], result, int(result.hand[i]), alpha=0.55)
    label_wall(ax)
    ax.legend(loc="best", fontsize=8)
    if title is None and isinstance(result.gait, FreeFormGait):
        title = f"{result.gait.label()}: {result.steps} steps"
        if result.success:
            title += (f"\nv = {signed_pair(result.velocity)} m/s, "
                      f"heading {result.heading_deg:.1f}°")
    if title is None:
        gd = result.gait.degrees()
        title = (f"Am {gd['Am']:g}°, Om {gd['Om']:g}°, φm {gd['phim']:g}°, tp {gd['tp']:g} s: "
                 f"{result.steps} steps")
        if result.success:
            title += (f"\nv = {signed_pair(result.velocity)} m/s, "
                      f"heading {result.heading_deg:.1f}°")
    ax.set_title(title, fontsize=10)
    return fig


def plot_closed_loop(res) -> Figure:
    """Setpoint against achieved motion and the ideal against the achieved climb.

    Parameters
    ----------
    res : gaitopt.sim.closedloop.ClosedLoopResult

    Returns
    -------
    matplotlib.figure.Figure
        (a) arm lengths, (b) sprawl angle, (c) motor tracking errors over time, (d) COM paths.
    """
    fig = Figure(figsize=(12, 8.5), layout="constrained")
    axs = fig.subplot_mosaic([["u", "com"], ["thm", "com"], ["err", "com"]])
    t = res.t
    t0 = res.settings.get("gait_start_s", 0.0)
    for i, (name, color) in enumerate((("left", LEFT_COLOR), ("right", RIGHT_COLOR))):
        axs["u"].plot(t, res.u_ref[i] * 1e3, color=color, lw=2.2, alpha=0.35,
                      label=f"{name} setpoint")
        axs["u"].plot(t, res.u[i] * 1e3, color=color, lw=0.9, label=f"{name} achieved")
    axs["u"].set_ylabel("arm length u (mm)")
    axs["thm"].plot(t, np.degrees(res.theta_m_ref), color="tab:green", lw=2.2, alpha=0.35,
                    label="setpoint")
    axs["thm"].plot(t, np.degrees(res.theta_m), color="tab:green", lw=0.9, label="achieved")
    axs["thm"].set_ylabel("sprawl θm (deg)")
    for i, (name, color) in enumerate((("left arm", LEFT_COLOR), ("right arm", RIGHT_COLOR),
                                       ("sprawl", "tab:green"))):
        axs["err"].plot(t, res.phi[i] - res.phi_ref[i], color=color, lw=0.8, label=name)
    axs["err"].set_ylabel("motor tracking error (rad)")
    axs["err"].set_xlabel("time t (s)")
    for key in ("u", "thm", "err"):
        axs[key].axvline(t0, color="0.4", ls=":", lw=1)
        axs[key].grid(True, lw=0.4, alpha=0.5)
        lo, hi = axs[key].get_ylim()
        axs[key].set_ylim(lo, hi + 0.3 * (hi - lo))  # headroom: the legend covers no curve
        axs[key].legend(fontsize=7, ncol=4, loc="upper center")
    axs["u"].set_title(f"ramp until t = {t0:.2f} s (dotted), then the gait", fontsize=9)
    ax = axs["com"]
    ax.plot(res.ideal_com[:, 0], res.ideal_com[:, 1], color="0.6", lw=2.5, alpha=0.6,
            label="ideal (open loop, from upright)")
    ax.plot(res.com[:, 0], res.com[:, 1], color="k", lw=1.0, label="achieved (closed loop)")
    ax.plot(res.footholds[:, 0], res.footholds[:, 1], "o", color="tab:purple", ms=5,
            label="achieved footholds")
    label_wall(ax)
    ax.legend(fontsize=8, loc="best")
    va, vi = res.velocity_achieved, res.velocity_ideal
    ax.set_title(f"velocity ideal {signed_pair(vi, 4)} m/s\n"
                 f"achieved {signed_pair(va, 4)} m/s", fontsize=10)
    opts = res.settings
    if isinstance(res.gait, FreeFormGait):
        what = res.gait.label()
    else:
        gd = res.gait.degrees()
        what = (f"Am {gd['Am']:.3g}°, Om {gd['Om']:.3g}°, φm {gd['phim']:.4g}°, "
                f"tp {gd['tp']:.4g} s")
    backlash = f"; backlash ±{opts['backlash_deg']:g}°" if opts.get("backlash_deg") else ""
    fig.suptitle(f"closed loop at {opts.get('rate_hz', 0):g} Hz: {what}"
                 f"{'; ideal motors' if opts.get('ideal') else ''}{backlash}",
                 fontsize=11)
    return fig
