"""Gait design problems: a target, bounds, regularisation weights and solver settings.

A problem is plain data, validated once, before any solver is built, and readable from TOML:

.. code-block:: toml

    name = "fastest-vertical"
    [target]
    heading_deg = 90        # 90 = straight up, 0 = right
    speed = "max"           # m/s, or "max" for the fastest gait on the heading
    # velocity = [vx, vy]   # m/s, instead of heading_deg + speed
    [weights]
    swing = 0.0             # weight on (Am / 10 deg)^2: prefer a gentler sprawl swing
    motor_speed = 0.0       # weight on the sum of (peak motor speed / its limit)^2
    [bounds]                # tighten the robot's limits (never widen them)
    Am_deg = [0, 30]
    Om_deg = [-5, 35]
    phim_deg = [0, 360]
    tp_s = [0.5, 4.0]
    [limits]
    hardware = true         # motor voltage and current, claw engagement, claw closing time
    within_validated = false  # keep tp, Am, Om inside the robot file's [validated] ranges
    [robust]                # optional: one gait for several model scenarios
    heading_tol_deg = 3     # every scenario's heading within this of the target, deg
    box = { F = [0.7, 1.3], C = [0.7, 1.3] }  # factors on the robot file's values: the
                            # box's corners and centre are the scenarios ...
    # scenarios = [{ F = 0.7, C = 1.3 }, { F = 1.3 }]  # ... or list them
    [solver]
    nodes_per_phase = 4     # shooting nodes per stance phase (a divisor of the 40 RK4 steps)
    starts = 6              # IPOPT starts seeded from a coarse sweep
    verify_steps = 20       # steps of the independent verification simulation
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_keys, fmt, is_finite_number, read_toml

#: Bounds on the work one problem asks for: IPOPT starts, verification steps.
MAX_STARTS = 100
MAX_VERIFY_STEPS = 1000

_SECTIONS = {
    "target": {"heading_deg", "speed", "velocity"},
    "weights": {"swing", "motor_speed"},
    "bounds": {"Am_deg", "Om_deg", "phim_deg", "tp_s"},
    "solver": {"nodes_per_phase", "starts", "verify_steps"},
    "limits": {"hardware", "within_validated"},
    "robust": {"heading_tol_deg", "box", "scenarios"},
}

#: A model scenario: factors on robot-file values by name, e.g. (("C", 0.7), ("F", 1.3)).
Scenario = tuple[tuple[str, float], ...]


@dataclass(frozen=True)
class Problem:
    """A gait design problem (angles in deg, times in s, speeds in m/s).

    Attributes
    ----------
    heading_deg : float
        Desired climbing direction, deg (90 = straight up, 0 = right, -90 = down).
    speed : float or None
        Desired speed along the heading, m/s (> 0); None asks for the fastest gait.
    swing_weight, motor_speed_weight : float
        Regularisation weights (>= 0) on (Am / 10 deg)^2 and on the sum of the squared peak
        motor speeds over their limits; the speed terms of the objective are in units of
        0.1 m/s, so a weight of 1 trades (Am = 10 deg) for 0.1 m/s of speed.
    Am_deg, Om_deg, phim_deg, tp_s : tuple of float
        (lower, upper) bounds; the robot file's limits apply as well.
    nodes_per_phase : int
        Multiple-shooting nodes per stance phase; the optimiser checks that it divides the
        stance integrator's RK4 steps per phase (40).
    starts : int
        Number of IPOPT starts, seeded from the best points of a coarse sweep
        (1..:data:`MAX_STARTS`).
    verify_steps : int
        Steps of the verifying forward simulation from the upright start
        (8..:data:`MAX_VERIFY_STEPS`).
    hardware_limits : bool
        Enforce the robot's hardware limits: motor voltage (``voltage_margin`` x supply) and
        current along the orbit, claw engagement at each grab and the claw closing time.
    within_validated : bool
        Keep tp, Am and Om inside the robot file's ``[validated]`` ranges.
    robust : tuple of Scenario
        Model scenarios for a robust gait (empty: the nominal robot only): each a tuple of
        (robot-file name, factor on its value) pairs; see :func:`box_scenarios`.
    heading_tol_deg : float
        Robust gaits: every scenario's heading within this of the target, deg (> 0).
    name, description : str
        Labels.
    """

    heading_deg: float = 90.0
    speed: float | None = None
    swing_weight: float = 0.0
    motor_speed_weight: float = 0.0
    Am_deg: tuple[float, float] = (0.0, 30.0)
    Om_deg: tuple[float, float] = (-5.0, 35.0)
    phim_deg: tuple[float, float] = (0.0, 360.0)
    tp_s: tuple[float, float] = (0.5, 4.0)
    nodes_per_phase: int = 4
    starts: int = 6
    verify_steps: int = 20
    hardware_limits: bool = True
    within_validated: bool = False
    robust: tuple[Scenario, ...] = ()
    heading_tol_deg: float = 3.0
    name: str = "cli"
    description: str = field(default="", compare=False)

    def __post_init__(self) -> None:
        _check_finite("heading_deg", self.heading_deg, "deg")
        if self.speed is not None:
            _check_finite("speed", self.speed, "m/s")
            if self.speed <= 0:
                raise InputError(f"speed = {self.speed:g} m/s must be > 0 m/s (or 'max')")
        for name in ("swing_weight", "motor_speed_weight"):
            v = getattr(self, name)
            _check_finite(name, v, "")
            if v < 0:
                raise InputError(f"{name} = {v:g} must be >= 0")
        for name in ("Am_deg", "Om_deg", "phim_deg", "tp_s"):
            lo, hi = _pair(name, getattr(self, name))
            if lo > hi:
                raise InputError(f"bounds.{name} = [{lo:g}, {hi:g}]: lower bound exceeds upper")
        if self.Am_deg[0] < 0:
            raise InputError(f"bounds.Am_deg lower bound {self.Am_deg[0]:g} must be >= 0 deg")
        if self.tp_s[0] <= 0:
            raise InputError(f"bounds.tp_s lower bound {self.tp_s[0]:g} must be > 0 s")
        for name, lo, hi in (("nodes_per_phase", 1, 1000), ("starts", 1, MAX_STARTS),
                             ("verify_steps", 8, MAX_VERIFY_STEPS)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, int) or not lo <= v <= hi:
                raise InputError(f"solver.{name} = {fmt(v)} must be an integer in {lo}..{hi}")
        for name, key in (("hardware_limits", "hardware"),
                          ("within_validated", "within_validated")):
            if not isinstance(getattr(self, name), bool):
                raise InputError(f"limits.{key} must be true or false, got {getattr(self, name)!r}")
        _check_finite("robust.heading_tol_deg", self.heading_tol_deg, "deg")
        if not 0 < self.heading_tol_deg < 90:
            raise InputError(f"heading tolerance {self.heading_tol_deg:g} deg must be in "
                             "(0, 90) deg")
        object.__setattr__(self, "robust", _scenarios(self.robust))
        if self.robust and self.speed is not None:
            raise InputError("robust gaits maximise the worst-case speed on the heading: give "
                             "no target speed (speed = \"max\") with robust scenarios")

    @property
    def target_text(self) -> str:
        """Human description of the target."""
        what = "fastest" if self.speed is None else f"{self.speed:g} m/s"
        return f"{what} on heading {self.heading_deg:g} deg"


def _check_finite(name: str, v: Any, unit: str) -> None:
    if not is_finite_number(v):
        shown = fmt(v)
        raise InputError(f"{name} must be a finite number{' (' + unit + ')' if unit else ''}, "
                         f"got {shown}")


def _pair(name: str, v: Any, section: str = "bounds") -> tuple[float, float]:
    if not (isinstance(v, (tuple, list)) and len(v) == 2):
        what = "[vx, vy] (m/s)" if section == "target" else "[lower, upper]"
        raise InputError(f"{section}.{name} must be a pair {what}, got {fmt(v)}")
    for x in v:
        _check_finite(f"{section}.{name}", x, "")
    return float(v[0]), float(v[1])


def _scenarios(value: Any) -> tuple[Scenario, ...]:
    """Validated, canonical scenarios: tuples of (name, factor > 0) sorted by name."""
    out = []
    if not isinstance(value, (tuple, list)):
        raise InputError(f"robust scenarios must be a list, got {value!r}")
    for sc in value:
        items = sc.items() if isinstance(sc, dict) else sc
        try:
            pairs = sorted((str(k), v) for k, v in items)
        except (TypeError, ValueError):
            raise InputError(f"robust scenario {sc!r} must map robot-file names to "
                             "factors") from None
        for k, v in pairs:
            _check_finite(f"robust scenario factor {k}", v, "")
            if v <= 0:
                raise InputError(f"robust scenario factor {k} = {v:g} must be > 0")
        out.append(tuple((k, float(v)) for k, v in pairs))
    return tuple(out)


def box_scenarios(box: dict[str, tuple[float, float]]) -> tuple[Scenario, ...]:
    """The corners and the centre of a box of factors, e.g. ``{"F": (0.7, 1.3)}``.

    Raises
    ------
    InputError
        An empty box, a bad range, or more than 6 names (2^n corners).
    """
    if not box:
        raise InputError("the robust box needs at least one name=low:high")
    if len(box) > 6:
        raise InputError(f"the robust box has {len(box)} names; at most 6 (2^n corners)")
    names = sorted(box)
    ranges = []
    for k in names:
        lo, hi = _pair(f"robust {k}", box[k])
        if not 0 < lo <= hi:
            raise InputError(f"robust {k} = {lo:g}:{hi:g}: factors must be 0 < low <= high")
        ranges.append((lo, hi))
    corners = {tuple(r[(i >> j) & 1] for j, r in enumerate(ranges)) for i in range(2 ** len(names))}
    centre = tuple((lo + hi) / 2 for lo, hi in ranges)
    return _scenarios([dict(zip(names, c)) for c in sorted(corners)] + [dict(zip(names, centre))])


def parse_robust(text: str) -> tuple[Scenario, ...]:
    """Scenarios from ``"F=0.7:1.3,C=0.7:1.3"`` (factors on robot-file values; a single
    value ``name=f`` fixes a factor): the box's corners and centre."""
    box: dict[str, tuple[float, float]] = {}
    for part in filter(None, (p.strip() for p in text.split(","))):
        name, eq, rng = part.partition("=")
        name = name.strip()
        try:
            if not eq or not name:
                raise ValueError
            vals = [float(v) for v in rng.split(":")]
            if len(vals) not in (1, 2):
                raise ValueError
        except ValueError:
            raise InputError(f"--robust: {part!r} must be name=low:high, e.g. F=0.7:1.3") from None
        if name in box:
            raise InputError(f"--robust: {name} given twice")
        box[name] = (vals[0], vals[-1])
    return box_scenarios(box)


def problem_from_target(heading_deg: float | None = None, speed: float | None = None,
                        velocity: tuple[float, float] | None = None,
                        **kwargs: Any) -> Problem:
    """Build a Problem from a heading (with a speed or fastest) or a velocity vector (m/s)."""
    if velocity is not None:
        if heading_deg is not None or speed is not None:
            raise InputError("give either velocity, or heading_deg with an optional speed")
        vx, vy = _pair("velocity", velocity, "target")
        if math.hypot(vx, vy) == 0:
            raise InputError("velocity must not be zero (m/s)")
        heading_deg, speed = math.degrees(math.atan2(vy, vx)), math.hypot(vx, vy)
    return Problem(heading_deg=90.0 if heading_deg is None else heading_deg, speed=speed,
                   **kwargs)


def load_problem(path: str | Path, **overrides: Any) -> Problem:
    """Read and validate a problem TOML file; ``overrides`` replace its fields.

    Raises
    ------
    InputError
        Missing file, invalid TOML, unknown or ill-typed key, inconsistent bounds.
    """
    p = Path(path)
    data = read_toml(p, "problem file")
    try:
        return _from_table(data, p, overrides)
    except InputError as exc:
        text = str(exc)
        raise InputError(text if text.startswith("problem file") else
                         f"problem file {p}: {text}") from None
    except TypeError as exc:
        raise InputError(f"problem file {p}: {exc}") from None


def _from_table(data: dict[str, Any], p: Path, overrides: dict[str, Any]) -> Problem:
    kw: dict[str, Any] = {"name": data.pop("name", p.stem),
                          "description": data.pop("description", "")}
    check_keys(data, ["name", "description", *_SECTIONS], f"problem file {p}")
    for sec, keys in _SECTIONS.items():
        table = data.get(sec, {})
        if not isinstance(table, dict):
            raise InputError(f"problem file {p}: {sec} must be a table [{sec}]")
        check_keys(table, sorted(keys), f"problem file {p}", sec)
    target = data.get("target", {})
    speed = target.get("speed", "max")
    if speed == "max":
        speed = None
    elif isinstance(speed, str):
        raise InputError(f"problem file {p}: target.speed must be a number (m/s) or \"max\"")
    weights = data.get("weights", {})
    kw.update(swing_weight=weights.get("swing", 0.0),
              motor_speed_weight=weights.get("motor_speed", 0.0))
    for key, v in data.get("bounds", {}).items():
        kw[key] = tuple(_pair(key, v))
    lim = data.get("limits", {})
    for key, attr in (("hardware", "hardware_limits"), ("within_validated", "within_validated")):
        if key in lim:
            kw[attr] = lim[key]
    rob = data.get("robust", {})
    try:
        if "box" in rob and "scenarios" in rob:
            raise InputError("robust: give box or scenarios, not both")
        if "box" in rob:
            if not isinstance(rob["box"], dict):
                raise InputError("robust.box must be a table of name = [low, high]")
            kw["robust"] = box_scenarios(rob["box"])
        elif "scenarios" in rob:
            kw["robust"] = _scenarios(rob["scenarios"])
    except InputError as exc:
        raise InputError(f"problem file {p}: {exc}") from None
    if "heading_tol_deg" in rob:
        kw["heading_tol_deg"] = rob["heading_tol_deg"]
    kw.update(data.get("solver", {}))
    kw.update(overrides)
    if "velocity" in target:
        if "heading_deg" in target or "speed" in target:
            raise InputError("give target.velocity or target.heading_deg/speed, not both")
        return problem_from_target(velocity=target["velocity"], **kw)
    return problem_from_target(heading_deg=target.get("heading_deg", 90.0), speed=speed, **kw)
