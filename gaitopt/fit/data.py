"""Recorded climbs: the CSV of COM positions, the runs file, and their validation.

A recording is a CSV with the header ``t,x,y``: time (s, the recording's own clock) and the
COM position (m, wall frame: x right, y up, any origin), one row per video frame, at any
sample rate. Lines starting with ``#`` are comments; extra columns are ignored. A *run* is
a recording plus the gait it was run with (Am, Om, phim, tp), the initial body orientation
theta_b0, and optionally a known time offset or origin.

Every problem is an :class:`~gaitopt.core.errors.InputError` with one line naming the file
and the row (rows are the file's line numbers, the header being row 1).
"""

from __future__ import annotations

import csv
import hashlib
import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_keys, fmt, read_input, read_toml
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams

#: The columns a recording must have.
COLUMNS = ("t", "x", "y")
#: Fewest samples per stride of the gait (below this a video cannot show a step).
MIN_SAMPLES_PER_STRIDE = 8
#: Most stance phases a recording may span from the gait's start (bounds the work).
MAX_GAIT_STEPS = 10_000
#: Keys of a ``[[run]]`` table of a runs file (angles deg, times s, lengths m).
RUN_KEYS = ("file", "Am", "Om", "phim", "tp", "theta_b0", "time_offset_s", "origin_m")
_TOL = 1e-9


@dataclass(frozen=True)
class Recording:
    """One recorded climb.

    Attributes
    ----------
    path : Path
        The CSV file.
    t : ndarray, shape (n,)
        Sample times, s (strictly increasing).
    xy : ndarray, shape (n, 2)
        COM positions, m (wall frame, the recording's origin).
    sha256 : str
        SHA-256 of the file's bytes (provenance of a calibration).
    rows : ndarray of int, shape (n,)
        The file's line number of each sample (for messages).
    """

    path: Path
    t: np.ndarray
    xy: np.ndarray
    sha256: str
    rows: np.ndarray

    @property
    def duration(self) -> float:
        """Time from the first to the last sample, s."""
        return float(self.t[-1] - self.t[0])

    @property
    def sample_period(self) -> float:
        """Median interval between samples, s."""
        return float(np.median(np.diff(self.t)))


@dataclass(frozen=True)
class Run:
    """A recording and the gait it was run with.

    Attributes
    ----------
    recording : Recording
        The data.
    gait : Gait or FreeFormGait
        The gait the robot played (either family; SI units).
    theta_b0 : float
        Initial body orientation, rad (0 = upright).
    time_offset : float or None
        Known recording time of the gait's t = 0, s; None: estimated.
    origin : tuple of float or None
        Known recording coordinates (m) of the first left-hand foothold; None: estimated.
    """

    recording: Recording
    gait: Gait | FreeFormGait
    theta_b0: float = 0.0
    time_offset: float | None = None
    origin: tuple[float, float] | None = None

    @property
    def file(self) -> str:
        """The recording's file name as given."""
        return str(self.recording.path)


def _number(text: str, where: str, col: str) -> float:
    try:
        v = float(text)
    except ValueError:
        raise InputError(f"{where}: {col} = {text.strip()!r} is not a number") from None
    if not math.isfinite(v):
        raise InputError(f"{where}: {col} = {text.strip()} is not a finite number")
    return v


def read_recording(path: str | Path) -> Recording:
    """Read and validate a recorded climb (CSV with header ``t,x,y``; s and m).

    Raises
    ------
    InputError
        Unreadable file, missing header or columns, a row with too few cells, a cell that
        is not a finite number (NaN, inf, text), non-increasing time, fewer than 3 samples.
        The message names the file and the row (line number).
    """
    p = Path(path)
    raw = read_input(p, "recording")
    try:
        text = raw.decode("utf-8-sig")
    except UnicodeDecodeError:
        raise InputError(f"recording {p}: not a UTF-8 text file") from None
    lines = [(i + 1, ln) for i, ln in enumerate(text.splitlines())
             if ln.strip() and not ln.lstrip().startswith("#")]
    if not lines:
        raise InputError(f"recording {p}: empty file; expected a header t,x,y then one row "
                         "per sample")
    head_row, head = lines[0]
    names = [c.strip() for c in next(csv.reader([head]))]
    missing = [c for c in COLUMNS if c not in names]
    if missing:
        raise InputError(f"recording {p} row {head_row}: missing column(s) {', '.join(missing)}"
                         f" in the header {head.strip()!r}; expected t,x,y (s, m, m)")
    col = [names.index(c) for c in COLUMNS]
    rows, vals = [], []
    for n, line in lines[1:]:
        cells = next(csv.reader([line]))
        where = f"recording {p} row {n}"
        if len(cells) <= max(col):
            raise InputError(f"{where}: {len(cells)} cell(s), the header names {len(names)}")
        vals.append([_number(cells[j], where, c) for j, c in zip(col, COLUMNS)])
        rows.append(n)
    if len(vals) < 3:
        raise InputError(f"recording {p}: {len(vals)} sample row(s); a climb needs many more")
    arr = np.array(vals)
    dt = np.diff(arr[:, 0])
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise InputError(f"recording {p} row {rows[i]}: t = {arr[i, 0]:g} s is not after the "
                         f"previous row's t = {arr[i - 1, 0]:g} s (time must increase)")
    return Recording(path=p, t=arr[:, 0].copy(), xy=arr[:, 1:].copy(),
                     sha256=hashlib.sha256(raw).hexdigest(), rows=np.array(rows))


def check_run(run: Run, robot: RobotParams, where: str) -> None:
    """Check a run against the robot's range and the data's length.

    The gait must be one the robot can run (sprawl Om - Am..Om + Am within the robot's
    sprawl limits and a non-degenerate arm geometry; tp within its period limits), and the
    recording must span at least two strides (2 tp) with at least
    :data:`MIN_SAMPLES_PER_STRIDE` samples per stride.

    Raises
    ------
    InputError
        Naming ``where`` (the run), and the file and row for the data's length.
    """
    g, rec = run.gait, run.recording
    try:
        g.check_limits(robot)
        g.check_geometry(robot)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    if not (math.isfinite(run.theta_b0) and abs(run.theta_b0) < math.pi / 2):
        raise InputError(f"{where}: theta_b0 = {math.degrees(run.theta_b0):g} deg must be in "
                         "(-90, 90) deg")
    if rec.duration < 2 * g.tp - _TOL:
        raise InputError(f"recording {rec.path} row {rec.rows[-1]} (the last): the samples span "
                         f"{rec.duration:.4g} s, less than two strides of the gait "
                         f"(2 tp = {2 * g.tp:g} s)")
    per_stride = g.tp / rec.sample_period
    if per_stride < MIN_SAMPLES_PER_STRIDE:
        raise InputError(f"recording {rec.path}: {1 / rec.sample_period:.3g} Hz gives "
                         f"{per_stride:.3g} samples per stride (tp = {g.tp:g} s); at least "
                         f"{MIN_SAMPLES_PER_STRIDE} are needed")
    if run.time_offset is not None:
        if not math.isfinite(run.time_offset):
            raise InputError(f"{where}: time offset must be a finite number (s)")
        if rec.t[-1] - run.time_offset < 2 * g.tp - _TOL:
            raise InputError(f"{where}: time offset {run.time_offset:g} s leaves "
                             f"{rec.t[-1] - run.time_offset:.4g} s of gait in {rec.path}, less "
                             f"than two strides (2 tp = {2 * g.tp:g} s)")
        steps = (rec.t[-1] - run.time_offset) / (g.tp / 2)
        if steps > MAX_GAIT_STEPS:
            raise InputError(f"{where}: time offset {fmt(run.time_offset)} s puts the gait's "
                             f"start {fmt(steps)} steps before the end of {rec.path}; at most "
                             f"{MAX_GAIT_STEPS} (the offset is the recording time of the "
                             "gait's t = 0)")
    if run.origin is not None and not all(math.isfinite(v) for v in run.origin):
        raise InputError(f"{where}: origin must be two finite numbers (m)")


def _run_number(table: dict, key: str, where: str, unit: str, default: float | None = None
                ) -> float:
    if key not in table:
        if default is None:
            raise InputError(f"{where}: missing key {key} ({unit})")
        return default
    v = table[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{where}: {key} must be a finite number ({unit}), got {v!r}")
    return float(v)


def load_runs(path: str | Path, robot: RobotParams) -> list[Run]:
    """Read a runs file: ``[[run]]`` tables of a recording and its gait.

    Each table has ``file`` (a CSV, relative to the TOML's folder), ``Am``, ``Om``,
    ``phim`` (deg) and ``tp`` (s), and optionally ``theta_b0`` (deg, default 0),
    ``time_offset_s`` (s) and ``origin_m`` ([x, y] m) when those are known.

    Raises
    ------
    InputError
        A bad TOML file, no run, a missing or unknown key, a bad value, a missing or bad
        recording, a gait outside the robot's range.
    """
    p = Path(path)
    data = read_toml(p, "runs file")
    check_keys(data, ["run"], f"runs file {p}")
    tables = data.get("run")
    if not isinstance(tables, list) or not tables or not all(isinstance(t, dict) for t in tables):
        raise InputError(f"runs file {p}: expected one or more [[run]] tables")
    runs = []
    for i, tab in enumerate(tables, start=1):
        where = f"runs file {p} run {i}"
        check_keys(tab, list(RUN_KEYS), where)
        f = tab.get("file")
        if not isinstance(f, str) or not f:
            raise InputError(f"{where}: missing key file (the recording's CSV, relative to "
                             f"{p.parent})")
        gait = Gait.from_degrees(*(_run_number(tab, k, where, "s" if k == "tp" else "deg")
                                   for k in ("Am", "Om", "phim", "tp")))
        off = tab.get("time_offset_s")
        if off is not None:
            off = _run_number(tab, "time_offset_s", where, "s")
        org = tab.get("origin_m")
        if org is not None:
            if (not isinstance(org, list) or len(org) != 2
                    or not all(isinstance(v, (int, float)) and not isinstance(v, bool)
                               and math.isfinite(v) for v in org)):
                raise InputError(f"{where}: origin_m must be [x, y] in m, got {org!r}")
            org = (float(org[0]), float(org[1]))
        run = Run(recording=read_recording(p.parent / f), gait=gait,
                  theta_b0=math.radians(_run_number(tab, "theta_b0", where, "deg", 0.0)),
                  time_offset=off, origin=org)
        check_run(run, robot, where)
        runs.append(run)
    return runs
