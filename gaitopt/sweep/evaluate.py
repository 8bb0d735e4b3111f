"""Evaluating sweep points: many forward simulations in one compiled, threaded call.

Every point is one forward simulation from rest (:func:`gaitopt.simulate`'s compiled RK4
Function, evaluated many columns at a time with CasADi's ``map`` in threads) and its steady
velocity (:func:`gaitopt.simulation.steady_velocity`). A point that cannot be simulated
(input outside the model, such as a degenerate sprawl range, or a diverged integration) gets
the reason instead of a velocity, never an exception. :func:`evaluate_block` is the whole
computation of a chunk, run locally or on a dask worker.
"""

from __future__ import annotations

import math
import os
import threading

import numpy as np

from gaitopt import model

from gaitopt.model import stance
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.sweep.grid import PARAMS

_DEG = math.pi / 180
_DIVERGED = ("integration failed in step {k} (t = {t0:.3f}..{t1:.3f} s): non-finite state, "
             "the motion diverged (fixed-step RK4 on stiff settings: try method 'cvodes')")


def default_threads() -> int:
    """Threads per compiled call: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


_build_lock = threading.Lock()
_local = threading.local()


def _batch_caller(steps: int, n: int, threads: int):
    """NumpyCaller of the simulation mapped over n columns (one per thread: not shareable)."""
    from gaitopt.model.codegen import NumpyCaller
    from gaitopt.simulation import simulator

    cache = getattr(_local, "callers", None)
    if cache is None:
        cache = _local.callers = {}
    key = (steps, n, threads)
    if key not in cache:
        if len(cache) > 16:
            cache.clear()
        with _build_lock:  # building CasADi Functions is not thread-safe
            fun = simulator(steps)
            mapped = fun.map(n, "thread", threads) if threads > 1 and n > 1 else fun.map(n)
            cache[key] = NumpyCaller(mapped)
    return cache[key]


def _check_points(block: np.ndarray, robot: RobotParams) -> list[str]:
    """The reason each point cannot be simulated ('' when it can), as simulate would say."""
    Am, Om, phim, tp, F, C, thb0 = block
    lo, hi = robot.sprawl_geometry_limits
    bad = ((Am < 0) | (tp <= 0) | (F < 0) | (C < 0) | ~(np.abs(thb0) < 90)
           | ~((lo < Om * _DEG - Am * _DEG) & (Om * _DEG + Am * _DEG < hi)))
    reasons = [""] * block.shape[1]
    for i in np.flatnonzero(bad):
        a, o, ph, t, f, c, th = (float(v) for v in block[:, i])
        try:
            for name, v, unit in (("F", f, "N"), ("C", c, "N s/m")):
                if v < 0:
                    raise InputError(f"{name} = {v:g} {unit} must be >= 0 {unit}")
            if not abs(th) < 90:
                raise InputError(f"theta_b0 = {th:g} deg must be in (-90, 90) deg")
            Gait.from_degrees(a, o, ph, t).check_geometry(robot)
            reasons[i] = "invalid input"  # not reached: the checks above are simulate's
        except InputError as exc:
            reasons[i] = str(exc)
    return reasons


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
        Why each point failed, '' where it succeeded.
    """
    from gaitopt.simulation import steady_velocity

    block = np.asarray(block, dtype=float).reshape(len(PARAMS), -1)
    n = block.shape[1]
    reasons = _check_points(block, robot)
    velocity = np.full((n, 2), np.nan)
    ok = np.array([not r for r in reasons], dtype=bool)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return velocity, reasons
    sub = block[:, idx]
    P = np.empty((model.N_PARAM, len(idx)))
    for j, name in enumerate(model.GAIT_NAMES):
        P[j] = sub[j] * _DEG if name != "tp" else sub[j]
    for j, name in enumerate(model.PHYS_NAMES, start=len(model.GAIT_NAMES)):
        P[j] = sub[4] if name == "F" else sub[5] if name == "C" else float(getattr(robot, name))
    thb0 = sub[6] * _DEG
    try:
        X, com, thb, fh = _batch_caller(steps, len(idx), threads)(P, thb0[None, :])
    except RuntimeError:  # never seen with compiled RK4; fall back to one point at a time
        return _evaluate_one_by_one(idx, P, thb0, steps, velocity, reasons)
    k, per = len(idx), stance.DEFAULT_SAMPLES + 1
    good = np.isfinite(X).all(axis=0) & np.isfinite(com).all(axis=0) & np.isfinite(thb[0])
    bad_step = ~good.reshape(k, steps, per).all(axis=2)
    bad_step |= ~np.isfinite(fh).all(axis=0).reshape(k, steps + 1)[:, 1:]
    feet = fh.reshape(2, k, steps + 1).transpose(2, 1, 0)  # (steps + 1, k, 2)
    v, _ = steady_velocity(feet, sub[3][:, None])
    failed = bad_step.any(axis=1)
    v[failed] = np.nan
    velocity[idx] = v
    for j in np.flatnonzero(failed):
        done, tp = int(np.argmax(bad_step[j])), float(sub[3, j])
        reasons[idx[j]] = _DIVERGED.format(k=done + 1, t0=done * tp / 2, t1=(done + 1) * tp / 2)
    return velocity, reasons


def _evaluate_one_by_one(idx: np.ndarray, P: np.ndarray, thb0: np.ndarray, steps: int,
                         velocity: np.ndarray, reasons: list[str]) -> tuple[np.ndarray, list[str]]:
    from gaitopt.simulation import steady_velocity

    one = _batch_caller(steps, 1, 1)
    for j, i in enumerate(idx):
        try:
            X, com, thb, fh = one(P[:, j], thb0[j])
        except RuntimeError as exc:
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            reasons[i] = f"integrator failed: {lines[-1] if lines else type(exc).__name__}"
            continue
        if not (np.isfinite(X).all() and np.isfinite(com).all() and np.isfinite(thb).all()
                and np.isfinite(fh).all()):
            reasons[i] = "integration failed: non-finite state, the motion diverged"
            continue
        velocity[i] = steady_velocity(fh.T, float(P[3, j]))[0]
    return velocity, reasons
