"""Synthetic recordings made by the model: for demonstrations, benchmarks and checks.

:func:`synthetic_recording` samples the model's COM (from rest at the gait's t = 0) as a
camera would: at a fixed rate on the recording's own clock, starting before the gait
(the robot hangs at rest), in a shifted and optionally rotated frame, with Gaussian noise.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import write_text_atomic
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.fit.predict import Predictor, gait_inputs


def synthetic_recording(gait: Gait | FreeFormGait, robot: RobotParams, duration: float,
                        rate: float = 30.0,
                        time_offset: float = 1.0, origin: tuple[float, float] = (0.0, 0.0),
                        noise: float = 0.003, rotation: float = 0.0, theta_b0: float = 0.0,
                        t_start: float = 0.0, seed: int | None = 0
                        ) -> tuple[np.ndarray, np.ndarray]:
    """COM samples of the model as a camera would record them.

    Parameters
    ----------
    gait, robot : Gait, RobotParams
        The gait and the robot that climbs (its values are the "truth").
    duration : float
        Length of the recording, s.
    rate : float
        Sample rate, Hz.
    time_offset : float
        Recording time at which the gait's t = 0 falls, s.
    origin : tuple of float
        Recording coordinates of the first left-hand foothold, m.
    noise : float
        Standard deviation of the Gaussian noise on each coordinate, m.
    rotation : float
        Camera rotation against the wall, rad.
    theta_b0 : float
        Initial body orientation, rad.
    t_start : float
        Recording time of the first sample, s.
    seed : int or None
        Seed of the noise.

    Returns
    -------
    t : ndarray, shape (n,)
        Sample times, s.
    xy : ndarray, shape (n, 2)
        Recorded COM, m.
    """
    for name, v in (("duration", duration), ("rate", rate)):
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"{name} must be > 0 (s, Hz), got {v!r}")
    t = t_start + np.arange(int(math.floor(duration * rate)) + 1) / rate
    tau = t - time_offset
    steps = max(1, int(math.ceil(tau[-1] / (gait.tp / 2) + 1e-9)) + 1)
    p, shape, k = gait_inputs(gait, robot)
    tr = Predictor(steps, (), harmonics=k).simulate(p, theta_b0, shape=shape)
    if tr is None:
        raise InputError("the model diverged for this gait and robot")
    com = tr.at(tau, sensitivities=False)[0]
    c, s = math.cos(rotation), math.sin(rotation)
    xy = np.asarray(origin) + com @ np.array([[c, -s], [s, c]]).T
    xy = xy + np.random.default_rng(seed).normal(0.0, noise, xy.shape)
    return t, xy


def write_recording(path: str | Path, t: np.ndarray, xy: np.ndarray) -> Path:
    """Write a recording CSV (header ``t,x,y``; s, m) atomically; returns its path."""
    rows = "".join(f"{a:.6f},{b:.6f},{c:.6f}\n" for a, (b, c) in zip(t, xy))
    write_text_atomic(path, "t,x,y\n" + rows)
    return Path(path)
