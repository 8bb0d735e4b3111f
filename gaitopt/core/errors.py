"""Exceptions raised by gaitopt."""


class InputError(ValueError):
    """Bad user input: a one-line message naming the parameter and what is allowed."""


class OutputError(InputError):
    """A file could not be written (read-only folder, full disk, a folder in the way...).

    One line naming the path and the reason; whatever was at the path before is intact and
    no temporary file is left behind. A subclass of :class:`InputError`, so the command line
    reports it like bad input (one line, exit status 2).
    """
