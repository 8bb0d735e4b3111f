"""The optimiser's NLP by name: problem parameters, objective terms, constraint blocks, goals.

Each piece of the gait NLP is one entry of a table here, so adding an objective term, a
constraint or a problem type touches one place:

* :data:`PARAMS`: the NLP's parameters (set per solve, no rebuild): the heading's unit
  vector d and normal n, the target speed, the robot's physical parameters
  (:data:`gaitopt.model.PHYS_NAMES`) and one weight per objective term;
* :data:`TERMS`: objective terms, each an expression of the :class:`Context`; the objective
  is the weighted sum, the speed terms in units of :data:`V_REF`;
* :data:`BLOCKS`: constraint blocks (rows of g) with their bounds, unit and the scale from
  the NLP's value to the user's unit (for reports of active constraints): the orbit's
  defects, the targets, the sprawl range and motor speed, and the hardware limits (motor
  voltage and current at every RK4 step of the orbit, claw engagement at each grab);
* :data:`GOALS`: problem types: which term weights are on and which target constraints
  (heading, speed) are enforced.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.problem import Problem
from gaitopt.core.robot import RobotParams
from gaitopt.optim.limits import DEG, RPM, Limits

V_REF = 0.1  # m/s, scale of the speed terms of the objective
MIN_SPEED = 1e-4  # m/s: an orbit slower than this along its heading stands still
#: IPOPT's settings for every gait NLP (limited-memory Hessian: first derivatives only, its
#: update solved in one extended KKT system, 20 % faster here than IPOPT's default
#: Sherman-Morrison-Woodbury solves, same iterates; the parameters' multipliers, never
#: used, are not computed).
IPOPT_OPTIONS: dict[str, Any] = {"expand": True, "print_time": False, "calc_lam_p": False,
                 "ipopt.print_level": 0,
                 "ipopt.sb": "yes", "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-10,
                 "ipopt.max_iter": 150, "ipopt.hessian_approximation": "limited-memory",
                 "ipopt.limited_memory_aug_solver": "extended"}
#: Added for a primal-dual warm start (multipliers of a neighbouring solution given): start
#: near the central path, close to the bounds the neighbour was on.
WARM_DUAL_OPTIONS = {"ipopt.warm_start_init_point": "yes", "ipopt.mu_init": 1e-3,
                     "ipopt.warm_start_bound_push": 1e-4,
                     "ipopt.warm_start_mult_bound_push": 1e-4,
                     "ipopt.warm_start_slack_bound_push": 1e-4}
#: IPOPT return statuses that count as converged.
CONVERGED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
SWING_REF = 10 * DEG  # rad, scale of the swing regularisation
INF = math.inf


@dataclass(frozen=True)
class Term:
    """One objective term: ``weight * expr(context)``; its weight is the NLP parameter w_<name>."""

    name: str
    doc: str
    expr: Callable[[Context], Any]


@dataclass(frozen=True)
class Block:
    """One block of constraint rows ``lo <= expr(context) <= hi``.

    Attributes
    ----------
    name : str
        Identifier (JSON ``name`` of an active constraint).
    label : str
        Human name, e.g. ``"sprawl motor speed"``.
    unit : str
        The user's unit of the value and the bound.
    scale : callable
        ``scale(robot)``: user units per NLP unit of the rows.
    expr : callable
        ``expr(context)``: the rows (CasADi column).
    bounds : callable
        ``bounds(limits)``: (lower, upper), NLP units, scalars or one per row.
    target : bool
        A target of the problem (enforced only when the goal asks for it, else free).
    symmetric : bool
        The rows are bounded by -limit <= row <= limit (a magnitude limit).
    per_scenario : bool
        The rows depend on the model scenario (the orbit), not on the gait alone: a robust
        NLP repeats them for every scenario.
    limit : bool
        The rows are a limit of the robot or the problem (reported when active); False for
        the orbit's own equations (the defects).
    """

    name: str
    label: str
    unit: str
    scale: Callable[[RobotParams], float]
    expr: Callable[[Context], Any]
    bounds: Callable[[Limits], tuple[Any, Any]]
    target: bool = False
    symmetric: bool = False
    per_scenario: bool = False
    limit: bool = True


@dataclass(frozen=True)
class Goal:
    """A problem type: the objective's term weights and the target blocks it enforces."""

    name: str
    weights: Callable[[Problem], dict[str, float]]
    targets: tuple[str, ...]


#: The NLP's parameters and their sizes (the weights w_<term> are added from TERMS).
BASE_PARAMS: dict[str, int] = {"direction": 2, "normal": 2, "speed": 1,
                               "phys": len(model.PHYS_NAMES)}


@dataclass
class Context:
    """The symbols one NLP is built from.

    Attributes
    ----------
    gait : dict of MX
        Am, Om, phim (rad), tp (s).
    velocity : MX
        Stride velocity of the periodic orbit, m/s.
    defects : MX
        Continuity, reset and periodicity defects.
    par : dict of MX
        The NLP parameters by name (:data:`PARAMS`).
    robot : RobotParams
        The robot of the build (drive ratios and limits are constants of the NLP).
    stride : Transcription, optional
        The transcription (dense orbit samples and the grabs), for the hardware blocks.
    """

    gait: dict[str, Any]
    velocity: Any
    defects: Any
    par: dict[str, Any]
    robot: RobotParams
    stride: Any = None
    _cache: dict[str, Any] = field(default_factory=dict, repr=False)

    @classmethod
    def of(cls, tr: Any, par: dict[str, Any], robot: RobotParams) -> Context:
        """The context of a transcription (:class:`gaitopt.optim.shooting.Transcription`)."""
        return cls(gait=tr.gait, velocity=tr.velocity, defects=tr.defects, par=par,
                   robot=robot, stride=tr)

    @property
    def p(self) -> Any:
        """The model's parameter vector (gait, then physical parameters)."""
        return ca.vertcat(*[self.gait[n] for n in model.GAIT_NAMES], self.par["phys"])

    def effort(self) -> dict[str, Any]:
        """Motor voltage (V) and current (A) along the orbit, at every RK4 step.

        :func:`gaitopt.model.motor_effort` at every sample of the stride. Keys ``V``, ``i``:
        all three motors (3 x P, rows left arm, right arm, sprawl); ``V_arm``, ``i_arm``: the
        attached arm's motor at every sample, then the swinging arm's at the start of each
        phase (unloaded at a constant speed, its effort is constant over the phase);
        ``V_sprawl``, ``i_sprawl``: the sprawl motor at every sample.
        """
        if "effort" not in self._cache:
            tr, r = self.stride, self.robot
            n = tr.points.shape[1]
            sides = np.array(tr.point_sides).ravel()
            consts = (self.p, np.array([r.home_sprawl, r.N, r.Ns]), model.motor_vector(r))
            Vs, Is = [], []
            for sd in (model.LEFT, model.RIGHT):  # a graph per hand: the other arm unloaded
                cols = np.flatnonzero(sides == sd)
                a, b = int(cols[0]), int(cols[-1]) + 1
                if not np.array_equal(cols, np.arange(a, b)):
                    raise ValueError("the stride's samples must be grouped by phase")
                out = model.motor_effort(sd).map(b - a)(tr.points[:, a:b],
                                                        tr.point_times[:, a:b], *consts)
                Vs.append(out[0])
                Is.append(out[1])
            V, i = ca.horzcat(*Vs), ca.horzcat(*Is)
            rows = [(0 if sd > 0 else 1, j) for j, sd in enumerate(sides)]
            firsts = [j for j in range(n) if j == 0 or sides[j] != sides[j - 1]]
            rows += [(1 if sides[j] > 0 else 0, j) for j in firsts]  # the swinging arm

            def pick(M: ca.MX) -> ca.MX:
                return ca.vertcat(*[M[a, j] for a, j in rows])

            self._cache["effort"] = {"V": V, "i": i, "V_arm": pick(V), "i_arm": pick(i),
                                     "V_sprawl": V[2, :].T, "i_sprawl": i[2, :].T}
        return self._cache["effort"]

    def grabs(self) -> dict[str, Any]:
        """The grabbing hand at the two switches (:func:`gaitopt.model.grab_velocity`):
        ``v`` (2 x 2, m/s, one column per grab), ``rise``, ``speed`` and ``hook`` (1 x 2,
        m/s; the hook speed: along the arm, away from the body)."""
        if "grab" not in self._cache:
            tr = self.stride
            v, rise, speed, hook, _ = model.grab_velocity().map(2)(
                tr.switch_states, tr.switch_sides, tr.switch_times, self.p)
            self._cache["grab"] = {"v": v, "rise": rise, "speed": speed, "hook": hook}
        return self._cache["grab"]

    def grab_hook(self) -> Any:
        """Hook speed of the grabbing hand at the two switches (1 x 2, m/s)."""
        return self.grabs()["hook"]

    def rms_current(self) -> Any:
        """RMS current of each motor over the stride (3 x 1, A): the trapezoidal mean of
        i^2 over each phase's RK4 steps (both phases last tp / 2)."""
        i2 = self.effort()["i"] ** 2
        n = i2.shape[1] // 2  # samples per phase, both ends included
        per_phase = [(ca.sum2(i2[:, k * n:(k + 1) * n])
                      - (i2[:, k * n] + i2[:, (k + 1) * n - 1]) / 2) / (n - 1) for k in (0, 1)]
        return ca.sqrt((per_phase[0] + per_phase[1]) / 2)

    @property
    def along(self) -> Any:
        """Velocity along the heading, v . d (m/s)."""
        return ca.dot(self.velocity, self.par["direction"])

    @property
    def across(self) -> Any:
        """Velocity across the heading, v . n (m/s)."""
        return ca.dot(self.velocity, self.par["normal"])

    def peak_speeds(self) -> dict[str, Any]:
        """Peak motor-shaft speeds, rad/s (:func:`gaitopt.model.peak_motor_speeds`)."""
        r = self.robot
        return model.peak_motor_speeds(self.gait["Am"], self.gait["tp"], r.N, r.Ns)


def _motor_speed_term(c: Context) -> Any:
    pk, r = c.peak_speeds(), c.robot
    return (pk["sprawl"] / r.sprawl_motor_speed_max) ** 2 + (pk["arm"] / r.arm_motor_speed_max) ** 2


TERMS: tuple[Term, ...] = (
    Term("fastest", "minus the speed along the heading, in units of V_REF",
         lambda c: -c.along / V_REF),
    Term("target", "squared miss of the target velocity (speed d), in units of V_REF",
         lambda c: ((c.along - c.par["speed"]) / V_REF) ** 2 + (c.across / V_REF) ** 2),
    Term("closest_heading", "minus the cosine between the velocity and the heading",
         lambda c: -c.along / ca.sqrt(ca.dot(c.velocity, c.velocity) + 1e-8)),
    Term("swing", "(Am / 10 deg)^2: prefer a gentler sprawl swing",
         lambda c: (c.gait["Am"] / SWING_REF) ** 2),
    Term("motor_speed", "sum of the squared peak motor speeds over their limits",
         _motor_speed_term),
)

#: All NLP parameters: the base ones and one weight per objective term.
PARAMS: dict[str, int] = {**BASE_PARAMS, **{f"w_{t.name}": 1 for t in TERMS}}

def _hardware(lim: Limits) -> tuple[float, float]:
    return (-1.0, 1.0) if lim.hardware else (-INF, INF)


def _volts(r: RobotParams) -> float:
    return r.voltage_margin * r.voltage_max


BLOCKS: tuple[Block, ...] = (
    Block("defects", "periodic orbit defects", "rad, rad/s", lambda r: 1.0,
          lambda c: c.defects, lambda lim: (0.0, 0.0), per_scenario=True, limit=False),
    Block("heading", "velocity across the heading", "m/s", lambda r: 1.0,
          lambda c: c.across, lambda lim: (0.0, 0.0), target=True),
    Block("speed", "speed along the heading minus the target", "m/s", lambda r: 1.0,
          lambda c: c.along - c.par["speed"], lambda lim: (0.0, 0.0), target=True),
    Block("sprawl_min", "minimum sprawl Om - Am", "deg", lambda r: 1 / DEG,
          lambda c: c.gait["Om"] - c.gait["Am"], lambda lim: (lim.sprawl[0], INF)),
    Block("sprawl_max", "maximum sprawl Om + Am", "deg", lambda r: 1 / DEG,
          lambda c: c.gait["Om"] + c.gait["Am"], lambda lim: (-INF, lim.sprawl[1])),
    Block("sprawl_motor_speed", "sprawl motor speed", "rpm",
          lambda r: r.sprawl_motor_speed_max * RPM,
          lambda c: c.peak_speeds()["sprawl"] / c.robot.sprawl_motor_speed_max,
          lambda lim: (-INF, 1.0)),
    # the hardware limits, normalised by the robot's values (the NLP is built per robot)
    Block("arm_motor_voltage", "arm motor voltage", "V", _volts,
          lambda c: c.effort()["V_arm"] / _volts(c.robot), _hardware, symmetric=True,
          per_scenario=True),
    Block("sprawl_motor_voltage", "sprawl motor voltage", "V", _volts,
          lambda c: c.effort()["V_sprawl"] / _volts(c.robot), _hardware, symmetric=True,
          per_scenario=True),
    Block("arm_motor_current", "arm motor peak current", "A", lambda r: r.current_peak_max,
          lambda c: c.effort()["i_arm"] / c.robot.current_peak_max, _hardware,
          symmetric=True, per_scenario=True),
    Block("sprawl_motor_current", "sprawl motor peak current", "A",
          lambda r: r.current_peak_max,
          lambda c: c.effort()["i_sprawl"] / c.robot.current_peak_max, _hardware,
          symmetric=True, per_scenario=True),
    Block("motor_rms_current", "motor RMS current", "A", lambda r: r.current_rms_max,
          lambda c: c.rms_current() / c.robot.current_rms_max,
          lambda lim: (-INF, 1.0) if lim.hardware else (-INF, INF), per_scenario=True),
    Block("claw_grab", "grab hook speed", "m/s", lambda r: 1.0, lambda c: c.grab_hook(),
          lambda lim: (-INF, lim.grab_hook_max), per_scenario=True),
)


def _regularisers(pr: Problem) -> dict[str, float]:
    return {"swing": pr.swing_weight, "motor_speed": pr.motor_speed_weight}


GOALS: dict[str, Goal] = {
    # maximise v . d on the heading (v . n = 0), plus the regularisers
    "fastest": Goal("fastest", lambda pr: {"fastest": 1.0, **_regularisers(pr)}, ("heading",)),
    # v = speed d as constraints; the objective is the regularisation alone
    "speed": Goal("speed", _regularisers, ("heading", "speed")),
    # when the target is unreachable: the closest heading, or the closest velocity
    "closest_heading": Goal("closest_heading", lambda pr: {"closest_heading": 1.0}, ()),
    "closest_velocity": Goal("closest_velocity", lambda pr: {"target": 1.0}, ()),
}


def symbols(**given: ca.MX) -> dict[str, ca.MX]:
    """MX symbols of :data:`PARAMS` (fresh, or ``given`` by name) and their concatenation
    (key ``"all"``, the NLP's parameter vector)."""
    for name, sym in given.items():
        if name not in PARAMS or sym.numel() != PARAMS[name]:
            raise KeyError(f"{name!r} is not an NLP parameter of size {PARAMS.get(name)}")
    par = {name: given.get(name, ca.MX.sym(name, n)) for name, n in PARAMS.items()}
    par["all"] = ca.vertcat(*[par[k] for k in PARAMS])
    return par


def param_slice(name: str) -> slice:
    """Where the NLP parameter ``name`` sits in the parameter vector."""
    at = 0
    for key, n in PARAMS.items():
        if key == name:
            return slice(at, at + n)
        at += n
    raise KeyError(f"{name!r} is not an NLP parameter ({', '.join(PARAMS)})")


def parameter_values(goal: Goal, problem: Problem, robot: RobotParams,
                     phys: np.ndarray | None = None) -> np.ndarray:
    """The numeric NLP parameter vector of a goal and problem (order of :data:`PARAMS`).

    ``phys`` replaces the robot's physical parameters (a model scenario).
    """
    psi = problem.heading_deg * DEG
    weights = goal.weights(problem)
    unknown = set(weights) - {t.name for t in TERMS}
    if unknown:
        raise KeyError(f"goal {goal.name} weights unknown terms {sorted(unknown)}")
    values = {"direction": [math.cos(psi), math.sin(psi)],
              "normal": [-math.sin(psi), math.cos(psi)],
              "speed": [0.0 if problem.speed is None else problem.speed],
              "phys": model.phys_vector(robot) if phys is None else phys,
              **{f"w_{t.name}": [weights.get(t.name, 0.0)] for t in TERMS}}
    return np.concatenate([np.asarray(values[k], float).ravel() for k in PARAMS])


def objective(c: Context) -> Any:
    """The weighted sum of :data:`TERMS`."""
    return sum(c.par[f"w_{t.name}"] * t.expr(c) for t in TERMS)


@dataclass(frozen=True)
class Rows:
    """Where each block's rows sit in g."""

    slices: dict[str, slice]

    @property
    def total(self) -> int:
        """Number of constraint rows."""
        return max((s.stop for s in self.slices.values()), default=0)


def constraints(c: Context, blocks: tuple[Block, ...] = BLOCKS) -> tuple[Any, Rows]:
    """All constraint rows of the blocks, stacked, and their positions."""
    exprs, slices, at = [], {}, 0
    for b in blocks:
        e = ca.vec(b.expr(c))
        slices[b.name] = slice(at, at + e.numel())
        at += e.numel()
        exprs.append(e)
    return ca.vertcat(*exprs), Rows(slices)


def constraint_bounds(rows: Rows, lim: Limits, goal: Goal | None,
                      blocks: tuple[Block, ...] = BLOCKS) -> tuple[np.ndarray, np.ndarray]:
    """lbg, ubg: each block's bounds; a target block not in the goal is left free."""
    lbg, ubg = np.full(rows.total, -INF), np.full(rows.total, INF)
    targets = goal.targets if goal is not None else ()
    for b in blocks:
        if b.target and b.name not in targets:
            continue
        lo, hi = b.bounds(lim)
        lbg[rows.slices[b.name]], ubg[rows.slices[b.name]] = lo, hi
    return lbg, ubg
