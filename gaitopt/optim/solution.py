"""The answer of the gait optimiser: :class:`GaitSolution`."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.freeform import FreeFormGait, gait_dict, gait_kind
from gaitopt.core.gait import Gait
from gaitopt.core.problem import Problem
from gaitopt.core.results import Climb, Result, Status
from gaitopt.core.robot import RobotParams
from gaitopt.sim.energetics import Energetics, gait_energetics

SUCCESS, INFEASIBLE, FAILED = Status.SUCCESS, Status.INFEASIBLE, Status.FAILED


@dataclass
class GaitSolution(Climb, Result):
    """Outcome of :meth:`gaitopt.optim.optimizer.GaitOptimizer.solve`.

    Attributes
    ----------
    status : Status
        ``"success"``, ``"infeasible"`` (target unreachable within the bounds: the fields
        describe the closest achievable gait) or ``"failed"`` (IPOPT's reason in message).
    message : str
        Human-readable outcome.
    problem : Problem
        The problem solved.
    gait : Gait, FreeFormGait or None
        Optimised gait: a sinusoid (Am, Om, phim, tp) or free-form profiles.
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
    peak_voltage_V, peak_current_A : dict
        Peak voltage (V) and current (A) each motor needs along the periodic orbit (``L``,
        ``R`` arm motors, ``S`` sprawl motor), sampled at every RK4 step.
    grabs : list of dict
        The two grabs of a stride: ``hand`` that grabs, time ``t_s`` (s), ``rise_speed``
        (upward speed of the grabbing hand relative to the wall, m/s; the claw engagement
        measure), ``speed`` and ``velocity`` of the hand (m/s).
    outside_validated : list of str
        Where the gait leaves the robot file's ``[validated]`` ranges (empty inside).
    active_constraints : list of ActiveConstraint
        The limits on their bounds at the optimum and the speed each one costs.
    robot : RobotParams or None
        The robot the gait was optimised for.
    starts : list of Start
        Every IPOPT start of the solve and where it ended (:class:`gaitopt.optim.seeds.Start`).
    multipliers : dict
        IPOPT's multipliers at the solution, ``lam_g`` (per constraint row) and ``lam_x`` (per
        variable): the dual half of a primal-dual warm start.
    objective : str
        ``"speed"`` (the fastest, or the target speed with the regularisation alone),
        ``"energy"`` or ``"wall-force"``.
    regen : bool
        The energy figures count a motor's negative power as recovered.
    baseline : dict or None
        A free-form answer: the sinusoid it was warm-started from and its figures.
    energetics : Energetics or None
        The energy and wall-force figures (:meth:`figures`, computed on first use).
    """

    status: Status
    message: str
    problem: Problem
    gait: Gait | FreeFormGait | None = None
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
    peak_voltage_V: dict[str, float] = field(default_factory=dict)
    peak_current_A: dict[str, float] = field(default_factory=dict)
    grabs: list[dict[str, Any]] = field(default_factory=list)
    outside_validated: list[str] = field(default_factory=list)
    active_constraints: list[Any] = field(default_factory=list)
    robot: RobotParams | None = field(default=None, repr=False)
    starts: list[Any] = field(default_factory=list, repr=False)
    multipliers: dict[str, np.ndarray] = field(default_factory=dict, repr=False)
    objective: str = "speed"
    regen: bool = False
    baseline: dict[str, Any] | None = None
    energetics: Energetics | None = field(default=None, repr=False)

    def figures(self) -> Energetics | None:
        """The gait's electrical energy per metre along the target heading, cost of
        transport and peak wall force on its steady stride
        (:func:`gaitopt.sim.energetics.gait_energetics`; computed once, then kept)."""
        if self.energetics is None and self.gait is not None and self.robot is not None:
            self.energetics = gait_energetics(self.gait, self.robot,
                                              heading_deg=self.problem.heading_deg,
                                              regen=self.regen)
        return self.energetics

    @property
    def extrapolated(self) -> bool:
        """The gait lies outside the range the model was validated in on the robot."""
        return bool(self.outside_validated)

    def limited_by(self) -> str:
        """``"limited by: arm motor voltage 21.6 V (+0.01 m/s per +10 %); sprawl_min ..."``."""
        if not self.active_constraints:
            if self.problem.speed is not None:
                return "limited by: nothing (the target is met inside every limit)"
            return "limited by: nothing (an interior optimum)"
        return "limited by: " + "; ".join(a.text() for a in self.active_constraints)

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object). Units: m/s, deg, s."""
        vv = self.verified_velocity
        fig = self.figures()
        energy = {k: None for k in ("energy_per_m_J", "cost_of_transport",
                                    "peak_wall_force_N")} if fig is None else fig.to_dict()
        return {
            **Result.to_dict(self),
            "target": {"heading_deg": self.problem.heading_deg, "speed": self.problem.speed,
                       "problem": self.problem.name},
            "gait": gait_dict(self.gait) if self.gait else None,
            "family": gait_kind(self.gait) if self.gait else None,
            "objective": self.objective,
            "velocity": self.velocity.tolist(), "speed": self.speed,
            "energy_per_m_J": energy["energy_per_m_J"],
            "cost_of_transport": energy["cost_of_transport"],
            "peak_wall_force_N": energy["peak_wall_force_N"],
            "energetics": energy, "baseline": self.baseline,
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
            "peak_voltage_V": self.peak_voltage_V, "peak_current_A": self.peak_current_A,
            "grabs": self.grabs, "extrapolated": self.extrapolated,
            "outside_validated": self.outside_validated,
            "active_constraints": [a.to_dict() for a in self.active_constraints],
            "units": {"velocity": "m/s", "gait": "Am, Om, phim (or Om and the free-form "
                      "coefficients, *_deg) in deg; tp in s",
                      "energy_per_m_J": "J per m along the heading (electrical, sum over the "
                      "motors of max(V i, 0), or V i with regen)",
                      "cost_of_transport": "energy / (m g x height gained); null unless the "
                      "climb gains height", "peak_wall_force_N": "N",
                      "peak_voltage_V": "V", "peak_current_A": "A",
                      "grabs": "t_s in s; rise_speed, speed, velocity in m/s"},
        }
