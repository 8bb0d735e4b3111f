"""The calibrated robot file: every key of the robot schema, the fitted values, provenance.

The file is generated from :data:`gaitopt.core.robot.SCHEMA` and
:data:`gaitopt.core.robot.RANGES` (so it is complete and every
command's ``--robot`` reads it), with the fitted values in place of the starting robot's
and a header saying where they came from: the data files' SHA-256, the date, the residual
and the standard errors. It is validated by :func:`gaitopt.core.robot.load_robot` before
it replaces anything.
"""

from __future__ import annotations

import datetime as _dt
import json
import math
from pathlib import Path

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, write_atomic
from gaitopt.core.robot import RANGES, SCHEMA, RobotParams, load_robot
from gaitopt.core.version import __version__
from gaitopt.fit.parameters import FIT_PARAMS
from gaitopt.fit.result import FitResult


def _num(v: float, factor: float) -> str:
    """A TOML float that reads back as v: exact (repr) in SI units; 15 significant digits
    for a converted unit (a clean '52.64 deg', not '52.64000000000001')."""
    s = repr(v) if factor == 1.0 else f"{v / factor:.15g}"
    return s if any(c in s for c in ".en") else s + ".0"


def robot_toml(result: FitResult, date: _dt.datetime | None = None) -> str:
    """The text of the calibrated robot file of a successful fit.

    Parameters
    ----------
    result : FitResult
        A successful fit (its ``robot`` holds the calibrated values).
    date : datetime, optional
        Time stamp of the provenance comment (default: now, UTC).

    Raises
    ------
    InputError
        When the fit did not succeed (nothing is written for a failed fit).
    """
    if not result.success or result.robot is None:
        raise InputError(f"the fit did not succeed ({result.message}): no robot file written")
    rob: RobotParams = result.robot
    start = result.start_robot
    when = (date or _dt.datetime.now(_dt.UTC)).strftime("%Y-%m-%d %H:%M:%S %Z").strip()
    fitted = {FIT_PARAMS[k].attr: k for k in result.params}
    lines = [
        f"# Calibrated robot file, written by gaitopt fit {__version__} on {when}.",
        f"# Starting robot: {start.name} ({start.source}"
        + (f", sha256 {start.sha256}" if start.sha256 else "") + ").",
        f"# Fitted by least squares on the recorded COM positions (method {result.method}, "
        f"{len(result.runs)} run(s)); every other value is the starting robot's (see that",
        "# file for what each value is and which are ASSUMED).",
        f"# RMS residual {1000 * result.rms_residual_m:.3f} mm; identifiable: "
        f"{'yes' if result.identifiable else 'NO'}.",
    ]
    for k, v in result.params.items():
        u = result.units[k]
        lines.append(f"#   {k} = {v:.6g} +- {result.stderr[k]:.3g} {u} (standard error)")
    for a, b, c in result.correlation_pairs():
        lines.append(f"#   correlation {a}-{b}: " + (f"{c:+.3f}" if math.isfinite(c) else "n/a"))
    for r in result.runs:
        lines.append(f"# data: {r.file} (sha256 {r.sha256}), {r.samples} samples, time offset "
                     f"{r.time_offset_s:.4f} s, origin ({r.origin_m[0]:.4f}, "
                     f"{r.origin_m[1]:.4f}) m, "
                     f"RMS residual {1000 * r.rms_residual_m:.3f} mm")
    for w in result.warnings:
        lines.append(f"# WARNING: {w}")
    name = rob.name if rob.name.endswith("-fit") else rob.name + "-fit"
    lines += ["", f"name = {json.dumps(name)}"]
    for section, keys in SCHEMA.items():
        lines += ["", f"[{section}]"]
        for key, (attr, unit, _check, _allowed, factor) in keys.items():
            note = f"  # {unit}" if unit else ""
            if attr in fitted:
                k = fitted[attr]
                note += (f"{',' if unit else '  #'} FITTED ({result.stderr[k]:.3g} {unit} "
                         f"standard error; was {getattr(start, attr) / factor:.6g})")
            lines.append(f"{key} = {_num(getattr(rob, attr), factor)}{note}")
    for section, keys in RANGES.items():  # the [lower, upper] pairs (e.g. [validated])
        lines += ["", f"[{section}]"]
        for key, (attr, unit, factor) in keys.items():
            lo, hi = getattr(rob, attr)
            lines.append(f"{key} = [{_num(lo, factor)}, {_num(hi, factor)}]  # {unit}")
    return "\n".join(lines) + "\n"


def write_robot_file(result: FitResult, path: str | Path, force: bool = False,
                     date: _dt.datetime | None = None) -> Path:
    """Write the calibrated robot file of a successful fit, atomically.

    Parameters
    ----------
    result : FitResult
        A successful fit.
    path : str or Path
        Output file (``.toml``).
    force : bool
        Overwrite an existing file.
    date : datetime, optional
        Time stamp of the provenance comment.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        A failed fit, a bad path, or an existing file without ``force``.
    """
    p = check_output_path(path, "-o", (".toml",), force=force)
    text = robot_toml(result, date)

    def writer(tmp: Path) -> None:
        tmp.write_text(text, encoding="utf-8")
        load_robot(tmp)  # the written file is a valid, complete robot file

    write_atomic(p, writer)
    return p
