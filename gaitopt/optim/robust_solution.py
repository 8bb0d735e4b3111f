"""The answer of a robust solve: :class:`RobustSolution` with one :class:`ScenarioResult` per
model scenario (:mod:`gaitopt.optim.robust`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.optim.solution import GaitSolution


@dataclass
class ScenarioResult:
    """One scenario of a robust answer (SI units: m/s, deg, V, A).

    Attributes
    ----------
    factors : dict
        Factor on each varied robot-file value.
    velocity : ndarray, shape (2,)
        Stride velocity of the scenario's periodic orbit, m/s.
    verified_velocity : ndarray, shape (2,)
        Steady velocity of a forward simulation of the scenario from the upright start, m/s.
    floquet_multipliers : ndarray of complex, shape (2,)
        Of the scenario's stride map at its orbit.
    stable : bool
        All multipliers inside the unit circle.
    peak_voltage_V, peak_current_A : dict
        Peak effort per motor along the scenario's orbit.
    grabs : list of dict
        Claw engagement at the two grabs of the scenario's orbit.
    """

    factors: dict[str, float]
    velocity: np.ndarray
    verified_velocity: np.ndarray
    floquet_multipliers: np.ndarray
    stable: bool
    peak_voltage_V: dict[str, float] = field(default_factory=dict)
    peak_current_A: dict[str, float] = field(default_factory=dict)
    grabs: list[dict[str, Any]] = field(default_factory=list)

    @property
    def heading_deg(self) -> float:
        """Heading of the orbit's velocity, deg."""
        return float(np.degrees(np.arctan2(self.velocity[1], self.velocity[0])))

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (one entry of ``robust.scenarios`` in the JSON output)."""
        return {"factors": self.factors, "velocity": self.velocity.tolist(),
                "speed": float(np.hypot(*self.velocity)), "heading_deg": self.heading_deg,
                "verified_velocity": self.verified_velocity.tolist(),
                "floquet_multipliers": np.abs(self.floquet_multipliers).tolist(),
                "stable": self.stable, "peak_voltage_V": self.peak_voltage_V,
                "peak_current_A": self.peak_current_A, "grabs": self.grabs}


@dataclass
class RobustSolution(GaitSolution):
    """A robust gait (:class:`GaitSolution` fields describe the worst-case scenario's orbit).

    Attributes
    ----------
    scenarios : list of ScenarioResult
        Every scenario's orbit under the gait.
    heading_tol_deg : float
        The tolerance asked for, deg.
    worst_heading_error_deg : float
        The largest heading error over the scenarios, deg.
    worst_speed : float
        The smallest speed along the heading over the scenarios, m/s.
    smallest_tol_deg : float or None
        When infeasible: the smallest tolerance any gait achieves (from the starts tried), deg.
    """

    scenarios: list[ScenarioResult] = field(default_factory=list)
    heading_tol_deg: float = math.nan
    worst_heading_error_deg: float = math.nan
    worst_speed: float = math.nan
    smallest_tol_deg: float | None = None

    def to_dict(self) -> dict[str, Any]:
        """The GaitSolution's dict plus ``robust``: tolerance, worst case, scenarios."""
        d = super().to_dict()
        d["robust"] = {"heading_tol_deg": self.heading_tol_deg,
                       "worst_heading_error_deg": self.worst_heading_error_deg,
                       "worst_speed": self.worst_speed, "smallest_tol_deg": self.smallest_tol_deg,
                       "scenarios": [s.to_dict() for s in self.scenarios]}
        return d

    def robust_text(self) -> str:
        """Text lines: the tolerance and one line per scenario."""
        lines = [f"robust over {len(self.scenarios)} scenarios: worst speed along the heading "
                 f"{self.worst_speed:.4f} m/s, worst heading error "
                 f"{self.worst_heading_error_deg:.2f} deg (tolerance {self.heading_tol_deg:g} deg"
                 + (f"; smallest achievable {self.smallest_tol_deg:.2f} deg"
                    if self.smallest_tol_deg is not None else "") + ")"]
        for s in self.scenarios:
            fac = ", ".join(f"{k} x{v:g}" for k, v in s.factors.items())
            mult = ", ".join(f"{abs(m):.3f}" for m in s.floquet_multipliers)
            lines.append(f"  {fac}: v = ({s.velocity[0]:+.4f}, {s.velocity[1]:+.4f}) m/s, heading "
                         f"{s.heading_deg:.2f} deg, |lambda| = {mult}"
                         f"{'' if s.stable else ' NOT stable'}")
        return "\n".join(lines)
