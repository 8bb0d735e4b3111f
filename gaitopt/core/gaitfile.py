"""The gait file: one TOML file for a gait of either family (units in the keys).

``gaitopt optimize -o gait.toml`` writes it; ``simulate``, ``export``, ``pareto`` and the
other commands that take a gait read it with ``--gait gait.toml``. A sinusoidal gait
(eqs. 13, 14)::

    format = "gaitopt gait 1"
    kind = "sinusoid"
    Am_deg = 0.0          # sprawl swing amplitude, deg (>= 0)
    Om_deg = -5.0         # sprawl offset, deg
    phim_deg = 180.0      # phase between sprawl and arm length, deg
    tp_s = 0.63           # actuation period (one stride), s

a free-form gait (:mod:`gaitopt.core.freeform`)::

    format = "gaitopt gait 1"
    kind = "free-form"
    tp_s = 0.63
    Om_deg = -5.0                  # theta_m(sigma) = Om + sum_k a_k cos(2 pi k sigma)
    harmonics = 2                  #                      + b_k sin(2 pi k sigma)
    sprawl_cos_deg = [0.0, 1.2]    # a_k, deg
    sprawl_sin_deg = [0.0, -0.4]   # b_k, deg
    crank_turns_per_stride = 1     # the left crank's rotation relative to the body:
    crank_cos_deg = [3.0, 0.0]     #   rho_L = 360 deg x sigma + sum_k c_k cos(2 pi k sigma)
    crank_sin_deg = [-2.0, 0.5]    #                          + d_k sin(2 pi k sigma)

The right arm plays the left crank's profile half a stride later. An optional ``[solution]``
table records what the optimiser found (objective, speed, heading, energy, wall force, the
robot file); it is informational and never read back into the gait.

Refused with one line naming the file and the key: an unknown or missing key, a kind other
than the two, a non-finite or non-numeric value, coefficient lists of different lengths or
not of ``harmonics`` entries, K outside 1..:data:`gaitopt.core.freeform.K_MAX`, a crank
that does not make exactly one turn per stride (``crank_turns_per_stride`` other than 1:
the profile would not be periodic in the stride) or whose rate reverses anywhere.
"""

from __future__ import annotations

import hashlib
import math
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import (
    check_keys,
    check_output_path,
    fmt,
    read_toml_bytes,
    write_text_atomic,
)
from gaitopt.core.freeform import K_MAX, AnyGait, FreeFormGait
from gaitopt.core.gait import Gait

FORMAT = "gaitopt gait 1"
KINDS = ("sinusoid", "free-form")
_SINUSOID_KEYS = ("format", "kind", "Am_deg", "Om_deg", "phim_deg", "tp_s", "solution")
_FREEFORM_LISTS = ("sprawl_cos_deg", "sprawl_sin_deg", "crank_cos_deg", "crank_sin_deg")
_FREEFORM_KEYS = ("format", "kind", "tp_s", "Om_deg", "harmonics", "crank_turns_per_stride",
                  *_FREEFORM_LISTS, "solution")
_DEG = math.pi / 180


def _number(data: dict[str, Any], key: str, where: str, unit: str) -> float:
    if key not in data:
        raise InputError(f"{where}: missing key {key!r} ({unit})")
    v = data[key]
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
        raise InputError(f"{where}: {key} = {fmt(v)} must be a finite number ({unit})")
    return float(v)


def gait_from_table(data: dict[str, Any], where: str) -> AnyGait:
    """The gait of a parsed gait-file table (see the module docstring).

    Raises
    ------
    InputError
        One line naming ``where`` and the key.
    """
    if not isinstance(data, dict):
        raise InputError(f"{where}: must be a table of a gait")
    fmt_ = data.get("format", FORMAT)
    if fmt_ != FORMAT:
        raise InputError(f"{where}: format must be {FORMAT!r}, got {fmt(fmt_)}")
    kind = data.get("kind")
    if kind not in KINDS:
        raise InputError(f"{where}: kind must be 'sinusoid' or 'free-form', got {fmt(kind)}")
    if "solution" in data and not isinstance(data["solution"], dict):
        raise InputError(f"{where}: solution must be a table [solution]")
    if kind == "sinusoid":
        check_keys(data, _SINUSOID_KEYS, where)
        vals = [_number(data, k, where, u) for k, u in (("Am_deg", "deg"), ("Om_deg", "deg"),
                                                         ("phim_deg", "deg"), ("tp_s", "s"))]
        try:
            return Gait.from_degrees(*vals)
        except InputError as exc:
            raise InputError(f"{where}: {exc}") from None
    check_keys(data, _FREEFORM_KEYS, where)
    tp = _number(data, "tp_s", where, "s")
    om = _number(data, "Om_deg", where, "deg")
    turns = _number(data, "crank_turns_per_stride", where, "turns") \
        if "crank_turns_per_stride" in data else 1.0
    if turns != 1:
        raise InputError(f"{where}: crank_turns_per_stride = {fmt(turns)}: the crank must make "
                         "exactly one turn per stride (1), or the profile is not periodic in "
                         "the stride")
    lists = []
    for key in _FREEFORM_LISTS:
        if key not in data:
            raise InputError(f"{where}: missing key {key!r} (a list of deg, one per harmonic)")
        v = data[key]
        if not isinstance(v, list):
            raise InputError(f"{where}: {key} must be a list of numbers (deg), got {fmt(v)}")
        for i, x in enumerate(v):
            if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x):
                raise InputError(f"{where}: {key}[{i}] (harmonic {i + 1}) = {fmt(x)} must be "
                                 "a finite number (deg)")
        lists.append(v)
    lengths = {len(v) for v in lists}
    if len(lengths) != 1:
        raise InputError(f"{where}: {', '.join(_FREEFORM_LISTS)} must have the same length "
                         f"(one entry per harmonic), got {', '.join(str(len(v)) for v in lists)}")
    k = lengths.pop()
    if "harmonics" in data:
        kk = data["harmonics"]
        if isinstance(kk, bool) or not isinstance(kk, int):
            raise InputError(f"{where}: harmonics = {fmt(kk)} must be an integer in 1..{K_MAX}")
        if not 1 <= kk <= K_MAX:
            raise InputError(f"{where}: harmonics = {kk} is outside 1..{K_MAX} (the bound of a "
                             "free-form profile)")
        if kk != k:
            raise InputError(f"{where}: harmonics = {kk} but the coefficient lists have {k} "
                             "entries")
    if not 1 <= k <= K_MAX:
        raise InputError(f"{where}: {k} harmonics is outside 1..{K_MAX} (the bound of a "
                         "free-form profile)")
    try:
        return FreeFormGait(tp, om * _DEG, *(tuple(x * _DEG for x in v) for v in lists))
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None


def load_gait(path: str | Path) -> tuple[AnyGait, dict[str, Any]]:
    """Read a gait file.

    Returns
    -------
    (Gait or FreeFormGait, dict)
        The gait, and where it came from: ``{"file": str, "sha256": str, "kind": str}``
        (the sidecar's ``gait_file``).

    Raises
    ------
    InputError
        A file that cannot be read, is not TOML, or is not a valid gait (one line).
    """
    p = Path(path)
    data, raw = read_toml_bytes(p, "gait file")
    gait = gait_from_table(data, f"gait file {p}")
    return gait, {"file": str(p), "sha256": hashlib.sha256(raw).hexdigest(),
                  "kind": gait.kind}


def _toml_value(v: Any) -> str:
    if isinstance(v, bool):
        return "true" if v else "false"
    if isinstance(v, int):
        return str(v)
    if isinstance(v, float):  # numpy floats too (their repr is not TOML)
        return repr(float(v)) if math.isfinite(v) else "nan"
    if isinstance(v, str):
        return '"' + v.replace("\\", "\\\\").replace('"', '\\"') + '"'
    if isinstance(v, (list, tuple)):
        return "[" + ", ".join(_toml_value(x) for x in v) + "]"
    raise TypeError(f"cannot write {type(v).__name__} to TOML")


def gait_toml(gait: AnyGait, solution: dict[str, Any] | None = None) -> str:
    """The gait file's text (every double written in full: it reads back to the same gait to
    the rounding of deg <-> rad, 1e-16 relative)."""
    lines = ["# gaitopt gait file (kind = \"sinusoid\" or \"free-form\"); read it with --gait",
             f"format = {_toml_value(FORMAT)}"]
    if isinstance(gait, FreeFormGait):
        lines += ['kind = "free-form"',
                  "# theta_m(sigma) = Om + sum_k a_k cos(2 pi k sigma) + b_k sin(2 pi k sigma);",
                  "# the left crank's rotation relative to the body rho_L(sigma) = 360 deg x "
                  "sigma",
                  "#   + sum_k c_k cos(2 pi k sigma) + d_k sin(2 pi k sigma); the right arm "
                  "plays it half a stride later",
                  f"tp_s = {_toml_value(gait.tp)}",
                  f"Om_deg = {_toml_value(math.degrees(gait.Om))}",
                  f"harmonics = {gait.harmonics}", "crank_turns_per_stride = 1"]
        for key, name in zip(_FREEFORM_LISTS, ("sprawl_cos", "sprawl_sin", "crank_cos",
                                               "crank_sin")):
            lines.append(f"{key} = " + _toml_value([math.degrees(v)
                                                    for v in getattr(gait, name)]))
    elif isinstance(gait, Gait):
        d = gait.degrees()
        lines += ['kind = "sinusoid"', "# theta_m(t) = Am cos(2 pi t / tp + phim) + Om (eq. 13)",
                  f"Am_deg = {_toml_value(d['Am'])}", f"Om_deg = {_toml_value(d['Om'])}",
                  f"phim_deg = {_toml_value(d['phim'])}", f"tp_s = {_toml_value(d['tp'])}"]
    else:
        raise InputError(f"gait must be a Gait or a FreeFormGait, got {type(gait).__name__}")
    if solution:
        lines += ["", "# what the optimiser found (informational; not read back)", "[solution]"]
        for k, v in solution.items():
            if v is None or isinstance(v, dict):
                continue
            if isinstance(v, float) and not math.isfinite(v):
                continue
            lines.append(f"{k} = {_toml_value(v)}")
    return "\n".join(lines) + "\n"


def write_gait(path: str | Path, gait: AnyGait, solution: dict[str, Any] | None = None,
               force: bool = False, option: str = "-o") -> Path:
    """Write a gait file atomically (refusing to overwrite without ``force``).

    Raises
    ------
    InputError
        A bad file name (must end in .toml), a missing folder or an existing file.
    OutputError
        The file cannot be written; an old file is intact.
    """
    p = check_output_path(path, option, (".toml",), force=force)
    write_text_atomic(p, gait_toml(gait, solution))
    return p


__all__ = ["FORMAT", "KINDS", "gait_from_table", "gait_toml", "load_gait", "write_gait"]
