"""What a calibration's uncertainty means for a gait: the predicted velocity's error bars.

The steady climbing velocity of a gait on the calibrated robot
(:func:`gaitopt.sim.sinusoid.steady_velocity`: foothold displacement over whole strides after
the first) and its covariance J Sigma J^T, with Sigma the fit's parameter covariance
(standard errors and correlations) and J the exact sensitivity of the velocity to the fitted
parameters (forward AD through the simulation, :class:`gaitopt.fit.predict.Predictor`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.fit.parameters import FIT_PARAMS
from gaitopt.fit.predict import Predictor, gait_inputs
from gaitopt.fit.result import FitResult
from gaitopt.sim.sinusoid import steady_velocity


@dataclass(frozen=True)
class VelocityPrediction:
    """A gait's predicted steady velocity on a calibrated robot, with its uncertainty.

    Attributes
    ----------
    velocity : ndarray, shape (2,)
        (vx, vy), m/s.
    covariance : ndarray, shape (2, 2)
        Its covariance from the fit's parameter uncertainty, (m/s)^2.
    speed, speed_se : float
        norm(v) and its standard error, m/s.
    heading_deg, heading_se_deg : float
        atan2(vy, vx) and its standard error, deg.
    """

    velocity: np.ndarray
    covariance: np.ndarray
    speed: float
    speed_se: float
    heading_deg: float
    heading_se_deg: float


def predicted_velocity(result: FitResult, gait: Gait, steps: int = 8,
                       theta_b0: float = 0.0) -> VelocityPrediction:
    """Steady velocity of ``gait`` on the fit's calibrated robot and its standard errors.

    Parameters
    ----------
    result : FitResult
        A successful fit.
    gait : Gait
        The gait (rad, s).
    steps : int
        Steps simulated from rest (>= 4: the velocity leaves the first stride out).
    theta_b0 : float
        Initial body orientation, rad.

    Raises
    ------
    InputError
        For a failed fit, fewer than 4 steps, or a diverging simulation.
    """
    if not result.success or result.robot is None:
        raise InputError("predicted_velocity needs a successful fit")
    if isinstance(steps, bool) or not isinstance(steps, int) or steps < 4:
        raise InputError(f"steps must be an integer >= 4, got {steps!r}")
    names = list(result.params)
    specs = [FIT_PARAMS[n] for n in names]
    p, shape, k = gait_inputs(gait, result.robot)
    tr = Predictor(steps, tuple(s.attr for s in specs), harmonics=k).simulate(
        p, theta_b0, shape=shape)
    if tr is None:
        raise InputError("the simulation of this gait diverged on the calibrated robot")
    if tr.dfootholds is None:  # the Predictor computes them for its parameters
        raise RuntimeError("the calibrated simulation gave no foothold sensitivities")
    v, _ = steady_velocity(tr.footholds, gait.tp)
    J, _ = steady_velocity(tr.dfootholds, gait.tp)  # linear in the footholds: d v / d params
    J = J * np.array([s.factor for s in specs])  # per file unit
    se = np.array([result.stderr[k] for k in names])
    cov_p = np.asarray(result.correlation) * np.outer(se, se)
    cov = J @ cov_p @ J.T if np.all(np.isfinite(cov_p)) else np.full((2, 2), np.nan)
    speed = float(np.hypot(*v))
    g_speed = v / speed
    g_head = np.array([-v[1], v[0]]) / speed ** 2
    return VelocityPrediction(
        velocity=v, covariance=cov, speed=speed,
        speed_se=float(math.sqrt(max(g_speed @ cov @ g_speed, 0.0))),
        heading_deg=math.degrees(math.atan2(v[1], v[0])),
        heading_se_deg=math.degrees(math.sqrt(max(g_head @ cov @ g_head, 0.0))))
