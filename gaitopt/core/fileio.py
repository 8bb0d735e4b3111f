"""File output: a file is either absent, the old one, or complete, never half-written.

A regular file is written to a hidden temporary beside it, flushed, then renamed over it
(:func:`atomic_path`). A path that exists and is not a regular file (a device such as
``/dev/null``, ``/dev/stdout`` or ``/dev/full``, a FIFO, a terminal; :func:`is_device`) is
written into directly instead: nothing is created beside it and it is never replaced, so
writing to ``/dev/null`` as root leaves ``/dev/null`` a device. Writing into a device
replaces no file, so it needs no ``--force``; its errors (``/dev/full``: no space left) are
:class:`~gaitopt.core.errors.DeviceError`, an operating-system error (exit status 1).

The writes of one command can be made all or nothing with :func:`output_group`.
"""

from __future__ import annotations

import contextlib
import contextvars
import errno
import json
import math
import os
import stat
import sys
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from gaitopt.core.errors import DeviceError, InputError, OutputError


def read_input(path: str | Path, label: str) -> bytes:
    """The bytes of an input file.

    Raises
    ------
    InputError
        ``"<label> '<path>' cannot be read: <reason>"``.
    """
    try:
        return Path(path).read_bytes()
    except OSError as exc:
        raise InputError(f"{label} {str(path)!r} cannot be read: {exc.strerror}") from None


def read_toml_bytes(path: str | Path, label: str) -> tuple[dict[str, Any], bytes]:
    """Parse a TOML file (UTF-8); returns the table and the file's bytes (e.g. to hash).

    Raises
    ------
    InputError
        ``"<label> '<path>' cannot be read: ..."`` or ``"<label> <path>: not valid TOML (...)"``.
    """
    p = Path(path)
    raw = read_input(p, label)
    try:
        return tomllib.loads(raw.decode("utf-8")), raw
    except (ValueError, UnicodeDecodeError) as exc:  # (an integer of over 4300 digits too)
        why = ("an integer of more than 4300 digits" if "4300" in str(exc)
               else " ".join(str(exc).split())[:120])
        raise InputError(f"{label} {p}: not valid TOML ({why})") from None


def read_toml(path: str | Path, label: str) -> dict[str, Any]:
    """Parse a TOML file (UTF-8), with one-line errors naming it as ``label``."""
    return read_toml_bytes(path, label)[0]


def check_keys(table: Mapping[str, Any], allowed: Sequence[str], where: str,
               section: str = "") -> None:
    """Reject a key of a parsed TOML table that is not in ``allowed``.

    Raises
    ------
    InputError
        ``"<where>: unknown key 'k'; allowed: a, b"`` (``section.k`` inside a section).
    """
    for key in table:
        if key not in allowed:
            name = f"{section}.{key}" if section else repr(key)
            raise InputError(f"{where}: unknown key {name}; allowed: {', '.join(allowed)}")


def is_finite_number(v: object) -> bool:
    """Whether ``v`` is a finite int or float (not a bool); an integer beyond any float
    (a 400-digit TOML or JSON integer) is not."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        return False
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


def fmt(v: object) -> str:
    """A value for a message: numbers with at most 6 significant digits (``1e+300``, not
    300 digits; an integer of up to 6 digits as it is), anything else cut to 40 characters."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        text = repr(v)
        return text if len(text) <= 40 else text[:37] + "..."
    if isinstance(v, int) and abs(v) < 10**6:
        return str(v)
    try:
        return f"{float(v):.6g}"
    except OverflowError:  # (str() of it may exceed Python's 4300-digit limit)
        digits = int(abs(int(v)).bit_length() * math.log10(2)) + 1  # (a huge int)
        if abs(v) < 10 ** (digits - 1):
            digits -= 1
        return f"a {digits}-digit integer"


def fmt_json(v: object) -> str:
    """A value read from a JSON file, for a message: numbers as :func:`fmt`, anything else
    as JSON (strings in double quotes), cut to 40 characters."""
    if isinstance(v, (int, float)) and not isinstance(v, bool):
        return fmt(v)
    try:
        text = json.dumps(v)
    except (TypeError, ValueError):
        text = repr(v)
    return text if len(text) <= 40 else text[:37] + "..."


def is_device(path: str | Path) -> bool:
    """Whether ``path`` is written into rather than replaced: it exists and is neither a
    regular file nor a folder (followed through symbolic links: a device such as
    ``/dev/null``, ``/dev/stdout`` or ``/dev/full``, a terminal, a FIFO, a socket), or it is
    this process's standard output or error (``/dev/stdout`` when the shell redirected it to
    a file). See the module docstring."""
    try:
        st = os.stat(path)
    except (OSError, ValueError):
        return False
    if not (stat.S_ISREG(st.st_mode) or stat.S_ISDIR(st.st_mode)):
        return True
    return _std_stream(st) is not None


def is_stdout(path: str | Path | None) -> bool:
    """Whether ``path`` is this process's standard output (``/dev/stdout``, ``/dev/fd/1``,
    the file or pipe it goes to)."""
    if path is None:
        return False
    try:
        return _std_stream(os.stat(path)) == 1
    except (OSError, ValueError):
        return False


def _std_stream(st: os.stat_result) -> int | None:
    """1 or 2 when ``st`` is this process's standard output or error, else None."""
    for fd in (1, 2):
        with contextlib.suppress(OSError, ValueError):
            if os.path.samestat(st, os.fstat(fd)):
                return fd
    return None


def check_output_path(path: str | Path, option: str, suffixes: tuple[str, ...],
                      force: bool = True) -> Path:
    """Validate an output path before any work is done.

    A device or FIFO (:func:`is_device`) is accepted whatever its name and without
    ``force`` (writing into it replaces no file) when it can be opened for writing.

    Raises
    ------
    InputError
        When the suffix is not one of ``suffixes``, the folder does not exist (or is a
        file) or cannot be written to, the target is a folder, or the file exists and
        ``force`` is False; for a device, when it is not writable.
    """
    p = Path(path)
    if is_device(p):
        if not os.access(p, os.W_OK):
            raise InputError(f"{option} {str(p)!r} is not writable")
        return p
    if p.suffix.lower() not in suffixes:
        raise InputError(f"{option} {str(p)!r}: file name must end in {' or '.join(suffixes)}")
    parent = p.parent
    if not os.path.isdir(parent):
        up = next((a for a in (parent, *parent.parents) if os.path.lexists(a)), None)
        if up is not None and not os.path.isdir(up):
            raise InputError(f"{option} {str(p)!r}: {str(up)!r} is a file, not a folder")
        raise InputError(f"{option} {str(p)!r}: folder {str(parent)!r} does not exist")
    if os.path.isdir(p):
        raise InputError(f"{option} {str(p)!r} is a folder, not a file")
    if os.path.lexists(p) and not force:
        raise InputError(f"{option} {str(p)!r} exists; use --force to overwrite it")
    if not os.access(parent, os.W_OK | os.X_OK):
        raise InputError(f"{option} {str(p)!r}: folder {str(parent)!r} is not writable")
    return p


def device_error(path: str | Path, exc: OSError) -> OSError:
    """The one-line :class:`DeviceError` for an OS error while writing into device ``path``
    (a broken pipe stays a :class:`BrokenPipeError`: a reader that quit early)."""
    if isinstance(exc, BrokenPipeError):
        return exc
    reason = exc.strerror or type(exc).__name__
    return DeviceError(exc.errno or errno.EIO, f"cannot write {str(path)!r}: {reason}")


def open_device(path: str | Path) -> int:
    """A file descriptor open for writing into device ``path`` (see :func:`is_device`).

    When ``path`` is this process's standard output or error (``/dev/stdout``,
    ``/dev/fd/1``, or a file they were redirected to), the descriptor shares its offset, so
    the bytes follow what was printed before instead of overwriting it; the Python stream
    is flushed first. The path is never created or truncated.

    Raises
    ------
    DeviceError
        When it cannot be opened.
    """
    try:
        st = os.stat(path)
        fd = _std_stream(st)
        if fd is not None:
            with contextlib.suppress(OSError, ValueError, AttributeError):
                (sys.stdout if fd == 1 else sys.stderr).flush()
            return os.dup(fd)
        return os.open(path, os.O_WRONLY | getattr(os, "O_CLOEXEC", 0))
    except OSError as exc:
        raise device_error(path, exc) from None


def write_fd(fd: int, data: bytes, path: str | Path) -> None:
    """Write all of ``data`` to ``fd`` (a device's, for messages named ``path``).

    Raises
    ------
    DeviceError
        On a write error (``/dev/full``: no space left on device).
    """
    view = memoryview(data)
    try:
        while view:
            view = view[os.write(fd, view):]
    except OSError as exc:
        raise device_error(path, exc) from None


def _copy_into_device(tmp: str, target: Path) -> None:
    fd = open_device(target)
    try:
        with open(tmp, "rb") as src:
            while chunk := src.read(1 << 20):
                write_fd(fd, chunk, target)
    finally:
        os.close(fd)


#: Age (s) after which a hidden temporary left beside a target by a killed writer is removed.
STALE_TMP_S = 24 * 3600


def _tmp_prefix(target: Path) -> str:
    return f".{target.name}."


def remove_stale_temporaries(target: Path, age_s: float = STALE_TMP_S) -> list[Path]:
    """Remove the hidden temporaries of :func:`atomic_path` for ``target`` older than ``age_s``.

    A writer killed between creating its temporary and moving it into place (``kill -9``, a
    power cut) leaves ``.<name>.<random><suffix>`` beside the target; the next write to the
    same target removes those more than a day old (younger ones may belong to a writer still
    running). Returns the paths removed.
    """
    removed: list[Path] = []
    now = time.time()
    prefix = _tmp_prefix(target)
    try:
        entries = list(os.scandir(target.parent))
    except OSError:
        return removed
    for e in entries:
        if not (e.name.startswith(prefix) and e.name.endswith(target.suffix)):
            continue
        try:
            if e.is_file(follow_symlinks=False) and now - e.stat().st_mtime > age_s:
                os.unlink(e.path)
                removed.append(Path(e.path))
        except OSError:
            pass
    return removed


def output_error(path: str | Path, exc: OSError) -> OutputError:
    """The one-line :class:`OutputError` for an OS error while writing ``path``."""
    reason = exc.strerror or type(exc).__name__
    return OutputError(f"cannot write {str(path)!r}: {reason}")


class _Pending:
    """A written temporary waiting for the end of an :func:`output_group`."""

    def __init__(self, tmp: str, target: Path, device: bool) -> None:
        self.tmp, self.target, self.device = tmp, target, device

    def commit(self) -> None:
        if self.device:
            _copy_into_device(self.tmp, self.target)
            return
        try:
            if self.target.is_dir():
                raise IsADirectoryError(errno.EISDIR, "it is a folder")
            os.replace(self.tmp, self.target)
        except OSError as exc:
            raise output_error(self.target, exc) from None

    def discard(self) -> None:
        with contextlib.suppress(OSError):
            os.unlink(self.tmp)


_GROUP: contextvars.ContextVar[list[_Pending] | None] = contextvars.ContextVar(
    "gaitopt_output_group", default=None)


@contextlib.contextmanager
def output_group() -> Iterator[None]:
    """Make the file writes inside the block all or nothing.

    Every :func:`atomic_path` inside the block writes its temporary as usual but moves it
    into place only when the block ends without an error: first the devices (written into,
    so a full ``/dev/full`` fails before any file changed), then the files, in the order
    they were written (a setpoint table before its sidecar). An error inside the block
    leaves every target as it was and removes the temporaries. A group inside a group joins
    the outer one.

    Raises
    ------
    OutputError, DeviceError
        When a file cannot be moved into place or a device written.
    """
    if _GROUP.get() is not None:
        yield
        return
    pending: list[_Pending] = []
    token = _GROUP.set(pending)
    try:
        try:
            yield
        finally:
            _GROUP.reset(token)
        for item in [p for p in pending if p.device] + [p for p in pending if not p.device]:
            item.commit()
            pending.remove(item)
            item.discard()  # a device's temporary (a file's is moved already)
    finally:
        for item in pending:
            item.discard()


@contextlib.contextmanager
def atomic_path(path: str | Path, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temporary path to write; on success it replaces ``path`` atomically.

    The temporary (beside ``path``) is flushed to disk before the move, so after a crash the
    target is the old file or the new one, never a mix. On any error the temporary is
    removed and the old target left as it was; an OS error (read-only folder, full disk, a
    folder in the way) becomes an :class:`OutputError` naming the path and the reason. Stale
    temporaries of earlier killed writers to the same target are removed first
    (:func:`remove_stale_temporaries`).

    When ``path`` is a device or FIFO (:func:`is_device`) the temporary is made in the
    system's temporary folder instead, and on success its bytes are written into the device
    (:func:`open_device`); the device is never replaced and nothing is created beside it.
    Inside an :func:`output_group` the move (or the device write) waits for the group's end.

    Parameters
    ----------
    path : str or Path
        The target.
    suffix : str, optional
        Suffix of the temporary (default: the target's), for writers that choose the
        format by the name (a device's name has no suffix).

    Raises
    ------
    OutputError
        When the temporary cannot be created, written or moved into place.
    DeviceError
        When the device cannot be written (``/dev/full``: no space left on device).
    """
    target = Path(path)
    device = is_device(target)
    suffix = target.suffix if suffix is None else suffix
    try:
        if device:
            fd, tmp = tempfile.mkstemp(prefix="gaitopt-", suffix=suffix)
        else:
            remove_stale_temporaries(target)
            fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(target), suffix=suffix,
                                       dir=target.parent)
    except OSError as exc:
        raise output_error(target, exc) from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    handed_over = False
    try:
        try:
            yield Path(tmp)
            item = _Pending(tmp, target, device)
            if not device:
                os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
                _fsync(tmp)
            group = _GROUP.get()
            if group is not None:
                group.append(item)
                handed_over = True
            else:
                item.commit()
        except (DeviceError, BrokenPipeError, OutputError):
            raise
        except OSError as exc:
            raise output_error(target, exc) from None
    finally:
        if not handed_over and os.path.exists(tmp):
            os.unlink(tmp)


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | Path, writer: Callable[[Path], object],
                 suffix: str | None = None) -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically (into it, for a
    device; ``suffix``: of the temporary, see :func:`atomic_path`).

    Raises
    ------
    OutputError
        When the file cannot be written (see :func:`atomic_path`).
    DeviceError
        When a device cannot be written.
    """
    with atomic_path(path, suffix=suffix) as tmp:
        writer(tmp)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write text (UTF-8) to ``path`` atomically (see :func:`atomic_path`)."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
