"""Can the robot execute a gait? Motor effort, claw engagement, claw time, validated range.

The same measures the optimiser constrains (:mod:`gaitopt.optim.terms`), evaluated for any
gait from a forward simulation: the run from the upright start settles onto the periodic
orbit within a few strides (section 7), and its last stride, sampled at every RK4 step, is
the orbit's. :func:`check_gait` gives per motor the peak voltage, the peak current and the
RMS current over that stride (:func:`gaitopt.model.motor_effort`); for each grab of the
stride the hook speed and the slide of the slipping-grab model (:mod:`gaitopt.model.claw`);
the climb that slipping grabs leave; and the list of the robot file's limits the gait
violates. ``gaitopt export`` refuses a gait with violations. A gait whose grabs slip but
that keeps at least ``[claw] min_headway`` of its climb along its heading is not refused:
it is marked ``slipping`` (the robot climbed such gaits, slower than the model).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.freeform import K_MAX, FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.model import freeform as ff
from gaitopt.model import stance
from gaitopt.model.params import param_vector
from gaitopt.sim.freeform import freeform_params, simulate_gait
from gaitopt.sim.results import SimResult

CHECK_STEPS = 20  # steps of the checking simulation: its last stride is on the orbit
TOLERANCE = 1e-4  # relative: a gait the optimiser put on a limit is on it, not beyond
#: Slowest climb (m/s) whose share kept with slipping grabs is judged: a gait that stands
#: still has no headway to lose.
MIN_SPEED = 1e-3


def grab_table(result: SimResult) -> list[dict[str, Any]]:
    """The claw engagement measures at every grab of a simulated run.

    Returns
    -------
    list of dict
        Per switch k (after step k + 1): ``step`` (1-based step that ends), ``hand`` that
        grabs (``"L"``/``"R"``), ``t_s`` (s), ``hook_speed`` (m/s, the grabbing hand's
        velocity relative to the wall along its arm, > 0 away from the body: against the
        hooks), ``slip_m`` (the slide before the hooks hold, m, by the robot file's
        ``[claw]``), ``rise_speed`` (upward speed, m/s), ``speed`` and ``velocity`` of the
        hand (m/s).
    """
    done = len(result.footholds) - 1
    if done < 1 or len(result.t) == 0:
        return []
    per = len(result.t) // done
    k = np.arange(done)
    last = k * per + per - 1  # each step's last sample: the state just before its switch
    states = np.vstack([result.theta[last], result.theta_dot[last]])
    sides = np.where(k % 2 == 0, model.LEFT, model.RIGHT)
    rob = result.robot
    if rob is None:
        raise ValueError("the result carries no robot: simulate records it")
    out = grab_measures(result.gait, rob, result.t[last], states, sides)
    return [{"step": int(i + 1), "hand": "R" if sides[i] == model.LEFT else "L",
             "t_s": float(result.t[last[i]]), "hook_speed": float(out["hook"][i]),
             "slip_m": float(out["slip"][i]), "rise_speed": float(out["rise"][i]),
             "speed": float(out["speed"][i]), "velocity": out["velocity"][i].tolist()}
            for i in range(done)]


def grab_measures(gait: Gait | FreeFormGait, robot: RobotParams, times: np.ndarray,
                  states: np.ndarray, sides: np.ndarray) -> dict:
    """:func:`gaitopt.model.claw.grabs` of a gait of either family (with the robot file's
    claws: ``slip`` is each grab's slide)."""
    claw = (robot.claw_catch_speed, robot.claw_slip_time)
    if not isinstance(gait, FreeFormGait):
        return model.grabs(param_vector(gait, robot), times, states, sides, claw)
    n = len(times)
    p, h = freeform_params(gait, robot)
    v, rise, speed, hook, e_arm = ff.grab_velocity(K_MAX).map(n)(
        np.asarray(states, float).reshape(2, n), np.asarray(sides, float)[None, :],
        np.asarray(times, float)[None, :], p, h)
    hook = np.array(hook).ravel()
    return {"velocity": np.array(v).T, "rise": np.array(rise).ravel(),
            "speed": np.array(speed).ravel(), "hook": hook, "e_arm": np.array(e_arm).T,
            "slip": model.claw_slip(hook, *claw)}


def effort_along(gait: Gait | FreeFormGait, robot: RobotParams, X: np.ndarray, sides: np.ndarray,
                 t: np.ndarray) -> dict[str, np.ndarray]:
    """Motor voltage ``V`` (V), current ``i`` (A) (3 x n, rows L, R, S) and the wall's force on
    the attached hand ``F`` (N, 2 x n) at n stance states X (2 x n) on hands ``sides`` at
    gait times t (s): :func:`gaitopt.model.drive.effort_and_force` or its free-form twin."""
    n = X.shape[1]
    drive, motor = np.array([robot.home_sprawl, robot.N, robot.Ns]), model.motor_vector(robot)
    side = np.asarray(sides, float)[None, :]
    if isinstance(gait, FreeFormGait):
        p, h = freeform_params(gait, robot)
        out = ff.effort_and_force(None, K_MAX).map(n)(X, side, t[None, :], p, h, drive, motor)
    else:
        out = model.effort_and_force().map(n)(X, side, t[None, :], param_vector(gait, robot),
                                              drive, motor)
    return {"V": np.array(out[0]), "i": np.array(out[1]), "F": np.array(out[4])}


@dataclass
class GaitCheck(Result):
    """What the robot needs for a gait, and which limits it breaks.

    Attributes
    ----------
    gait : Gait
        The gait checked.
    status : Status
        ``"success"`` (the checking simulation ran) or ``"failed"``.
    message : str
        What was checked, or why the check failed.
    peak_voltage_V, peak_current_A, rms_current_A : dict
        Peak abs(voltage) (V), peak abs(current) (A) and RMS current (A) per motor (``L``,
        ``R``, ``S``) on the steady stride, at every RK4 step.
    grabs : list of dict
        The claw engagement at the two grabs of the steady stride (:func:`grab_table`).
    velocity, slip_velocity : ndarray, shape (2,)
        The climb with clean grabs (the model's) and with slipping grabs, m/s.
    headway_kept : float
        The share of the clean climb along its heading that slipping grabs keep
        (``slip_velocity . v / |v|^2``; 1 for clean grabs).
    violations : list of str
        One line per violated limit, naming the robot-file key.
    outside_validated : list of str
        Where the gait leaves the ``[validated]`` ranges (a warning, not a violation).
    """

    gait: Gait | FreeFormGait
    status: Status
    message: str = ""
    peak_voltage_V: dict[str, float] = field(default_factory=dict)
    peak_current_A: dict[str, float] = field(default_factory=dict)
    rms_current_A: dict[str, float] = field(default_factory=dict)
    grabs: list[dict[str, Any]] = field(default_factory=list)
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    slip_velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    headway_kept: float = 1.0
    violations: list[str] = field(default_factory=list)
    outside_validated: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No limit is violated."""
        return self.success and not self.violations

    @property
    def slipping(self) -> bool:
        """Some grab of the steady stride slides before its hooks hold."""
        return any(g["slip_m"] > 0 for g in self.grabs)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (units: V, A, m/s, m, s)."""
        return {**super().to_dict(), "peak_voltage_V": self.peak_voltage_V,
                "peak_current_A": self.peak_current_A, "rms_current_A": self.rms_current_A,
                "grabs": self.grabs, "slipping": self.slipping,
                "velocity": self.velocity.tolist(),
                "slip_velocity": self.slip_velocity.tolist(),
                "headway_kept": self.headway_kept, "violations": self.violations,
                "extrapolated": bool(self.outside_validated),
                "outside_validated": self.outside_validated}


def steady_stride(gait: Gait | FreeFormGait, robot: RobotParams, steps: int = CHECK_STEPS
                  ) -> tuple[SimResult, dict[str, np.ndarray]]:
    """The last stride of a run from the upright start, sampled at every RK4 step of the
    default simulation (its start, every step's end, the states just before each switch):
    the run and ``X`` (2 x n), ``side`` (n,), ``t`` (n, s; gait time of the run) with
    :func:`effort_along`'s ``V``, ``i`` and ``F`` there (empty when the run failed)."""
    rk4 = stance.DEFAULT_SAMPLES * stance.DEFAULT_SUBSTEPS
    res = simulate_gait(gait, robot, steps=steps, samples=rk4, substeps=1, use_compiled=False)
    if not res.success:
        z = np.zeros((3, 0))
        return res, {"X": np.zeros((2, 0)), "side": np.zeros(0), "t": np.zeros(0), "V": z,
                     "i": z, "F": np.zeros((2, 0))}
    per = rk4 + 1
    sel = slice((steps - 2) * per, steps * per)
    X = np.vstack([res.theta[sel], res.theta_dot[sel]])
    side, t = res.hand[sel].astype(float), res.t[sel]
    return res, {"X": X, "side": side, "t": t, **effort_along(gait, robot, X, side, t)}


def steady_effort(gait: Gait | FreeFormGait, robot: RobotParams,
                  steps: int = CHECK_STEPS) -> tuple[SimResult, np.ndarray, np.ndarray]:
    """Voltage (V) and current (A) of each motor (3 x n) over the last stride of a run.

    The run from the upright start, sampled at every RK4 step of the default simulation
    (:func:`steady_stride`).
    """
    res, st = steady_stride(gait, robot, steps)
    return res, st["V"], st["i"]


def rms_current(i: np.ndarray) -> np.ndarray:
    """RMS of each motor's current (A) over a stride sampled at its RK4 steps (3 x n).

    Each step's grid has its start and end (2 (S + 1) samples for S intervals per step):
    the trapezoidal mean of i^2 over the stride's time.
    """
    n = i.shape[1] // 2  # samples per step
    sq = i.reshape(3, 2, n) ** 2
    mean = ((sq[:, :, 1:] + sq[:, :, :-1]) / 2).mean(axis=2).mean(axis=1)
    return np.sqrt(mean)


def check_gait(gait: Gait | FreeFormGait, robot: RobotParams,
               hardware: bool = True) -> GaitCheck:
    """Motor effort and claw engagement of a gait, and the limits it violates.

    Parameters
    ----------
    gait : Gait
        The gait.
    robot : RobotParams
        Robot description: ``[motor]`` constants, ``current_rms_max`` and
        ``current_peak_max``, ``[limits] voltage_margin``, ``[claw]`` close time and the
        slipping-grab model (``catch_speed``, ``slip_time_s``, ``min_headway``),
        ``[controller] claw_overlap_s``, ``[validated]``.
    hardware : bool
        Check the hardware limits (False: report the measures only).
    """
    out = GaitCheck(gait=gait, status=Status.SUCCESS,
                    message=f"steady stride of a {CHECK_STEPS}-step run, every RK4 step",
                    outside_validated=gait.outside_validated(robot))
    res, V, i = steady_effort(gait, robot)
    slipping = (simulate_gait(gait, robot, steps=CHECK_STEPS, claw_slip=True) if res.success
                else res)
    if not (res.success and slipping.success):
        why = res.message if not res.success else slipping.message
        out.status, out.message = Status.FAILED, f"the checking simulation failed: {why}"
        out.violations.append(out.message)
        return out
    out.peak_voltage_V = dict(zip(MOTORS, np.abs(V).max(axis=1).tolist()))
    out.peak_current_A = dict(zip(MOTORS, np.abs(i).max(axis=1).tolist()))
    out.rms_current_A = dict(zip(MOTORS, rms_current(i).tolist()))
    out.grabs = grab_table(res)[-2:]
    out.velocity, out.slip_velocity = res.velocity, slipping.velocity
    v2 = float(np.dot(res.velocity, res.velocity))
    if math.sqrt(v2) >= MIN_SPEED:
        out.headway_kept = float(np.dot(slipping.velocity, res.velocity) / v2)
    if not hardware:
        return out
    out.violations += _effort_violations(out, robot) + _claw_violations(out, gait, robot)
    return out


def _effort_violations(out: GaitCheck, robot: RobotParams) -> list[str]:
    src, tol = robot.source, 1 + TOLERANCE
    vlim = robot.voltage_margin * robot.voltage_max
    lines = []
    for m in MOTORS:
        if out.peak_voltage_V[m] > vlim * tol:
            lines.append(f"motor {m} needs {out.peak_voltage_V[m]:.2f} V, above "
                         f"limits.voltage_margin x motor.voltage_max = {robot.voltage_margin:g} "
                         f"x {robot.voltage_max:g} V = {vlim:.2f} V of {src}")
        if out.peak_current_A[m] > robot.current_peak_max * tol:
            lines.append(f"motor {m} needs a peak current of {out.peak_current_A[m]:.2f} A, "
                         f"above motor.current_peak_max = {robot.current_peak_max:g} A of {src}")
        if out.rms_current_A[m] > robot.current_rms_max * tol:
            lines.append(f"motor {m} needs an RMS current of {out.rms_current_A[m]:.2f} A over "
                         f"a stride, above motor.current_rms_max = {robot.current_rms_max:g} A "
                         f"of {src}")
    return lines


def _claw_violations(out: GaitCheck, gait: Gait | FreeFormGait,
                     robot: RobotParams) -> list[str]:
    src, lines = robot.source, []
    if out.headway_kept < robot.claw_min_headway - TOLERANCE:
        hooks = ", ".join(f"{g['hand']} {g['hook_speed']:+.3f} m/s" for g in out.grabs)
        slides = ", ".join(f"{1e3 * g['slip_m']:.0f}" for g in out.grabs)
        lines.append(
            f"the claws slip: the grabbing hands meet the wall at {hooks} along the arm, above "
            f"claw.catch_speed = {robot.claw_catch_speed:g} m/s, and slide {slides} mm "
            f"(claw.slip_time_s = {robot.claw_slip_time:g} s), so the gait keeps "
            f"{100 * out.headway_kept:.0f} % of its climb, below claw.min_headway = "
            f"{100 * robot.claw_min_headway:.0f} % of {src}")
    need = robot.claw_close_time + robot.claw_overlap
    if gait.tp / 2 < need * (1 - 1e-12) - 1e-12:
        lines.append(
            f"a step of tp/2 = {gait.tp / 2:.3g} s is shorter than claw.close_time_s + "
            f"controller.claw_overlap_s = {need:.3g} s of {src}")
    return lines


def effort_text(check: Any, robot: RobotParams) -> list[str]:
    """Text lines: peak voltage and current per motor against their limits, the grabs."""
    V, i = check.peak_voltage_V, check.peak_current_A
    if not V:
        return []
    vlim = robot.voltage_margin * robot.voltage_max
    rms = getattr(check, "rms_current_A", {}) or {}
    lines = [f"motor effort (peak along the orbit): voltage L {V['L']:.2f} V, R {V['R']:.2f} V,"
             f" S {V['S']:.2f} V (limit {vlim:.1f} V); current L {i['L']:.2f} A, R "
             f"{i['R']:.2f} A, S {i['S']:.2f} A (limit {robot.current_peak_max:g} A)"
             + (f", RMS L {rms['L']:.2f} A, R {rms['R']:.2f} A, S {rms['S']:.2f} A (limit "
                f"{robot.current_rms_max:g} A)" if rms else "")]
    if check.grabs:
        text = ", ".join(f"{g['hand']} {g['hook_speed']:+.3f} m/s" for g in check.grabs)
        lines.append(f"claw engagement: hook speed {text} (catch speed "
                     f"{robot.claw_catch_speed:g} m/s; > 0: the hand moves away from the body "
                     "along its arm as it grabs)")
        if any(g.get("slip_m", 0) > 0 for g in check.grabs):
            kept = getattr(check, "headway_kept", None)
            lines.append("slipping grabs: the hands slide " + ", ".join(
                f"{g['hand']} {1e3 * g['slip_m']:.0f} mm" for g in check.grabs)
                + " before the hooks hold" + (f"; the climb keeps {100 * kept:.0f} % along its "
                                              "heading" if kept is not None else ""))
    return lines


__all__ = ["CHECK_STEPS", "GaitCheck", "check_gait", "effort_along", "effort_text",
           "grab_measures", "grab_table", "rms_current", "steady_effort", "steady_stride"]
