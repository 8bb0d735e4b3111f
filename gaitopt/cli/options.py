"""Options shared by several commands, and how they become library objects."""

from __future__ import annotations

import argparse
import math
import re
import sys
from pathlib import Path
from typing import Any, NoReturn

from gaitopt.controller.sidecar import MAX_ROWS
from gaitopt.core.errors import InputError
from gaitopt.core.fileio import (
    check_output_path,
    fmt,
    is_device,
    is_stdout,
    output_group,
)
from gaitopt.core.robot import RobotParams, load_robot, physical_range, resistance_problem
from gaitopt.core.schedule import MAX_STRIDES

EXIT_OK, EXIT_FAILED, EXIT_INPUT, EXIT_INFEASIBLE = 0, 1, 2, 3
#: Upper bounds of --F (N) and --C (N s/m): the robot file's physical ranges of
#: resistance.F and resistance.C (200 times the paper robot's weight, and a damping time m / C
#: of 5 ns; beyond them even the CVODES reference integrator fails), which the sweep's grid
#: values meet too.
MAX_F, MAX_C = physical_range("resistance", "F")[1], physical_range("resistance", "C")[1]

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
        # a value quoted back (invalid int value: '1000...') is cut to 40 characters
        message = re.sub(r"'([^']{41,})'", lambda m: repr(m.group(1)[:37] + "..."), message)
        self.exit(EXIT_INPUT, f"{self.prog}: error: {message}\n")


def report_stream(written: bool, *outputs: str | Path | None) -> Any:
    """Where a command prints its report: stderr when it has ``written`` its outputs and one of
    them is the standard output (``--csv /dev/stdout``: the data stays clean for a pipe),
    else stdout (a failed command wrote nothing and keeps stderr to its one line)."""
    return sys.stderr if written and any(is_stdout(o) for o in outputs) else sys.stdout


def add_robot_options(p: argparse.ArgumentParser) -> None:
    """Add the ``robot`` option group: ``--robot FILE``, ``--F`` (N) and ``--C`` (N s/m)."""
    g = p.add_argument_group("robot")
    g.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the paper's "
                   "robot, robot/ko2016.toml)")
    g.add_argument("--F", type=float, metavar="N", help="resultant Coulomb friction, N, "
                   f"0..{MAX_F:g} (default: the robot file's, 2.5 N)")
    g.add_argument("--C", type=float, metavar="N_S_PER_M", help="resultant viscous damping, "
                   f"N s/m, 0..{MAX_C:g} (default: the robot file's, 17.5 N s/m)")


#: The gait options' defaults (deg, deg, deg, s): the paper's vertical gait at tp = 2 s.
GAIT_DEFAULTS = {"Am": 0.0, "Om": -5.0, "phim": 180.0, "tp": 2.0}


def add_gait_options(p: argparse.ArgumentParser, gait_file: bool = True) -> None:
    """Add the ``gait`` option group: ``--Am``, ``--Om``, ``--phim`` (deg), ``--tp`` (s) and,
    with ``gait_file``, ``--gait FILE.toml`` (a gait file of either family instead)."""
    gg = p.add_argument_group("gait")
    gg.add_argument("--Am", type=float, default=None, metavar="DEG",
                    help="sprawl swing amplitude, deg, >= 0 (default 0)")
    gg.add_argument("--Om", type=float, default=None, metavar="DEG",
                    help="sprawl offset, deg (default -5)")
    gg.add_argument("--phim", type=float, default=None, metavar="DEG",
                    help="phase between sprawl and arm length, deg (default 180)")
    gg.add_argument("--tp", type=float, default=None, metavar="S",
                    help="actuation period (one stride), s, in the model's range 0.1..20 "
                    "(default 2)")
    if gait_file:
        gg.add_argument("--gait", metavar="GAIT.toml",
                        help="gait file (kind = \"sinusoid\" or \"free-form\", as written by "
                        "'gaitopt optimize -o'): the gait instead of --Am --Om --phim --tp")


def gait_from_args(args: argparse.Namespace, free_form: bool = True) -> tuple[Any, Any]:
    """The gait of the gait options: ``--gait FILE`` or ``--Am --Om --phim --tp`` (their
    defaults filled in). Returns (gait, gait file info or None).

    Raises
    ------
    InputError
        ``--gait`` with a gait flag, a bad gait file, or a free-form gait file where
        ``free_form`` is False (the command takes sinusoidal gaits only).
    """
    from gaitopt.core.gait import Gait

    given = [n for n in GAIT_DEFAULTS if getattr(args, n, None) is not None]
    path = getattr(args, "gait", None)
    if path is not None:
        if given:
            raise InputError("--gait gives the whole gait: drop "
                             + ", ".join(f"--{n}" for n in given))
        from gaitopt.core.gaitfile import load_gait

        gait, info = load_gait(path)
        if not free_form and gait.kind != "sinusoid":
            raise InputError(f"--gait {path}: this command takes a sinusoidal gait "
                             f"(kind = \"sinusoid\"), the file is kind = \"{gait.kind}\"")
        return gait, info
    vals: dict[str, float] = {
        n: (float(getattr(args, n)) if getattr(args, n, None) is not None else d)
        for n, d in GAIT_DEFAULTS.items()}
    return Gait.from_degrees(vals["Am"], vals["Om"], vals["phim"], vals["tp"]), None


def robot_from_args(args: argparse.Namespace) -> RobotParams:
    """The robot of ``--robot`` with the ``--F`` and ``--C`` overrides (InputError if bad)."""
    robot = load_robot(args.robot)
    changes = {}
    for name in ("F", "C"):
        v = getattr(args, name)
        if v is not None:
            problem = resistance_problem(name, v, shown=f"--{name}")
            if problem:
                raise InputError(problem)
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
                   "its sidecar and --plot); a device or FIFO (/dev/null, /dev/stdout) is "
                   "written into without it, the table only (no sidecar beside a device)")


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


def write_table(table: Any, path: str | Path, force: bool) -> str:
    """Write a setpoint table and its sidecar (``path`` .csv and .json); returns "wrote ...".

    A device or FIFO (``/dev/null``, ``/dev/stdout``; :func:`gaitopt.core.fileio.is_device`)
    gets the table only, written into it: a sidecar cannot sit beside a device (a controller
    needs the pair of files, so export to a file for the robot).
    """
    from gaitopt.export import write_setpoints

    if is_device(path):
        write_setpoints(table, path, force=force)
        return f"wrote the table into {path} (a device: no sidecar)"
    with output_group():  # both files written before either is moved into place
        out = write_setpoints(table, path, force=force)
    return f"wrote {out} and {out.with_suffix('.json').name}"


def export_table(gait, robot, args: argparse.Namespace, path: str, schedule=None,
                 gait_file=None) -> str:
    """Write the setpoint table of ``gait`` (either family; or of ``schedule``, a
    :class:`gaitopt.core.schedule.Schedule`) to ``path`` (+ .json); returns a summary line.
    ``gait_file`` (``file``, ``sha256``) goes into the sidecar's ``gait_file``."""
    from gaitopt.export import schedule_setpoints, setpoints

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
                          check_hardware=hardware, gait_file=gait_file)
    wrote = write_table(table, path, force=args.force)
    side = table.sidecar
    ramp = side.ramp
    pk = side.peak_motor_speed_rpm
    legs = side.legs
    line = (f"{wrote}: {side.rows} rows at "
            f"{side.rate_hz:g} Hz, ramp {ramp['total_s']:.3f} s (positioning "
            f"{ramp['position_s']:.3f} s + spin-up {ramp['spin_up_s']:.3f} s), then "
            f"{side.strides} strides{f' in {legs} legs' if legs > 1 else ''}; peak "
            f"motor speeds arm {pk['arm']:.0f} rpm, sprawl {pk['sprawl']:.0f} rpm")
    checks = side.hardware_check if isinstance(side.hardware_check, list) else [
        side.hardware_check]
    for k, hw in enumerate(c for c in checks if isinstance(c, dict)):
        V, i = hw["peak_voltage_V"], hw["peak_current_A"]
        leg = f" (leg {k + 1})" if len(checks) > 1 else ""
        line += (f"; peak voltage{leg} {max(V.values()):.1f} V, current {max(i.values()):.2f} A"
                 f" (RMS {max(hw['rms_current_A'].values()):.2f} A)")
        if hw.get("slipping"):
            line += (f"\nslipping grabs{leg}: the claws slide before they hold ("
                     + ", ".join(f"{g['hand']} {1e3 * g['slip_m']:.0f} mm" for g in hw["grabs"])
                     + f" per grab); the climb keeps {100 * hw['headway_kept']:.0f} % of the "
                     "model's along its heading (claw.min_headway)")
    if side.extrapolated:
        line += "\nextrapolated: " + "; ".join(side.outside_validated)
    return line
