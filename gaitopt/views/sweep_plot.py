"""Figure of a sweep: speed and heading against the swept parameters."""

from __future__ import annotations

import math

import numpy as np

from gaitopt.sweep.grid import PARAMS, unit_of
from gaitopt.sweep.table import SweepResult

_LABELS = {"Am": "Am (deg)", "Om": "Om (deg)", "phim": "φm (deg)", "tp": "tp (s)",
           "F": "F (N)", "C": "C (N s/m)", "theta_b0": "θb(0) (deg)"}


def plot_sweep(result: SweepResult, max_lines: int = 6):
    """Figure of a sweep against its first swept parameter.

    One swept parameter (or a zipped sweep): speed (m/s) and heading (deg) against it.
    Two or more: one line per value of the second (the others at their first value), or,
    for a product grid whose second parameter has more than ``max_lines`` values, a heatmap
    of speed with arrows along the heading. Failed points are gaps marked with a cross.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    g = result.grid
    ins = result.inputs
    speed, heading, ok = result.speed, result.heading_deg, result.ok
    swept = g.swept or ("Am",)
    x_name = swept[0]
    fixed = ", ".join(f"{n} {g.values[n][0]:g} {unit_of(n)}" for n in PARAMS if n not in swept)
    fixed = fixed.replace("theta_b0", "θb(0)").replace("phim", "φm")
    fig = Figure(figsize=(7.5, 5.8), layout="constrained")
    title = f"sweep of {len(result)} gaits, {result.steps} steps"
    if len(swept) >= 2 and not g.zip and len(g.values[swept[1]]) > max_lines:
        y_name = swept[1]
        rest = np.ones(len(result), dtype=bool)
        for n in swept[2:]:
            rest &= ins[n] == g.values[n][0]
        xu, yu = np.unique(g.values[x_name]), np.unique(g.values[y_name])
        ix, iy = np.searchsorted(xu, ins[x_name]), np.searchsorted(yu, ins[y_name])
        S = np.full((len(yu), len(xu)), np.nan)
        H = np.full_like(S, np.nan)
        S[iy[rest], ix[rest]] = np.where(ok[rest], speed[rest], np.nan)
        H[iy[rest], ix[rest]] = np.where(ok[rest], heading[rest], np.nan)
        ax = fig.add_subplot()
        ax.set_facecolor("0.8")
        mesh = ax.pcolormesh(xu, yu, S, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="speed (m/s)")
        X, Y = np.meshgrid(xu, yu)
        step = max(1, int(math.ceil(max(len(xu), len(yu)) / 25)))
        sl = (slice(None, None, step), slice(None, None, step))
        hr = np.radians(H[sl])
        ax.quiver(X[sl], Y[sl], np.cos(hr), np.sin(hr), color="white", pivot="middle",
                  scale=1.2 * max(len(xu), len(yu)) / step, width=0.004)
        ax.set_xlabel(_LABELS[x_name])
        ax.set_ylabel(_LABELS[y_name])
        ax.set_title(title + "\nspeed (colour), heading (arrows; up = 90 deg)"
                     + ("; grey: failed" if (~ok[rest]).any() else "")
                     + (f"\n{fixed}" if fixed else ""), fontsize=9)
        return fig
    ax_s, ax_h = fig.subplots(2, 1, sharex=True)
    groups: list[tuple[str | None, np.ndarray]]  # (legend label, points of the line)
    if len(swept) >= 2 and not g.zip:
        rest = np.ones(len(result), dtype=bool)
        for n in swept[2:]:
            rest &= ins[n] == g.values[n][0]
        groups = [(f"{_LABELS[swept[1]].split(' (')[0]} = {v:g} {unit_of(swept[1])}",
                   rest & (ins[swept[1]] == v)) for v in g.values[swept[1]][:max_lines]]
        if len(swept) > 2:
            fixed = ", ".join([fixed] if fixed else []
                              + [f"{n} {g.values[n][0]:g} {unit_of(n)}" for n in swept[2:]])
    else:
        label = " + ".join(swept) + " zipped" if g.zip and len(swept) > 1 else None
        groups = [(label, np.ones(len(result), dtype=bool))]
    for label, sel in groups:
        order = np.argsort(ins[x_name][sel], kind="stable")
        x = ins[x_name][sel][order]
        good = ok[sel][order]
        s = np.where(good, speed[sel][order], np.nan)
        h = np.where(good, heading[sel][order], np.nan)
        line, = ax_s.plot(x, s, marker="o", ms=3, label=label)
        ax_h.plot(x, h, marker="o", ms=3, color=line.get_color())
        if (~good).any():
            ax_s.plot(x[~good], np.zeros((~good).sum()), "x", color=line.get_color(), ms=7)
    ax_s.set_ylabel("speed (m/s)")
    ax_h.set_ylabel("heading (deg; 90 = up)")
    ax_h.set_xlabel(_LABELS[x_name] + (" (zipped: " + ", ".join(
        f"{n} {g.values[n][0]:g}..{g.values[n][-1]:g} {unit_of(n)}" for n in swept[1:]) + ")"
        if g.zip and len(swept) > 1 else ""))
    ax_s.grid(alpha=0.3)
    ax_h.grid(alpha=0.3)
    if any(lbl for lbl, _ in groups):
        ax_s.legend(fontsize=8)
    ax_s.set_title(title + ("; x at 0: failed" if not ok.all() else "")
                   + (f"\n{fixed}" if fixed else ""), fontsize=9)
    return fig
