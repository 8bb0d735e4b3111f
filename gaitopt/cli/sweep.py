"""The ``gaitopt sweep`` command: a grid from flags or a sweep file into a CSV and a figure."""

from __future__ import annotations

import re
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, is_device, write_atomic
from gaitopt.core.robot import load_robot
from gaitopt.sweep.evaluate import default_threads
from gaitopt.sweep.grid import (
    MAX_POINTS,
    MAX_STEPS,
    PARAMS,
    load_grid_file,
    make_grid,
    parse_values,
)
from gaitopt.sweep.record import record_path
from gaitopt.sweep.run import NO_DASK, check_settings, sweep_to_csv
from gaitopt.sweep.table import CHUNK_SIZE
from gaitopt.views.sweep_plot import plot_sweep

from .options import report_stream

# ------------------------------------------------------------------------ command line
_FLAGS = (("--Am", "Am", "DEG", "sprawl swing amplitude, deg (default 0 deg)"),
          ("--Om", "Om", "DEG", "sprawl offset, deg (default -5 deg)"),
          ("--phim", "phim", "DEG", "phase between sprawl and arm length, deg (default 180 deg)"),
          ("--tp", "tp", "S", "actuation period (one stride), s (default 2 s)"),
          ("--F", "F", "N", "resultant Coulomb friction, N (default: the robot's, 2.5 N)"),
          ("--C", "C", "N_S_PER_M", "resultant viscous damping, N s/m (default: the robot's, "
           "17.5 N s/m)"),
          ("--theta-b0", "theta_b0", "DEG", "initial body orientation, deg, 0 = upright "
           "(default 0 deg)"))
_NEG_NUMBER = re.compile(r"^-(\d+\.?\d*|\.\d+)([eE][-+]?\d+)?([,:].*)?$")


def register(subparsers: Any) -> None:
    """Add the ``gaitopt sweep`` subcommand to the ``gaitopt`` parser's subparsers."""
    sp = subparsers.add_parser(
        "sweep", help="simulate a grid of gaits and write their velocities to CSV",
        description="Simulate every point of a grid over the gait (Am, Om, phim, tp), the "
        "resistance (F, C) and the initial orientation (theta_b0), and write one CSV row per "
        "point: the inputs, the steady velocity (m/s), speed (m/s), heading (deg) and whether "
        "it succeeded (with the reason when not). Values: a list 'v1,v2,...' or a range "
        "'start:stop:step' (stop included). Parameters not given take their defaults. "
        f"At most {MAX_POINTS} points.")
    sp._negative_number_matcher = _NEG_NUMBER  # let "--Om -5:15:5" pass as a value
    gg = sp.add_argument_group("grid (a list 'v1,v2,...' or a range 'start:stop:step')")
    for flag, dest, metavar, what in _FLAGS:
        gg.add_argument(flag, dest=dest, metavar=metavar, help=what)
    gg.add_argument("--grid", metavar="FILE.toml", help="sweep file: a [sweep] table of "
                    "parameter = [values] or \"start:stop:step\" (units as above), optional "
                    "steps and zip; the flags above override it")
    gg.add_argument("--gait", metavar="GAIT.toml", help="a sinusoidal gait file (kind = "
                    "\"sinusoid\", as 'gaitopt optimize -o' writes it): its Am, Om, phim, tp "
                    "are the values of the gait parameters not swept (a free-form gait is "
                    "refused: the sweep simulates sinusoidal gaits in batches)")
    gg.add_argument("--zip", action="store_true", default=None,
                    help="pair the swept lists element by element (same length) instead of "
                    "their Cartesian product")
    sp.add_argument("--steps", type=int, metavar="N", help="stance phases per simulation, "
                    f"1..{MAX_STEPS} (default 8; the steady velocity leaves the first stride out)")
    sp.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the "
                    "paper's robot, robot/ko2016.toml)")
    og = sp.add_argument_group("output and execution")
    og.add_argument("-o", "--output", metavar="FILE.csv", required=True,
                    help="output CSV, one row per point (required); its settings record "
                    "FILE.json beside it lets --resume refuse other settings")
    og.add_argument("--plot", metavar="FILE.png", help="also write a figure: speed (m/s) and "
                    "heading (deg) against the first swept parameter")
    og.add_argument("--resume", action="store_true", help="continue an interrupted sweep from "
                    "the rows already in the output CSV (refused when they were made with "
                    "other settings: robot file, steps, F/C defaults, grid)")
    og.add_argument("--force", action="store_true", help="overwrite an existing output CSV "
                    "(and its settings record and --plot); a device or FIFO (/dev/null, "
                    "/dev/stdout) is written into without it, rows only (no settings "
                    "record, no --resume)")
    og.add_argument("--dask", metavar="ADDRESS", help="run the chunks on the dask.distributed "
                    "scheduler at ADDRESS (e.g. tcp://host:8786; needs gaitopt[dask])")
    og.add_argument("--chunk-size", type=int, default=CHUNK_SIZE, metavar="N",
                    help=f"points per compiled call and per CSV write, 1..100000 (default "
                    f"{CHUNK_SIZE})")
    og.add_argument("--threads", type=int, metavar="N", help="threads per compiled call, "
                    "1..256 (default: the CPUs available)")
    sp.set_defaults(func=cmd_sweep)


def cmd_sweep(args: Any) -> int:
    """``gaitopt sweep``: run a sweep into a CSV (and a figure); returns the exit status."""
    values: dict[str, object] = {}
    settings: dict[str, Any] = {}  # steps, zip: checked below
    if args.grid is not None:
        values, settings = load_grid_file(args.grid)
    for n in PARAMS:
        text = getattr(args, n)
        if text is not None:
            values[n] = parse_values(text, n)
    if args.gait is not None:
        from gaitopt.core.gaitfile import load_gait

        gait, _ = load_gait(args.gait)
        if gait.kind != "sinusoid":
            raise InputError(f"--gait {args.gait}: the sweep takes a sinusoidal gait (kind = "
                             f"\"sinusoid\"), the file is kind = \"{gait.kind}\"")
        for n, v in gait.degrees().items():
            values.setdefault(n, [v])
    steps = args.steps if args.steps is not None else settings.get("steps", 8)
    zipped = args.zip if args.zip is not None else settings.get("zip", False)
    robot = load_robot(args.robot)
    grid = make_grid(values, robot, zip=bool(zipped))
    threads = default_threads() if args.threads is None else args.threads
    check_settings(steps, args.chunk_size, threads, cli=True)
    if args.resume and args.force:
        raise InputError("--resume and --force cannot be combined")
    out = check_output_path(args.output, "-o", (".csv",), force=args.force or args.resume)
    if not is_device(out):  # a device or FIFO gets the rows only (no record beside it)
        check_output_path(record_path(out), "settings record", (".json",),
                          force=args.force or args.resume)
    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force or args.resume)
            if args.plot else None)
    client = None
    if args.dask is not None:
        try:
            from distributed import Client
        except ImportError:
            raise InputError(NO_DASK) from None
        try:
            client = Client(args.dask, timeout="10s")
        except (OSError, TimeoutError, ValueError) as exc:
            msg = " ".join(str(exc).split())[:160]
            raise InputError(f"--dask {args.dask!r}: cannot connect to a dask scheduler "
                             f"({msg})") from None
    try:
        result, kept = sweep_to_csv(out, grid, robot, steps, resume=args.resume,
                                    force=args.force, chunk_size=args.chunk_size,
                                    threads=threads, dask_client=client, progress=None)
    finally:
        if client is not None:
            client.close()
    if plot is not None:
        write_atomic(plot, lambda tmp: plot_sweep(result).savefig(tmp, dpi=130, format="png"))
    failed = int((~result.ok).sum())
    print(f"sweep: {len(result)} points over {', '.join(grid.swept) or 'no parameter'}"
          f"{' (zipped)' if grid.zip and len(grid.swept) > 1 else ''}, {steps} steps each; "
          f"{len(result) - failed} succeeded, {failed} failed"
          + (f"; {kept} rows kept from the existing file" if args.resume else "")
          + f"; wrote {out}" + (f" and {plot}" if plot is not None else ""),
          file=report_stream(True, out, plot))
    return 0
