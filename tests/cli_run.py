"""Running the ``gaitopt`` CLI in-process, for the tests."""

from __future__ import annotations

from gaitopt.cli.app import main


def exit_status(exc: SystemExit) -> int:
    """The status a process would exit with after ``exc`` (None is 0, a message 1)."""
    return 0 if exc.code is None else exc.code if isinstance(exc.code, int) else 1


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """Run ``gaitopt ARGV...``; returns (exit status, stdout, stderr).

    argparse's own errors exit via SystemExit; its code is the status.
    """
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exit_status(exc)
    out, err = capsys.readouterr()
    return code, out, err
