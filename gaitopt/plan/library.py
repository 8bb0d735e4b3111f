"""The gait library: the optimiser's gaits over a grid of headings and speeds, cached on disk.

For every heading of a grid the library holds the fastest gait on that heading
(:class:`gaitopt.optim.optimizer.GaitOptimizer`, a ``"max"`` speed problem) and, for each
speed fraction f < 1, the gait at f times that speed with the same period (so that a leg can
end on its target with a whole number of strides: its stride is f times as long). The
gaits keep a margin below the robot's motor speed limits (``margin``, default 15 %), so that
transitions between them and the steering loop have headroom.

The library is computed once per robot (every physical value, not only the file's name), per
settings (base problem, grid, fractions, margin) and per version of the model's and the
optimiser's code, and cached as JSON under the compile
cache folder (:func:`gaitopt.model.codegen.cache_dir`)/``library``, keyed by the hash of all
of them; writes are atomic and a damaged or foreign cache file is recomputed, never a crash.

For any heading (and fraction) the library gives:

* :meth:`GaitLibrary.gait`: the exact optimum by a warm re-solve from the nearest entry
  (:meth:`GaitOptimizer.solve` with ``warm``), a few milliseconds; cached per process;
* :meth:`GaitLibrary.interpolate`: a gait interpolated between the neighbouring entries
  (in (Am cos phim, Am sin phim, Om, tp), so that Am -> 0 is no singularity), microseconds,
  with its interpolated stride displacement: what the steering loop uses every stride.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import write_text_atomic
from gaitopt.core.gait import Gait
from gaitopt.core.problem import Problem
from gaitopt.core.results import Status
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.core.version import __version__
from gaitopt.model.codegen import cache_dir
from gaitopt.optim.optimizer import COMPILING, GaitOptimizer
from gaitopt.optim.solution import SUCCESS, GaitSolution

#: Default heading grid, deg (every 15 deg around the circle).
HEADINGS_DEG = tuple(float(h) for h in range(-180, 180, 15))
#: Default speed fractions of the fastest gait (1 first).
FRACTIONS = (1.0, 0.8, 0.6, 0.4)
#: Default margin below the motor speed limits: the sprawl motor (Ns = 540) limits the
#: lateral gaits, and a gait at its limit leaves no room to change the sprawl offset in a
#: short transition (the steering's corrections).
MARGIN = 0.15
FORMAT = "gaitopt gait library 2"
#: Passes of warm re-solves from both neighbours after the cold solves.
REFINE_PASSES = 2
_DEG = math.pi / 180


@dataclass(frozen=True)
class Entry:
    """One gait of the library.

    Attributes
    ----------
    heading_deg, fraction : float
        Grid point: the heading (deg) and the speed fraction of the fastest gait on it.
    status : str
        ``"success"``, or ``"infeasible"`` / ``"failed"`` (then there is no gait).
    gait : Gait or None
        The gait (SI units).
    velocity : ndarray, shape (2,)
        Stride velocity of its periodic orbit, m/s.
    orbit : dict
        Node states ``XL``, ``XR`` of the orbit (the warm start of a re-solve).
    multipliers : dict
        IPOPT's multipliers ``lam_g``, ``lam_x`` at the gait (the dual warm start).
    """

    heading_deg: float
    fraction: float
    status: str
    gait: Gait | None = None
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    orbit: dict[str, np.ndarray] = field(default_factory=dict)
    multipliers: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def ok(self) -> bool:
        """True when the entry has a gait."""
        return self.status == SUCCESS and self.gait is not None

    @property
    def stride(self) -> np.ndarray:
        """Foothold displacement per stride on the periodic orbit, m (velocity tp)."""
        return self.velocity * (self.gait.tp if self.gait else math.nan)

    def solution(self, problem: Problem) -> GaitSolution:
        """As a :class:`GaitSolution` (the warm start of :meth:`GaitOptimizer.solve`)."""
        return GaitSolution(status=Status(self.status), message="library entry", problem=problem,
                            gait=self.gait, velocity=self.velocity, orbit=self.orbit,
                            multipliers=self.multipliers)

    def to_json(self) -> dict[str, Any]:
        """JSON-ready dict (angles in rad, as stored)."""
        return {"heading_deg": self.heading_deg, "fraction": self.fraction,
                "status": self.status,
                "gait": None if self.gait is None else [self.gait.Am, self.gait.Om,
                                                        self.gait.phim, self.gait.tp],
                "velocity": [float(v) for v in self.velocity],
                "orbit": {k: np.asarray(v).tolist() for k, v in self.orbit.items()},
                "multipliers": {k: [float(f"{x:.6g}") for x in np.asarray(v)]  # a start: 6 digits
                                for k, v in self.multipliers.items()}}

    @classmethod
    def from_json(cls, d: dict[str, Any], nodes: int) -> Entry:
        """Rebuild from :meth:`to_json`; ValueError/KeyError/TypeError when malformed."""
        gait = None if d["gait"] is None else Gait(*(float(v) for v in d["gait"]))
        orbit = {k: np.array(d["orbit"][k], dtype=float) for k in ("XL", "XR")} if gait else {}
        for v in orbit.values():
            if v.shape != (2, nodes) or not np.isfinite(v).all():
                raise ValueError("bad orbit")
        duals = {k: np.array(v, dtype=float) for k, v in d.get("multipliers", {}).items()
                 if k in ("lam_g", "lam_x")} if gait else {}
        for v in duals.values():
            if v.ndim != 1 or not np.isfinite(v).all():
                raise ValueError("bad multipliers")
        vel = np.array(d["velocity"], dtype=float)
        if vel.shape != (2,) or (gait is not None and not np.isfinite(vel).all()):
            raise ValueError("bad velocity")
        return cls(float(d["heading_deg"]), float(d["fraction"]), str(d["status"]), gait,
                   vel, orbit, duals)


def _check_settings(headings: tuple[float, ...], fractions: tuple[float, ...],
                    margin: float) -> None:
    if len(headings) < 3 or not all(math.isfinite(h) and -180 <= h < 180 for h in headings):
        raise InputError("library headings must be at least 3 finite angles in [-180, 180) deg")
    if any(b <= a for a, b in zip(headings, headings[1:])):
        raise InputError("library headings must be increasing")
    if not fractions or fractions[0] != 1.0 or not all(0 < f <= 1 for f in fractions) or \
            any(b >= a for a, b in zip(fractions, fractions[1:])):
        raise InputError("library fractions must start at 1 and decrease, each in (0, 1]")
    if not (math.isfinite(margin) and 0 <= margin < 0.5):
        raise InputError(f"library margin = {margin!r} must be in [0, 0.5)")


def library_robot(robot: RobotParams, margin: float) -> RobotParams:
    """The robot the library optimises for: motor speed limits lowered by ``margin``."""
    return robot.replace(arm_motor_speed_max=robot.arm_motor_speed_max * (1 - margin),
                         sprawl_motor_speed_max=robot.sprawl_motor_speed_max * (1 - margin))


@cache
def code_identity() -> str:
    """SHA-256 of the model's and the optimiser's source files: a library computed by other
    equations or another NLP is not reused."""
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for folder in ("model", "optim"):
        for f in sorted((root / folder).glob("*.py")):
            h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def library_key(robot: RobotParams, problem: Problem, headings: tuple[float, ...],
                fractions: tuple[float, ...], margin: float) -> str:
    """Hash of everything a library depends on (robot values, problem, grid, the model's and
    optimiser's code, version)."""
    rob = {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot)
           if f.name not in ("source", "sha256", "name")}
    prob = {f.name: getattr(problem, f.name) for f in dataclasses.fields(problem)
            if f.name not in ("heading_deg", "speed", "name", "description")}
    text = json.dumps({"format": FORMAT, "version": __version__, "code": code_identity(),
                       "robot": rob, "problem": prob,
                       "headings": headings, "fractions": fractions, "margin": margin},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


class GaitLibrary:
    """Fastest gaits (and slower ones) over a grid of headings, with warm re-solves.

    Parameters
    ----------
    robot : RobotParams, optional
        The robot (default: the paper's).
    problem : Problem, optional
        Base problem: bounds, weights and solver settings (its target is replaced).
    headings_deg : sequence of float
        Heading grid, deg, increasing in [-180, 180).
    fractions : sequence of float
        Speed fractions of the fastest gait, starting at 1, decreasing.
    margin : float
        Fraction below the motor speed limits the gaits keep (0 <= margin < 0.5).
    cache : bool
        Read and write the disk cache.
    compiled : bool
        Solve with the NLP compiled to C (:mod:`gaitopt.optim.compiled_nlp`; compiled once per
        machine and robot, about 10 s), else in CasADi's evaluator (same gaits, slower).
    progress : callable, optional
        ``progress(done, total, text)`` while computing.

    Raises
    ------
    InputError
        For bad settings.
    """

    def __init__(self, robot: RobotParams | None = None, problem: Problem | None = None,
                 headings_deg: tuple[float, ...] = HEADINGS_DEG,
                 fractions: tuple[float, ...] = FRACTIONS, margin: float = MARGIN,
                 cache: bool = True, compiled: bool = True,
                 progress: Callable[[int, int, str], None] | None = None) -> None:
        self.robot = load_robot() if robot is None else robot
        self.problem = Problem() if problem is None else problem
        self.headings = tuple(float(h) for h in headings_deg)
        self.fractions = tuple(float(f) for f in fractions)
        self.margin = float(margin)
        _check_settings(self.headings, self.fractions, self.margin)
        self.key = library_key(self.robot, self.problem, self.headings, self.fractions,
                               self.margin)
        self.path = cache_dir() / "library" / f"gaits_{self.key}.json"
        self.progress = progress
        self.compiled = bool(compiled)
        self._optimizer: GaitOptimizer | None = None  # built on first use (see optimizer)
        self._solved: dict[tuple[float, float], GaitSolution] = {}
        t0 = time.perf_counter()
        entries = self._read() if cache else None
        self.loaded_from_cache = entries is not None
        if entries is None:
            entries = self._compute()
            if cache:
                self._write(entries)
        self.entries = entries
        self.build_time_s = time.perf_counter() - t0
        self._table = self._tabulate()

    @property
    def optimizer(self) -> GaitOptimizer:
        """The library robot's optimiser (compiled when ``compiled``), built on first use: a
        library read from the disk cache and only interpolated (the steering) needs none."""
        if self._optimizer is None:
            progress = self.progress
            self._optimizer = GaitOptimizer(  # the library draws its own bar over the solves
                library_robot(self.robot, self.margin), self.problem.nodes_per_phase,
                compiled=self.compiled,
                on_compile=lambda: progress and progress(0, 1, COMPILING))
        return self._optimizer

    # -------------------------------------------------------------- cache
    def _read(self) -> dict[tuple[float, float], Entry] | None:
        try:
            data = json.loads(self.path.read_text(encoding="utf-8"))
            if data.get("format") != FORMAT or data.get("key") != self.key:
                return None
            entries = {}
            for d in data["entries"]:
                e = Entry.from_json(d, self.problem.nodes_per_phase)
                entries[(e.heading_deg, e.fraction)] = e
            want = {(h, f) for h in self.headings for f in self.fractions}
            return entries if set(entries) == want else None
        except (OSError, ValueError, KeyError, TypeError, AttributeError, InputError):
            return None  # missing, damaged or foreign: recompute

    def _write(self, entries: dict[tuple[float, float], Entry]) -> None:
        data = {"format": FORMAT, "key": self.key, "gaitopt_version": __version__,
                "robot": {"name": self.robot.name, "file": self.robot.source},
                "headings_deg": self.headings, "fractions": self.fractions,
                "margin": self.margin,
                "units": {"gait": "Am, Om, phim in rad; tp in s", "velocity": "m/s",
                          "orbit": "theta rad, theta_dot rad/s at the shooting nodes"},
                "entries": [e.to_json() for e in entries.values()]}
        try:
            self.path.parent.mkdir(parents=True, exist_ok=True)
            write_text_atomic(self.path, json.dumps(data) + "\n")
        except OSError:
            pass  # an unwritable cache only costs the recomputation next time

    # -------------------------------------------------------------- compute
    def _problem(self, heading: float, speed: float | None = None,
                 tp: float | None = None) -> Problem:
        fields = {f.name: getattr(self.problem, f.name) for f in dataclasses.fields(Problem)}
        fields.update(heading_deg=float(heading), speed=speed, name="library")
        if tp is not None:  # the period held (to rounding: the robot's bounds may bind)
            fields["tp_s"] = (tp * (1 - 1e-7), tp * (1 + 1e-7))
        return Problem(**fields)

    def _compute(self) -> dict[tuple[float, float], Entry]:
        H, F = len(self.headings), len(self.fractions)
        # every solve is a unit of the bar: the fastest cold solves, two passes of warm
        # re-solves from both neighbours, the slower fractions
        total = H + REFINE_PASSES * 2 * H + H * (F - 1)
        done = 0

        def tick(text: str) -> None:
            if self.progress:
                self.progress(done, total, f"gait library: {text}")

        fastest: dict[float, GaitSolution] = {}
        for h in self.headings:
            tick(f"fastest on {h:g} deg")
            fastest[h] = self.optimizer.solve(self._problem(h))
            done += 1
        # a cold solve can stop on a slower local optimum: try the neighbours' orbits too
        for k in range(REFINE_PASSES):
            for i, h in enumerate(self.headings):
                for j in (i - 1, (i + 1) % len(self.headings)):
                    tick(f"neighbours of {h:g} deg (pass {k + 1}/{REFINE_PASSES})")
                    done += 1
                    nb = fastest[self.headings[j]]
                    if nb.status != SUCCESS:
                        continue
                    cand = self.optimizer.solve(self._problem(h), warm=nb)
                    cur = fastest[h]
                    if cand.status == SUCCESS and (cur.status != SUCCESS
                                                   or cand.speed > cur.speed * (1 + 1e-6)):
                        fastest[h] = cand
        entries: dict[tuple[float, float], Entry] = {}
        for h in self.headings:
            best = fastest[h]
            entries[(h, 1.0)] = _entry(h, 1.0, best)
            prev = best
            for f in self.fractions[1:]:
                tick(f"{f:g} of the fastest on {h:g} deg")
                done += 1
                if best.status != SUCCESS or best.gait is None:  # (a success has a gait)
                    entries[(h, f)] = Entry(h, f, best.status)
                    continue
                sol = self.optimizer.solve(self._problem(h, f * best.speed, best.gait.tp),
                                           warm=prev)
                entries[(h, f)] = _entry(h, f, sol)
                if sol.status == SUCCESS:
                    prev = sol
        if self.progress:
            self.progress(total, total, "gait library done")
        return entries

    # -------------------------------------------------------------- queries
    def _tabulate(self) -> dict[str, np.ndarray]:
        H, F = len(self.headings), len(self.fractions)
        vals = np.full((H, F, 6), np.nan)  # Am cos phim, Am sin phim, Om, tp, stride x, y
        for i, h in enumerate(self.headings):
            for j, f in enumerate(self.fractions):
                e = self.entries[(h, f)]
                g = e.gait
                if e.ok and g is not None:
                    vals[i, j] = [g.Am * math.cos(g.phim), g.Am * math.sin(g.phim), g.Om, g.tp,
                                  *e.stride]
        return {"vals": vals}

    def _bracket(self, heading_deg: float) -> tuple[int, int, float]:
        hs = np.array(self.headings)
        h = (heading_deg + 180) % 360 - 180
        i1 = int(np.searchsorted(hs, h, side="right")) % len(hs)
        i0 = (i1 - 1) % len(hs)
        span = (hs[i1] - hs[i0]) % 360 or 360.0
        return i0, i1, float(((h - hs[i0]) % 360) / span)

    def interpolate(self, heading_deg: float, fraction: float = 1.0
                    ) -> tuple[Gait, np.ndarray] | None:
        """A gait between the grid's entries and its interpolated stride displacement (m).

        Linear in the heading and in the speed fraction, in the coordinates (Am cos phim,
        Am sin phim, Om, tp). None when a neighbouring entry has no gait.
        """
        if not (math.isfinite(heading_deg) and math.isfinite(fraction)):
            return None
        i0, i1, a = self._bracket(heading_deg)
        fr = np.array(self.fractions)[::-1]  # increasing
        f = float(np.clip(fraction, fr[0], 1.0))
        k1 = int(np.clip(np.searchsorted(fr, f), 1, len(fr) - 1)) if len(fr) > 1 else 0
        k0 = max(k1 - 1, 0)
        b = 0.0 if fr[k1] == fr[k0] else (f - fr[k0]) / (fr[k1] - fr[k0])
        j0, j1 = len(fr) - 1 - k0, len(fr) - 1 - k1  # back to the stored order
        V = self._table["vals"]
        v = ((1 - a) * ((1 - b) * V[i0, j0] + b * V[i0, j1])
             + a * ((1 - b) * V[i1, j0] + b * V[i1, j1]))
        if not np.isfinite(v).all():
            return None
        Am = math.hypot(v[0], v[1])
        phim = math.atan2(v[1], v[0]) % (2 * math.pi) if Am > 1e-9 else math.pi
        return Gait(Am, v[2], phim, v[3]), v[4:6].copy()

    def gait(self, heading_deg: float, fraction: float = 1.0) -> GaitSolution:
        """The library's gait for any heading: a warm re-solve from the nearest entry.

        ``fraction`` = 1 is the fastest gait on the heading; f < 1 the gait at f times its
        speed with the same period. Cached per process.

        Returns
        -------
        GaitSolution
            Status ``"infeasible"`` when the heading (or speed) cannot be reached.
        """
        if not (math.isfinite(heading_deg) and math.isfinite(fraction) and 0 < fraction <= 1):
            raise InputError(f"heading {heading_deg!r} deg and fraction {fraction!r} must be "
                             "finite, the fraction in (0, 1]")
        key = (round(float(heading_deg), 9), round(float(fraction), 9))
        if key in self._solved:
            return self._solved[key]
        problem = self._problem(heading_deg)
        best = self._solved.get((key[0], 1.0))
        if best is None:
            best = self._warm_solve(problem, heading_deg, 1.0)
            self._solved[(key[0], 1.0)] = best
        if fraction < 1.0 and best.status == SUCCESS and best.gait is not None:
            sol = self._warm_solve(self._problem(heading_deg, fraction * best.speed,
                                                 best.gait.tp), heading_deg, fraction)
        else:
            sol = best
        self._solved[key] = sol
        return sol

    def _warm_solve(self, problem: Problem, heading_deg: float, fraction: float) -> GaitSolution:
        """A re-solve warm from the entries around (heading, fraction), else the nearest
        feasible one, else cold."""
        start = self._start(heading_deg, fraction)
        if start is None:
            cands = [e for (h, f), e in self.entries.items() if f == 1.0 and e.ok]
            if not cands:
                return self.optimizer.solve(problem)
            start = min(cands, key=lambda e: abs((e.heading_deg - heading_deg + 180) % 360
                                                  - 180))
        return self.optimizer.solve(problem, warm=start.solution(problem), warm_duals=True)

    def _start(self, heading_deg: float, fraction: float) -> Entry | None:
        """A warm start between the grid's entries: the interpolated gait (:meth:`interpolate`)
        with the entries' orbits blended the same way; None when a neighbour has no gait."""
        got = self.interpolate(heading_deg, fraction)
        if got is None:
            return None
        gait, stride = got
        i0, i1, a = self._bracket(heading_deg)
        j = int(np.argmin(np.abs(np.array(self.fractions) - fraction)))
        e0 = self.entries[(self.headings[i0], self.fractions[j])]
        e1 = self.entries[(self.headings[i1], self.fractions[j])]
        if not (e0.ok and e1.ok):
            return None
        orbit = {k: (1 - a) * e0.orbit[k] + a * e1.orbit[k] for k in ("XL", "XR")}
        duals = {k: (1 - a) * e0.multipliers[k] + a * e1.multipliers[k]
                 for k in ("lam_g", "lam_x") if k in e0.multipliers and k in e1.multipliers
                 and e0.multipliers[k].shape == e1.multipliers[k].shape}
        return Entry(heading_deg, fraction, SUCCESS, gait, stride / gait.tp, orbit, duals)

    def summary(self) -> list[dict[str, Any]]:
        """Per heading: the fastest speed (m/s), its gait (deg, s) and the feasible fractions."""
        out = []
        for h in self.headings:
            e = self.entries[(h, 1.0)]
            out.append({"heading_deg": h, "status": e.status,
                        "speed": float(np.hypot(*e.velocity)) if e.ok else None,
                        "gait": e.gait.degrees() if e.ok and e.gait is not None else None,
                        "fractions": [f for f in self.fractions if self.entries[(h, f)].ok]})
        return out


def _entry(h: float, f: float, sol: GaitSolution) -> Entry:
    if sol.status != SUCCESS or sol.gait is None:
        return Entry(h, f, str(sol.status))
    if not isinstance(sol.gait, Gait):
        raise TypeError("a gait library holds sinusoidal gaits")
    return Entry(h, f, SUCCESS, sol.gait, np.asarray(sol.velocity, float),
                 {k: np.asarray(v, float) for k, v in sol.orbit.items()},
                 {k: np.asarray(v, float) for k, v in sol.multipliers.items()})
