"""Running the ``gaitopt`` CLI in-process, for the tests."""

from __future__ import annotations

from gaitopt.cli.app import main


def run(capsys, *argv: str) -> tuple[int, str, str]:
    """Run ``gaitopt ARGV...``; returns (exit status, stdout, stderr).

    argparse's own errors exit via SystemExit; its code is the status.
    """
    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exc.code
    out, err = capsys.readouterr()
    return code, out, err
