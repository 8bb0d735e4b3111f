"""Simulating a free-form gait: the stride core with the free-form motion's stride.

A free-form gait (:class:`gaitopt.core.freeform.FreeFormGait`) is a
:class:`FreeFormProfile` for the one stride loop (:func:`gaitopt.sim.core.run_strides`):
the compiled start and stride of :func:`gaitopt.model.freeform.stride_functions`, with the
coefficients zero-padded to :data:`gaitopt.core.freeform.K_MAX` harmonics so that one
compiled library serves every K. :func:`simulate_gait` simulates a gait of either family.
"""

from __future__ import annotations

import math
import threading
from functools import cache
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.freeform import K_MAX, FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.model import freeform as ff
from gaitopt.model import stance
from gaitopt.model.codegen import NumpyCaller, compiled_library
from gaitopt.model.params import param_vector
from gaitopt.sim.core import MAX_STEPS, Piece, run_strides
from gaitopt.sim.results import SimResult
from gaitopt.sim.sinusoid import assemble_result, simulate

__all__ = ["FreeFormProfile", "freeform_params", "freeform_unit", "simulate_freeform",
           "simulate_gait"]

_local = threading.local()
_lock = threading.Lock()


@cache
def freeform_unit(samples: int = stance.DEFAULT_SAMPLES, substeps: int = stance.DEFAULT_SUBSTEPS,
                  use_compiled: bool = True, slip: bool = False) -> tuple[Any, Any]:
    """The free-form start and stride Functions (K_MAX harmonics), compiled to C for the
    default sampling (cached on disk), else evaluated by CasADi."""
    start, stride = ff.stride_functions(samples, substeps, K_MAX, slip)
    default = (samples, substeps) == (stance.DEFAULT_SAMPLES, stance.DEFAULT_SUBSTEPS)
    if use_compiled and default:
        name = f"freeform_{'slip_' if slip else ''}rk4_{samples}x{substeps}_{K_MAX}"
        start, stride = compiled_library(name, [start, stride])
    return start, stride


def freeform_params(gait: FreeFormGait, robot: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """(p, h) of a free-form gait: the model's parameter vector (tp, Om and the robot's
    physical entries; Am = 0, phim = pi unused) and the shape vector padded to K_MAX."""
    p = param_vector(Gait(0.0, gait.Om, math.pi, gait.tp), robot)
    return p, gait.shape(K_MAX)


class FreeFormProfile:
    """A free-form gait's strides as an actuation profile of one climb (a
    :class:`gaitopt.sim.core.StrideProfile`); the motion has period tp, so every stride is
    the same compiled function of its state and foothold, with the time-only tables of
    :meth:`begin`."""

    n = 1
    hint = " (fixed-step RK4 on stiff settings)"

    def __init__(self, gait: FreeFormGait, robot: RobotParams, samples: int, substeps: int,
                 use_compiled: bool = True, slip: bool = False) -> None:
        key = (samples, substeps, use_compiled, slip)
        calls = getattr(_local, "calls", None)
        if calls is None:
            calls = _local.calls = {}
        if key not in calls:
            with _lock:  # building CasADi Functions is not thread-safe
                start, stride = freeform_unit(samples, substeps, use_compiled, slip)
                calls[key] = (NumpyCaller(start), NumpyCaller(stride))
        self._start, self._stride = calls[key]
        self.p, self.h = freeform_params(gait, robot)
        self.per = samples + 1
        self.claw = (robot.claw_catch_speed, robot.claw_slip_time) if slip else None
        self._tables: list[np.ndarray] = []
        self._durations = np.full((1, 2), gait.tp / 2)

    def begin(self, theta_b0: float) -> np.ndarray:
        """The time-only tables once, and the initial left-stance state at rest (1, 2)."""
        out = self._start(self.p, self.h, theta_b0)
        self._tables = out[1:]
        return np.ravel(out[0])[None, :]

    def durations(self, j: int) -> np.ndarray:
        """Both steps last tp / 2, s (1, 2)."""
        return self._durations

    def stride(self, j: int, x: np.ndarray, hand: np.ndarray, steps: int = 2) -> Piece:
        """One compiled stride from the left-stance state x (1, 2) and foothold hand (1, 2)."""
        args = [x[0], hand[0], self.p, self.h, *self._tables]
        if self.claw is not None:
            args.append(np.array(self.claw))
        out = self._stride(*args)
        X, com, thb, x2, feet = out[:5]
        per = self.per
        steps_out = {"X": X.T.reshape(1, 2, per, 2), "com": com.T.reshape(1, 2, per, 2),
                     "thb": np.ravel(thb).reshape(1, 2, per)}
        if self.claw is not None:
            steps_out["slip"] = out[5].T.reshape(1, 2, 2)
        return Piece(x=np.ravel(x2)[None, :], hand=feet[:, 1][None, :], feet=feet.T[None],
                     steps=steps_out)


def simulate_freeform(gait: FreeFormGait, robot: RobotParams | None = None, steps: int = 8,
                      theta_b0: float = 0.0, samples: int = stance.DEFAULT_SAMPLES,
                      substeps: int = stance.DEFAULT_SUBSTEPS, use_compiled: bool = True,
                      claw_slip: bool = False) -> SimResult:
    """Simulate a free-form gait from rest, left hand attached at the origin (section 7).

    Parameters and result as :func:`gaitopt.sim.sinusoid.simulate` (RK4 only); the result's
    ``gait`` is the free-form gait.

    Raises
    ------
    InputError
        A bad argument (the message names it).
    """
    robot = load_robot() if robot is None else robot
    if not isinstance(gait, FreeFormGait):
        raise InputError(f"gait must be a FreeFormGait, got {type(gait).__name__}")
    for name, v, hi in (("steps", steps, MAX_STEPS), ("samples", samples, 10_000),
                        ("substeps", substeps, 10_000)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= hi:
            raise InputError(f"{name} must be an integer in 1..{hi}, got {v!r}")
    if isinstance(theta_b0, bool) or not isinstance(theta_b0, (int, float, np.floating)) \
            or not (math.isfinite(theta_b0) and abs(theta_b0) < math.pi / 2):
        raise InputError(f"theta_b0 = {theta_b0!r} rad must be a finite angle in (-pi/2, pi/2)")
    gait.check_model_range()
    gait.check_geometry(robot)
    prof = FreeFormProfile(gait, robot, samples, substeps, use_compiled, claw_slip)
    x0 = prof.begin(float(theta_b0))
    record = ("X", "com", "thb") + (("slip",) if claw_slip else ())
    run = run_strides(prof, x0, np.zeros((1, 2)), steps, record)
    return assemble_result(gait, robot, steps, float(theta_b0), samples, run)


def simulate_gait(gait: Gait | FreeFormGait, robot: RobotParams | None = None, steps: int = 8,
                  theta_b0: float = 0.0, method: str = "rk4",
                  samples: int = stance.DEFAULT_SAMPLES,
                  substeps: int = stance.DEFAULT_SUBSTEPS, use_compiled: bool = True,
                  claw_slip: bool = False) -> SimResult:
    """Simulate a gait of either family (:func:`gaitopt.sim.sinusoid.simulate` or
    :func:`simulate_freeform`; a free-form gait runs the RK4 only)."""
    if isinstance(gait, FreeFormGait):
        if method != "rk4":
            raise InputError("a free-form gait runs the compiled RK4; --method cvodes applies "
                             "to sinusoidal gaits only")
        return simulate_freeform(gait, robot, steps, theta_b0, samples, substeps, use_compiled,
                                 claw_slip)
    return simulate(gait, robot, steps, theta_b0, method, samples, substeps, use_compiled,
                    claw_slip)
