"""Simulating a schedule: several gaits in sequence, stride by stride from the actual state.

A schedule (:class:`gaitopt.core.schedule.Schedule`) is a :class:`ScheduleProfile` for the
stride core (:func:`gaitopt.sim.core.run_strides`): each ordinary stride is the compiled
stride unit of the one-gait simulation (:func:`gaitopt.sim.sinusoid.simulation_unit`, or
for a free-form leg :func:`gaitopt.sim.freeform.freeform_unit`), which takes any starting
state and foothold; each stride of a transition is the compiled transition stride
(:func:`gaitopt.model.transition.transition_stride` between two sinusoids,
:func:`gaitopt.model.freeform_transition.freeform_transition_stride` when either gait is
free-form). The state and the foothold after a stride start the next one: nothing is reset
to upright between legs.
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
from gaitopt.core.results import Status
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.core.schedule import Leg, Schedule, Stride
from gaitopt.model import LEFT, RIGHT, stance
from gaitopt.model import freeform as ff
from gaitopt.model.codegen import NumpyCaller, compiled_library
from gaitopt.model.freeform_transition import freeform_transition_stride, stride_inputs
from gaitopt.model.kinematics import initial_stance_angle
from gaitopt.model.params import param_vector
from gaitopt.model.transition import (
    is_freeform_pair,
    resolve_schedule,
    stride_parameters,
    stride_starts,
    stride_time,
    transition_stride,
)
from gaitopt.sim.core import Piece, run_strides
from gaitopt.sim.freeform import freeform_params, freeform_unit
from gaitopt.sim.results import ScheduleResult
from gaitopt.sim.sinusoid import simulation_unit

__all__ = ["ScheduleProfile", "freeform_transition_unit", "initial_state", "simulate_schedule",
           "transition_unit"]

SAMPLES = stance.DEFAULT_SAMPLES
SUBSTEPS = stance.DEFAULT_SUBSTEPS

_local = threading.local()
_lock = threading.Lock()


@cache
def transition_unit(samples: int = SAMPLES, substeps: int = SUBSTEPS,
                    use_compiled: bool = True) -> Any:
    """The transition stride Function, compiled to C and cached on disk."""
    fun = transition_stride(samples, substeps)
    if use_compiled:
        fun = compiled_library(f"transition_rk4_{samples}x{substeps}", [fun])[0]
    return fun


@cache
def freeform_transition_unit(samples: int = SAMPLES, substeps: int = SUBSTEPS,
                             use_compiled: bool = True) -> Any:
    """The free-form transition stride Function (K_MAX harmonics), compiled to C and cached
    on disk."""
    fun = freeform_transition_stride(samples, substeps, K_MAX)
    if use_compiled:
        fun = compiled_library(f"freeform_transition_rk4_{samples}x{substeps}_{K_MAX}",
                               [fun])[0]
    return fun


def _freeform_callers(use_compiled: bool) -> dict[str, NumpyCaller]:
    """The free-form stride and transition units, built on first use (a schedule of
    sinusoids never compiles them)."""
    cache_ = getattr(_local, "ff_callers", None)
    if cache_ is None:
        cache_ = _local.ff_callers = {}
    if use_compiled not in cache_:
        with _lock:  # building CasADi Functions is not thread-safe
            start, stride = freeform_unit(SAMPLES, SUBSTEPS, use_compiled)
            cache_[use_compiled] = {"start": NumpyCaller(start), "stride": NumpyCaller(stride),
                                    "transition": NumpyCaller(freeform_transition_unit(
                                        SAMPLES, SUBSTEPS, use_compiled))}
    return cache_[use_compiled]


def _callers(use_compiled: bool) -> dict[str, NumpyCaller]:
    cache_ = getattr(_local, "callers", None)
    if cache_ is None:
        cache_ = _local.callers = {}
    if use_compiled not in cache_:
        with _lock:  # building CasADi Functions is not thread-safe
            start, stride = simulation_unit(SAMPLES, SUBSTEPS, "rk4", use_compiled)
            cache_[use_compiled] = {"start": NumpyCaller(start), "stride": NumpyCaller(stride),
                                    "transition": NumpyCaller(transition_unit(
                                        SAMPLES, SUBSTEPS, use_compiled))}
    return cache_[use_compiled]


class ScheduleProfile:
    """The strides of a resolved schedule as an actuation profile of one climb
    (a :class:`gaitopt.sim.core.StrideProfile`).

    An ordinary stride is the one-gait simulation's compiled stride of its gait's family
    with its time-only tables (computed once per change of gait); a transition stride is the
    compiled transition stride (:func:`gaitopt.model.transition.transition_stride`, or
    :func:`gaitopt.model.freeform_transition.freeform_transition_stride` when either gait
    is free-form), integrated in the stride phase. Besides the stance state, COM and body
    orientation, every stride gives its sample times since the stride's start (``t``).

    Parameters
    ----------
    strides : list of Stride
        The strides, in order (:meth:`gaitopt.core.schedule.Schedule.strides`).
    robot : RobotParams
        The robot.
    use_compiled : bool
        Compiled C units (cached on disk); False evaluates them in CasADi.
    """

    n = 1
    hint = ""

    def __init__(self, strides: list[Stride], robot: RobotParams,
                 use_compiled: bool = True) -> None:
        self.strides, self.robot = strides, robot
        self._calls = _callers(use_compiled)
        self._ff = (_freeform_callers(use_compiled)
                    if any(is_freeform_pair(st.start, st.end) for st in strides) else {})
        self._tables: tuple[np.ndarray, ...] = ()
        # the gait whose parameters p (and shape h) and tables are set
        self._tables_of: Gait | FreeFormGait | None = None
        self._p, self._h = np.zeros(0), np.zeros(0)
        per = SAMPLES + 1
        self._grid = np.linspace(0.0, 1.0, per)

    def durations(self, j: int) -> np.ndarray:
        """Durations of stride j's two steps, s, shape (1, 2)."""
        st = self.strides[j]
        u0, du = st.window
        half = float(stride_time(0.5, st.start.tp, st.end.tp, u0, du))
        return np.array([[half, st.duration - half]])

    def stride(self, j: int, x: np.ndarray, hand: np.ndarray, steps: int = 2) -> Piece:
        """Stride j from the left-stance state x (1, 2) and foothold hand (1, 2)."""
        st = self.strides[j]
        if st.is_transition and is_freeform_pair(st.start, st.end):
            X, com, thb, x2, ft, t = self._ff["transition"](x[0], hand[0],
                                                            *stride_inputs(st, self.robot))
        elif st.is_transition:
            pA, pB, win = stride_parameters(st, self.robot)
            X, com, thb, x2, ft, t = self._calls["transition"](x[0], hand[0], pA, pB, win)
        else:
            free = isinstance(st.start, FreeFormGait)
            if self._tables_of != st.start:  # a new gait: its parameters and tables once
                if isinstance(st.start, FreeFormGait):
                    self._p, self._h = freeform_params(st.start, self.robot)
                    self._tables = tuple(self._ff["start"](self._p, self._h, 0.0)[1:])
                else:
                    self._p = param_vector(st.start, self.robot)
                    self._tables = tuple(self._calls["start"](self._p, 0.0)[1:])
                self._tables_of = st.start
            if free:
                X, com, thb, x2, ft = self._ff["stride"](x[0], hand[0], self._p, self._h,
                                                         *self._tables)
            else:
                X, com, thb, x2, ft = self._calls["stride"](x[0], hand[0], self._p,
                                                            *self._tables)
            half = st.start.tp / 2
            t = np.concatenate([self._grid * half, half + self._grid * half])
        per = SAMPLES + 1
        return Piece(x=np.ravel(x2)[None, :], hand=ft[:, 1][None, :], feet=ft.T[None],
                     steps={"X": X.T.reshape(1, 2, per, 2), "com": com.T.reshape(1, 2, per, 2),
                            "thb": np.ravel(thb).reshape(1, 2, per),
                            "t": np.ravel(t).reshape(1, 2, per)})


def initial_state(gait: Any, robot: RobotParams, theta_b0: float = 0.0) -> np.ndarray:
    """Left-stance state at rest with body orientation theta_b0 (rad) at phase 0 (section 7),
    for a gait of either family."""
    if isinstance(gait, FreeFormGait):
        p, h = freeform_params(gait, robot)
        return np.array([float(ff.initial_stance_angle(K_MAX)(0, theta_b0, p, h)), 0.0])
    p = param_vector(gait, robot)
    return np.array([float(initial_stance_angle()(0, theta_b0, p)), 0.0])


def simulate_schedule(schedule: Schedule, robot: RobotParams | None = None,
                      theta_b0: float = 0.0, x0: np.ndarray | None = None,
                      hand0: np.ndarray | tuple[float, float] = (0.0, 0.0),
                      after: Gait | FreeFormGait | None = None,
                      use_compiled: bool = True) -> ScheduleResult:
    """Simulate a schedule stride by stride (transitions included).

    Parameters
    ----------
    schedule : Schedule
        The legs; transitions without a length get the fewest strides within the motor
        limits (:func:`gaitopt.model.transition.resolve_schedule`).
    robot : RobotParams, optional
        Default: the paper's robot.
    theta_b0 : float
        Initial body orientation (rad, 0 upright), at rest; ignored when ``x0`` is given.
    x0 : ndarray, shape (2,), optional
        Left-stance state (theta rad, theta_dot rad/s) at the first stride's start, to
        continue a climb from its actual state.
    hand0 : pair of float
        The left foothold at the start, m.
    after : Gait, optional
        The gait the robot was climbing in before (with ``x0``): the first leg is then
        entered through a transition from it (when it differs).
    use_compiled : bool
        Compiled C units (cached on disk); False evaluates them in CasADi.

    Returns
    -------
    ScheduleResult
        A diverged motion is a failed result with the whole strides before it, not an
        exception.

    Raises
    ------
    InputError
        A bad schedule (geometry, motor limits; the message names the leg), bad theta_b0,
        x0 or hand0.
    """
    robot = load_robot() if robot is None else robot
    if not isinstance(schedule, Schedule):
        raise InputError(f"schedule must be a gaitopt Schedule, got {type(schedule).__name__}")
    if not (isinstance(theta_b0, (int, float)) and math.isfinite(theta_b0)
            and abs(theta_b0) < math.pi / 2):
        raise InputError(f"theta_b0 = {theta_b0!r} rad must be a finite angle in (-pi/2, pi/2)")
    hand = np.asarray(hand0, dtype=float).reshape(-1)
    if hand.shape != (2,) or not np.isfinite(hand).all():
        raise InputError(f"hand0 must be two finite numbers (m), got {hand0!r}")
    if after is not None:  # resolve with the previous gait as a leg of its own, then drop it
        full = resolve_schedule(Schedule((Leg(after, 1), *schedule.legs)), robot)
        strides = full.strides()[1:]
        schedule = Schedule(full.legs[1:])
        strides = [Stride(st.start, st.end, st.leg - 1, st.part, st.parts) for st in strides]
    else:
        schedule = resolve_schedule(schedule, robot)
        strides = schedule.strides()
    if x0 is None:
        x = initial_state(strides[0].start, robot, float(theta_b0))
    else:
        x = np.asarray(x0, dtype=float).reshape(-1)
        if x.shape != (2,) or not np.isfinite(x).all():
            raise InputError(f"x0 must be two finite numbers (rad, rad/s), got {x0!r}")
    prof = ScheduleProfile(strides, robot, use_compiled)
    run = run_strides(prof, x[None, :], hand[None, :], 2 * len(strides), ("X", "com", "thb", "t"))
    times = stride_starts(strides)
    status, message = Status.SUCCESS, f"simulated {len(strides)} strides"
    done = len(strides)
    if run.errors[0]:  # keep the whole strides before the one that diverged
        done = int(run.done[0]) // 2
        st = strides[done]
        where = f"leg {st.leg + 1}{', transition' if st.is_transition else ''}"
        status, message = Status.FAILED, f"stride {done + 1} ({where}): {run.errors[0]}"
    per = SAMPLES + 1
    k = 2 * done
    X = run.steps["X"][0, :k].reshape(k * per, 2).T
    t = (run.steps["t"][0, :k] + np.repeat(times[:done], 2)[:, None]).ravel()
    side = np.tile(np.repeat([LEFT, RIGHT], per), done)
    return ScheduleResult(
        schedule=schedule, stride_list=strides[:done], t=t, theta=X[0], theta_dot=X[1],
        hand=side, com=run.steps["com"][0, :k].reshape(k * per, 2),
        theta_b=run.steps["thb"][0, :k].ravel(), footholds=run.footholds[:k + 1, 0],
        stride_times=times[:done + 1], stride_legs=np.array([s.leg for s in strides[:done]], int),
        stride_transition=np.array([s.is_transition for s in strides[:done]], bool),
        final_state=run.x[0], status=status, message=message, robot=robot)
