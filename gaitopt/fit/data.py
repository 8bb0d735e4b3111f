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
from gaitopt.core.fileio import check_keys, fmt, is_finite_number, read_input, read_toml
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams

#: The columns a recording must have.
COLUMNS = ("t", "x", "y")
#: Fewest samples per stride of the gait (below this a video cannot show a step).
MIN_SAMPLES_PER_STRIDE = 8
#: Most stance phases (tp / 2 each) a recording may span, with the two strides before its
#: first sample that the time offset may reach: 200 strides, 6.7 min of climbing at tp = 2 s.
#: The fit's work grows with it (a 200 s recording at tp = 2 s took 18 s on the 2-core
#: development machine); a longer climb is fitted in pieces (runs of a runs file).
MAX_FIT_STEPS = 400
#: Most stance phases of all runs of one fit together (each at most MAX_FIT_STEPS).
MAX_TOTAL_STEPS = 1200
#: Most full fits started (``starts``) and Levenberg-Marquardt iterations per start
#: (``max_iter``): with the steps simulated they bound the work of a fit.
MAX_STARTS, MAX_ITER = 100, 1000
#: Most samples per stride a fit uses: two per RK4 step of the prediction (40 per step, a
#: node every tp / 80, between which the COM is a cubic): what the model resolves. A denser
#: recording (motion capture at 1 kHz) is averaged in blocks of consecutive samples down to
#: this (:func:`decimate`); the mean of k samples keeps their information about the
#: parameters (its noise is sigma / sqrt(k)), so the standard errors stay those of all the
#: samples. (One per node, blocks of tp / 80, biased F by 3 standard errors on a 200 s
#: recording at 1 kHz; blocks of tp / 160 by half of one.)
MAX_SAMPLES_PER_STRIDE = 160
#: A cell farther than this many times the recording's own extent beyond it is not data.
OUTLIER_EXTENTS = 10.0
#: Smallest extent assumed per column (t s, x m, y m): a robot hanging still moves a few mm.
MIN_EXTENT = {"t": 1.0, "x": 1.0, "y": 1.0}
#: Largest magnitude of a cell (t s, x m, y m): a recording's clock may be Unix time; a
#: position farther than 10 km from the camera's origin is no climb on a wall.
MAX_CELL = {"t": 1e10, "x": 1e4, "y": 1e4}
UNITS = {"t": "s", "x": "m", "y": "m"}
#: Keys of a ``[[run]]`` table of a runs file (angles deg, times s, lengths m).
RUN_KEYS = ("file", "gait", "Am", "Om", "phim", "tp", "theta_b0", "time_offset_s",
            "origin_m")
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
        shown = text.strip() if len(text.strip()) <= 8 else repr(text.strip()[:20] + "...")
        raise InputError(f"{where}: {col} = {shown} is not a finite number")
    return v


def _bad_row(cells: list[str], row: int, p: Path, col: list[int], n_names: int) -> None:
    """Raise the InputError of a row with too few cells or a cell that is not a finite
    number."""
    where = f"recording {p} row {row}"
    if len(cells) <= max(col):
        raise InputError(f"{where}: {len(cells)} cell(s), the header names {n_names}")
    for j, c in zip(col, COLUMNS):
        _number(cells[j], where, c)
    raise InputError(f"{where}: not a row of numbers")  # (not reached)


def read_recording(path: str | Path) -> Recording:
    """Read and validate a recorded climb (CSV with header ``t,x,y``; s and m).

    Raises
    ------
    InputError
        Unreadable file, missing header or columns, a row with too few cells, a cell that
        is not a finite number (NaN, inf, text) or far outside the recording's own range
        (:func:`check_cells`), non-increasing time, fewer than 3 samples. The message names
        the file and the row (line number).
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
    arr = np.empty((len(lines) - 1, 3))
    rows = np.array([n for n, _ in lines[1:]], dtype=np.int64)
    reader = csv.reader(ln for _, ln in lines[1:])
    c0, c1, c2 = col
    for i, cells in enumerate(reader):
        try:
            arr[i] = (float(cells[c0]), float(cells[c1]), float(cells[c2]))
        except (ValueError, IndexError):
            _bad_row(cells, rows[i], p, col, len(names))
    bad = ~np.isfinite(arr).all(axis=1)
    if bad.any():  # NaN or inf: named with the cell as written
        i = int(np.argmax(bad))
        _bad_row(next(csv.reader([lines[1 + i][1]])), rows[i], p, col, len(names))
    if len(arr) < 3:
        raise InputError(f"recording {p}: {len(arr)} sample row(s); a climb needs many more")
    check_cells(arr, rows, p)
    dt = np.diff(arr[:, 0])
    if (dt <= 0).any():
        i = int(np.argmax(dt <= 0)) + 1
        raise InputError(f"recording {p} row {rows[i]}: t = {fmt(arr[i, 0])} s is not after "
                         f"the previous row's t = {fmt(arr[i - 1, 0])} s (time must increase)")
    return Recording(path=p, t=arr[:, 0].copy(), xy=arr[:, 1:].copy(),
                     sha256=hashlib.sha256(raw).hexdigest(), rows=rows)


def check_cells(arr: np.ndarray, rows: np.ndarray, path: str | Path) -> None:
    """Refuse a cell that cannot be a measurement: far outside the recording's own range.

    Per column (t s, x m, y m) the recording's own range is that of its samples without
    the most extreme 1 % at each end (at least one sample each: a single corrupt cell does
    not widen it); its extent is at least :data:`MIN_EXTENT`. A cell more than
    :data:`OUTLIER_EXTENTS` (10) extents beyond that range, or larger than
    :data:`MAX_CELL` in magnitude, is not data (a stray ``1e300``, a unit slip in one cell).

    Raises
    ------
    InputError
        Naming the file, the row (its line number) and the cell.
    """
    n = len(arr)
    k = max(1, n // 100)
    for j, c in enumerate(COLUMNS):
        v = arr[:, j]
        big = np.abs(v) > MAX_CELL[c]
        if big.any():
            i = int(np.argmax(big))
            raise InputError(f"recording {path} row {rows[i]}: {c} = {fmt(v[i])} {UNITS[c]} "
                             f"is not a measurement (beyond {fmt(MAX_CELL[c])} {UNITS[c]})")
        if n <= 2 * k:
            continue
        part = np.partition(v, (k, n - 1 - k))
        lo, hi = float(part[k]), float(part[n - 1 - k])
        reach = OUTLIER_EXTENTS * max(hi - lo, MIN_EXTENT[c])
        far = (v < lo - reach) | (v > hi + reach)
        if far.any():
            i = int(np.argmax(far))
            raise InputError(f"recording {path} row {rows[i]}: {c} = {fmt(v[i])} {UNITS[c]} "
                             f"is far outside the recording's own range {fmt(lo)}..{fmt(hi)} "
                             f"{UNITS[c]} (more than {fmt(OUTLIER_EXTENTS)} times its extent "
                             "beyond it): a corrupt cell or another unit")


def noise_level(xy: np.ndarray) -> float:
    """The data's own noise, m: a robust standard deviation per coordinate from the second
    differences of consecutive samples (1.4826 MAD / sqrt(6); the smooth motion adds little
    to them at a video's rate), pooled over the columns of ``xy`` (n, c)."""
    d2 = np.diff(xy, 2, axis=0)
    if d2.size == 0:
        return 0.0
    return 1.4826 * float(np.median(np.abs(d2 - np.median(d2, axis=0)))) / math.sqrt(6)


def decimate(rec: Recording, tp: float, per_stride: int = MAX_SAMPLES_PER_STRIDE
             ) -> tuple[Recording, int]:
    """A dense recording averaged down to at most ``per_stride`` samples per stride.

    Consecutive samples are averaged in blocks of k (time and position alike; a last,
    shorter block keeps the recording's end), k the smallest that brings the median sample
    period to at least tp / ``per_stride``. Returns the recording (itself when k = 1) and k.
    Each block keeps its first sample's row number for messages.
    """
    k = int(math.ceil(tp / (per_stride * rec.sample_period) - 1e-9))
    if k <= 1:
        return rec, 1
    n = len(rec.t)
    starts = np.arange(0, n, k)
    counts = np.diff(np.append(starts, n))
    t = np.add.reduceat(rec.t, starts) / counts
    xy = np.add.reduceat(rec.xy, starts, axis=0) / counts[:, None]
    return Recording(path=rec.path, t=t, xy=xy, sha256=rec.sha256, rows=rec.rows[starts]), k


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
    span = (rec.duration + 2 * g.tp) / (g.tp / 2)  # with the offset's reach before the start
    if span > MAX_FIT_STEPS:
        raise InputError(f"recording {rec.path}: {fmt(rec.duration)} s at tp = {fmt(g.tp)} s "
                         f"spans {fmt(round(span))} steps; a fit takes at most {MAX_FIT_STEPS} "
                         f"(about {fmt(MAX_FIT_STEPS * g.tp / 2)} s of climbing at this tp): "
                         "fit a shorter piece, or several pieces as runs of a runs file")
    if run.time_offset is not None:
        if not math.isfinite(run.time_offset):
            raise InputError(f"{where}: time offset must be a finite number (s)")
        if rec.t[-1] - run.time_offset < 2 * g.tp - _TOL:
            raise InputError(f"{where}: time offset {run.time_offset:g} s leaves "
                             f"{rec.t[-1] - run.time_offset:.4g} s of gait in {rec.path}, less "
                             f"than two strides (2 tp = {2 * g.tp:g} s)")
        steps = (rec.t[-1] - run.time_offset) / (g.tp / 2)
        if steps > MAX_FIT_STEPS:
            raise InputError(f"{where}: time offset {fmt(run.time_offset)} s puts the gait's "
                             f"start {fmt(steps)} steps before the end of {rec.path}; at most "
                             f"{MAX_FIT_STEPS} (the offset is the recording time of the "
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
    if not is_finite_number(v):
        raise InputError(f"{where}: {key} must be a finite number ({unit}), got {fmt(v)}")
    return float(v)


def _run_gait(tab: dict, path: Path, where: str) -> Gait | FreeFormGait:
    """The gait of a ``[[run]]`` table: its Am, Om, phim, tp or its ``gait`` file."""
    if "gait" not in tab:
        return Gait.from_degrees(*(_run_number(tab, k, where, "s" if k == "tp" else "deg")
                                   for k in ("Am", "Om", "phim", "tp")))
    from gaitopt.core.gaitfile import load_gait

    clash = [k for k in ("Am", "Om", "phim", "tp") if k in tab]
    if clash:
        raise InputError(f"{where}: gait = FILE gives the whole gait: drop {', '.join(clash)}")
    if not isinstance(tab["gait"], str) or not tab["gait"]:
        raise InputError(f"{where}: gait must be the name of a gait file (relative to "
                         f"{path.parent}), got {fmt(tab['gait'])}")
    try:
        return load_gait(path.parent / tab["gait"])[0]
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def load_runs(path: str | Path, robot: RobotParams) -> list[Run]:
    """Read a runs file: ``[[run]]`` tables of a recording and its gait.

    Each table has ``file`` (a CSV, relative to the TOML's folder) and its gait: ``Am``,
    ``Om``, ``phim`` (deg) and ``tp`` (s), or ``gait`` (a gait file of either kind,
    sinusoidal or free-form, relative to the TOML's folder), and optionally ``theta_b0``
    (deg, default 0), ``time_offset_s`` (s) and ``origin_m`` ([x, y] m) when those are known.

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
        gait = _run_gait(tab, p, where)
        off = tab.get("time_offset_s")
        if off is not None:
            off = _run_number(tab, "time_offset_s", where, "s")
        org = tab.get("origin_m")
        if org is not None:
            if not (isinstance(org, list) and len(org) == 2
                    and all(is_finite_number(v) for v in org)):
                shown = (f"[{', '.join(fmt(v) for v in org)}]" if isinstance(org, list)
                         else fmt(org))
                raise InputError(f"{where}: origin_m must be [x, y] in m, got {shown}")
            org = (float(org[0]), float(org[1]))
        run = Run(recording=read_recording(p.parent / f), gait=gait,
                  theta_b0=math.radians(_run_number(tab, "theta_b0", where, "deg", 0.0)),
                  time_offset=off, origin=org)
        check_run(run, robot, where)
        runs.append(run)
    return runs
