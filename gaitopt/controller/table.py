"""The setpoint table as the robot reads it: CSV plus JSON sidecar, validated.

This is the robot side of the one contract between design and robot: it reads only the table
written by ``gaitopt export``, its sidecar and the robot description, and nothing of
gaitopt's model, simulation or optimiser.
"""

from __future__ import annotations

import csv
import hashlib
import json
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.robot import RobotParams

REQUIRED = ("t", "phi_L", "phi_R", "phi_S", "enc_L", "enc_R", "enc_S", "claw_L", "claw_R")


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
    meta : dict
        The JSON sidecar.
    columns : dict
        Every column of the CSV as float arrays (model-side columns included).
    """

    t: np.ndarray
    phi: np.ndarray
    enc: np.ndarray
    claw: np.ndarray
    rate: float
    meta: dict
    columns: dict


def load_table(path: str | Path, robot: RobotParams) -> Table:
    """Read and validate a setpoint table and its sidecar ``path.json``.

    Raises
    ------
    InputError
        Missing file or column, a non-numeric or non-finite value (row named), time that is
        not increasing at the sidecar's rate (row named), a sidecar for another robot file
        or for another table (its ``csv_sha256``).
    """
    p = Path(path)
    side = p.with_suffix(".json")
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise InputError(f"setpoint table {str(p)!r} cannot be read: {exc.strerror}") from None
    try:
        meta = json.loads(side.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"sidecar {str(side)!r} cannot be read: {exc.strerror}") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"sidecar {side}: not valid JSON ({exc.msg}, line {exc.lineno})") from None
    if not isinstance(meta, dict):
        raise InputError(f"sidecar {side}: must be a JSON object")
    table = parse_table(text, meta, robot, p, side)
    digest = meta.get("csv_sha256")
    if digest is not None and digest != hashlib.sha256(text.encode()).hexdigest():
        raise InputError(f"sidecar {side} does not match {p}: the table's SHA-256 differs from "
                         "the sidecar's csv_sha256 (the table was changed, or the sidecar "
                         "belongs to another table)")
    return table


def parse_table(text: str, meta: dict, robot: RobotParams, p: str | Path = "<memory>",
                side: str | Path = "<memory sidecar>") -> Table:
    """Validate a setpoint table given as CSV text and its sidecar dict (what
    :func:`load_table` reads from the files; ``p`` and ``side`` name them in messages).

    Raises
    ------
    InputError
        As :func:`load_table`.
    """
    rows = list(csv.reader(text.splitlines()))
    if not rows:
        raise InputError(f"setpoint table {p}: empty file")
    header = [h.strip() for h in rows[0]]
    missing = [c for c in REQUIRED if c not in header]
    if missing:
        raise InputError(f"setpoint table {p}: missing column(s) {', '.join(missing)}")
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
            raise InputError(f"setpoint table {p}: row {i} has a non-numeric value") from None
        bad = [header[j] for j, v in enumerate(vals) if not math.isfinite(v)]
        if bad:
            raise InputError(f"setpoint table {p}: row {i}, field {bad[0]} is not finite")
        data[i - 2] = vals
    cols = {h: data[:, j] for j, h in enumerate(header)}
    rate = meta.get("rate_hz")
    if not isinstance(rate, (int, float)) or not math.isfinite(rate) or rate <= 0:
        raise InputError(f"sidecar {side}: rate_hz must be a positive number, got {rate!r}")
    t = cols["t"]
    dt = np.diff(t)
    if np.any(dt <= 0):
        raise InputError(f"setpoint table {p}: row {int(np.argmax(dt <= 0)) + 3}: time t is not "
                         "increasing")
    off = np.abs(dt - 1.0 / rate) > 1e-6 / rate + 1e-9
    if np.any(off):
        k = int(np.argmax(off))
        raise InputError(f"setpoint table {p}: row {k + 3}: time step {dt[k]:.6g} s does not "
                         f"match the sidecar's rate_hz = {rate:g} (step {1 / rate:.6g} s)")
    rob_meta = meta.get("robot", {})
    if rob_meta.get("sha256") != robot.sha256:
        raise InputError(f"sidecar {side}: made for robot file {rob_meta.get('file')!r} "
                         f"(sha256 {str(rob_meta.get('sha256'))[:12]}...), not for "
                         f"{robot.source} (sha256 {robot.sha256[:12]}...)")
    for c in ("claw_L", "claw_R"):
        if not np.isin(cols[c], (0.0, 1.0)).all():
            k = int(np.argmax(~np.isin(cols[c], (0.0, 1.0))))
            raise InputError(f"setpoint table {p}: row {k + 2}, field {c} must be 0 or 1")
    phi = np.vstack([cols["phi_L"], cols["phi_R"], cols["phi_S"]])
    enc = np.vstack([cols["enc_L"], cols["enc_R"], cols["enc_S"]]).astype(np.int64)
    claw = np.vstack([cols["claw_L"], cols["claw_R"]]).astype(np.int64)
    return Table(t=t, phi=phi, enc=enc, claw=claw, rate=float(rate), meta=meta, columns=cols)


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
                 meta=segment.meta, columns=cols)
