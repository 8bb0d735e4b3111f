"""The ``gaitopt`` command line: the entry point (:mod:`~gaitopt.cli.app`), the shared
options (:mod:`~gaitopt.cli.options`) and one module per command group.

This module stays light on purpose: the console script imports it and calls :func:`main`,
which imports the application (CasADi, numpy, the model) inside its own handler, so a
Ctrl-C during those imports is exit 130 with one line, like a Ctrl-C during the work.
"""

from __future__ import annotations

import os
import sys
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # for the annotations only: importing argparse here costs start-up time
    import argparse
    from collections.abc import Sequence

#: Exit status after Ctrl-C (128 + SIGINT, as a shell reports it).
EXIT_INTERRUPTED = 130


def main(argv: Sequence[str] | None = None) -> int:  # noqa: F821 - a string: no import
    """Entry point of the ``gaitopt`` console script; returns the exit status.

    Without ``argv`` (the console script, ``python -m gaitopt.cli``) the process ends here
    once the command is done (:func:`exit_now`); with ``argv`` (a caller in Python) it
    returns.
    """
    if argv is None:
        single_threaded_blas()
    try:
        from .app import main as app_main
    except KeyboardInterrupt:
        print("gaitopt: interrupted", file=sys.stderr)
        return EXIT_INTERRUPTED
    code = app_main(argv)
    if argv is None:
        exit_now(code)
    return code


#: BLAS thread-count variables set to 1 for the console script unless the user set them.
BLAS_THREAD_VARIABLES = ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS", "OMP_NUM_THREADS")


def single_threaded_blas() -> None:
    """Run BLAS on one thread unless the environment says otherwise, before numpy loads.

    gaitopt's matrices are small (tens of columns: a fit's normal equations, a stride's
    Jacobians), where a second BLAS thread costs more than it gives; and numpy's OpenBLAS
    commits a buffer of about 32 MB per thread at import, one thread per core, so a
    command on a 48-core machine held 1.4 GB for nothing. A value the user set is kept.
    """
    for var in BLAS_THREAD_VARIABLES:
        os.environ.setdefault(var, "1")


def exit_now(code: int) -> None:
    """End the command's process with ``code`` without the interpreter's teardown.

    Unloading the libraries at exit costs a finished command about 0.1 s (CasADi's shared
    library alone 45 ms, numpy 25 ms), more than loading a cached NLP. The output is
    flushed and the registered exit functions run (``atexit``: logging, temporary files);
    then the process ends at once. When other threads or child processes are still running,
    or the output cannot be flushed, this returns and the interpreter exits as usual.
    """
    import atexit
    import os
    import threading

    if threading.active_count() > 1:
        return
    mp = sys.modules.get("multiprocessing")
    if mp is not None and mp.active_children():
        return
    try:
        atexit._run_exitfuncs()
        sys.stdout.flush()
        sys.stderr.flush()
    except (OSError, ValueError):
        return  # let the interpreter report or ignore it as it would
    os._exit(code)


def build_parser() -> argparse.ArgumentParser:
    """The argument parser of the ``gaitopt`` command (:func:`gaitopt.cli.app.build_parser`)."""
    from .app import build_parser as app_build_parser

    return app_build_parser()


__all__ = ["EXIT_INTERRUPTED", "build_parser", "exit_now", "main"]
