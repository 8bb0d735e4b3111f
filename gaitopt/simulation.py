"""Forward simulation of the hybrid model: stance phases chained by the reset map."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import lru_cache

import casadi as ca
import numpy as np

from gaitopt import model

from gaitopt.model import stance
from gaitopt.model.codegen import NumpyCaller, compiled
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.model.params import param_vector
from gaitopt.core.robot import RobotParams, load_robot

SUCCESS = "success"
FAILED = "failed"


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
class SimResult(Climb):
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
    status : str
        ``"success"`` or ``"failed"``.
    message : str
        Human-readable outcome.
    """

    gait: Gait
    steps: int
    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    hand: np.ndarray
    com: np.ndarray
    theta_b: np.ndarray
    footholds: np.ndarray
    stride_velocity: np.ndarray
    velocity: np.ndarray
    status: str
    message: str
    transient_included: bool = False
    theta_b0: float = 0.0
    robot: RobotParams | None = field(default=None, repr=False)

    @property
    def success(self) -> bool:
        """True when every step was integrated to the end."""
        return self.status == SUCCESS


@lru_cache(maxsize=None)
def simulator(steps: int, samples: int = stance.DEFAULT_SAMPLES,
              substeps: int = stance.DEFAULT_SUBSTEPS, method: str = "rk4",
              use_compiled: bool = True) -> ca.Function:
    """The chained simulation Function of :func:`gaitopt.model.stance.chain_map`, compiled for RK4.

    Built (and for RK4 compiled to C, cached on disk) once per process and setting.
    """
    fun = stance.chain_map(steps, samples, substeps, method)
    return compiled(fun) if use_compiled and method == "rk4" else fun


@lru_cache(maxsize=None)
def _caller(steps: int, samples: int, substeps: int, method: str,
            use_compiled: bool) -> NumpyCaller:
    return NumpyCaller(simulator(steps, samples, substeps, method, use_compiled))


def steady_velocity(footholds: np.ndarray, tp: float) -> tuple[np.ndarray, bool]:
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


def simulate(gait: Gait, robot: RobotParams | None = None, steps: int = 8,
             theta_b0: float = 0.0, method: str = "rk4",
             samples: int = stance.DEFAULT_SAMPLES, substeps: int = stance.DEFAULT_SUBSTEPS,
             use_compiled: bool = True) -> SimResult:
    """Simulate a gait from rest, left hand attached at the origin.

    Parameters
    ----------
    gait : Gait
        Gait parameters (Am, Om, phim in rad; tp in s).
    robot : RobotParams, optional
        Robot description; default: the paper's robot.
    steps : int
        Number of stance phases (>= 1).
    theta_b0 : float
        Initial body orientation, rad (0 = upright); the initial stance rate is 0.
    method : {"rk4", "cvodes"}
        Integrator: fixed-step RK4 (compiled C, fast) or CVODES (rtol 1e-10, reference).
    samples : int
        Output samples per step (>= 1).
    substeps : int
        RK4 steps per sample interval (>= 1).
    use_compiled : bool
        Compile the RK4 step map to C (cached on disk); False evaluates it in CasADi.

    Returns
    -------
    SimResult

    Raises
    ------
    InputError
        For a bad argument (the message names it and the allowed range).
    """
    robot = load_robot() if robot is None else robot
    _check_args(gait, robot, steps, theta_b0, method, samples, substeps)
    p = param_vector(gait, robot)
    fun = _caller(steps, samples, substeps, method, use_compiled)
    status, message = SUCCESS, f"simulated {steps} steps"
    try:
        out = fun(p, theta_b0)
    except RuntimeError as exc:
        return _assemble(gait, robot, steps, theta_b0, samples, None, FAILED,
                         f"integrator failed: {_first_line(exc)}")
    X, com, thb, footholds = out
    per_step = samples + 1
    bad = ~(np.isfinite(X).all(axis=0) & np.isfinite(com).all(axis=0) & np.isfinite(thb[0]))
    bad_step = bad.reshape(steps, per_step).any(axis=1) | ~np.isfinite(footholds[:, 1:]).all(axis=0)
    done = steps
    if bad_step.any():
        done = int(np.argmax(bad_step))
        status = FAILED
        message = (f"integration failed in step {done + 1} (t = {done * gait.tp / 2:.3f}.."
                   f"{(done + 1) * gait.tp / 2:.3f} s): non-finite state, the motion diverged"
                   + (" (fixed-step RK4 on stiff settings: try method 'cvodes')"
                      if method == "rk4" else ""))
    n = done * per_step
    data = {"X": X[:, :n], "com": com[:, :n].T, "thb": thb[0, :n], "footholds": footholds[:, :done + 1].T}
    return _assemble(gait, robot, steps, theta_b0, samples, data, status, message)


def _first_line(exc: Exception) -> str:
    lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
    informative = [ln for ln in lines if "returned" in ln] or lines
    return informative[-1] if informative else type(exc).__name__


def _assemble(gait: Gait, robot: RobotParams, steps: int, theta_b0: float, samples: int,
              data: dict[str, np.ndarray] | None, status: str, message: str) -> SimResult:
    if data is None:
        data = {"X": np.zeros((2, 0)), "com": np.zeros((0, 2)), "thb": np.zeros(0),
                "footholds": np.zeros((1, 2))}
    footholds = data["footholds"]
    done = len(footholds) - 1
    half = gait.tp / 2
    t = (np.arange(done)[:, None] + np.linspace(0.0, 1.0, samples + 1)[None, :]) * half
    hand = np.repeat(np.where(np.arange(done) % 2 == 0, model.LEFT, model.RIGHT), samples + 1)
    if status == SUCCESS:
        velocity, transient = steady_velocity(footholds, gait.tp)
        if transient:
            message += "; fewer than 4 steps, so the velocity includes the first-stride transient"
    else:
        velocity, transient = np.full(2, np.nan), False
    strides = done // 2
    stride_v = (footholds[2:2 * strides + 1:2] - footholds[0:2 * strides - 1:2]) / gait.tp
    return SimResult(gait=gait, steps=steps, t=t.ravel(), theta=data["X"][0],
                     theta_dot=data["X"][1], hand=hand, com=data["com"], theta_b=data["thb"],
                     footholds=footholds, stride_velocity=stride_v.reshape(-1, 2),
                     velocity=velocity, status=status, message=message,
                     transient_included=transient, theta_b0=theta_b0, robot=robot)


def _check_args(gait: Gait, robot: RobotParams, steps: int, theta_b0: float, method: str,
                samples: int, substeps: int) -> None:
    if not isinstance(gait, Gait):
        raise InputError(f"gait must be a gaitopt.Gait, got {type(gait).__name__}")
    if not isinstance(robot, RobotParams):
        raise InputError(f"robot must be a gaitopt.RobotParams, got {type(robot).__name__}")
    for name, v, lo in (("steps", steps, 1), ("samples", samples, 1), ("substeps", substeps, 1)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < lo:
            raise InputError(f"{name} must be an integer >= {lo}, got {v!r}")
    if not (isinstance(theta_b0, (int, float)) and math.isfinite(theta_b0)
            and abs(theta_b0) < math.pi / 2):
        raise InputError(f"theta_b0 must be a finite angle in (-90, 90) deg, got {theta_b0!r} rad")
    if method not in ("rk4", "cvodes"):
        raise InputError(f"method must be 'rk4' or 'cvodes', got {method!r}")
    gait.check_geometry(robot)


def arm_state(result: SimResult, t: np.ndarray) -> dict[str, np.ndarray]:
    """Arm lengths uL, uR (m) and sprawl theta_m (rad) of a simulated gait at times t (s)."""
    p = param_vector(result.gait, result.robot)
    k = model.kinematics()(t=np.atleast_1d(t)[None, :], p=p)
    return {name: np.array(k[name]).ravel() for name in ("uL", "uR", "thm")}
