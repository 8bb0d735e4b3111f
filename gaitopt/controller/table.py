"""The setpoint table as the robot reads it: CSV plus JSON sidecar, validated.

This is the robot side of the one contract between design and robot: it reads only the table
written by ``gaitopt export``, its sidecar and the robot description, and nothing of
gaitopt's model, simulation or optimiser.
"""

from __future__ import annotations

import csv
import hashlib
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import read_input
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import HANDS, MOTORS, RobotParams

from .sidecar import MAX_ROWS, Sidecar, read_sidecar

REQUIRED = ("t", "phi_L", "phi_R", "phi_S", "enc_L", "enc_R", "enc_S", "claw_L", "claw_R")
#: Largest table file read (bytes): MAX_ROWS rows of 13 columns of at most ~40 characters.
MAX_BYTES = MAX_ROWS * 512
#: Tolerance of the angle range checks at the motor shaft, rad (1/3000 of a count at 512
#: pulses per revolution): the table's angles are the exporter's own doubles.
ANGLE_TOL = 1e-6


@dataclass
class Table:
    """A validated setpoint table.

    Attributes
    ----------
    t : ndarray (n,)
        Tick times, s (uniform at ``rate``).
    phi : ndarray (3, n)
        Motor-shaft angle setpoints (left arm, right arm, sprawl), rad.
    enc : ndarray (3, n) of int
        The same in quadrature counts.
    claw : ndarray (2, n) of int
        Claw commands (left, right), 1 closed.
    rate : float
        Tick rate, Hz.
    sidecar : Sidecar
        The JSON sidecar, checked and typed.
    columns : dict
        Every column of the CSV as float arrays (model-side columns included).
    """

    t: np.ndarray
    phi: np.ndarray
    enc: np.ndarray
    claw: np.ndarray
    rate: float
    sidecar: Sidecar
    columns: dict

    @classmethod
    def of_rows(cls, t: np.ndarray, phi: np.ndarray, enc: np.ndarray, claw: np.ndarray,
                rate: float, sidecar: Sidecar) -> Table:
        """A table made in memory (e.g. a steering segment): its columns are the
        :data:`REQUIRED` ones, from the arrays."""
        cols = {"t": t, **{f"{n}_{m}": a[i].astype(float) for n, a in
                           (("phi", phi), ("enc", enc)) for i, m in enumerate(MOTORS)},
                **{f"claw_{m}": claw[i].astype(float) for i, m in enumerate(HANDS)}}
        return cls(t=t, phi=phi, enc=enc, claw=claw, rate=float(rate), sidecar=sidecar,
                   columns={c: cols[c] for c in REQUIRED})


def load_table(path: str | Path, robot: RobotParams) -> Table:
    """Read and validate a setpoint table and its sidecar ``path.json``.

    The checks, in order: the sidecar is a gaitopt setpoint-table sidecar with fields of the
    right types; the table has the sidecar's ``rows`` and its bytes hash to the sidecar's
    ``csv_sha256`` (so a sidecar copied from another export, or a table cut short, is
    refused); every cell is a finite number, time starts at 0 and steps at the sidecar's
    rate and ends where the declared strides end (:func:`check_table_end`: a table cut and
    its sidecar edited to match is refused); the sidecar was made for this robot file and
    its gait is inside the robot's ``[limits]``; and every cell is physically possible
    (:func:`check_ranges`).

    Raises
    ------
    InputError
        One line naming the file and the mismatch, or the row (as a line number of the
        file, the header being row 1) and column of a bad cell.
    """
    p = Path(path)
    side = p.with_suffix(".json")
    sidecar = read_sidecar(side, robot)
    try:
        size = os.stat(p).st_size
    except OSError as exc:
        raise InputError(f"setpoint table {str(p)!r} cannot be read: {exc.strerror}") from None
    if size > MAX_BYTES:
        raise InputError(f"setpoint table {p}: {size:.6g} bytes, more than a table of "
                         f"{MAX_ROWS} rows can have ({MAX_BYTES} bytes)")
    raw = read_input(p, "setpoint table")
    lines = raw.split(b"\n")
    if lines and lines[-1] == b"":
        lines.pop()
    if len(lines) - 1 != sidecar.rows:
        raise InputError(f"setpoint table {p} has {max(len(lines) - 1, 0)} data rows, its "
                         f"sidecar {side.name} says {sidecar.rows}: the table is cut short or "
                         "the sidecar belongs to another table")
    digest = hashlib.sha256(raw).hexdigest()
    if digest != sidecar.csv_sha256:
        raise InputError(f"setpoint table {p} does not match its sidecar {side.name}: the "
                         f"table's sha256 is {digest[:12]}..., the sidecar's csv_sha256 "
                         f"{str(sidecar.csv_sha256)[:12]}... (a sidecar of another export, or an "
                         "edited table)")
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = raw[:exc.start].count(b"\n") + 1
        raise InputError(f"setpoint table {p}: row {line} is not UTF-8 text") from None
    return parse_table(text, sidecar, robot, p, side)


def parse_table(text: str, sidecar: Sidecar | dict, robot: RobotParams,
                p: str | Path = "<memory>",
                side: str | Path = "<memory sidecar>") -> Table:
    """Validate a setpoint table given as CSV text and its sidecar dict (what
    :func:`load_table` reads from the files; ``p`` and ``side`` name them in messages).

    The sidecar is checked as by :func:`load_table` (a copy is kept), except that an
    in-memory one need not carry ``csv_sha256`` (there is no file to bind); the rows must
    be the sidecar's ``rows``, and every cell is checked.

    Raises
    ------
    InputError
        As :func:`load_table`.
    """
    raw = sidecar.to_dict() if isinstance(sidecar, Sidecar) else sidecar
    meta = Sidecar.from_dict(raw, robot, f"sidecar {side}", bound=False)
    try:
        rows = list(csv.reader(text.splitlines()))
    except csv.Error as exc:
        raise InputError(f"setpoint table {p}: not a CSV table ({exc})") from None
    if len(rows) - 1 != meta.rows:
        raise InputError(f"setpoint table {p} has {max(len(rows) - 1, 0)} data rows, its "
                         f"sidecar says {meta.rows}")
    if not rows:
        raise InputError(f"setpoint table {p}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise InputError(f"setpoint table {p}: missing column(s) {', '.join(missing)}")
    dup = sorted({h for h in header if header.count(h) > 1})
    if dup:
        raise InputError(f"setpoint table {p}: column(s) {', '.join(dup)} appear more than once")
    if len(rows) < 3:
        raise InputError(f"setpoint table {p}: needs at least 2 data rows")
    data = np.empty((len(rows) - 1, len(header)))
    for i, row in enumerate(rows[1:], start=2):
        if len(row) != len(header):
            raise InputError(f"setpoint table {p}: row {i} has {len(row)} fields, "
                             f"header has {len(header)}")
        try:
            vals = [float(v) for v in row]
        except ValueError:
            j = next(j for j, v in enumerate(row) if not _is_float(v))
            raise InputError(f"setpoint table {p}: row {i}, column {header[j]} = "
                             f"{row[j][:20]!r} is not a number") from None
        bad = [header[j] for j, v in enumerate(vals) if not math.isfinite(v)]
        if bad:
            raise InputError(f"setpoint table {p}: row {i}, field {bad[0]} is not finite")
        data[i - 2] = vals
    cols = {h: data[:, j] for j, h in enumerate(header)}
    rate = meta.rate_hz
    t = cols["t"]
    if abs(t[0]) > 1e-9:
        raise InputError(f"setpoint table {p}: row 2: time t = {t[0]:.6g} s must start at 0 s")
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise InputError(f"setpoint table {p}: row {int(np.argmax(dt <= 0)) + 3}: time t is not "
                         "increasing")
    off = np.abs(dt - 1.0 / rate) > 1e-6 / rate + 1e-9
    if np.any(off):
        k = int(np.argmax(off))
        raise InputError(f"setpoint table {p}: row {k + 3}: time step {dt[k]:.6g} s does not "
                         f"match the sidecar's rate_hz = {rate:g} (step {1 / rate:.6g} s)")
    check_table_end(meta, float(t[-1]), str(p))
    for c in ("claw_L", "claw_R"):
        if not np.isin(cols[c], (0.0, 1.0)).all():
            k = int(np.argmax(~np.isin(cols[c], (0.0, 1.0))))
            raise InputError(f"setpoint table {p}: row {k + 2}, field {c} must be 0 or 1")
    check_ranges(cols, meta, robot, str(p))
    phi = np.vstack([cols["phi_L"], cols["phi_R"], cols["phi_S"]])
    enc = np.vstack([cols["enc_L"], cols["enc_R"], cols["enc_S"]]).astype(np.int64)
    claw = np.vstack([cols["claw_L"], cols["claw_R"]]).astype(np.int64)
    return Table(t=t, phi=phi, enc=enc, claw=claw, rate=float(rate), sidecar=meta,
                 columns=cols)


def check_table_end(sidecar: Sidecar, t_end: float, where: str) -> None:
    """The table must end where the strides its sidecar declares end: not inside one.

    The sidecar's ``strides`` (its schedule's, transitions included) start at
    ``gait_start_s`` and last the schedule's duration (strides x tp for one gait); export
    writes ticks up to the first one at or after that end. A table whose last tick
    (``t_end``, s) falls before it, or more than a tick after it, was cut (or extended)
    and its sidecar edited to match: its last stride would be played cut short.

    Raises
    ------
    InputError
        Naming the table, its last tick and the declared end.
    """
    if sidecar.free_form and not sidecar.schedule:
        # A free-form gait's own table (not a schedule's): strides x tp.
        duration = sidecar.strides * sidecar.gait_params.tp
    else:
        schedule = sidecar.schedule_obj()
        if schedule.total_strides != sidecar.strides:
            raise InputError(f"setpoint table {where}: its sidecar declares "
                             f"{sidecar.strides} strides, its schedule "
                             f"{schedule.total_strides}")
        duration = schedule.duration
    end = sidecar.gait_start_s + duration
    tick = 1.0 / sidecar.rate_hz
    if not end - 1e-6 * tick - 1e-9 <= t_end < end + tick + 1e-9:
        cut = "ends inside" if t_end < end else "runs past"
        raise InputError(f"setpoint table {where}: its last row (t = {t_end:.6g} s) {cut} the "
                         f"{sidecar.strides} strides its sidecar declares (gait start "
                         f"{sidecar.gait_start_s:.6g} s + {duration:.6g} s = "
                         f"{end:.6g} s): the table was cut or extended")


def _is_float(v: str) -> bool:
    try:
        float(v)
    except ValueError:
        return False
    return True


def allowed_ranges(meta: Sidecar, robot: RobotParams) -> dict[str, tuple[float, float, str]]:
    """What each motor-angle column may hold, from the sidecar's gait and ramp, rad.

    The table starts at home (all motor angles 0) and moves rest-to-rest to the gait's pose,
    then plays the gait (from gait time -spin_up/2 to the last row) in which

    - the sprawl motor angle is phi_S = Ns (theta_m - home) with theta_m in Om - Am ..
      Om + Am (eq. 13), so phi_S lies in Ns (min(Om - Am, home) - home) .. Ns (max(Om +
      Am, home) - home);
    - each arm motor turns at N omega: phi = N (omega s + Om - home) (eq. 15), so phi_L and
      phi_R lie between 0, the ramp's start N (-omega spin_up / 2 + Om - home) and the
      last row's N (omega s_end + Om - home).

    Returns
    -------
    dict
        Column -> (lowest, highest, what sets them).
    """
    if meta.free_form and not (meta.schedule and len(meta.schedule) > 1):
        return _free_form_ranges(meta, robot)
    home = robot.home_sprawl
    s_end = (meta.rows - 1) / meta.rate_hz - meta.gait_start_s
    if meta.schedule and len(meta.schedule) > 1:
        # Several legs: the crank turns one revolution per stride (phase 2 pi sigma, eq. 15)
        # and the legs' profiles blend (convex combinations: offset and swing, or a
        # free-form leg's whole profiles), so the sprawl stays within the legs' widest range
        # and a crank's rotation within 2 pi sigma +- the largest bound of their crank
        # series (0 for sinusoids).
        schedule = meta.schedule_obj()
        start = _ramp_start(schedule.legs[0].gait, meta, robot)
        oms = [leg.gait.Om for leg in schedule.legs]
        ranges = [_sprawl_bounds(leg.gait) for leg in schedule.legs]
        dev = max(_crank_bound(leg.gait) for leg in schedule.legs)
        n_strides = len(schedule.strides())
        tick = 2 * math.pi / meta.rate_hz / min(leg.gait.tp for leg in schedule.legs)
        arm = [0.0, *start, robot.N * (2 * math.pi * n_strides + tick + max(oms) + dev - home),
               robot.N * (min(oms) - dev - home)]
        lo, hi = min(r[0] for r in ranges), max(r[1] for r in ranges)
    else:
        g = meta.gait
        am, om, tp = math.radians(g["Am"]), math.radians(g["Om"]), g["tp"]
        w = 2 * math.pi / tp
        start = robot.N * (-w * meta.ramp["spin_up_s"] / 2 + om - home)
        arm = [0.0, start, robot.N * (w * s_end + om - home)]
        lo, hi = om - am, om + am
    spr = (robot.Ns * (min(lo, home) - home), robot.Ns * (max(hi, home) - home))
    arm_why = "home, the ramp and the strides of the sidecar's gait or schedule (eq. 15)"
    spr_why = "home and the sidecar's sprawl range Om-Am..Om+Am, times Ns"
    return {"phi_L": (min(arm), max(arm), arm_why), "phi_R": (min(arm), max(arm), arm_why),
            "phi_S": (*spr, spr_why)}


def _ramp_start(gait: Gait | FreeFormGait, meta: Sidecar, robot: RobotParams) -> list[float]:
    """The arm motor angles (rad) where the first gait's play starts, at gait time -spin_up / 2
    (eq. 15): N (omega s + Om - home), or a free-form crank's N (rho + Om - home) (both)."""
    s0 = -meta.ramp["spin_up_s"] / 2
    if isinstance(gait, FreeFormGait):
        return [float(robot.N * (gait.crank(s0 / gait.tp, 0, side) - shift + gait.Om
                                 - robot.home_sprawl))
                for side, shift in ((1, 0.0), (-1, math.pi))]
    return [robot.N * (2 * math.pi * s0 / gait.tp + gait.Om - robot.home_sprawl)]


def _sprawl_bounds(gait: Gait | FreeFormGait) -> tuple[float, float]:
    """(lowest, highest) sprawl of a gait's strides, rad: Om -+ Am (eq. 13), or a free-form
    profile's true range."""
    if isinstance(gait, FreeFormGait):
        return gait.sprawl_range()
    return gait.Om - gait.Am, gait.Om + gait.Am


def _crank_bound(gait: Gait | FreeFormGait) -> float:
    """A bound (rad) on |rho - 2 pi sigma| of a gait's cranks: 0 for a sinusoid, the sum of
    the crank harmonics' amplitudes for a free-form gait."""
    if isinstance(gait, FreeFormGait):
        return float(sum(math.hypot(c, d) for c, d in zip(gait.crank_cos, gait.crank_sin,
                                                         strict=True)))
    return 0.0


def _free_form_ranges(meta: Sidecar, robot: RobotParams) -> dict[str, tuple[float, float, str]]:
    """:func:`allowed_ranges` of a free-form gait's table: each crank turns forward only
    (phi_L = N (rho_L + Om - home), phi_R = N (rho_R - pi + Om - home), rho increasing), so
    an arm motor's angle lies between home, its value at the ramp's start (gait time
    -spin_up / 2) and at the last row; the sprawl within the profile's true range."""
    gait = meta.gait_params
    if not isinstance(gait, FreeFormGait):
        raise TypeError("_free_form_ranges takes a free-form gait's sidecar")
    home = robot.home_sprawl
    s_end = (meta.rows - 1) / meta.rate_hz - meta.gait_start_s
    sig = np.array([-meta.ramp["spin_up_s"] / 2, s_end]) / gait.tp
    arm = [0.0]
    for side, shift in ((1, 0.0), (-1, math.pi)):
        arm += list(robot.N * (gait.crank(sig, 0, side) - shift + gait.Om - home))
    lo, hi = gait.sprawl_range()
    spr = (robot.Ns * (min(lo, home) - home), robot.Ns * (max(hi, home) - home))
    arm_why = "home, the ramp and the strides of the sidecar's free-form gait (eq. 15)"
    spr_why = "home and the sidecar's free-form sprawl range, times Ns"
    return {"phi_L": (min(arm), max(arm), arm_why), "phi_R": (min(arm), max(arm), arm_why),
            "phi_S": (*spr, spr_why)}


def check_ranges(cols: dict[str, np.ndarray], meta: Sidecar, robot: RobotParams,
                 where: str) -> None:
    """Every cell physically possible: angles in :func:`allowed_ranges`, counts matching them.

    Encoder counts must be whole numbers within half a count (rounding) of the motor angle
    times the counts per radian (4 x pulses/rev / 2 pi of the robot file); the model-side
    columns, when present, must agree with the motor angles (theta_m = home + phi_S / Ns)
    and lie in the crank-slider's stroke (u_L, u_R in ln + l2 - l1 .. ln + l2 + l1).

    Raises
    ------
    InputError
        ``"setpoint table <path>: row R, column C = v ...: outside ..."``.
    """
    def fail(col: str, k: int, what: str) -> None:
        raise InputError(f"setpoint table {where}: row {k + 2}, column {col} = "
                         f"{cols[col][k]:.6g} {what}")

    for col, (lo, hi, why) in allowed_ranges(meta, robot).items():
        tol = ANGLE_TOL + 1e-12 * max(abs(lo), abs(hi))
        bad = (cols[col] < lo - tol) | (cols[col] > hi + tol)
        if bad.any():
            fail(col, int(np.argmax(bad)), f"rad is outside {lo:.6g}..{hi:.6g} rad ({why})")
    cpr = robot.counts_per_rad
    for m in MOTORS:
        enc, phi = cols[f"enc_{m}"], cols[f"phi_{m}"]
        bad = (enc != np.round(enc)) | (np.abs(enc - phi * cpr) > 0.5 + 1e-6)
        if bad.any():
            k = int(np.argmax(bad))
            fail(f"enc_{m}", k, f"counts does not match phi_{m} = {phi[k]:.6g} rad "
                 f"({phi[k] * cpr:.6g} counts at {cpr:.6g} counts/rad)")
    if "theta_m" in cols:
        want = robot.home_sprawl + cols["phi_S"] / robot.Ns
        bad = np.abs(cols["theta_m"] - want) > ANGLE_TOL
        if bad.any():
            fail("theta_m", int(np.argmax(bad)), "rad does not match home + phi_S / Ns")
    lo, hi = robot.ln + robot.l2 - robot.l1, robot.ln + robot.l2 + robot.l1
    for col in ("u_L", "u_R"):
        if col in cols:
            bad = (cols[col] < lo - 1e-9) | (cols[col] > hi + 1e-9)
            if bad.any():
                fail(col, int(np.argmax(bad)), f"m is outside the arm's stroke {lo:.6g}..{hi:.6g}"
                     " m (ln + l2 -+ l1)")


def table_sha256(path: str | Path) -> str:
    """SHA-256 of a table file (the sidecar records it as ``csv_sha256``)."""
    return hashlib.sha256(Path(path).read_bytes()).hexdigest()


def splice_table(table: Table, segment: Table, tol_rad: float = 1e-6,
                 tol_speed: float = 0.05) -> Table:
    """The table with its rows from the segment's first tick on replaced by the segment.

    How a re-planned remainder reaches the running controller: ``segment`` (same rate,
    starting on one of the table's ticks after its first) holds the new setpoints from that
    tick to its own end; its first row must equal the table's there within ``tol_rad`` (rad
    at the motor shafts) and its first step within ``tol_speed`` (rad/s), so that the motors
    see no jump in angle or speed.

    Returns
    -------
    Table
        The spliced table; its sidecar is the segment's, its columns those both have.

    Raises
    ------
    InputError
        Another rate, a start off the table's ticks or outside (0, end], or a jump.
    """
    if abs(segment.rate - table.rate) > 1e-9 * table.rate:
        raise InputError(f"table segment at {segment.rate:g} Hz does not match the table's "
                         f"{table.rate:g} Hz")
    k = int(round(segment.t[0] * table.rate))
    if not (0 < k < len(table.t)) or abs(table.t[k] - segment.t[0]) > 1e-6 / table.rate:
        raise InputError(f"table segment starts at t = {segment.t[0]:.6f} s, not on a tick of "
                         f"the table after its first (0..{table.t[-1]:.3f} s)")
    jump = float(np.max(np.abs(segment.phi[:, 0] - table.phi[:, k])))
    if jump > tol_rad:
        raise InputError(f"table segment at t = {segment.t[0]:.3f} s jumps {jump:.3g} rad at a "
                         "motor shaft: the motors cannot follow it")
    if len(segment.t) > 1 and k + 1 < len(table.t):
        dw = float(np.max(np.abs((segment.phi[:, 1] - segment.phi[:, 0])
                                 - (table.phi[:, k + 1] - table.phi[:, k])))) * table.rate
        if dw > tol_speed:
            raise InputError(f"table segment at t = {segment.t[0]:.3f} s changes a motor's "
                             f"speed by {dw:.3g} rad/s at once: the motors cannot follow it")
    cols = {c: np.concatenate([table.columns[c][:k], segment.columns[c]])
            for c in table.columns if c in segment.columns}
    return Table(t=np.concatenate([table.t[:k], segment.t]),
                 phi=np.hstack([table.phi[:, :k], segment.phi]),
                 enc=np.hstack([table.enc[:, :k], segment.enc]),
                 claw=np.hstack([table.claw[:, :k], segment.claw]), rate=table.rate,
                 sidecar=segment.sidecar, columns=cols)
