"""Text, JSON-ready dicts and CSV of a schedule's simulation (several gaits in sequence)."""

from __future__ import annotations

import numpy as np

from gaitopt.plan.planner import Plan
from gaitopt.sim.results import ScheduleResult

from .report import result_robot, signed_pair, trajectory_csv


def legs_table(legs: list[dict], final_footholds: list | None = None) -> list[str]:
    """Lines of a table of legs (dicts of :meth:`gaitopt.core.schedule.Leg.to_dict`, deg, s),
    with the foothold (m) at the end of each leg when ``final_footholds`` is given; a
    free-form leg shows its Om and tp, ``-`` for Am and ``free-form`` for phim."""
    head = (f"{'leg':>3} {'Am (deg)':>9} {'Om (deg)':>9} {'phim (deg)':>10} {'tp (s)':>7} "
            f"{'strides':>7} {'transition':>10}")
    if final_footholds is not None:
        head += f" {'ends at (m)':>18}"
    lines = [head]
    for i, leg in enumerate(legs):
        m = leg.get("transition_strides")
        am, phim = ((f"{'-':>9}", f"{'free-form':>10}") if leg.get("kind") == "free-form"
                    else (f"{leg['Am']:>9.3f}", f"{leg['phim']:>10.2f}"))
        row = (f"{i + 1:>3} {am} {leg['Om']:>9.3f} {phim} "
               f"{leg['tp']:>7.4f} {leg['strides']:>7d} {(str(m) if m else '-'):>10}")
        if final_footholds is not None:
            row += f" {signed_pair(final_footholds[i], 3):>18}"
        lines.append(row)
    return lines


def leg_end_footholds(result: ScheduleResult) -> list[np.ndarray]:
    """The left foothold (m) at the end of each leg's last stride (NaN for legs not reached)."""
    out = []
    for i in range(len(result.schedule.legs)):
        idx = np.flatnonzero((result.stride_legs == i) & ~result.stride_transition)
        out.append(result.footholds[2 * (idx[-1] + 1)] if len(idx) else np.full(2, np.nan))
    return out


def schedule_summary(result: ScheduleResult) -> str:
    """A short human-readable summary: the legs, where each ends, the final foothold and time."""
    rob = result_robot(result)
    lines = [f"schedule: {len(result.schedule.legs)} legs, {result.strides} strides "
             f"({int(result.stride_transition.sum())} of them transition strides); robot "
             f"{rob.name} (F {rob.F:g} N, C {rob.C:g} N s/m)"]
    lines += legs_table(result.schedule.to_dicts(), leg_end_footholds(result))
    if not result.success:
        lines.append(f"FAILED: {result.message}")
    lines.append(f"final foothold {signed_pair(result.final_foothold, 3)} m after "
                 f"{result.time_s:.3f} s")
    return "\n".join(lines)


def schedule_csv(result: ScheduleResult) -> str:
    """The sampled trajectory as CSV text, one row per sample (SI units in the header)."""
    per = len(result.t) // max(1, 2 * result.strides)
    step = np.arange(len(result.t)) // max(per, 1)

    def lead(i: int) -> str:
        k = step[i] // 2
        return (f"{result.t[i]:.6f},{k + 1},{result.stride_legs[k] + 1},"
                f"{int(result.stride_transition[k])}")

    return trajectory_csv(result, result.arm_state(), step, "t_s,stride,leg,transition", lead)


def plan_title(plan: Plan) -> str:
    """A figure title: the status, time and final foothold."""
    return (f"plan: {plan.status}, {plan.time_s:.2f} s to the goal\nfinal foothold "
            f"{signed_pair(plan.final_foothold)} m (goal {signed_pair(plan.goal)} m, tol "
            f"{plan.tol * 100:g} cm)")


def plan_summary(plan: Plan) -> str:
    """The human summary of a plan: legs, where each ends, the time and the final foothold."""
    lines = [f"status: {plan.status}: {plan.message}"]
    if plan.schedule is not None and plan.simulation is not None:
        lines += legs_table(plan.schedule.to_dicts(), leg_end_footholds(plan.simulation))
        names = [f"waypoint {i + 1}" for i in range(len(plan.waypoints))] + ["goal"]
        lines.append("legs aim at: " + ", ".join(names[i] for i in plan.leg_targets))
    for i, (w, m) in enumerate(zip(plan.waypoints, plan.waypoint_miss)):
        lines.append(f"waypoint {i + 1} {signed_pair(w)} m: passed within {m:.3f} m")
    lines.append(f"final foothold {signed_pair(plan.final_foothold)} m, {plan.goal_miss:.3f} m "
                 f"from the goal {signed_pair(plan.goal)} m; time to goal {plan.time_s:.2f} s; "
                 f"planned in {plan.plan_time_s:.2f} s")
    if not plan.success:
        lines.append(f"closest point reached {signed_pair(plan.closest_point)} m")
    return "\n".join(lines)
