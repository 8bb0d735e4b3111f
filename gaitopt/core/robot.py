"""Robot descriptions: the TOML file of Table 1, resistance, drive and limits.

The schema is fixed: every key below is required and an unknown key is an error, so a typo
in a robot file cannot silently fall back to a default. Angles are given in degrees in the
file and stored in radians; speeds in rpm in the file and stored in rad/s. :data:`SCHEMA`
holds the scalar keys, :data:`RANGES` the ``[lower, upper]`` pairs (the ``[validated]``
table: where the model was checked against the real robot).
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
from gaitopt.core.fileio import check_keys, read_toml_bytes

#: The robot's three motors, in the order of every per-motor array and table column: the
#: left arm, the right arm and the sprawl motor (their JSON keys and column suffixes).
MOTORS = ("L", "R", "S")
#: The two hands (claws), left and right.
HANDS = ("L", "R")

#: Schema: section -> key -> (attribute, unit, check, allowed-range text, to-SI factor).
_POS = (lambda v: v > 0, "> 0")
_NONNEG = (lambda v: v >= 0, ">= 0")
_ANY = (lambda v: True, "finite")
_DEG = math.pi / 180
_RPM = 2 * math.pi / 60
SCHEMA: dict[str, dict[str, tuple]] = {
    "body": {"m": ("m", "kg", *_POS, 1.0), "Rg": ("Rg", "m", *_POS, 1.0),
             "a": ("a", "m", *_POS, 1.0),
             "alpha_deg": ("alpha", "deg", lambda v: -90 < v < 90, "in (-90, 90)", _DEG),
             "width": ("width", "m", *_POS, 1.0), "length": ("length", "m", *_POS, 1.0)},
    "arm": {"ln": ("ln", "m", *_NONNEG, 1.0), "l1": ("l1", "m", *_POS, 1.0),
            "l2": ("l2", "m", *_POS, 1.0)},
    "resistance": {"F": ("F", "N", *_NONNEG, 1.0), "C": ("C", "N s/m", *_NONNEG, 1.0),
                   "eps": ("eps", "m/s", *_POS, 1.0)},
    "environment": {"g": ("g", "m/s^2", *_POS, 1.0)},
    "drive": {"N": ("N", "", *_POS, 1.0), "Ns": ("Ns", "", *_POS, 1.0),
              "encoder_ppr": ("encoder_ppr", "pulses/rev", *_POS, 1.0),
              "home_sprawl_deg": ("home_sprawl", "deg", *_ANY, _DEG)},
    "limits": {"sprawl_min_deg": ("sprawl_min", "deg", *_ANY, _DEG),
               "sprawl_max_deg": ("sprawl_max", "deg", *_ANY, _DEG),
               "arm_motor_speed_max_rpm": ("arm_motor_speed_max", "rpm", *_POS, _RPM),
               "sprawl_motor_speed_max_rpm": ("sprawl_motor_speed_max", "rpm", *_POS, _RPM),
               "tp_min": ("tp_min", "s", *_POS, 1.0), "tp_max": ("tp_max", "s", *_POS, 1.0),
               "voltage_margin": ("voltage_margin", "", lambda v: 0 < v <= 1, "in (0, 1]",
                                  1.0)},
    "motor": {"voltage_max": ("voltage_max", "V", *_POS, 1.0),
              "resistance": ("motor_resistance", "ohm", *_POS, 1.0),
              "kt": ("kt", "N m/A", *_POS, 1.0), "ke": ("ke", "V s/rad", *_POS, 1.0),
              "inertia": ("motor_inertia", "kg m^2", *_POS, 1.0),
              "friction": ("motor_friction", "N m s/rad", *_NONNEG, 1.0),
              "current_max": ("current_max", "A", *_POS, 1.0)},
    "controller": {"rate_hz": ("control_rate", "Hz", *_POS, 1.0),
                   "kp": ("kp", "V/rad", *_NONNEG, 1.0), "kd": ("kd", "V s/rad", *_NONNEG, 1.0),
                   "ki": ("ki", "V/(rad s)", *_NONNEG, 1.0),
                   "claw_overlap_s": ("claw_overlap", "s", *_NONNEG, 1.0)},
    "claw": {"close_time_s": ("claw_close_time", "s", *_NONNEG, 1.0),
             "grab_rise_speed_max": ("grab_rise_speed_max", "m/s", *_ANY, 1.0)},
}
#: Range keys ([lower, upper] in the file): section -> key -> (attribute, unit, to-SI factor).
RANGES: dict[str, dict[str, tuple]] = {
    "validated": {"tp_s": ("validated_tp", "s", 1.0), "Am_deg": ("validated_Am", "deg", _DEG),
                  "Om_deg": ("validated_Om", "deg", _DEG)},
}

DEFAULT_ROBOT = "ko2016.toml"


@dataclass(frozen=True)
class RobotParams:
    """Physical description of the climbing robot, SI units (angles rad, speeds rad/s).

    Attributes follow the paper's Table 1 (m, Rg, a, alpha, ln, l1, l2), the fitted
    resistance (F in N, C in N s/m) with the Coulomb regularisation eps (m/s), gravity g,
    the drive ratios N and Ns with the encoder resolution and the home sprawl, the assumed
    limits (with ``voltage_margin``, the share of the supply the optimiser may plan for), the
    assumed DC-motor constants (with ``current_max``, A), the assumed controller settings,
    the claws (servo ``claw_close_time``, s; ``grab_rise_speed_max``, m/s, the largest upward
    speed of the grabbing hand at a switch at which the claws still engage) and the ranges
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
    current_max: float
    control_rate: float
    kp: float
    kd: float
    ki: float
    claw_overlap: float
    claw_close_time: float
    grab_rise_speed_max: float
    validated_tp: tuple[float, float]
    validated_Am: tuple[float, float]
    validated_Om: tuple[float, float]
    source: str = "<builtin>"
    sha256: str = ""

    def __post_init__(self) -> None:
        _validate(self, self.source)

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
        return dataclasses.replace(self, **values)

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
    for section, keys in SCHEMA.items():
        for key, (attr, unit, check, allowed, factor) in keys.items():
            v = getattr(rp, attr)
            shown = v / factor
            if not (isinstance(v, (int, float)) and math.isfinite(v) and check(shown)):
                u = f" {unit}" if unit else ""
                raise InputError(f"{where}: {section}.{key} = {shown:.6g} must be {allowed}{u}")
    if not float(rp.encoder_ppr).is_integer():
        raise InputError(f"{where}: drive.encoder_ppr = {rp.encoder_ppr:.6g} must be a whole "
                         "number of pulses/rev (a positive integer)")
    for section, keys in RANGES.items():
        for key, (attr, unit, _factor) in keys.items():
            v = getattr(rp, attr)
            ok = (isinstance(v, tuple) and len(v) == 2
                  and all(isinstance(x, (int, float)) and math.isfinite(x) for x in v)
                  and v[0] <= v[1])
            if not ok:
                raise InputError(f"{where}: {section}.{key} = {repr(v)[:40]} must be a pair "
                                 f"[lower, upper] of finite numbers ({unit}) with "
                                 "lower <= upper")
    if rp.l2 <= rp.l1:
        raise InputError(f"{where}: arm.l2 = {rp.l2:.6g} m must be > arm.l1 = {rp.l1:.6g} m "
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
        check_keys(sec, list(keys), f"robot file {p}", section)
        for key, (attr, unit, _check, _allowed, factor) in keys.items():
            if key not in sec:
                raise InputError(f"robot file {p}: missing key {section}.{key} "
                                 f"({unit or 'number'})")
            v = sec[key]
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"robot file {p}: {section}.{key} must be a number, got "
                                 f"{repr(v)[:40]}")
            values[attr] = float(v) * factor
    for section, keys in RANGES.items():
        sec = data.get(section)
        if not isinstance(sec, dict):
            raise InputError(f"robot file {p}: missing section [{section}]")
        check_keys(sec, list(keys), f"robot file {p}", section)
        for key, (attr, unit, factor) in keys.items():
            v = sec.get(key)
            if not (isinstance(v, list) and len(v) == 2 and all(
                    isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)):
                raise InputError(f"robot file {p}: {section}.{key} must be a pair [lower, "
                                 f"upper] ({unit}), got {v!r}")
            values[attr] = (float(v[0]) * factor, float(v[1]) * factor)
    return RobotParams(name=name, source=str(p), sha256=hashlib.sha256(raw).hexdigest(),
                       **values)
