"""Figure of gaits' motor profiles over a steady stride: sprawl, arm lengths, motor
voltages and the wall force, several gaits (of either family) on one figure."""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

import numpy as np

from gaitopt.core.robot import RobotParams
from gaitopt.sim.energetics import stride_profiles

_STYLES = ("-", "--", ":", "-.")


def plot_profiles(gaits: Sequence[tuple[str, Any]], robot: RobotParams, title: str = ""):
    """Four panels over one steady stride (time from the stride's start, s): the sprawl
    theta_m (deg), the arm lengths u_L, u_R (mm), the three motors' voltages (V, with the
    limit) and the magnitude of the wall's force on the attached hand (N, with m g).

    Parameters
    ----------
    gaits : sequence of (label, gait)
        The gaits, sinusoidal or free-form (:func:`gaitopt.sim.energetics.stride_profiles`).
    robot : RobotParams
        The robot (limits drawn as grey lines).

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.0, 7.0), layout="constrained")
    axs = fig.subplots(2, 2)
    colors = ("tab:blue", "tab:red", "tab:green", "tab:purple")
    vlim = robot.voltage_margin * robot.voltage_max
    for j, (label, gait) in enumerate(gaits):
        pr = stride_profiles(gait, robot)
        if pr is None:
            continue
        c, t = colors[j % len(colors)], pr["t"]
        axs[0, 0].plot(t, np.degrees(pr["theta_m"]), color=c, label=label)
        axs[0, 1].plot(t, 1e3 * pr["u_L"], color=c, ls="-", label=f"{label}: u_L")
        axs[0, 1].plot(t, 1e3 * pr["u_R"], color=c, ls="--", label=f"{label}: u_R")
        for k, m in enumerate(("L", "R", "S")):
            axs[1, 0].plot(t, pr["V"][k], color=c, ls=_STYLES[k],
                           label=f"{label}: motor {m}")
        axs[1, 1].plot(t, pr["F_mag"], color=c, label=label)
    axs[0, 0].axhline(math.degrees(robot.sprawl_min), color="0.5", lw=0.8, ls=":")
    axs[0, 0].set_ylabel("sprawl θm (deg)")
    axs[0, 1].set_ylabel("arm length (mm)")
    for s in (1, -1):
        axs[1, 0].axhline(s * vlim, color="0.5", lw=0.8, ls=":")
    axs[1, 0].set_ylabel("motor voltage (V)")
    axs[1, 1].axhline(robot.m * robot.g, color="0.5", lw=0.8, ls=":")
    axs[1, 1].set_ylabel("|wall force on the attached hand| (N)")
    for ax in axs.ravel():
        ax.set_xlabel("time from the stride's start (s)")
        ax.grid(True, alpha=0.3)
        ax.legend(fontsize=7)
    if title:
        fig.suptitle(title, fontsize=11)
    return fig


__all__ = ["plot_profiles"]
