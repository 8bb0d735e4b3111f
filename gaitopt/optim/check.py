"""The closed loop as the final check of an optimised gait.

The gait is exported in memory (:func:`gaitopt.export.setpoint_table.setpoints`) and the robot's
position loop is run on it against the motor models and the climbing model
(:func:`gaitopt.sim.closedloop.run_closed_loop`): the climb it achieves against the
orbit's, the voltage and current the motors draw against what the optimiser planned for,
and the tracking errors.

The optimiser's effort is the steady motor relation along the exact orbit; the closed loop
adds the loop's own ripple (encoder counts, the derivative term), a few tenths of a volt and
ampere at the tick rate. Peaks are therefore compared on the closed loop's moving average
over :data:`SMOOTH_S` (and reported raw as well), over the strides after the first two
(the run starts upright, not on the orbit).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.export import setpoints
from gaitopt.sim.closedloop import ClosedLoopResult, run_closed_loop

SMOOTH_S = 0.005  # s, moving-average window of the closed loop's voltage and current
SETTLE_STRIDES = 2  # strides left out before the peaks are taken


@dataclass
class ClosedLoopCheck(Result):
    """Outcome of :func:`closed_loop_check` (SI units: m/s, V, A).

    Attributes
    ----------
    status : Status
        The closed-loop run's outcome.
    message : str
        Its message.
    velocity_orbit, velocity_achieved : ndarray, shape (2,)
        The orbit's velocity and the closed loop's steady velocity, m/s.
    velocity_error : float
        norm(achieved - orbit) / norm(orbit).
    peak_voltage_V, peak_current_A : dict
        Per motor, peak abs(voltage) and abs(current) of the closed loop after the first strides,
        on the moving average over :data:`SMOOTH_S` (comparable with the orbit's).
    peak_voltage_raw_V, peak_current_raw_A : dict
        The same without the moving average (whole run).
    planned_voltage_V, planned_current_A : dict
        The optimiser's peaks along the orbit.
    supply_V : float
        Supply voltage (the PWM saturates there).
    reached_supply : bool
        Some motor's PWM reached the supply voltage during the run.
    tracking : dict
        :meth:`gaitopt.sim.closedloop.ClosedLoopResult.tracking`.
    """

    status: Status
    message: str
    velocity_orbit: np.ndarray
    velocity_achieved: np.ndarray
    velocity_error: float
    peak_voltage_V: dict[str, float] = field(default_factory=dict)
    peak_current_A: dict[str, float] = field(default_factory=dict)
    peak_voltage_raw_V: dict[str, float] = field(default_factory=dict)
    peak_current_raw_A: dict[str, float] = field(default_factory=dict)
    planned_voltage_V: dict[str, float] = field(default_factory=dict)
    planned_current_A: dict[str, float] = field(default_factory=dict)
    supply_V: float = math.nan
    reached_supply: bool = False
    tracking: dict[str, Any] = field(default_factory=dict)

    def effort_errors(self) -> dict[str, float]:
        """Largest relative difference of the closed loop's peak voltage and current from the
        planned ones over the motors whose planned peak is at least a tenth of the largest."""
        out = {}
        for key, cl, plan in (("voltage", self.peak_voltage_V, self.planned_voltage_V),
                              ("current", self.peak_current_A, self.planned_current_A)):
            big = max(plan.values(), default=0.0)
            errs = [abs(cl[m] - plan[m]) / plan[m] for m in plan
                    if m in cl and plan[m] >= 0.1 * big and plan[m] > 0]
            out[key] = max(errs, default=math.nan)
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the ``closed_loop`` object of ``optimize --closed-loop --json``)."""
        return {**super().to_dict(), "velocity_orbit": self.velocity_orbit.tolist(),
                "velocity_achieved": self.velocity_achieved.tolist(),
                "velocity_error": self.velocity_error,
                "peak_voltage_V": self.peak_voltage_V, "peak_current_A": self.peak_current_A,
                "peak_voltage_raw_V": self.peak_voltage_raw_V,
                "peak_current_raw_A": self.peak_current_raw_A,
                "planned_voltage_V": self.planned_voltage_V,
                "planned_current_A": self.planned_current_A,
                "effort_errors": self.effort_errors(), "supply_V": self.supply_V,
                "reached_supply": self.reached_supply, "tracking": self.tracking,
                "smoothing_s": SMOOTH_S,
                "units": {"velocity": "m/s", "voltage": "V", "current": "A",
                          "tracking": "motor rad; arm mm; sprawl deg"}}

    def text(self) -> str:
        """A few lines for the terminal."""
        va, vo = self.velocity_achieved, self.velocity_orbit
        tr = self.tracking
        err = self.effort_errors()

        def motors(d: dict[str, float], u: str) -> str:
            return ", ".join(f"{m} {d[m]:.2f}{u}" for m in MOTORS if m in d)

        lines = [f"closed loop: {self.status}: {self.message}",
                 f"  velocity achieved ({va[0]:+.4f}, {va[1]:+.4f}) m/s against the orbit's "
                 f"({vo[0]:+.4f}, {vo[1]:+.4f}) m/s: {100 * self.velocity_error:.1f} % off",
                 f"  peak voltage {motors(self.peak_voltage_V, ' V')} (planned "
                 f"{motors(self.planned_voltage_V, ' V')}; raw max "
                 f"{max(self.peak_voltage_raw_V.values(), default=math.nan):.2f} V of the "
                 f"{self.supply_V:g} V supply{', REACHED' if self.reached_supply else ''})",
                 f"  peak current {motors(self.peak_current_A, ' A')} (planned "
                 f"{motors(self.planned_current_A, ' A')}); largest differences "
                 f"{100 * err['voltage']:.1f} % (voltage), {100 * err['current']:.1f} % "
                 f"(current)"]
        if tr:
            lines.append("  tracking: motor peak errors " + ", ".join(
                f"{m} {tr[f'motor_{m}']['peak_rad']:.3f} rad" for m in MOTORS)
                + f"; arm length {max(tr['arm_L']['peak_mm'], tr['arm_R']['peak_mm']):.2f} mm;"
                f" sprawl {tr['sprawl']['peak_deg']:.2f} deg")
        return "\n".join(lines)


def _smoothed_peaks(x: np.ndarray, mask: np.ndarray, window: int) -> dict[str, float]:
    k = np.ones(window) / window
    return {m: float(np.max(np.abs(np.convolve(x[i, mask], k, mode="valid"))))
            for i, m in enumerate(MOTORS)}


def closed_loop_check(gait: Gait | FreeFormGait, robot: RobotParams, velocity_orbit: np.ndarray,
                      planned_voltage_V: dict[str, float] | None = None,
                      planned_current_A: dict[str, float] | None = None, strides: int = 6,
                      backlash_deg: float = 0.0, claw_delay_s: float = 0.0,
                      check_hardware: bool = True) -> ClosedLoopCheck:
    """Export a gait in memory and run the closed loop on it.

    Parameters
    ----------
    gait : Gait or FreeFormGait
        The gait (e.g. an optimiser's answer).
    robot : RobotParams
        Robot description.
    velocity_orbit : ndarray, shape (2,)
        The orbit's velocity, m/s.
    planned_voltage_V, planned_current_A : dict, optional
        The optimiser's peak effort per motor, for the comparison.
    strides : int
        Strides of the gait proper (>= 3: the peaks leave out the first two).
    backlash_deg, claw_delay_s : float
        As :func:`gaitopt.sim.closedloop.run_closed_loop`.
    check_hardware : bool
        Refuse a gait beyond the hardware limits, as ``export`` does.

    Raises
    ------
    InputError
        A gait the export refuses, or bad options.
    """
    table = setpoints(gait, robot, strides=strides, check_hardware=check_hardware)
    res: ClosedLoopResult = run_closed_loop(table, robot, backlash_deg=backlash_deg,
                                            claw_delay_s=claw_delay_s)
    vo = np.asarray(velocity_orbit, float)
    va = res.velocity_achieved
    out = ClosedLoopCheck(status=res.status, message=res.message, velocity_orbit=vo,
                          velocity_achieved=va,
                          velocity_error=float(np.hypot(*(va - vo)) / max(np.hypot(*vo), 1e-12)),
                          planned_voltage_V=dict(planned_voltage_V or {}),
                          planned_current_A=dict(planned_current_A or {}),
                          supply_V=robot.voltage_max, tracking=res.tracking())
    steady = res.t >= table.sidecar.gait_start_s + SETTLE_STRIDES * gait.tp
    window = max(1, int(round(SMOOTH_S * table.sidecar.rate_hz)))
    if steady.sum() > window:
        out.peak_voltage_V = _smoothed_peaks(res.voltage, steady, window)
        out.peak_current_A = _smoothed_peaks(res.current, steady, window)
    out.peak_voltage_raw_V = dict(zip(MOTORS, np.abs(res.voltage).max(axis=1).tolist()))
    out.peak_current_raw_A = dict(zip(MOTORS, np.abs(res.current).max(axis=1).tolist()))
    out.reached_supply = bool(np.any(np.abs(res.voltage) >= robot.voltage_max * (1 - 1e-9)))
    return out
