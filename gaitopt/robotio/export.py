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
"""

from __future__ import annotations

import hashlib
import io
import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.version import __version__
from gaitopt.core.errors import InputError
from gaitopt.core.fileio import atomic_path, check_output_path, fmt
from gaitopt.core.gait import Gait
from gaitopt.controller.table import MAX_ROWS, MAX_STRIDES
from gaitopt.model.params import param_vector
from gaitopt.core.robot import RobotParams
from gaitopt.robotio.feasibility import check_gait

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
    """A sampled setpoint table and its metadata (see :data:`COLUMN_MEANING` for units)."""

    data: dict[str, np.ndarray]
    meta: dict[str, Any] = field(default_factory=dict)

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


def counts_per_rad(robot: RobotParams) -> float:
    """Quadrature encoder counts per motor-shaft radian (4 edges per pulse)."""
    return 4 * robot.encoder_ppr / (2 * math.pi)


def _quintic(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rest-to-rest blend 10x^3 - 15x^4 + 6x^5 on [0, 1] and its derivative."""
    return x**3 * (10 - 15 * x + 6 * x**2), 30 * x**2 * (1 - x) ** 2


def setpoints(gait: Gait, robot: RobotParams, strides: int = 4, rate: float | None = None,
              claw_overlap: float | None = None, check_hardware: bool = True) -> SetpointTable:
    """Sample the setpoint table of a gait (see the module docstring for its parts).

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
        :func:`gaitopt.robotio.feasibility.check_gait`); False exports it anyway (e.g. to
        study the paper's gaits against assumed limits). The motor speed limits always apply.

    Raises
    ------
    InputError
        Bad arguments, a gait outside the robot's ``[limits]`` (sprawl range, tp, motor
        speeds; :func:`check_limits`), whose (with ``check_hardware``) effort or claw
        engagement exceed the robot's limits (the message names the limits), or a table of
        more than :data:`MAX_ROWS` rows.
    """
    rate_name = f"controller.rate_hz of {robot.source}" if rate is None else "rate"
    overlap_name = (f"controller.claw_overlap_s of {robot.source}" if claw_overlap is None
                    else "claw overlap")
    rate = robot.control_rate if rate is None else rate
    overlap = robot.claw_overlap if claw_overlap is None else claw_overlap
    if (isinstance(strides, bool) or not isinstance(strides, (int, np.integer))
            or not 1 <= strides <= MAX_STRIDES):
        raise InputError(f"strides must be an integer in 1..{MAX_STRIDES}, got {fmt(strides)}")
    if not (isinstance(rate, (int, float)) and not isinstance(rate, bool) and math.isfinite(rate)
            and 10 <= rate <= 1e5):
        raise InputError(f"{rate_name} = {fmt(rate)} Hz must be a number in [10, 100000] Hz")
    if not (isinstance(overlap, (int, float)) and math.isfinite(overlap)
            and 0 <= overlap < gait.tp / 2):
        raise InputError(f"{overlap_name} = {fmt(overlap)} s must be in [0, tp/2 = "
                         f"{fmt(gait.tp / 2)}) s")
    gait.check_geometry(robot)
    peaks = model.peak_motor_speeds(gait.Am, gait.tp, robot.N, robot.Ns)  # (15)
    _check_speeds(peaks, robot)
    check_limits(gait, robot)
    check = None
    if check_hardware:
        check = check_gait(gait, robot.replace(claw_overlap=overlap))
        if check.violations:
            raise InputError("the gait exceeds the robot's hardware limits: "
                             + "; ".join(check.violations)
                             + " (export anyway with check_hardware=False / --no-hardware-check)")
    dt = 1.0 / rate
    spin = math.ceil(gait.tp * rate) * dt  # spin-up: one period
    s0 = -spin / 2
    target = model.gait_motor_angles(gait, robot, np.array([s0]))[:, 0]
    limit = np.array([robot.arm_motor_speed_max] * 2 + [robot.sprawl_motor_speed_max])
    position = max(0.5, float(np.max(1.875 * np.abs(target) / (0.5 * limit))))
    position = math.ceil(position * rate) * dt
    t0 = position + spin
    n = math.ceil((t0 + strides * gait.tp) * rate - 1e-6) + 1  # the last switch is in
    if n > MAX_ROWS:  # checked before anything is allocated
        raise InputError(f"the table would have {fmt(n)} rows ({fmt(t0 + strides * gait.tp)} s at "
                         f"{fmt(rate)} Hz: ramp + strides x tp); at most {MAX_ROWS}: fewer "
                         "strides or a lower rate")
    t = np.arange(n) * dt
    phi = np.zeros((3, n))
    a = t < position
    blend, _ = _quintic(t[a] / position)
    phi[:, a] = target[:, None] * blend[None, :]
    b = (t >= position) & (t < t0)
    x = (t[b] - position) / spin
    s = np.where(t >= t0, t - t0, 0.0)
    s[b] = s0 + spin * (x**3 - x**4 / 2)  # s' = 3x^2 - 2x^3: from rest to full speed at s = 0
    s[a] = s0
    phi[:, ~a] = model.gait_motor_angles(gait, robot, s[~a])
    phi += 0.0  # no -0 in the table (the home pose times a negative target)
    claws = _claws(t, t0, gait.tp, strides, overlap)
    q = np.vstack([phi[0], phi[1], robot.home_sprawl + phi[2] / robot.Ns])
    jets = model.drive_jets().map(n)(q, np.zeros((3, n)), np.zeros((3, n)),
                                     param_vector(gait, robot), robot.home_sprawl, robot.N)
    u = np.array(jets[0])
    cpr = counts_per_rad(robot)
    data = {"t": t, "phi_L": phi[0], "phi_R": phi[1], "phi_S": phi[2],
            "enc_L": np.round(phi[0] * cpr).astype(np.int64),
            "enc_R": np.round(phi[1] * cpr).astype(np.int64),
            "enc_S": np.round(phi[2] * cpr).astype(np.int64),
            "claw_L": claws[0], "claw_R": claws[1], "u_L": u[0], "u_R": u[1], "theta_m": q[2],
            "s": np.where(t >= t0, t - t0, s)}
    meta = {
        "format": "gaitopt setpoint table 1",
        "gaitopt_version": __version__,
        "gait": gait.degrees(),
        "strides": int(strides),
        "rate_hz": float(rate),
        "rows": int(n),
        "robot": {"name": robot.name, "file": robot.source, "sha256": robot.sha256},
        "ramp": {"position_s": position, "spin_up_s": spin, "total_s": t0,
                 "description": "rest-to-rest quintic from home to the gait pose at gait time "
                 f"{s0:g} s, then the gait on a clock accelerating smoothly from rest to "
                 "full speed at gait time 0"},
        "gait_start_s": t0,
        "claw_overlap_s": overlap,
        "counts_per_rev": 4 * robot.encoder_ppr,
        "home": {"phi": [0.0, 0.0, 0.0], "theta_m_deg": math.degrees(robot.home_sprawl),
                 "crank_L_deg": 0.0, "crank_R_deg": 180.0},
        "peak_motor_speed_rpm": {k: v * 60 / (2 * math.pi) for k, v in peaks.items()},
        "motor_speed_limit_rpm": {"arm": robot.arm_motor_speed_max * 60 / (2 * math.pi),
                                  "sprawl": robot.sprawl_motor_speed_max * 60 / (2 * math.pi)},
        "hardware_check": check.to_dict() if check is not None else None,
        "extrapolated": bool(gait.outside_validated(robot)),
        "outside_validated": gait.outside_validated(robot),
        "columns": {c: COLUMN_MEANING[c] for c in COLUMNS},
        "units": {"t": "s", "phi_L": "rad", "phi_R": "rad", "phi_S": "rad", "enc_L": "counts",
                  "enc_R": "counts", "enc_S": "counts", "claw_L": "1 closed / 0 open",
                  "claw_R": "1 closed / 0 open", "u_L": "m", "u_R": "m", "theta_m": "rad",
                  "s": "s"},
    }
    return SetpointTable(data=data, meta=meta)


def _claws(t: np.ndarray, t0: float, tp: float, strides: int, overlap: float) -> np.ndarray:
    """Claw commands: the swinging hand closes at each switch, the old one opens after."""
    claws = np.zeros((2, len(t)), dtype=np.int64)
    eps = 1e-9
    claws[0] = 1  # the left hand holds during the ramp and the first step
    for k in range(1, 2 * strides + 1):
        ts = t0 + k * tp / 2
        new, old = (1, 0) if k % 2 else (0, 1)
        claws[new][t >= ts - eps] = 1
        claws[old][t >= ts + overlap - eps] = 0
    return claws


def check_limits(gait: Gait, robot: RobotParams) -> None:
    """Refuse a gait outside the robot file's ``[limits]``: sprawl range and period.

    The sprawl sweeps Om - Am .. Om + Am (eq. 13), which must lie in [sprawl_min_deg,
    sprawl_max_deg]; tp must lie in [tp_min, tp_max] (a tolerance of 1e-6 deg and 1e-9 s
    lets an optimised gait that sits on a limit through).

    Raises
    ------
    InputError
        Naming the limit (``limits.sprawl_min_deg`` ...) and the robot file.
    """
    lo, hi = math.degrees(gait.Om - gait.Am), math.degrees(gait.Om + gait.Am)
    lim = {k: math.degrees(getattr(robot, k)) for k in ("sprawl_min", "sprawl_max")}
    src = robot.source
    if lo < lim["sprawl_min"] - 1e-6:
        raise InputError(f"the gait's sprawl reaches Om - Am = {fmt(lo)} deg, below "
                         f"limits.sprawl_min_deg = {fmt(lim['sprawl_min'])} deg of {src}")
    if hi > lim["sprawl_max"] + 1e-6:
        raise InputError(f"the gait's sprawl reaches Om + Am = {fmt(hi)} deg, above "
                         f"limits.sprawl_max_deg = {fmt(lim['sprawl_max'])} deg of {src}")
    if gait.tp < robot.tp_min - 1e-9:
        raise InputError(f"tp = {fmt(gait.tp)} s is below limits.tp_min = {fmt(robot.tp_min)} s "
                         f"of {src}")
    if gait.tp > robot.tp_max + 1e-9:
        raise InputError(f"tp = {fmt(gait.tp)} s is above limits.tp_max = {fmt(robot.tp_max)} s "
                         f"of {src}")


def _check_speeds(peaks: dict[str, float], robot: RobotParams) -> None:
    for name, key in (("arm", "arm_motor_speed_max"), ("sprawl", "sprawl_motor_speed_max")):
        lim = getattr(robot, key)
        if peaks[name] > lim * (1 + 1e-9):
            raise InputError(f"the gait needs {peaks[name] * 60 / (2 * math.pi):.0f} rpm at the "
                             f"{name} motor, above limits.{key}_rpm = "
                             f"{lim * 60 / (2 * math.pi):.0f} rpm of {robot.source}")


def write_setpoints(table: SetpointTable, path: str | Path, force: bool = False) -> Path:
    """Write the table to ``path`` (.csv) and its sidecar ``path.json``, each atomically.

    The table goes first, then the sidecar, which records the table's SHA-256 and row
    count. A crash leaves the old pair, the new pair, or the new table beside the old
    sidecar, which the controller rejects (its ``csv_sha256`` is the old table's):
    never a sidecar that vouches for a table it was not written with.

    Raises
    ------
    InputError
        Bad file name, missing folder, or an existing file without ``force``.
    OutputError
        A file cannot be written (read-only folder, full disk); the old files are intact.
    """
    csv = check_output_path(path, "-o", (".csv",), force=force)
    side = check_output_path(csv.with_suffix(".json"), "sidecar", (".json",), force=force)
    text = table.csv_text()
    data = text.encode("utf-8")
    meta = dict(table.meta, csv_sha256=hashlib.sha256(data).hexdigest(), csv_file=csv.name)
    with atomic_path(csv) as tmp_csv:
        tmp_csv.write_bytes(data)
    with atomic_path(side) as tmp_json:
        tmp_json.write_text(json.dumps(meta, indent=2) + "\n", encoding="utf-8")
    return csv
