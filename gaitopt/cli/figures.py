"""``gaitopt figure`` (the paper's model figures) and ``gaitopt animate`` (a climb as GIF/MP4)."""

from __future__ import annotations

import argparse
import math
import sys
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, fmt
from gaitopt.core.robot import load_robot
from gaitopt.views.figures_data import NAMES, QUICK_ENV

from .options import EXIT_FAILED, EXIT_OK, add_gait_options, gait_from_args, report_stream

#: Most stance phases per simulation of ``gaitopt figure`` (a figure runs up to a few hundred
#: simulations).
MAX_FIGURE_STEPS = 200
#: Most frames of ``gaitopt animate`` (ten minutes at 20 frames/s).
MAX_FRAMES = 12_000


def register(subparsers: Any) -> None:
    """Add the ``figure`` and ``animate`` subcommands."""
    _register_figure(subparsers)
    _register_animate(subparsers)


def _register_figure(subparsers: Any) -> None:
    """Add ``gaitopt figure NAME -o FILE.png`` to the CLI's subparsers."""
    p = subparsers.add_parser(
        "figure", help="reproduce one of the paper's model figures as a PNG",
        description="Reproduce a figure of Ko et al. (2016) from the model: fig3 (speed and "
        "swing vs F and C), fig4 (convergence from tilted starts), fig5 (velocity over "
        "resistance, tp, Am, Om), fig8/fig9/fig10 (COM trajectories).")
    p.add_argument("name", choices=NAMES, help="which figure")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png", help="PNG to write")
    p.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the "
                   "paper's robot)")
    p.add_argument("--steps", type=int, default=8, help="stance phases per simulation, at "
                   f"most {MAX_FIGURE_STEPS} (default 8; >= 6 for fig4, >= 4 otherwise)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file (a "
                   "device or FIFO such as /dev/null is written into without it)")
    p.add_argument("--quick", action="store_true", default=None,
                   help=f"coarse grids (also set by {QUICK_ENV}=1)")
    p.add_argument("--dpi", type=int, default=120, help="resolution, 50..600 (default 120)")
    p.set_defaults(func=_cmd_figure)


def _cmd_figure(args: argparse.Namespace) -> int:
    if not 50 <= args.dpi <= 600:
        raise InputError(f"--dpi = {fmt(args.dpi)} must be in 50..600")
    out = check_output_path(args.output, "-o", (".png",), force=args.force)
    robot = load_robot(args.robot)
    minimum = 6 if args.name == "fig4" else 4
    if not minimum <= args.steps <= MAX_FIGURE_STEPS:
        raise InputError(f"--steps = {fmt(args.steps)} must be an integer in {minimum}.."
                         f"{MAX_FIGURE_STEPS} for {args.name}")
    from gaitopt.views.figures import write_figure

    write_figure(args.name, out, robot, args.steps, args.quick, args.dpi)
    print(f"wrote {out}", file=report_stream(True, out))
    return EXIT_OK


def _register_animate(subparsers: Any) -> None:
    """Add ``gaitopt animate`` to the CLI's subparsers."""
    p = subparsers.add_parser(
        "animate", help="simulate a gait and write an animation (GIF, or MP4 with ffmpeg)",
        description="Simulate a gait from rest and animate the climb: body, arms (attached "
        "solid, swinging dashed), claws (filled closed, open released), COM trace and time.")
    add_gait_options(p)
    p.add_argument("--steps", type=int, default=8, help="stance phases, 1..200 (default 8)")
    p.add_argument("--fps", type=float, default=20.0,
                   help="frames per simulated second, 1..60 (default 20)")
    p.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the "
                   "paper's robot)")
    p.add_argument("-o", "--output", required=True, metavar="FILE.gif",
                   help="animation to write: .gif, or .mp4 (needs ffmpeg on PATH); at most "
                   f"{MAX_FRAMES} frames (steps x tp / 2 x fps)")
    p.add_argument("--force", action="store_true", help="overwrite an existing output file (a "
                   "device or FIFO such as /dev/null is written into without it)")
    p.set_defaults(func=_cmd_animate)


def _cmd_animate(args: argparse.Namespace) -> int:
    from gaitopt.sim.freeform import simulate_gait
    from gaitopt.views.animate import SUFFIXES, frame_times, require_ffmpeg, write_animation

    out = check_output_path(args.output, "-o", SUFFIXES, force=args.force)
    require_ffmpeg(out, "-o")
    if not 1 <= args.steps <= 200:
        raise InputError(f"--steps = {fmt(args.steps)} must be an integer in 1..200")
    if not (math.isfinite(args.fps) and 1 <= args.fps <= 60):
        raise InputError(f"--fps = {fmt(args.fps)} must be a number in 1..60 frames/s")
    gait, _ = gait_from_args(args)
    if math.isfinite(gait.tp) and gait.tp > 0:
        frames = args.steps * gait.tp / 2 * args.fps
        if frames > MAX_FRAMES:
            raise InputError(f"the animation would have {fmt(frames)} frames (--steps "
                             f"{args.steps} x tp {fmt(gait.tp)} s / 2 x --fps {fmt(args.fps)});"
                             f" at most {MAX_FRAMES}")
    robot = load_robot(args.robot)
    result = simulate_gait(gait, robot, steps=args.steps)
    if not result.success:
        print(f"gaitopt animate: {result.message}", file=sys.stderr)
        return EXIT_FAILED
    write_animation(result, out, fps=args.fps)
    print(f"wrote {out} ({len(frame_times(result, args.fps))} frames at {args.fps:g} fps)",
          file=report_stream(True, out))
    return EXIT_OK
