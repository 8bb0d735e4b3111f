"""Grabs that do not hold: which ones fail, what the robot senses, what a failure records.

Used by the closed loop (:mod:`gaitopt.sim.closedloop`); the recovery itself (the stride
played again) is :mod:`gaitopt.plan.recovery`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError

__all__ = ["DETECTION", "FailedGrab", "GrabFailures"]

#: How the robot senses a failed grab (assumed): each claw's servo reports its position (the
#: potentiometer of the Hitec HS-645MG, read by the sbRIO). Claws that close on the wall stall
#: at the contact angle; claws whose hooks found nothing run on to the end stop, about 10 deg
#: further. Read with 2 deg (1 sigma) of noise against that 10 deg margin, a miss is told
#: from a grab once the servo has had its closing time (``[claw] close_time_s``) plus one
#: tick; mistaking one for the other (5 sigma) is not simulated.
DETECTION = "claw servo position: end stop (nothing gripped) vs stall at the wall, after " \
            "close_time_s + 1 tick; 2 deg noise against a 10 deg margin"


@dataclass
class FailedGrab:
    """A grab whose claws did not hold (SI units; table times).

    Attributes
    ----------
    attempt : int
        The grab attempt, 1-based (every closing of a swinging hand's claws counts).
    switch : int
        The table's hand switch it was, 1-based (the table's schedule: odd the right hand
        grabs at mid-stride, even the left at a stride's end).
    hand, holder : str
        The hand that failed and the one still holding (``"L"``/``"R"``).
    tick, t : int, float
        Table row and time of the grab, s.
    com : ndarray, shape (2,)
        The COM at the grab, m.
    detected_t : float or None
        When the controller sensed the failure (with recovery), s.
    recovered : bool
        The failed hand re-grabbed.
    regrab_t : float or None
        When it re-grabbed, s.
    height_lost_m : float or None
        How much lower the COM was at the re-grab than at the failed grab, m (>= 0).
    """

    attempt: int
    switch: int
    hand: str
    holder: str
    tick: int
    t: float
    com: np.ndarray
    detected_t: float | None = None
    recovered: bool = False
    regrab_t: float | None = None
    height_lost_m: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (m, s)."""
        return {"attempt": self.attempt, "switch": self.switch, "hand": self.hand,
                "holder": self.holder, "t_s": self.t, "com_m": self.com.tolist(),
                "detected_t_s": self.detected_t, "recovered": self.recovered,
                "regrab_t_s": self.regrab_t,
                "time_lost_s": (None if self.regrab_t is None else self.regrab_t - self.t),
                "height_lost_m": self.height_lost_m}


@dataclass
class GrabFailures:
    """Which grab attempts fail: the listed ones (1-based), and each with probability ``prob``.

    Parameters
    ----------
    nth : tuple of int
        Grab attempts that fail.
    prob : float
        Probability that any other grab fails, in [0, 1].
    seed : int
        Seed of the random draws (the same seed fails the same grabs).
    """

    nth: tuple[int, ...] = ()
    prob: float = 0.0
    seed: int = 0
    _rng: np.random.Generator = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if not all(isinstance(n, (int, np.integer)) and not isinstance(n, bool) and n >= 1
                   for n in self.nth):
            raise InputError(f"failing grabs {list(self.nth)!r} must be whole numbers >= 1")
        if not (isinstance(self.prob, (int, float)) and math.isfinite(self.prob)
                and 0 <= self.prob <= 1):
            raise InputError(f"grab failure probability {self.prob!r} must be in [0, 1]")
        self._rng = np.random.default_rng(self.seed)

    def fails(self, attempt: int) -> bool:
        """Whether grab ``attempt`` (1-based) fails (one random draw per attempt)."""
        draw = bool(self.prob > 0 and self._rng.random() < self.prob)
        return attempt in self.nth or draw

    def to_dict(self) -> dict[str, Any]:
        """The settings as a plain dict."""
        return {"nth": list(self.nth), "prob": self.prob, "seed": self.seed}
