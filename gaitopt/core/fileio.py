"""Atomic file output: a file is either absent, the old one, or complete, never half-written."""

from __future__ import annotations

import contextlib
import os
import tempfile
import tomllib
from collections.abc import Callable, Iterator, Mapping, Sequence
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError


def read_toml_bytes(path: str | Path, label: str) -> tuple[dict[str, Any], bytes]:
    """Parse a TOML file (UTF-8); returns the table and the file's bytes (e.g. to hash).

    Raises
    ------
    InputError
        ``"<label> '<path>' cannot be read: ..."`` or ``"<label> <path>: not valid TOML (...)"``.
    """
    p = Path(path)
    try:
        raw = p.read_bytes()
    except OSError as exc:
        raise InputError(f"{label} {str(p)!r} cannot be read: {exc.strerror}") from None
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


def check_output_path(path: str | Path, option: str, suffixes: tuple[str, ...],
                      force: bool = True) -> Path:
    """Validate an output path before any work is done.

    Raises
    ------
    InputError
        When the suffix is not one of ``suffixes``, the folder does not exist, or the file
        exists and ``force`` is False.
    """
    p = Path(path)
    if p.suffix.lower() not in suffixes:
        raise InputError(f"{option} {str(p)!r}: file name must end in {' or '.join(suffixes)}")
    if not p.parent.is_dir():
        raise InputError(f"{option} {str(p)!r}: folder {str(p.parent)!r} does not exist")
    if p.exists() and not force:
        raise InputError(f"{option} {str(p)!r} exists; use --force to overwrite it")
    return p


@contextlib.contextmanager
def atomic_path(path: str | Path) -> Iterator[Path]:
    """Yield a temporary path beside ``path``; on success it replaces ``path`` atomically."""
    target = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=f".{target.name}.", suffix=target.suffix,
                               dir=target.parent)
    os.close(fd)
    umask = os.umask(0)
    os.umask(umask)
    try:
        yield Path(tmp)
        os.chmod(tmp, 0o666 & ~umask)  # mkstemp makes 0600; give the usual permissions
        os.replace(tmp, target)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def write_atomic(path: str | Path, writer: Callable[[Path], None]) -> None:
    """Call ``writer(tmp_path)`` and move the result to ``path`` atomically."""
    with atomic_path(path) as tmp:
        writer(tmp)


def write_text_atomic(path: str | Path, text: str) -> None:
    """Write text to ``path`` atomically."""
    write_atomic(path, lambda tmp: tmp.write_text(text, encoding="utf-8"))
