"""Evaluating sweep points: many forward simulations in one compiled, threaded call.

Every point is one forward simulation from rest by the batch core
(:func:`gaitopt.sim.sinusoid.simulate_batch`, the compiled stride mapped over the chunk's
points in threads) and its steady velocity. A point that cannot be simulated (input outside
the model, such as a degenerate sprawl range, or a diverged integration) gets the reason
instead of a velocity, never an exception. :func:`evaluate_block` is the whole computation of
a chunk, run locally or on a dask worker.
"""

from __future__ import annotations

import math
import os

import numpy as np

from gaitopt.core.results import Status
from gaitopt.core.robot import RobotParams, resistance_problem
from gaitopt.model.params import param_columns
from gaitopt.sim.sinusoid import simulate_batch
from gaitopt.sweep.grid import PARAMS

_DEG = math.pi / 180


def default_threads() -> int:
    """Threads per compiled call: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


def evaluate_block(block: np.ndarray, robot: RobotParams, steps: int = 8,
                   threads: int = 1) -> tuple[np.ndarray, list[str]]:
    """Simulate the points of one chunk: their steady velocities and failure reasons.

    This is the whole computation of a sweep chunk, run locally or on a dask worker.

    Parameters
    ----------
    block : ndarray, shape (7, n)
        Inputs in :data:`PARAMS` order (Am, Om, phim deg; tp s; F N; C N s/m; theta_b0 deg).
    robot : RobotParams
        The robot; its F and C are replaced by each point's.
    steps : int
        Stance phases per simulation.
    threads : int
        Threads of the compiled call (CasADi ``map`` "thread").

    Returns
    -------
    velocity : ndarray, shape (n, 2)
        Steady velocity (vx, vy) in m/s; NaN where the point failed.
    reasons : list of str
        Why each point failed, '' where it succeeded: an input the single-gait commands
        refuse (the same message: F or C outside the robot file's physical range, tp outside
        the model's, a degenerate sprawl range...) or a diverged integration.
    """
    block = np.asarray(block, dtype=float).reshape(len(PARAMS), -1)
    Am, Om, phim, tp, F, C, thb0 = block
    # the resistance's physical range, as for simulate --F/--C and a robot file: a point
    # outside it fails with that reason (simulated, cheaply, at the robot's own F and C)
    why = [resistance_problem("F", f) or resistance_problem("C", c)
           for f, c in zip(F.tolist(), C.tolist())]
    bad = np.array([bool(w) for w in why], dtype=bool)
    F, C = np.where(bad, robot.F, F), np.where(bad, robot.C, C)
    P = param_columns(np.vstack([Am * _DEG, Om * _DEG, phim * _DEG, tp]), robot,
                      {"F": F, "C": C})
    res = simulate_batch(P, thb0 * _DEG, steps=steps, robot=robot, threads=threads)
    velocity = np.where(bad[:, None], np.nan, res.velocity)
    reasons = [w or ("" if s == Status.SUCCESS else m)
               for w, s, m in zip(why, res.statuses, res.messages)]
    return velocity, reasons
