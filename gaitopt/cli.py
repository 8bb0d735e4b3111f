"""The ``gaitopt`` command line. Angles in degrees, times in seconds, the paper's names.

Exit status: 0 success, 1 the simulation or solver failed, 2 bad input (one line on stderr),
3 target unreachable (optimisation).
"""

from __future__ import annotations

import argparse
import importlib
import math
import os
import sys
from collections.abc import Sequence

from . import __version__
from .errors import InputError
from .fileio import check_output_path, write_atomic, write_text_atomic
from .gait import Gait
from .robot import RobotParams, load_robot

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3
#: Modules with a ``register(subparsers)`` function that adds their subcommands; each
#: subcommand sets ``func`` (args -> exit status) and raises InputError for bad input.
EXTRA_COMMANDS: tuple[str, ...] = ("gaitopt.robot_cli", "gaitopt.sweep_cli", "gaitopt.figures",
                                     "gaitopt.animate")


class _Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and exit status 2."""

    def error(self, message: str) -> None:  # type: ignore[override]
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """Add the ``robot`` option group: ``--robot FILE``, ``--F`` (N) and ``--C`` (N s/m)."""
    g = p.add_argument_group("robot")
    g.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the paper's "
                   "robot, robot/ko2016.toml)")
    g.add_argument("--F", type=float, metavar="N", help="resultant Coulomb friction, N "
                   "(default: the robot file's, 2.5 N)")
    g.add_argument("--C", type=float, metavar="N_S_PER_M", help="resultant viscous damping, "
                   "N s/m (default: the robot file's, 17.5 N s/m)")


def add_gait_options(p: argparse.ArgumentParser) -> None:
    """Add the ``gait`` option group: ``--Am``, ``--Om``, ``--phim`` (deg) and ``--tp`` (s)."""
    gg = p.add_argument_group("gait")
    gg.add_argument("--Am", type=float, default=0.0, metavar="DEG",
                    help="sprawl swing amplitude, deg, >= 0 (default 0)")
    gg.add_argument("--Om", type=float, default=-5.0, metavar="DEG",
                    help="sprawl offset, deg (default -5)")
    gg.add_argument("--phim", type=float, default=180.0, metavar="DEG",
                    help="phase between sprawl and arm length, deg (default 180)")
    gg.add_argument("--tp", type=float, default=2.0, metavar="S",
                    help="actuation period (one stride), s, > 0 (default 2)")


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The robot of ``--robot`` with the ``--F`` and ``--C`` overrides (InputError if bad)."""
    robot = load_robot(args.robot)
    changes = {}
    for name, unit in (("F", "N"), ("C", "N s/m")):
        v = getattr(args, name)
        if v is not None:
            if not (math.isfinite(v) and v >= 0):
                raise InputError(f"--{name} = {v} must be a finite number >= 0 ({unit})")
            changes[name] = float(v)
    return robot.replace(**changes) if changes else robot


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gaitopt`` command."""
    parser = _Parser(prog="gaitopt", description="Gait design for the two-arm dynamic climbing "
                     "robot of Ko et al. (2016).")
    parser.add_argument("--version", action="version", version=f"gaitopt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)

    sim = sub.add_parser("simulate", help="forward-simulate a gait",
                         description="Forward-simulate a gait (Am, Om, phim, tp) from rest with the "
                         "left hand attached at the origin and print its climbing velocity.")
    add_gait_options(sim)
    sim.add_argument("--steps", type=int, default=8, help="stance phases to simulate, >= 1 "
                     "(default 8; the steady velocity leaves the first stride out)")
    sim.add_argument("--theta-b0", type=float, default=0.0, metavar="DEG",
                     help="initial body orientation, deg in (-90, 90), 0 = upright (default 0)")
    sim.add_argument("--method", choices=("rk4", "cvodes"), default="rk4",
                     help="integrator: compiled fixed-step RK4 (default) or CVODES rtol 1e-10")
    add_robot_options(sim)
    out = sim.add_argument_group("output")
    out.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    out.add_argument("--plot", metavar="FILE.png", help="write the COM trajectory, footholds "
                     "and body poses as a PNG")
    out.add_argument("--csv", metavar="FILE.csv", help="write the sampled trajectory as CSV")
    sim.set_defaults(func=cmd_simulate)

    opt = sub.add_parser("optimize", help="optimise a periodic, stable gait for a heading",
                         description="Find the gait (Am, Om, phim, tp) whose periodic orbit "
                         "climbs on a desired heading, fastest or at a given speed, by multiple "
                         "shooting with IPOPT; the answer is verified by forward simulation.")
    tg = opt.add_argument_group("target (default: fastest straight up)")
    tg.add_argument("--heading", type=float, metavar="DEG",
                    help="climbing direction, deg: 90 = straight up, 0 = right, 180 = left "
                    "(default 90, or the problem file's)")
    tg.add_argument("--speed", type=float, metavar="M_S",
                    help="desired speed along the heading, m/s, > 0 (default: the fastest)")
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
                    "sweep, >= 1 (default 6)")
    add_robot_options(opt)
    oo = opt.add_argument_group("output")
    oo.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    oo.add_argument("--plot", metavar="FILE.png",
                    help="write the optimised gait's COM trajectory and footholds as a PNG")
    oo.add_argument("--export", metavar="FILE.csv", help="write the optimised gait's motor "
                    "setpoint table (and FILE.json) for the controller; only on success")
    from .robot_cli import add_export_options

    add_export_options(opt)
    opt.set_defaults(func=cmd_optimize)
    for modname in EXTRA_COMMANDS:  # each module adds its own subcommand(s)
        importlib.import_module(modname).register(sub)
    return parser


def _problem_from_args(args: argparse.Namespace):
    from .problem import Problem, load_problem, problem_from_target

    over: dict = {}
    for flag, key in (("swing_weight", "swing_weight"), ("motor_weight", "motor_speed_weight"),
                      ("starts", "starts")):
        v = getattr(args, flag)
        if v is not None:
            over[key] = v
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
    from .optimize import FAILED, INFEASIBLE, optimize
    from .progress import terminal_progress
    from .plotting import plot_climb
    from .report import dumps, opt_summary
    from .simulation import simulate

    plot = check_output_path(args.plot, "--plot", (".png",)) if args.plot else None
    if args.export:
        check_output_path(args.export, "--export", (".csv",), force=args.force)
    robot = robot_from_args(args)
    problem = _problem_from_args(args)
    sol = optimize(problem, robot, progress=terminal_progress)
    if sol.gait is not None and plot is not None and sol.status != FAILED:
        res = simulate(sol.gait, robot, steps=8)
        title = (f"{'optimised' if sol.success else 'closest reachable'} gait for "
                 f"{problem.target_text}")
        write_atomic(plot, lambda tmp: plot_climb(res, title=title + "\n" + _gait_line(sol))
                     .savefig(tmp, dpi=130, format="png"))
    exported = None
    if args.export and sol.success:
        from .robot_cli import export_table

        exported = export_table(sol.gait, robot, args, args.export)
    if args.json:
        d = sol.to_dict()
        d["export"] = exported
        print(dumps(d))
    else:
        print(opt_summary(sol) + (f"\n{exported}" if exported else ""))
    if sol.status == INFEASIBLE:
        print(f"gaitopt optimize: infeasible: {sol.message}", file=sys.stderr)
        return EXIT_INFEASIBLE
    if sol.status == FAILED:
        print(f"gaitopt optimize: failed: {sol.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def _gait_line(sol) -> str:
    from .report import signed_pair

    gd = sol.gait.degrees()
    return (f"Am {gd['Am']:.2f}°, Om {gd['Om']:.2f}°, φm {gd['phim']:.1f}°, tp {gd['tp']:.3f} s; "
            f"orbit v = {signed_pair(sol.velocity)} m/s")


def cmd_simulate(args: argparse.Namespace) -> int:
    """``gaitopt simulate``: forward-simulate one gait."""
    from .plotting import plot_climb
    from .report import dumps, sim_csv, sim_dict, sim_summary
    from .simulation import simulate

    plot = check_output_path(args.plot, "--plot", (".png",)) if args.plot else None
    csv = check_output_path(args.csv, "--csv", (".csv",)) if args.csv else None
    if not math.isfinite(args.theta_b0):
        raise InputError(f"--theta-b0 = {args.theta_b0} must be a finite angle in (-90, 90) deg")
    if args.steps < 1:
        raise InputError(f"--steps = {args.steps} must be an integer >= 1")
    robot = robot_from_args(args)
    gait = Gait.from_degrees(args.Am, args.Om, args.phim, args.tp)
    if not -90 < args.theta_b0 < 90:
        raise InputError(f"--theta-b0 = {args.theta_b0} deg must be in (-90, 90) deg")
    result = simulate(gait, robot, steps=args.steps, theta_b0=math.radians(args.theta_b0),
                      method=args.method)
    if result.success:
        if plot is not None:
            write_atomic(plot, lambda tmp: plot_climb(result).savefig(tmp, dpi=130, format="png"))
        if csv is not None:
            write_text_atomic(csv, sim_csv(result))
    print(dumps(sim_dict(result)) if args.json else sim_summary(result))
    if not result.success:
        print(f"gaitopt simulate: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gaitopt`` console script; returns the exit status."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except InputError as exc:
        print(f"gaitopt {args.command}: error: {exc}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # output piped into a reader that quit early (e.g. `| head`)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the interpreter's final flush stays quiet
        return 141  # 128 + SIGPIPE, as a shell reports it


if __name__ == "__main__":
    sys.exit(main())
