"""Gait parameters (Am, Om, phim, tp) of eqs. (13)-(14)."""

from __future__ import annotations

import math
from dataclasses import dataclass

from gaitopt.core.errors import InputError
from gaitopt.core.robot import RobotParams

_DEG = math.pi / 180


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
        Actuation period, one stride, s (> 0).
    """

    Am: float
    Om: float
    phim: float
    tp: float

    def __post_init__(self) -> None:
        for name in ("Am", "Om", "phim", "tp"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{name} must be a number, got {v!r}")
            object.__setattr__(self, name, float(v))
        for name, unit in (("Am", "deg"), ("Om", "deg"), ("phim", "deg"), ("tp", "s")):
            if not math.isfinite(getattr(self, name)):
                raise InputError(f"{name} must be a finite number ({unit})")
        if self.Am < 0:
            raise InputError(f"Am = {math.degrees(self.Am):g} deg must be >= 0 deg")
        if self.tp <= 0:
            raise InputError(f"tp = {self.tp:g} s must be > 0 s")

    @classmethod
    def from_degrees(cls, Am: float, Om: float, phim: float, tp: float) -> "Gait":
        """Build a gait from angles in degrees and the period in seconds."""
        vals = (Am, Om, phim, tp)
        for name, v in zip(("Am", "Om", "phim", "tp"), vals):
            if isinstance(v, bool) or not isinstance(v, (int, float)):
                raise InputError(f"{name} must be a number, got {v!r}")
        return cls(Am * _DEG, Om * _DEG, phim * _DEG, float(tp))

    def degrees(self) -> dict[str, float]:
        """The gait as a dict with Am, Om, phim in deg and tp in s."""
        return {"Am": math.degrees(self.Am), "Om": math.degrees(self.Om),
                "phim": math.degrees(self.phim), "tp": self.tp}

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
