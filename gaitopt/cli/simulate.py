"""``gaitopt simulate``: forward-simulate one gait and report its climb."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import (
    check_output_path,
    fmt,
    output_group,
    write_atomic,
    write_text_atomic,
)

from .options import (
    EXIT_FAILED,
    EXIT_OK,
    add_gait_options,
    add_robot_options,
    gait_from_args,
    report_stream,
    robot_from_args,
)

#: Most stance phases one ``gaitopt simulate`` runs (about a second of work; the library
#: allows gaitopt.sim.sinusoid.MAX_STEPS).
MAX_STEPS = 10_000


def register(sub: Any) -> None:
    """Add the ``simulate`` subcommand."""
    sim = sub.add_parser("simulate", help="forward-simulate a gait",
                         description="Forward-simulate a gait (Am, Om, phim, tp) from rest "
                         "with the left hand attached at the origin and print its climbing "
                         "velocity.")
    add_gait_options(sim)
    sim.add_argument("--schedule", metavar="FILE.toml", help="simulate a schedule instead of "
                     "one gait: [[leg]] tables of Am, Om, phim (deg), tp (s) and strides (or "
                     "gait = a gait file of either family, free-form included), run in "
                     "sequence with transition strides between them (the gait options and "
                     "--steps do not apply); at most 1000 legs and 10000 strides in all")
    sim.add_argument("--steps", type=int, default=None, help=f"stance phases to simulate, "
                     f"1..{MAX_STEPS} (default 8; the steady velocity leaves the first stride "
                     "out)")
    sim.add_argument("--theta-b0", type=float, default=0.0, metavar="DEG",
                     help="initial body orientation, deg in (-90, 90), 0 = upright (default 0)")
    sim.add_argument("--method", choices=("rk4", "cvodes"), default="rk4",
                     help="integrator: compiled fixed-step RK4 (default) or CVODES rtol 1e-10")
    sim.add_argument("--claw-slip", action="store_true",
                     help="slipping grabs: a hand that meets the wall moving away from the body "
                     "along its arm faster than the claws' catch speed (m/s) slides back "
                     "before its hooks hold (the robot file's [claw]; the reported velocity "
                     "is then the slipping climb's, with the slide of every grab)")
    add_robot_options(sim)
    out = sim.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    out.add_argument("--plot", metavar="FILE.png", help="write the COM trajectory, footholds "
                     "and body poses as a PNG")
    out.add_argument("--csv", metavar="FILE.csv", help="write the sampled trajectory as CSV")
    out.add_argument("--force", action="store_true", help="overwrite existing --plot/--csv "
                     "files (a device or FIFO such as /dev/null or /dev/stdout is written into "
                     "without it)")
    sim.set_defaults(func=cmd_simulate)


def cmd_simulate(args: argparse.Namespace) -> int:
    """``gaitopt simulate``: forward-simulate one gait."""
    from gaitopt.sim.energetics import gait_energetics
    from gaitopt.sim.freeform import simulate_gait
    from gaitopt.views.report import dumps, sim_csv, sim_dict, sim_summary

    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force)
            if args.plot else None)
    csv = check_output_path(args.csv, "--csv", (".csv",), force=args.force) if args.csv else None
    if not math.isfinite(args.theta_b0):
        raise InputError(f"--theta-b0 = {fmt(args.theta_b0)} must be a finite angle in (-90, 90) "
                         "deg")
    if args.schedule:
        if args.claw_slip:
            raise InputError("--claw-slip applies to one gait, not to --schedule")
        if args.gait is not None or any(getattr(args, n) is not None
                                        for n in ("Am", "Om", "phim", "tp")):
            raise InputError("--schedule gives the gaits: drop --gait and the gait options")
        return _simulate_schedule(args, plot, csv)
    if args.steps is None:
        args.steps = 8
    if not 1 <= args.steps <= MAX_STEPS:
        raise InputError(f"--steps = {fmt(args.steps)} must be an integer in 1..{MAX_STEPS}")
    robot = robot_from_args(args)
    gait, info = gait_from_args(args)
    if not -90 < args.theta_b0 < 90:
        raise InputError(f"--theta-b0 = {fmt(args.theta_b0)} deg must be in (-90, 90) deg")
    result = simulate_gait(gait, robot, steps=args.steps, theta_b0=math.radians(args.theta_b0),
                           method=args.method, claw_slip=args.claw_slip)
    clean = (simulate_gait(gait, robot, steps=args.steps, theta_b0=math.radians(args.theta_b0),
                           method=args.method) if args.claw_slip and result.success else None)
    fig = gait_energetics(gait, robot) if result.success else None
    if result.success:
        with output_group():  # both files or neither (a device first: /dev/full fails early)
            if plot is not None:
                from gaitopt.views.plotting import plot_climb  # matplotlib: only for a figure

                write_atomic(plot, lambda tmp: plot_climb(result).savefig(tmp, dpi=130,
                                                                         format="png"))
            if csv is not None:
                write_text_atomic(csv, sim_csv(result))
    print(dumps(sim_dict(result, clean, fig, info)) if args.json
          else sim_summary(result, clean, fig), file=report_stream(result.success, plot, csv))
    if not result.success:
        print(f"gaitopt simulate: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _simulate_schedule(args: argparse.Namespace, plot, csv) -> int:
    """``gaitopt simulate --schedule FILE.toml``: several gaits in sequence."""
    from gaitopt.core.schedule import load_schedule
    from gaitopt.sim.schedule import simulate_schedule
    from gaitopt.views.report import dumps
    from gaitopt.views.schedule_report import schedule_csv, schedule_summary

    if args.steps is not None:
        raise InputError("--steps does not apply to --schedule (the legs give the strides)")
    if args.method != "rk4":
        raise InputError("--schedule runs the compiled RK4 strides; --method cvodes does not "
                         "apply")
    if not -90 < args.theta_b0 < 90:
        raise InputError(f"--theta-b0 = {fmt(args.theta_b0)} deg must be in (-90, 90) deg")
    robot = robot_from_args(args)
    schedule = load_schedule(args.schedule)
    result = simulate_schedule(schedule, robot, theta_b0=math.radians(args.theta_b0))
    if result.success:
        with output_group():
            if plot is not None:
                from gaitopt.views.path_plot import plot_path

                write_atomic(plot, lambda tmp: plot_path(result).savefig(tmp, dpi=130,
                                                                         format="png"))
            if csv is not None:
                write_text_atomic(csv, schedule_csv(result))
    print(dumps(result.to_dict()) if args.json else schedule_summary(result),
          file=report_stream(result.success, plot, csv))
    if not result.success:
        print(f"gaitopt simulate: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
