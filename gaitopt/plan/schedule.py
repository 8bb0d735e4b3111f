"""Simulating a schedule: several gaits in sequence, stride by stride from the actual state.

A schedule (:class:`gaitopt.core.schedule.Schedule`) is run stride by stride: each ordinary
stride is the compiled stride unit of the one-gait simulation
(:func:`gaitopt.simulation.simulation_unit`), which takes any starting state and foothold;
each stride of a transition is the compiled transition stride
(:func:`gaitopt.model.transition.transition_stride`). The state and the foothold after a
stride start the next one: nothing is reset to upright between legs.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.core.schedule import Leg, Schedule, Stride
from gaitopt.model import LEFT, RIGHT, stance
from gaitopt.model.codegen import NumpyCaller, compiled_library
from gaitopt.model.kinematics import initial_stance_angle
from gaitopt.model.params import param_vector
from gaitopt.model.transition import (
    phase_motion,
    resolve_schedule,
    stride_parameters,
    stride_starts,
    transition_stride,
)
from gaitopt.simulation import Trajectory, simulation_unit

SAMPLES = stance.DEFAULT_SAMPLES
SUBSTEPS = stance.DEFAULT_SUBSTEPS


@dataclass
class ScheduleResult(Trajectory, Result):
    """Outcome of :func:`simulate_schedule` (SI units; times from the first stride's start).

    Attributes
    ----------
    schedule : Schedule
        The simulated schedule, every transition's length resolved.
    stride_list : list of Stride
        The strides simulated, in order (transition strides included).
    t : ndarray, shape (n,)
        Sample times, s; each step's grid includes its start (switch times appear twice).
    theta, theta_dot : ndarray, shape (n,)
        Stance angle (rad) and rate (rad/s).
    hand : ndarray of int, shape (n,)
        Attached hand: +1 left, -1 right.
    com : ndarray, shape (n, 2)
        COM position, m.
    theta_b : ndarray, shape (n,)
        Body orientation, rad (0 upright).
    footholds : ndarray, shape (2 K + 1, 2)
        The left foothold at the start, then the hand grabbed at every switch, m (K strides
        simulated).
    stride_times : ndarray, shape (K + 1,)
        Start of each stride and the end of the last, s.
    stride_legs : ndarray of int, shape (K,)
        Leg index (0-based) of each stride (a transition: the leg it leads into).
    stride_transition : ndarray of bool, shape (K,)
        Which strides are transition strides.
    final_state : ndarray, shape (2,)
        Left-stance state (theta rad, theta_dot rad/s) at the end, for a continuation.
    status, message
        ``"success"`` or ``"failed"`` (the motion diverged; the arrays end before it).
    """

    schedule: Schedule
    stride_list: list
    stride_times: np.ndarray
    stride_legs: np.ndarray
    stride_transition: np.ndarray
    final_state: np.ndarray
    status: Status
    message: str
    robot: RobotParams | None = field(default=None, repr=False)

    @property
    def final_foothold(self) -> np.ndarray:
        """The left foothold after the last stride, m."""
        return self.footholds[-1]

    @property
    def time_s(self) -> float:
        """Duration of the simulated strides, s."""
        return float(self.stride_times[-1])

    @property
    def strides(self) -> int:
        """Number of strides simulated (transitions included)."""
        return len(self.stride_legs)

    def arm_state(self) -> dict[str, np.ndarray]:
        """Arm lengths uL, uR (m) and sprawl theta_m (rad) at the samples (eqs. 13, 14)."""
        strides = self.stride_list
        per = 2 * (SAMPLES + 1)
        out = {k: np.empty(len(self.t)) for k in ("uL", "uR", "thm")}
        sig = np.concatenate([np.linspace(0, 0.5, SAMPLES + 1), np.linspace(0.5, 1, SAMPLES + 1)])
        for j in range(self.strides):
            pA, pB, win = stride_parameters(strides[j], self.robot)
            k = phase_motion().map(per)(sig[None, :], pA, pB, win)
            sl = slice(j * per, (j + 1) * per)
            for i, name in enumerate(("uL", "uR", "thm")):
                out[name][sl] = np.array(k[i]).ravel()
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object). Units: m, s, deg."""
        return {**super().to_dict(), "schedule": self.schedule.to_dicts(),
                "strides": self.strides, "transition_strides": int(self.stride_transition.sum()),
                "footholds": self.footholds.tolist(),
                "final_foothold_m": self.final_foothold.tolist(), "time_s": self.time_s,
                "units": {"footholds": "m", "time_s": "s",
                          "schedule": "Am, Om, phim in deg; tp in s"}}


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


def _callers(use_compiled: bool) -> dict[str, NumpyCaller]:
    cache = getattr(_local, "callers", None)
    if cache is None:
        cache = _local.callers = {}
    if use_compiled not in cache:
        with _lock:  # building CasADi Functions is not thread-safe
            start, stride = simulation_unit(SAMPLES, SUBSTEPS, "rk4", use_compiled)
            cache[use_compiled] = {"start": NumpyCaller(start), "stride": NumpyCaller(stride),
                                   "transition": NumpyCaller(transition_unit(
                                       SAMPLES, SUBSTEPS, use_compiled))}
    return cache[use_compiled]


def initial_state(gait: Any, robot: RobotParams, theta_b0: float = 0.0) -> np.ndarray:
    """Left-stance state at rest with body orientation theta_b0 (rad) at phase 0 (section 7)."""
    p = param_vector(gait, robot)
    return np.array([float(initial_stance_angle()(0, theta_b0, p)), 0.0])


def simulate_schedule(schedule: Schedule, robot: RobotParams | None = None,
                      theta_b0: float = 0.0, x0: np.ndarray | None = None,
                      hand0: np.ndarray | tuple[float, float] = (0.0, 0.0),
                      after: Gait | None = None, use_compiled: bool = True) -> ScheduleResult:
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
        A diverged motion is a failed result with the strides before it, not an exception.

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
        full = resolve_schedule(Schedule((Leg(after, 1),) + schedule.legs), robot)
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
    calls = _callers(use_compiled)
    times = stride_starts(strides)
    per = SAMPLES + 1
    Xs, coms, thbs, ts, feet = [], [], [], [], [hand.copy()]
    tables: tuple = ()
    tables_of: Any = None  # the gait whose parameters p and tables are set
    status, message = Status.SUCCESS, f"simulated {len(strides)} strides"
    done = 0
    for j, st in enumerate(strides):
        if st.is_transition:
            pA, pB, win = stride_parameters(st, robot)
            X, com, thb, x2, ft, t = calls["transition"](x, hand, pA, pB, win)
        else:
            if tables_of != st.start:  # a new gait: its parameters and tables once
                p = param_vector(st.start, robot)
                tables = tuple(calls["start"](p, 0.0)[1:])
                tables_of = st.start
            X, com, thb, x2, ft = calls["stride"](x, hand, p, *tables)
            half = st.start.tp / 2
            t = np.concatenate([np.linspace(0, half, per), np.linspace(half, 2 * half, per)])
        if not (np.isfinite(X).all() and np.isfinite(ft).all()):
            status = Status.FAILED
            message = (f"stride {j + 1} (leg {st.leg + 1}{', transition' if st.is_transition else ''}"
                       f", t = {times[j]:.3f}..{times[j + 1]:.3f} s): non-finite state, the "
                       "motion diverged")
            break
        Xs.append(X), coms.append(com), thbs.append(np.ravel(thb))
        ts.append(times[j] + np.ravel(t))
        feet += [ft[:, 0].copy(), ft[:, 1].copy()]
        x, hand = np.ravel(x2).copy(), ft[:, 1].copy()
        done = j + 1
    n = done * 2 * per
    X = np.hstack(Xs) if Xs else np.zeros((2, 0))
    side = np.tile(np.repeat([LEFT, RIGHT], per), done)
    return ScheduleResult(
        schedule=schedule, stride_list=strides[:done],
        t=np.concatenate(ts) if ts else np.zeros(0), theta=X[0], theta_dot=X[1], hand=side[:n],
        com=(np.hstack(coms).T if coms else np.zeros((0, 2))),
        theta_b=np.concatenate(thbs) if thbs else np.zeros(0), footholds=np.array(feet),
        stride_times=times[:done + 1], stride_legs=np.array([s.leg for s in strides[:done]], int),
        stride_transition=np.array([s.is_transition for s in strides[:done]], bool),
        final_state=x, status=status, message=message, robot=robot)


