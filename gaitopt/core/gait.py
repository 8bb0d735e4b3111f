"""Gait parameters (Am, Om, phim, tp) of eqs. (13)-(14)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import ClassVar

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt, is_finite_number
from gaitopt.core.robot import RobotParams

_DEG = math.pi / 180

#: The model's range of the actuation period, s. Below TP_MIN a step (tp / 2) is shorter
#: than 50 ms, the time a claw takes to engage (the robot file's claw_overlap_s is 0.05 s):
#: the model's instantaneous hand switch (the reset map, eqs. 9-12) no longer describes it,
#: and the prescribed arm motion would need the crank at 600 rpm (32400 rpm at a motor
#: through N = 54), beyond any motor of this size; the velocity it predicts grows like 1/tp
#: without physical bound (tp = 1e-9 s gave 2.3e8 m/s). Above TP_MAX the fixed-step RK4
#: (40 steps per stance phase, h = tp / 80) departs from CVODES by more than a few per
#: cent, and it diverges beyond about 60 s. The robot file's limits.tp_min and tp_max
#: (0.5 and 4 s for ko2016) are narrower still and apply to what goes to the robot.
TP_MIN = 0.1
TP_MAX = 20.0


def check_sprawl_and_period(lo: float, hi: float, tp: float, robot: RobotParams,
                            names: tuple[str, str] = ("", "")) -> None:
    """Raise InputError when a gait's sprawl range lo..hi (rad) or period tp (s) leaves the
    robot file's ``[limits]`` (sprawl_min_deg, sprawl_max_deg, tp_min, tp_max), with a
    tolerance of 1e-6 deg and 1e-9 s that lets an optimised gait on a limit through; the
    message names the limit and the robot file, ``names`` what the two ends are (e.g.
    ``"Om - Am = "``). Both gait families check their limits here."""
    lo, hi = math.degrees(lo), math.degrees(hi)
    smin, smax = math.degrees(robot.sprawl_min), math.degrees(robot.sprawl_max)
    src, out = robot.source, "outside the robot's limits"
    if lo < smin - 1e-6:
        raise InputError(f"the gait's sprawl reaches {names[0]}{fmt(lo)} deg, {out}: below "
                         f"limits.sprawl_min_deg = {fmt(smin)} deg of {src}")
    if hi > smax + 1e-6:
        raise InputError(f"the gait's sprawl reaches {names[1]}{fmt(hi)} deg, {out}: above "
                         f"limits.sprawl_max_deg = {fmt(smax)} deg of {src}")
    if tp < robot.tp_min - 1e-9:
        raise InputError(f"tp = {fmt(tp)} s is {out}: below limits.tp_min = "
                         f"{fmt(robot.tp_min)} s of {src}")
    if tp > robot.tp_max + 1e-9:
        raise InputError(f"tp = {fmt(tp)} s is {out}: above limits.tp_max = "
                         f"{fmt(robot.tp_max)} s of {src}")


@dataclass(frozen=True)
class Gait:
    """The four gait parameters, SI units.

    Attributes
    ----------
    Am : float
        Sprawl swing amplitude, rad (>= 0).
    Om : float
        Sprawl offset (centre of the swing), rad.
    phim : float
        Phase between the sprawl swing and the arm length, rad (nominal pi).
    tp : float
        Actuation period, one stride, s (> 0); a simulation needs it in the model's range
        [:data:`TP_MIN`, :data:`TP_MAX`] = [0.1, 20] s (:meth:`check_model_range`).
    """

    Am: float
    Om: float
    phim: float
    tp: float
    #: The gait family (a free-form gait's is "free-form", :mod:`gaitopt.core.freeform`).
    kind: ClassVar[str] = "sinusoid"

    def __post_init__(self) -> None:
        for name, unit in (("Am", "rad"), ("Om", "rad"), ("phim", "rad"), ("tp", "s")):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{name} must be a number, got {fmt(v)}")
            if not is_finite_number(v):
                raise InputError(f"{name} must be a finite number ({unit}), got {fmt(v)}")
            object.__setattr__(self, name, float(v))
        for name, unit in (("Am", "deg"), ("Om", "deg"), ("phim", "deg"), ("tp", "s")):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"{name} must be a finite number ({unit})")
        if self.Am < 0:
            raise InputError(f"Am = {math.degrees(self.Am):.6g} deg must be >= 0 deg")
        if self.tp <= 0:
            raise InputError(f"tp = {self.tp:g} s must be > 0 s")


    @classmethod
    def from_degrees(cls, Am: float, Om: float, phim: float, tp: float) -> Gait:
        """Build a gait from angles in degrees and the period in seconds."""
        vals = (Am, Om, phim, tp)
        for name, v, unit in zip(("Am", "Om", "phim", "tp"), vals, ("deg", "deg", "deg", "s")):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{name} must be a number, got {fmt(v)}")
            if not is_finite_number(v):
                raise InputError(f"{name} must be a finite number ({unit}), got {fmt(v)}")
        return cls(Am * _DEG, Om * _DEG, phim * _DEG, float(tp))

    def degrees(self) -> dict[str, float]:
        """The gait as a dict with Am, Om, phim in deg and tp in s."""
        return {"Am": math.degrees(self.Am), "Om": math.degrees(self.Om),
                "phim": math.degrees(self.phim), "tp": self.tp}

    def check_model_range(self) -> None:
        """Raise InputError when tp is outside the model's range [TP_MIN, TP_MAX] s.

        See :data:`TP_MIN` for why the model has a floor and a ceiling on the period.
        """
        if not TP_MIN <= self.tp <= TP_MAX:
            raise InputError(f"tp = {self.tp:.6g} s is outside the model's range "
                             f"[{TP_MIN:g}, {TP_MAX:g}] s (a step shorter than a claw takes to "
                             "engage, or longer than the fixed-step integrator resolves)")

    def check_limits(self, robot: RobotParams) -> None:
        """Raise InputError when the gait is outside the robot file's ``[limits]``.

        The sprawl sweeps Om - Am .. Om + Am (eq. 13), which must lie in [sprawl_min_deg,
        sprawl_max_deg]; tp must lie in [tp_min, tp_max]. A tolerance of 1e-6 deg and 1e-9 s
        lets an optimised gait that sits on a limit through. The message names the limit
        (``limits.sprawl_min_deg`` ...) and the robot file.
        """
        check_sprawl_and_period(self.Om - self.Am, self.Om + self.Am, self.tp, robot,
                                ("Om - Am = ", "Om + Am = "))

    def check_geometry(self, robot: RobotParams) -> None:
        """Raise InputError when the sprawl swing makes the arm geometry degenerate.

        The sprawl sweeps [Om - Am, Om + Am]; it must stay inside the open interval of
        :attr:`RobotParams.sprawl_geometry_limits` (the COM, shoulder and hand must not line up).
        """
        lo, hi = robot.sprawl_geometry_limits
        if not (lo < self.Om - self.Am and self.Om + self.Am < hi):
            raise InputError(
                f"sprawl range Om-Am..Om+Am = {math.degrees(self.Om - self.Am):.4g}.."
                f"{math.degrees(self.Om + self.Am):.4g} deg must lie inside "
                f"({math.degrees(lo):.4g}, {math.degrees(hi):.4g}) deg: beyond it the arm "
                "geometry (eq. 1) is degenerate")

    def outside_validated(self, robot: RobotParams) -> list[str]:
        """Where the gait leaves the range the model was validated in on the robot.

        Returns
        -------
        list of str
            One phrase per parameter outside ``robot``'s ``[validated]`` ranges, e.g.
            ``"tp 0.63 s outside the validated 1-2 s"``; empty inside (not extrapolated).
        """
        out = []
        for name, (lo, hi), unit, k in (("tp", robot.validated_tp, "s", 1.0),
                                        ("Am", robot.validated_Am, "deg", 1 / _DEG),
                                        ("Om", robot.validated_Om, "deg", 1 / _DEG)):
            v = getattr(self, name)
            if not lo - 1e-9 <= v <= hi + 1e-9:
                out.append(f"{name} {v * k:.3g} {unit} outside the validated "
                           f"{lo * k:g}..{hi * k:g} {unit}")
        return out
