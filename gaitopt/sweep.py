"""Parameter sweeps: many gaits simulated at once, written to CSV row by row.

A sweep is a grid over any of the gait parameters (Am, Om, phim in deg; tp in s), the
resistance (F in N, C in N s/m) and the initial body orientation (theta_b0 in deg); the
parameters not swept take their defaults (Am 0, Om -5, phim 180 deg, tp 2 s, the robot's F
and C, theta_b0 0 deg). Every point is one forward simulation from rest
(:func:`gaitopt.simulate`'s compiled RK4 Function, evaluated many columns at a time with
CasADi's ``map`` in threads) and its steady velocity
(:func:`gaitopt.simulation.steady_velocity`). A point that cannot be simulated (input outside
the model, such as a degenerate sprawl range, or a diverged integration) is a row with
``success`` false and the reason, never an aborted sweep.

The CSV (one row per point, inputs first, in the grid's order, the last parameter varying
fastest) is written chunk by chunk, each chunk appended with one write and fsync'd, so an
interrupted sweep leaves a valid prefix, which :func:`sweep_to_csv` with ``resume=True``
continues; the result is byte-identical to an uninterrupted run. Chunks can be computed on
a dask.distributed cluster (optional dependency ``gaitopt[dask]``) with the same code.
"""

from __future__ import annotations

import csv
import io
import itertools
import math
import os
import re
import threading
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass, field
from decimal import Decimal, InvalidOperation
from pathlib import Path
from typing import Any

import numpy as np

from . import model, stance
from .errors import InputError
from .fileio import check_output_path, write_atomic, write_text_atomic
from .gait import Gait
from .robot import RobotParams, load_robot

#: Sweepable parameters, in grid order (the first varies slowest).
PARAMS: tuple[str, ...] = ("Am", "Om", "phim", "tp", "F", "C", "theta_b0")
#: Units of the parameters as given to a sweep.
UNITS: dict[str, str] = {"Am": "deg", "Om": "deg", "phim": "deg", "tp": "s", "F": "N",
                         "C": "N s/m", "theta_b0": "deg"}
#: CSV column names of the inputs.
INPUT_COLUMNS: tuple[str, ...] = ("Am_deg", "Om_deg", "phim_deg", "tp_s", "F_N", "C_Ns_per_m",
                                  "theta_b0_deg")
#: CSV column names of the outputs.
OUTPUT_COLUMNS: tuple[str, ...] = ("vx_m_s", "vy_m_s", "speed_m_s", "heading_deg", "success",
                                   "reason")
COLUMNS: tuple[str, ...] = INPUT_COLUMNS + OUTPUT_COLUMNS
HEADER = ",".join(COLUMNS) + "\n"
#: Gait defaults (deg, s) of the parameters not swept; F and C default to the robot's.
DEFAULTS: dict[str, float] = {"Am": 0.0, "Om": -5.0, "phim": 180.0, "tp": 2.0, "theta_b0": 0.0}
#: Largest number of points in one sweep.
MAX_POINTS = 5_000_000
#: Default number of points per compiled call (and per CSV write).
CHUNK_SIZE = 500
MAX_STEPS = 200
_DEG = math.pi / 180
_DIVERGED = ("integration failed in step {k} (t = {t0:.3f}..{t1:.3f} s): non-finite state, "
             "the motion diverged (fixed-step RK4 on stiff settings: try method 'cvodes')")


def default_threads() -> int:
    """Threads per compiled call: the CPUs this process may use."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except AttributeError:  # not on Linux
        return max(1, os.cpu_count() or 1)


# ------------------------------------------------------------------------ values and grid
def _unit(name: str) -> str:
    return UNITS.get(name, "")


def _finite(text: str, name: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise InputError(f"{name} = {text.strip()!r} is not a number ({_unit(name)})") from None
    if not d.is_finite():
        raise InputError(f"{name} = {text.strip()!r} must be a finite number ({_unit(name)})")
    return d


def parse_values(text: str, name: str) -> np.ndarray:
    """Parse the values of one swept parameter.

    Parameters
    ----------
    text : str
        A list ``"v1,v2,..."`` (one value is a list too) or a range ``"start:stop:step"``:
        start, start + step, ... up to stop inclusive (within 1e-9 step); the step may be
        negative for a falling range. Decimal arithmetic, so ``"0:1:0.1"`` gives 0.3, not
        0.30000000000000004.
    name : str
        The parameter's name (one of :data:`PARAMS`), for messages; values are in its unit
        (deg for angles, s, N, N s/m).

    Returns
    -------
    ndarray of float

    Raises
    ------
    InputError
        For text that is neither form, a non-finite value, a zero step, a range whose step
        points away from stop, or more than :data:`MAX_POINTS` values.
    """
    if not isinstance(text, str):
        raise InputError(f"{name} must be given as text 'v1,v2,...' or 'start:stop:step', "
                         f"got {text!r}")
    unit = _unit(name)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError(f"{name} = {text!r} must be a range 'start:stop:step' ({unit})")
        start, stop, step = (_finite(s, name) for s in parts)
        if step == 0:
            raise InputError(f"{name} = {text!r}: the step must be non-zero ({unit})")
        span = (stop - start) / step
        if span < Decimal("-1e-9"):
            raise InputError(f"{name} = {text!r}: the step's sign must point from start to stop "
                             f"({unit})")
        count = int((span + Decimal("1e-9")).to_integral_value(rounding="ROUND_FLOOR")) + 1
        if count > MAX_POINTS:
            raise InputError(f"{name} = {text!r} gives {count} values; at most {MAX_POINTS}")
        vals = [start + i * step for i in range(count)]
        if abs(vals[-1] - stop) <= abs(step) * Decimal("1e-9"):
            vals[-1] = stop
        return np.array([float(v) for v in vals])
    items = text.split(",")
    if any(not s.strip() for s in items):
        raise InputError(f"{name} = {text!r}: empty value in the list 'v1,v2,...' ({unit})")
    return np.array([float(_finite(s, name)) for s in items])


def _values_from(obj: object, name: str) -> np.ndarray:
    """Values from a parsed TOML value or an API argument: number, sequence or text."""
    if isinstance(obj, str):
        return parse_values(obj, name)
    if isinstance(obj, bool):
        raise InputError(f"{name} must be numbers ({_unit(name)}), got {obj!r}")
    if isinstance(obj, (int, float, np.integer, np.floating)):
        obj = [obj]
    try:
        items = list(np.asarray(obj, dtype=object).ravel())
    except TypeError:
        raise InputError(f"{name} must be numbers ({_unit(name)}), got {obj!r}") from None
    for v in items:
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer,
                                                                np.floating)):
            raise InputError(f"{name} must be numbers ({_unit(name)}), got {v!r}")
    arr = np.array(items, dtype=float)
    if arr.size == 0:
        raise InputError(f"{name}: no values given ({_unit(name)})")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} values must be finite numbers ({_unit(name)})")
    return arr


@dataclass(frozen=True)
class Grid:
    """The points of a sweep, generated chunk by chunk.

    Attributes
    ----------
    values : dict of str to ndarray
        Values of every parameter of :data:`PARAMS` (deg, s, N, N s/m).
    zip : bool
        False: the Cartesian product (the first parameter slowest). True: the swept lists are
        paired element by element (all of the same length; one-value lists are repeated).
    """

    values: dict[str, np.ndarray]
    zip: bool = False

    @property
    def shape(self) -> tuple[int, ...]:
        """Number of values of each parameter, in :data:`PARAMS` order."""
        return tuple(len(self.values[n]) for n in PARAMS)

    @property
    def swept(self) -> tuple[str, ...]:
        """Parameters with more than one value, in :data:`PARAMS` order."""
        return tuple(n for n in PARAMS if len(self.values[n]) > 1)

    def __len__(self) -> int:
        if self.zip:
            return max(self.shape)
        return int(np.prod(self.shape, dtype=np.int64))

    def block(self, i0: int, i1: int) -> np.ndarray:
        """Inputs of points i0..i1-1, shape (7, i1 - i0), rows in :data:`PARAMS` order."""
        idx = np.arange(i0, i1)
        if self.zip:
            cols = [self.values[n][idx if len(self.values[n]) > 1 else np.zeros_like(idx)]
                    for n in PARAMS]
        else:
            sub = np.unravel_index(idx, self.shape) if len(idx) else [idx] * len(PARAMS)
            cols = [self.values[n][s] for n, s in zip(PARAMS, sub)]
        return np.array(cols, dtype=float).reshape(len(PARAMS), len(idx))


def make_grid(grid: Mapping[str, object], robot: RobotParams | None = None,
              zip: bool = False) -> Grid:
    """Build a :class:`Grid` from parameter values, filling in the defaults.

    Parameters
    ----------
    grid : mapping of str to values
        Parameter name (:data:`PARAMS`) to its values: a sequence of numbers, one number, or
        text for :func:`parse_values`. Angles in deg, tp in s, F in N, C in N s/m.
    robot : RobotParams, optional
        Gives the defaults of F and C; default: the paper's robot.
    zip : bool
        Pair the lists element by element instead of taking their product.

    Raises
    ------
    InputError
        For an unknown parameter, bad values, zipped lists of different lengths or more than
        :data:`MAX_POINTS` points.
    """
    robot = load_robot() if robot is None else robot
    if not isinstance(grid, Mapping):
        raise InputError(f"grid must be a mapping of parameter name to values, got {grid!r}")
    for key in grid:
        if key not in PARAMS:
            raise InputError(f"unknown sweep parameter {key!r}; allowed: {', '.join(PARAMS)}")
    defaults = dict(DEFAULTS, F=robot.F, C=robot.C)
    values = {n: (_values_from(grid[n], n) if n in grid else np.array([float(defaults[n])]))
              for n in PARAMS}
    g = Grid(values, bool(zip))
    if g.zip:
        lengths = {n: len(values[n]) for n in g.swept}
        if len(set(lengths.values())) > 1:
            raise InputError("zipped sweep lists must have the same length, got "
                             + ", ".join(f"{n}: {k}" for n, k in lengths.items()))
    n = math.prod(g.shape) if not g.zip else len(g)
    if n > MAX_POINTS:
        raise InputError(f"the sweep has {n} points; at most {MAX_POINTS}")
    return g


def load_grid_file(path: str | Path) -> tuple[dict[str, object], dict[str, object]]:
    """Read a sweep file: a ``[sweep]`` table and optional top-level ``steps`` and ``zip``.

    .. code-block:: toml

        steps = 8            # stance phases per simulation (optional)
        zip = false          # pair the lists instead of the product (optional)
        [sweep]              # parameter = [values] or "start:stop:step" or "v1,v2"
        Om = "-5:15:5"       # deg
        tp = [1, 1.5, 2]     # s

    Returns
    -------
    (dict, dict)
        The ``[sweep]`` table and the settings (``steps``, ``zip``) given.

    Raises
    ------
    InputError
        Unreadable file, invalid TOML, a missing ``[sweep]`` table or an unknown key.
    """
    p = Path(path)
    try:
        data = tomllib.loads(p.read_text(encoding="utf-8"))
    except OSError as exc:
        raise InputError(f"--grid {str(p)!r} cannot be read: {exc.strerror}") from None
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"--grid {p}: not valid TOML ({exc})") from None
    allowed = {"sweep", "steps", "zip"}
    for key in data:
        if key not in allowed:
            raise InputError(f"--grid {p}: unknown key {key!r}; allowed: sweep, steps, zip")
    table = data.get("sweep")
    if not isinstance(table, dict) or not table:
        raise InputError(f"--grid {p}: needs a [sweep] table of parameter = values "
                         f"({', '.join(PARAMS)})")
    settings = {k: data[k] for k in ("steps", "zip") if k in data}
    if "zip" in settings and not isinstance(settings["zip"], bool):
        raise InputError(f"--grid {p}: zip must be true or false")
    if "steps" in settings and (isinstance(settings["steps"], bool)
                                or not isinstance(settings["steps"], int)):
        raise InputError(f"--grid {p}: steps must be an integer in 1..{MAX_STEPS}")
    return dict(table), settings


# ------------------------------------------------------------------------ evaluation
_build_lock = threading.Lock()
_local = threading.local()


def _batch_caller(steps: int, n: int, threads: int):
    """NumpyCaller of the simulation mapped over n columns (one per thread: not shareable)."""
    from .codegen import NumpyCaller
    from .simulation import simulator

    cache = getattr(_local, "callers", None)
    if cache is None:
        cache = _local.callers = {}
    key = (steps, n, threads)
    if key not in cache:
        if len(cache) > 16:
            cache.clear()
        with _build_lock:  # building CasADi Functions is not thread-safe
            fun = simulator(steps)
            mapped = fun.map(n, "thread", threads) if threads > 1 and n > 1 else fun.map(n)
            cache[key] = NumpyCaller(mapped)
    return cache[key]


def _check_points(block: np.ndarray, robot: RobotParams) -> list[str]:
    """The reason each point cannot be simulated ('' when it can), as simulate would say."""
    Am, Om, phim, tp, F, C, thb0 = block
    lo, hi = robot.sprawl_geometry_limits
    bad = ((Am < 0) | (tp <= 0) | (F < 0) | (C < 0) | ~(np.abs(thb0) < 90)
           | ~((lo < Om * _DEG - Am * _DEG) & (Om * _DEG + Am * _DEG < hi)))
    reasons = [""] * block.shape[1]
    for i in np.flatnonzero(bad):
        a, o, ph, t, f, c, th = (float(v) for v in block[:, i])
        try:
            for name, v, unit in (("F", f, "N"), ("C", c, "N s/m")):
                if v < 0:
                    raise InputError(f"{name} = {v:g} {unit} must be >= 0 {unit}")
            if not abs(th) < 90:
                raise InputError(f"theta_b0 = {th:g} deg must be in (-90, 90) deg")
            Gait.from_degrees(a, o, ph, t).check_geometry(robot)
            reasons[i] = "invalid input"  # not reached: the checks above are simulate's
        except InputError as exc:
            reasons[i] = str(exc)
    return reasons


def evaluate_block(block: np.ndarray, robot: RobotParams, steps: int = 8,
                   threads: int = 1) -> tuple[np.ndarray, list[str]]:
    """Simulate the points of one chunk: their steady velocities and failure reasons.

    This is the whole computation of a sweep chunk, run locally or on a dask worker.

    Parameters
    ----------
    block : ndarray, shape (7, n)
        Inputs in :data:`PARAMS` order (Am, Om, phim deg; tp s; F N; C N s/m; theta_b0 deg).
    robot : RobotParams
        The robot; its F and C are replaced by each point's.
    steps : int
        Stance phases per simulation.
    threads : int
        Threads of the compiled call (CasADi ``map`` "thread").

    Returns
    -------
    velocity : ndarray, shape (n, 2)
        Steady velocity (vx, vy) in m/s; NaN where the point failed.
    reasons : list of str
        Why each point failed, '' where it succeeded.
    """
    from .simulation import steady_velocity

    block = np.asarray(block, dtype=float).reshape(len(PARAMS), -1)
    n = block.shape[1]
    reasons = _check_points(block, robot)
    velocity = np.full((n, 2), np.nan)
    ok = np.array([not r for r in reasons], dtype=bool)
    idx = np.flatnonzero(ok)
    if len(idx) == 0:
        return velocity, reasons
    sub = block[:, idx]
    P = np.empty((model.N_PARAM, len(idx)))
    for j, name in enumerate(model.GAIT_NAMES):
        P[j] = sub[j] * _DEG if name != "tp" else sub[j]
    for j, name in enumerate(model.PHYS_NAMES, start=len(model.GAIT_NAMES)):
        P[j] = sub[4] if name == "F" else sub[5] if name == "C" else float(getattr(robot, name))
    thb0 = sub[6] * _DEG
    try:
        X, com, thb, fh = _batch_caller(steps, len(idx), threads)(P, thb0[None, :])
    except RuntimeError:  # never seen with compiled RK4; fall back to one point at a time
        return _evaluate_one_by_one(idx, P, thb0, steps, velocity, reasons)
    k, per = len(idx), stance.DEFAULT_SAMPLES + 1
    good = np.isfinite(X).all(axis=0) & np.isfinite(com).all(axis=0) & np.isfinite(thb[0])
    bad_step = ~good.reshape(k, steps, per).all(axis=2)
    bad_step |= ~np.isfinite(fh).all(axis=0).reshape(k, steps + 1)[:, 1:]
    feet = fh.reshape(2, k, steps + 1).transpose(2, 1, 0)  # (steps + 1, k, 2)
    v, _ = steady_velocity(feet, sub[3][:, None])
    failed = bad_step.any(axis=1)
    v[failed] = np.nan
    velocity[idx] = v
    for j in np.flatnonzero(failed):
        done, tp = int(np.argmax(bad_step[j])), float(sub[3, j])
        reasons[idx[j]] = _DIVERGED.format(k=done + 1, t0=done * tp / 2, t1=(done + 1) * tp / 2)
    return velocity, reasons


def _evaluate_one_by_one(idx: np.ndarray, P: np.ndarray, thb0: np.ndarray, steps: int,
                         velocity: np.ndarray, reasons: list[str]) -> tuple[np.ndarray, list[str]]:
    from .simulation import steady_velocity

    one = _batch_caller(steps, 1, 1)
    for j, i in enumerate(idx):
        try:
            X, com, thb, fh = one(P[:, j], thb0[j])
        except RuntimeError as exc:
            lines = [ln.strip() for ln in str(exc).splitlines() if ln.strip()]
            reasons[i] = f"integrator failed: {lines[-1] if lines else type(exc).__name__}"
            continue
        if not (np.isfinite(X).all() and np.isfinite(com).all() and np.isfinite(thb).all()
                and np.isfinite(fh).all()):
            reasons[i] = "integration failed: non-finite state, the motion diverged"
            continue
        velocity[i] = steady_velocity(fh.T, float(P[3, j]))[0]
    return velocity, reasons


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
class SweepResult:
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
    def success(self) -> np.ndarray:
        """True where the point was simulated to the end."""
        return np.array([not r for r in self.reason], dtype=bool)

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


# ------------------------------------------------------------------------ chunk scheduling
def _check_settings(steps: int, chunk_size: int, threads: int, cli: bool = False) -> None:
    for name, v, lo, hi in (("steps", steps, 1, MAX_STEPS), ("chunk_size", chunk_size, 1, 100_000),
                            ("threads", threads, 1, 256)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            shown = "--" + name.replace("_", "-") if cli else name
            raise InputError(f"{shown} must be an integer in {lo}..{hi}, got {v!r}")


def _chunks(grid: Grid, robot: RobotParams, steps: int, start: int, chunk_size: int,
            threads: int, dask_client: Any = None
            ) -> Iterator[tuple[int, int, np.ndarray, np.ndarray, list[str]]]:
    """Yield (i0, i1, inputs, velocity, reasons) for the chunks from ``start`` on, in order."""
    bounds = [(i0, min(i0 + chunk_size, len(grid))) for i0 in range(start, len(grid), chunk_size)]
    if dask_client is None:
        for i0, i1 in bounds:
            block = grid.block(i0, i1)
            yield (i0, i1, block, *evaluate_block(block, robot, steps, threads))
        return
    try:
        from distributed import as_completed
    except ImportError:
        raise InputError(_NO_DASK) from None
    try:
        window = 2 * max(1, sum(dask_client.nthreads().values())) + 2
    except Exception:  # noqa: BLE001 - an unusual client: a fixed window
        window = 8
    todo = iter(enumerate(bounds))
    futures: dict[Any, int] = {}

    def submit(ac: Any = None) -> None:
        for k, (i0, i1) in itertools.islice(todo, 1):
            fut = dask_client.submit(evaluate_block, grid.block(i0, i1), robot, steps, 1,
                                     pure=False)
            futures[fut] = k
            if ac is not None:
                ac.add(fut)

    for _ in range(window):
        submit()
    done: dict[int, tuple[np.ndarray, list[str]]] = {}
    nxt = 0
    ac = as_completed(list(futures))
    for fut in ac:
        k = futures.pop(fut)
        done[k] = fut.result()
        submit(ac)
        while nxt in done:
            i0, i1 = bounds[nxt]
            yield (i0, i1, grid.block(i0, i1), *done.pop(nxt))
            nxt += 1


_NO_DASK = ("dask is not installed: the --dask option (dask_client) needs dask.distributed, "
            "pip install 'gaitopt[dask]'")


def sweep(grid: Mapping[str, object] | Grid, robot: RobotParams | None = None, steps: int = 8,
          *, zip: bool = False, chunk_size: int = CHUNK_SIZE, threads: int | None = None,
          dask_client: Any = None, progress: bool | None = False) -> SweepResult:
    """Simulate every point of a parameter grid.

    Parameters
    ----------
    grid : mapping of str to values, or Grid
        Parameter name to values (see :func:`make_grid`): Am, Om, phim in deg, tp in s, F in
        N, C in N s/m, theta_b0 in deg; the others take their defaults.
    robot : RobotParams, optional
        Default: the paper's robot.
    steps : int
        Stance phases per simulation (1..200); the steady velocity leaves the first stride out.
    zip : bool
        Pair the swept lists element by element instead of their Cartesian product.
    chunk_size : int
        Points per compiled call.
    threads : int, optional
        Threads per compiled call; default: the CPUs available.
    dask_client : distributed.Client, optional
        Compute the chunks on this dask cluster (one task per chunk, same code).
    progress : bool or None
        Progress bar on stderr: False off (default), None on a terminal only, True always.

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        For a bad grid or setting; a point that cannot be simulated is a failed row instead.
    """
    from .progress import Progress

    robot = load_robot() if robot is None else robot
    g = grid if isinstance(grid, Grid) else make_grid(grid, robot, zip=zip)
    threads = default_threads() if threads is None else threads
    _check_settings(steps, chunk_size, threads)
    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    with Progress(len(g), "sweep", enabled=progress) as bar:
        for i0, i1, _, v, r in _chunks(g, robot, steps, 0, chunk_size, threads, dask_client):
            velocity[i0:i1], reasons[i0:i1] = v, r
            bar.update(i1 - i0)
    return SweepResult(g, velocity, reasons, steps, robot)


def _read_prefix(path: Path, grid: Grid) -> tuple[int, int, np.ndarray, list[str]]:
    """Rows already in an output CSV: (their count, byte length, velocity, reasons)."""
    data = path.read_bytes()
    if not data.startswith(HEADER.encode()):
        raise InputError(f"--resume: {str(path)!r} is not a gaitopt sweep CSV (its header differs)")
    end = data.rfind(b"\n") + 1  # a partial last line (an interrupted write) is dropped
    lines = data[len(HEADER):end].decode("utf-8").splitlines(keepends=True)
    if len(lines) > len(grid):
        raise InputError(f"--resume: {str(path)!r} has {len(lines)} rows, more than this "
                         f"sweep's {len(grid)} points: it was made by a different sweep")
    velocity = np.full((len(lines), 2), np.nan)
    reasons: list[str] = []
    for i0 in range(0, len(lines), CHUNK_SIZE):
        chunk = lines[i0:i0 + CHUNK_SIZE]
        block = grid.block(i0, i0 + len(chunk))
        for j, row in enumerate(csv.reader(chunk)):
            want = [_num(v) for v in block[:, j]]
            if len(row) != len(COLUMNS) or row[:len(INPUT_COLUMNS)] != want:
                raise InputError(f"--resume: row {i0 + j + 1} of {str(path)!r} is not point "
                                 f"{i0 + j + 1} of this sweep: it was made by a different sweep")
            n_in = len(INPUT_COLUMNS)
            ok = row[n_in + 4] == "true"
            if ok:
                velocity[i0 + j] = float(row[n_in]), float(row[n_in + 1])
            reasons.append("" if ok else row[-1])
    nbytes = len(HEADER.encode()) + sum(len(ln.encode()) for ln in lines)
    return len(lines), nbytes, velocity, reasons


def _append(fd: int, text: str) -> None:
    data = memoryview(text.encode("utf-8"))
    while data:
        data = data[os.write(fd, data):]
    os.fsync(fd)


def sweep_to_csv(path: str | Path, grid: Mapping[str, object] | Grid,
                 robot: RobotParams | None = None, steps: int = 8, *, zip: bool = False,
                 resume: bool = False, force: bool = False, chunk_size: int = CHUNK_SIZE,
                 threads: int | None = None, dask_client: Any = None,
                 progress: bool | None = False,
                 on_chunk: Callable[[int, int], None] | None = None) -> tuple[SweepResult, int]:
    """Run a sweep into a CSV file, chunk by chunk, resumable.

    The header is written atomically, then each chunk's rows are appended with one write and
    fsync'd, so an interruption leaves the header and whole rows (at worst a partial last
    line, which ``resume`` drops). With ``resume`` the rows present are checked against the
    grid (the inputs of every row, and the last row recomputed, which catches a different
    robot or step count) and kept; the rest are computed and appended. The final file is
    byte-identical to an uninterrupted run's (:meth:`SweepResult.to_csv`).

    Parameters
    ----------
    path : str or Path
        Output CSV (``.csv``).
    grid, robot, steps, zip, chunk_size, threads, dask_client, progress
        As for :func:`sweep`.
    resume : bool
        Continue from the rows already in ``path`` (a missing file starts afresh).
    force : bool
        Overwrite an existing ``path`` (without ``resume``).
    on_chunk : callable, optional
        ``on_chunk(done, total)`` after each chunk is on disk (points done, in all).

    Returns
    -------
    (SweepResult, int)
        All rows, and how many were kept from the existing file.

    Raises
    ------
    InputError
        Bad grid or setting, bad path, an existing file without ``force`` or ``resume``, or
        a file to resume that another sweep made.
    """
    from .progress import Progress

    if resume and force:
        raise InputError("--resume and --force cannot be combined")
    robot = load_robot() if robot is None else robot
    g = grid if isinstance(grid, Grid) else make_grid(grid, robot, zip=zip)
    threads = default_threads() if threads is None else threads
    _check_settings(steps, chunk_size, threads)
    p = check_output_path(path, "-o", (".csv",), force=force or resume)
    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    kept, nbytes = 0, 0
    if resume and p.exists():
        kept, nbytes, v, r = _read_prefix(p, g)
        velocity[:kept], reasons[:kept] = v, r
        if kept:
            last = evaluate_block(g.block(kept - 1, kept), robot, steps, 1)
            mine = format_rows(g.block(kept - 1, kept), *last)
            theirs = format_rows(g.block(kept - 1, kept), v[-1:], r[-1:])
            if mine != theirs:
                raise InputError(f"--resume: row {kept} of {str(p)!r} differs from its "
                                 "recomputation: it was made with another robot or --steps")
        with open(p, "r+b") as fh:  # drop a partial last line
            fh.truncate(nbytes)
    else:
        write_text_atomic(p, HEADER)
    fd = os.open(p, os.O_WRONLY | os.O_APPEND)
    try:
        with Progress(len(g), "sweep", enabled=progress) as bar:
            bar.update(kept)
            for i0, i1, block, v, r in _chunks(g, robot, steps, kept, chunk_size, threads,
                                               dask_client):
                _append(fd, format_rows(block, v, r))
                velocity[i0:i1], reasons[i0:i1] = v, r
                bar.update(i1 - i0)
                if on_chunk is not None:
                    on_chunk(i1, len(g))
    finally:
        os.close(fd)
    return SweepResult(g, velocity, reasons, steps, robot), kept


# ------------------------------------------------------------------------ figure
_LABELS = {"Am": "Am (deg)", "Om": "Om (deg)", "phim": "φm (deg)", "tp": "tp (s)",
           "F": "F (N)", "C": "C (N s/m)", "theta_b0": "θb(0) (deg)"}


def plot_sweep(result: SweepResult, max_lines: int = 6):
    """Figure of a sweep against its first swept parameter.

    One swept parameter (or a zipped sweep): speed (m/s) and heading (deg) against it.
    Two or more: one line per value of the second (the others at their first value), or,
    for a product grid whose second parameter has more than ``max_lines`` values, a heatmap
    of speed with arrows along the heading. Failed points are gaps marked with a cross.

    Returns
    -------
    matplotlib.figure.Figure
    """
    from matplotlib.figure import Figure

    g = result.grid
    ins = result.inputs
    speed, heading, ok = result.speed, result.heading_deg, result.success
    swept = g.swept or ("Am",)
    x_name = swept[0]
    fixed = ", ".join(f"{n} {g.values[n][0]:g} {_unit(n)}" for n in PARAMS if n not in swept)
    fixed = fixed.replace("theta_b0", "θb(0)").replace("phim", "φm")
    fig = Figure(figsize=(7.5, 5.8), layout="constrained")
    title = f"sweep of {len(result)} gaits, {result.steps} steps"
    if len(swept) >= 2 and not g.zip and len(g.values[swept[1]]) > max_lines:
        y_name = swept[1]
        rest = np.ones(len(result), dtype=bool)
        for n in swept[2:]:
            rest &= ins[n] == g.values[n][0]
        xu, yu = np.unique(g.values[x_name]), np.unique(g.values[y_name])
        ix, iy = np.searchsorted(xu, ins[x_name]), np.searchsorted(yu, ins[y_name])
        S = np.full((len(yu), len(xu)), np.nan)
        H = np.full_like(S, np.nan)
        S[iy[rest], ix[rest]] = np.where(ok[rest], speed[rest], np.nan)
        H[iy[rest], ix[rest]] = np.where(ok[rest], heading[rest], np.nan)
        ax = fig.add_subplot()
        ax.set_facecolor("0.8")
        mesh = ax.pcolormesh(xu, yu, S, shading="nearest", cmap="viridis")
        fig.colorbar(mesh, ax=ax, label="speed (m/s)")
        X, Y = np.meshgrid(xu, yu)
        step = max(1, int(math.ceil(max(len(xu), len(yu)) / 25)))
        sl = (slice(None, None, step), slice(None, None, step))
        hr = np.radians(H[sl])
        ax.quiver(X[sl], Y[sl], np.cos(hr), np.sin(hr), color="white", pivot="middle",
                  scale=1.2 * max(len(xu), len(yu)) / step, width=0.004)
        ax.set_xlabel(_LABELS[x_name])
        ax.set_ylabel(_LABELS[y_name])
        ax.set_title(title + "\nspeed (colour), heading (arrows; up = 90 deg)"
                     + ("; grey: failed" if (~ok[rest]).any() else "")
                     + (f"\n{fixed}" if fixed else ""), fontsize=9)
        return fig
    ax_s, ax_h = fig.subplots(2, 1, sharex=True)
    if len(swept) >= 2 and not g.zip:
        rest = np.ones(len(result), dtype=bool)
        for n in swept[2:]:
            rest &= ins[n] == g.values[n][0]
        groups = [(f"{_LABELS[swept[1]].split(' (')[0]} = {v:g} {_unit(swept[1])}",
                   rest & (ins[swept[1]] == v)) for v in g.values[swept[1]][:max_lines]]
        if len(swept) > 2:
            fixed = ", ".join([fixed] if fixed else []
                              + [f"{n} {g.values[n][0]:g} {_unit(n)}" for n in swept[2:]])
    else:
        label = " + ".join(swept) + " zipped" if g.zip and len(swept) > 1 else None
        groups = [(label, np.ones(len(result), dtype=bool))]
    for label, sel in groups:
        order = np.argsort(ins[x_name][sel], kind="stable")
        x = ins[x_name][sel][order]
        good = ok[sel][order]
        s = np.where(good, speed[sel][order], np.nan)
        h = np.where(good, heading[sel][order], np.nan)
        line, = ax_s.plot(x, s, marker="o", ms=3, label=label)
        ax_h.plot(x, h, marker="o", ms=3, color=line.get_color())
        if (~good).any():
            ax_s.plot(x[~good], np.zeros((~good).sum()), "x", color=line.get_color(), ms=7)
    ax_s.set_ylabel("speed (m/s)")
    ax_h.set_ylabel("heading (deg; 90 = up)")
    ax_h.set_xlabel(_LABELS[x_name] + (" (zipped: " + ", ".join(
        f"{n} {g.values[n][0]:g}..{g.values[n][-1]:g} {_unit(n)}" for n in swept[1:]) + ")"
        if g.zip and len(swept) > 1 else ""))
    ax_s.grid(alpha=0.3)
    ax_h.grid(alpha=0.3)
    if any(lbl for lbl, _ in groups):
        ax_s.legend(fontsize=8)
    ax_s.set_title(title + ("; x at 0: failed" if not ok.all() else "")
                   + (f"\n{fixed}" if fixed else ""), fontsize=9)
    return fig


# ------------------------------------------------------------------------ command line
_FLAGS = (("--Am", "Am", "DEG", "sprawl swing amplitude, deg (default 0 deg)"),
          ("--Om", "Om", "DEG", "sprawl offset, deg (default -5 deg)"),
          ("--phim", "phim", "DEG", "phase between sprawl and arm length, deg (default 180 deg)"),
          ("--tp", "tp", "S", "actuation period (one stride), s (default 2 s)"),
          ("--F", "F", "N", "resultant Coulomb friction, N (default: the robot's, 2.5 N)"),
          ("--C", "C", "N_S_PER_M", "resultant viscous damping, N s/m (default: the robot's, "
           "17.5 N s/m)"),
          ("--theta-b0", "theta_b0", "DEG", "initial body orientation, deg, 0 = upright "
           "(default 0 deg)"))
_NEG_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?([,:].*)?$")


def register(subparsers: Any) -> None:
    """Add the ``gaitopt sweep`` subcommand to the ``gaitopt`` parser's subparsers."""
    sp = subparsers.add_parser(
        "sweep", help="simulate a grid of gaits and write their velocities to CSV",
        description="Simulate every point of a grid over the gait (Am, Om, phim, tp), the "
        "resistance (F, C) and the initial orientation (theta_b0), and write one CSV row per "
        "point: the inputs, the steady velocity (m/s), speed (m/s), heading (deg) and whether "
        "it succeeded (with the reason when not). Values: a list 'v1,v2,...' or a range "
        "'start:stop:step' (stop included). Parameters not given take their defaults.")
    sp._negative_number_matcher = _NEG_NUMBER  # let "--Om -5:15:5" pass as a value
    gg = sp.add_argument_group("grid (a list 'v1,v2,...' or a range 'start:stop:step')")
    for flag, dest, metavar, what in _FLAGS:
        gg.add_argument(flag, dest=dest, metavar=metavar, help=what)
    gg.add_argument("--grid", metavar="FILE.toml", help="sweep file: a [sweep] table of "
                    "parameter = [values] or \"start:stop:step\" (units as above), optional "
                    "steps and zip; the flags above override it")
    gg.add_argument("--zip", action="store_true", default=None,
                    help="pair the swept lists element by element (same length) instead of "
                    "their Cartesian product")
    sp.add_argument("--steps", type=int, metavar="N", help="stance phases per simulation, "
                    f"1..{MAX_STEPS} (default 8; the steady velocity leaves the first stride out)")
    sp.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the "
                    "paper's robot, robot/ko2016.toml)")
    og = sp.add_argument_group("output and execution")
    og.add_argument("-o", "--output", metavar="FILE.csv", required=True,
                    help="output CSV, one row per point (required)")
    og.add_argument("--plot", metavar="FILE.png", help="also write a figure: speed (m/s) and "
                    "heading (deg) against the first swept parameter")
    og.add_argument("--resume", action="store_true", help="continue an interrupted sweep from "
                    "the rows already in the output CSV")
    og.add_argument("--force", action="store_true", help="overwrite an existing output CSV")
    og.add_argument("--dask", metavar="ADDRESS", help="run the chunks on the dask.distributed "
                    "scheduler at ADDRESS (e.g. tcp://host:8786; needs gaitopt[dask])")
    og.add_argument("--chunk-size", type=int, default=CHUNK_SIZE, metavar="N",
                    help=f"points per compiled call and per CSV write, 1..100000 (default "
                    f"{CHUNK_SIZE})")
    og.add_argument("--threads", type=int, metavar="N", help="threads per compiled call, "
                    "1..256 (default: the CPUs available)")
    sp.set_defaults(func=cmd_sweep)


def cmd_sweep(args: Any) -> int:
    """``gaitopt sweep``: run a sweep into a CSV (and a figure); returns the exit status."""
    values: dict[str, object] = {}
    settings: dict[str, object] = {}
    if args.grid is not None:
        values, settings = load_grid_file(args.grid)
    for n in PARAMS:
        text = getattr(args, n)
        if text is not None:
            values[n] = parse_values(text, n)
    steps = args.steps if args.steps is not None else settings.get("steps", 8)
    zipped = args.zip if args.zip is not None else settings.get("zip", False)
    robot = load_robot(args.robot)
    grid = make_grid(values, robot, zip=bool(zipped))
    threads = default_threads() if args.threads is None else args.threads
    _check_settings(steps, args.chunk_size, threads, cli=True)
    if args.resume and args.force:
        raise InputError("--resume and --force cannot be combined")
    out = check_output_path(args.output, "-o", (".csv",), force=args.force or args.resume)
    plot = check_output_path(args.plot, "--plot", (".png",)) if args.plot else None
    client = None
    if args.dask is not None:
        try:
            from distributed import Client
        except ImportError:
            raise InputError(_NO_DASK) from None
        try:
            client = Client(args.dask, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            msg = " ".join(str(exc).split())[:160]
            raise InputError(f"--dask {args.dask!r}: cannot connect to a dask scheduler "
                             f"({msg})") from None
    try:
        result, kept = sweep_to_csv(out, grid, robot, steps, resume=args.resume,
                                    force=args.force, chunk_size=args.chunk_size,
                                    threads=threads, dask_client=client, progress=None)
    finally:
        if client is not None:
            client.close()
    if plot is not None:
        write_atomic(plot, lambda tmp: plot_sweep(result).savefig(tmp, dpi=130, format="png"))
    failed = int((~result.success).sum())
    print(f"sweep: {len(result)} points over {', '.join(grid.swept) or 'no parameter'}"
          f"{' (zipped)' if grid.zip and len(grid.swept) > 1 else ''}, {steps} steps each; "
          f"{len(result) - failed} succeeded, {failed} failed"
          + (f"; {kept} rows kept from the existing file" if args.resume else "")
          + f"; wrote {out}" + (f" and {plot}" if plot is not None else ""))
    return 0
