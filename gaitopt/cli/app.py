"""The ``gaitopt`` command line. Angles in degrees, times in seconds, the paper's names.

Exit status: 0 success, 1 the simulation or solver failed, 2 bad input (one line on stderr),
3 target unreachable (optimisation).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from gaitopt.core.errors import InputError

from . import EXIT_INTERRUPTED
from .options import EXIT_CODES, EXIT_FAILED, EXIT_INPUT, Parser

#: The command modules, in the order of ``gaitopt --help``; each has a
#: ``register(subparsers)`` that adds its subcommand(s). A subcommand sets ``func``
#: (args -> exit status) and raises InputError for bad input.
COMMANDS: tuple[str, ...] = ("gaitopt.cli.simulate", "gaitopt.cli.optimize", "gaitopt.cli.plan",
                             "gaitopt.cli.pareto", "gaitopt.cli.robot", "gaitopt.cli.sweep",
                             "gaitopt.cli.figures", "gaitopt.cli.fit", "gaitopt.cli.explore")


#: The subcommand(s) each module of :data:`COMMANDS` registers: a command line that names one
#: imports that module alone (the others' libraries are not on its path); any other command
#: line, and ``gaitopt --help``, builds the whole parser.
COMMAND_MODULES: dict[str, str] = {
    "simulate": "gaitopt.cli.simulate", "optimize": "gaitopt.cli.optimize",
    "plan": "gaitopt.cli.plan", "export": "gaitopt.cli.robot",
    "controller": "gaitopt.cli.robot", "sweep": "gaitopt.cli.sweep",
    "figure": "gaitopt.cli.figures", "animate": "gaitopt.cli.figures", "fit": "gaitopt.cli.fit",
    "explore": "gaitopt.cli.explore", "pareto": "gaitopt.cli.pareto",
}


class _Version(argparse.Action):
    """``--version``: the installed version, looked up only when asked for (reading the
    package metadata costs a command line that does not need it about 0.05 s)."""

    def __call__(self, parser: argparse.ArgumentParser, namespace: argparse.Namespace,
                 values: Any, option_string: str | None = None) -> None:
        from gaitopt.core.version import __version__

        print(f"gaitopt {__version__}")  # on stdout, as argparse's own version action
        parser.exit()


def build_parser(argv: Sequence[str] | None = None) -> argparse.ArgumentParser:
    """The argument parser of the ``gaitopt`` command.

    With ``argv`` whose first word is a subcommand (:data:`COMMAND_MODULES`), only that
    subcommand's module is registered: the same parse of that command line, without
    importing the other commands' libraries.
    """
    parser = Parser(prog="gaitopt", description="Gait design for the two-arm dynamic climbing "
                    "robot of Ko et al. (2016).",
                    epilog="exit status: " + "; ".join(f"{code} {meaning}"
                                                       for code, meaning in EXIT_CODES.items()))
    parser.add_argument("--version", action=_Version, nargs=0,
                        help="show program's version number and exit")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=Parser)
    first = argv[0] if argv else None
    modules = ((COMMAND_MODULES[first],) if first in COMMAND_MODULES else COMMANDS)
    for modname in modules:
        importlib.import_module(modname).register(sub)
    return parser


def _one_line_warning(message: Warning | str, category: type[Warning], filename: str,
                      lineno: int, file: Any = None, line: str | None = None) -> None:
    """Warnings on the command line: one line on stderr, without the Python source line."""
    text = str(message)
    print(text if text.startswith("gaitopt") else f"gaitopt: warning: {text}", file=sys.stderr)


def _one_line(exc: BaseException) -> str:
    """An exception's message on one line (whitespace runs become one space)."""
    return " ".join(str(exc).split()) or type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gaitopt`` console script; returns the exit status.

    Bad input is one line on stderr and exit 2; Ctrl-C at any moment (the imports included)
    exit 130 and one line; an output piped into a reader that quit early exit 141; an
    operating-system error (a file that vanished, a device error) or running out of memory
    one line and exit 1; anything else is a bug: one line naming it and exit 1 (set
    ``GAITOPT_DEBUG=1`` for the traceback).
    """
    command = "gaitopt"
    try:
        words = list(sys.argv[1:] if argv is None else argv)
        parser = build_parser(words)
        args = parser.parse_args(words)
        command = f"gaitopt {args.command}"
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return args.func(args)
    except InputError as exc:
        print(f"{command}: error: {_one_line(exc)}", file=sys.stderr)
        return EXIT_INPUT
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    except BrokenPipeError:  # output piped into a reader that quit early (e.g. `| head`)
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())  # so the interpreter's final flush stays quiet
        return 141  # 128 + SIGPIPE, as a shell reports it
    except OSError as exc:
        where = f" {exc.filename!r}" if getattr(exc, "filename", None) else ""
        print(f"{command}: error:{where} {exc.strerror or _one_line(exc)}", file=sys.stderr)
        return EXIT_FAILED
    except MemoryError:
        print(f"{command}: error: out of memory", file=sys.stderr)
        return EXIT_FAILED
    except Exception as exc:  # a bug: one line, not a traceback (re-raised with GAITOPT_DEBUG)
        if os.environ.get("GAITOPT_DEBUG"):
            raise
        print(f"{command}: internal error: {type(exc).__name__}: {_one_line(exc)[:300]} "
              "(please report it; GAITOPT_DEBUG=1 shows the traceback)", file=sys.stderr)
        return EXIT_FAILED


if __name__ == "__main__":
    sys.exit(main())
