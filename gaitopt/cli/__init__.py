"""The ``gaitopt`` command line: the entry point (:mod:`~gaitopt.cli.app`), the shared
options (:mod:`~gaitopt.cli.options`) and one module per command group.

This module stays light on purpose: the console script imports it and calls :func:`main`,
which imports the application (CasADi, numpy, the model) inside its own handler, so a
Ctrl-C during those imports is exit 130 with one line, like a Ctrl-C during the work.
"""

from __future__ import annotations

import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # for the annotations only: importing argparse here costs start-up time
    import argparse
    from collections.abc import Sequence

#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``gaitopt`` console script; returns the exit status."""
    try:
        from .app import main as app_main
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    return app_main(argv)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gaitopt`` command (:func:`gaitopt.cli.app.build_parser`)."""
    from .app import build_parser as app_build_parser

    return app_build_parser()


__all__ = ["EXIT_INTERRUPTED", "build_parser", "main"]
