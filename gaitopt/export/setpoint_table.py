"""Motor setpoint tables for the robot's real-time controller (CSV + JSON sidecar).

The table is what the sbRIO consumes: per control tick the three motor-shaft angles
(section 9: phi_L / N = omega t, theta_m - theta_m_home = phi_S / Ns), the same in
quadrature encoder counts, and the claw commands timed to the hand switches. It starts at
rest at the calibrated home pose (all motor angles 0: sprawl at ``home_sprawl``, left crank
at full extension, right crank retracted) and ramps into the gait in two parts:

1. *positioning* (``ramp_position_s``): each motor moves rest-to-rest (quintic) from home to
   the gait's pose at gait time s0 = -spin_up / 2, at no more than half its speed limit;
2. *spin-up* (``ramp_spin_s`` = one period): the gait is played with a warped clock
   s(t) whose rate rises smoothly (3x^2 - 2x^3) from 0 to 1, reaching s = 0 at full speed,
   so position, speed and acceleration are continuous.

The gait proper then runs for ``strides`` periods from gait time s = 0 (left hand attached,
as in the simulation). During the ramp the left hand holds. At each switch the swinging
hand's claws close when its arm reaches full extension and the other hand's open
``claw_overlap`` later, so both hands are never open.

A schedule (several gaits in sequence, :mod:`gaitopt.core.schedule`) is exported the same
way (:func:`schedule_setpoints`): the ramp leads into its first gait, then its strides follow
on one gait-time clock, transition strides included (:mod:`gaitopt.model.transition`), so
the motors stay continuous across every change of gait; a single gait is the schedule of one
leg.
"""

from __future__ import annotations

import hashlib
import io
import math
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.controller.sidecar import MAX_ROWS, Sidecar
from gaitopt.core.errors import InputError
from gaitopt.core.fileio import atomic_path, check_output_path, fmt, is_device, write_text_atomic
from gaitopt.core.freeform import FreeFormGait, gait_dict
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import MAX_STRIDES, Schedule, blend
from gaitopt.core.version import __version__
from gaitopt.model.freeform import numeric_motor_angles
from gaitopt.model.params import param_vector
from gaitopt.model.transition import (
    gait_peak_speeds,
    resolve_schedule,
    schedule_motor_angles,
    stride_starts,
    switch_times,
    transition_motor_speeds,
)
from gaitopt.sim.feasibility import check_gait
from gaitopt.sim.freeform import freeform_params

COLUMNS = ("t", "phi_L", "phi_R", "phi_S", "enc_L", "enc_R", "enc_S", "claw_L", "claw_R",
           "u_L", "u_R", "theta_m", "s")
COLUMN_MEANING = {
    "t": "time since the table start, s",
    "phi_L": "left arm motor shaft angle from home, rad",
    "phi_R": "right arm motor shaft angle from home, rad",
    "phi_S": "sprawl motor shaft angle from home, rad",
    "enc_L": "left arm motor encoder setpoint, quadrature counts (4 x pulses/rev per turn)",
    "enc_R": "right arm motor encoder setpoint, quadrature counts",
    "enc_S": "sprawl motor encoder setpoint, quadrature counts",
    "claw_L": "left hand claws: 1 closed, 0 open",
    "claw_R": "right hand claws: 1 closed, 0 open",
    "u_L": "left arm length the motor angles produce (eq. 14), m",
    "u_R": "right arm length the motor angles produce (eq. 14), m",
    "theta_m": "sprawl angle the sprawl motor angle produces, rad",
    "s": "gait time (s); negative during the ramp; the gait proper starts at s = 0",
}


@dataclass
class SetpointTable:
    """A sampled setpoint table and its sidecar (see :data:`COLUMN_MEANING` for units).

    Attributes
    ----------
    data : dict of ndarray
        The table's columns (:data:`COLUMNS`).
    sidecar : Sidecar
        What the table is (:class:`gaitopt.controller.Sidecar`); :func:`write_setpoints`
        adds the table's SHA-256 and file name when it writes both.
    """

    data: dict[str, np.ndarray]
    sidecar: Sidecar

    def csv_text(self) -> str:
        """The table as CSV text (header row, then one row per control tick)."""
        buf = io.StringIO()
        buf.write(",".join(COLUMNS) + "\n")
        cols = [self.data[c] for c in COLUMNS]
        ints = {"enc_L", "enc_R", "enc_S", "claw_L", "claw_R"}
        fmts = ["{:d}" if c in ints else "{:.17g}" for c in COLUMNS]  # exact doubles
        for row in zip(*cols):
            buf.write(",".join(f.format(int(v) if f == "{:d}" else float(v))
                               for f, v in zip(fmts, row)) + "\n")
        return buf.getvalue()


def setpoints(gait: Gait | FreeFormGait, robot: RobotParams, strides: int = 4,
              rate: float | None = None, claw_overlap: float | None = None,
              check_hardware: bool = True,
              gait_file: dict[str, Any] | None = None) -> SetpointTable:
    """Sample the setpoint table of a gait (see the module docstring for its parts).

    The one-gait case of :func:`schedule_setpoints`.

    Parameters
    ----------
    gait : Gait
        Gait parameters.
    robot : RobotParams
        Robot description (drive ratios, encoder, home sprawl, limits).
    strides : int
        Periods of the gait proper after the ramp (1..:data:`MAX_STRIDES`); the table has at
        most :data:`MAX_ROWS` rows ((ramp + strides tp) rate).
    rate : float, optional
        Controller rate, Hz (default: the robot file's ``controller.rate_hz``).
    claw_overlap : float, optional
        Time both claws are closed at each switch, s (default: the robot file's); must be
        shorter than a step (tp / 2).
    check_hardware : bool
        Refuse a gait that violates the robot's hardware limits (motor voltage and current
        along the orbit, claw engagement, claw closing time:
        :func:`gaitopt.sim.feasibility.check_gait`); False exports it anyway (e.g. to
        study the paper's gaits against assumed limits). The motor speed limits always apply.
    gait_file : dict, optional
        The gait file the gait was read from (``file``, ``sha256``), for the sidecar's
        ``gait_file``.

    Raises
    ------
    InputError
        Bad arguments, a gait outside the robot's ``[limits]`` (sprawl range, tp, motor
        speeds; :func:`check_limits`), whose (with ``check_hardware``) effort or claw
        engagement exceed the robot's limits (the message names the limits), or a table of
        more than :data:`MAX_ROWS` rows.

    Notes
    -----
    A free-form gait (:class:`gaitopt.core.freeform.FreeFormGait`) is sampled the same way
    (:func:`freeform_setpoints`): the motor angles of its profiles, so the table's motor
    angles, arm lengths, sprawl and claw columns are the free-form motion.
    """
    if (isinstance(strides, bool) or not isinstance(strides, (int, np.integer))
            or not 1 <= strides <= MAX_STRIDES):
        raise InputError(f"strides must be an integer in 1..{MAX_STRIDES}, got {fmt(strides)}")
    if isinstance(gait, FreeFormGait):
        return freeform_setpoints(gait, robot, int(strides), rate, claw_overlap, check_hardware,
                                  gait_file)
    return schedule_setpoints(Schedule.single(gait, int(strides)), robot, rate, claw_overlap,
                              check_hardware, gait_file)


def _rate_overlap(robot: RobotParams, rate: float | None,
                  claw_overlap: float | None) -> tuple[float, float, str, str]:
    rate_name = f"controller.rate_hz of {robot.source}" if rate is None else "rate"
    overlap_name = (f"controller.claw_overlap_s of {robot.source}" if claw_overlap is None
                    else "claw overlap")
    rate = robot.control_rate if rate is None else rate
    overlap = robot.claw_overlap if claw_overlap is None else claw_overlap
    if not (isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate)
            and 10 <= rate <= 1e5):
        raise InputError(f"{rate_name} = {fmt(rate)} Hz must be a number in [10, 100000] Hz")
    return float(rate), overlap, rate_name, overlap_name


def _check_overlap(overlap: Any, shortest: float, name: str) -> None:
    if not (isinstance(overlap, (int, float)) and math.isfinite(overlap)
            and 0 <= overlap < shortest):
        raise InputError(f"{name} = {fmt(overlap)} s must be in [0, shortest step = "
                         f"{fmt(shortest)}) s")


def _hardware(gait: Gait | FreeFormGait, robot: RobotParams, overlap: float,
              which: str = "") -> dict[str, Any]:
    check = check_gait(gait, robot.replace(claw_overlap=overlap))
    if check.violations:
        raise InputError(f"{which}the gait exceeds the robot's hardware limits: "
                         + "; ".join(check.violations)
                         + " (export anyway with check_hardware=False / --no-hardware-check)")
    return check.to_dict()


def _model_columns(q: np.ndarray, p: np.ndarray, robot: RobotParams) -> np.ndarray:
    """Arm lengths (2, n) m from the motor angles and sprawl q (3, n) (eq. 14 through the
    drive: :func:`gaitopt.model.drive.drive_jets`)."""
    n = q.shape[1]
    jets = model.drive_jets().map(n)(q, np.zeros((3, n)), np.zeros((3, n)), p,
                                     robot.home_sprawl, robot.N)
    return np.array(jets[0])


def freeform_setpoints(gait: FreeFormGait, robot: RobotParams, strides: int = 4,
                       rate: float | None = None, claw_overlap: float | None = None,
                       check_hardware: bool = True,
                       gait_file: dict[str, Any] | None = None) -> SetpointTable:
    """The setpoint table of a free-form gait (the ramp and claws of :func:`setpoints`).

    The motor angles are the free-form profiles' (eq. 15 with the home constant: phi_L =
    N (rho_L + Om - home), phi_R = N (rho_R - pi + Om - home), phi_S = Ns (theta_m - home);
    :func:`gaitopt.model.freeform.numeric_motor_angles`), so u_L, u_R and theta_m, which
    the drive makes of them, are the free-form motion; the claws switch at tp/2 and tp of
    every stride, the grabbing hand's column rising at each switch.

    Raises
    ------
    InputError
        As :func:`setpoints`: limits (sprawl range at its true extremes, tp, motor speeds),
        hardware limits, rate, overlap, rows.
    """
    rate, overlap, _, overlap_name = _rate_overlap(robot, rate, claw_overlap)
    gait.check_geometry(robot)
    gait.check_limits(robot)
    peaks = gait.peak_motor_speeds(robot.N, robot.Ns)
    rpm = 60 / (2 * math.pi)
    for name, key in (("arm", "arm_motor_speed_max"), ("sprawl", "sprawl_motor_speed_max")):
        lim = getattr(robot, key)
        if peaks[name] > lim * (1 + 1e-9):
            raise InputError(f"the gait needs {peaks[name] * rpm:.0f} rpm at the {name} motor, "
                             f"above limits.{key}_rpm = {lim * rpm:.0f} rpm of {robot.source}")
    _check_overlap(overlap, gait.tp / 2, overlap_name)
    hw = _hardware(gait, robot, overlap) if check_hardware else None
    half = gait.tp / 2
    switches = half * np.arange(1, 2 * strides + 1)
    rows = motion_rows(lambda s: numeric_motor_angles(gait, robot, s), switches,
                       strides * gait.tp, gait.tp, robot, rate, overlap)
    phi = rows["phi"]
    q = np.vstack([phi[0], phi[1], robot.home_sprawl + phi[2] / robot.Ns])
    u = _model_columns(q, freeform_params(gait, robot)[0], robot)
    t0 = rows["ramp"]["total_s"]
    outside = gait.outside_validated(robot)
    sidecar = _sidecar(gait, robot, rows, q, u, strides, None, rate, overlap,
                       t0 + gait.tp * np.arange(strides + 1), peaks, hw, outside, gait_file)
    return SetpointTable(data=_data(rows, q, u), sidecar=sidecar)


def schedule_setpoints(schedule: Schedule, robot: RobotParams, rate: float | None = None,
                       claw_overlap: float | None = None, check_hardware: bool = True,
                       gait_file: dict[str, Any] | None = None) -> SetpointTable:
    """Sample the setpoint table of a schedule: one table for all its legs and transitions.

    The ramp leads into the first leg's gait as for a single gait; then every stride of the
    schedule (:func:`gaitopt.model.transition.schedule_motor_angles`, transition strides
    included; a free-form leg or a transition into or out of one plays the free-form
    family's profiles) is played in turn, and the claws switch at every stride's two
    switches.

    Parameters
    ----------
    schedule : Schedule
        The legs (:mod:`gaitopt.core.schedule`); transitions without a length get the fewest
        strides within the motor limits.
    robot, rate, claw_overlap, check_hardware
        As for :func:`setpoints`; the claw overlap must be shorter than every step; every
        leg's gait must lie within the robot's ``[limits]`` and, with ``check_hardware``,
        its hardware limits (the transitions are checked against the motor speed limits).

    Raises
    ------
    InputError
        Bad arguments, a leg or transition beyond the robot's limits (the leg named), or a
        table of more than :data:`MAX_ROWS` rows.
    """
    rate, overlap, _, overlap_name = _rate_overlap(robot, rate, claw_overlap)
    many = len(schedule.legs) > 1
    schedule = resolve_schedule(schedule, robot)  # geometry, motor speeds, transitions
    for i, leg in enumerate(schedule.legs):
        try:
            check_limits(leg.gait, robot)
        except InputError as exc:
            raise InputError(f"leg {i + 1}: {exc}" if many else str(exc)) from None
    switches = switch_times(schedule)
    shortest = float(np.min(np.diff(np.concatenate([[0.0], switches]))))
    _check_overlap(overlap, shortest, overlap_name)
    checks = []
    if check_hardware:
        for i, leg in enumerate(schedule.legs):
            checks.append(_hardware(leg.gait, robot, overlap, f"leg {i + 1}: " if many else ""))
    outside = [f"leg {i + 1}: {w}" if many else w
               for i, leg in enumerate(schedule.legs) for w in leg.gait.outside_validated(robot)]
    rows = schedule_rows(schedule, robot, float(rate), overlap)
    phi = rows["phi"]
    q = np.vstack([phi[0], phi[1], robot.home_sprawl + phi[2] / robot.Ns])
    gait = schedule.legs[0].gait
    p = freeform_params(gait, robot)[0] if isinstance(gait, FreeFormGait) else \
        param_vector(gait, robot)  # the physical entries: u does not depend on the gait
    u = _model_columns(q, p, robot)
    t0 = rows["ramp"]["total_s"]
    peaks = {"arm": 0.0, "sprawl": 0.0}
    for st in schedule.strides():
        pk = (transition_motor_speeds(st.start, st.end, robot, st.parts) if st.is_transition
              else gait_peak_speeds(st.start, robot))
        peaks = {k: max(peaks[k], float(pk[k])) for k in peaks}
    starts = stride_starts(schedule.strides())
    hw = None if not checks else checks[0] if len(checks) == 1 else checks
    sidecar = _sidecar(gait, robot, rows, q, u, int(schedule.total_strides), schedule.to_dicts(),
                       rate, overlap, t0 + starts, peaks, hw, outside, gait_file)
    return SetpointTable(data=_data(rows, q, u), sidecar=sidecar)


def _data(rows: dict[str, Any], q: np.ndarray, u: np.ndarray) -> dict[str, np.ndarray]:
    phi = rows["phi"]
    return {"t": rows["t"], "phi_L": phi[0], "phi_R": phi[1], "phi_S": phi[2],
            "enc_L": rows["enc"][0], "enc_R": rows["enc"][1], "enc_S": rows["enc"][2],
            "claw_L": rows["claw"][0], "claw_R": rows["claw"][1], "u_L": u[0], "u_R": u[1],
            "theta_m": q[2], "s": rows["s"]}


def _sidecar(gait: Gait | FreeFormGait, robot: RobotParams, rows: dict[str, Any],
             q: np.ndarray, u: np.ndarray, strides: int, schedule: list | None, rate: float,
             overlap: float, stride_starts_s: np.ndarray, peaks: dict[str, float],
             hardware: Any, outside: list[str], gait_file: dict[str, Any] | None) -> Sidecar:
    rpm = 60 / (2 * math.pi)
    extra = {}
    if gait_file is not None:
        extra["gait_file"] = {"file": str(gait_file["file"]), "sha256": str(gait_file["sha256"])}
    return Sidecar(
        gaitopt_version=__version__, gait=gait_dict(gait), strides=int(strides),
        schedule=schedule, rate_hz=float(rate), rows=int(len(rows["t"])),
        robot={"name": robot.name, "file": robot.source, "sha256": robot.sha256},
        ramp=rows["ramp"], gait_start_s=rows["ramp"]["total_s"],
        stride_start_s=np.asarray(stride_starts_s, float).tolist(), claw_overlap_s=overlap,
        counts_per_rev=int(robot.counts_per_rev),
        home={"phi": [0.0, 0.0, 0.0], "theta_m_deg": math.degrees(robot.home_sprawl),
              "crank_L_deg": 0.0, "crank_R_deg": 180.0},
        peak_motor_speed_rpm={k: v * rpm for k, v in peaks.items()},
        motor_speed_limit_rpm={"arm": robot.arm_motor_speed_max * rpm,
                               "sprawl": robot.sprawl_motor_speed_max * rpm},
        hardware_check=hardware, extrapolated=bool(outside), outside_validated=outside,
        columns={c: COLUMN_MEANING[c] for c in COLUMNS},
        units={"t": "s", "phi_L": "rad", "phi_R": "rad", "phi_S": "rad", "enc_L": "counts",
               "enc_R": "counts", "enc_S": "counts", "claw_L": "1 closed / 0 open",
               "claw_R": "1 closed / 0 open", "u_L": "m", "u_R": "m", "theta_m": "rad",
               "s": "s"}, extra=extra)


def schedule_rows(schedule: Schedule, robot: RobotParams, rate: float, overlap: float,
                  first: int = 0) -> dict[str, Any]:
    """The controller's columns of a schedule's table from row ``first`` on.

    The gait-time sampling of :func:`schedule_setpoints` (ramp, then the schedule's
    strides), without the model-side columns: the steering loop splices the rows of a
    re-planned schedule (the strides already played, then the new ones) into a running
    table from a stride boundary on, and they equal the full table's rows there.

    Parameters
    ----------
    schedule : Schedule
        A resolved schedule (:func:`gaitopt.model.transition.resolve_schedule`).
    robot : RobotParams
        Drive ratios, encoder, home sprawl and speed limits (for the ramp).
    rate : float
        Controller rate, Hz.
    overlap : float
        Claw overlap, s.
    first : int
        First row (tick) to return.

    Returns
    -------
    dict
        ``t`` (s), ``s`` (gait time, s), ``phi`` (3, n) rad, ``enc`` (3, n) counts,
        ``claw`` (2, n), ``ramp`` (the sidecar's description), ``rows`` (the whole table's
        row count).
    """
    return motion_rows(lambda s: schedule_motor_angles(schedule, robot, s),
                       switch_times(schedule), schedule.duration, schedule.legs[0].gait.tp,
                       robot, rate, overlap, first)


def motion_rows(angles: Callable[[np.ndarray], np.ndarray], switches: np.ndarray,
                duration: float, tp: float, robot: RobotParams, rate: float, overlap: float,
                first: int = 0) -> dict[str, Any]:
    """The controller's columns of any motion's table (:func:`schedule_rows`'s sampling).

    Parameters
    ----------
    angles : callable
        ``angles(s) -> (3, n)``: the motor-shaft angles (phi_L, phi_R, phi_S, rad) at gait
        times s (s; negative before the gait proper: its continuation backwards).
    switches : ndarray
        Gait times of the hand switches, s.
    duration : float
        Gait time of the end, s.
    tp : float
        The first stride's period, s (the spin-up lasts one).
    robot, rate, overlap, first
        As :func:`schedule_rows`.
    """
    dt = 1.0 / rate
    spin = math.ceil(tp * rate) * dt  # spin-up: one period
    s0 = -spin / 2
    target = angles(np.array([s0]))[:, 0]
    limit = np.array([robot.arm_motor_speed_max] * 2 + [robot.sprawl_motor_speed_max])
    position = max(0.5, float(np.max(1.875 * np.abs(target) / (0.5 * limit))))
    position = math.ceil(position * rate) * dt
    t0 = position + spin
    total = t0 + duration
    n = math.ceil(total * rate - 1e-6) + 1  # the last switch is in
    if n > MAX_ROWS:  # checked before anything is allocated
        raise InputError(f"the table would have {fmt(n)} rows ({fmt(total)} s at {fmt(rate)} Hz: "
                         f"ramp + strides x tp); at most {MAX_ROWS}: fewer strides or a lower "
                         "rate")
    t = np.arange(first, n) * dt
    phi = np.zeros((3, len(t)))
    a = t < position
    phi[:, a] = target[:, None] * blend(t[a] / position)[None, :]  # rest to rest
    b = (t >= position) & (t < t0)
    x = (t[b] - position) / spin
    s = np.where(t >= t0, t - t0, 0.0)
    s[b] = s0 + spin * (x**3 - x**4 / 2)  # s' = 3x^2 - 2x^3: from rest to full speed at s = 0
    s[a] = s0
    phi[:, ~a] = angles(s[~a])
    phi += 0.0  # no -0 in the table (the home pose times a negative target)
    cpr = robot.counts_per_rad
    ramp = {"position_s": position, "spin_up_s": spin, "total_s": t0,
            "description": "rest-to-rest quintic from home to the gait pose at gait time "
            f"{s0:g} s, then the gait on a clock accelerating smoothly from rest to "
            "full speed at gait time 0"}
    return {"t": t, "s": np.where(t >= t0, t - t0, s), "phi": phi,
            "enc": np.round(phi * cpr).astype(np.int64),
            "claw": _claws(t, t0 + np.asarray(switches, float), overlap), "ramp": ramp,
            "rows": n}


def _claws(t: np.ndarray, switches: np.ndarray, overlap: float) -> np.ndarray:
    """Claw commands: the swinging hand closes at each switch, the old one opens after.

    The left hand holds during the ramp and the first step; after k switches (times
    ``switches``, s) the hand that grabbed at the k-th holds, and the other one stays
    closed until ``overlap`` after that switch.
    """
    eps = 1e-9
    k = np.searchsorted(switches, t + eps, side="right")  # switches passed at each tick
    holder = k % 2  # 0: the left hand holds, 1: the right one
    last = np.where(k > 0, switches[np.maximum(k - 1, 0)], -np.inf)
    other_closed = (k > 0) & (t < last + overlap - eps)
    claws = np.zeros((2, len(t)), dtype=np.int64)
    claws[0] = (holder == 0) | other_closed
    claws[1] = (holder == 1) | other_closed
    return claws


def check_limits(gait: Gait | FreeFormGait, robot: RobotParams) -> None:
    """Refuse a gait outside the robot file's ``[limits]`` (:meth:`Gait.check_limits`)."""
    gait.check_limits(robot)


def write_setpoints(table: SetpointTable, path: str | Path, force: bool = False) -> Path:
    """Write the table to ``path`` (.csv) and its sidecar ``path.json``, each atomically.

    The table goes first, then the sidecar, which records the table's SHA-256 and row
    count. A crash leaves the old pair, the new pair, or the new table beside the old
    sidecar, which the controller rejects (its ``csv_sha256`` is the old table's):
    never a sidecar that vouches for a table it was not written with.

    A device or FIFO (``/dev/null``, ``/dev/stdout``: :func:`gaitopt.core.fileio.is_device`)
    gets the table only, written into it: a sidecar cannot sit beside a device.

    Raises
    ------
    InputError
        Bad file name, missing folder, or an existing file without ``force``.
    OutputError
        A file cannot be written (read-only folder, full disk); the old files are intact.
    """
    if is_device(path):  # /dev/null, a FIFO: the table only, written into it
        write_text_atomic(path, table.csv_text())
        return Path(path)
    csv = check_output_path(path, "-o", (".csv",), force=force)
    side = check_output_path(csv.with_suffix(".json"), "sidecar", (".json",), force=force)
    text = table.csv_text()
    data = text.encode("utf-8")
    sidecar = table.sidecar.replace(csv_sha256=hashlib.sha256(data).hexdigest(),
                                    csv_file=csv.name)
    with atomic_path(csv) as tmp_csv:
        tmp_csv.write_bytes(data)
    with atomic_path(side) as tmp_json:
        tmp_json.write_text(sidecar.to_json(), encoding="utf-8")
    return csv
