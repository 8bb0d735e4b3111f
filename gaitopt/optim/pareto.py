"""Pareto fronts: the least energy (or peak wall force) against speed, for both families.

For a heading and a list of speeds, :func:`pareto_front` solves the energy or wall-force
objective at every speed for the sinusoidal family and for the free-form one, side by
side, warm-started along the front: the first speed's sinusoid from every start of the
sinusoidal speed solve (:func:`gaitopt.optim.profiles.best_sinusoid`), every later one from
its neighbour; each free-form point from the previous free-form point, checked against the
sinusoid at the same speed (never worse: it is started from that sinusoid when the
neighbour's start does not beat it). A point whose solve fails is a row with its reason.
"""

from __future__ import annotations

import io
import json
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.freeform import gait_dict
from gaitopt.core.gait import Gait
from gaitopt.core.problem import Problem
from gaitopt.core.robot import RobotParams
from gaitopt.optim.profile_options import (
    DEFAULT_CRANK_RATE_MIN,
    DEFAULT_HARMONICS,
    check_crank_rate,
    check_harmonics,
)
from gaitopt.optim.profiles import (
    Optimizers,
    ProfileStart,
    free_form_from,
    objective_value,
    sinusoid_candidates,
)
from gaitopt.optim.solution import GaitSolution

#: Most speeds of one front (a bound on the work one command asks for).
MAX_POINTS = 50
#: The objectives a front is made of.
FRONT_OBJECTIVES = ("energy", "wall-force")
#: The CSV's columns (SI units in the names).
COLUMNS = ("speed_m_s", "family", "status", "objective", "energy_per_m_J", "cost_of_transport",
           "peak_wall_force_N", "achieved_speed_m_s", "heading_deg", "stable", "tp_s",
           "solve_time_s", "message", "gait")


@dataclass
class FrontPoint:
    """One point of a front: a family's best gait at one target speed (SI units)."""

    speed: float
    family: str
    solution: GaitSolution
    solve_time_s: float

    def row(self, objective: str) -> dict[str, Any]:
        """The CSV row (:data:`COLUMNS`)."""
        s = self.solution
        fig = s.figures() if s.gait is not None and s.success else None
        return {"speed_m_s": self.speed, "family": self.family, "status": str(s.status),
                "objective": objective,
                "energy_per_m_J": None if fig is None else fig.energy_per_m_J,
                "cost_of_transport": None if fig is None else fig.cost_of_transport,
                "peak_wall_force_N": None if fig is None else fig.peak_wall_force_N,
                "achieved_speed_m_s": s.speed if s.gait is not None else None,
                "heading_deg": s.heading_deg if s.gait is not None else None,
                "stable": bool(s.stable), "tp_s": s.gait.tp if s.gait is not None else None,
                "solve_time_s": self.solve_time_s, "message": s.message,
                "gait": json.dumps(gait_dict(s.gait)) if s.gait is not None else ""}


@dataclass
class ParetoResult:
    """A front for both families (:func:`pareto_front`)."""

    heading_deg: float
    objective: str
    harmonics: int
    regen: bool
    points: list[FrontPoint] = field(default_factory=list)
    wall_time_s: float = 0.0

    def family(self, name: str) -> list[FrontPoint]:
        """The points of one family, in the order of the speeds."""
        return [p for p in self.points if p.family == name]

    def values(self, name: str) -> np.ndarray:
        """The objective's figure (J/m or N) of a family's points; NaN where a solve failed."""
        out = []
        for p in self.family(name):
            v = objective_value(p.solution, self.objective)
            out.append(v if math.isfinite(v) else math.nan)
        return np.array(out)

    def csv_text(self) -> str:
        """The front as CSV (one row per family and speed)."""
        buf = io.StringIO()
        buf.write(",".join(COLUMNS) + "\n")
        for p in self.points:
            row = p.row(self.objective)
            cells = []
            for c in COLUMNS:
                v = row[c]
                if v is None:
                    cells.append("")
                elif isinstance(v, float):
                    cells.append(repr(v) if math.isfinite(v) else "")
                else:
                    text = str(v)
                    cells.append('"' + text.replace('"', '""') + '"'
                                 if any(ch in text for ch in ',"\n') else text)
            buf.write(",".join(cells) + "\n")
        return buf.getvalue()

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (``gaitopt pareto --json``)."""
        return {"heading_deg": self.heading_deg, "objective": self.objective,
                "harmonics": self.harmonics, "regen": self.regen,
                "wall_time_s": self.wall_time_s,
                "points": [p.row(self.objective) for p in self.points],
                "units": {"speed_m_s": "m/s", "energy_per_m_J": "J per m along the heading",
                          "peak_wall_force_N": "N", "solve_time_s": "s"}}


def _continue(problem: Problem, objective: str, opts: Optimizers, regen: bool,
              branch: GaitSolution) -> GaitSolution | None:
    """A sinusoidal branch continued to the next speed (one warm solve), or None."""
    prof = opts.profile(1, sinusoid=True)
    sol = prof.solve(problem, ProfileStart.of(branch, prof, opts.sinusoid()), objective, regen,
                     duals="near")
    return sol if sol.success else None


def _same(a: GaitSolution, b: GaitSolution) -> bool:
    """Two sinusoidal answers that are the same gait (within 1e-4 in Am, Om rad, tp s)."""
    ga, gb = a.gait, b.gait
    if not (isinstance(ga, Gait) and isinstance(gb, Gait)):
        return ga == gb
    return (abs(ga.tp - gb.tp) < 1e-4 and abs(ga.Om - gb.Om) < 1e-4
            and abs(ga.Am - gb.Am) < 1e-4)


def check_speeds(speeds: Sequence[float]) -> list[float]:
    """The speeds as floats, each finite and > 0, at most :data:`MAX_POINTS` (InputError)."""
    out = [float(v) for v in speeds]
    if not 1 <= len(out) <= MAX_POINTS:
        raise InputError(f"--speeds must give 1..{MAX_POINTS} speeds, got {len(out)}")
    for v in out:
        if not (math.isfinite(v) and v > 0):
            raise InputError(f"--speeds: every speed must be a finite number > 0 m/s, got {v!r}")
    return out


def pareto_front(heading_deg: float, objective: str, speeds: Sequence[float],
                 robot: RobotParams | None = None, harmonics: int = DEFAULT_HARMONICS,
                 regen: bool = False, crank_rate_min: float = DEFAULT_CRANK_RATE_MIN,
                 base: Problem | None = None,
                 progress: Callable[[int, int, str], None] | None = None,
                 optimizers: Optimizers | None = None) -> ParetoResult:
    """The fronts of both families (module docstring).

    Parameters
    ----------
    heading_deg : float
        The heading, deg.
    objective : {"energy", "wall-force"}
        What is minimised at each speed.
    speeds : sequence of float
        Target speeds along the heading, m/s (solved in the order given: warm starts follow
        it, so give them sorted).
    harmonics, regen, crank_rate_min
        As :func:`gaitopt.optim.profiles.optimize_gait`.
    base : Problem, optional
        Bounds, limits and solver settings (its target is replaced).
    progress : callable, optional
        ``progress(done, total, text)``.

    Raises
    ------
    InputError
        A bad objective, speed list, harmonics or crank rate.
    """
    if objective not in FRONT_OBJECTIVES:
        raise InputError(f"--objective must be one of {', '.join(FRONT_OBJECTIVES)} for a "
                         f"front, got {objective!r}")
    speeds = check_speeds(speeds)
    harmonics = check_harmonics(harmonics)
    crank_rate_min = check_crank_rate(crank_rate_min)
    if not math.isfinite(heading_deg):
        raise InputError(f"--heading must be a finite number (deg), got {heading_deg!r}")
    t0 = time.perf_counter()
    base = Problem() if base is None else base
    fields = {k: getattr(base, k) for k in base.__dataclass_fields__}
    opts = optimizers or Optimizers(robot, base.nodes_per_phase)
    out = ParetoResult(heading_deg, objective, harmonics, regen)
    n = len(speeds)
    problems = [Problem(**{**fields, "heading_deg": float(heading_deg), "speed": v})
                for v in speeds]
    # the sinusoidal front: its energy landscape at a fixed speed has several branches (a
    # short and a long period), so every answer of the first speed's multistart starts a
    # branch, each branch is continued along the speeds from its neighbour (one cheap warm
    # solve), a branch that fails or meets another is dropped, and each speed takes the
    # best branch; when every branch has failed the multistart starts them again
    sins: list[GaitSolution] = []
    times: list[float] = []
    branches: list[GaitSolution] = []
    for i, pr in enumerate(problems):
        if progress:
            progress(i, 2 * n, f"front: {speeds[i]:.3g} m/s (sinusoid)")
        ts = time.perf_counter()
        grown: list[GaitSolution] = []
        for b in branches:
            sol = _continue(pr, objective, opts, regen, b)
            if sol is not None and not any(_same(sol, o) for o in grown):
                grown.append(sol)
        if not grown:
            speed_solve, grown = sinusoid_candidates(pr, objective, opts, regen)
            if not grown:
                speed_solve.regen = regen
                sins.append(speed_solve)
                times.append(time.perf_counter() - ts)
                branches = []
                continue
        branches = grown
        best = min(branches, key=lambda sol: objective_value(sol, objective))
        best.regen = regen
        sins.append(best)
        times.append(time.perf_counter() - ts)
    for i, sol in enumerate(sins):
        out.points.append(FrontPoint(speeds[i], "sinusoid", sol, times[i]))
    prev_ff: GaitSolution | None = None
    for i, (pr, sin) in enumerate(zip(problems, sins)):
        v = speeds[i]
        if progress:
            progress(n + i, 2 * n, f"front: {v:.3g} m/s (free-form)")
        ts = time.perf_counter()
        ffs: GaitSolution | None = None
        if sin.gait is None or not sin.success:
            ffs = sin
        else:
            if prev_ff is not None and prev_ff.success:
                ffs = free_form_from(pr, prev_ff, objective, opts, harmonics, regen,
                                     crank_rate_min, baseline=sin)
            if ffs is None or objective_value(ffs, objective) >= objective_value(sin, objective):
                ffs = free_form_from(pr, sin, objective, opts, harmonics, regen,
                                     crank_rate_min)
        if ffs is None:  # unreachable: one of the branches above always answers
            ffs = sin
        out.points.append(FrontPoint(v, "free-form", ffs, time.perf_counter() - ts))
        prev_ff = ffs if ffs.success and ffs.gait is not None else prev_ff
    n = 2 * n
    if progress:
        progress(n, n, "front done")
    out.points.sort(key=lambda p: (p.family != "sinusoid", p.speed))
    out.wall_time_s = time.perf_counter() - t0
    return out


__all__ = ["COLUMNS", "FRONT_OBJECTIVES", "MAX_POINTS", "FrontPoint", "ParetoResult",
           "check_speeds", "pareto_front"]
