"""Exceptions raised by gaitopt."""


class InputError(ValueError):
    """Bad user input: a one-line message naming the parameter and what is allowed."""


class OutputError(InputError):
    """A file could not be written (read-only folder, full disk, a folder in the way...).

    One line naming the path and the reason; whatever was at the path before is intact and
    no temporary file is left behind. A subclass of :class:`InputError`, so the command line
    reports it like bad input (one line, exit status 2).
    """


class DeviceError(OSError):
    """Writing into a device or FIFO failed (``/dev/full``: no space left; a device's I/O
    error): an operating-system error, which the command line reports as one line and exit
    status 1. Nothing beside the device was created and the device was not replaced.

    ``strerror`` is the whole one-line message: ``"cannot write '/dev/full': No space left
    on device"``.
    """
