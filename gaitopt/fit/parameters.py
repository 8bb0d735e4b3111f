"""The robot-file scalars a fit may calibrate: names, units and physical bounds.

A fitted parameter is named by its key in the robot file (``F``, ``C``, ``m``,
``alpha_deg``...), and its value is reported in the file's unit, so a fit's output reads
like the file it calibrates. Only the scalars that enter the model's equations (the
physical part of the parameter vector, :data:`gaitopt.model.PHYS_NAMES`) can be fitted;
the drawing sizes, drive ratios, limits, motor and controller constants cannot be seen in
a COM trajectory.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from gaitopt.core.errors import InputError
from gaitopt.core.robot import SCHEMA
from gaitopt.model.params import PHYS_NAMES

#: Physical bounds of each fittable key, in the robot file's unit (lower, upper). The lower
#: bounds are the robot file's own (>= 0 or > 0); the upper ones only keep the search on a
#: physical robot (a climbing robot of 10 g to 1 t, on a planet with 0.1 to 100 m/s^2).
BOUNDS: dict[str, tuple[float, float]] = {
    "m": (0.01, 1000.0), "Rg": (1e-3, 2.0), "a": (1e-3, 2.0), "alpha_deg": (-89.0, 89.0),
    "ln": (0.0, 2.0), "l1": (1e-3, 1.0), "l2": (1e-3, 2.0), "g": (0.1, 100.0),
    "F": (0.0, 200.0), "C": (0.0, 2000.0), "eps": (1e-6, 1.0),
}

#: The default parameters of a fit: the resistance, as the paper fitted it (Section 5).
DEFAULT_PARAMS: tuple[str, ...] = ("F", "C")


@dataclass(frozen=True)
class FitParam:
    """One fittable robot-file scalar.

    Attributes
    ----------
    key : str
        Its key in the robot file's section (``"alpha_deg"``), the name used by the fit.
    section : str
        The robot file's section (``"body"``).
    attr : str
        The attribute of :class:`gaitopt.core.robot.RobotParams` and the entry of the
        model's parameter vector (``"alpha"``).
    unit : str
        Unit in the robot file (``"deg"``).
    factor : float
        File unit to SI (rad for angles): ``si = value * factor``.
    lower, upper : float
        Physical bounds, file unit.
    """

    key: str
    section: str
    attr: str
    unit: str
    factor: float
    lower: float
    upper: float

    def to_si(self, value: float) -> float:
        """The value in SI units (angles rad) from the file's unit."""
        return value * self.factor

    def from_si(self, value: float) -> float:
        """The value in the file's unit from SI (angles rad)."""
        return value / self.factor


def _table() -> dict[str, FitParam]:
    out = {}
    for section, keys in SCHEMA.items():
        for key, (attr, unit, _check, _allowed, factor) in keys.items():
            if attr in PHYS_NAMES:
                lo, hi = BOUNDS[key]
                out[key] = FitParam(key, section, attr, unit, factor, lo, hi)
    return out


#: Every fittable parameter by robot-file key, in the model's parameter-vector order.
FIT_PARAMS: dict[str, FitParam] = dict(sorted(_table().items(),
                                              key=lambda kv: PHYS_NAMES.index(kv[1].attr)))


def parse_params(spec: str | Sequence[str]) -> tuple[str, ...]:
    """Validated parameter names from ``"F,C,m"`` or a sequence of names.

    An empty sequence (not an empty string) is allowed: a fit of the runs' time offsets
    and origins only, which checks a robot file against recordings.

    Raises
    ------
    InputError
        For an empty string, a repeated name, or a name that is not a fittable robot-file
        scalar (the message lists the valid ones).
    """
    if not isinstance(spec, str) and len(spec) == 0:
        return ()
    names = [s.strip() for s in spec.split(",")] if isinstance(spec, str) else list(spec)
    if not names or any(not n for n in names):
        raise InputError(f"--params {spec!r}: give comma-separated names, e.g. F,C; valid: "
                         f"{', '.join(FIT_PARAMS)}")
    for n in names:
        if n not in FIT_PARAMS:
            raise InputError(f"--params: unknown parameter {n!r}; valid (robot-file keys the "
                             f"model uses): {', '.join(FIT_PARAMS)}")
    dup = sorted({n for n in names if names.count(n) > 1})
    if dup:
        raise InputError(f"--params: {', '.join(dup)} given more than once")
    return tuple(names)
