"""CLI commands of the robot side: ``gaitopt export`` and ``gaitopt controller``."""

from __future__ import annotations

import argparse
import math
import sys
from typing import TYPE_CHECKING

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt
from gaitopt.core.robot import load_robot

if TYPE_CHECKING:  # the annotation only: the closed loop is imported when it runs
    from gaitopt.sim.grab_failures import GrabFailures

from .options import (
    EXIT_FAILED,
    EXIT_OK,
    add_export_options,
    add_gait_options,
    add_robot_options,
    export_table,
    gait_from_args,
    report_stream,
    robot_from_args,
)


def cmd_export(args: argparse.Namespace) -> int:
    """``gaitopt export``: a gait's motor setpoint table for the real-time controller."""
    robot = robot_from_args(args)
    if args.schedule:
        from gaitopt.core.schedule import load_schedule

        if args.gait is not None or any(getattr(args, n) is not None
                                        for n in ("Am", "Om", "phim", "tp")):
            raise InputError("--schedule gives the gaits: drop --gait and the gait options")
        print(export_table(None, robot, args, args.output, schedule=load_schedule(args.schedule)),
              file=report_stream(True, args.output))
        return EXIT_OK
    gait, info = gait_from_args(args)
    print(export_table(gait, robot, args, args.output, gait_file=info),
          file=report_stream(True, args.output))
    return EXIT_OK


def cmd_controller(args: argparse.Namespace) -> int:
    """``gaitopt controller``: run the sbRIO-style loop on a table, closed with the model."""
    from gaitopt.core.fileio import check_output_path, write_atomic
    from gaitopt.sim.closedloop import run_closed_loop
    from gaitopt.views.report import dumps

    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force)
            if args.plot else None)
    robot = robot_from_args(args)
    plant = load_robot(args.plant_robot) if args.plant_robot else None
    steering, reference = None, None
    if args.steer or args.imu_noise_deg is not None:
        if not args.steer:
            raise InputError("--imu-noise-deg applies to --steer only")
        if args.ideal:
            raise InputError("--steer needs the motors' achieved motion: drop --ideal")
    failures = _grab_failures(args)
    if args.recover and args.ideal:
        raise InputError("--recover needs the motors' achieved motion: drop --ideal")
    if args.steer or failures is not None:
        from gaitopt.controller import load_table

        side = load_table(args.table, robot).sidecar  # validates the table and its sidecar
        grabs = 2 * side.strides  # two switches a stride
        if failures is not None and any(n > grabs for n in failures.nth):
            raise InputError(f"--fail-grab {max(failures.nth)}: the table has {grabs} grabs "
                             f"({side.strides} strides); give 1..{grabs}")
        if (args.recover or args.steer) and any(leg.get("kind") == "free-form"
                                                for leg in side.schedule or []):
            raise InputError("this table's schedule has free-form legs; steering and grab "
                             "recovery take sinusoidal gaits")
    if args.steer:
        from gaitopt.plan.steer import steering_for
        from gaitopt.sim.schedule import simulate_schedule

        steering = steering_for(side, robot)
        reference = simulate_schedule(steering.schedule, robot)
    recovery = None
    if args.recover:
        from gaitopt.plan.recovery import Recovery

        recovery = Recovery(robot, steering)
    sensors = None
    if args.steer:
        from gaitopt.sim.sensors import SensorModel

        sensors = SensorModel(**({} if args.imu_noise_deg is None
                                 else {"imu_sigma_deg": args.imu_noise_deg}))
    res = run_closed_loop(args.table, robot, ideal=args.ideal, backlash_deg=args.backlash_deg,
                          claw_delay_s=args.claw_delay, plant_robot=plant, on_switch=steering,
                          sensors=sensors, reference=reference, grab_failures=failures,
                          on_failed_grab=recovery)
    if plot is not None and len(res.t) > 1:
        from gaitopt.views.plotting import plot_closed_loop

        write_atomic(plot, lambda tmp: plot_closed_loop(res).savefig(tmp, dpi=120, format="png"))
    d = res.to_dict()
    if steering is not None:
        d["steering"] = steering.summary()
    plan_info = res.table_sidecar.plan if res.table_sidecar is not None else None
    if plan_info:
        d["goal_m"] = plan_info["goal_m"]
        d["goal_miss_m"] = math.hypot(*(np.array(d["final_foothold_m"]) - plan_info["goal_m"]))
    if recovery is not None and recovery.refused:
        d["grabs"]["not_recovered"] = recovery.refused
    d["outside_validated"] = res.gait.outside_validated(robot)
    d["extrapolated"] = bool(d["outside_validated"])
    if args.json:
        print(dumps(d), file=report_stream(res.success, plot))
    else:
        from gaitopt.views.report import controller_summary

        replan_ms = (1e3 * float(np.median(steering.log.replan_times_s))
                     if steering is not None and steering.log.replan_times_s else None)
        print(controller_summary(d, str(res.status), res.message, replan_ms),
              file=report_stream(res.success, plot))
    if not res.success:
        print(f"gaitopt controller: {res.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _grab_failures(args: argparse.Namespace) -> GrabFailures | None:
    """The :class:`gaitopt.sim.closedloop.GrabFailures` of the controller's options, or None."""
    nth = tuple(args.fail_grab or ())
    p = args.fail_grab_prob
    if any(n < 1 for n in nth):
        raise InputError(f"--fail-grab {min(nth)}: a grab number is a whole number >= 1")
    if not (math.isfinite(p) and 0 <= p <= 1):
        raise InputError(f"--fail-grab-prob {fmt(p)} must be a probability in [0, 1]")
    if not nth and p == 0:
        return None
    from gaitopt.sim.closedloop import GrabFailures

    return GrabFailures(nth=nth, prob=p, seed=args.fail_seed)


def register(sub: argparse._SubParsersAction) -> None:
    """Add the ``export`` and ``controller`` subcommands."""
    ex = sub.add_parser("export", help="write a gait's motor setpoint table (CSV + JSON)",
                        description="Write the motor setpoint table of a gait for the robot's "
                        "real-time controller: motor angles (rad) and encoder counts at the "
                        "controller rate, claw commands, from rest at the home pose through a "
                        "ramp into the gait; plus a JSON sidecar with the metadata.")
    add_gait_options(ex)
    ex.add_argument("--schedule", metavar="FILE.toml", help="export a schedule instead of one "
                    "gait: [[leg]] tables of Am, Om, phim (deg), tp (s) and strides (or gait = "
                    "a gait file of either family, free-form included), one table for all of "
                    "it with transition strides between the legs (the gait options "
                    "and --strides do not apply); at most 1000 legs and 10000 strides in all")
    add_export_options(ex)
    ex.add_argument("-o", "--output", required=True, metavar="FILE.csv",
                    help="table to write (its sidecar is FILE.json)")
    add_robot_options(ex)
    ex.set_defaults(func=cmd_export)

    co = sub.add_parser("controller", help="run the simulated sbRIO loop on a setpoint table",
                        description="Run the fixed-rate position loop (PID with feed-forward "
                        "per motor on encoder counts, saturated PWM voltage) on a setpoint "
                        "table, driving DC-motor models whose achieved arm motion drives the "
                        "hybrid climbing model; report the achieved climb and tracking.")
    co.add_argument("table", metavar="FILE.csv", help="setpoint table from 'gaitopt export'")
    co.add_argument("--ideal", action="store_true",
                    help="infinite-bandwidth motors: the achieved motion is the table's")
    co.add_argument("--backlash-deg", type=float, default=0.0, metavar="DEG",
                    help="sprawl backlash half-width, deg, >= 0 (the paper saw about 5; "
                    "default 0)")
    co.add_argument("--claw-delay", type=float, default=0.0, metavar="S",
                    help="claw servo delay, s, >= 0 and <= the claw overlap (default 0)")
    co.add_argument("--plant-robot", metavar="FILE", help="run the plant (the climbing body, "
                    "resistance, drive and motors) with another robot file than the "
                    "controller's --robot: model error (default: the same)")
    co.add_argument("--steer", action="store_true", help="stride-level steering for a plan's "
                    "table (gaitopt plan --export): after each stride estimate where the hand "
                    "grabbed (IMU body orientation, encoders, sprawl output sensor, through the "
                    "arm kinematics), compare with the plan and re-plan the rest with the gait "
                    "library, splicing the new setpoints in at the next stride")
    fg = co.add_argument_group("failed grabs")
    fg.add_argument("--fail-grab", type=int, action="append", metavar="N",
                    help="the N-th grab (1-based, 1..2 x strides) does not hold: its claws "
                    "close on nothing (repeat the option for several)")
    fg.add_argument("--fail-grab-prob", type=float, default=0.0, metavar="P",
                    help="every grab fails with probability P in [0, 1] (default 0)")
    fg.add_argument("--fail-seed", type=int, default=0, metavar="S",
                    help="seed of the --fail-grab-prob draws (default 0)")
    fg.add_argument("--recover", action="store_true",
                    help="recover from a failed grab: keep the holding hand closed, sense the "
                    "failure with the claw servo's position, bring the failed arm round again "
                    "and re-grab a stride later (then --steer re-plans the rest); without "
                    "it a failed grab makes the robot fall (exit 1)")
    co.add_argument("--imu-noise-deg", type=float, metavar="DEG", help="IMU orientation noise "
                    "per sample for --steer, deg (default 0.5; the estimate averages it over "
                    "the double support)")
    add_robot_options(co)
    co.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    co.add_argument("--plot", metavar="FILE.png", help="setpoint vs achieved motion and the "
                    "ideal vs achieved COM trajectory, as a PNG")
    co.add_argument("--force", action="store_true", help="overwrite an existing --plot file (a "
                    "device or FIFO such as /dev/null is written into without it)")
    co.set_defaults(func=cmd_controller)
