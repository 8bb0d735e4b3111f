"""The explorer's inputs: the gait (Am, Om, phim, tp), the resistance (F, C), theta_b(0) and
the step count, each with its unit, range and the parsing of a typed value.

A typed value is accepted only when it is a finite number inside the field's range (an
integer for the step count); otherwise :meth:`Field.parse` raises InputError with one line
naming the field and what is allowed, which the page shows beside the field while the last
good gait stays drawn. The ranges are the sliders' ranges: the model's own (tp within
[:data:`gaitopt.core.gait.TP_MIN`, :data:`~gaitopt.core.gait.TP_MAX`], theta_b(0) in
(-90, 90) deg) narrowed to what is worth exploring, and wide enough around the robot file's
``[limits]`` that the readout can show a gait beyond them in red.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, replace

from gaitopt.core.errors import InputError
from gaitopt.core.gait import TP_MAX, TP_MIN, Gait
from gaitopt.core.robot import RobotParams

#: Order of the inputs on the page.
NAMES: tuple[str, ...] = ("Am", "Om", "phim", "tp", "F", "C", "theta_b0", "steps")


@dataclass(frozen=True)
class Field:
    """One input of the explorer: a slider and a typed field.

    Attributes
    ----------
    name : str
        Key (``"Am"``, ..., ``"theta_b0"``, ``"steps"``), as in ``gaitopt simulate``'s options.
    label : str
        Text beside the slider, with the unit.
    unit : str
        Unit of the value (``"deg"``, ``"s"``, ``"N"``, ``"N s/m"``, ``""`` for steps).
    lo, hi : float
        Allowed range (inclusive), in ``unit``.
    step : float
        Slider step, in ``unit``.
    default : float
        Starting value, in ``unit``.
    integer : bool
        Only integers are allowed (the step count).
    """

    name: str
    label: str
    unit: str
    lo: float
    hi: float
    step: float
    default: float
    integer: bool = False

    def range_text(self) -> str:
        """The allowed range as text, e.g. ``"0..35 deg"``."""
        kind = "an integer" if self.integer else "a number"
        return f"{kind} in {self.lo:g}..{self.hi:g}{' ' + self.unit if self.unit else ''}"

    def check(self, value: float) -> float:
        """``value`` if it is allowed (float, or int for an integer field), else InputError."""
        if isinstance(value, bool) or not isinstance(value, (int, float)):
            raise InputError(f"{self.name} must be {self.range_text()}, got {value!r}")
        v = float(value)
        if not math.isfinite(v):
            raise InputError(f"{self.name} = {v} is not {self.range_text()}")
        if self.integer and v != round(v):
            raise InputError(f"{self.name} = {v:g} is not an integer: must be "
                             f"{self.range_text()}")
        if not self.lo <= v <= self.hi:
            raise InputError(f"{self.name} = {v:g}{' ' + self.unit if self.unit else ''} is "
                             f"out of range: must be {self.range_text()}")
        return float(round(v)) if self.integer else v

    def parse(self, text: str) -> float:
        """The value typed in the field (in ``unit``).

        Raises
        ------
        InputError
            For text that is not a number, NaN or infinity, a fraction in an integer field, or
            a value out of range; one line naming the field and what is allowed.
        """
        s = str(text).strip()
        if not s:
            raise InputError(f"{self.name} is empty: type {self.range_text()}")
        try:
            v = float(s)
        except ValueError:
            shown = s if len(s) <= 40 else s[:37] + "..."
            raise InputError(f"{self.name}: {shown!r} is not a number; type "
                             f"{self.range_text()}") from None
        return self.check(v)

    def show(self, value: float) -> str:
        """``value`` as the typed field shows it (up to 6 significant digits)."""
        return f"{int(round(value))}" if self.integer else f"{value:.6g}"


def fields_for(robot: RobotParams) -> dict[str, Field]:
    """The explorer's inputs for a robot, in page order (:data:`NAMES`).

    The gait defaults are ``gaitopt simulate``'s (Am 0, Om -5, phim 180 deg, tp 2 s, 8 steps
    from upright) with the robot file's F and C. The ranges cover the robot's ``[limits]``
    (sprawl range, tp range) with a margin, inside the model's range.
    """
    smin, smax = math.degrees(robot.sprawl_min), math.degrees(robot.sprawl_max)
    om_lo = math.floor(min(smin, -5.0) - 10.0)
    om_hi = math.ceil(max(smax, 35.0) + 10.0)
    am_hi = math.ceil(max((smax - smin) / 2, 20.0) + 10.0)
    tp_lo = max(TP_MIN, 0.25)
    tp_hi = min(TP_MAX, max(5.0, math.ceil(robot.tp_max + 1.0)))
    f_hi = max(10.0, math.ceil(4 * robot.F))
    c_hi = max(50.0, math.ceil(4 * robot.C))
    fields = [
        Field("Am", "Am, sprawl swing amplitude (deg)", "deg", 0.0, am_hi, 0.1, 0.0),
        Field("Om", "Om, sprawl offset (deg)", "deg", om_lo, om_hi, 0.1, -5.0),
        Field("phim", "φm, phase of the swing (deg)", "deg", 0.0, 360.0, 1.0, 180.0),
        Field("tp", "tp, actuation period (s)", "s", tp_lo, tp_hi, 0.01, 2.0),
        Field("F", "F, Coulomb friction (N)", "N", 0.0, f_hi, 0.05, robot.F),
        Field("C", "C, viscous damping (N s/m)", "N s/m", 0.0, c_hi, 0.1, robot.C),
        Field("theta_b0", "θb(0), initial body angle (deg)", "deg", -80.0, 80.0, 1.0, 0.0),
        Field("steps", "steps, stance phases simulated", "", 1.0, 100.0, 1.0, 8.0,
              integer=True),
    ]
    out = {f.name: f for f in fields}
    for f in fields:  # a robot file whose F or C lie outside the default range widens it
        if not f.lo <= f.default <= f.hi:
            out[f.name] = replace(f, hi=max(f.hi, f.default))
    return out


@dataclass(frozen=True)
class Settings:
    """One point of the explorer: the gait, the resistance, theta_b(0) and the step count.

    Attributes
    ----------
    Am, Om, phim : float
        Gait angles, deg.
    tp : float
        Actuation period, s.
    F : float
        Resultant Coulomb friction, N.
    C : float
        Resultant viscous damping, N s/m.
    theta_b0 : float
        Initial body orientation, deg (0 upright).
    steps : int
        Stance phases simulated.
    """

    Am: float
    Om: float
    phim: float
    tp: float
    F: float
    C: float
    theta_b0: float
    steps: int

    @classmethod
    def of(cls, values: Mapping[str, float], fields: Mapping[str, Field]) -> Settings:
        """Settings from a value per name, each checked against its field (InputError)."""
        checked = {n: fields[n].check(values[n]) for n in NAMES}
        checked["steps"] = int(checked["steps"])
        return cls(**checked)  # type: ignore[arg-type]

    def gait(self) -> Gait:
        """The gait (SI units)."""
        return Gait.from_degrees(self.Am, self.Om, self.phim, self.tp)

    def robot(self, base: RobotParams) -> RobotParams:
        """``base`` with this F and C (the robot the gait is simulated on)."""
        if (self.F, self.C) == (base.F, base.C):
            return base
        return base.replace(F=self.F, C=self.C)

    def values(self) -> dict[str, float]:
        """The settings by name (deg, s, N, N s/m; steps as a float)."""
        return {n: float(getattr(self, n)) for n in NAMES}


def default_settings(fields: Mapping[str, Field]) -> Settings:
    """The fields' defaults as settings."""
    return Settings.of({n: f.default for n, f in fields.items()}, fields)


__all__ = ["NAMES", "Field", "Settings", "default_settings", "fields_for"]
