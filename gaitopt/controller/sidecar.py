"""The setpoint table's sidecar (JSON): what the table is, typed and validated on read.

The sidecar travels beside every table (``table.csv`` -> ``table.json``). The controller
needs its first part to play the table safely (rate, rows, the gait or schedule and the
ramp the angles come from, the claw overlap, the robot it was made for, the table's
SHA-256); the exporter records the rest for the people reading it (peak motor speeds, the
hardware check, the validated range, the meaning and unit of every column) and the steering
its plan. :class:`Sidecar` is the one reader (:meth:`Sidecar.from_dict`, which checks every
entry the controller relies on) and the one writer (:meth:`Sidecar.to_dict`). Entries it
does not know are kept as they are (``extra``), so a sidecar read and written again keeps
them.
"""

from __future__ import annotations

import copy
import dataclasses
import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, cast

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt_json, is_finite_number, read_input
from gaitopt.core.freeform import FreeFormGait, gait_from_dict
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import MAX_STRIDES, Schedule

__all__ = ["FORMAT", "MAX_ROWS", "Sidecar", "read_sidecar"]

#: The sidecar's ``format`` entry this reader understands.
FORMAT = "gaitopt setpoint table 1"
#: Most rows (control ticks) in one table: 1000 s at 1 kHz, a CSV of about 200 MB.
MAX_ROWS = 1_000_000


def _number(d: dict, key: str, where: str, lo: float, hi: float, integer: bool = False,
            unit: str = "") -> Any:
    v = d.get(key)
    kind = "an integer" if integer else "a number"
    ok = (is_finite_number(v) and lo <= v <= hi  # type: ignore[operator]
          and (not integer or float(v).is_integer()))  # type: ignore[arg-type]
    if not ok:
        u = f" {unit}" if unit else ""
        raise InputError(f"{where}: {key} must be {kind} in [{lo:g}, {hi:g}]{u}, "
                         f"got {fmt_json(v)}")
    num = cast(float, v)  # a finite int or float (checked above)
    return int(num) if integer else float(num)


@dataclass(frozen=True)
class Sidecar:
    """A setpoint table's sidecar (units in the names: Hz, s, deg, rpm).

    Attributes
    ----------
    rate_hz : float
        Control rate, Hz (10..100000).
    rows : int
        Data rows of the table (control ticks).
    strides : int
        Strides of the gait proper (all legs').
    gait : dict
        The (first leg's) gait: ``kind`` (``"sinusoid"``, the default, or ``"free-form"``);
        a sinusoid's ``Am``, ``Om``, ``phim`` in deg, ``tp`` in s; a free-form gait's
        ``tp`` (s), ``Om`` (deg) and coefficients (``sprawl_cos_deg``, ...,
        :func:`gaitopt.core.freeform.gait_dict`).
    robot : dict
        The robot file it was made for: ``name``, ``file``, ``sha256``.
    ramp : dict
        The ramp from home into the gait: ``position_s``, ``spin_up_s``, ``total_s``,
        ``description``.
    gait_start_s : float
        Table time at which the gait proper starts (gait time 0), s.
    claw_overlap_s : float
        Time both claws are closed at every hand switch, s.
    counts_per_rev : int
        Quadrature counts per motor revolution of the encoders.
    schedule : list of dict, optional
        The legs of a schedule (``Schedule.to_dicts``), every transition's length set.
    csv_sha256, csv_file : str, optional
        The table's SHA-256 and file name (a sidecar on disk must have the hash).
    stride_start_s : list of float
        Table time of every stride's start and of the last one's end, s.
    plan : dict, optional
        The plan a steering loop follows (``gaitopt plan --export``).
    gaitopt_version, home, peak_motor_speed_rpm, motor_speed_limit_rpm, hardware_check,
    extrapolated, outside_validated, columns, units
        What the exporter records for the reader.
    extra : dict
        Entries this version does not know, kept as read.
    """

    rate_hz: float
    rows: int
    strides: int
    gait: dict[str, float]
    robot: dict[str, Any]
    ramp: dict[str, Any]
    gait_start_s: float
    claw_overlap_s: float
    counts_per_rev: int
    schedule: list[dict[str, Any]] | None = None
    csv_sha256: str | None = None
    csv_file: str | None = None
    stride_start_s: list[float] = field(default_factory=list)
    plan: dict[str, Any] | None = None
    gaitopt_version: str = ""
    home: dict[str, Any] = field(default_factory=dict)
    peak_motor_speed_rpm: dict[str, float] = field(default_factory=dict)
    motor_speed_limit_rpm: dict[str, float] = field(default_factory=dict)
    hardware_check: Any = None
    extrapolated: bool = False
    outside_validated: list[str] = field(default_factory=list)
    columns: dict[str, str] = field(default_factory=dict)
    units: dict[str, str] = field(default_factory=dict)
    extra: dict[str, Any] = field(default_factory=dict)

    # ------------------------------------------------------------------ derived
    @property
    def gait_params(self) -> Gait | FreeFormGait:
        """The (first leg's) gait as a :class:`gaitopt.core.gait.Gait` or a
        :class:`gaitopt.core.freeform.FreeFormGait` (SI units)."""
        g = self.gait
        if g.get("kind") == "free-form":
            return gait_from_dict(g, "sidecar gait")
        return Gait.from_degrees(g["Am"], g["Om"], g["phim"], g["tp"])

    @property
    def free_form(self) -> bool:
        """The table plays a free-form gait."""
        return self.gait.get("kind") == "free-form"

    @property
    def legs(self) -> int:
        """Number of legs (1 for a single gait)."""
        return len(self.schedule) if self.schedule else 1

    def schedule_obj(self) -> Schedule:
        """The schedule of the table (a single gait's is one leg).

        Raises
        ------
        InputError
            For a free-form gait's own table (not a schedule's: a schedule's legs may be
            free-form, its sidecar lists them).
        """
        if self.schedule:
            return Schedule.from_dicts(self.schedule, "sidecar schedule")
        gait = self.gait_params
        if isinstance(gait, FreeFormGait):
            raise InputError("this table plays a free-form gait; steering, recovery and "
                             "schedules take sinusoidal gaits")
        return Schedule.single(gait, self.strides)

    def replace(self, **changes: Any) -> Sidecar:
        """A copy with some entries changed."""
        return dataclasses.replace(self, **changes)

    # ------------------------------------------------------------------ the writer
    def to_dict(self) -> dict[str, Any]:
        """The sidecar as the JSON object on disk (the one writer; key order fixed)."""
        out: dict[str, Any] = {"format": FORMAT, "gaitopt_version": self.gaitopt_version,
                               "gait": dict(self.gait), "strides": self.strides,
                               "schedule": copy.deepcopy(self.schedule),
                               "rate_hz": self.rate_hz, "rows": self.rows,
                               "robot": dict(self.robot), "ramp": dict(self.ramp),
                               "gait_start_s": self.gait_start_s,
                               "stride_start_s": list(self.stride_start_s),
                               "claw_overlap_s": self.claw_overlap_s,
                               "counts_per_rev": self.counts_per_rev, "home": dict(self.home),
                               "peak_motor_speed_rpm": dict(self.peak_motor_speed_rpm),
                               "motor_speed_limit_rpm": dict(self.motor_speed_limit_rpm),
                               "hardware_check": copy.deepcopy(self.hardware_check),
                               "extrapolated": self.extrapolated,
                               "outside_validated": list(self.outside_validated),
                               "columns": dict(self.columns), "units": dict(self.units)}
        if self.plan is not None:
            out["plan"] = copy.deepcopy(self.plan)
        if self.csv_sha256 is not None:
            out["csv_sha256"] = self.csv_sha256
        if self.csv_file is not None:
            out["csv_file"] = self.csv_file
        out.update(copy.deepcopy(self.extra))
        return out

    def to_json(self) -> str:
        """The sidecar file's text (indented JSON, a final newline)."""
        return json.dumps(self.to_dict(), indent=2) + "\n"

    # ------------------------------------------------------------------ the reader
    @classmethod
    def from_dict(cls, meta: object, robot: RobotParams, where: str,
                  bound: bool = True) -> Sidecar:
        """Check a parsed sidecar and type it.

        The checks: the format; rate, rows, strides, gait start, claw overlap and counts per
        revolution within their ranges (the counts equal to the robot file's); with
        ``bound`` (a sidecar on disk) the table's SHA-256 as 64 hex digits; the robot file's
        SHA-256 equal to ``robot``'s; the ramp's spin-up; the gait within the robot's
        ``[limits]``; a schedule's legs valid with every transition's length set.

        Raises
        ------
        InputError
            One line naming ``where`` and the entry.
        """
        if not isinstance(meta, dict):
            raise InputError(f"{where}: must be a JSON object {{...}}, got {fmt_json(meta)}")
        if meta.get("format") != FORMAT:
            raise InputError(f"{where}: format must be {FORMAT!r}, got "
                             f"{fmt_json(meta.get('format'))}")
        meta = copy.deepcopy(meta)
        rate = _number(meta, "rate_hz", where, 10, 1e5, unit="Hz")
        rows = _number(meta, "rows", where, 2, MAX_ROWS, integer=True)
        strides = _number(meta, "strides", where, 1, MAX_STRIDES, integer=True)
        start = _number(meta, "gait_start_s", where, 0, MAX_ROWS / 10, unit="s")
        overlap = _number(meta, "claw_overlap_s", where, 0, 1e3, unit="s")
        cpr = robot.counts_per_rev
        counts = _number(meta, "counts_per_rev", where, cpr, cpr, integer=True)
        sha = meta.get("csv_sha256")
        if (bound or sha is not None) and not (isinstance(sha, str) and len(sha) == 64
                                               and all(c in "0123456789abcdef" for c in sha)):
            raise InputError(f"{where}: csv_sha256 must be the table's SHA-256 (64 hex "
                             f"digits), got {fmt_json(sha)}")
        for key in ("robot", "ramp", "gait"):
            if not isinstance(meta.get(key), dict):
                raise InputError(f"{where}: {key} must be a JSON object {{...}}, "
                                 f"got {fmt_json(meta.get(key))}")
        rob = meta["robot"]
        if not isinstance(rob.get("sha256"), str) or rob.get("sha256") != robot.sha256:
            raise InputError(f"{where}: made for robot file {fmt_json(rob.get('file'))} "
                             f"(sha256 {str(rob.get('sha256'))[:12]}...), not for "
                             f"{robot.source} (sha256 {robot.sha256[:12]}...)")
        ramp = meta["ramp"]
        ramp["spin_up_s"] = _number(ramp, "spin_up_s", f"{where}: ramp", 0, MAX_ROWS / 10,
                                    unit="s")
        gait = meta["gait"]
        gw = f"{where}: gait"
        kind = gait.get("kind", "sinusoid")
        if kind == "free-form":
            gait["tp"] = _number(gait, "tp", gw, 1e-3, 1e6, unit="s")
            gait["Om"] = _number(gait, "Om", gw, -180, 180, unit="deg")
            try:
                gait_from_dict(gait, gw).check_limits(robot)
            except InputError as exc:
                raise InputError(f"{gw}: {exc}") from None
        elif kind != "sinusoid":
            raise InputError(f"{gw}: kind must be \"sinusoid\" or \"free-form\", got "
                             f"{fmt_json(kind)}")
        else:
            gait["Am"] = _number(gait, "Am", gw, 0, 90, unit="deg")
            gait["Om"] = _number(gait, "Om", gw, -180, 180, unit="deg")
            gait["phim"] = _number(gait, "phim", gw, -1e6, 1e6, unit="deg")
            gait["tp"] = _number(gait, "tp", gw, 1e-3, 1e6, unit="s")
            try:
                Gait.from_degrees(gait["Am"], gait["Om"], gait["phim"],
                                  gait["tp"]).check_limits(robot)
            except InputError as exc:
                raise InputError(f"{gw}: {exc}") from None
        legs = meta.get("schedule")
        if legs is not None:  # a table of several legs (gaitopt export --schedule)
            if not isinstance(legs, list) or not legs:
                raise InputError(f"{where}: schedule must be a list of legs [{{...}}, ...], "
                                 f"got {fmt_json(legs)}")
            schedule = Schedule.from_dicts(legs, f"{where}: schedule")
            if any(leg.transition_strides is None
                   for i, leg in enumerate(schedule.legs) if schedule.needs_transition(i)):
                raise InputError(f"{where}: schedule: every transition needs its "
                                 "transition_strides (as export writes them)")
        plan = meta.get("plan")
        if plan is not None and not isinstance(plan, dict):
            raise InputError(f"{where}: plan must be a JSON object {{...}}, got "
                             f"{fmt_json(plan)}")
        known = {f.name for f in dataclasses.fields(cls)} | {"format"}
        info: dict[str, Any] = {}
        for key, kinds, what in _INFO:  # what the exporter records: typed when present
            if key in meta:
                v = meta[key]
                items = v if isinstance(v, list) else []
                if not isinstance(v, kinds) or (key in ("outside_validated", "stride_start_s")
                                                and not all(_is_item(key, x) for x in items)):
                    raise InputError(f"{where}: {key} must be {what}, got {fmt_json(v)}")
                info[key] = v
        return cls(rate_hz=rate, rows=rows, strides=strides, gait=gait, robot=rob, ramp=ramp,
                   gait_start_s=start, claw_overlap_s=overlap, counts_per_rev=counts,
                   schedule=legs, csv_sha256=sha, plan=plan,
                   extra={k: v for k, v in meta.items() if k not in known}, **info)


#: The exporter's informational entries: key, allowed JSON types, what they must be.
_INFO: tuple[tuple[str, tuple[type, ...], str], ...] = (
    ("gaitopt_version", (str,), "a string"), ("home", (dict,), "a JSON object {...}"),
    ("peak_motor_speed_rpm", (dict,), "a JSON object {...}"),
    ("motor_speed_limit_rpm", (dict,), "a JSON object {...}"),
    ("hardware_check", (dict, list, type(None)), "a JSON object, a list of them or null"),
    ("extrapolated", (bool,), "true or false"),
    ("outside_validated", (list,), "a list of strings"),
    ("columns", (dict,), "a JSON object {...}"), ("units", (dict,), "a JSON object {...}"),
    ("csv_file", (str,), "a string"), ("stride_start_s", (list,), "a list of times (s)"))


def _is_item(key: str, x: object) -> bool:
    if key == "outside_validated":
        return isinstance(x, str)
    return is_finite_number(x)


def read_sidecar(side: Path, robot: RobotParams) -> Sidecar:
    """Read and check the JSON sidecar of a table (:meth:`Sidecar.from_dict`).

    Raises
    ------
    InputError
        One line naming the sidecar and the entry.
    """
    raw = read_input(side, "sidecar")
    try:
        meta = json.loads(raw.decode("utf-8"))
    except UnicodeDecodeError:
        raise InputError(f"sidecar {side}: not UTF-8 text") from None
    except json.JSONDecodeError as exc:
        raise InputError(f"sidecar {side}: not valid JSON ({exc.msg}, line {exc.lineno})") \
            from None
    except ValueError:  # an integer of over 4300 digits
        raise InputError(f"sidecar {side}: not valid JSON (a number too long to read)") from None
    except RecursionError:
        raise InputError(f"sidecar {side}: nested too deeply") from None
    return Sidecar.from_dict(meta, robot, f"sidecar {side}")
