"""A plan to a goal on the wall through waypoints: a schedule of gaits and stride counts.

Frame: the wall's x (right) and y (up), m, with the origin at the first left-hand foothold.
The robot's **position** is its left-hand foothold after each whole stride, and its **path**
the polyline through those positions (what ``final_foothold_m`` reports at the end).

The plan is built leg by leg, each leg aimed at the next target (a waypoint, then the goal),
and checked on the simulated path of the whole schedule, transition strides included
(:func:`gaitopt.sim.schedule.simulate_schedule`), each leg continuing from the state the
previous one left:

* a leg to a waypoint climbs on the fastest gait for its heading (the gait library's warm
  re-solve, :meth:`gaitopt.plan.library.GaitLibrary.gait`); its heading is corrected by the
  secant method until the simulated path passes through the waypoint, and it ends with the
  stride that passes it;
* the leg to the goal takes the fewest whole strides that reach it, on the heading's fastest
  gait slowed by the speed fraction f <= 1 (same period, f times the stride) just enough that
  the last stride ends on the goal; (heading, f) are found by Newton's method on the
  simulated end point (Broyden updates).

A target the robot cannot reach (no gait on the heading within the robot's limits, or not
within ``max_time``) makes the plan ``infeasible``; it then reports the closest point its
path reaches.
"""

from __future__ import annotations

import math
import time
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt
from gaitopt.core.gait import Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import MAX_STRIDES, Leg, Schedule
from gaitopt.optim.solution import SUCCESS
from gaitopt.sim.results import ScheduleResult
from gaitopt.sim.schedule import simulate_schedule

from .library import GaitLibrary

#: Farthest target accepted, m (a wall, not a country).
MAX_DISTANCE = 100.0
#: Most strides of one plan.
MAX_PLAN_STRIDES = 2000
#: Most waypoints of one plan: each costs a leg search of up to 8 simulated legs (about
#: 0.05-0.1 s); the plan's work grows linearly with them (each leg continues from the
#: previous one's end state, and the whole schedule is simulated once at the end).
MAX_WAYPOINTS = 200
_DEG = math.pi / 180


@dataclass
class Plan(Result):
    """Outcome of :func:`plan_path` (m, s; the wall frame of the module docstring).

    Attributes
    ----------
    status : Status
        ``"success"``; ``"infeasible"`` (a target cannot be reached within the robot's limits
        or the time limit: ``closest_point`` is the path's closest approach to the first
        target it misses); ``"failed"`` (a simulation diverged).
    message : str
        What happened.
    waypoints : ndarray, shape (k, 2)
        The waypoints, in order.
    goal : ndarray, shape (2,)
        The goal.
    tol : float
        Tolerance, m.
    schedule : Schedule or None
        The legs (gaits, stride counts, transition lengths).
    simulation : ScheduleResult or None
        The simulated path of the whole schedule.
    waypoint_miss : ndarray, shape (k,)
        Distance of the path from each waypoint, m.
    goal_miss : float
        Distance of the final foothold from the goal, m.
    closest_point : ndarray, shape (2,)
        The position on the path closest to the first target missed (the goal when all are
        met), m.
    leg_targets : list of int
        Which target each leg aims at (0-based; the goal is the last).
    plan_time_s : float
        Wall time of planning, s.
    """

    status: Status
    message: str
    waypoints: np.ndarray
    goal: np.ndarray
    tol: float
    schedule: Schedule | None = None
    simulation: ScheduleResult | None = field(default=None, repr=False)
    waypoint_miss: np.ndarray = field(default_factory=lambda: np.zeros(0))
    goal_miss: float = math.nan
    closest_point: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    leg_targets: list[int] = field(default_factory=list)
    plan_time_s: float = 0.0

    @property
    def final_foothold(self) -> np.ndarray:
        """The left foothold after the last stride, m (the start when there is no leg)."""
        if self.simulation is None or not len(self.simulation.footholds):
            return np.zeros(2)
        return self.simulation.final_foothold

    @property
    def time_s(self) -> float:
        """Time to the end of the schedule, s."""
        return 0.0 if self.simulation is None else self.simulation.time_s

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object): schedule, final_foothold_m, time_s, status."""
        sim = self.simulation
        return {**super().to_dict(),
                "schedule": [] if self.schedule is None else self.schedule.to_dicts(),
                "final_foothold_m": self.final_foothold.tolist(), "time_s": self.time_s,
                "goal_m": self.goal.tolist(), "waypoints_m": self.waypoints.tolist(),
                "tol_m": self.tol, "goal_miss_m": self.goal_miss,
                "waypoint_miss_m": self.waypoint_miss.tolist(),
                "closest_point_m": self.closest_point.tolist(),
                "leg_targets": self.leg_targets,
                "strides": 0 if sim is None else sim.strides,
                "transition_strides": 0 if sim is None else int(sim.stride_transition.sum()),
                "footholds_m": [] if sim is None else sim.footholds.tolist(),
                "plan_time_s": self.plan_time_s,
                "units": {"positions": "m (x right, y up the wall, origin at the first "
                          "left-hand foothold)", "time_s": "s",
                          "schedule": "Am, Om, phim in deg; tp in s"}}


def check_point(name: str, p: Sequence[float] | np.ndarray) -> np.ndarray:
    """A target as a finite (x, y) within :data:`MAX_DISTANCE` m, else InputError."""
    try:
        v = np.asarray(p, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise InputError(f"{name} must be two numbers x y (m), got {p!r}") from None
    if v.shape != (2,) or not np.isfinite(v).all():
        shown = ", ".join(fmt(x) for x in np.ravel(p))
        raise InputError(f"{name} = ({shown}) must be two finite numbers x y (m)")
    if np.hypot(*v) > MAX_DISTANCE:
        raise InputError(f"{name} = ({fmt(v[0])}, {fmt(v[1])}) m is {np.hypot(*v):.3g} m from the "
                         f"start: farther than {MAX_DISTANCE:g} m, not a climb on one wall")
    return v


def polyline_distance(points: np.ndarray, target: np.ndarray) -> tuple[float, int, float]:
    """Distance (m) from ``target`` to the polyline through ``points`` (n, 2).

    Returns (distance, k, along): the closest point lies on segment k (points k..k+1), at
    fraction ``along`` of it.
    """
    if len(points) == 1:
        return float(np.hypot(*(points[0] - target))), 0, 0.0
    a, b = points[:-1], points[1:]
    ab = b - a
    L2 = np.maximum((ab**2).sum(axis=1), 1e-300)
    s = np.clip(((target - a) * ab).sum(axis=1) / L2, 0.0, 1.0)
    d = np.hypot(*(a + s[:, None] * ab - target).T)
    k = int(np.argmin(d))
    return float(d[k]), k, float(s[k])


class _Planner:
    """The leg-by-leg construction of :func:`plan_path` (see the module docstring)."""

    def __init__(self, library: GaitLibrary, robot: RobotParams, theta_b0: float) -> None:
        self.lib, self.robot, self.theta_b0 = library, robot, theta_b0
        self.evals = 0

    def gait(self, heading: float, fraction: float = 1.0) -> Gait | None:
        sol = self.lib.gait(heading, fraction)
        if sol.status != SUCCESS or not isinstance(sol.gait, Gait):
            return None
        return sol.gait

    def continue_with(self, base: ScheduleResult | None,
                      legs: list[Leg]) -> ScheduleResult | None:
        """Simulate ``legs`` continuing from the end of ``base`` (from rest when None); None
        when the robot cannot play them (a transition beyond the motor limits)."""
        self.evals += 1
        try:
            if base is None:
                return simulate_schedule(Schedule(tuple(legs)), self.robot,
                                         theta_b0=self.theta_b0)
            return simulate_schedule(Schedule(tuple(legs)), self.robot, x0=base.final_state,
                                     hand0=base.final_foothold,
                                     after=base.schedule.legs[-1].gait)
        except InputError:
            return None

    def strides_guess(self, distance: float, gait_stride: float) -> int:
        return int(np.clip(math.ceil(distance / max(gait_stride, 1e-3)), 1, MAX_STRIDES))

    def _try_heading(self, base: ScheduleResult | None, start: np.ndarray, target: np.ndarray,
                     h: float) -> tuple[ScheduleResult | None, Gait | None, str]:
        """The fastest gait on heading ``h`` (deg) played after ``base`` for enough strides to
        pass ``target`` from ``start`` (the guess plus 4): (run, gait, "") or (None, None,
        why)."""
        g = self.gait(h)
        if g is None:
            return None, None, f"no gait on heading {h:.1f} deg within the robot's limits"
        step = self.lib.interpolate(h)
        L = float(np.hypot(*step[1])) if step else 0.1
        n = self.strides_guess(float(np.hypot(*(target - start))), L) + 4
        run = self.continue_with(base, [Leg(g, n)])
        if run is None:
            return None, None, (f"the transition into heading {h:.1f} deg exceeds the motor "
                                "limits")
        if not run.success:
            return None, None, run.message
        return run, g, ""

    # ---------------------------------------------------------------- waypoint
    def leg_to_waypoint(self, base: ScheduleResult | None, start: np.ndarray,
                        target: np.ndarray) -> tuple[Leg | None, str]:
        """A fastest-gait leg whose path passes through ``target``; (None, why) if none."""
        d = target - start
        h = math.degrees(math.atan2(d[1], d[0]))
        hs, es, best = [], [], None
        for _ in range(8):
            run, g, why = self._try_heading(base, start, target, h)
            if run is None or g is None:  # (a run always comes with its gait)
                return None, why
            pts = run.footholds[0::2]
            dist, k, _ = polyline_distance(pts, target)
            seg = pts[min(k + 1, len(pts) - 1)] - pts[k]
            u, w = seg / max(float(np.hypot(*seg)), 1e-12), target - pts[k]
            cross = float(u[0] * w[1] - u[1] * w[0])
            n_leg = max(1, k + 1 - int(run.stride_transition.sum()))
            if best is None or dist < best[0]:
                best = (dist, g, n_leg)
            hs.append(h)
            es.append(cross)
            if dist < 0.002:
                break
            # secant on the signed cross-track error (a left miss turns the heading left)
            if len(hs) == 1:
                h_new = h + math.degrees(math.atan2(cross, max(float(np.hypot(*d)), 1e-6)))
            else:
                dh, de = hs[-1] - hs[-2], es[-1] - es[-2]
                h_new = h - es[-1] * dh / de if abs(de) > 1e-12 else h + 0.5
            h = float(np.clip(h_new, hs[-1] - 20, hs[-1] + 20))
        if best is None:
            return None, "no gait on the way"
        return Leg(best[1], best[2]), ""

    # ---------------------------------------------------------------- goal
    def leg_to_goal(self, base: ScheduleResult | None, start: np.ndarray, target: np.ndarray,
                    tol: float) -> tuple[Leg | None, float, str]:
        """The fewest-stride leg whose end lands on ``target``: (leg, miss m, why).

        The heading is first aimed from where the transition into it ends (a fixed point:
        the transition strides still travel on the old gait's way), then (heading, f) are
        solved for n and n + 1 strides (:meth:`_land`).
        """
        h = math.degrees(math.atan2(*(target - start)[::-1]))
        run, trans, pts = None, 0, np.zeros((1, 2))
        for _ in range(4):
            run, _, why = self._try_heading(base, start, target, h)
            if run is None:
                return None, math.inf, why
            trans = int(run.stride_transition.sum())
            pts = run.footholds[0::2]
            rest = target - pts[trans]
            h_new = math.degrees(math.atan2(rest[1], rest[0]))
            if abs((h_new - h + 180) % 360 - 180) < 0.5 or trans == 0:
                break
            h = h_new
        _, k, _ = polyline_distance(pts, target)
        best: tuple[float, Leg | None] = (math.inf, None)
        for n in sorted({max(1, k + 1 - trans), max(1, k + 2 - trans)}):
            miss, leg = self._land(base, target, n, h, tol)
            if leg is not None and miss < best[0] - 1e-9:
                best = (miss, leg)
            if best[0] <= tol / 4:
                break
        if best[1] is None:
            return None, math.inf, "no gait lands the last stride on the goal"
        return best[1], best[0], ""

    def _end(self, base: ScheduleResult | None, gait: Gait | None, n: int) -> np.ndarray | None:
        if gait is None:
            return None
        run = self.continue_with(base, [Leg(gait, n)])
        return run.final_foothold if run is not None and run.success else None

    def _land(self, base: ScheduleResult | None, target: np.ndarray, n: int, h: float,
              tol: float) -> tuple[float, Leg | None]:
        """Newton (Broyden updates) on (heading, fraction) with n strides: (miss, leg).

        The first Jacobian is by finite differences on the library's interpolated gaits
        (cheap), the iterations use the exact gaits; a step that makes the miss worse or
        cannot be played is halved.
        """
        fr_min = min(self.lib.fractions)
        x = np.array([h, 1.0])
        f0 = self._interp_end(base, x, n)
        if f0 is None:
            return math.inf, None
        J = np.empty((2, 2))
        for j, dx in enumerate(((2.0, 0.0), (0.0, -0.1))):
            fj = self._interp_end(base, x + np.array(dx), n)
            if fj is None:
                return math.inf, None
            J[:, j] = (fj - f0) / (dx[0] or dx[1])
        best: tuple[float, Leg | None] = (math.inf, None)
        e_prev = x_prev = None
        for _ in range(12):
            g = self.gait(x[0], float(x[1]))
            end = self._end(base, g, n)
            if g is None or end is None or (e_prev is not None
                               and np.hypot(*(end - target)) > np.hypot(*e_prev) * 1.5):
                if x_prev is None:
                    return best
                x = (x + x_prev) / 2  # back off
                continue
            e = end - target
            miss = float(np.hypot(*e))
            if miss < best[0]:
                best = (miss, Leg(g, n))
            if miss <= tol / 10:
                break
            if e_prev is not None:
                dx, de = x - x_prev, e - e_prev
                if float(dx @ dx) > 0:
                    J = J + np.outer(de - J @ dx, dx) / float(dx @ dx)  # Broyden
            try:
                step = -np.linalg.solve(J, e)
            except np.linalg.LinAlgError:
                break
            step[0] = np.clip(step[0], -10, 10)
            x_prev, e_prev = x.copy(), e
            x = x + step
            x[1] = float(np.clip(x[1], fr_min, 1.0))
            if np.allclose(x, x_prev, atol=1e-9):
                break  # at the fraction's bound: n strides cannot reach it
        return best

    def _interp_end(self, base: ScheduleResult | None, x: np.ndarray, n: int
                    ) -> np.ndarray | None:
        got = self.lib.interpolate(float(x[0]), float(np.clip(x[1], min(self.lib.fractions),
                                                             1.0)))
        return None if got is None else self._end(base, got[0], n)


def plan_path(goal: Sequence[float] | np.ndarray,
              via: Sequence[Sequence[float] | np.ndarray] = (), tol: float = 0.05,
              max_time: float | None = None, robot: RobotParams | None = None,
              library: GaitLibrary | None = None, theta_b0: float = 0.0) -> Plan:
    """Plan a climb from the first left-hand foothold (0, 0) through ``via`` to ``goal``.

    Parameters
    ----------
    goal : (x, y), m
        Where the last stride's left foothold must end (within ``tol``).
    via : sequence of (x, y), m
        Waypoints the path must pass within ``tol`` of, in order (at most
        :data:`MAX_WAYPOINTS`).
    tol : float
        Tolerance, m (0.001..1).
    max_time : float, optional
        Time limit for the whole climb, s.
    robot : RobotParams, optional
        Default: the library's robot.
    library : GaitLibrary, optional
        The gait library (default: the default library of ``robot``, from the disk cache
        when it was computed before).
    theta_b0 : float
        Initial body orientation, rad (at rest).

    Returns
    -------
    Plan
        ``infeasible`` (with the closest point reached) when a target cannot be reached.

    Raises
    ------
    InputError
        NaN or absurdly far targets, more than :data:`MAX_WAYPOINTS` waypoints, a bad
        tolerance or time limit.
    """
    t_start = time.perf_counter()
    goal_v = check_point("goal", goal)
    if len(via) > MAX_WAYPOINTS:
        raise InputError(f"{len(via)} waypoints; a plan takes at most {MAX_WAYPOINTS}")
    wps = np.array([check_point(f"waypoint {i + 1}", w) for i, w in enumerate(via)]
                   ).reshape(-1, 2)
    if not (isinstance(tol, (int, float)) and math.isfinite(tol) and 0.001 <= tol <= 1.0):
        raise InputError(f"tol = {fmt(tol)} m must be a number in [0.001, 1] m")
    if max_time is not None and not (isinstance(max_time, (int, float))
                                     and math.isfinite(max_time) and max_time > 0):
        raise InputError(f"max_time = {fmt(max_time)} s must be a finite number > 0 s")
    if library is None:
        library = GaitLibrary(robot)
    robot = library.robot if robot is None else robot
    planner = _Planner(library, robot, theta_b0)
    targets = [*wps, goal_v]
    legs: list[Leg] = []
    leg_targets: list[int] = []
    base: ScheduleResult | None = None  # the last leg, continued from the one before
    strides = 0
    position = np.zeros(2)
    status, message = Status.SUCCESS, ""
    for i, target in enumerate(targets):
        is_goal = i == len(targets) - 1
        if is_goal and not legs and np.hypot(*(target - position)) <= tol and not len(wps):
            break  # already there
        if is_goal:
            leg, _, why = planner.leg_to_goal(base, position, target, tol)
        else:
            leg, why = planner.leg_to_waypoint(base, position, target)
        if leg is None:
            status, message = Status.INFEASIBLE, f"target {i + 1} {_xy(target)}: {why}"
            break
        legs.append(leg)
        leg_targets.append(i)
        run = planner.continue_with(base, [leg])  # the new leg from where the last ended
        if run is None or not run.success:
            base = None
            status, message = Status.FAILED, (f"leg {i + 1} cannot be played" if run is None
                                              else run.message)
            break
        base = run
        position = base.final_foothold
        strides += base.strides
        if strides > MAX_PLAN_STRIDES:
            status, message = Status.INFEASIBLE, (f"more than {MAX_PLAN_STRIDES} strides "
                                                  "needed")
            break
    if legs:  # the whole schedule, simulated once from rest: the plan's path
        base = simulate_schedule(Schedule(tuple(legs)), robot, theta_b0=theta_b0)
        if not base.success and status == Status.SUCCESS:
            status, message = Status.FAILED, base.message
    plan = Plan(status=status, message=message, waypoints=wps, goal=goal_v, tol=float(tol),
                schedule=base.schedule if base is not None else None, simulation=base,
                leg_targets=leg_targets)
    _assess(plan, max_time)
    plan.plan_time_s = time.perf_counter() - t_start
    return plan


def _xy(p: np.ndarray) -> str:
    return f"({p[0]:.3f}, {p[1]:.3f}) m"


def _assess(plan: Plan, max_time: float | None) -> None:
    """Misses, the time limit, the closest point and the final status and message."""
    sim = plan.simulation
    pts = np.zeros((1, 2)) if sim is None else sim.footholds[0::2]
    times = np.zeros(1) if sim is None else sim.stride_times
    plan.waypoint_miss = np.array([polyline_distance(pts, w)[0] for w in plan.waypoints])
    plan.goal_miss = float(np.hypot(*(pts[-1] - plan.goal)))
    if max_time is not None and times[-1] > max_time * (1 + 1e-12):
        within = pts[:int(np.searchsorted(times, max_time, side="right"))]
        d, k, s = polyline_distance(within, plan.goal)
        plan.closest_point = within[k] + s * (within[min(k + 1, len(within) - 1)] - within[k])
        plan.status = Status.INFEASIBLE
        plan.message = (f"the goal {_xy(plan.goal)} takes {times[-1]:.2f} s, more than "
                        f"--max-time {max_time:g} s; closest point within it "
                        f"{_xy(plan.closest_point)}, {d:.3f} m from the goal")
        return
    missed = [i for i, m in enumerate(plan.waypoint_miss) if m > plan.tol]
    if plan.goal_miss > plan.tol:
        missed.append(len(plan.waypoints))
    first = missed[0] if missed else len(plan.waypoints)
    target = plan.goal if first == len(plan.waypoints) else plan.waypoints[first]
    d, k, s = polyline_distance(pts, target)
    plan.closest_point = pts[k] + s * (pts[min(k + 1, len(pts) - 1)] - pts[k])
    if first == len(plan.waypoints):
        plan.closest_point = pts[-1]
        d = plan.goal_miss
    if plan.status == Status.SUCCESS and missed:
        plan.status = Status.INFEASIBLE
        which = "the goal" if first == len(plan.waypoints) else f"waypoint {first + 1}"
        plan.message = (f"{which} {_xy(target)} is missed by {d:.3f} m > tol {plan.tol:g} m; "
                        f"closest point {_xy(plan.closest_point)}")
    elif plan.status != Status.SUCCESS:
        plan.message += f"; closest point reached {_xy(plan.closest_point)}, {d:.3f} m away"
    else:
        plan.message = (f"reaches the goal {_xy(plan.goal)} within {plan.goal_miss:.3f} m "
                        f"after {plan.time_s:.2f} s ({0 if sim is None else sim.strides} "
                        f"strides), passing every waypoint within {plan.tol:g} m")
