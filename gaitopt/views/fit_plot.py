"""Figure of a calibration: measured and fitted COM paths per run, residuals over time."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from gaitopt.fit.result import FitResult


def plot_fit(result: FitResult) -> Figure:
    """Measured vs fitted COM path of each run (top) and the residuals over time (bottom).

    The top row shows the recorded COM (dots) and the fitted model's path (line) with its
    footholds in the recording's frame; the bottom row the fitted-minus-measured residuals
    in x and y (mm) against the recording's time, with the gait's start (the fitted time
    offset) marked and the band of +-1 RMS residual.

    Parameters
    ----------
    result : FitResult
        A fit (successful or not: a failed one shows its last iterate).

    Returns
    -------
    matplotlib.figure.Figure
    """
    n = max(len(result.runs), 1)
    fig = Figure(figsize=(max(6.4, 4.6 * n), 8.6), layout="constrained")
    gs = fig.add_gridspec(2, n, height_ratios=[2.2, 1])
    vals = ", ".join(f"{k} = {v:.4g} ± {result.stderr[k]:.2g} {result.units[k]}"
                     for k, v in result.params.items())
    fig.suptitle(f"gaitopt fit ({result.method} least squares, {result.status}): RMS residual "
                 f"{1000 * result.rms_residual_m:.2f} mm\n{vals}", fontsize=10)
    for i, r in enumerate(result.runs):
        ax = fig.add_subplot(gs[0, i])
        ax.plot(r.measured[:, 0], r.measured[:, 1], ".", ms=3, color="0.45", label="measured")
        ax.plot(r.path[:, 0], r.path[:, 1], "-", lw=1.2, color="tab:red", label="fitted model")
        ax.plot(r.footholds[:, 0], r.footholds[:, 1], "o", ms=4, mfc="none", color="tab:blue",
                label="fitted footholds")
        ax.set_aspect("equal", adjustable="datalim")
        ax.set_xlabel("x, recording frame (m)")
        ax.set_ylabel("y, recording frame (m)")
        ax.set_title(f"{Path(r.file).name}: start {r.time_offset_s:.3f} s, RMS "
                     f"{1000 * r.rms_residual_m:.2f} mm", fontsize=9)
        ax.grid(True, lw=0.4, alpha=0.5)
        ax.legend(fontsize=7, loc="best")
        ax2 = fig.add_subplot(gs[1, i])
        res = 1000 * r.residual
        ax2.axhspan(-1000 * r.rms_residual_m, 1000 * r.rms_residual_m, color="0.9", lw=0,
                    label="±1 RMS")
        ax2.plot(r.t, res[:, 0], ".-", ms=2, lw=0.6, color="tab:green", label="x")
        if result.method != "lateral":
            ax2.plot(r.t, res[:, 1], ".-", ms=2, lw=0.6, color="tab:purple", label="y")
        ax2.axvline(r.time_offset_s, color="k", lw=0.8, ls="--", label="gait start")
        ax2.set_xlabel("recording time t (s)")
        ax2.set_ylabel("fitted − measured (mm)")
        ax2.grid(True, lw=0.4, alpha=0.5)
        ax2.legend(fontsize=7, loc="upper right", ncols=4)
        lim = max(np.nanmax(np.abs(res[:, :1 if result.method == "lateral" else 2])), 1e-3)
        ax2.set_ylim(-1.3 * lim, 1.6 * lim)
    return fig
