"""Can the robot execute a gait? Motor effort, claw engagement, claw time, validated range.

The same measures the optimiser constrains (:mod:`gaitopt.optim.terms`), evaluated for any
gait from a forward simulation: the run from the upright start settles onto the periodic
orbit within a few strides (section 7), and its last stride, sampled at every RK4 step, is
the orbit's. :func:`check_gait` gives the peak voltage and current per motor
(:func:`gaitopt.model.motor_effort`), the claw engagement measure at each grab of that stride
(:func:`gaitopt.model.grab_velocity`), and the list of the robot file's limits the gait
violates; ``gaitopt export`` refuses a gait with violations.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.gait import Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.model import stance
from gaitopt.model.params import param_vector
from gaitopt.sim.results import SimResult
from gaitopt.sim.sinusoid import simulate

CHECK_STEPS = 20  # steps of the checking simulation: its last stride is on the orbit
TOLERANCE = 1e-4  # relative: a gait the optimiser put on a limit is on it, not beyond


def grab_table(result: SimResult) -> list[dict[str, Any]]:
    """The claw engagement measure at every grab of a simulated run.

    Returns
    -------
    list of dict
        Per switch k (after step k + 1): ``step`` (1-based step that ends), ``hand`` that
        grabs (``"L"``/``"R"``), ``t_s`` (s), ``rise_speed`` (upward speed of the grabbing
        hand relative to the wall, m/s), ``speed`` and ``velocity`` of the hand (m/s).
    """
    done = len(result.footholds) - 1
    if done < 1 or len(result.t) == 0:
        return []
    per = len(result.t) // done
    k = np.arange(done)
    last = k * per + per - 1  # each step's last sample: the state just before its switch
    states = np.vstack([result.theta[last], result.theta_dot[last]])
    sides = np.where(k % 2 == 0, model.LEFT, model.RIGHT)
    out = model.grabs(param_vector(result.gait, result.robot), result.t[last], states, sides)
    return [{"step": int(i + 1), "hand": "R" if sides[i] == model.LEFT else "L",
             "t_s": float(result.t[last[i]]), "rise_speed": float(out["rise"][i]),
             "speed": float(out["speed"][i]), "velocity": out["velocity"][i].tolist()}
            for i in range(done)]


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
    peak_voltage_V, peak_current_A : dict
        Peak abs(voltage) (V) and abs(current) (A) per motor (``L``, ``R``, ``S``) on the steady
        stride, at every RK4 step.
    grabs : list of dict
        The claw engagement at the two grabs of the steady stride (:func:`grab_table`).
    violations : list of str
        One line per violated limit, naming the robot-file key.
    outside_validated : list of str
        Where the gait leaves the ``[validated]`` ranges (a warning, not a violation).
    """

    gait: Gait
    status: Status
    message: str = ""
    peak_voltage_V: dict[str, float] = field(default_factory=dict)
    peak_current_A: dict[str, float] = field(default_factory=dict)
    grabs: list[dict[str, Any]] = field(default_factory=list)
    violations: list[str] = field(default_factory=list)
    outside_validated: list[str] = field(default_factory=list)

    @property
    def ok(self) -> bool:
        """No limit is violated."""
        return self.success and not self.violations

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (units: V, A, m/s, s)."""
        return {**super().to_dict(), "peak_voltage_V": self.peak_voltage_V,
                "peak_current_A": self.peak_current_A, "grabs": self.grabs,
                "violations": self.violations, "extrapolated": bool(self.outside_validated),
                "outside_validated": self.outside_validated}


def steady_effort(gait: Gait, robot: RobotParams,
                  steps: int = CHECK_STEPS) -> tuple[SimResult, np.ndarray, np.ndarray]:
    """Voltage (V) and current (A) of each motor (3 x n) over the last stride of a run.

    The run from the upright start, sampled at every RK4 step of the default simulation.
    """
    rk4 = stance.DEFAULT_SAMPLES * stance.DEFAULT_SUBSTEPS
    res = simulate(gait, robot, steps=steps, samples=rk4, substeps=1, use_compiled=False)
    if not res.success:
        return res, np.zeros((3, 0)), np.zeros((3, 0))
    per = rk4 + 1
    sel = slice((steps - 2) * per, steps * per)
    X = np.vstack([res.theta[sel], res.theta_dot[sel]])
    V, i = model.motor_effort().map(X.shape[1])(
        X, res.hand[sel][None, :].astype(float), res.t[sel][None, :],
        param_vector(gait, robot), np.array([robot.home_sprawl, robot.N, robot.Ns]),
        model.motor_vector(robot))[:2]
    return res, np.array(V), np.array(i)


def check_gait(gait: Gait, robot: RobotParams, hardware: bool = True) -> GaitCheck:
    """Peak motor effort and claw engagement of a gait, and the limits it violates.

    Parameters
    ----------
    gait : Gait
        The gait.
    robot : RobotParams
        Robot description: ``[motor]`` constants and ``current_max``, ``[limits]
        voltage_margin``, ``[claw]`` close time and ``grab_rise_speed_max``,
        ``[controller] claw_overlap_s``, ``[validated]``.
    hardware : bool
        Check the hardware limits (False: report the measures only).
    """
    out = GaitCheck(gait=gait, status=Status.SUCCESS,
                    message=f"steady stride of a {CHECK_STEPS}-step run, every RK4 step",
                    outside_validated=gait.outside_validated(robot))
    res, V, i = steady_effort(gait, robot)
    if not res.success:
        out.status, out.message = Status.FAILED, f"the checking simulation failed: {res.message}"
        out.violations.append(out.message)
        return out
    out.peak_voltage_V = dict(zip(MOTORS, np.abs(V).max(axis=1).tolist()))
    out.peak_current_A = dict(zip(MOTORS, np.abs(i).max(axis=1).tolist()))
    out.grabs = grab_table(res)[-2:]
    if not hardware:
        return out
    src, tol = robot.source, 1 + TOLERANCE
    vlim = robot.voltage_margin * robot.voltage_max
    for m in MOTORS:
        if out.peak_voltage_V[m] > vlim * tol:
            out.violations.append(
                f"motor {m} needs {out.peak_voltage_V[m]:.2f} V, above limits.voltage_margin x "
                f"motor.voltage_max = {robot.voltage_margin:g} x {robot.voltage_max:g} V = "
                f"{vlim:.2f} V of {src}")
        if out.peak_current_A[m] > robot.current_max * tol:
            out.violations.append(f"motor {m} needs {out.peak_current_A[m]:.2f} A, above "
                                  f"motor.current_max = {robot.current_max:g} A of {src}")
    for gr in out.grabs:
        if gr["rise_speed"] > robot.grab_rise_speed_max + TOLERANCE * max(
                1.0, abs(robot.grab_rise_speed_max)):
            out.violations.append(
                f"the {gr['hand']} hand grabs rising at {gr['rise_speed']:+.3f} m/s, above "
                f"claw.grab_rise_speed_max = {robot.grab_rise_speed_max:g} m/s of {src}")
    need = robot.claw_close_time + robot.claw_overlap
    if gait.tp / 2 < need * (1 - 1e-12) - 1e-12:
        out.violations.append(
            f"a step of tp/2 = {gait.tp / 2:.3g} s is shorter than claw.close_time_s + "
            f"controller.claw_overlap_s = {need:.3g} s of {src}")
    return out


def effort_text(check: Any, robot: RobotParams) -> list[str]:
    """Text lines: peak voltage and current per motor against their limits, the grabs."""
    V, i = check.peak_voltage_V, check.peak_current_A
    if not V:
        return []
    vlim = robot.voltage_margin * robot.voltage_max
    lines = [f"motor effort (peak along the orbit): voltage L {V['L']:.2f} V, R {V['R']:.2f} V,"
             f" S {V['S']:.2f} V (limit {vlim:.1f} V); current L {i['L']:.2f} A, R "
             f"{i['R']:.2f} A, S {i['S']:.2f} A (limit {robot.current_max:g} A)"]
    if check.grabs:
        lines.append("claw engagement: grab rise speed " + ", ".join(
            f"{g['hand']} {g['rise_speed']:+.3f} m/s" for g in check.grabs)
            + f" (limit {robot.grab_rise_speed_max:+g} m/s; > 0: the hand rises as it grabs)")
    return lines


__all__ = ["CHECK_STEPS", "GaitCheck", "check_gait", "effort_text", "grab_table",
           "steady_effort"]
