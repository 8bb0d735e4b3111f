"""Forward simulation of the sinusoidal gait (eqs. 13, 14): many gaits at once, or one with
its trajectory.

:func:`simulate_batch` runs many gaits (the columns of a parameter matrix) from rest and
returns per gait the footholds, the steady velocity, a status and a message;
:func:`simulate` is its one-gait case, with the sampled trajectory kept. Both drive the
stride core (:func:`gaitopt.sim.core.run_strides`) with a :class:`SinusoidProfile`: the
compiled unit of :func:`gaitopt.model.stance.stride_functions` (the start and one stride,
compiled to C once per integrator setting) bound to fixed buffers, so the cost of building
and compiling does not grow with the number of steps.
"""

from __future__ import annotations

import math
import threading
from functools import cache
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.freeform import K_MAX, FreeFormGait
from gaitopt.core.gait import TP_MAX, TP_MIN, Gait
from gaitopt.core.results import Status
from gaitopt.core.robot import RobotParams, load_robot, physical_range, resistance_problem
from gaitopt.model import freeform as freeform_model
from gaitopt.model import stance
from gaitopt.model.codegen import bind_buffer, recipe_library
from gaitopt.model.params import param_columns
from gaitopt.sim.core import MAX_STEPS, Piece, StrideRun, run_strides
from gaitopt.sim.results import BatchResult, SimResult

__all__ = ["MAX_STEPS", "SinusoidProfile", "arm_state", "assemble_result", "column_problems",
           "point_problem",
           "simulate", "simulate_batch", "simulation_unit", "steady_velocity"]

#: The physical ranges of the resistance (the robot file's, N and N s/m).
F_RANGE, C_RANGE = physical_range("resistance", "F"), physical_range("resistance", "C")
#: What :func:`gaitopt.sim.core.run_strides` keeps of a sampled run: stance state, COM,
#: body orientation at each step's samples.
TRAJECTORY = ("X", "com", "thb")


# ------------------------------------------------------------------ the compiled unit
@cache
def simulation_unit(samples: int = stance.DEFAULT_SAMPLES,
                    substeps: int = stance.DEFAULT_SUBSTEPS, method: str = "rk4",
                    use_compiled: bool = True, slip: bool = False) -> tuple[Any, Any]:
    """The start and stride Functions of a simulation, compiled to C for RK4 (one library).

    Built once per process and setting; the library is cached on disk and found by its
    recipe (:func:`gaitopt.model.codegen.recipe_library`: a new process loads it without
    building the graph). CVODES runs in CasADi's evaluator.
    ``slip``: the stride with the claws' slip event after each grab
    (:func:`gaitopt.model.stance.stride_functions`).
    """
    if not (use_compiled and method == "rk4"):
        return stance.stride_functions(samples, substeps, method, slip)
    tag = f"{'slip_' if slip else ''}{method}_{samples}x{substeps}"
    # found by its recipe: a new process loads the library without building the graph
    start, stride = recipe_library(
        f"sim_{tag}", {"samples": samples, "substeps": substeps, "method": method,
                       "slip": slip}, [f"sim_start_{tag}", f"sim_stride_{tag}"],
        lambda: list(stance.stride_functions(samples, substeps, method, slip)))
    return start, stride


_local = threading.local()  # profiles hold buffers: one set per thread
_build_lock = threading.Lock()


class SinusoidProfile:
    """The sinusoidal gait (eqs. 13, 14) of n gaits: the compiled start and stride, bound
    once to fixed numpy buffers (a :class:`gaitopt.sim.core.StrideProfile`).

    :meth:`begin` evaluates the start: the initial state from rest and the time-only tables
    of both stance phases, written straight into the stride's inputs, where they stay for
    the whole run (the motion has period tp, so every stride is the same function of its
    state and foothold). A stride is then one compiled call whose outputs are read from
    fixed buffers. CasADi's buffers are column-major: with n gaits mapped side by side, an
    output of shape (rows, n cols) is the flat array of each column's rows in turn. Not
    thread-safe: use one profile per thread (:func:`profile` does).

    Parameters
    ----------
    start, stride : casadi.Function
        From :func:`simulation_unit`, mapped over n gaits when n > 1.
    n : int
        Number of gaits side by side.
    method : str
        The integrator ("rk4" or "cvodes"), for the divergence message's hint.
    """

    def __init__(self, start: Any, stride: Any, n: int, method: str = "rk4") -> None:
        self.n = n
        self.hint = (" (fixed-step RK4 on stiff settings: try method 'cvodes')"
                     if method == "rk4" else "")
        self._start_buf, self._start_eval = start.buffer()
        self._stride_buf, self._stride_eval = stride.buffer()
        self.arg = {stride.name_in(i): np.zeros(stride.nnz_in(i)) for i in range(stride.n_in())}
        self.res = {stride.name_out(i): np.zeros(stride.nnz_out(i))
                    for i in range(stride.n_out())}
        self.thb0 = np.zeros(start.nnz_in(1))
        bind_buffer(self._start_buf, "arg", 0, self.arg["p"])
        bind_buffer(self._start_buf, "arg", 1, self.thb0)
        for i, name in enumerate(("x", "cL", "kL", "cR", "kR")):  # start -> stride, shared
            bind_buffer(self._start_buf, "res", i, self.arg[name])
        for i in range(stride.n_in()):
            bind_buffer(self._stride_buf, "arg", i, self.arg[stride.name_in(i)])
        for i in range(stride.n_out()):
            bind_buffer(self._stride_buf, "res", i, self.res[stride.name_out(i)])
        self.per = stride.size_out(0)[1] // (2 * n)  # samples + 1
        per = self.per
        self._steps = {"X": self.res["X"].reshape(n, 2, per, 2),  # [gait, step, sample, comp]
                       "com": self.res["com"].reshape(n, 2, per, 2),
                       "thb": self.res["thb"].reshape(n, 2, per)}
        if "slip" in self.res:  # [gait, switch, (slide m, hook speed m/s)]
            self._steps["slip"] = self.res["slip"].reshape(n, 2, 2)
        self._feet = self.res["feet"].reshape(n, 2, 2)  # [gait, switch, component]
        self._x2 = self.res["x2"].reshape(n, 2)
        self._durations = np.zeros((n, 2))

    def begin(self, P: np.ndarray, thb0: np.ndarray,
              claw: tuple[float, float] | None = None) -> np.ndarray:
        """Set the n gaits' parameter vectors P (N_PARAM, n) and initial body orientations
        (rad), and with a slipping stride the claws' (catch speed m/s, slip time s); returns
        the initial left-stance states (n, 2), at rest (section 7)."""
        if "claw" in self.arg:
            if claw is None:
                raise ValueError("a slipping stride needs the claws' catch speed and slip time")
            self.arg["claw"][:] = np.tile(np.asarray(claw, dtype=float), self.n)
        self.arg["p"][:] = P.ravel(order="F")
        self.thb0[:] = thb0
        self._start_eval()
        self._durations[:] = (model.unpack(P)["tp"] / 2)[:, None]
        return self.arg["x"].reshape(self.n, 2).copy()

    def durations(self, j: int) -> np.ndarray:
        """Both steps of every stride last tp / 2, s (n, 2)."""
        return self._durations

    def stride(self, j: int, x: np.ndarray, hand: np.ndarray, steps: int = 2) -> Piece:
        """One compiled stride from left-stance states x (n, 2) and footholds hand (n, 2)."""
        self.arg["x"][:] = x.ravel()
        self.arg["hand"][:] = hand.ravel()
        self._stride_eval()
        return Piece(x=self._x2, hand=self._feet[:, 1], feet=self._feet, steps=self._steps)


def profile(samples: int, substeps: int, method: str, use_compiled: bool, n: int,
            threads: int, slip: bool = False) -> SinusoidProfile:
    """The :class:`SinusoidProfile` of a setting for n gaits, cached per thread."""
    cache_ = getattr(_local, "profiles", None)
    if cache_ is None:
        cache_ = _local.profiles = {}
    key = (samples, substeps, method, use_compiled, n, threads, slip)
    if key not in cache_:
        if len(cache_) > 16:
            cache_.clear()
        with _build_lock:  # building CasADi Functions is not thread-safe
            funs = simulation_unit(samples, substeps, method, use_compiled, slip)
            if n > 1:
                funs = tuple(f.map(n, "thread", threads) if threads > 1 else f.map(n)
                             for f in funs)
            cache_[key] = SinusoidProfile(*funs, n, method)
    return cache_[key]


def steady_velocity(footholds: np.ndarray, tp: float | np.ndarray) -> tuple[np.ndarray, bool]:
    """Steady climbing velocity from footholds (m/s) and whether the transient is in it.

    The foothold displacement over whole strides after the first one (model.md section 7):
    (footholds[n] - footholds[2]) / ((n - 2) tp / 2) with n = steps for an even number of
    steps, n = steps - 1 for an odd one (footholds[2] and footholds[n] are then both the
    left hand's: with an odd n they would be different hands, whose lateral offset would
    read as a drift). With fewer than 4 steps, (footholds[-1] - footholds[0]) /
    (steps tp / 2).

    Parameters
    ----------
    footholds : ndarray, shape (steps + 1, ..., 2)
        Footholds (m); extra middle axes are batches.
    tp : float or ndarray
        Actuation period, s (broadcast against the batch axes).
    """
    steps = len(footholds) - 1
    if steps >= 4:
        n = steps - steps % 2  # whole strides only
        return (footholds[n] - footholds[2]) / ((n - 2) * tp / 2), False
    return (footholds[-1] - footholds[0]) / (steps * tp / 2), True


# ------------------------------------------------------------------ input checks
def point_problem(Am: float, Om: float, phim: float, tp: float, F: float, C: float,
                  theta_b0: float, robot: RobotParams) -> str:
    """Why one gait cannot be simulated on ``robot`` with resistance (F, C), or ''.

    Angles in rad, tp in s, F in N, C in N s/m. The message is the one :func:`simulate`
    raises (one line naming the parameter and its allowed range).
    """
    try:
        gait = Gait(Am, Om, phim, tp)
        gait.check_model_range()
        for name, v in (("F", F), ("C", C)):  # the robot file's physical ranges
            why = resistance_problem(name, v)
            if why:
                raise InputError(why)
        if not (math.isfinite(theta_b0) and abs(theta_b0) < math.pi / 2):
            raise InputError(f"theta_b0 = {math.degrees(theta_b0):g} deg must be a finite "
                             "angle in (-90, 90) deg")
        gait.check_geometry(robot)
    except InputError as exc:
        return str(exc)
    return ""


def column_problems(P: np.ndarray, theta_b0: np.ndarray, robot: RobotParams) -> list[str]:
    """:func:`point_problem` of every column of a parameter matrix (vectorised screen)."""
    q = model.unpack(P)
    lo, hi = robot.sprawl_geometry_limits
    with np.errstate(invalid="ignore"):
        good = (np.isfinite(P).all(axis=0) & (q["Am"] >= 0) & (q["tp"] >= TP_MIN)
                & (q["tp"] <= TP_MAX) & (q["F"] >= F_RANGE[0]) & (q["F"] <= F_RANGE[1])
                & (q["C"] >= C_RANGE[0]) & (q["C"] <= C_RANGE[1])
                & (np.abs(theta_b0) < math.pi / 2)
                & (lo < q["Om"] - q["Am"]) & (q["Om"] + q["Am"] < hi))
    reasons = [""] * P.shape[1]
    for i in np.flatnonzero(~good):
        am, om, phim, tp, f, c = (float(q[k][i]) for k in ("Am", "Om", "phim", "tp", "F", "C"))
        reasons[i] = point_problem(am, om, phim, tp, f, c, float(theta_b0[i]),
                                   robot) or "invalid input"
    return reasons


def _first_line(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    informative = [ln for ln in lines if "returned" in ln] or lines
    return informative[-1] if informative else type(exc).__name__


def _check_settings(steps: int, method: str, samples: int, substeps: int, threads: int) -> None:
    for name, v, lo, hi in (("steps", steps, 1, MAX_STEPS), ("samples", samples, 1, 10_000),
                            ("substeps", substeps, 1, 10_000), ("threads", threads, 1, 256)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            raise InputError(f"{name} must be an integer in {lo}..{hi}, got {v!r}")
    if method not in ("rk4", "cvodes"):
        raise InputError(f"method must be 'rk4' or 'cvodes', got {method!r}")


# ------------------------------------------------------------------ the batch driver
def simulate_batch(P: np.ndarray, theta_b0: np.ndarray | float = 0.0, *, steps: int = 8,
                   robot: RobotParams | None = None, method: str = "rk4",
                   samples: int = stance.DEFAULT_SAMPLES,
                   substeps: int = stance.DEFAULT_SUBSTEPS, use_compiled: bool = True,
                   threads: int = 1, trajectories: bool = False) -> BatchResult:
    """Simulate many gaits from rest, left hand attached at the origin.

    Parameters
    ----------
    P : ndarray, shape (N_PARAM, n)
        Parameter vectors (:data:`gaitopt.model.params.PARAM_NAMES`, SI units), one gait per
        column (:func:`gaitopt.model.params.param_columns` builds them).
    theta_b0 : float or ndarray, shape (n,)
        Initial body orientation of each gait, rad (0 = upright).
    steps : int
        Stance phases per gait (1..:data:`MAX_STEPS`).
    robot : RobotParams, optional
        The robot whose geometry limits screen the gaits (default: the paper's robot).
    method, samples, substeps, use_compiled
        As for :func:`simulate`.
    threads : int
        Threads of the compiled call (CasADi ``map`` "thread").
    trajectories : bool
        Keep the sampled trajectories (:attr:`BatchResult.trajectory`).

    Returns
    -------
    BatchResult
        A gait outside the model, or one whose integration diverged or failed, is a failed
        entry with its reason, never an exception.

    Raises
    ------
    InputError
        For a bad setting (steps, samples, substeps, method, threads, shapes).
    """
    robot = load_robot() if robot is None else robot
    _check_settings(steps, method, samples, substeps, threads)
    P = np.asarray(P, dtype=float)
    if P.ndim != 2 or P.shape[0] != model.N_PARAM:
        raise InputError(f"P must have shape ({model.N_PARAM}, n), got {P.shape}")
    n = P.shape[1]
    thb0 = np.broadcast_to(np.asarray(theta_b0, dtype=float), (n,))
    reasons = column_problems(P, thb0, robot)
    idx = np.array([i for i, r in enumerate(reasons) if not r], dtype=int)
    per = samples + 1
    feet = np.full((steps + 1, n, 2), np.nan)
    traj: dict[str, np.ndarray] = {}
    if trajectories:
        traj = {"X": np.full((n, 2, steps * per), np.nan),
                "com": np.full((n, 2, steps * per), np.nan),
                "thb": np.full((n, steps * per), np.nan)}
    if len(idx):
        run = _run(P[:, idx], thb0[idx], steps, method, samples, substeps, use_compiled,
                   threads, trajectories)
        for j, i in enumerate(idx):
            if run.errors[j]:
                reasons[i] = run.errors[j]
        feet[:, idx] = run.footholds
        if trajectories:
            traj["X"][idx] = _series(run.steps["X"])
            traj["com"][idx] = _series(run.steps["com"])
            traj["thb"][idx] = run.steps["thb"].reshape(len(idx), steps * per)
    tp = np.where(P[model.INDEX["tp"]] > 0, P[model.INDEX["tp"]], np.nan)
    velocity, transient = steady_velocity(feet, tp[:, None])
    failed = np.array([bool(r) for r in reasons], dtype=bool)
    velocity[failed] = np.nan
    statuses = [Status.FAILED if r else Status.SUCCESS for r in reasons]
    messages = [r or f"simulated {steps} steps" for r in reasons]
    n_failed = int(failed.sum())
    return BatchResult(footholds=feet, velocity=velocity, statuses=statuses, messages=messages,
                       status=Status.FAILED if n_failed else Status.SUCCESS,
                       message=(f"{n - n_failed} of {n} gaits simulated {steps} steps"),
                       steps=steps, transient_included=transient, trajectory=traj)


def _series(a: np.ndarray) -> np.ndarray:
    """(n, steps, per, 2) per-step samples -> (n, 2, steps per) component rows."""
    n = a.shape[0]
    return a.reshape(n, -1, 2).transpose(0, 2, 1)


def _run(P: np.ndarray, thb0: np.ndarray, steps: int, method: str, samples: int,
         substeps: int, use_compiled: bool, threads: int, keep: bool,
         claw: tuple[float, float] | None = None) -> StrideRun:
    """The stride core on valid gaits; an evaluation that throws retries gait by gait.
    ``claw`` = (catch speed m/s, slip time s): the stride with the claws' slip event."""
    n = P.shape[1]
    record = (TRAJECTORY if keep else ()) + (("slip",) if claw is not None else ())
    try:
        prof = profile(samples, substeps, method, use_compiled, n, threads, claw is not None)
        x0 = prof.begin(P, thb0, claw)
        return run_strides(prof, x0, np.zeros((n, 2)), steps, record)
    except RuntimeError as exc:  # CVODES gives up with an exception
        if n == 1:
            return _failed_run(steps, samples, keep, f"integrator failed: {_first_line(exc)}")
    parts = [_run(P[:, j:j + 1], thb0[j:j + 1], steps, method, samples, substeps,
                  use_compiled, 1, keep, claw) for j in range(n)]
    return StrideRun(footholds=np.concatenate([r.footholds for r in parts], axis=1),
                     steps={k: np.concatenate([r.steps[k] for r in parts])
                            for k in parts[0].steps},
                     times=np.concatenate([r.times for r in parts], axis=1),
                     done=np.concatenate([r.done for r in parts]),
                     errors=[e for r in parts for e in r.errors],
                     x=np.concatenate([r.x for r in parts]),
                     hand=np.concatenate([r.hand for r in parts]))


def _failed_run(steps: int, samples: int, keep: bool, why: str) -> StrideRun:
    """A one-gait run that failed before its first step."""
    per = samples + 1
    feet = np.full((steps + 1, 1, 2), np.nan)
    feet[0] = 0.0  # the first foothold is the origin
    rec = ({"X": np.full((1, steps, per, 2), np.nan), "com": np.full((1, steps, per, 2), np.nan),
            "thb": np.full((1, steps, per), np.nan)} if keep else {})
    return StrideRun(footholds=feet, steps=rec, times=np.full((steps + 1, 1), np.nan),
                     done=np.zeros(1, dtype=int), errors=[why], x=np.full((1, 2), np.nan),
                     hand=np.full((1, 2), np.nan))


# ------------------------------------------------------------------ one gait
def simulate(gait: Gait, robot: RobotParams | None = None, steps: int = 8,
             theta_b0: float = 0.0, method: str = "rk4",
             samples: int = stance.DEFAULT_SAMPLES, substeps: int = stance.DEFAULT_SUBSTEPS,
             use_compiled: bool = True, claw_slip: bool = False) -> SimResult:
    """Simulate a gait from rest, left hand attached at the origin.

    The one-gait case of :func:`simulate_batch`, with the sampled trajectory.

    Parameters
    ----------
    gait : Gait
        Gait parameters (Am, Om, phim in rad; tp in s).
    robot : RobotParams, optional
        Robot description; default: the paper's robot (read once, again when the file
        changes).
    steps : int
        Number of stance phases (1..:data:`MAX_STEPS`).
    theta_b0 : float
        Initial body orientation, rad (0 = upright); the initial stance rate is 0.
    method : {"rk4", "cvodes"}
        Integrator: fixed-step RK4 (compiled C, fast) or CVODES (rtol 1e-10, reference).
    samples : int
        Output samples per step (>= 1).
    substeps : int
        RK4 steps per sample interval (>= 1).
    use_compiled : bool
        Compile the RK4 stride to C (cached on disk); False evaluates it in CasADi.
    claw_slip : bool
        Slipping grabs: a grab whose hand meets the wall faster than the claws' catch
        speed along its arm slides back before it holds (the robot file's ``[claw]``,
        :mod:`gaitopt.model.claw`); the result's ``slips`` gives every grab's slide. Off:
        every grab holds where the hand meets the wall (the paper's model).

    Returns
    -------
    SimResult

    Raises
    ------
    InputError
        For a bad argument (the message names it and the allowed range).
    """
    robot = load_robot() if robot is None else robot
    if not isinstance(gait, Gait):
        raise InputError(f"gait must be a gaitopt.Gait, got {type(gait).__name__}")
    if not isinstance(robot, RobotParams):
        raise InputError(f"robot must be a gaitopt.RobotParams, got {type(robot).__name__}")
    if isinstance(theta_b0, bool) or not isinstance(theta_b0, (int, float, np.floating)):
        raise InputError(f"theta_b0 must be a number (rad), got {theta_b0!r}")
    _check_settings(steps, method, samples, substeps, 1)
    problem = point_problem(gait.Am, gait.Om, gait.phim, gait.tp, robot.F, robot.C,
                            float(theta_b0), robot)
    if problem:
        raise InputError(problem)
    P = param_columns(np.array([[gait.Am], [gait.Om], [gait.phim], [gait.tp]]), robot)
    claw = (robot.claw_catch_speed, robot.claw_slip_time) if claw_slip else None
    run = _run(P, np.array([float(theta_b0)]), steps, method, samples, substeps,
               use_compiled, 1, True, claw)
    return assemble_result(gait, robot, steps, float(theta_b0), samples, run)


def assemble_result(gait: Any, robot: RobotParams, steps: int, theta_b0: float,
                    samples: int, run: StrideRun) -> SimResult:
    """The :class:`SimResult` of a one-gait run of the stride core (either gait family: the
    gait's tp sets the step times), its steady velocity and per-stride velocities."""
    per = samples + 1
    error = run.errors[0]
    done = int(run.done[0])
    status = Status.FAILED if error else Status.SUCCESS
    message = error or f"simulated {steps} steps"
    footholds = run.footholds[:done + 1, 0]
    X = run.steps["X"][0, :done].reshape(done * per, 2).T
    com = run.steps["com"][0, :done].reshape(done * per, 2)
    thb = run.steps["thb"][0, :done].ravel()
    half = gait.tp / 2
    t = (np.arange(done)[:, None] + np.linspace(0.0, 1.0, per)[None, :]) * half
    hand = np.repeat(np.where(np.arange(done) % 2 == 0, model.LEFT, model.RIGHT), per)
    if status == Status.SUCCESS:
        velocity, transient = steady_velocity(footholds, gait.tp)
        if transient:
            message += "; fewer than 4 steps, so the velocity includes the first-stride transient"
    else:
        velocity, transient = np.full(2, np.nan), False
    strides = done // 2
    stride_v = (footholds[2:2 * strides + 1:2] - footholds[0:2 * strides - 1:2]) / gait.tp
    slips = run.steps["slip"][0, :done] if "slip" in run.steps else None
    return SimResult(slips=slips, gait=gait, steps=steps, t=t.ravel(), theta=X[0], theta_dot=X[1],
                     hand=hand, com=com, theta_b=thb, footholds=footholds,
                     stride_velocity=stride_v.reshape(-1, 2), velocity=velocity, status=status,
                     message=message, transient_included=transient, theta_b0=theta_b0,
                     robot=robot)


def arm_state(result: SimResult, t: np.ndarray) -> dict[str, np.ndarray]:
    """Arm lengths uL, uR (m) and sprawl theta_m (rad) of a simulated gait (either family)
    at times t (s)."""
    g = result.gait
    robot = _robot_of(result)
    if isinstance(g, FreeFormGait):
        p = model.param_vector(Gait(0.0, g.Om, math.pi, g.tp), robot)
        k = freeform_model.kinematics(K_MAX)(t=np.atleast_1d(t)[None, :], p=p,
                                            h=g.shape(K_MAX))
        return {name: np.array(k[name]).ravel() for name in ("uL", "uR", "thm")}
    p = model.param_vector(g, robot)
    k = model.kinematics()(t=np.atleast_1d(t)[None, :], p=p)
    return {name: np.array(k[name]).ravel() for name in ("uL", "uR", "thm")}


def _robot_of(result: SimResult) -> RobotParams:
    """The robot a result was simulated for (every simulation records it)."""
    if result.robot is None:
        raise ValueError("the result carries no robot: simulate records it")
    return result.robot
