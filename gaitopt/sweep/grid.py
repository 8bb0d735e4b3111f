"""The points of a parameter sweep: parsing values, the grid, sweep files.

A sweep is a grid over any of the gait parameters (Am, Om, phim in deg; tp in s), the
resistance (F in N, C in N s/m) and the initial body orientation (theta_b0 in deg); the
parameters not swept take their defaults (Am 0, Om -5, phim 180 deg, tp 2 s, the robot's F
and C, theta_b0 0 deg). Values are a list ``"v1,v2,..."`` or an inclusive range
``"start:stop:step"``; a grid is their Cartesian product (the last parameter fastest) or,
zipped, the lists paired element by element.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from decimal import Decimal, InvalidOperation
from pathlib import Path

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_keys, fmt, is_finite_number, read_toml
from gaitopt.core.robot import RobotParams, load_robot

#: Sweepable parameters, in grid order (the first varies slowest).
PARAMS: tuple[str, ...] = ("Am", "Om", "phim", "tp", "F", "C", "theta_b0")
#: Units of the parameters as given to a sweep.
UNITS: dict[str, str] = {"Am": "deg", "Om": "deg", "phim": "deg", "tp": "s", "F": "N",
                         "C": "N s/m", "theta_b0": "deg"}
#: Gait defaults (deg, s) of the parameters not swept; F and C default to the robot's.
DEFAULTS: dict[str, float] = {"Am": 0.0, "Om": -5.0, "phim": 180.0, "tp": 2.0, "theta_b0": 0.0}
#: Largest number of points in one sweep.
MAX_POINTS = 5_000_000
#: Largest number of stance phases per simulated point.
MAX_STEPS = 200


def unit_of(name: str) -> str:
    """Unit of a sweep parameter as given to a sweep (deg, s, N, N s/m), '' if unknown."""
    return UNITS.get(name, "")


def _finite(text: str, name: str) -> Decimal:
    try:
        d = Decimal(text.strip())
    except InvalidOperation:
        raise InputError(f"{name} = {text.strip()!r} is not a number ({unit_of(name)})") from None
    if not d.is_finite():
        raise InputError(f"{name} = {text.strip()!r} must be a finite number ({unit_of(name)})")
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
                         f"got {fmt(text)}")
    unit = unit_of(name)
    if ":" in text:
        parts = text.split(":")
        if len(parts) != 3:
            raise InputError(f"{name} = {fmt(text)} must be a range 'start:stop:step' ({unit})")
        start, stop, step = (_finite(s, name) for s in parts)
        if step == 0:
            raise InputError(f"{name} = {fmt(text)}: the step must be non-zero ({unit})")
        span = (stop - start) / step
        if span < Decimal("-1e-9"):
            raise InputError(f"{name} = {fmt(text)}: the step's sign must point from start to "
                             f"stop ({unit})")
        count = int((span + Decimal("1e-9")).to_integral_value(rounding="ROUND_FLOOR")) + 1
        if count > MAX_POINTS:
            raise InputError(f"{name} = {fmt(text)} gives {fmt(count)} values; at most "
                             f"{MAX_POINTS}")
        vals = [start + i * step for i in range(count)]
        if abs(vals[-1] - stop) <= abs(step) * Decimal("1e-9"):
            vals[-1] = stop
        return np.array([float(v) for v in vals])
    items = text.split(",")
    if any(not s.strip() for s in items):
        raise InputError(f"{name} = {fmt(text)}: empty value in the list 'v1,v2,...' ({unit})")
    return np.array([float(_finite(s, name)) for s in items])


def _values_from(obj: object, name: str) -> np.ndarray:
    """Values from a parsed TOML value or an API argument: number, sequence or text."""
    if isinstance(obj, str):
        return parse_values(obj, name)
    if isinstance(obj, bool):
        raise InputError(f"{name} must be numbers ({unit_of(name)}), got {obj!r}")
    if isinstance(obj, (int, float, np.integer, np.floating)):
        obj = [obj]
    if isinstance(obj, np.ndarray):
        if obj.ndim != 1:
            raise InputError(f"{name} must be a flat list of numbers ({unit_of(name)}), got "
                             f"an array of shape {obj.shape}")
        items = list(obj)
    else:
        try:
            if not isinstance(obj, Iterable):
                raise TypeError(f"{type(obj).__name__} is not iterable")
            items = list(obj)
        except TypeError:
            raise InputError(f"{name} must be numbers ({unit_of(name)}), got "
                             f"{fmt(obj)}") from None
    if len(items) > MAX_POINTS:
        raise InputError(f"{name}: {len(items)} values; at most {MAX_POINTS}")
    for v in items:
        if isinstance(v, (list, tuple, dict, np.ndarray)):
            raise InputError(f"{name} must be a flat list of numbers ({unit_of(name)}), got "
                             f"a nested list {fmt(obj)}")
        if isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer,
                                                                np.floating)):
            raise InputError(f"{name} must be numbers ({unit_of(name)}), got {fmt(v)}")
        if isinstance(v, int) and not is_finite_number(v):  # beyond any float
            raise InputError(f"{name} values must be finite numbers ({unit_of(name)}), got "
                             f"{fmt(v)}")
    arr = np.array(items, dtype=float)
    if arr.size == 0:
        raise InputError(f"{name}: no values given ({unit_of(name)})")
    if not np.isfinite(arr).all():
        raise InputError(f"{name} values must be finite numbers ({unit_of(name)})")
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
        raise InputError(f"the sweep has {fmt(n)} points; at most {MAX_POINTS}")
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
    data = read_toml(p, "--grid")
    check_keys(data, ["sweep", "steps", "zip"], f"--grid {p}")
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
