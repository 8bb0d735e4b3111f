"""``gaitopt optimize``: a periodic, verified gait for a heading and speed."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, fmt, output_group, write_atomic
from gaitopt.core.freeform import K_MAX
from gaitopt.core.problem import MAX_STARTS
from gaitopt.optim.profile_options import DEFAULT_CRANK_RATE_MIN, OBJECTIVES

from .options import (
    EXIT_FAILED,
    EXIT_INFEASIBLE,
    EXIT_OK,
    add_export_options,
    add_robot_options,
    export_table,
    report_stream,
    robot_from_args,
)


def register(sub: Any) -> None:
    """Add the ``optimize`` subcommand."""
    opt = sub.add_parser("optimize", help="optimise a periodic, stable gait for a heading",
                         description="Find the gait (Am, Om, phim, tp) whose periodic orbit "
                         "climbs on a desired heading, fastest or at a given speed, by multiple "
                         "shooting with IPOPT; the answer is verified by forward simulation.")
    tg = opt.add_argument_group("target (default: fastest straight up)")
    tg.add_argument("--heading", type=float, metavar="DEG",
                    help="climbing direction, deg: 90 = straight up, 0 = right, 180 = left "
                    "(default 90, or the problem file's)")
    tg.add_argument("--speed", type=float, metavar="M_S",
                    help="desired speed along the heading, m/s, > 0 and below the robot's "
                    "reach (a hand's reach per step over tp_min / 2; default: the fastest)")
    tg.add_argument("--velocity", type=float, nargs=2, metavar=("VX", "VY"),
                    help="desired velocity vector, m/s (instead of --heading/--speed)")
    tg.add_argument("--problem", metavar="FILE.toml", help="problem file (target, bounds, "
                    "weights, solver settings); the flags above override its target")
    og = opt.add_argument_group("regularisation and solver")
    og.add_argument("--swing-weight", type=float, metavar="W",
                    help="weight on (Am / 10 deg)^2 against speed in units of 0.1 m/s, >= 0: "
                    "prefer a gentler sprawl swing")
    og.add_argument("--motor-weight", type=float, metavar="W",
                    help="weight on the squared peak motor speeds over their limits, >= 0")
    og.add_argument("--starts", type=int, metavar="N", help="IPOPT starts seeded from a coarse "
                    f"sweep, 1..{MAX_STARTS} (default 6)")
    lg = opt.add_argument_group("limits (default: the robot file's, all of them)")
    lg.add_argument("--within-validated", action="store_true", default=None,
                    help="keep tp, Am and Om inside the robot file's [validated] ranges (where "
                    "the model was checked against the robot)")
    lg.add_argument("--no-hardware-limits", action="store_true", default=None,
                    help="drop the hardware limits (motor voltage <= voltage_margin x supply "
                    "and current <= the peak and RMS ratings along the orbit, claw engagement, "
                    "claw closing time): kinematic bounds and motor speeds only")
    rg = opt.add_argument_group("robust gaits (one gait for several model scenarios)")
    rg.add_argument("--robust", metavar="NAME=LO:HI,...",
                    help="factors on robot-file values, e.g. F=0.7:1.3,C=0.7:1.3 (the box's "
                    "corners and centre are the scenarios; names: the model's physical "
                    "parameters m, Rg, a, alpha, ln, l1, l2, g, F, C, eps): maximise the "
                    "worst-case speed along the heading with every scenario's heading within "
                    "--heading-tol and a stable orbit in each; or a [robust] table in --problem")
    rg.add_argument("--heading-tol", type=float, metavar="DEG",
                    help="robust gaits: largest heading error of any scenario, deg, in (0, 90) "
                    "(default 3, or the problem file's)")
    fg = opt.add_argument_group("objective and gait family (default: the fastest sinusoid)")
    fg.add_argument("--objective", choices=OBJECTIVES, default="speed",
                    help="speed: the fastest gait on the heading (or, with --speed, that speed); "
                    "energy: the least electrical energy per metre along the heading at "
                    "--speed (sum over the motors of max(V i, 0) over the stride); wall-force: "
                    "the least peak force of the wall on the attached hand (N) at --speed; "
                    "every hardware limit holds for all three (default speed)")
    fg.add_argument("--free-form", action="store_true",
                    help="optimise the motors' profiles themselves: the sprawl and the crank "
                    "rate as K harmonics over the stride, warm-started from the best sinusoid "
                    "(never worse), verified by simulation and Floquet multipliers")
    fg.add_argument("--harmonics", type=int, default=None, metavar="K",
                    help=f"harmonics of a free-form profile, 1..{K_MAX} (default 4)")
    fg.add_argument("--regen", action="store_true",
                    help="energy: count a motor's negative power (driven by its load) as "
                    "recovered instead of lost")
    fg.add_argument("--min-crank-rate", type=float, default=None, metavar="R",
                    help="free-form: the crank's slowest rate as a multiple of its mean, in "
                    f"[0, 1) (default {DEFAULT_CRANK_RATE_MIN:g}; 0 lets it stop, never reverse)")
    add_robot_options(opt)
    oo = opt.add_argument_group("output")
    oo.add_argument("-o", "--output", metavar="GAIT.toml",
                    help="write the gait file (kind = \"sinusoid\" or \"free-form\"; read it "
                    "with --gait); only on success")
    oo.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    oo.add_argument("--plot", metavar="FILE.png",
                    help="write the optimised gait's COM trajectory and footholds as a PNG")
    oo.add_argument("--export", metavar="FILE.csv", help="write the optimised gait's motor "
                    "setpoint table (and FILE.json) for the controller; only on success")
    oo.add_argument("--closed-loop", action="store_true",
                    help="final check: export the gait in memory and run the robot's position "
                    "loop on it with the motor models and the climbing model; report the "
                    "achieved velocity against the orbit's, peak voltage and current against "
                    "the planned ones, and the tracking errors")
    add_export_options(opt)
    opt.set_defaults(func=cmd_optimize)


def _problem_from_args(args: argparse.Namespace):
    from gaitopt.core.problem import Problem, load_problem, problem_from_target

    check_flags(args)
    over: dict = {}
    for flag, key in (("swing_weight", "swing_weight"), ("motor_weight", "motor_speed_weight"),
                      ("starts", "starts"), ("within_validated", "within_validated")):
        v = getattr(args, flag)
        if v is not None:
            over[key] = v
    if args.no_hardware_limits:
        over["hardware_limits"] = False
    if args.robust is not None:
        from gaitopt.core.problem import parse_robust

        over["robust"] = parse_robust(args.robust)
    if args.heading_tol is not None:
        if not (math.isfinite(args.heading_tol) and 0 < args.heading_tol < 90):
            raise InputError(f"--heading-tol = {args.heading_tol:g} deg must be in (0, 90) deg")
        over["heading_tol_deg"] = args.heading_tol
    if args.velocity is not None and (args.heading is not None or args.speed is not None):
        raise InputError("--velocity cannot be combined with --heading or --speed")
    for name, unit in (("heading", "deg"), ("speed", "m/s")):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            raise InputError(f"--{name} must be a finite number ({unit}), got {v}")
    if args.speed is not None and args.speed <= 0:
        raise InputError(f"--speed = {args.speed:g} m/s must be > 0 m/s")
    base = load_problem(args.problem) if args.problem else Problem()
    fields = {k: getattr(base, k) for k in base.__dataclass_fields__}
    fields.update(over)
    if args.velocity is not None:
        fields.pop("heading_deg"), fields.pop("speed")
        return problem_from_target(velocity=tuple(args.velocity), **fields)
    if args.heading is not None:
        fields["heading_deg"] = args.heading
        if args.speed is None and not args.problem:
            fields["speed"] = None
    if args.speed is not None:
        fields["speed"] = args.speed
    return Problem(**fields)


def cmd_optimize(args: argparse.Namespace) -> int:
    """``gaitopt optimize``: a periodic, verified gait for a heading and speed."""
    from gaitopt.core.progress import terminal_progress
    from gaitopt.optim.optimizer import FAILED, INFEASIBLE, optimize
    from gaitopt.views.report import dumps, opt_summary

    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force)
            if args.plot else None)
    if args.export:
        check_output_path(args.export, "--export", (".csv",), force=args.force)
    gait_out = (check_output_path(args.output, "-o", (".toml",), force=args.force)
                if args.output else None)
    robot = robot_from_args(args)
    problem = _problem_from_args(args)
    check_reachable(problem, robot, args)
    profile = _profile_options(args, problem)
    if profile is None:  # the sinusoidal gait optimiser, as always
        sol = optimize(problem, robot, progress=terminal_progress)
    else:
        from gaitopt.optim.profiles import optimize_gait

        sol = optimize_gait(problem, robot, progress=terminal_progress, **profile)
    written = None
    exported = None
    with output_group():  # the plot, the gait file and the table, or none of them
        if sol.gait is not None and plot is not None and sol.status != FAILED:
            from gaitopt.sim.freeform import simulate_gait
            from gaitopt.views.plotting import plot_climb  # matplotlib: only for a figure

            res = simulate_gait(sol.gait, robot, steps=8)
            title = (f"{'optimised' if sol.success else 'closest reachable'} gait for "
                     f"{problem.target_text}")
            write_atomic(plot, lambda tmp: plot_climb(res, title=title + "\n" + _gait_line(sol))
                         .savefig(tmp, dpi=130, format="png"))
        if gait_out is not None and sol.success and sol.gait is not None:
            from gaitopt.core.gaitfile import write_gait

            write_gait(gait_out, sol.gait, _solution_info(sol, robot), force=args.force)
            written = f"wrote {gait_out}: the {sol.gait.kind} gait (read it with --gait)"
        if args.export and sol.success:
            exported = export_table(sol.gait, robot, args, args.export)
    check = None
    if args.closed_loop and sol.gait is not None and sol.status != FAILED:
        from gaitopt.optim.check import closed_loop_check

        check = closed_loop_check(sol.gait, robot, sol.velocity, sol.peak_voltage_V,
                                  sol.peak_current_A, check_hardware=False)
    report = report_stream(True, plot, args.export if exported else None)
    if args.json:
        d = sol.to_dict()
        d["export"] = exported
        d["gait_file"] = str(gait_out) if written else None
        if args.closed_loop:
            d["closed_loop"] = check.to_dict() if check is not None else None
        print(dumps(d), file=report)
    else:
        robust = f"\n{sol.robust_text()}" if hasattr(sol, "robust_text") else ""
        print(opt_summary(sol) + robust + (f"\n{written}" if written else "")
              + (f"\n{exported}" if exported else "")
              + (f"\n{check.text()}" if check is not None else ""), file=report)
    if check is not None and not check.success:
        print(f"gaitopt optimize: closed loop: {check.message}", file=sys.stderr)
        return EXIT_FAILED
    if sol.status == INFEASIBLE:
        print(f"gaitopt optimize: infeasible: {sol.message}", file=sys.stderr)
        return EXIT_INFEASIBLE
    if sol.status == FAILED:
        print(f"gaitopt optimize: failed: {sol.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _profile_options(args: argparse.Namespace, problem) -> dict | None:
    """The free-form and objective options as :func:`gaitopt.optim.profiles.optimize_gait`'s
    keywords, or None for the sinusoidal speed optimiser (checked, naming the flags)."""
    from gaitopt.optim.profile_options import check_crank_rate, check_harmonics, check_objective

    if not args.free_form:
        for flag, v in (("--harmonics", args.harmonics), ("--min-crank-rate",
                                                          args.min_crank_rate)):
            if v is not None:
                raise InputError(f"{flag} applies to --free-form gaits")
    if args.regen and args.objective != "energy":
        raise InputError("--regen applies to --objective energy")
    if args.objective == "speed" and not args.free_form:
        return None
    if problem.robust:
        raise InputError("--robust takes the sinusoidal speed objective: drop --free-form and "
                         "--objective")
    check_objective(args.objective, problem)
    return {"objective": args.objective, "free_form": args.free_form,
            "harmonics": check_harmonics(4 if args.harmonics is None else args.harmonics),
            "regen": args.regen,
            "crank_rate_min": check_crank_rate(DEFAULT_CRANK_RATE_MIN
                                               if args.min_crank_rate is None
                                               else args.min_crank_rate)}


def _solution_info(sol, robot) -> dict:
    """The gait file's informational [solution] table."""
    fig = sol.figures() if hasattr(sol, "figures") else None
    return {"objective": sol.objective, "heading_deg": sol.problem.heading_deg,
            "target_speed_m_s": sol.problem.speed, "speed_m_s": sol.speed,
            "velocity_m_s": [float(v) for v in sol.velocity],
            "energy_per_m_J": None if fig is None else fig.energy_per_m_J,
            "cost_of_transport": None if fig is None else fig.cost_of_transport,
            "peak_wall_force_N": None if fig is None else fig.peak_wall_force_N,
            "stable": bool(sol.stable), "robot_file": robot.source, "robot_sha256": robot.sha256}


def _gait_line(sol) -> str:
    from gaitopt.views.report import signed_pair

    if sol.gait.kind == "free-form":
        return (f"{sol.gait.label()}\norbit v = {signed_pair(sol.velocity)} m/s")
    gd = sol.gait.degrees()
    line = (f"Am {gd['Am']:.2f}°, Om {gd['Om']:.2f}°, φm {gd['phim']:.1f}°, tp {gd['tp']:.3f} s; "
            f"orbit v = {signed_pair(sol.velocity)} m/s")
    if sol.active_constraints:
        line += "\nlimited by: " + ", ".join(f"{a.label} {a.bound:.3g} {a.unit}"
                                              for a in sol.active_constraints[:2])
    return line


def check_flags(args: argparse.Namespace) -> None:
    """The target and solver flags, checked under the names the user typed.

    Raises
    ------
    InputError
        ``--velocity``, ``--heading``, ``--speed``, ``--starts``, ``--swing-weight`` or
        ``--motor-weight`` out of range.
    """
    if args.velocity is not None and not all(math.isfinite(v) for v in args.velocity):
        raise InputError("--velocity VX VY must be two finite numbers (m/s), got "
                         + " ".join(fmt(v) for v in args.velocity))
    if args.velocity is not None and math.hypot(*args.velocity) == 0:
        raise InputError("--velocity must not be zero (m/s)")
    if args.starts is not None and not 1 <= args.starts <= MAX_STARTS:
        raise InputError(f"--starts = {fmt(args.starts)} must be an integer in 1..{MAX_STARTS}")
    for flag in ("swing_weight", "motor_weight"):
        v = getattr(args, flag)
        if v is not None and not (math.isfinite(v) and v >= 0):
            raise InputError(f"--{flag.replace('_', '-')} = {fmt(v)} must be a finite number "
                             ">= 0")


def speed_bound(robot: Any) -> float:
    """An upper bound on any climbing speed of the robot, m/s.

    Each step moves the foothold from one hand to the other, at most the shoulder distance
    2 a cos(alpha) plus two fully extended arms 2 (ln + l1 + l2) (eqs. 1 and 14), in half a
    period, which is at least limits.tp_min / 2.
    """
    reach = 2 * robot.a * math.cos(robot.alpha) + 2 * (robot.ln + robot.l1 + robot.l2)
    return reach / (robot.tp_min / 2)


def check_reachable(problem: Any, robot: Any, args: argparse.Namespace) -> None:
    """Refuse a target speed no gait of the robot can reach, before any solver is built.

    Raises
    ------
    InputError
        Naming ``--velocity``, ``--speed`` or the problem file's ``target.speed``.
    """
    if problem.speed is None:
        return
    bound = speed_bound(robot)
    if problem.speed > bound:
        name = ("--velocity" if args.velocity is not None else "--speed"
                if args.speed is not None else f"problem file {args.problem}: target speed")
        raise InputError(f"{name}: {fmt(problem.speed)} m/s is outside any physical speed of "
                         f"the robot (at most {fmt(bound)} m/s: a hand's reach per step over "
                         f"limits.tp_min / 2 = {fmt(robot.tp_min / 2)} s of {robot.source})")
