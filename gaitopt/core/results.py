"""One result vocabulary for every computation: a named status, a message, ``success``.

Simulations, optimisations, closed-loop runs, sweeps, fits and plans all return a small
object in the spirit of scipy's ``OdeResult``: the data plus ``status`` (a :class:`Status`),
a human-readable ``message`` and ``success``; a failed integration or solve is a status with
a reason, not an exception. ``to_dict`` gives the plain dict that the CLI prints as JSON.

Two bases describe what a climb is, whoever computed it: :class:`Climb` (a climbing
velocity, with its speed and heading) and :class:`Trajectory` (the sampled climb: stance
state, attached hand, COM, body orientation and footholds). The simulator's results
(:mod:`gaitopt.sim.results`) and the optimiser's solutions build on them, so a layer that
only reads a climb needs nothing but this module.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from typing import Any

import numpy as np


class Status(enum.StrEnum):
    """Outcome of a computation. String-valued: ``Status.SUCCESS == "success"``,
    ``str(Status.SUCCESS) == "success"``."""

    #: Done as asked.
    SUCCESS = "success"
    #: The computation broke down (an integration diverged, a solver gave up); the message
    #: says where and why.
    FAILED = "failed"
    #: The target cannot be met within the bounds; the result describes the closest one.
    INFEASIBLE = "infeasible"


class Result:
    """Base of the result objects: ``status`` and ``message`` attributes, ``success``.

    Subclasses are dataclasses with the fields ``status`` (:class:`Status`) and ``message``
    (str) and extend :meth:`to_dict` with their data.
    """

    status: Status
    message: str

    @property
    def success(self) -> bool:
        """True when the status is :attr:`Status.SUCCESS`."""
        return self.status == Status.SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """Plain, JSON-ready dict; the base holds ``status`` (as its string) and ``message``."""
        return {"status": Status(self.status).value, "message": self.message}


class Climb:
    """Speed and heading of a result's climbing ``velocity`` ((vx, vy) in m/s)."""

    velocity: np.ndarray

    @property
    def speed(self) -> float:
        """Magnitude of the velocity, m/s."""
        return float(np.hypot(*self.velocity))

    @property
    def heading_deg(self) -> float:
        """Direction of the velocity, atan2(vy, vx) in deg (90 = straight up, 0 = right)."""
        return float(np.degrees(np.arctan2(self.velocity[1], self.velocity[0])))


@dataclass
class Trajectory:
    """A sampled climb: what a simulation of one gait and of a schedule both hold.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Sample times, s. Each step's grid includes its start, so the switch times appear
        twice: once in the old stance and once in the new one.
    theta, theta_dot : ndarray, shape (n,)
        Stance angle (rad, world angle of hand -> COM) and its rate (rad/s).
    hand : ndarray of int, shape (n,)
        Attached hand at each sample: +1 left, -1 right.
    com : ndarray, shape (n, 2)
        COM position (x right, y up), m.
    theta_b : ndarray, shape (n,)
        Body orientation, rad (0 upright, positive counter-clockwise).
    footholds : ndarray, shape (k, 2)
        The attached hand at the start, then the hand grabbed at every switch, m.
    """

    t: np.ndarray
    theta: np.ndarray
    theta_dot: np.ndarray
    hand: np.ndarray
    com: np.ndarray
    theta_b: np.ndarray
    footholds: np.ndarray
