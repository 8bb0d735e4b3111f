"""Closed-loop simulation: the sbRIO position loop, DC motors and the hybrid climbing model.

The robot side (:mod:`gaitopt.controller`) sees only the setpoint table, the robot file and
the encoder counts. Per control tick (dt = 1 / rate) it returns three saturated PWM
voltages and the claw commands; the plant (:mod:`gaitopt.sim.plant`: the motors, the sprawl
backlash and the body in stance, one compiled call) advances over the tick; a hand switch
(the reset map, eqs. 9-12, with the achieved geometry) happens when the swinging hand's
claws close, after the optional servo delay. An outer loop (the steering of
:mod:`gaitopt.plan.steer`) may read the sensors at each switch and splice a re-planned
remainder into the running table.

The closed loop is the stride core's (:mod:`gaitopt.sim.core`) driver at the grain of a
control tick rather than a stride, with its divergence message. :class:`ClosedLoop` holds
the running loop: :meth:`~ClosedLoop.tick`, :meth:`~ClosedLoop.hand_switch`,
:meth:`~ClosedLoop.splice` and :meth:`~ClosedLoop.report`; :func:`run_closed_loop` drives
it. With ``ideal=True`` the motors follow the table exactly (infinite bandwidth): the check
that the loop reproduces the open-loop model.

**Failed grabs.** A grab can fail (:class:`GrabFailures`: the N-th grab, or each with a
probability): its claws close on nothing, no hand switch happens, and the body stays on the
holding hand. Without recovery the table opens that hand ``claw_overlap_s`` later and the
robot falls (a failed result saying where and when). With an ``on_failed_grab`` recovery
(:mod:`gaitopt.plan.recovery`) the controller keeps the holding hand closed, senses the
failure with the claw servo's position (:data:`DETECTION`), and splices in the recovery
segment the callback returns: the failed arm goes round again and re-grabs a stride later.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any, Protocol

import numpy as np

from gaitopt import model
from gaitopt.controller import (
    PositionLoop,
    Sidecar,
    Table,
    load_table,
    parse_table,
    splice_table,
)
from gaitopt.core.errors import InputError
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.results import Status
from gaitopt.core.robot import RobotParams
from gaitopt.model.params import param_vector
from gaitopt.sim.core import diverged_message
from gaitopt.sim.freeform import simulate_gait
from gaitopt.sim.grab_failures import DETECTION, FailedGrab, GrabFailures
from gaitopt.sim.plant import GEO, PLANT_OUT, callers
from gaitopt.sim.results import ClosedLoopResult
from gaitopt.sim.sensors import SensorModel, SwitchReading
from gaitopt.sim.sinusoid import steady_velocity

__all__ = ["DETECTION", "ClosedLoop", "ClosedLoopResult", "FailedGrab", "GrabFailures",
           "InMemoryTable", "run_closed_loop"]

class InMemoryTable(Protocol):
    """A setpoint table made in memory (:class:`gaitopt.export.SetpointTable`): its CSV
    text and its sidecar, which the controller reads exactly as it would read the files."""

    sidecar: Sidecar

    def csv_text(self) -> str:
        """The table as CSV text."""
        ...


def _records(n: int) -> dict[str, np.ndarray]:
    """The per-instant records of a run of n table rows."""
    return {"phi": np.zeros((n, 3)), "v": np.zeros((n, 3)), "i": np.zeros((n, 3)),
            "u": np.zeros((n, 2)), "thm": np.zeros(n), "com": np.zeros((n, 2)),
            "thb": np.zeros(n), "side": np.zeros(n, dtype=np.int64)}


class ClosedLoop:
    """A running closed loop: the controller, the plant's buffers, the claws and the records.

    Built at rest at the table's first row (the left hand on the wall at the origin, the
    body upright: section 7, with the arms where the motors are); then each :meth:`tick`
    advances one control tick, and the driver calls :meth:`hand_switch` when the swinging
    hand's claws grip, :meth:`splice` to replace the rest of the table, and :meth:`report`
    at the end. Records are kept at the table's instants: the state at t[j]; the voltage
    held over the tick that ends at t[j].

    Parameters
    ----------
    table : Table
        The validated setpoint table (:mod:`gaitopt.controller`).
    robot : RobotParams
        The controller's robot file (its gains and motor constants drive the feed-forward).
    plant_robot : RobotParams
        The robot that is actually climbing (body, arms, resistance, drive, motors).
    ideal : bool
        Infinite-bandwidth motors.
    backlash_deg : float
        Sprawl backlash half-width, deg.
    claw_delay_s : float
        Claw servo delay, s.
    """

    def __init__(self, table: Table, robot: RobotParams, plant_robot: RobotParams,
                 ideal: bool, backlash_deg: float, claw_delay_s: float) -> None:
        self.table, self.robot, self.plant_robot, self.ideal = table, robot, plant_robot, ideal
        self.gait = table.sidecar.gait_params
        self.wall0 = time.perf_counter()
        g = self.gait
        if isinstance(g, FreeFormGait):  # the motion is the table's: Om, tp only label it
            g = Gait(0.0, g.Om, math.pi, g.tp)
        p = np.array(param_vector(g, plant_robot))  # only the physical entries count
        self.n, self.dt = len(table.t), 1.0 / table.rate
        self.loop = PositionLoop(table, robot)
        # plant: the attached arm's EOM coefficients at the start and after a switch;
        # control: everything else of a control tick, one compiled call per tick
        self.plant, self.control = callers()
        self.switch = model.switch_geometry()
        arg = self.control.arg
        self.cpr = plant_robot.counts_per_rad  # the quadrature encoders
        self.delay = int(round(claw_delay_s * table.rate))
        self.ref_tab = _ideal_reference(table.phi, self.dt)
        arg["motor"][:] = (*model.motor_vector(plant_robot), math.radians(backlash_deg))
        arg["p"][:], arg["home"][:], arg["N"][:] = p, plant_robot.home_sprawl, plant_robot.N
        arg["Ns"][:], arg["dt"][:], arg["ideal"][:] = plant_robot.Ns, self.dt, float(ideal)
        arg["volts"][:], arg["ref"][:] = 0.0, 0.0
        self.side, self.hand = model.LEFT, np.zeros(2)
        phi = table.phi[:, 0].copy()
        y = plant_robot.home_sprawl + phi[2] / plant_robot.Ns  # sprawl output (after backlash)
        self.consts = (p, plant_robot.home_sprawl, plant_robot.N, self.dt)
        q = np.array([phi[0], phi[1], y])
        geo0 = dict(zip(PLANT_OUT, self.plant(np.zeros(2), self.side, np.zeros(3), q,
                                              np.zeros(3), np.zeros(3), self.hand,
                                              *self.consts)))
        psi_left = geo0["geo"][GEO.index("psi_L"), 0]
        x = np.array([model.stance_angle(model.LEFT, 0.0, psi_left, y), 0.0])  # upright (7)
        arg["x"][:], arg["c0"][:], arg["side"][:] = x, geo0["c1"].ravel(), self.side
        arg["hand"][:] = self.hand
        arg["phi"][:], arg["w"][:], arg["y"][:], arg["engaged"][:] = phi, 0.0, y, 1.0
        self.rec = _records(self.n)
        r0 = geo0["c1"][0, 0]  # attached hand to COM distance
        self.rec["phi"][0], self.rec["u"][0], self.rec["thm"][0] = phi, geo0["u"].ravel(), y
        self.rec["com"][0] = self.hand + r0 * np.array([math.cos(x[0]), math.sin(x[0])])
        self.rec["side"][0] = self.side
        self.footholds: list[np.ndarray] = [self.hand.copy()]
        self.switch_times: list[float] = []
        self.splices: list[float] = []
        self.claws = np.ascontiguousarray(table.claw.T)  # (n, 2)
        self.prev_claw = self.claws[0]
        self.new = 1  # index of the swinging hand (right while the left one holds)
        self.k = 0  # the last instant reached
        self.attempts = 0  # grab attempts so far
        self.failed: list[FailedGrab] = []
        self.pending: FailedGrab | None = None  # a failed grab the robot has not sensed yet
        self.detect_ticks = int(math.ceil(plant_robot.claw_close_time * table.rate)) + 1
        self.skipped = 0  # the table's switches that a recovery skipped (two per recovery)

    # -------------------------------------------------------------- one tick
    def tick(self) -> str:
        """Advance the tick from t[k] to t[k + 1]; '' or why the run cannot go on."""
        arg, res, rec, j = self.control.arg, self.control.res, self.rec, self.k + 1
        if self.ideal:
            arg["ref"][:] = self.ref_tab[j]  # the motors are where the table says at the end
        else:  # the controller reads the encoders at t[k] and holds its PWM over the tick
            arg["volts"][:] = rec["v"][j] = self.loop.tick(self.k,
                                                           np.floor(arg["phi"] * self.cpr))[0]
        self.control()
        x1 = res["x1"]
        rec["phi"][j], rec["i"][j], rec["thm"][j] = res["phi1"], res["current"], res["y1"][0]
        rec["u"][j], rec["com"][j], rec["side"][j] = res["u"], res["com"], self.side
        rec["thb"][j] = res["thb"][0]  # section 3, in the compiled tick
        self.k = j
        if not (math.isfinite(x1[0]) and math.isfinite(x1[1])):
            t = self.table.t
            return diverged_message(len(self.switch_times) + 1, float(t[j - 1]), float(t[j]))
        arg["x"][:], arg["c0"][:], arg["phi"][:] = x1, res["c1"], res["phi1"]
        arg["w"][:], arg["y"][:], arg["engaged"][:] = res["w1"], res["y1"], res["engaged1"]
        return ""

    def claw(self) -> np.ndarray:
        """The claw commands the servos act on at the last instant (after their delay)."""
        return self.claws[max(self.k - self.delay, 0)]

    def grips(self, claw: np.ndarray) -> bool:
        """Whether the swinging hand's claws close at this instant."""
        return bool(claw[self.new] == 1 and self.prev_claw[self.new] == 0)

    @property
    def holder(self) -> int:
        """Index (0 left, 1 right) of the hand on the wall."""
        return 1 - self.new

    def fail_grab(self) -> FailedGrab:
        """The swinging hand's claws close on nothing: no switch; the body stays put."""
        names = ("L", "R")
        ev = FailedGrab(attempt=self.attempts, switch=len(self.switch_times) + self.skipped + 1,
                        hand=names[self.new], holder=names[self.holder], tick=self.k,
                        t=float(self.table.t[self.k]), com=self.rec["com"][self.k].copy())
        self.failed.append(ev)
        self.pending = ev
        return ev

    def regrabbed(self) -> None:
        """The hand that failed has now grabbed: the recovery is complete."""
        for ev in self.failed:
            if ev.detected_t is not None and not ev.recovered and ev.hand == ("L", "R")[
                    self.holder]:
                ev.recovered, ev.regrab_t = True, float(self.table.t[self.k])
                ev.height_lost_m = max(0.0, float(ev.com[1] - self.rec["com"][self.k][1]))

    # -------------------------------------------------------------- hand switch
    def hand_switch(self) -> None:
        """The swinging hand grips: the reset map (eqs. 9-12) with the achieved geometry."""
        arg, res = self.control.arg, self.control.res
        g = dict(zip(GEO, res["geo"]))
        old, grab = ("L", "R") if self.side == model.LEFT else ("R", "L")
        xn, hn = self.switch(self.side, res["x1"], self.hand, g["r_" + old], g["rd_" + old],
                             g["r_" + grab], g["psi_L"] + g["psi_R"], g["theta_m"])
        x, self.hand = np.array(xn).ravel(), np.array(hn).ravel()
        self.side, self.new = -self.side, 1 - self.new
        self.footholds.append(self.hand.copy())
        self.switch_times.append(float(self.table.t[self.k]))
        c0 = self.plant(x, self.side, arg["c0"], res["q1"], res["qd1"], res["qdd1"], self.hand,
                        *self.consts)[PLANT_OUT.index("c1")].ravel()  # the new stance's
        arg["x"][:], arg["c0"][:], arg["side"][:], arg["hand"][:] = x, c0, self.side, self.hand

    def reading(self, sensors: SensorModel) -> SwitchReading:
        """What the robot's sensors read at the switch just made (:class:`SensorModel`).

        Its ``index`` counts the table's switches, those a recovery skipped included, so an
        outer loop that follows the table's strides stays in step with it.
        """
        res, pr = self.control.res, self.plant_robot
        g = dict(zip(GEO, res["geo"]))
        x = self.control.arg["x"]
        psi_new = g["psi_L" if self.side == model.LEFT else "psi_R"]
        overlap = self.table.sidecar.claw_overlap_s
        return sensors.read(
            len(self.switch_times) + self.skipped, self.k, float(self.table.t[self.k]),
            int(self.side),
            np.floor(res["phi1"] * self.cpr),
            model.body_angle(self.side, x[0], psi_new, g["theta_m"]), g["theta_m"],
            pr.home_sprawl + res["phi1"][2] / pr.Ns,
            samples=max(1, int(overlap * self.table.rate)))

    # -------------------------------------------------------------- splice
    def splice(self, segment: Table) -> None:
        """Replace the table from the segment's first tick on (a re-planned remainder)."""
        t = self.table.t
        if segment.t[0] <= t[self.k] + 0.5 * self.dt:
            raise InputError(f"the steering's table segment starts at t = {segment.t[0]:.3f} s, "
                             f"not after the switch at t = {t[self.k]:.3f} s")
        self.table = splice_table(self.table, segment)
        self.loop.retarget(self.table)
        self.n = len(self.table.t)
        self.claws = np.ascontiguousarray(self.table.claw.T)
        if self.ideal:
            self.ref_tab = _ideal_reference(self.table.phi, self.dt)
        self.rec = {key: _fit(a, self.n) for key, a in self.rec.items()}
        self.splices.append(float(segment.t[0]))

    # -------------------------------------------------------------- report
    def report(self, status: Status, message: str, reference: Any, settings: dict[str, Any]
               ) -> ClosedLoopResult:
        """The run as a :class:`ClosedLoopResult` (records up to the last instant reached)."""
        table, robot, gait, rec = self.table, self.robot, self.gait, self.rec
        m = self.k + 1
        fh = np.array(self.footholds)
        single = table.sidecar.legs == 1
        ideal_run = reference
        if ideal_run is None and single:
            ideal_run = simulate_gait(gait, robot, steps=max(len(fh) - 1, 1))
        t0 = table.sidecar.gait_start_s
        va, vi = _velocities(fh, np.array(self.switch_times), gait, t0, single, ideal_run,
                             status)
        u_ref, thm_ref = _arm_reference(table, robot, m)
        ideal_com = (np.zeros((0, 2)) if ideal_run is None
                     else ideal_run.com + (fh[0] - ideal_run.footholds[0]))
        return ClosedLoopResult(
            status=status, message=message, gait=gait, t=table.t[:m], phi_ref=table.phi[:, :m],
            phi=rec["phi"][:m].T, voltage=rec["v"][:m].T, current=rec["i"][:m].T,
            u_ref=u_ref[:, :m], u=rec["u"][:m].T, theta_m_ref=thm_ref[:m],
            theta_m=rec["thm"][:m], com=rec["com"][:m], footholds=fh,
            switch_times=np.array(self.switch_times), velocity_achieved=va,
            velocity_ideal=vi, ideal_com=ideal_com, theta_b=rec["thb"][:m],
            attached=rec["side"][:m], splice_times=np.array(self.splices),
            table_sidecar=table.sidecar, wall_time_s=time.perf_counter() - self.wall0,
            settings=settings)


def run_closed_loop(table_path: str | Path | Table | InMemoryTable, robot: RobotParams,
                    ideal: bool = False, backlash_deg: float = 0.0,
                    claw_delay_s: float = 0.0, plant_robot: RobotParams | None = None,
                    on_switch: Callable[[SwitchReading], Any] | None = None,
                    sensors: SensorModel | None = None,
                    reference: Any = None, grab_failures: GrabFailures | None = None,
                    on_failed_grab: Callable[[FailedGrab, Table], Table | None] | None = None
                    ) -> ClosedLoopResult:
    """Run the position loop on a setpoint table, closed with the motors and the model.

    Parameters
    ----------
    table_path : str, Path, Table or an in-memory table
        Setpoint table CSV (with its JSON sidecar) from :mod:`gaitopt.export`, a validated
        :class:`gaitopt.controller.Table`, or a table in memory
        (:func:`gaitopt.export.setpoints`): the controller then reads its CSV text and
        sidecar exactly as it would read the files.
    robot : RobotParams
        The controller's robot file: the one the table was made for (its gains and motor
        constants drive the feed-forward).
    ideal : bool
        Infinite-bandwidth motors: the achieved motion is the table's.
    backlash_deg : float
        Sprawl backlash half-width, deg (>= 0; the paper observed about 5).
    claw_delay_s : float
        Claw servo delay, s (>= 0, shorter than the claw overlap so a hand always holds).
    plant_robot : RobotParams, optional
        The robot that is actually climbing (its body, arms, resistance F and C, drive and
        motors): the model side of the loop. Default: ``robot``. A different file makes
        model error testable (the controller and the plan still believe ``robot``).
    on_switch : callable, optional
        The outer loop: called at every hand switch with the sensors' :class:`SwitchReading`
        (what the robot measures, not the model's state); it may return a
        :class:`gaitopt.controller.Table` segment, spliced into the running table from its
        first tick on (:func:`gaitopt.controller.splice_table`: continuous at the motors).
    sensors : SensorModel, optional
        Noise of those readings (default: :class:`SensorModel`'s).
    reference : object, optional
        The open-loop path to compare with (``com`` (n, 2) and ``footholds`` (k, 2), m,
        e.g. a :class:`gaitopt.sim.results.ScheduleResult`); default: the simulation of
        the table's gait when it has one leg, none for a schedule.
    grab_failures : GrabFailures, optional
        Grabs that do not hold (default: every grab holds).
    on_failed_grab : callable, optional
        The recovery: with it the controller keeps the holding hand closed while a grab is
        unconfirmed, and once it senses a failed grab (:data:`DETECTION`) it calls
        ``on_failed_grab(event, table)``, which returns the table segment to splice in from
        the next tick (the failed arm brought round again), or None (no recovery: the hand
        lets go as the table says). Without it a failed grab lets the robot fall.

    Raises
    ------
    InputError
        Bad table or sidecar, or bad options.
    """
    if not (math.isfinite(backlash_deg) and 0 <= backlash_deg < 30):
        raise InputError(f"backlash = {backlash_deg!r} deg must be in [0, 30) deg")
    table = _read_table(table_path, robot)
    overlap = table.sidecar.claw_overlap_s
    if not (math.isfinite(claw_delay_s) and 0 <= claw_delay_s <= overlap):
        raise InputError(f"claw delay = {claw_delay_s!r} s must be in [0, claw overlap = "
                         f"{overlap:g}] s, or both hands would be open")
    plant_rob = robot if plant_robot is None else plant_robot
    sensors = SensorModel() if sensors is None else sensors
    loop = ClosedLoop(table, robot, plant_rob, ideal, backlash_deg, claw_delay_s)
    status, message = Status.SUCCESS, ""
    while loop.k < loop.n - 1:
        why = loop.tick()
        if why:
            status, message = Status.FAILED, why
            break
        why = _claws(loop, on_switch, sensors, grab_failures, on_failed_grab)
        if why:
            status, message = Status.FAILED, why
            break
    if status == Status.SUCCESS:
        message = f"ran {loop.n - 1} ticks at {loop.table.rate:g} Hz" + (
            f"; the steering re-planned {len(loop.splices)} times" if on_switch else "")
        if loop.failed:
            message += (f"; {len(loop.failed)} grab(s) failed, "
                        f"{sum(ev.recovered for ev in loop.failed)} recovered")
    t0 = loop.table.sidecar.gait_start_s
    settings = {"ideal": ideal, "backlash_deg": backlash_deg, "claw_delay_s": claw_delay_s,
                "rate_hz": loop.table.rate, "gait_start_s": t0,
                "plant_robot": {"name": plant_rob.name, "file": plant_rob.source,
                                "F": plant_rob.F, "C": plant_rob.C},
                "steered": on_switch is not None,
                "sensors": sensors.to_dict() if on_switch is not None else None,
                "grab_failures": None if grab_failures is None else grab_failures.to_dict(),
                "recover": on_failed_grab is not None,
                "failure_detection": DETECTION if on_failed_grab is not None else None}
    result = loop.report(status, message, reference, settings)
    result.failed_grabs = [ev.to_dict() for ev in loop.failed]
    result.grab_attempts = loop.attempts
    return result


def _claws(loop: ClosedLoop, on_switch: Callable[[SwitchReading], Any] | None,
           sensors: SensorModel, failures: GrabFailures | None,
           recover: Callable[[FailedGrab, Table], Table | None] | None) -> str:
    """The claws at the instant reached: a grab (or a failed one), a recovery, a fall; '' or
    why the run ends."""
    ev = loop.pending
    hold = ev is not None and recover is not None  # unconfirmed grab: keep holding
    if ev is not None and recover is not None and loop.k >= ev.tick + loop.detect_ticks:
        ev.detected_t = float(loop.table.t[loop.k])  # the servo says: nothing gripped
        loop.pending = None
        segment = recover(ev, loop.table)  # the table from the next tick on
        if segment is not None:
            try:
                loop.splice(segment)
            except InputError:  # the motors could not follow it: no recovery
                segment = None
        if segment is not None:
            loop.skipped += 2  # the repeated stride's table switches
        else:
            hold = False  # the hand lets go as the table says
    claw = loop.claw().copy()
    if hold:
        claw[loop.holder] = 1
    if loop.grips(claw):
        loop.attempts += 1
        if failures is not None and failures.fails(loop.attempts):
            loop.fail_grab()
        else:  # it grips: switch hands (eqs. 9-12)
            loop.hand_switch()
            loop.regrabbed()
            if on_switch is not None:
                segment = on_switch(loop.reading(sensors))
                if segment is not None:
                    loop.splice(segment)
    elif claw[loop.holder] == 0:
        t = float(loop.table.t[loop.k])
        loop.prev_claw = claw
        names = ("left", "right")
        ev = loop.failed[-1] if loop.failed and not loop.failed[-1].recovered else None
        cause = (f"grab {ev.attempt} ({names[('L', 'R').index(ev.hand)]} hand, t = {ev.t:.3f} s) "
                 f"did not hold and " if ev is not None else "")
        where = np.array(loop.footholds[-1])
        return (f"{cause}the {names[loop.holder]} hand opened at t = {t:.3f} s with no other "
                f"hand on the wall: the robot fell from its foothold ({where[0]:+.3f}, "
                f"{where[1]:+.3f}) m")
    loop.prev_claw = claw
    return ""


def _read_table(table_path: str | Path | Table | InMemoryTable, robot: RobotParams) -> Table:
    """The validated table of any of :func:`run_closed_loop`'s table arguments."""
    if isinstance(table_path, Table):
        table = table_path
    elif hasattr(table_path, "csv_text") and hasattr(table_path, "sidecar"):
        table = parse_table(table_path.csv_text(), table_path.sidecar, robot)
    else:
        table = load_table(table_path, robot)
    return table


def _arm_reference(table: Table, robot: RobotParams, m: int) -> tuple[np.ndarray, np.ndarray]:
    """The table's arm lengths (2, n) m and sprawl (n,) rad over its first m rows."""
    cols = table.columns
    if "u_L" in cols and "theta_m" in cols:
        return np.vstack([cols["u_L"], cols["u_R"]]), cols["theta_m"]
    # a spliced table carries the controller's columns only: the arms from the drive
    thm_ref = robot.home_sprawl + table.phi[2] / robot.Ns
    geo = {"ln": robot.ln, "l1": robot.l1, "l2": robot.l2}
    u_ref = np.full((2, len(table.t)), np.nan)
    for i, side in enumerate((model.LEFT, model.RIGHT)):  # u(c) of eq. 14's crank angle
        c = model.crank_angle(side, table.phi[i, :m], thm_ref[:m], robot.home_sprawl, robot.N)
        u_ref[i, :m] = np.array(model.crank_slider(c, geo)).ravel()
    return u_ref, thm_ref


def _ideal_reference(phi: np.ndarray, dt: float) -> np.ndarray:
    """(n, 9): the table's angles, speeds and accelerations (the ideal motors' motion)."""
    w = np.gradient(phi, dt, axis=1)
    return np.ascontiguousarray(np.vstack([phi, w, np.gradient(w, dt, axis=1)]).T)


def _fit(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` cut or zero-padded along its first axis to n rows."""
    if len(a) >= n:
        return a[:n]
    return np.concatenate([a, np.zeros((n - len(a),) + a.shape[1:], dtype=a.dtype)])


def _velocities(fh: np.ndarray, switch_times: np.ndarray, gait: Gait | FreeFormGait,
                t0: float, single: bool, ideal_run: Any,
                status: Status) -> tuple[np.ndarray, np.ndarray]:
    """Achieved and ideal velocity (m/s): steady over whole strides for one gait; for a
    schedule, the mean over the run (last left foothold minus the first, over its time)."""
    nan = np.full(2, np.nan)
    steps = len(fh) - 1
    if single:
        va = steady_velocity(fh, gait.tp)[0] if steps >= 2 and status == Status.SUCCESS else nan
        ok = ideal_run is not None and getattr(ideal_run, "success", True)
        vi = getattr(ideal_run, "velocity", nan) if ok else nan
        return va, vi
    last = steps - steps % 2
    va = ((fh[last] - fh[0]) / (switch_times[last - 1] - t0)
          if last >= 2 and status == Status.SUCCESS else nan)
    vi = nan
    if ideal_run is not None and hasattr(ideal_run, "stride_times"):
        vi = (ideal_run.footholds[-1] - ideal_run.footholds[0]) / ideal_run.stride_times[-1]
    return va, vi
