"""Atomic file output: a file is either absent, the old one, or complete, never half-written."""

from __future__ import annotations

import contextlib
import errno
import json
import os
import tempfile
import time
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError, OutputError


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
    except (tomllib.TOMLDecodeError, UnicodeDecodeError) as exc:
        raise InputError(f"{label} {p}: not valid TOML ({exc})") from None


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
    except OverflowError:
        return f"a {len(str(abs(v)))}-digit integer"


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


def check_output_path(path: str | Path, option: str, suffixes: tuple[str, ...],
                      force: bool = True) -> Path:
    """Validate an output path before any work is done.

    Raises
    ------
    InputError
        When the suffix is not one of ``suffixes``, the folder does not exist (or is a
        file) or cannot be written to, the target is a folder, or the file exists and
        ``force`` is False.
    """
    p = Path(path)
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


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically.

    The temporary is flushed to disk before the move, so after a crash the target is the
    old file or the new one, never a mix. On any error the temporary is removed and the old
    target left as it was; an OS error (read-only folder, full disk, a folder in the way)
    becomes an :class:`OutputError` naming the path and the reason. Stale temporaries of
    earlier killed writers to the same target are removed first
    (:func:`remove_stale_temporaries`).

    Raises
    ------
    OutputError
        When the temporary cannot be created, written or moved into place.
    """
    target = Path(path)
    remove_stale_temporaries(target)
    try:
        fd, tmp = tempfile.mkstemp(prefix=_tmp_prefix(target), suffix=target.suffix,
                                   dir=target.parent)
    except OSError as exc:
        raise output_error(target, exc) from None
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        try:
            yield Path(tmp)
            os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
            _fsync(tmp)
            if target.is_dir():
                raise IsADirectoryError(errno.EISDIR, "it is a folder")
            os.replace(tmp, target)
        except OSError as exc:
            raise output_error(target, exc) from None
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _fsync(path: str) -> None:
    fd = os.open(path, os.O_RDONLY)
    try:
        os.fsync(fd)
    finally:
        os.close(fd)


def write_atomic(path: str | Path, writer: Callable[[Path], object]) -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically.

    Raises
    ------
    OutputError
        When the file cannot be written (see :func:`atomic_path`).
    """
    with atomic_path(path) as tmp:
        writer(tmp)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write text (UTF-8) to ``path`` atomically (see :func:`atomic_path`)."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
