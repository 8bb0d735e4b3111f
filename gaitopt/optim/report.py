"""What every gait solution reports, nominal or robust (:class:`GaitSolution`,
:class:`RobustSolution`): the gait read from IPOPT's answer, the independent check by a
forward simulation from the upright start, the peak motor speeds and the two grabs."""

from __future__ import annotations

import math
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.optim.limits import RPM
from gaitopt.sim.sinusoid import simulate, steady_velocity


def solved_gait(w: np.ndarray, phim_free: bool) -> Gait:
    """The gait of a solution's decision vector ``w`` (Am, Om, phim rad, tp s).

    With a free phase, phim is wrapped to [0, 2 pi); without a sprawl swing (Am below
    1e-8 rad) the phase has no meaning and is set to the nominal pi.
    """
    gd = dict(zip(model.GAIT_NAMES, (float(v) for v in w)))
    if phim_free:
        gd["phim"] = gd["phim"] % (2 * math.pi)
    if gd["Am"] < 1e-8:
        gd["Am"], gd["phim"] = 0.0, math.pi
    return Gait(**gd)


def verified_velocity(gait: Gait, robot: RobotParams, steps: int) -> np.ndarray:
    """Steady velocity (m/s) of an independent simulation of ``steps`` steps from the upright
    start: the second half of the run, well past the transient; NaN when it fails."""
    res = simulate(gait, robot, steps=steps)
    if not res.success:
        return np.full(2, np.nan)
    half = (steps // 2) & ~1
    return steady_velocity(res.footholds[half - 2:], gait.tp)[0]


def peak_motor_speed_rpm(gait: Gait, robot: RobotParams) -> dict[str, float]:
    """Peak motor-shaft speeds of the gait, rpm (``arm``, ``sprawl``)."""
    peaks = model.peak_motor_speeds(gait.Am, gait.tp, robot.N, robot.Ns)
    return {k: float(v) * RPM for k, v in peaks.items()}


def grab_list(tp: float, rise: Any, speed: Any, hook: Any, robot: RobotParams,
              velocity: np.ndarray | None = None) -> list[dict[str, Any]]:
    """The two grabs of a stride (right hand at tp/2, left at tp) as the solutions list them:
    ``hand``, ``t_s`` (s), ``hook_speed`` (m/s), ``slip_m`` (the slide of the robot file's
    slipping-grab model, m: 0 for an optimised gait, whose grabs hold at once),
    ``rise_speed`` and ``speed`` (m/s), and ``velocity`` (m/s, one column per grab) when
    given."""
    rise, speed, hook = np.ravel(rise), np.ravel(speed), np.ravel(hook)
    slip = model.claw_slip(hook, robot.claw_catch_speed, robot.claw_slip_time)
    out = []
    for k, (hand, t) in enumerate((("R", tp / 2), ("L", tp))):
        g = {"hand": hand, "t_s": t, "hook_speed": float(hook[k]), "slip_m": float(slip[k]),
             "rise_speed": float(rise[k]), "speed": float(speed[k])}
        if velocity is not None:
            g["velocity"] = np.asarray(velocity)[:, k].tolist()
        out.append(g)
    return out
