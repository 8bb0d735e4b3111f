"""The settings record of a sweep CSV: what shaped every row, kept beside it for ``--resume``.

A resumed sweep must not mix rows made with different settings. The inputs of each row are
in the row itself, but the robot file, the step count, the default resistance and the
integrator are not, so they are fingerprinted in a JSON *settings record* beside the CSV
(``FILE.csv`` -> ``FILE.json``), with the grid (per parameter: its number of values, first,
last and a SHA-256 of all of them) and the gaitopt version. ``sweep_to_csv`` refuses to
resume from rows whose record differs, naming what differs.

Why a separate file and not a comment line in the CSV: the CSV stays a plain table that
``csv.DictReader`` or ``pandas.read_csv`` read without options, and a resumed CSV stays
byte-identical to an uninterrupted run's.

Ordering keeps the record true for the rows present: a fresh run writes the CSV header
first and the record second, and rows are appended only after the record is in place; a
resume keeps rows only when the record matches, and a file without rows may be resumed
whatever its record says (there is nothing to mix), its record then rewritten.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt, fmt_json, write_text_atomic
from gaitopt.core.robot import RobotParams
from gaitopt.core.version import __version__
from gaitopt.model import stance
from gaitopt.sweep.grid import PARAMS, Grid

#: The record's ``format`` entry.
FORMAT = "gaitopt sweep settings 1"
#: The integrator every sweep point runs (simulate_batch's defaults).
INTEGRATOR = {"method": "rk4", "samples_per_step": stance.DEFAULT_SAMPLES,
              "substeps": stance.DEFAULT_SUBSTEPS}


def record_path(csv_path: str | Path) -> Path:
    """The settings record beside a sweep CSV: ``FILE.csv`` -> ``FILE.json``."""
    return Path(csv_path).with_suffix(".json")


def _sha(text: str) -> str:
    return hashlib.sha256(text.encode()).hexdigest()


def fingerprint(grid: Grid, robot: RobotParams, steps: int) -> dict[str, Any]:
    """The settings that shape every row of a sweep, as a JSON-ready dict.

    The robot appears twice: the hash of its file (``robot.sha256``) and a hash of its
    parameter values (which also catches a robot changed in code with ``replace``).
    """
    params = {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot)
              if f.name not in ("name", "source", "sha256")}
    values = {}
    for n in PARAMS:
        v = grid.values[n]
        values[n] = {"count": int(len(v)), "first": float(v[0]), "last": float(v[-1]),
                     "sha256": _sha(",".join(repr(float(x)) for x in v))}
    return {"format": FORMAT, "gaitopt_version": __version__,
            "robot": {"file": robot.source, "sha256": robot.sha256,
                      "parameters_sha256": _sha(repr(sorted(params.items())))},
            "steps": int(steps), "defaults": {"F_N": robot.F, "C_Ns_per_m": robot.C},
            "integrator": dict(INTEGRATOR),
            "grid": {"zip": bool(grid.zip), "points": len(grid), "values": values}}


def _flat(d: Any, prefix: str = "") -> dict[str, Any]:
    if not isinstance(d, dict):
        return {prefix: d}
    out: dict[str, Any] = {}
    for k, v in d.items():
        out.update(_flat(v, f"{prefix}.{k}" if prefix else str(k)))
    return out


def _label(key: str) -> str:
    if key.startswith("grid.values."):
        name, what = key.split(".")[2:4]
        return f"the grid's {name} values ({what})"
    return {"steps": "--steps", "robot.sha256": "the robot file",
            "robot.parameters_sha256": "the robot's parameters",
            "defaults.F_N": "the default F (N)", "defaults.C_Ns_per_m": "the default C (N s/m)",
            "gaitopt_version": "the gaitopt version", "grid.zip": "--zip",
            "grid.points": "the number of grid points"}.get(key, key)


def _value(v: Any) -> str:
    if isinstance(v, str) and len(v) == 64:  # a SHA-256
        return v[:12] + "..."
    return fmt_json(v)


def differences(stored: Any, current: dict[str, Any]) -> list[str]:
    """What differs between a stored record and the current settings, as phrases."""
    if not isinstance(stored, dict):
        return ["the settings record is not a JSON object"]
    old, new = _flat(stored), _flat(current)
    out = []
    for key, v in new.items():
        if key == "robot.file":
            continue  # the same file may be named another way; its hash decides
        if key not in old:
            out.append(f"{_label(key)} is not recorded")
        elif old[key] != v:
            out.append(f"{_label(key)}: {_value(old[key])} in the file, {_value(v)} now")
    if old.get("robot.sha256") == new["robot.sha256"]:
        out = [o for o in out if not o.startswith("the robot's parameters")] or out
    return out


def read_record(path: Path) -> Any:
    """The parsed settings record at ``path`` (None when there is none).

    Raises
    ------
    InputError
        When it exists but cannot be read or is not JSON.
    """
    try:
        raw = path.read_bytes()
    except FileNotFoundError:
        return None
    except OSError as exc:
        raise InputError(f"--resume: settings record {str(path)!r} cannot be read: "
                         f"{exc.strerror}") from None
    try:
        return json.loads(raw.decode("utf-8"))
    except (UnicodeDecodeError, ValueError, RecursionError):  # ValueError: JSON, long ints
        raise InputError(f"--resume: settings record {str(path)!r} is not valid JSON: the "
                         "file is damaged") from None


def check_resume(csv_path: Path, current: dict[str, Any], kept: int) -> None:
    """Refuse to keep ``kept`` rows whose settings record differs from ``current``.

    Raises
    ------
    InputError
        ``"--resume: <csv> was made with other settings: --steps: 8 in the file, 12 now;
        ..."`` (the CSV is left untouched).
    """
    if kept == 0:
        return  # no rows: nothing to mix, whatever the record says
    rec = record_path(csv_path)
    stored = read_record(rec)
    if stored is None:
        raise InputError(f"--resume: {str(csv_path)!r} has {fmt(kept)} rows but no settings "
                         f"record {rec.name} beside it, so what made them is unknown: rerun with "
                         "--force")
    diff = differences(stored, current)
    if diff:
        raise InputError(f"--resume: {str(csv_path)!r} was made with other settings: "
                         + "; ".join(diff[:4]) + ("; ..." if len(diff) > 4 else "")
                         + " (rerun with --force to start afresh)")


def write_record(csv_path: Path, current: dict[str, Any]) -> None:
    """Write the settings record beside ``csv_path`` atomically."""
    write_text_atomic(record_path(csv_path), json.dumps(
        dict(current, csv_file=Path(csv_path).name), indent=2) + "\n")
