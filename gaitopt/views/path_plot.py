"""The path of a schedule or a plan on the wall: COM, footholds, legs, waypoints, obstacles."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.patches import Circle, Rectangle

from gaitopt.sim.results import ScheduleResult

from .plotting import LEFT_COLOR, RIGHT_COLOR, draw_body, label_wall, wall_axes
from .report import signed_pair

LEG_COLORS = ("tab:green", "tab:orange", "tab:purple", "tab:brown", "tab:cyan", "tab:olive",
              "tab:pink")


def plot_path(result: ScheduleResult, ax: Axes | None = None, *, title: str | None = None,
              waypoints: Sequence[Sequence[float] | np.ndarray] = (),
              goal: Sequence[float] | np.ndarray | None = None,
              tol: float | None = None, obstacles: Sequence[Sequence[float]] = (),
              overlays: Sequence[dict[str, Any]] = (), bodies: bool = True) -> Figure:
    """Draw a simulated schedule on the wall (x across, y up, m).

    Parameters
    ----------
    result : ScheduleResult
        The simulated schedule (:func:`gaitopt.sim.schedule.simulate_schedule`).
    ax : matplotlib Axes, optional
        Axes to draw into; a new figure when omitted.
    title : str, optional
        Axes title; default: strides, time and final foothold.
    waypoints, goal : points (m), optional
        Drawn with a circle of radius ``tol`` (m) around each.
    obstacles : sequence of (x0, y0, x1, y1), m
        Rectangles to draw (hatched).
    overlays : sequence of dict
        Further paths, each ``{"footholds": (k, 2), "com": (n, 2) (optional), "label": str,
        "color": str}`` (e.g. closed-loop runs).
    bodies : bool
        Draw the body and arms at the start of every leg and at the end.

    Returns
    -------
    matplotlib.figure.Figure
    """
    fig, ax = wall_axes(ax, (7.0, 7.6))
    per = len(result.t) // max(1, result.strides)
    seen: set[str] = set()
    for k in range(result.strides):
        sl = slice(k * per, (k + 1) * per)
        trans = bool(result.stride_transition[k])
        leg = int(result.stride_legs[k])
        label = "transition strides" if trans else f"leg {leg + 1}"
        ax.plot(result.com[sl, 0], result.com[sl, 1],
                color="0.45" if trans else LEG_COLORS[leg % len(LEG_COLORS)],
                ls="--" if trans else "-", lw=1.3, zorder=4,
                label=None if label in seen else f"COM, {label}")
        seen.add(label)
    fh = result.footholds
    ax.plot(fh[0::2, 0], fh[0::2, 1], "o", color=LEFT_COLOR, ms=4, zorder=5,
            label="left-hand footholds")
    ax.plot(fh[1::2, 0], fh[1::2, 1], "s", color=RIGHT_COLOR, ms=3.5, zorder=5,
            label="right-hand footholds")
    ax.plot(fh[0::2, 0], fh[0::2, 1], color=LEFT_COLOR, lw=0.7, alpha=0.6, zorder=3)
    ax.plot(*fh[0], "P", color="k", ms=9, zorder=6, label="start (first left foothold)")
    for ov in overlays:
        f = np.asarray(ov["footholds"])
        color = ov.get("color", "k")
        if ov.get("com") is not None:
            c = np.asarray(ov["com"])
            ax.plot(c[:, 0], c[:, 1], color=color, lw=0.8, alpha=0.7, zorder=3)
        ax.plot(f[0::2, 0], f[0::2, 1], ".-", color=color, lw=1.0, ms=4, zorder=5,
                label=ov.get("label"))
        ax.plot(*f[-1], "X", color=color, ms=9, zorder=6)
    for i, w in enumerate(waypoints):
        ax.plot(*w, "^", color="tab:blue", ms=9, zorder=6,
                label="waypoints" if i == 0 else None)
        if tol:
            ax.add_patch(Circle((w[0], w[1]), tol, fill=False, color="tab:blue", ls=":",
                                zorder=2))
    if goal is not None:
        ax.plot(*goal, "*", color="gold", mec="k", ms=15, zorder=7, label="goal")
        if tol:
            ax.add_patch(Circle((goal[0], goal[1]), tol, fill=False, color="k", ls=":", zorder=2,
                                label=f"tolerance {tol * 100:g} cm"))
    for j, (x0, y0, x1, y1) in enumerate(obstacles):
        ax.add_patch(Rectangle((min(x0, x1), min(y0, y1)), abs(x1 - x0), abs(y1 - y0),
                               facecolor="0.8", edgecolor="0.2", hatch="//", zorder=1,
                               label="obstacle" if j == 0 else None))
    if bodies and result.robot is not None and len(result.t):
        arms = result.arm_state()
        starts = [0] + [int(i) * per for i in np.flatnonzero(np.diff(result.stride_legs)) + 1]
        for i in sorted(set(starts + [len(result.t) - 1])):
            draw_body(ax, result.com[i], result.theta_b[i], arms["uL"][i], arms["uR"][i],
                      arms["thm"][i], result, int(result.hand[i]), alpha=0.5)
    label_wall(ax)
    ax.legend(loc="best", fontsize=7)
    if title is None:
        title = (f"{result.strides} strides ({int(result.stride_transition.sum())} transition), "
                 f"{result.time_s:.2f} s; final foothold {signed_pair(result.final_foothold)} m")
    ax.set_title(title, fontsize=10)
    return fig
