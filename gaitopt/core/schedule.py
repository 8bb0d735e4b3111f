"""Schedules: a climb made of several gaits in sequence (legs), as plain data.

A schedule is a list of **legs**, each a gait played for a whole number of strides: a
sinusoidal gait (Am, Om, phim, tp) or a free-form one (:mod:`gaitopt.core.freeform`).
Between two legs with different gaits a **transition** of one or more strides blends the
first leg's gait into the next one's (:mod:`gaitopt.model.transition`), so every motor's
angle, speed and acceleration stays continuous; the transition strides are extra strides
between the legs, not strides of either leg. When either gait is free-form, the transition
blends the two gaits' whole profiles in the free-form family, of which the sinusoid is one
member (:mod:`gaitopt.model.freeform_transition`). Two consecutive legs with the same gait
need no transition. A leg's ``transition_strides`` is the length of the transition into it:
left out, it is the fewest strides (1..:data:`MAX_TRANSITION_STRIDES`) that keep every motor
within the robot's speed limits (:func:`gaitopt.model.transition.resolve_schedule` fills it
in).

Readable from TOML (angles in deg, tp in s)::

    [[leg]]
    Am = 0.0        # deg, sprawl swing amplitude
    Om = -5.0       # deg, sprawl offset
    phim = 180.0    # deg, phase between sprawl and arm length
    tp = 0.5        # s, actuation period (one stride)
    strides = 4     # whole strides of this gait (>= 1)

    [[leg]]
    Am = 10.6
    Om = 14.3
    phim = 180.3
    tp = 0.86
    strides = 3
    transition_strides = 2   # optional: strides of the transition into this leg

    [[leg]]
    gait = "fast.toml"       # or a gait file of either family (gaitopt optimize -o, with or
    strides = 2              # without --free-form), relative to this file, instead of
                             # Am, Om, phim, tp

A leg given as a dict (:meth:`Schedule.from_dicts`, a table's sidecar) with
``kind = "free-form"`` carries the free-form gait's keys of
:func:`gaitopt.core.freeform.gait_dict` (tp s, Om deg, the coefficient lists in deg) instead.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_keys, fmt, is_finite_number, read_toml
from gaitopt.core.freeform import FreeFormGait, gait_from_dict
from gaitopt.core.gait import Gait

#: Most strides of one leg, of all the legs of a schedule together (transitions aside), and
#: of one table's gait after its ramp (a bound on the work one schedule or setpoint table asks
#: for: 10,000 strides simulate in about 3 s).
MAX_STRIDES = 10_000
#: Most legs of one schedule (so its transitions add at most 8 strides each to MAX_STRIDES).
MAX_LEGS = 1000
#: Longest transition, strides.
MAX_TRANSITION_STRIDES = 8
#: Keys of one ``[[leg]]`` table (all required): angles in deg, tp in s.
LEG_KEYS = ("Am", "Om", "phim", "tp", "strides")
#: Optional key of a ``[[leg]]`` table.
LEG_OPTIONAL = ("transition_strides",)
#: Keys of a free-form leg's dict (``kind = "free-form"``): required, then optional (the
#: derived ranges :meth:`FreeFormGait.degrees` writes are read and ignored).
FREEFORM_LEG_KEYS = ("kind", "tp", "Om", "sprawl_cos_deg", "sprawl_sin_deg", "crank_cos_deg",
                     "crank_sin_deg", "strides")
FREEFORM_LEG_OPTIONAL = ("harmonics", "sprawl_range_deg", "crank_rate_range",
                         "transition_strides")


def blend(s: Any) -> Any:
    """The quintic blend b(s) = 10 s^3 - 15 s^4 + 6 s^5 of a transition, s in [0, 1].

    b(0) = 0, b(1) = 1, b' = b'' = 0 at both ends. Works on floats, arrays and CasADi symbols.
    """
    return s**3 * (10 - 15 * s + 6 * s**2)


def blend_integral(s: Any) -> Any:
    """B(s) = integral of :func:`blend` from 0 to s = s^4 (5/2 - 3 s + s^2); B(1) = 1/2."""
    return s**4 * (2.5 - 3 * s + s**2)


@dataclass(frozen=True)
class Leg:
    """One gait played for a whole number of strides.

    Attributes
    ----------
    gait : Gait or FreeFormGait
        The gait (SI units), of either family.
    strides : int
        Whole strides of it (1..:data:`MAX_STRIDES`); 0 only for a leg that is just the
        transition into its gait (how the steering ends the strides already played at a
        transition's end; a schedule file's legs need at least one).
    transition_strides : int or None
        Strides of the transition from the previous leg into this one
        (1..:data:`MAX_TRANSITION_STRIDES`); None: the fewest within the motor limits.
    """

    gait: Gait | FreeFormGait
    strides: int
    transition_strides: int | None = None

    def __post_init__(self) -> None:
        if not isinstance(self.gait, (Gait, FreeFormGait)):
            raise InputError("leg gait must be a gaitopt.Gait or FreeFormGait, got "
                             f"{type(self.gait).__name__}")
        s = self.strides
        if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_STRIDES:
            raise InputError(f"strides = {fmt(s)} must be an integer in 1..{MAX_STRIDES}")
        m = self.transition_strides
        if m is not None and (isinstance(m, bool) or not isinstance(m, int)
                              or not 1 <= m <= MAX_TRANSITION_STRIDES):
            raise InputError(f"transition_strides = {fmt(m)} must be an integer in "
                             f"1..{MAX_TRANSITION_STRIDES}")

    def to_dict(self) -> dict[str, Any]:
        """The leg as a dict: Am, Om, phim in deg, tp in s, strides, transition_strides (a
        free-form leg: ``kind`` and its gait's :meth:`FreeFormGait.degrees` instead)."""
        return {**self.gait.degrees(), "strides": self.strides,
                "transition_strides": self.transition_strides}


@dataclass(frozen=True)
class Stride:
    """One stride of a schedule.

    An ordinary stride has ``start == end`` (its gait). Stride ``part`` (0-based) of a
    transition of ``parts`` strides from gait ``start`` to gait ``end`` blends the
    parameters with b(u), u = (part + sigma) / parts, sigma in [0, 1] its phase.
    ``leg`` is the index (0-based) of the leg it belongs to (a transition: the leg it leads
    into).
    """

    start: Gait | FreeFormGait
    end: Gait | FreeFormGait
    leg: int
    part: int = 0
    parts: int = 1

    @property
    def is_transition(self) -> bool:
        """True for a stride of a transition (two different gaits)."""
        return self.start != self.end

    @property
    def window(self) -> tuple[float, float]:
        """(u0, du): the blend argument is u = u0 + du sigma; (0, 0) for an ordinary stride."""
        if not self.is_transition:
            return 0.0, 0.0
        return self.part / self.parts, 1.0 / self.parts

    @property
    def duration(self) -> float:
        """Duration of the stride, s: tp, or the integral of tp(sigma) for a transition.

        tp(sigma) = tp_start + b(u) (tp_end - tp_start), so the stride lasts tp_start +
        (tp_end - tp_start) (B(u1) - B(u0)) / du; a whole transition lasts
        parts (tp_start + tp_end) / 2.
        """
        u0, du = self.window
        if du == 0:
            return self.start.tp
        dB = blend_integral(u0 + du) - blend_integral(u0)
        return self.start.tp + (self.end.tp - self.start.tp) * dB / du


@dataclass(frozen=True)
class Schedule:
    """A climb of several legs; see the module docstring.

    Attributes
    ----------
    legs : tuple of Leg
        At least one leg, at most :data:`MAX_LEGS`, with at most :data:`MAX_STRIDES` strides
        in all (transitions aside).
    """

    legs: tuple[Leg, ...]

    def __post_init__(self) -> None:
        legs = tuple(self.legs)
        if not legs:
            raise InputError("a schedule needs at least one leg")
        for i, leg in enumerate(legs):
            if not isinstance(leg, Leg):
                raise InputError(f"leg {i + 1} must be a gaitopt Leg, got {type(leg).__name__}")
            if leg.strides == 0 and (i == 0 or legs[i - 1].gait == leg.gait):
                raise InputError(f"leg {i + 1}: strides = 0 must be an integer in "
                                 f"1..{MAX_STRIDES} (0 only after a leg of another gait)")
        if len(legs) > MAX_LEGS:
            raise InputError(f"a schedule of {len(legs)} legs; at most {MAX_LEGS}")
        total = sum(leg.strides for leg in legs)
        if total > MAX_STRIDES:
            raise InputError(f"the legs have {total} strides in all; a schedule takes at most "
                             f"{MAX_STRIDES} (transition strides aside)")
        object.__setattr__(self, "legs", legs)

    @classmethod
    def single(cls, gait: Gait | FreeFormGait, strides: int) -> Schedule:
        """The schedule of one gait for ``strides`` strides."""
        return cls((Leg(gait, strides),))

    @classmethod
    def from_dicts(cls, legs: Iterable[Mapping[str, Any]], where: str = "schedule") -> Schedule:
        """Build from dicts with :data:`LEG_KEYS` (angles in deg, tp in s), or for a free-form
        leg ``kind = "free-form"`` and :data:`FREEFORM_LEG_KEYS`.

        Raises
        ------
        InputError
            A missing or unknown key, a value that is not a number, a bad gait or stride
            count; the message names the leg (1-based) and the key.
        """
        out = []
        for i, d in enumerate(legs, start=1):
            label = f"{where}: leg {i}"
            if not isinstance(d, Mapping):
                raise InputError(f"{label} must be a table of {', '.join(LEG_KEYS)}")
            free = d.get("kind", "sinusoid") == "free-form"
            keys = FREEFORM_LEG_KEYS if free else LEG_KEYS
            check_keys(d, keys + (FREEFORM_LEG_OPTIONAL if free else ("kind",) + LEG_OPTIONAL),
                       label)
            if d.get("kind", "sinusoid") not in ("sinusoid", "free-form"):
                raise InputError(f"{label}: kind must be 'sinusoid' or 'free-form', got "
                                 f"{fmt(d['kind'])}")
            missing = [k for k in keys if k not in d]
            if missing:
                raise InputError(f"{label}: missing key(s) {', '.join(missing)} "
                                 + ("(a free-form gait: tp in s, Om and the coefficients in "
                                    "deg, strides)" if free else
                                    "(Am, Om, phim in deg, tp in s, strides)"))
            try:
                strides = d["strides"]
                if isinstance(strides, float) and strides.is_integer():
                    strides = int(strides)
                m = d.get("transition_strides")
                if isinstance(m, float) and m.is_integer():
                    m = int(m)
                if strides == 0:
                    raise InputError(f"strides = 0 must be an integer in 1..{MAX_STRIDES}")
                gait = (_freeform_leg_gait(d) if free
                        else Gait.from_degrees(d["Am"], d["Om"], d["phim"], d["tp"]))
                out.append(Leg(gait, strides, m))
            except InputError as exc:
                raise InputError(f"{label}: {exc}") from None
        return cls(tuple(out))

    def to_dicts(self) -> list[dict[str, Any]]:
        """The legs as dicts (Am, Om, phim in deg, tp in s, strides, transition_strides)."""
        return [leg.to_dict() for leg in self.legs]

    def needs_transition(self, i: int) -> bool:
        """True when leg ``i`` (0-based) is entered through a transition (its gait differs
        from the previous leg's)."""
        return i > 0 and self.legs[i - 1].gait != self.legs[i].gait

    @property
    def resolved(self) -> bool:
        """True when every transition has its number of strides."""
        return all(leg.transition_strides is not None for i, leg in enumerate(self.legs)
                   if self.needs_transition(i))

    def strides(self) -> list[Stride]:
        """Every stride in order, transition strides included.

        Raises
        ------
        ValueError
            When a transition's length is not set (resolve the schedule first:
            :func:`gaitopt.model.transition.resolve_schedule`).
        """
        out: list[Stride] = []
        for i, leg in enumerate(self.legs):
            if self.needs_transition(i):
                m = leg.transition_strides
                if m is None:
                    raise ValueError(f"leg {i + 1}: the transition's length is not resolved")
                out.extend(Stride(self.legs[i - 1].gait, leg.gait, i, j, m) for j in range(m))
            out.extend(Stride(leg.gait, leg.gait, i) for _ in range(leg.strides))
        return out

    @property
    def transitions(self) -> int:
        """Number of transition strides."""
        return sum(self.legs[i].transition_strides or 0 for i in range(len(self.legs))
                   if self.needs_transition(i))

    @property
    def total_strides(self) -> int:
        """Strides of the whole schedule, transitions included."""
        return sum(leg.strides for leg in self.legs) + self.transitions

    @property
    def duration(self) -> float:
        """Duration of the whole schedule, s (transitions included)."""
        return math.fsum(s.duration for s in self.strides())



def _freeform_leg_gait(d: Mapping[str, Any]) -> FreeFormGait:
    """The free-form gait of a leg dict (tp s, Om and the coefficient lists in deg), every
    value checked to be a finite number first (a huge integer, a string, a NaN: one line)."""
    for key in ("tp", "Om"):
        _check_number(d[key], key)
    for key in FREEFORM_LEG_KEYS[3:7]:
        if not isinstance(d[key], list):
            raise InputError(f"{key} must be a list of numbers (deg), got {fmt(d[key])}")
        for j, v in enumerate(d[key]):
            _check_number(v, f"{key}[{j}]")
    gait = gait_from_dict({k: d[k] for k in FREEFORM_LEG_KEYS[:7]}, "gait")
    if not isinstance(gait, FreeFormGait):  # kind = "free-form" was checked: cannot happen
        raise InputError("a free-form leg must have kind = \"free-form\"")
    return gait


def _check_number(v: Any, key: str) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise InputError(f"{key} must be a number, got {fmt(v)}")
    if not is_finite_number(v):
        raise InputError(f"{key} must be a finite number, got {fmt(v)}")


def load_schedule(path: str | Path) -> Schedule:
    """Read and validate a schedule TOML file (``[[leg]]`` tables, see the module docstring).

    Raises
    ------
    InputError
        Missing or invalid file, no leg, an unknown or missing key, a bad value; one line
        naming the file, the leg and the key.
    """
    p = Path(path)
    data = read_toml(p, "schedule file")
    check_keys(data, ["leg", "name", "description"], f"schedule file {p}")
    legs = data.get("leg")
    if not isinstance(legs, list) or not legs:
        raise InputError(f"schedule file {p}: needs at least one [[leg]] table with "
                         f"{', '.join(LEG_KEYS)}")
    return Schedule.from_dicts([_leg_gait_file(d, p, i) for i, d in enumerate(legs, start=1)],
                               f"schedule file {p}")


def _leg_gait_file(d: Any, path: Path, i: int) -> Any:
    """A ``[[leg]]`` table with ``gait = "FILE.toml"`` (relative to the schedule file) as one
    with the file's gait: Am, Om, phim, tp of a sinusoidal gait file, or ``kind =
    "free-form"`` and the coefficients (:func:`gaitopt.core.freeform.gait_dict`) of a
    free-form one (its strides run the free-form stride, and the transitions into and out of
    it blend the profiles in the free-form family, :mod:`gaitopt.model.freeform_transition`).

    Raises
    ------
    InputError
        The gait file is missing or bad, or the table also gives gait keys; one line naming
        the schedule file and the leg.
    """
    if not isinstance(d, Mapping) or "gait" not in d:
        return d
    from gaitopt.core.freeform import gait_dict
    from gaitopt.core.gaitfile import load_gait

    where = f"schedule file {path}: leg {i}"
    clash = [k for k in ("Am", "Om", "phim", "tp", "kind") if k in d]
    if clash:
        raise InputError(f"{where}: gait = FILE gives the whole gait: drop {', '.join(clash)}")
    if not isinstance(d["gait"], str):
        raise InputError(f"{where}: gait must be the name of a gait file, got {fmt(d['gait'])}")
    gfile = path.parent / d["gait"]
    try:
        gait, _ = load_gait(gfile)
    except InputError as exc:
        raise InputError(f"{where}: {exc}") from None
    rest = {k: v for k, v in d.items() if k != "gait"}
    if isinstance(gait, FreeFormGait):
        return {**rest, **gait_dict(gait)}
    return {**rest, **gait.degrees()}
