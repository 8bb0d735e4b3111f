"""``gaitopt fit``: calibrate robot-file parameters (F and C by default) to recorded climbs."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, fmt, output_group, write_atomic

from .options import EXIT_FAILED, EXIT_OK, add_robot_options, report_stream, robot_from_args

_GAIT = (("Am", "deg", "sprawl swing amplitude"), ("Om", "deg", "sprawl offset"),
         ("phim", "deg", "phase between sprawl and arm length"),
         ("tp", "s", "actuation period (one stride)"))


def register(sub: Any) -> None:
    """Add the ``fit`` subcommand."""
    from gaitopt.fit.data import MAX_FIT_STEPS, MAX_ITER, MAX_STARTS
    from gaitopt.fit.parameters import FIT_PARAMS

    fp = sub.add_parser(
        "fit", help="calibrate the resistance (or other robot values) to recorded climbs",
        description="Fit robot-file parameters (F and C by default) to recorded COM "
        "trajectories by nonlinear least squares with exact CasADi sensitivities, estimating "
        "each run's time offset and origin; print the values with standard errors and "
        "correlations, and optionally write a calibrated robot file. A recording is a CSV "
        "with header t,x,y (s, m; x right, y up the wall, any origin and clock), spanning at "
        f"most {MAX_FIT_STEPS} steps (tp / 2 each, two strides before the gait's start "
        "included); one denser than 160 samples per stride is averaged down to that (what "
        "the model resolves), saying so.")
    fp.add_argument("csv", nargs="?", metavar="CLIMB.csv",
                    help="one recorded climb (give its gait with --Am --Om --phim --tp or "
                    "--gait)")
    fp.add_argument("--runs", metavar="RUNS.toml", help="several runs: [[run]] tables with "
                    "file (relative to the TOML), Am, Om, phim (deg), tp (s) or gait (a gait "
                    "file), optional theta_b0 (deg), time_offset_s (s), origin_m ([x, y] m)")
    gg = fp.add_argument_group("gait of the recording (with CLIMB.csv)")
    for name, unit, text in _GAIT:
        gg.add_argument(f"--{name}", type=float, metavar=unit.upper(),
                        help=f"{text}, {unit} (required with CLIMB.csv)")
    gg.add_argument("--gait", metavar="GAIT.toml", help="the recording's gait as a gait file "
                    "of either family (kind = \"sinusoid\" or \"free-form\", as 'gaitopt "
                    "optimize -o' writes it) instead of --Am --Om --phim --tp")
    gg.add_argument("--theta-b0", type=float, default=0.0, metavar="DEG",
                    help="initial body orientation, deg in (-90, 90), 0 = upright (default 0)")
    fg = fp.add_argument_group("what to fit")
    fg.add_argument("--params", default="F,C", metavar="NAMES",
                    help="comma-separated robot-file keys to fit (default F,C); any of "
                    f"{', '.join(FIT_PARAMS)}")
    fg.add_argument("--method", choices=("xy", "lateral"), default="xy",
                    help="residuals in x and y (default), or x only as the paper did")
    fg.add_argument("--fit-rotation", action="store_true",
                    help="also estimate each run's camera rotation against the wall (deg)")
    fg.add_argument("--time-offset", type=float, metavar="S",
                    help="known recording time of the gait's start, s (default: estimated)")
    fg.add_argument("--origin", type=float, nargs=2, metavar=("X", "Y"),
                    help="known recording coordinates of the first left-hand foothold, m "
                    "(default: estimated)")
    fg.add_argument("--starts", type=int, default=4, metavar="N",
                    help=f"fits started from the best time offsets of a scan, 1..{MAX_STARTS} "
                    "(default 4)")
    fg.add_argument("--max-iter", type=int, default=100, metavar="N",
                    help=f"Levenberg-Marquardt iterations per start, 1..{MAX_ITER} (default "
                    "100)")
    add_robot_options(fp)
    oo = fp.add_argument_group("output")
    oo.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    oo.add_argument("--plot", metavar="FILE.png", help="write measured and fitted COM paths and "
                    "the residuals over time as a PNG")
    oo.add_argument("-o", "--output", metavar="FITTED.toml", help="write the calibrated robot "
                    "file (only when the fit succeeds)")
    oo.add_argument("--force", action="store_true", help="overwrite existing files (the -o "
                    "robot file, --plot; a device such as /dev/null is written into without it)")
    fp.set_defaults(func=cmd_fit)


def _runs_from_args(args: argparse.Namespace, robot):
    from gaitopt.core.gait import Gait
    from gaitopt.fit.data import Run, check_run, load_runs, read_recording

    given = [n for n, _, _ in _GAIT if getattr(args, n) is not None]
    if args.gait is not None:
        given.append("gait")
    if args.runs is not None:
        if args.csv is not None:
            raise InputError("give either CLIMB.csv with its gait or --runs RUNS.toml, not both")
        if given or args.theta_b0 != 0.0:
            raise InputError("with --runs each run's gait is in the runs file: drop "
                             + ", ".join(f"--{n}" for n in given or ["theta-b0"]))
        if args.time_offset is not None or args.origin is not None:
            raise InputError("with --runs give time_offset_s and origin_m per run in the runs "
                             "file")
        return load_runs(args.runs, robot)
    if args.csv is None:
        raise InputError("give a recording CLIMB.csv (with --Am --Om --phim --tp) or --runs "
                         "RUNS.toml")
    if args.gait is not None:
        if len(given) > 1:
            raise InputError("--gait gives the whole gait: drop "
                             + ", ".join(f"--{n}" for n in given if n != "gait"))
    else:
        missing = [f"--{n} ({u})" for n, u, _ in _GAIT if getattr(args, n) is None]
        if missing:
            raise InputError(f"the gait the recording was run with is required: missing "
                             f"{', '.join(missing)} (or --gait GAIT.toml)")
    for name in ("theta_b0", "time_offset"):
        v = getattr(args, name)
        if v is not None and not math.isfinite(v):
            raise InputError(f"--{name.replace('_', '-')} must be a finite number, got {fmt(v)}")
    if args.origin is not None and not all(math.isfinite(v) for v in args.origin):
        raise InputError("--origin must be two finite numbers (m), got "
                         + " ".join(fmt(v) for v in args.origin))
    if not -90 < args.theta_b0 < 90:
        raise InputError(f"--theta-b0 = {fmt(args.theta_b0)} deg must be in (-90, 90) deg")
    if args.gait is not None:
        from gaitopt.core.gaitfile import load_gait

        gait = load_gait(args.gait)[0]
    else:
        gait = Gait.from_degrees(args.Am, args.Om, args.phim, args.tp)
    run = Run(recording=read_recording(args.csv), gait=gait,
              theta_b0=math.radians(args.theta_b0), time_offset=args.time_offset,
              origin=tuple(args.origin) if args.origin is not None else None)
    check_run(run, robot, f"{args.csv}")
    return [run]


def cmd_fit(args: argparse.Namespace) -> int:
    """``gaitopt fit``: calibrate robot-file parameters to recorded climbs."""
    from gaitopt.core.progress import terminal_progress
    from gaitopt.fit.parameters import parse_params
    from gaitopt.fit.robotfile import write_robot_file
    from gaitopt.fit.solve import fit
    from gaitopt.views.fit_report import fit_summary
    from gaitopt.views.report import dumps

    params = parse_params(args.params)
    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force)
            if args.plot else None)
    out = check_output_path(args.output, "-o", (".toml",), force=args.force) \
        if args.output else None
    from gaitopt.fit.data import MAX_ITER, MAX_STARTS

    for name, hi in (("starts", MAX_STARTS), ("max_iter", MAX_ITER)):
        if not 1 <= getattr(args, name) <= hi:
            raise InputError(f"--{name.replace('_', '-')} = {fmt(getattr(args, name))} must be "
                             f"an integer in 1..{hi}")
    robot = robot_from_args(args)
    runs = _runs_from_args(args, robot)
    result = fit(runs, robot, params=params, method=args.method, fit_rotation=args.fit_rotation,
                 starts=args.starts, max_iter=args.max_iter, progress=terminal_progress)
    if result.success:
        with output_group():  # both files or neither
            if out is not None:
                write_robot_file(result, out, force=args.force)
            if plot is not None:
                from gaitopt.views.fit_plot import plot_fit

                write_atomic(plot, lambda tmp: plot_fit(result).savefig(tmp, dpi=120,
                                                                       format="png"))
    report = report_stream(result.success, out, plot)
    print(dumps(result.to_dict()) if args.json else fit_summary(result), file=report)
    if result.success and out is not None and not args.json:
        print(f"wrote {out}: the robot file with the fitted values (use it as --robot)",
              file=report)
    if result.success:
        for note in result.notes:  # (on failure stderr keeps to its one line)
            print(f"gaitopt fit: note: {note}", file=sys.stderr)
    for w in result.warnings:
        print(f"gaitopt fit: warning: {w}", file=sys.stderr)
    if not result.success:
        print(f"gaitopt fit: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    return EXIT_OK
