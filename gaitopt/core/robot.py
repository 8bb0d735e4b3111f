"""Robot descriptions: the TOML file of Table 1, resistance, drive and limits.

The schema is fixed: every key below is required and an unknown key is an error, so a typo
in a robot file cannot silently fall back to a default. Angles are given in degrees in the
file and stored in radians; speeds in rpm in the file and stored in rad/s. :data:`SCHEMA`
holds the scalar keys, :data:`RANGES` the ``[lower, upper]`` pairs (the ``[validated]``
table: where the model was checked against the real robot), :data:`PHYSICAL` the physical
range of every value, checked on load (and by :meth:`RobotParams.replace`).
"""

from __future__ import annotations

import dataclasses
import hashlib
import math
import os
from dataclasses import dataclass
from functools import cache
from importlib import resources
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_keys, fmt, is_finite_number, read_toml_bytes

#: The physical range of every robot-file value, in the file's unit: section -> key ->
#: (lower, upper). Generous on purpose: a climbing robot ten times larger or smaller than the
#: paper's (a thousand times the mass) loads; a value outside is no robot (``m = 1e300``,
#: ``voltage_max = 1e300``) and is refused on load, naming the file and the key. The bounds
#: are inclusive except those in :data:`OPEN_BOUNDS`. They are stated in the shipped robot
#: file's comments and in docs/cli.md.
PHYSICAL: dict[str, dict[str, tuple[float, float]]] = {
    "body": {"m": (1e-3, 1e4), "Rg": (1e-4, 10.0), "a": (1e-4, 10.0),
             "alpha_deg": (-90.0, 90.0), "width": (1e-4, 10.0), "length": (1e-4, 10.0)},
    "arm": {"ln": (0.0, 10.0), "l1": (1e-4, 10.0), "l2": (1e-4, 10.0)},
    # F: 200 times the paper robot's weight; C: a damping time m / C of 5 ns for it, up to
    # which CVODES still integrates (fixed-step RK4 fails from a few hundred N s/m, saying so)
    "resistance": {"F": (0.0, 1e4), "C": (0.0, 1e9), "eps": (1e-6, 1.0)},
    "environment": {"g": (0.1, 100.0)},
    "drive": {"N": (0.01, 1e5), "Ns": (0.01, 1e5), "encoder_ppr": (1.0, 1e6),
              "home_sprawl_deg": (-180.0, 180.0)},
    "limits": {"sprawl_min_deg": (-180.0, 180.0), "sprawl_max_deg": (-180.0, 180.0),
               "arm_motor_speed_max_rpm": (1.0, 1e5), "sprawl_motor_speed_max_rpm": (1.0, 1e5),
               # the model's range of the period (gaitopt.core.gait.TP_MIN, TP_MAX)
               "tp_min": (0.1, 20.0), "tp_max": (0.1, 20.0), "voltage_margin": (0.0, 1.0)},
    "motor": {"voltage_max": (0.1, 1000.0), "resistance": (1e-3, 1e4), "kt": (1e-5, 100.0),
              "ke": (1e-5, 100.0), "inertia": (1e-10, 10.0), "friction": (0.0, 1.0),
              "current_rms_max": (1e-3, 1000.0), "current_peak_max": (1e-3, 1000.0)},
    "controller": {"rate_hz": (10.0, 1e5), "kp": (0.0, 1e5), "kd": (0.0, 1e4),
                   "ki": (0.0, 1e6), "claw_overlap_s": (0.0, 10.0)},
    "claw": {"close_time_s": (0.0, 10.0), "catch_speed": (0.0, 10.0), "slip_time_s": (0.0, 100.0),
             "min_headway": (0.0, 1.0)},
    "validated": {"tp_s": (0.1, 20.0), "Am_deg": (0.0, 90.0), "Om_deg": (-180.0, 180.0)},
}
#: Bounds of :data:`PHYSICAL` that are excluded: (section.key, "lower" or "upper").
OPEN_BOUNDS: frozenset[tuple[str, str]] = frozenset({
    ("body.alpha_deg", "lower"), ("body.alpha_deg", "upper"),
    ("limits.voltage_margin", "lower")})


def physical_range(section: str, key: str) -> tuple[float, float]:
    """The physical range (lower, upper) of a robot-file value, in the file's unit."""
    return PHYSICAL[section][key]


def range_text(section: str, key: str, unit: str = "") -> str:
    """``"in [0.001, 10000] kg"``: the physical range of a robot-file value, for messages."""
    lo, hi = PHYSICAL[section][key]
    left = "(" if (f"{section}.{key}", "lower") in OPEN_BOUNDS else "["
    right = ")" if (f"{section}.{key}", "upper") in OPEN_BOUNDS else "]"
    return f"in {left}{fmt(lo)}, {fmt(hi)}{right}" + (f" {unit}" if unit else "")


def in_range(section: str, key: str, v: float) -> bool:
    """Whether ``v`` (file unit) is a finite number in the physical range of the value."""
    lo, hi = PHYSICAL[section][key]
    name = f"{section}.{key}"
    return (math.isfinite(v) and (lo < v if (name, "lower") in OPEN_BOUNDS else lo <= v)
            and (v < hi if (name, "upper") in OPEN_BOUNDS else v <= hi))


def resistance_problem(name: str, value: float, shown: str | None = None) -> str:
    """Why ``value`` cannot be the resistance ``name`` ("F", N, or "C", N s/m), or ''.

    The one check of a resistance given apart from a robot file (``--F``, ``--C``, a
    sweep's grid values): the robot file's physical range (:data:`PHYSICAL`). ``shown``
    names it in the message (default: ``name``).
    """
    unit = _UNITS["resistance"][name][1]
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        return f"{shown or name} must be a number ({unit}), got {fmt(value)}"
    if in_range("resistance", name, float(value)):
        return ""
    return (f"{shown or name} = {fmt(value)} {unit} must be a number "
            f"{range_text('resistance', name, unit)} (resistance.{name}'s physical range)")


#: The robot's three motors, in the order of every per-motor array and table column: the
#: left arm, the right arm and the sprawl motor (their JSON keys and column suffixes).
MOTORS = ("L", "R", "S")
#: The two hands (claws), left and right.
HANDS = ("L", "R")

_DEG = math.pi / 180
_RPM = 2 * math.pi / 60


def _entry(section: str, key: str, attr: str, unit: str, factor: float = 1.0) -> tuple:
    """A :data:`SCHEMA` entry: (attribute, unit, check, allowed-range text, to-SI factor)."""
    return (attr, unit, lambda v: in_range(section, key, v), range_text(section, key), factor)


#: Schema: section -> key -> (attribute, unit, check, allowed-range text, to-SI factor).
_UNITS: dict[str, dict[str, tuple]] = {
    "body": {"m": ("m", "kg"), "Rg": ("Rg", "m"), "a": ("a", "m"),
             "alpha_deg": ("alpha", "deg", _DEG), "width": ("width", "m"),
             "length": ("length", "m")},
    "arm": {"ln": ("ln", "m"), "l1": ("l1", "m"), "l2": ("l2", "m")},
    "resistance": {"F": ("F", "N"), "C": ("C", "N s/m"), "eps": ("eps", "m/s")},
    "environment": {"g": ("g", "m/s^2")},
    "drive": {"N": ("N", ""), "Ns": ("Ns", ""), "encoder_ppr": ("encoder_ppr", "pulses/rev"),
              "home_sprawl_deg": ("home_sprawl", "deg", _DEG)},
    "limits": {"sprawl_min_deg": ("sprawl_min", "deg", _DEG),
               "sprawl_max_deg": ("sprawl_max", "deg", _DEG),
               "arm_motor_speed_max_rpm": ("arm_motor_speed_max", "rpm", _RPM),
               "sprawl_motor_speed_max_rpm": ("sprawl_motor_speed_max", "rpm", _RPM),
               "tp_min": ("tp_min", "s"), "tp_max": ("tp_max", "s"),
               "voltage_margin": ("voltage_margin", "")},
    "motor": {"voltage_max": ("voltage_max", "V"), "resistance": ("motor_resistance", "ohm"),
              "kt": ("kt", "N m/A"), "ke": ("ke", "V s/rad"),
              "inertia": ("motor_inertia", "kg m^2"),
              "friction": ("motor_friction", "N m s/rad"),
              "current_rms_max": ("current_rms_max", "A"),
              "current_peak_max": ("current_peak_max", "A")},
    "controller": {"rate_hz": ("control_rate", "Hz"), "kp": ("kp", "V/rad"),
                   "kd": ("kd", "V s/rad"), "ki": ("ki", "V/(rad s)"),
                   "claw_overlap_s": ("claw_overlap", "s")},
    "claw": {"close_time_s": ("claw_close_time", "s"),
             "catch_speed": ("claw_catch_speed", "m/s"), "slip_time_s": ("claw_slip_time", "s"),
             "min_headway": ("claw_min_headway", "")},
}
SCHEMA: dict[str, dict[str, tuple]] = {
    section: {key: _entry(section, key, *spec) for key, spec in keys.items()}
    for section, keys in _UNITS.items()}
#: Range keys ([lower, upper] in the file): section -> key -> (attribute, unit, to-SI factor).
RANGES: dict[str, dict[str, tuple]] = {
    "validated": {"tp_s": ("validated_tp", "s", 1.0), "Am_deg": ("validated_Am", "deg", _DEG),
                  "Om_deg": ("validated_Om", "deg", _DEG)},
}
#: Keys of earlier robot files and what replaced them (named in the unknown-key message).
RENAMED = {
    "motor.current_max": "motor.current_rms_max (A, the continuous rating, against the RMS "
                         "current over a stride) and motor.current_peak_max (A)",
    "claw.grab_rise_speed_max": "claw.catch_speed (m/s, along the arm), claw.slip_time_s (s) "
                                "and claw.min_headway (the slipping-grab model, docs/model.md)",
}

DEFAULT_ROBOT = "ko2016.toml"


@dataclass(frozen=True)
class RobotParams:
    """Physical description of the climbing robot, SI units (angles rad, speeds rad/s).

    Attributes follow the paper's Table 1 (m, Rg, a, alpha, ln, l1, l2), the fitted
    resistance (F in N, C in N s/m) with the Coulomb regularisation eps (m/s), gravity g,
    the drive ratios N and Ns with the encoder resolution and the home sprawl, the assumed
    limits (with ``voltage_margin``, the share of the supply the optimiser may plan for), the
    assumed DC-motor constants (with ``current_rms_max``, A, the continuous rating against
    the RMS current over a stride, and ``current_peak_max``, A), the assumed controller
    settings, the claws (servo ``claw_close_time``, s; the slipping-grab model of
    :mod:`gaitopt.model.claw`: ``claw_catch_speed``, m/s, ``claw_slip_time``, s, and
    ``claw_min_headway``, the share of a gait's climb it must keep with slipping grabs) and
    the ranges
    in which the model was validated on the robot (``validated_tp`` s, ``validated_Am``,
    ``validated_Om`` rad; pairs). ``name``, ``source`` and ``sha256`` identify the file.
    """

    name: str
    m: float
    Rg: float
    a: float
    alpha: float
    width: float
    length: float
    ln: float
    l1: float
    l2: float
    F: float
    C: float
    eps: float
    g: float
    N: float
    Ns: float
    encoder_ppr: float
    home_sprawl: float
    sprawl_min: float
    sprawl_max: float
    arm_motor_speed_max: float
    sprawl_motor_speed_max: float
    tp_min: float
    tp_max: float
    voltage_margin: float
    voltage_max: float
    motor_resistance: float
    kt: float
    ke: float
    motor_inertia: float
    motor_friction: float
    current_rms_max: float
    current_peak_max: float
    control_rate: float
    kp: float
    kd: float
    ki: float
    claw_overlap: float
    claw_close_time: float
    claw_catch_speed: float
    claw_slip_time: float
    claw_min_headway: float
    validated_tp: tuple[float, float]
    validated_Am: tuple[float, float]
    validated_Om: tuple[float, float]
    source: str = "<builtin>"
    sha256: str = ""

    def __post_init__(self) -> None:
        _validate(self, "robot" if self.source.startswith("<") else f"robot file {self.source}")

    def replace(self, **changes: float) -> RobotParams:
        """Copy with some attributes changed (SI units), validated again.

        Raises
        ------
        InputError
            For an unknown attribute or a value out of range.
        """
        names = {f.name for f in dataclasses.fields(self)}
        for key in changes:
            if key not in names:
                raise InputError(f"unknown robot parameter {key!r}; allowed: {sorted(names)}")
        values: dict[str, Any] = dict(changes)  # each checked by __post_init__
        try:
            return dataclasses.replace(self, **values)
        except InputError as exc:  # the changed value is at fault, not the file
            text = str(exc).split(": ", 1)[-1]
            raise InputError(f"robot {self.name} with {', '.join(changes)} replaced: "
                             f"{text}") from None

    @property
    def counts_per_rev(self) -> float:
        """Quadrature encoder counts per motor-shaft turn: 4 edges per encoder pulse."""
        return 4 * self.encoder_ppr

    @property
    def counts_per_rad(self) -> float:
        """Quadrature encoder counts per motor-shaft radian."""
        return self.counts_per_rev / (2 * math.pi)

    @property
    def sprawl_geometry_limits(self) -> tuple[float, float]:
        """Open interval of sprawl angles (rad) for which the arm triangle is not degenerate.

        The shoulder angle theta_m + alpha + pi/2 of eq. (1) must lie in (0, pi).
        """
        return (-self.alpha - math.pi / 2, math.pi / 2 - self.alpha)


def _validate(rp: RobotParams, where: str) -> None:
    ppr = rp.encoder_ppr
    if isinstance(ppr, (int, float)) and math.isfinite(ppr) and not float(ppr).is_integer():
        raise InputError(f"{where}: drive.encoder_ppr = {fmt(ppr)} must be a whole number of "
                         "pulses/rev (a positive integer)")
    for section, keys in SCHEMA.items():
        for key, (attr, unit, check, allowed, factor) in keys.items():
            v = getattr(rp, attr)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{where}: {section}.{key} must be a number ({unit or 'ratio'}), "
                                 f"got {fmt(v)}")
            if not is_finite_number(v):  # NaN, inf, an integer beyond any float
                u = f" {unit}" if unit else ""
                raise InputError(f"{where}: {section}.{key} = {fmt(v)}{u} must be "
                                 f"{allowed}{u} (a physical robot's range)")
            shown = v / factor
            if not check(shown):
                u = f" {unit}" if unit else ""
                raise InputError(f"{where}: {section}.{key} = {fmt(shown)}{u} must be "
                                 f"{allowed}{u} (a physical robot's range)")
    for section, keys in RANGES.items():
        for key, (attr, unit, factor) in keys.items():
            v = getattr(rp, attr)
            ok = (isinstance(v, tuple) and len(v) == 2
                  and all(is_finite_number(x) for x in v) and v[0] <= v[1])
            if not ok:
                shown = (f"[{', '.join(fmt(x) for x in v)}]" if isinstance(v, tuple)
                         else fmt(v))
                raise InputError(f"{where}: {section}.{key} = {shown} must be a pair [lower, "
                                 f"upper] of finite numbers ({unit}) with lower <= upper")
            for x in v:
                if not in_range(section, key, x / factor):
                    raise InputError(f"{where}: {section}.{key} = [{fmt(v[0] / factor)}, "
                                     f"{fmt(v[1] / factor)}] {unit}: both must be "
                                     f"{range_text(section, key, unit)} (a physical robot's "
                                     "range)")
    if rp.l2 <= rp.l1:
        raise InputError(f"{where}: arm.l2 = {fmt(rp.l2)} m must be > arm.l1 = {fmt(rp.l1)} m "
                         "(otherwise the crank-slider cannot close)")
    if rp.sprawl_min >= rp.sprawl_max:
        raise InputError(f"{where}: limits.sprawl_min_deg must be < limits.sprawl_max_deg")
    if rp.tp_min >= rp.tp_max:
        raise InputError(f"{where}: limits.tp_min must be < limits.tp_max")


@cache
def default_robot_path() -> Path:
    """Path of the robot file shipped with gaitopt (the paper's robot).

    An installed gaitopt carries the repository's ``robot/`` folder as the data package
    ``gaitopt.robots``; run from a source checkout, the file is read from ``robot/`` itself.
    """
    try:
        return Path(str(resources.files("gaitopt.robots").joinpath(DEFAULT_ROBOT)))
    except ModuleNotFoundError:  # a source checkout: gaitopt/ beside robot/
        return Path(__file__).resolve().parents[2] / "robot" / DEFAULT_ROBOT


#: Robot files already read: (path, mtime ns, size, inode) -> RobotParams (immutable).
_read_cache: dict[tuple[str, int, int, int], RobotParams] = {}


def load_robot(path: str | Path | None = None) -> RobotParams:
    """Read and validate a robot TOML file (read once; again when the file changes).

    A file is parsed once per process and the result reused while the file's modification
    time, size and inode stay the same, so ``simulate(gait)`` with the default robot costs
    the same as with a robot passed in.

    Parameters
    ----------
    path : str or Path, optional
        Robot file; default: the paper's robot, ``robot/ko2016.toml``.

    Returns
    -------
    RobotParams

    Raises
    ------
    InputError
        Missing or unreadable file, invalid TOML, a missing or unknown key, a value out of
        its range. The message is one line naming the file and the key.
    """
    p = Path(path) if path is not None else default_robot_path()
    try:
        st = os.stat(p)
        key = (str(p), st.st_mtime_ns, st.st_size, st.st_ino)
    except OSError:
        key = None  # reading reports the error
    if key is not None and key in _read_cache:
        return _read_cache[key]
    robot = _parse(p)
    if key is not None:
        if len(_read_cache) > 64:
            _read_cache.clear()
        _read_cache[key] = robot
    return robot


def _parse(p: Path) -> RobotParams:
    data, raw = read_toml_bytes(p, "robot file")
    values: dict[str, Any] = {}  # float or (lower, upper), per RobotParams field
    check_keys(data, sorted(set(SCHEMA) | set(RANGES) | {"name"}), f"robot file {p}")
    name = data.get("name", p.stem)
    if not isinstance(name, str):
        raise InputError(f"robot file {p}: name must be a string")
    for section, keys in SCHEMA.items():
        sec = data.get(section)
        if not isinstance(sec, dict):
            raise InputError(f"robot file {p}: missing section [{section}]")
        for key in sec:
            if f"{section}.{key}" in RENAMED:
                raise InputError(f"robot file {p}: {section}.{key} was replaced in gaitopt 0.2 "
                                 f"by {RENAMED[f'{section}.{key}']}")
        check_keys(sec, list(keys), f"robot file {p}", section)
        for key, (attr, unit, _check, allowed, factor) in keys.items():
            if key not in sec:
                raise InputError(f"robot file {p}: missing key {section}.{key} "
                                 f"({unit or 'number'})")
            v = sec[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"robot file {p}: {section}.{key} must be a number, got "
                                 f"{fmt(v)}")
            try:
                values[attr] = float(v) * factor
            except OverflowError:  # an integer beyond any float
                raise InputError(f"robot file {p}: {section}.{key} = {fmt(v)} must be "
                                 f"{allowed}{f' {unit}' if unit else ''} (a physical robot's "
                                 "range)") from None
    for section, keys in RANGES.items():
        sec = data.get(section)
        if not isinstance(sec, dict):
            raise InputError(f"robot file {p}: missing section [{section}]")
        check_keys(sec, list(keys), f"robot file {p}", section)
        for key, (attr, unit, factor) in keys.items():
            v = sec.get(key)
            if not (isinstance(v, list) and len(v) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                shown = (f"[{', '.join(fmt(x) for x in v)}]" if isinstance(v, list)
                         else fmt(v))
                raise InputError(f"robot file {p}: {section}.{key} must be a pair [lower, "
                                 f"upper] ({unit}), got {shown}")
            try:
                values[attr] = (float(v[0]) * factor, float(v[1]) * factor)
            except OverflowError:
                raise InputError(f"robot file {p}: {section}.{key} = [{fmt(v[0])}, "
                                 f"{fmt(v[1])}]: both must be "
                                 f"{range_text(section, key, unit)}") from None
    return RobotParams(name=name, source=str(p), sha256=hashlib.sha256(raw).hexdigest(),
                       **values)
