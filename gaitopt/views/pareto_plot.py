"""Figure of a Pareto front: the objective against speed for both gait families."""

from __future__ import annotations

import numpy as np

from gaitopt.optim.pareto import ParetoResult

_UNIT = {"energy": ("electrical energy per metre (J/m)", "J/m"),
         "wall-force": ("peak wall force on the attached hand (N)", "N")}


def plot_pareto(front: ParetoResult):
    """The front: the objective's figure of the sinusoidal and the free-form gaits against the
    target speed (m/s), and the free-form gain over the sinusoid (%); failed points are gaps.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    label, unit = _UNIT[front.objective]
    fig = Figure(figsize=(7.0, 6.2), layout="constrained")
    ax, ax2 = fig.subplots(2, 1, sharex=True, height_ratios=(2, 1))
    sin, ffv = front.values("sinusoid"), front.values("free-form")
    v = np.array([p.speed for p in front.family("sinusoid")])
    ax.plot(v, sin, "o-", color="tab:blue", label="best sinusoid")
    ax.plot(v, ffv, "s-", color="tab:red",
            label=f"free-form ({front.harmonics} harmonics)")
    ax.set_ylabel(label)
    ax.grid(True, alpha=0.3)
    ax.legend(fontsize=9)
    regen = ", regen" if front.regen else ""
    ax.set_title(f"Pareto front, heading {front.heading_deg:g} deg ({front.objective}{regen}): "
                 f"least {unit} at each speed,\nevery hardware limit held; "
                 f"{front.wall_time_s:.0f} s for {len(v)} speeds x 2 families", fontsize=10)
    with np.errstate(invalid="ignore", divide="ignore"):
        gain = 100 * (sin - ffv) / sin
    ax2.bar(v, gain, width=0.6 * (np.min(np.diff(v)) if len(v) > 1 else 0.01),
            color="tab:red", alpha=0.7)
    ax2.axhline(0, color="k", lw=0.8)
    ax2.set_ylabel("free-form saving (%)")
    ax2.set_xlabel("target speed along the heading (m/s)")
    ax2.grid(True, alpha=0.3)
    return fig


__all__ = ["plot_pareto"]
