"""``gaitopt plan``: a schedule of gaits that climbs through waypoints to a goal."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, fmt, output_group, write_atomic

from .options import (
    EXIT_FAILED,
    EXIT_INFEASIBLE,
    EXIT_OK,
    add_export_options,
    add_robot_options,
    check_export_args,
    report_stream,
    robot_from_args,
    write_table,
)


def register(sub: Any) -> None:
    """Add the ``plan`` subcommand."""
    from gaitopt.plan.planner import MAX_WAYPOINTS

    p = sub.add_parser(
        "plan", help="plan a climb to a goal through waypoints (a schedule of gaits)",
        description="Plan a climb on the wall (x right, y up, m; origin at the first "
        "left-hand foothold): a schedule of gaits and stride counts whose simulated path, "
        "transition strides included, passes within --tol of every waypoint and whose last "
        "stride's left foothold ends within --tol of the goal; each leg on the fastest "
        "feasible gait for its heading (from the gait library, computed once per robot file "
        "and cached). Exit 3 when the goal cannot be reached within the robot's limits or "
        "--max-time, with the closest point reached.")
    p.add_argument("--to", type=float, nargs=2, required=True, metavar=("X", "Y"),
                   help="the goal, m")
    p.add_argument("--via", type=float, nargs="+", action="append", metavar="X Y",
                   help="waypoints in order, m: pairs 'X1 Y1 X2 Y2 ...' (or --via repeated); "
                   f"at most {MAX_WAYPOINTS} waypoints")
    p.add_argument("--tol", type=float, default=0.05, metavar="M",
                   help="tolerance at every waypoint and at the goal, m (default 0.05)")
    p.add_argument("--max-time", type=float, metavar="S",
                   help="time limit for the whole climb, s (default: none)")
    add_robot_options(p)
    lg = p.add_argument_group("gait library")
    lg.add_argument("--heading-step", type=float, default=15.0, metavar="DEG",
                    help="heading grid of the library, deg (a divisor of 360 in 5..90; "
                    "default 15)")
    out = p.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    out.add_argument("--plot", metavar="FILE.png", help="the planned path on the wall with "
                     "its footholds, waypoints and goal, as a PNG")
    out.add_argument("--export", metavar="FILE.csv", help="write the plan's setpoint table "
                     "(one table, transitions included, and FILE.json); only on success")
    add_export_options(p, gait=False, title="setpoint table (with --export)")
    p.set_defaults(func=cmd_plan)


def waypoints(raw: list[list[float]] | None) -> list[tuple[float, float]]:
    """The ``--via`` values as (x, y) pairs (InputError for an odd count)."""
    from gaitopt.plan.planner import MAX_WAYPOINTS

    flat = [v for group in (raw or []) for v in group]
    if len(flat) % 2:
        raise InputError(f"--via needs pairs of numbers X Y (m), got {len(flat)} numbers")
    if len(flat) // 2 > MAX_WAYPOINTS:
        raise InputError(f"--via: {len(flat) // 2} waypoints; a plan takes at most "
                         f"{MAX_WAYPOINTS}")
    return [(flat[i], flat[i + 1]) for i in range(0, len(flat), 2)]


def library_headings(step: float) -> tuple[float, ...]:
    """The library's heading grid for ``--heading-step`` (deg)."""
    if not (math.isfinite(step) and 5 <= step <= 90 and abs(360 / step - round(360 / step)) < 1e-9):
        raise InputError(f"--heading-step = {fmt(step)} deg must divide 360 and lie in 5..90 deg")
    n = int(round(360 / step))
    return tuple(-180.0 + i * step for i in range(n))


def cmd_plan(args: argparse.Namespace) -> int:
    """``gaitopt plan``: a schedule of gaits through waypoints to a goal."""
    from gaitopt.core.progress import terminal_progress
    from gaitopt.core.results import Status
    from gaitopt.plan.library import GaitLibrary
    from gaitopt.plan.planner import check_point, plan_path
    from gaitopt.views.report import dumps
    from gaitopt.views.schedule_report import plan_summary, plan_title

    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force)
            if args.plot else None)
    if args.export:
        check_output_path(args.export, "--export", (".csv",), force=args.force)
        check_export_args(args)
    goal = check_point("--to", args.to)
    via = [check_point(f"--via point {i + 1}", w) for i, w in enumerate(waypoints(args.via))]
    if not (math.isfinite(args.tol) and 0.001 <= args.tol <= 1.0):
        raise InputError(f"--tol = {fmt(args.tol)} m must be in [0.001, 1] m")
    if args.max_time is not None and not (math.isfinite(args.max_time) and args.max_time > 0):
        raise InputError(f"--max-time = {fmt(args.max_time)} s must be a finite number > 0 s")
    headings = library_headings(args.heading_step)
    robot = robot_from_args(args)
    library = GaitLibrary(robot, headings_deg=headings, progress=terminal_progress)
    plan = plan_path(goal, via, tol=args.tol, max_time=args.max_time, robot=robot,
                     library=library)
    exported = None
    with output_group():  # the plot and the table (and its sidecar), or none of them
        sim = plan.simulation
        if plot is not None and sim is not None:
            from gaitopt.views.path_plot import plot_path

            write_atomic(plot, lambda tmp: plot_path(
                sim, waypoints=via, goal=goal, tol=args.tol,
                title=plan_title(plan)).savefig(tmp, dpi=130, format="png"))
        if args.export and plan.success and plan.schedule is not None:
            from gaitopt.plan.steer import plan_table

            table = plan_table(plan, robot, library, rate=args.rate,
                               claw_overlap=args.claw_overlap)
            wrote = write_table(table, args.export, force=args.force)
            side = table.sidecar
            exported = (f"{wrote}: {side.rows} rows at {side.rate_hz:g} Hz, {side.strides} "
                        f"strides in {side.legs} legs (the sidecar carries the plan for "
                        "'gaitopt controller --steer')")
    report = report_stream(True, plot, args.export if exported else None)
    if args.json:
        d = plan.to_dict()
        d["export"] = exported
        print(dumps(d), file=report)
    else:
        print(plan_summary(plan) + (f"\n{exported}" if exported else ""), file=report)
    if plan.status == Status.INFEASIBLE:
        print(f"gaitopt plan: infeasible: {plan.message}", file=sys.stderr)
        return EXIT_INFEASIBLE
    if plan.status == Status.FAILED:
        print(f"gaitopt plan: failed: {plan.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
