"""The ``gaitopt`` command line: the entry point (:mod:`~gaitopt.cli.app`), the shared
options (:mod:`~gaitopt.cli.options`) and one module per command group.
"""

from .app import build_parser, main

__all__ = ["build_parser", "main"]
