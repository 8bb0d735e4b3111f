"""The robot's fixed-rate position loop (sbRIO-style) on a setpoint table.

Per tick it reads the three encoders (quadrature counts), runs a PID with velocity and
acceleration feed-forward per motor on the count error, and outputs a PWM voltage saturated
at the supply, plus the claw commands of the table. Like the rest of
:mod:`gaitopt.controller` it knows nothing of gaitopt's model.
"""

from __future__ import annotations

import math

import numpy as np

from gaitopt.core.robot import RobotParams

from .table import Table


class PositionLoop:
    """Fixed-rate PID position loop per motor with feed-forward, as run on the sbRIO.

    Parameters
    ----------
    table : Table
        The setpoints.
    robot : RobotParams
        Gains (``kp`` V/rad, ``kd`` V s/rad, ``ki`` V/(rad s)), supply voltage, encoder
        resolution and the motor constants used for the feed-forward
        (V_ff = ke w_ref + R / kt (b w_ref + J a_ref)).
    """

    def __init__(self, table: Table, robot: RobotParams) -> None:
        self.robot = robot
        self.dt = 1.0 / table.rate
        self.rad_per_count = 2 * math.pi / robot.counts_per_rev
        self.kp, self.kd, self.ki = robot.kp, robot.kd, robot.ki
        self.vmax = robot.voltage_max
        self.retarget(table)
        self._prev: np.ndarray | None = None
        self._integral = np.zeros(3)

    def retarget(self, table: Table) -> None:
        """Follow another table from now on (e.g. :func:`~gaitopt.controller.splice_table`'s
        re-planned one), keeping the loop's state (last reading, integral)."""
        robot = self.robot
        self.table = table
        ref = table.enc * self.rad_per_count  # what the target sees: counts
        w_ref = np.gradient(ref, self.dt, axis=1)
        a_ref = np.gradient(w_ref, self.dt, axis=1)
        self.ref, self.w_ref = ref, w_ref
        self.v_ff = (robot.ke * w_ref + robot.motor_resistance / robot.kt
                     * (robot.motor_friction * w_ref + robot.motor_inertia * a_ref))

    def tick(self, k: int, counts: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """One tick: measured counts (3,) -> (PWM voltages (3,) V, claw commands (2,))."""
        pos = counts * self.rad_per_count
        err = self.ref[:, k] - pos
        vel = np.zeros(3) if self._prev is None else (pos - self._prev) / self.dt
        self._prev = pos
        self._integral += err * self.dt
        v = (self.v_ff[:, k] + self.kp * err + self.kd * (self.w_ref[:, k] - vel)
             + self.ki * self._integral)
        return np.clip(v, -self.vmax, self.vmax), self.table.claw[:, k]
