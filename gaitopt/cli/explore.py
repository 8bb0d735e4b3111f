"""``gaitopt explore``: the interactive gait explorer, a local web page."""

from __future__ import annotations

import argparse
from typing import Any

from gaitopt.core.errors import InputError

from .options import EXIT_OK

#: What to install when Bokeh is missing.
NO_BOKEH = ("the explorer needs bokeh, which is not installed: "
            "python3 -m pip install 'gaitopt[explore]'")


def register(sub: Any) -> None:
    """Add the ``explore`` subcommand."""
    from gaitopt.explore.server import DEFAULT_HOST, DEFAULT_PORT

    ex = sub.add_parser(
        "explore", help="interactive gait explorer in the browser",
        description="Serve an interactive gait explorer as a local web page and open it: "
        "sliders and typed fields for Am, Om, phim, tp, F, C, theta_b(0) and the step count; "
        "the climb, its velocity, Floquet multipliers and hardware check redrawn on every "
        "change; the cloud of reachable velocities (click one for the optimiser's gait); the "
        "fastest gait on the current heading; the motor profiles; an export of the setpoint "
        "table. Runs until Ctrl-C (exit 130).")
    ex.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the "
                    "paper's robot, robot/ko2016.toml)")
    ex.add_argument("--port", type=int, default=DEFAULT_PORT, metavar="N",
                    help="TCP port to serve on, 0..65535, 0 for a free one (the address is "
                    f"printed; default {DEFAULT_PORT})")
    ex.add_argument("--host", default=DEFAULT_HOST, metavar="H",
                    help="address to listen on (default: the loopback address "
                    f"{DEFAULT_HOST}, this machine only; any other address warns: whoever "
                    "reaches it can use the page and write files through its export)")
    ex.add_argument("--no-browser", action="store_true",
                    help="do not open the page in a browser (just print its address)")
    ex.set_defaults(func=cmd_explore)


def cmd_explore(args: argparse.Namespace) -> int:
    """``gaitopt explore``: serve the explorer until Ctrl-C."""
    from gaitopt.core.robot import load_robot
    from gaitopt.explore.server import check_port

    check_port(args.port)
    try:
        import bokeh  # noqa: F401 - the optional dependency
    except ImportError:
        raise InputError(NO_BOKEH) from None
    robot = load_robot(args.robot)
    from gaitopt.explore.server import serve

    serve(robot, host=args.host, port=args.port, open_browser=not args.no_browser)
    return EXIT_OK
