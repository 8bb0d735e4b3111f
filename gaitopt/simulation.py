"""Forward simulation of the hybrid model: stance phases chained by the reset map.

The core is :func:`simulate_batch`: many gaits (the columns of a parameter matrix) simulated
from rest at once, returning per gait the footholds, the steady velocity, a status and a
message. :func:`simulate` is its one-gait case, with the sampled trajectory kept. Both run
the compiled unit of :func:`gaitopt.model.stance.stride_functions` (the start and one
stride, compiled to C once per integrator setting) in a run-time loop over the strides, so
the cost of building and compiling does not grow with the number of steps.
"""

from __future__ import annotations

import math
import threading
from dataclasses import dataclass, field
from functools import cache
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.gait import TP_MAX, TP_MIN, Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.model import stance
from gaitopt.model.codegen import compiled_library
from gaitopt.model.params import param_columns

#: Largest number of stance phases of one simulation (a bound on the work one call asks for).
MAX_STEPS = 100_000
_DEG = math.pi / 180


class Climb:
    """Speed and heading of a result's climbing ``velocity`` ((vx, vy) in m/s)."""

    velocity: np.ndarray

    @property
    def speed(self) -> float:
        """Magnitude of the velocity, m/s."""
        return float(np.hypot(*self.velocity))

    @property
    def heading_deg(self) -> float:
        """Direction of the velocity, atan2(vy, vx) in deg (90 = straight up, 0 = right)."""
        return float(np.degrees(np.arctan2(self.velocity[1], self.velocity[0])))


@dataclass
class Trajectory:
    """A sampled climb: what :class:`SimResult` and
    :class:`gaitopt.plan.schedule.ScheduleResult` both hold (see their attributes).

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, s.
    theta, theta_dot : ndarray, shape (n,)
        Stance angle (rad) and its rate (rad/s).
    hand : ndarray of int, shape (n,)
        Attached hand at each sample: +1 left, -1 right.
    com : ndarray, shape (n, 2)
        COM position, m.
    theta_b : ndarray, shape (n,)
        Body orientation, rad.
    footholds : ndarray, shape (k, 2)
        The attached hand at the start, then the hand grabbed at every switch, m.
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    hand: np.ndarray
    com: np.ndarray
    theta_b: np.ndarray
    footholds: np.ndarray


@dataclass
class SimResult(Trajectory, Climb, Result):
    """Outcome of :func:`simulate`, in the spirit of scipy's ``OdeResult``.

    Attributes
    ----------
    gait : Gait
        The simulated gait parameters.
    steps : int
        Number of stance phases simulated (one step = one stance phase, a stride = two).
    t : ndarray, shape (n,)
        Sample times, s. Each step's grid includes its start, so the switch times appear
        twice: once in the old stance and once in the new one.
    theta, theta_dot : ndarray, shape (n,)
        Stance angle (rad, world angle of hand -> COM) and its rate (rad/s).
    hand : ndarray of int, shape (n,)
        Attached hand at each sample: +1 left, -1 right (:data:`gaitopt.model.LEFT`/``RIGHT``).
    com : ndarray, shape (n, 2)
        COM position (x right, y up), m.
    theta_b : ndarray, shape (n,)
        Body orientation, rad (0 upright, positive counter-clockwise).
    footholds : ndarray, shape (steps + 1, 2)
        The attached hand of each step, then the hand grabbed at the end, m.
    stride_velocity : ndarray, shape (steps // 2, 2)
        Foothold displacement over each whole stride divided by tp, m/s.
    velocity : ndarray, shape (2,)
        Steady velocity over the whole strides after the first (:func:`steady_velocity`):
        (footholds[-1] - footholds[2]) / ((steps - 2) tp / 2) for an even number of steps,
        the last step left out for an odd one, m/s; with fewer than 4 steps, over all steps
        (``transient_included`` is then True).
    status : Status
        ``"success"`` or ``"failed"``.
    message : str
        Human-readable outcome.
    """

    gait: Gait
    steps: int
    stride_velocity: np.ndarray
    velocity: np.ndarray
    status: Status
    message: str
    transient_included: bool = False
    theta_b0: float = 0.0
    robot: RobotParams | None = field(default=None, repr=False)


@dataclass
class BatchResult(Result):
    """Outcome of :func:`simulate_batch`: one entry per gait (column), in order.

    Attributes
    ----------
    footholds : ndarray, shape (steps + 1, n, 2)
        Footholds of every gait, m (NaN from the step where a gait failed on).
    velocity : ndarray, shape (n, 2)
        Steady velocity (:func:`steady_velocity`), m/s; NaN where a gait failed.
    statuses : list of Status
        Per gait: ``"success"`` or ``"failed"`` (input outside the model, or diverged).
    messages : list of str
        Per gait: what happened ('simulated N steps', or the reason it failed).
    status, message : Status, str
        The whole batch: success when every gait succeeded.
    trajectory : dict of ndarray, optional
        With ``trajectories=True``: ``X`` (n, 2, steps (S + 1)) stance state, ``com``
        (n, 2, steps (S + 1)) m, ``thb`` (n, steps (S + 1)) rad, on each step's S + 1
        sample times (start included).
    """

    footholds: np.ndarray
    velocity: np.ndarray
    statuses: list[Status]
    messages: list[str]
    status: Status
    message: str
    steps: int
    transient_included: bool = False
    trajectory: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.statuses)

    @property
    def ok(self) -> np.ndarray:
        """Per gait: True where it was simulated to the end."""
        return np.array([s == Status.SUCCESS for s in self.statuses], dtype=bool)


# ------------------------------------------------------------------ the compiled unit
@cache
def simulation_unit(samples: int = stance.DEFAULT_SAMPLES,
                    substeps: int = stance.DEFAULT_SUBSTEPS, method: str = "rk4",
                    use_compiled: bool = True) -> tuple[Any, Any]:
    """The start and stride Functions of a simulation, compiled to C for RK4 (one library).

    Built once per process and setting; the library is cached on disk
    (:func:`gaitopt.model.codegen.compiled_library`). CVODES runs in CasADi's evaluator.
    """
    start, stride = stance.stride_functions(samples, substeps, method)
    if use_compiled and method == "rk4":
        start, stride = compiled_library(f"sim_{method}_{samples}x{substeps}", [start, stride])
    return start, stride


_local = threading.local()  # runners hold buffers: one set per thread
_build_lock = threading.Lock()


class StrideRunner:
    """The compiled start and stride of n gaits, bound once to fixed numpy buffers.

    The start's outputs (initial state and the time-only tables) are bound to the very
    arrays the stride reads, so a run is one start call and one call per stride with a few
    small copies in between (the state and foothold carried to the next stride). CasADi's
    buffers are column-major: with n gaits mapped side by side, an output of shape
    (rows, n cols) is the flat array of each column's rows in turn. Not thread-safe: use one
    runner per thread (:func:`runner` does).

    Parameters
    ----------
    start, stride : casadi.Function
        From :func:`simulation_unit`, mapped over n gaits when n > 1.
    n : int
        Number of gaits side by side.
    """

    def __init__(self, start: Any, stride: Any, n: int) -> None:
        self.n = n
        self._start_buf, self._start_eval = start.buffer()
        self._stride_buf, self._stride_eval = stride.buffer()
        self.arg = {stride.name_in(i): np.zeros(stride.nnz_in(i)) for i in range(stride.n_in())}
        self.res = {stride.name_out(i): np.zeros(stride.nnz_out(i))
                    for i in range(stride.n_out())}
        self.thb0 = np.zeros(start.nnz_in(1))
        self._start_buf.set_arg(0, memoryview(self.arg["p"]))
        self._start_buf.set_arg(1, memoryview(self.thb0))
        for i, name in enumerate(("x", "cL", "kL", "cR", "kR")):  # start -> stride, shared
            self._start_buf.set_res(i, memoryview(self.arg[name]))
        for i in range(stride.n_in()):
            self._stride_buf.set_arg(i, memoryview(self.arg[stride.name_in(i)]))
        for i in range(stride.n_out()):
            self._stride_buf.set_res(i, memoryview(self.res[stride.name_out(i)]))
        self.per = stride.size_out(0)[1] // (2 * n)  # samples + 1

    def run(self, P: np.ndarray, thb0: np.ndarray, steps: int,
            keep: bool) -> dict[str, np.ndarray]:
        """Simulate ``steps`` steps of the n gaits; raw footholds, finiteness, trajectories."""
        n, per = self.n, self.per
        self.arg["p"][:] = P.ravel(order="F")
        self.thb0[:] = thb0
        self.arg["hand"][:] = 0.0
        self._start_eval()
        strides = (steps + 1) // 2
        feet = np.empty((2 * strides + 1, n, 2))
        feet[0] = 0.0
        if keep:
            X = np.empty((n, 2 * strides, per, 2))
            com = np.empty((n, 2 * strides, per, 2))
            thb = np.empty((n, 2 * strides, per))
        Xv = self.res["X"].reshape(n, 2, per, 2)  # [gait, step, sample, component]
        cv = self.res["com"].reshape(n, 2, per, 2)
        tv = self.res["thb"].reshape(n, 2, per)
        fv = self.res["feet"].reshape(n, 2, 2)  # [gait, switch, component]
        x, x2, hand = self.arg["x"], self.res["x2"], self.arg["hand"].reshape(n, 2)
        for s in range(strides):
            self._stride_eval()
            x[:] = x2
            hand[:] = fv[:, 1]
            feet[2 * s + 1:2 * s + 3] = fv.transpose(1, 0, 2)
            if keep:
                X[:, 2 * s:2 * s + 2] = Xv
                com[:, 2 * s:2 * s + 2] = cv
                thb[:, 2 * s:2 * s + 2] = tv
        # A non-finite state inside a step propagates to its end and to the foothold grabbed
        # there (RK4 and the reset map carry NaN and inf on), so the footholds tell which
        # step failed; the kept samples are checked as well.
        finite = np.isfinite(feet[1:steps + 1]).all(axis=2)  # (steps, n)
        if keep:
            finite &= (np.isfinite(X[:, :steps]).all(axis=(2, 3))
                       & np.isfinite(com[:, :steps]).all(axis=(2, 3))).T
        out = {"feet": feet[:steps + 1], "finite": finite}
        if keep:
            out["X"] = X[:, :steps].reshape(n, steps * per, 2).transpose(0, 2, 1)
            out["com"] = com[:, :steps].reshape(n, steps * per, 2).transpose(0, 2, 1)
            out["thb"] = thb[:, :steps].reshape(n, steps * per)
        return out


def runner(samples: int, substeps: int, method: str, use_compiled: bool, n: int,
           threads: int) -> StrideRunner:
    """The :class:`StrideRunner` of a setting for n gaits, cached per thread."""
    cache = getattr(_local, "runners", None)
    if cache is None:
        cache = _local.runners = {}
    key = (samples, substeps, method, use_compiled, n, threads)
    if key not in cache:
        if len(cache) > 16:
            cache.clear()
        with _build_lock:  # building CasADi Functions is not thread-safe
            funs = simulation_unit(samples, substeps, method, use_compiled)
            if n > 1:
                funs = tuple(f.map(n, "thread", threads) if threads > 1 else f.map(n)
                             for f in funs)
            cache[key] = StrideRunner(*funs, n)
    return cache[key]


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
        for name, v, unit in (("F", F, "N"), ("C", C, "N s/m")):
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"{name} = {v:g} {unit} must be a finite number >= 0 {unit}")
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
                & (q["tp"] <= TP_MAX) & (q["F"] >= 0) & (q["C"] >= 0)
                & (np.abs(theta_b0) < math.pi / 2)
                & (lo < q["Om"] - q["Am"]) & (q["Om"] + q["Am"] < hi))
    reasons = [""] * P.shape[1]
    for i in np.flatnonzero(~good):
        reasons[i] = point_problem(*(float(q[k][i]) for k in ("Am", "Om", "phim", "tp", "F", "C")),
                                   float(theta_b0[i]), robot) or "invalid input"
    return reasons


def diverged_message(step: int, tp: float, method: str) -> str:
    """The message of a run whose state became non-finite in step ``step`` (1-based)."""
    return (f"integration failed in step {step} (t = {(step - 1) * tp / 2:.3f}.."
            f"{step * tp / 2:.3f} s): non-finite state, the motion diverged"
            + (" (fixed-step RK4 on stiff settings: try method 'cvodes')"
               if method == "rk4" else ""))


def _first_line(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    informative = [ln for ln in lines if "returned" in ln] or lines
    return informative[-1] if informative else type(exc).__name__


# ------------------------------------------------------------------ the batch core
def simulate_batch(P: np.ndarray, theta_b0: np.ndarray | float = 0.0, *, steps: int = 8,
                   robot: RobotParams | None = None, method: str = "rk4",
                   samples: int = stance.DEFAULT_SAMPLES,
                   substeps: int = stance.DEFAULT_SUBSTEPS, use_compiled: bool = True,
                   threads: int = 1, trajectories: bool = False) -> BatchResult:
    """Simulate many gaits from rest, left hand attached at the origin: the core of gaitopt.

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
        sub = _run(P[:, idx], thb0[idx], steps, method, samples, substeps, use_compiled,
                   threads, trajectories)
        for j, i in enumerate(idx):
            if sub["error"][j]:
                reasons[i] = sub["error"][j]
        feet[:, idx] = sub["feet"]
        for k in traj:
            traj[k][idx] = sub[k]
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


def _run(P: np.ndarray, thb0: np.ndarray, steps: int, method: str, samples: int,
         substeps: int, use_compiled: bool, threads: int, keep: bool) -> dict[str, Any]:
    """The loop over strides for valid gaits; a failed evaluation retries gait by gait."""
    try:
        return _run_columns(P, thb0, steps, method, samples, substeps, use_compiled,
                            threads, keep)
    except RuntimeError as exc:
        if P.shape[1] == 1:
            return _failed_run(P, steps, samples, keep, f"integrator failed: {_first_line(exc)}")
    parts = [_run(P[:, j:j + 1], thb0[j:j + 1], steps, method, samples, substeps,
                  use_compiled, 1, keep) for j in range(P.shape[1])]
    out = {"error": [e for p in parts for e in p["error"]],
           "feet": np.concatenate([p["feet"] for p in parts], axis=1)}
    for k in ("X", "com", "thb"):
        if keep:
            out[k] = np.concatenate([p[k] for p in parts], axis=0)
    return out


def _failed_run(P: np.ndarray, steps: int, samples: int, keep: bool, why: str) -> dict[str, Any]:
    n, per = P.shape[1], samples + 1
    feet = np.full((steps + 1, n, 2), np.nan)
    feet[0] = 0.0  # the first foothold is the origin
    out: dict[str, Any] = {"error": [why] * n, "feet": feet}
    if keep:
        out.update(X=np.full((n, 2, steps * per), np.nan), com=np.full((n, 2, steps * per), np.nan),
                   thb=np.full((n, steps * per), np.nan))
    return out


def _run_columns(P: np.ndarray, thb0: np.ndarray, steps: int, method: str, samples: int,
                 substeps: int, use_compiled: bool, threads: int,
                 keep: bool) -> dict[str, Any]:
    n = P.shape[1]
    raw = runner(samples, substeps, method, use_compiled, n, threads).run(P, thb0, steps, keep)
    feet, bad = raw["feet"], ~raw["finite"]
    errors = [""] * n
    tp = model.unpack(P)["tp"]
    for j in np.flatnonzero(bad.any(axis=0)):
        first = int(np.argmax(bad[:, j]))
        errors[j] = diverged_message(first + 1, float(tp[j]), method)
        feet[first + 1:, j] = np.nan
    raw["error"] = errors
    return raw


def _check_settings(steps: int, method: str, samples: int, substeps: int, threads: int) -> None:
    for name, v, lo, hi in (("steps", steps, 1, MAX_STEPS), ("samples", samples, 1, 10_000),
                            ("substeps", substeps, 1, 10_000), ("threads", threads, 1, 256)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            raise InputError(f"{name} must be an integer in {lo}..{hi}, got {v!r}")
    if method not in ("rk4", "cvodes"):
        raise InputError(f"method must be 'rk4' or 'cvodes', got {method!r}")


# ------------------------------------------------------------------ one gait
def simulate(gait: Gait, robot: RobotParams | None = None, steps: int = 8,
             theta_b0: float = 0.0, method: str = "rk4",
             samples: int = stance.DEFAULT_SAMPLES, substeps: int = stance.DEFAULT_SUBSTEPS,
             use_compiled: bool = True) -> SimResult:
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
    sub = _run(P, np.array([float(theta_b0)]), steps, method, samples, substeps,
               use_compiled, 1, True)
    return _assemble(gait, robot, steps, float(theta_b0), samples, sub, method)


def _assemble(gait: Gait, robot: RobotParams, steps: int, theta_b0: float, samples: int,
              sub: dict[str, Any], method: str) -> SimResult:
    per = samples + 1
    error = sub["error"][0]
    feet = sub["feet"][:, 0]
    done = steps
    if error:
        finite = np.isfinite(feet).all(axis=1)
        done = int(np.argmin(finite)) - 1 if not finite.all() else 0
        done = max(done, 0)
    status = Status.FAILED if error else Status.SUCCESS
    message = error or f"simulated {steps} steps"
    footholds = feet[:done + 1]
    n = done * per
    X, com, thb = sub["X"][0][:, :n], sub["com"][0][:, :n].T, sub["thb"][0][:n]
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
    return SimResult(gait=gait, steps=steps, t=t.ravel(), theta=X[0], theta_dot=X[1],
                     hand=hand, com=com, theta_b=thb, footholds=footholds,
                     stride_velocity=stride_v.reshape(-1, 2), velocity=velocity, status=status,
                     message=message, transient_included=transient, theta_b0=theta_b0,
                     robot=robot)


def arm_state(result: SimResult, t: np.ndarray) -> dict[str, np.ndarray]:
    """Arm lengths uL, uR (m) and sprawl theta_m (rad) of a simulated gait at times t (s)."""
    p = model.param_vector(result.gait, result.robot)
    k = model.kinematics()(t=np.atleast_1d(t)[None, :], p=p)
    return {name: np.array(k[name]).ravel() for name in ("uL", "uR", "thm")}
