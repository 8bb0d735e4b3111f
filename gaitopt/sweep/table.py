"""The sweep's CSV table and result object: rows, reading back a partial file to resume.

One row per point, in the grid's order: the inputs, then vx, vy (m/s), speed (m/s), heading
(deg, 90 = up), success and the reason of a failure. Numbers are written with ``repr`` so
they read back exactly, which makes a resumed file byte-identical to an uninterrupted one.
"""

from __future__ import annotations

import csv
import io
import math
import os
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt, read_input, write_text_atomic
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import RobotParams
from gaitopt.sweep.grid import PARAMS, Grid

#: CSV column names of the inputs.
INPUT_COLUMNS: tuple[str, ...] = ("Am_deg", "Om_deg", "phim_deg", "tp_s", "F_N", "C_Ns_per_m",
                                  "theta_b0_deg")
#: CSV column names of the outputs.
OUTPUT_COLUMNS: tuple[str, ...] = ("vx_m_s", "vy_m_s", "speed_m_s", "heading_deg", "success",
                                   "reason")
COLUMNS: tuple[str, ...] = INPUT_COLUMNS + OUTPUT_COLUMNS
HEADER = ",".join(COLUMNS) + "\n"
#: Default number of points per compiled call (and per CSV write).
CHUNK_SIZE = 500


# ------------------------------------------------------------------------ rows and result
def _num(v: float) -> str:
    return repr(float(v))


def format_rows(block: np.ndarray, velocity: np.ndarray, reasons: Sequence[str]) -> str:
    """CSV text of the rows of one chunk (inputs, velocity, speed, heading, success, reason)."""
    buf = io.StringIO()
    w = csv.writer(buf, lineterminator="\n")
    for i in range(block.shape[1]):
        ins = [_num(v) for v in block[:, i]]
        if reasons[i]:
            w.writerow(ins + ["", "", "", "", "false", reasons[i]])
        else:
            vx, vy = float(velocity[i, 0]), float(velocity[i, 1])
            w.writerow(ins + [_num(vx), _num(vy), _num(math.hypot(vx, vy)),
                              _num(math.degrees(math.atan2(vy, vx))), "true", ""])
    return buf.getvalue()


@dataclass
class SweepResult(Result):
    """Outcome of a sweep: one entry per grid point, in grid order.

    Attributes
    ----------
    grid : Grid
        The points.
    velocity : ndarray, shape (n, 2)
        Steady velocity (vx, vy), m/s; NaN where the point failed.
    reason : list of str
        Why each point failed; '' where it succeeded.
    steps : int
        Stance phases per simulation.
    robot : RobotParams
        The robot (F and C per point from the grid).
    """

    grid: Grid
    velocity: np.ndarray
    reason: list[str]
    steps: int
    robot: RobotParams | None = field(default=None, repr=False)

    def __len__(self) -> int:
        return len(self.reason)

    @property
    def inputs(self) -> dict[str, np.ndarray]:
        """Each parameter's value at every point (deg, s, N, N s/m)."""
        block = self.grid.block(0, len(self))
        return {n: block[i] for i, n in enumerate(PARAMS)}

    @property
    def ok(self) -> np.ndarray:
        """Per point: True where it was simulated to the end."""
        return np.array([not r for r in self.reason], dtype=bool)

    @property
    def status(self) -> Status:  # type: ignore[override]  # read-only: the base's is a field
        """``success``: the sweep ran to the end (a point that failed is a row with a reason)."""
        return Status.SUCCESS

    @property
    def message(self) -> str:  # type: ignore[override]  # derived from the points, not stored
        """How many points were simulated and how many failed."""
        failed = int((~self.ok).sum())
        return (f"{len(self)} points, {self.steps} steps each: {len(self) - failed} simulated, "
                f"{failed} failed")

    def to_dict(self) -> dict:
        """Plain dict: status, message and the counts (the rows are in :meth:`to_csv`)."""
        return {**super().to_dict(), "points": len(self), "failed": int((~self.ok).sum()),
                "steps": self.steps, "swept": list(self.grid.swept)}

    @property
    def speed(self) -> np.ndarray:
        """Magnitude of the steady velocity, m/s (NaN where failed)."""
        return np.array([math.hypot(vx, vy) for vx, vy in self.velocity.tolist()])

    @property
    def heading_deg(self) -> np.ndarray:
        """Direction of the steady velocity, atan2(vy, vx) in deg (90 = up; NaN where failed)."""
        return np.array([math.degrees(math.atan2(vy, vx)) for vx, vy in self.velocity.tolist()])

    def to_csv(self, path: str | Path | None = None) -> str:
        """The CSV text (header and one row per point); written atomically to ``path`` if given."""
        parts = [HEADER]
        for i0 in range(0, len(self), CHUNK_SIZE):
            i1 = min(i0 + CHUNK_SIZE, len(self))
            parts.append(format_rows(self.grid.block(i0, i1), self.velocity[i0:i1],
                                     self.reason[i0:i1]))
        text = "".join(parts)
        if path is not None:
            write_text_atomic(path, text)
        return text


def read_prefix(path: Path, grid: Grid) -> tuple[int, int, np.ndarray, list[str]]:
    """Rows already in an output CSV: (their count, byte length, velocity, reasons).

    Every kept row must be point k of ``grid`` (its inputs as gaitopt writes them) and be
    exactly the row gaitopt writes for its own vx, vy or failure reason (so speed and
    heading agree with vx, vy and nothing was edited or garbled); a partial last line, what
    an interrupted append leaves, is dropped.

    Raises
    ------
    InputError
        ``"--resume: row k (line k+1) of <path> ..."`` naming what is wrong with the row.
    """
    data = read_input(path, "--resume:")
    if not data.startswith(HEADER.encode()):
        raise InputError(f"--resume: {str(path)!r} is not a gaitopt sweep CSV (its header differs)")
    end = data.rfind(b"\n") + 1  # a partial last line (an interrupted write) is dropped
    raw_lines = [ln + b"\n" for ln in data[len(HEADER):end].split(b"\n")[:-1]]
    if len(raw_lines) > len(grid):
        raise InputError(f"--resume: {str(path)!r} has {fmt(len(raw_lines))} rows, more than "
                         f"this sweep's {fmt(len(grid))} points: it was made by a different "
                         "sweep")
    velocity = np.full((len(raw_lines), 2), np.nan)
    reasons: list[str] = []
    n_in = len(INPUT_COLUMNS)
    for i0 in range(0, len(raw_lines), CHUNK_SIZE):
        chunk = raw_lines[i0:i0 + CHUNK_SIZE]
        block = grid.block(i0, i0 + len(chunk))
        for j, raw in enumerate(chunk):
            k = i0 + j + 1
            where = f"--resume: row {k} (line {k + 1}) of {str(path)!r}"
            try:
                line = raw.decode("utf-8")
            except UnicodeDecodeError:
                raise InputError(f"{where} is not UTF-8 text: the file is damaged") from None
            try:
                row = next(csv.reader([line]))
            except (csv.Error, StopIteration):
                raise InputError(f"{where} is not a CSV row: the file is damaged") from None
            want = [_num(v) for v in block[:, j]]
            if len(row) != len(COLUMNS) or row[:n_in] != want:
                raise InputError(f"{where} is not point {k} of this sweep: it was made by a "
                                 "different sweep")
            flag = row[n_in + 4]
            if flag not in ("true", "false"):
                raise InputError(f"{where}: success = {flag[:20]!r} must be true or false: "
                                 "the file is damaged")
            v = np.full((1, 2), np.nan)
            reason = row[-1]
            if flag == "true":
                for c in (0, 1):
                    try:
                        v[0, c] = float(row[n_in + c])
                    except ValueError:
                        raise InputError(f"{where}: {OUTPUT_COLUMNS[c]} = "
                                         f"{row[n_in + c][:20]!r} is not a number: the file "
                                         "is damaged") from None
                reason = ""
            elif not reason:
                raise InputError(f"{where}: a failed row without its reason: the file is damaged")
            if format_rows(block[:, j:j + 1], v, [reason]) != line:
                raise InputError(f"{where} is not as gaitopt writes it (speed and heading must "
                                 "follow from vx, vy; numbers in full): the file is damaged")
            velocity[k - 1] = v[0]
            reasons.append(reason)
    nbytes = len(HEADER.encode()) + sum(len(ln) for ln in raw_lines)
    return len(raw_lines), nbytes, velocity, reasons


def append_rows(fd: int, text: str) -> None:
    """Append CSV rows to an open file with one write, then fsync (a crash keeps whole rows)."""
    data = memoryview(text.encode("utf-8"))
    while data:
        data = data[os.write(fd, data):]
    os.fsync(fd)
