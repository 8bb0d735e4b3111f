"""Synthetic recorded climbs for the calibration tests, made by the independent scipy model.

The recordings are what a camera would give: the COM of ``tests/scipy_model.py`` (not
gaitopt's integrator or interpolation) sampled at a fixed rate on the recording's clock,
with the robot hanging at rest before the gait starts, in a shifted (and optionally rotated)
frame, with Gaussian noise.
"""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import scipy_model as sm

from gaitopt.core.robot import load_robot

#: The "true" resistance of the synthetic robot: not the robot file's 2.5 N and 17.5 N s/m.
TRUE_F, TRUE_C = 3.5, 22.0
NOISE = 0.003  # m, standard deviation per coordinate
RATE = 30.0  # Hz
OFFSET = 1.2345  # s: not a multiple of the 1/30 s sample period
ORIGIN = (0.412, 1.735)  # m


def phys(**over: float) -> dict[str, float]:
    """The robot file's physical parameters with the true resistance (and overrides)."""
    rob = load_robot()
    d = {k: getattr(rob, k) for k in sm.PHYS_NAMES}
    d.update(F=TRUE_F, C=TRUE_C)
    d.update(over)
    return d


def recording(gait_deg: tuple[float, float, float, float], gait_steps: float,
              offset: float = OFFSET, origin: tuple[float, float] = ORIGIN,
              noise: float = NOISE, seed: int = 0, rotation_deg: float = 0.0,
              rate: float = RATE, **over: float) -> tuple[np.ndarray, np.ndarray]:
    """(t s, xy m) of a recording from t = 0 that spans ``offset`` + ``gait_steps`` steps."""
    Am, Om, phim, tp = sm.gait_from_degrees(*gait_deg)
    t = np.arange(int(math.floor((offset + gait_steps * tp / 2) * rate)) + 1) / rate
    com = sm.com_at(Am, Om, phim, tp, phys(**over), t - offset)
    a = math.radians(rotation_deg)
    R = np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])
    xy = np.asarray(origin) + com @ R.T
    return t, xy + np.random.default_rng(seed).normal(0.0, noise, xy.shape)


def write_csv(path: Path, t: np.ndarray, xy: np.ndarray) -> Path:
    """Write a recording CSV (t,x,y) with full precision."""
    path.write_text("t,x,y\n" + "".join(f"{float(a)!r},{float(b)!r},{float(c)!r}\n"
                                      for a, (b, c) in zip(t, xy)))
    return path
