"""The answer of the gait optimiser: :class:`GaitSolution`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.gait import Gait
from gaitopt.core.problem import Problem
from gaitopt.simulation import Climb

SUCCESS, INFEASIBLE, FAILED = "success", "infeasible", "failed"


@dataclass
class GaitSolution(Climb):
    """Outcome of :meth:`gaitopt.optim.optimizer.GaitOptimizer.solve`.

    Attributes
    ----------
    status : str
        ``"success"``, ``"infeasible"`` (target unreachable within the bounds: the fields
        describe the closest achievable gait) or ``"failed"`` (IPOPT's reason in message).
    message : str
        Human-readable outcome.
    problem : Problem
        The problem solved.
    gait : Gait or None
        Optimised gait parameters.
    velocity : ndarray, shape (2,)
        Stride velocity of the periodic orbit, m/s.
    verified_velocity : ndarray, shape (2,)
        Steady velocity of an independent forward simulation from the upright start, m/s.
    verified_steps : int
        Steps of that simulation.
    floquet_multipliers : ndarray of complex, shape (2,)
        Eigenvalues of the stride map's Jacobian at the periodic orbit.
    stable : bool
        All Floquet multipliers have magnitude below 1.
    periodicity_residual : float
        Largest continuity/reset/periodicity defect at the solution (rad, rad/s).
    solve_time_s : float
        Wall time of the whole solve (seeding sweep, IPOPT starts, verification), s.
    starts_tried, starts_converged : int
        IPOPT starts made and how many converged.
    iterations : list of int
        IPOPT iterations per start.
    orbit : dict
        Node states ``XL``, ``XR`` (2 x M) of the periodic orbit.
    peak_motor_speed_rpm : dict
        Peak motor-shaft speeds, rpm, ``arm`` and ``sprawl``.
    """

    status: str
    message: str
    problem: Problem
    gait: Gait | None = None
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    verified_velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    verified_steps: int = 0
    floquet_multipliers: np.ndarray = field(default_factory=lambda: np.full(2, np.nan + 0j))
    stable: bool = False
    periodicity_residual: float = math.nan
    solve_time_s: float = 0.0
    starts_tried: int = 0
    starts_converged: int = 0
    iterations: list[int] = field(default_factory=list)
    orbit: dict[str, np.ndarray] = field(default_factory=dict)
    peak_motor_speed_rpm: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the target was met."""
        return self.status == SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object). Units: m/s, deg, s."""
        vv = self.verified_velocity
        return {
            "status": self.status, "message": self.message,
            "target": {"heading_deg": self.problem.heading_deg, "speed": self.problem.speed,
                       "problem": self.problem.name},
            "gait": self.gait.degrees() if self.gait else None,
            "velocity": self.velocity.tolist(), "speed": self.speed,
            "heading_deg": self.heading_deg,
            "verified": {"velocity": vv.tolist(), "steps": self.verified_steps,
                         "speed": float(np.hypot(*vv)),
                         "heading_deg": float(np.degrees(np.arctan2(vv[1], vv[0]))),
                         "velocity_error": float(np.hypot(*(vv - self.velocity)))},
            "floquet_multipliers": np.abs(self.floquet_multipliers).tolist(),
            "stable": self.stable, "periodicity_residual": self.periodicity_residual,
            "solve_time_s": self.solve_time_s,
            "starts": {"tried": self.starts_tried, "converged": self.starts_converged},
            "iterations": self.iterations, "peak_motor_speed_rpm": self.peak_motor_speed_rpm,
            "units": {"velocity": "m/s", "gait": "Am, Om, phim in deg; tp in s"},
        }
