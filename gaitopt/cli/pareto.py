"""``gaitopt pareto``: the least energy (or peak wall force) against speed, both families."""

from __future__ import annotations

import argparse
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, fmt, write_atomic, write_text_atomic
from gaitopt.core.freeform import K_MAX

from .options import EXIT_OK, add_robot_options, robot_from_args


def register(sub: Any) -> None:
    """Add the ``pareto`` subcommand."""
    from gaitopt.optim.profile_options import DEFAULT_CRANK_RATE_MIN, DEFAULT_HARMONICS

    pp = sub.add_parser("pareto", help="Pareto fronts of energy or wall force against speed",
                        description="For a heading and a range of speeds, the least electrical "
                        "energy per metre (or peak wall force) at each speed for the "
                        "sinusoidal and the free-form gaits side by side, within every "
                        "hardware limit, warm-started along the front; one CSV row per family "
                        "and speed, and a figure.")
    pp.add_argument("--heading", type=float, default=90.0, metavar="DEG",
                    help="climbing direction, deg: 90 = straight up (default 90)")
    pp.add_argument("--objective", choices=("energy", "wall-force"), default="energy",
                    help="what is minimised at each speed (default energy)")
    pp.add_argument("--speeds", required=True, metavar="A:B:S",
                    help="target speeds along the heading, m/s: a range start:stop:step (stop "
                    "included) or a list v1,v2,...; each > 0, at most 50")
    pp.add_argument("--harmonics", type=int, default=DEFAULT_HARMONICS, metavar="K",
                    help=f"harmonics of the free-form profiles, 1..{K_MAX} (default "
                    f"{DEFAULT_HARMONICS})")
    pp.add_argument("--regen", action="store_true", help="energy: count negative motor power "
                    "as recovered")
    pp.add_argument("--min-crank-rate", type=float, default=DEFAULT_CRANK_RATE_MIN,
                    metavar="R", help="free-form: the crank's slowest rate as a multiple of its "
                    f"mean, in [0, 1) (default {DEFAULT_CRANK_RATE_MIN:g})")
    add_robot_options(pp)
    oo = pp.add_argument_group("output")
    oo.add_argument("-o", "--output", required=True, metavar="FRONT.csv",
                    help="the front as CSV: speed_m_s, family, status, energy_per_m_J, "
                    "cost_of_transport, peak_wall_force_N, ..., gait (JSON)")
    oo.add_argument("--plot", metavar="FILE.png", help="the fronts of both families and the "
                    "free-form saving against speed")
    oo.add_argument("--json", action="store_true", help="print one JSON object to stdout")
    oo.add_argument("--force", action="store_true", help="overwrite existing files")
    pp.set_defaults(func=cmd_pareto)


def parse_speeds(text: str) -> list[float]:
    """``"a:b:s"`` (inclusive) or ``"v1,v2,..."`` as speeds (m/s); InputError naming
    --speeds."""
    import numpy as np

    try:
        if ":" in text:
            parts = [float(v) for v in text.split(":")]
            if len(parts) != 3:
                raise ValueError
            a, b, s = parts
            if not (s > 0 and b >= a) or not all(np.isfinite(parts)):
                raise InputError(f"--speeds {text!r}: a range a:b:s needs b >= a and a step "
                                 "s > 0 (m/s)")
            n = int(np.floor((b - a) / s + 1e-9)) + 1
            if n > 50:
                raise InputError(f"--speeds {text!r} gives {n} speeds; at most 50")
            return [a + i * s for i in range(n)]
        return [float(v) for v in text.split(",")]
    except ValueError:
        raise InputError(f"--speeds {text!r} must be a range a:b:s or a list v1,v2,... of "
                         "speeds in m/s") from None


def cmd_pareto(args: argparse.Namespace) -> int:
    """``gaitopt pareto``: a front for both families into a CSV (and a figure)."""
    from gaitopt.core.progress import terminal_progress
    from gaitopt.optim.pareto import check_speeds, pareto_front
    from gaitopt.optim.profile_options import check_crank_rate, check_harmonics
    from gaitopt.views.report import dumps

    out = check_output_path(args.output, "-o", (".csv",), force=args.force)
    plot = (check_output_path(args.plot, "--plot", (".png",), force=args.force)
            if args.plot else None)
    speeds = check_speeds(parse_speeds(args.speeds))
    check_harmonics(args.harmonics)
    check_crank_rate(args.min_crank_rate)
    if args.regen and args.objective != "energy":
        raise InputError("--regen applies to --objective energy")
    import math

    if not math.isfinite(args.heading):
        raise InputError(f"--heading must be a finite number (deg), got {fmt(args.heading)}")
    robot = robot_from_args(args)
    front = pareto_front(args.heading, args.objective, speeds, robot, args.harmonics,
                         args.regen, args.min_crank_rate, progress=terminal_progress)
    write_text_atomic(out, front.csv_text())
    if plot is not None:
        from gaitopt.views.pareto_plot import plot_pareto

        write_atomic(plot, lambda tmp: plot_pareto(front).savefig(tmp, dpi=130, format="png"))
    if args.json:
        d = front.to_dict()
        d["csv"], d["plot"] = str(out), str(plot) if plot else None
        print(dumps(d))
    else:
        unit = "J/m" if args.objective == "energy" else "N"
        sin, ffv = front.values("sinusoid"), front.values("free-form")
        lines = [f"pareto front, heading {args.heading:g} deg, {args.objective}: "
                 f"{len(speeds)} speeds in {front.wall_time_s:.1f} s",
                 f"{'speed (m/s)':>12} {'sinusoid (' + unit + ')':>16} "
                 f"{'free-form (' + unit + ')':>18} {'saving':>8}"]
        for v, a, b in zip(speeds, sin, ffv):
            gain = f"{100 * (a - b) / a:7.1f}%" if math.isfinite(a) and math.isfinite(b) \
                else "      -"
            lines.append(f"{v:>12.4g} {a:>16.5g} {b:>18.5g} {gain:>8}")
        lines.append(f"wrote {out}" + (f" and {plot}" if plot else ""))
        print("\n".join(lines))
    return EXIT_OK
