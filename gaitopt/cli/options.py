"""Options shared by several commands, and how they become library objects."""

from __future__ import annotations

import argparse
import math
import re
from typing import Any, NoReturn

from gaitopt.controller.sidecar import MAX_ROWS
from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, fmt
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.core.schedule import MAX_STRIDES

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3
#: Upper bounds of --F (N) and --C (N s/m): 200 times the paper robot's weight, and a damping
#: time m / C of 5 ns; beyond them even the CVODES reference integrator fails.
MAX_F, MAX_C = 1e4, 1e9

#: What each exit status of the ``gaitopt`` command means (``gaitopt --help`` and the
#: documentation's CLI reference are generated from this).
EXIT_CODES: dict[int, str] = {
    EXIT_OK: "success",
    EXIT_FAILED: "the simulation, solver or controller run failed (the message says where and "
                 "why), or an operating-system error",
    EXIT_INPUT: "bad input: one line on stderr naming the parameter and what is allowed; "
                "nothing is written; also an output that cannot be written (read-only folder, "
                "full disk: the path and the reason), the old file intact",
    EXIT_INFEASIBLE: "optimize only: the target cannot be reached within the bounds (the "
                     "output gives the closest achievable gait)",
    130: "interrupted (Ctrl-C)",
    141: "the output was piped into a reader that quit early (128 + SIGPIPE)",
}


#: What a negative number looks like on the command line, scientific notation included
#: (argparse's own test takes "-1e-3" for an option and "--to -1e-3 2" would fail).
NEGATIVE_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?$")


class Parser(argparse.ArgumentParser):
    """ArgumentParser whose errors are one line and exit status 2, and which reads negative
    numbers in scientific notation as values."""

    def __init__(self, *args: Any, **kwargs: Any) -> None:
        super().__init__(*args, **kwargs)
        self._negative_number_matcher = NEGATIVE_NUMBER

    def error(self, message: str) -> NoReturn:
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """Add the ``robot`` option group: ``--robot FILE``, ``--F`` (N) and ``--C`` (N s/m)."""
    g = p.add_argument_group("robot")
    g.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the paper's "
                   "robot, robot/ko2016.toml)")
    g.add_argument("--F", type=float, metavar="N", help="resultant Coulomb friction, N, "
                   "0..1e4 (default: the robot file's, 2.5 N)")
    g.add_argument("--C", type=float, metavar="N_S_PER_M", help="resultant viscous damping, "
                   "N s/m, 0..1e9 (default: the robot file's, 17.5 N s/m)")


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
                    help="actuation period (one stride), s, in the model's range 0.1..20 "
                    "(default 2)")


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The robot of ``--robot`` with the ``--F`` and ``--C`` overrides (InputError if bad)."""
    robot = load_robot(args.robot)
    changes = {}
    for name, unit, hi in (("F", "N", MAX_F), ("C", "N s/m", MAX_C)):
        v = getattr(args, name)
        if v is not None:
            if not (math.isfinite(v) and 0 <= v <= hi):
                raise InputError(f"--{name} = {fmt(v)} must be a number in 0..{hi:g} {unit}")
            changes[name] = float(v)
    return robot.replace(**changes) if changes else robot


def add_export_options(p: argparse.ArgumentParser, gait: bool = True,
                       title: str = "setpoint table") -> None:
    """Options shared by ``export``, ``optimize --export`` and ``plan --export``.

    ``gait`` False leaves out the options of a single gait's table (``--strides``,
    ``--no-hardware-check``), for tables that are made otherwise (a plan's).
    """
    g = p.add_argument_group(title)
    if gait:
        g.add_argument("--strides", type=int, default=None, metavar="K",
                       help=f"gait periods after the ramp, 1..{MAX_STRIDES} (default 4; a "
                       f"schedule's legs give their own); the table has at most {MAX_ROWS} "
                       "rows ((ramp + strides x tp) x rate)")
    g.add_argument("--rate", type=float, metavar="HZ",
                   help="controller rate, Hz, 10..100000 (default: the robot file's, 1000 Hz)")
    g.add_argument("--claw-overlap", type=float, metavar="S",
                   help="time both claws are closed at each switch, s (default: the robot "
                   "file's, 0.05 s)")
    if gait:
        g.add_argument("--no-hardware-check", action="store_true",
                       help="export even if the gait exceeds the robot's hardware limits "
                       "(motor voltage and current, claw engagement, claw closing time: "
                       "assumed values of the robot file); the motor speed limits always apply")
    g.add_argument("--force", action="store_true", help="overwrite existing files (the table, "
                   "its sidecar and --plot)")


def check_export_args(args: argparse.Namespace) -> None:
    """Check the table options of :func:`add_export_options` (InputError naming the flag)."""
    strides = getattr(args, "strides", None)
    if strides is not None and not 1 <= strides <= MAX_STRIDES:
        raise InputError(f"--strides = {fmt(strides)} must be an integer in 1..{MAX_STRIDES}")
    if args.rate is not None and not (math.isfinite(args.rate) and 10 <= args.rate <= 1e5):
        raise InputError(f"--rate = {fmt(args.rate)} Hz must be a number in [10, 100000] Hz")
    if args.claw_overlap is not None and not (math.isfinite(args.claw_overlap)
                                              and args.claw_overlap >= 0):
        raise InputError(f"--claw-overlap = {fmt(args.claw_overlap)} s must be a finite "
                         "number >= 0 s (and below tp/2)")


def export_table(gait, robot, args: argparse.Namespace, path: str, schedule=None) -> str:
    """Write the setpoint table of ``gait`` (or of ``schedule``, a
    :class:`gaitopt.core.schedule.Schedule`) to ``path`` (+ .json); returns a summary line."""
    from gaitopt.export import schedule_setpoints, setpoints, write_setpoints

    option = {"optimize": "--export"}.get(args.command, "-o")
    check_output_path(path, option, (".csv",), force=args.force)
    check_export_args(args)
    hardware = not getattr(args, "no_hardware_check", False)
    if schedule is not None:
        if args.strides is not None:
            raise InputError("--strides does not apply to a schedule (its legs give the "
                             "strides)")
        table = schedule_setpoints(schedule, robot, rate=args.rate,
                                   claw_overlap=args.claw_overlap, check_hardware=hardware)
    else:
        table = setpoints(gait, robot, strides=4 if args.strides is None else args.strides,
                          rate=args.rate, claw_overlap=args.claw_overlap,
                          check_hardware=hardware)
    out = write_setpoints(table, path, force=args.force)
    side = table.sidecar
    ramp = side.ramp
    pk = side.peak_motor_speed_rpm
    legs = side.legs
    line = (f"wrote {out} and {out.with_suffix('.json').name}: {side.rows} rows at "
            f"{side.rate_hz:g} Hz, ramp {ramp['total_s']:.3f} s (positioning "
            f"{ramp['position_s']:.3f} s + spin-up {ramp['spin_up_s']:.3f} s), then "
            f"{side.strides} strides{f' in {legs} legs' if legs > 1 else ''}; peak "
            f"motor speeds arm {pk['arm']:.0f} rpm, sprawl {pk['sprawl']:.0f} rpm")
    hw = side.hardware_check
    if isinstance(hw, dict):
        V, i = hw["peak_voltage_V"], hw["peak_current_A"]
        line += (f"; peak voltage {max(V.values()):.1f} V, current {max(i.values()):.2f} A")
    if side.extrapolated:
        line += "\nextrapolated: " + "; ".join(side.outside_validated)
    return line
