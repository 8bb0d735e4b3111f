"""Optimising the motors' profiles: free-form gaits for speed, energy and wall force.

:class:`ProfileOptimizer` solves the multiple-shooting NLP of a free-form stride
(:mod:`gaitopt.optim.profile_shooting`, :mod:`gaitopt.optim.profile_terms`) with the
profile coefficients as decision variables, under every limit of the sinusoidal NLP (motor
voltage and current along the orbit, the claws, the claw closing time in the tp bound, the
motor speeds, the sprawl range) plus a crank that never reverses (its rate at least
``crank_rate_min`` times its mean). It is started from a given orbit (one IPOPT start, no
seeding sweep): the answers are built by :func:`optimize_gait`:

1. the best sinusoid: :class:`gaitopt.optim.optimizer.GaitOptimizer` (fastest, or at the
   target speed); for the energy and wall-force objectives the sinusoidal family's own
   optimum of that objective, from every converged start of that solve (the sinusoid is
   the free-form NLP with one harmonic and a constant crank rate, ``sinusoid=True``);
2. the free-form optimum, warm-started from it: the warm start is feasible in the free-form
   NLP, so the answer cannot be worse; it is checked (its objective, measured by the same
   figures as every answer, against the sinusoid's) and the sinusoid is the answer if the
   free-form solve fails or comes out worse.

Every answer is verified as the sinusoidal ones are: a forward simulation from the upright
start and the Floquet multipliers of the free-form stride map.

The kinematic limits are rows at a grid of phases and at watched phases (NLP parameters)
that are moved onto the profiles' true extremes between IPOPT solves, until the extremes
meet the limits (at most :data:`EXCHANGE_ROUNDS` solves): the limits then hold everywhere,
as :meth:`gaitopt.core.freeform.FreeFormGait.check_limits` checks them.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, cast

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.freeform import FreeFormGait, profile_extremes
from gaitopt.core.gait import Gait
from gaitopt.core.problem import Problem
from gaitopt.core.robot import MOTORS, RobotParams, load_robot
from gaitopt.optim import profile_terms as pt
from gaitopt.optim import terms
from gaitopt.optim.active import active_constraints
from gaitopt.optim.limits import DEG, RPM, Limits, check_nodes, limits
from gaitopt.optim.optimizer import GaitOptimizer
from gaitopt.optim.profile_options import (
    DEFAULT_CRANK_RATE_MIN,
    OBJECTIVES,
    check_crank_rate,
    check_harmonics,
    check_objective,
)
from gaitopt.optim.profile_shooting import F_REF, profile_stride, profile_stride_map
from gaitopt.optim.report import grab_list
from gaitopt.optim.seeds import Start, ipopt_run
from gaitopt.optim.solution import FAILED, SUCCESS, GaitSolution
from gaitopt.optim.terms import INF, IPOPT_OPTIONS, V_REF, WARM_DUAL_OPTIONS
from gaitopt.sim.freeform import simulate_gait
from gaitopt.sim.sinusoid import steady_velocity

#: Bound on every crank coefficient c_k, d_k (rad).
CRANK_COEF_MAX = 1.0
#: Most IPOPT solves of one answer that move the watched phases onto the extremes.
EXCHANGE_ROUNDS = pt.WATCH_ROUNDS
#: The free-form NLP's kinematic bounds are tightened by these margins (sprawl rad, 0.006
#: deg; motor speeds relative; crank rate, a multiple of its mean, absolute): between the
#: constraint phases a profile can exceed its rows by max|f''| / (8 GRID^2), which the
#: margins cover for the profiles seen; the solution's true extremes are then checked
#: against the robot's limits themselves.
SPRAWL_MARGIN, SPEED_MARGIN, CRANK_MARGIN = 1e-4, 1e-4, 1e-2
#: The epigraph variable's value when the wall force is not the objective (inactive rows).
PEAK_FREE = 1e6
#: IPOPT settings of the free-form NLP: the sinusoidal NLP's, with more iterations (a
#: larger NLP, started from the sinusoid's corner of it).
PROFILE_IPOPT = {**IPOPT_OPTIONS, "ipopt.max_iter": 500, "ipopt.tol": 1e-7,
                 "ipopt.acceptable_tol": 1e-5, "ipopt.acceptable_iter": 10}
#: The primal-dual warm start of the free-form NLP: from a neighbour's KKT point, with the
#: slacks and multipliers pushed 0.1 off their bounds (a free-form optimum lies far from the
#: sinusoid it starts from; hugging the sinusoid's active set with a tiny barrier, as
#: 1e-4 pushes do, takes four times the iterations here).
PROFILE_WARM = {**WARM_DUAL_OPTIONS, "ipopt.warm_start_bound_push": 1e-1,
                "ipopt.warm_start_mult_bound_push": 1e-1,
                "ipopt.warm_start_slack_bound_push": 1e-1}
#: ... and from a near neighbour's (the next point of a front, another exchange round).
PROFILE_NEAR = {**WARM_DUAL_OPTIONS, "ipopt.warm_start_bound_push": 1e-3,
                "ipopt.warm_start_mult_bound_push": 1e-3,
                "ipopt.warm_start_slack_bound_push": 1e-3}
_WARM = {False: {}, "far": PROFILE_WARM, "near": PROFILE_NEAR}
_GOALS = {"fastest": terms.Goal("fastest", lambda pr: {}, ("heading",)),
          "at_speed": terms.Goal("at_speed", lambda pr: {}, ("heading", "speed"))}


@dataclass
class ProfileStart:
    """Where a profile solve starts: a profile vector and the orbit's node states."""

    w: np.ndarray
    XL: np.ndarray
    XR: np.ndarray
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None

    @classmethod
    def of(cls, sol: GaitSolution, prof: ProfileOptimizer,
           sinusoid: GaitOptimizer | None = None) -> ProfileStart:
        """The start of a solution of either family for ``prof``'s NLP, with its
        multipliers: a solution of ``prof``'s own NLP keeps them, one of another profile NLP
        (other K) has them re-indexed, one of the sinusoidal NLP (``sinusoid``) mapped by
        :func:`sinusoid_duals`."""
        k = prof.harmonics
        g = sol.gait
        if g is None:
            raise InputError("a start needs a solution with a gait")
        ffg = g.with_harmonics(k) if isinstance(g, FreeFormGait) else \
            FreeFormGait.from_sinusoid(g, k)
        start = cls(ffg.vector(k), np.asarray(sol.orbit["XL"]), np.asarray(sol.orbit["XR"]))
        lam_g = np.asarray(sol.multipliers.get("lam_g", ()), float).ravel()
        lam_x = np.asarray(sol.multipliers.get("lam_x", ()), float).ravel()
        if lam_g.size != prof.rows.total and lam_g.size == prof.rows.total + len(
                pt.SINUSOID_BLOCKS):  # the sinusoidal profile NLP's: drop its exact rows
            lam_g = lam_g[:prof.rows.total]
        elif lam_g.size + len(pt.SINUSOID_BLOCKS) == prof.rows.total:  # and the other way
            lam_g = np.concatenate([lam_g, np.zeros(len(pt.SINUSOID_BLOCKS))])
        if lam_g.size == prof.rows.total:  # a profile NLP's (the rows are the same for any K)
            k0 = (lam_x.size - 4 * prof.nodes - 3) // 4
            if lam_x.size == 2 + 4 * k0 + 4 * prof.nodes + 1 and k0 <= k:
                x = np.zeros(prof.n_z)
                x[:2] = lam_x[:2]
                for i in range(4):
                    x[2 + i * k:2 + i * k + k0] = lam_x[2 + i * k0:2 + (i + 1) * k0]
                x[2 + 4 * k:] = lam_x[2 + 4 * k0:]
                start.lam_g, start.lam_x = lam_g, x
        elif sinusoid is not None and lam_g.size == sinusoid.rows.total:
            sides = np.array(sinusoid.transcription.point_sides).ravel()
            start.lam_g, start.lam_x = sinusoid_duals(lam_g, lam_x, sinusoid.rows, sides, prof)
        return start


def sinusoid_duals(lam_g: np.ndarray, lam_x: np.ndarray, rows: terms.Rows, sides: np.ndarray,
                   prof: ProfileOptimizer) -> tuple[np.ndarray, np.ndarray]:
    """The multipliers of a sinusoidal NLP's solution (:class:`GaitOptimizer`, rows
    ``rows``, samples on hands ``sides``) as a start for the free-form NLP ``prof``.

    The sinusoid is a point of the free-form NLP whose active set is the sinusoid's: each
    shared row (the orbit's defects, the targets, motor voltage and current at every RK4
    step, the RMS currents, the grabs) keeps its multiplier; the sprawl-range and
    sprawl-speed multipliers go to the rows at the watched extremes (the first watch
    round), the tp and Om bounds' to the same bounds. With them IPOPT starts on the
    sinusoid's KKT point instead of wandering off from a primal start alone.
    """
    out_g = np.zeros(prof.rows.total)
    sl_f, sl_s = prof.rows.slices, rows.slices
    for name in ("defects", "heading", "speed", "sprawl_motor_voltage",
                 "sprawl_motor_current", "motor_rms_current", "claw_grab"):
        out_g[sl_f[name]] = lam_g[sl_s[name]]
    n_grid = pt.GRID  # the first watched phase of each block follows its grid rows
    for name in ("sprawl_min", "sprawl_max", "sprawl_motor_speed"):
        if f"{name}_exact" in sl_f:  # the sinusoidal family's exact rows
            out_g[sl_f[f"{name}_exact"]] = lam_g[sl_s[name]]
        else:
            out_g[sl_f[name].start + n_grid] = lam_g[sl_s[name]][0]
    sides = np.asarray(sides).ravel()
    n = len(sides)
    firsts = [j for j in range(n) if j == 0 or sides[j] != sides[j - 1]]
    for name in ("arm_motor_voltage", "arm_motor_current"):
        src = lam_g[sl_s[name]]
        dst = np.zeros(2 * n)
        for j in range(n):  # the attached arm at every sample
            dst[2 * j + (0 if sides[j] > 0 else 1)] = src[j]
        for k, j in enumerate(firsts):  # the swinging arm at each phase's start
            dst[2 * j + (1 if sides[j] > 0 else 0)] = src[n + k]
        out_g[sl_f[name]] = dst
    out_x = np.zeros(prof.n_z)
    out_x[0] = lam_x[model.INDEX["tp"]]
    out_x[1] = lam_x[model.INDEX["Om"]]
    return out_g, out_x


class ProfileOptimizer:
    """The free-form gait NLP of one robot and K harmonics; build once, solve many times.

    Parameters
    ----------
    robot : RobotParams, optional
        Default: the paper's robot.
    harmonics : int
        K, 1..:data:`gaitopt.core.freeform.K_MAX`.
    nodes_per_phase : int
        Shooting nodes per stance phase (a divisor of the 40 RK4 steps).
    sinusoid : bool
        The sinusoidal family: one harmonic of the sprawl and a constant crank rate (the
        crank coefficients fixed at 0); its answers are :class:`gaitopt.core.gait.Gait`.
    """

    def __init__(self, robot: RobotParams | None = None, harmonics: int = 4,
                 nodes_per_phase: int = 4, sinusoid: bool = False) -> None:
        check_nodes(nodes_per_phase)
        self.robot = load_robot() if robot is None else robot
        self.harmonics = 1 if sinusoid else check_harmonics(harmonics)
        self.nodes = nodes_per_phase
        self.sinusoid = bool(sinusoid)
        t0 = time.perf_counter()
        tr = profile_stride(self.nodes, self.harmonics)
        self._tr = tr
        par = pt.symbols(tr.phys)
        ctx = cast(pt.ProfileContext, pt.ProfileContext.of(tr, par, self.robot))
        self._blocks = pt.BLOCKS + (pt.SINUSOID_BLOCKS if self.sinusoid else ())
        g, self._rows = terms.constraints(ctx, self._blocks)
        eff, grab, energy = ctx.effort(), ctx.grabs(), ctx.energy()
        floquet = profile_stride_map(self.nodes, self.harmonics)(tr.XL[:, 0], tr.w, tr.phys)[1]
        self._report = ca.Function(
            "profile_report", [tr.z, par["all"]],
            [g, tr.velocity, eff["V"], eff["i"], eff["F"], grab["v"], grab["rise"],
             grab["speed"], grab["hook"], floquet, energy],
            ["z", "p"], ["g", "v", "V", "i", "F", "grab_v", "rise", "speed", "hook", "floquet",
                         "energy"])
        # one expanded NLP; the constraints' Jacobian (most of the build) is shared by the
        # solvers of both objective groups: the energy objective's gradient runs through the
        # effort at every sample, so the other objectives get an objective without it
        objectives = {"main": pt.objective(ctx, ("fastest", "wall_force", "smooth")),
                      "energy": pt.objective(ctx, ("energy", "smooth"))}
        nlp = {"x": tr.z, "f": objectives["main"], "g": g, "p": par["all"]}
        base = ca.nlpsol("profile_nlp", "ipopt", nlp, PROFILE_IPOPT)
        shared = {n: base.get_function(n) for n in ("nlp_g", "nlp_jac_g")}
        zs, ps = ca.SX.sym("x", tr.n_z), ca.SX.sym("p", par["all"].numel())
        self._solvers: dict[tuple[str, Any], ca.Function] = {("main", False): base}
        for name, f in objectives.items():
            fs = ca.Function("f", [tr.z, par["all"]], [f]).expand()(zs, ps)
            funs = {**shared, "nlp_f": ca.Function("nlp_f", [zs, ps], [fs], ["x", "p"], ["f"]),
                    "nlp_grad_f": ca.Function("nlp_grad_f", [zs, ps], [fs, ca.gradient(fs, zs)],
                                              ["x", "p"], ["f", "grad_f_x"])}
            for dual in _WARM:
                if (name, dual) in self._solvers:
                    continue
                opts: dict[str, Any] = {**PROFILE_IPOPT, **_WARM[dual], "expand": False,
                                        "cache": funs}
                self._solvers[(name, dual)] = ca.nlpsol(f"profile_nlp_{name}_{dual}", "ipopt",
                                                        {**nlp, "f": f}, opts)
        self.build_time_s = time.perf_counter() - t0

    @property
    def rows(self) -> terms.Rows:
        """Where each constraint block's rows sit in the NLP's g."""
        return self._rows

    @property
    def n_z(self) -> int:
        """Decision variables."""
        return self._tr.n_z

    # ------------------------------------------------------------------ bounds
    def _bounds(self, lim: Limits, goal: terms.Goal, objective: str) -> dict[str, np.ndarray]:
        tr, k = self._tr, self.harmonics
        lbx, ubx = np.full(tr.n_z, -INF), np.full(tr.n_z, INF)
        lbx[0], ubx[0] = lim.tp
        lbx[1], ubx[1] = lim.Om
        span = lim.sprawl[1] - lim.sprawl[0]
        lbx[2:2 + 2 * k], ubx[2:2 + 2 * k] = -span, span
        cmax = 0.0 if self.sinusoid else CRANK_COEF_MAX
        lbx[2 + 2 * k:2 + 4 * k], ubx[2 + 2 * k:2 + 4 * k] = -cmax, cmax
        if objective == "wall-force":
            lbx[-1], ubx[-1] = 0.0, INF
        else:
            lbx[-1] = ubx[-1] = PEAK_FREE
        lbg, ubg = terms.constraint_bounds(self._rows, lim, goal, self._blocks)
        if not self.sinusoid:  # (module docstring: the margins; a sinusoid needs none)
            sl = self._rows.slices
            lbg[sl["sprawl_min"]] += SPRAWL_MARGIN
            ubg[sl["sprawl_max"]] -= SPRAWL_MARGIN
            lbg[sl["crank_rate"]] += CRANK_MARGIN
            for name in ("sprawl_motor_speed", "arm_motor_speed"):
                ubg[sl[name]] *= 1 - SPEED_MARGIN
                lbg[sl[name]] *= 1 - SPEED_MARGIN
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

    def _parameters(self, problem: Problem, objective: str, regen: bool, crank_rate_min: float,
                    watch: np.ndarray) -> np.ndarray:
        psi = problem.heading_deg * DEG
        weights = {"speed": "fastest", "energy": "energy", "wall-force": "wall_force"}
        on = weights[objective] if (objective != "speed" or problem.speed is None) else None
        return pt.parameter_values({
            "direction": [math.cos(psi), math.sin(psi)],
            "normal": [-math.sin(psi), math.cos(psi)],
            "speed": [1.0 if problem.speed is None else problem.speed],
            "phys": model.phys_vector(self.robot),
            **{f"w_{t.name}": [1.0 if t.name == on else 0.0] for t in pt.TERMS},
            "regen": [1.0 if regen else 0.0], "crank_rate_min": [crank_rate_min],
            "watch": watch})

    # ------------------------------------------------------------------ solve
    def solve(self, problem: Problem, start: ProfileStart, objective: str = "speed",
              regen: bool = False, crank_rate_min: float = DEFAULT_CRANK_RATE_MIN,
              duals: bool | str = False) -> GaitSolution:
        """One answer from ``start`` (a feasible orbit of a neighbouring gait); the
        watched phases are moved onto the profiles' extremes between IPOPT solves.

        Returns
        -------
        GaitSolution
            ``success`` with the optimum, or ``failed`` with IPOPT's reason (no exception).
        """
        check_objective(objective, problem)
        crank_rate_min = check_crank_rate(crank_rate_min)
        if problem.nodes_per_phase != self.nodes:
            raise InputError(f"solver.nodes_per_phase = {problem.nodes_per_phase} differs from "
                             f"this optimiser's {self.nodes}")
        t0 = time.perf_counter()
        lim = limits(problem, self.robot)
        goal = _GOALS["at_speed" if problem.speed is not None else "fastest"]
        bounds = self._bounds(lim, goal, objective)
        tr = self._tr
        w = np.asarray(start.w, float).copy()
        if len(w) != tr.n_w:
            raise InputError(f"start has {len(w)} profile entries, this NLP {tr.n_w}")
        if self.sinusoid:
            w[2 + 2 * self.harmonics:] = 0.0
        w[0] = float(np.clip(w[0], *lim.tp))
        w[1] = float(np.clip(w[1], *lim.Om))
        watched = [self._watch(w)]
        watch = self._watch_vector(watched)
        z0 = tr.join(w, start.XL, start.XR, PEAK_FREE)
        if objective == "wall-force":
            par0 = self._parameters(problem, objective, regen, crank_rate_min, watch)
            F = np.array(self._report(z0, par0)[4])
            z0[-1] = 1.0001 * float(np.max((F**2).sum(axis=0))) / F_REF**2
        runs: list[Start] = []
        group = "energy" if objective == "energy" else "main"
        ipopt = self._solvers[(group, False)]
        warm = {}
        if duals and start.lam_g is not None and start.lam_x is not None \
                and len(start.lam_g) == self._rows.total and len(start.lam_x) == tr.n_z:
            ipopt = self._solvers[(group, "near" if duals == "near" else "far")]
            warm = {"lam_g0": start.lam_g, "lam_x0": start.lam_x}
        run = None
        for _ in range(EXCHANGE_ROUNDS):
            par = self._parameters(problem, objective, regen, crank_rate_min, watch)
            run = ipopt_run(ipopt, {"x0": z0, "p": par, **bounds, **warm}, w)
            runs.append(run)
            if not run.converged:
                break
            w_new = tr.split(_arr(run.z))[0]
            over = self._beyond(w_new, lim, crank_rate_min)
            if not over:
                break
            watched.append(self._watch(w_new))  # the extremes fell between the rows
            watch = self._watch_vector(watched)
            z0, ipopt = _arr(run.z), self._solvers[(group, "near")]
            warm = {"lam_g0": _arr(run.lam_g), "lam_x0": _arr(run.lam_x)}
        assert run is not None
        sol = GaitSolution(status=FAILED, message="", problem=problem, robot=self.robot,
                           starts_tried=len(runs), starts_converged=sum(r.converged for r in runs),
                           iterations=[r.iterations for r in runs], starts=runs,
                           objective=objective, regen=regen)
        if not run.converged:
            sol.message = f"IPOPT did not converge from the start: {run.status}"
        else:
            over = self._beyond(tr.split(_arr(run.z))[0], lim, crank_rate_min)
            try:
                self._fill(sol, run, lim, objective)
            except InputError as exc:  # a profile the gait type refuses (e.g. the crank)
                sol.status, sol.message = FAILED, f"the solution is not a valid gait: {exc}"
                sol.gait = None
            else:
                if over:
                    sol.status = FAILED
                    sol.message = (f"the profiles still exceed a limit between the constraint "
                                   f"phases after {EXCHANGE_ROUNDS} solves: {over}")
                else:
                    sol.status = SUCCESS
                    sol.message = f"{problem.target_text}: {sol.speed:.4g} m/s"
        sol.solve_time_s = time.perf_counter() - t0
        return sol

    def _watch(self, w: np.ndarray) -> np.ndarray:
        ext = profile_extremes(w)
        return np.array([ext[name][1] for name in pt.WATCH])

    @staticmethod
    def _watch_vector(watched: list[np.ndarray]) -> np.ndarray:
        """Every phase watched so far, the last round's repeated into the free slots."""
        rounds = watched + [watched[-1]] * (pt.WATCH_ROUNDS - len(watched))
        return np.concatenate(rounds[:pt.WATCH_ROUNDS])

    def _beyond(self, w: np.ndarray, lim: Limits, crank_rate_min: float) -> str:
        """'' when the profiles' true extremes meet the limits, else what exceeds."""
        r = self.robot
        ext = profile_extremes(w)
        tp = w[0]
        out = []
        if ext["sprawl_min"][0] < lim.sprawl[0]:
            out.append(f"sprawl {math.degrees(ext['sprawl_min'][0]):.9g} deg")
        if ext["sprawl_max"][0] > lim.sprawl[1]:
            out.append(f"sprawl {math.degrees(ext['sprawl_max'][0]):.9g} deg")
        peak = max(abs(ext["sprawl_rate_max"][0]), abs(ext["sprawl_rate_min"][0]))
        if r.Ns * peak / tp > r.sprawl_motor_speed_max:
            out.append("sprawl motor speed")
        if r.N * 2 * math.pi * ext["crank_rate_max"][0] / tp > r.arm_motor_speed_max:
            out.append("arm motor speed")
        if ext["crank_rate_min"][0] < crank_rate_min:
            out.append(f"crank rate {ext['crank_rate_min'][0]:.9g}")
        return ", ".join(out)

    def _fill(self, sol: GaitSolution, run: Start, lim: Limits, objective: str) -> None:
        tr, rob = self._tr, self.robot
        if run.z is None or run.par is None:
            raise ValueError("_fill takes a start that was solved (z and par set)")
        z = np.asarray(run.z, float)
        w, XL, XR = tr.split(z)
        ffg = FreeFormGait.from_vector(w)
        sol.gait = ffg.to_sinusoid(1e-9) if self.sinusoid else ffg
        out = dict(zip(("g", "v", "V", "i", "F", "grab_v", "rise", "speed", "hook", "floquet",
                        "energy"), (np.array(a) for a in self._report(run.z, run.par))))
        g = out["g"].ravel()
        sol.velocity = out["v"].ravel()
        sol.periodicity_residual = float(np.max(np.abs(g[self._rows.slices["defects"]])))
        sol.orbit = {"XL": XL, "XR": XR}
        sol.multipliers = {"lam_g": _arr(run.lam_g), "lam_x": _arr(run.lam_x)}
        sol.floquet_multipliers = np.linalg.eigvals(out["floquet"])
        sol.stable = bool(np.all(np.abs(sol.floquet_multipliers) < 1))
        steps = sol.problem.verify_steps
        sol.verified_velocity = verified_velocity(sol.gait, rob, steps)
        sol.verified_steps = steps
        pk = ffg.peak_motor_speeds(rob.N, rob.Ns)
        sol.peak_motor_speed_rpm = {k: float(v) * RPM for k, v in pk.items()}
        V, i = np.abs(out["V"]), np.abs(out["i"])
        sol.peak_voltage_V = dict(zip(MOTORS, V.max(axis=1).tolist()))
        sol.peak_current_A = dict(zip(MOTORS, i.max(axis=1).tolist()))
        sol.grabs = grab_list(ffg.tp, out["rise"], out["speed"], out["hook"], rob, out["grab_v"])
        sol.outside_validated = sol.gait.outside_validated(rob)
        b = run.bounds
        lam_x = np.asarray(run.lam_x)
        # the gait bounds in the sinusoid's layout (Am, Om, phim, tp) for the report
        z4 = np.array([0.0, w[1], math.pi, w[0]])
        lam4 = np.array([0.0, lam_x[1], 0.0, lam_x[0]])
        lb4 = np.array([-INF, b["lbx"][1], -INF, b["lbx"][0]])
        ub4 = np.array([INF, b["ubx"][1], INF, b["ubx"][0]])
        act = active_constraints(g, _arr(run.lam_g), b["lbg"], b["ubg"], self._rows,
                                 self._blocks, z4, lam4, lb4, ub4, lim, rob)
        if objective != "speed" or sol.problem.speed is not None:
            peak = math.sqrt(max(float(z[-1]), 1e-12)) * F_REF
            factor, unit = ((pt.E_REF / V_REF, "J/m saved") if objective == "energy" else
                            (F_REF**2 / (2 * peak) / V_REF, "N saved"))
            for a in act:
                a.sensitivity *= factor
                a.gain_unit = unit
        sol.active_constraints = act


def _arr(x: Any) -> np.ndarray:
    """An IPOPT run's array (a Start's optional field) as floats."""
    return np.asarray(x, dtype=float)


def verified_velocity(gait: Gait | FreeFormGait, robot: RobotParams, steps: int) -> np.ndarray:
    """Steady velocity (m/s) of a simulation of ``steps`` steps from the upright start, over
    its second half; NaN when it fails (either family)."""
    res = simulate_gait(gait, robot, steps=steps)
    if not res.success:
        return np.full(2, np.nan)
    half = (steps // 2) & ~1
    return steady_velocity(res.footholds[half - 2:], gait.tp)[0]


def objective_value(sol: GaitSolution, objective: str) -> float:
    """The figure an objective ranks answers by, from the figures every answer reports:
    minus the speed along the heading (m/s), the energy per metre (J/m) or the peak wall
    force (N); inf when missing."""
    if sol.gait is None or not sol.success:
        return math.inf
    if objective == "speed":
        psi = sol.problem.heading_deg * DEG
        return -float(sol.velocity @ np.array([math.cos(psi), math.sin(psi)]))
    fig = sol.figures()
    if fig is None:
        return math.inf
    v = fig.energy_per_m_J if objective == "energy" else fig.peak_wall_force_N
    return math.inf if v is None else float(v)


def _summary(sol: GaitSolution) -> dict[str, Any]:
    fig = sol.figures()
    return {"kind": sol.gait.kind if sol.gait is not None else None,
            "gait": None if sol.gait is None else (
                sol.gait.degrees() if isinstance(sol.gait, FreeFormGait)
                else {"kind": "sinusoid", **sol.gait.degrees()}),
            "speed": sol.speed, "velocity": sol.velocity.tolist(),
            "energy_per_m_J": None if fig is None else fig.energy_per_m_J,
            "cost_of_transport": None if fig is None else fig.cost_of_transport,
            "peak_wall_force_N": None if fig is None else fig.peak_wall_force_N}


class Optimizers:
    """The optimisers :func:`optimize_gait` needs for one robot, built on first use and kept
    (a Pareto front solves many problems with them)."""

    def __init__(self, robot: RobotParams | None = None, nodes_per_phase: int = 4,
                 progress: Callable[[int, int, str], None] | None = None) -> None:
        self.robot = load_robot() if robot is None else robot
        self.nodes = nodes_per_phase
        self.progress = progress
        self._sinusoid: GaitOptimizer | None = None
        self._profiles: dict[tuple[int, bool], ProfileOptimizer] = {}

    def sinusoid(self) -> GaitOptimizer:
        """The sinusoidal gait optimiser."""
        if self._sinusoid is None:
            self._sinusoid = GaitOptimizer(self.robot, self.nodes, self.progress)
        return self._sinusoid

    def profile(self, harmonics: int, sinusoid: bool = False) -> ProfileOptimizer:
        """The profile optimiser of K harmonics (or the sinusoidal family's)."""
        key = (1 if sinusoid else harmonics, sinusoid)
        if key not in self._profiles:
            if self.progress:
                self.progress(0, 1, f"building the {'sinusoidal' if sinusoid else 'free-form'} "
                              f"profile NLP ({key[0]} harmonic{'s' if key[0] > 1 else ''})")
            self._profiles[key] = ProfileOptimizer(self.robot, key[0], self.nodes, sinusoid)
        return self._profiles[key]


def sinusoid_candidates(problem: Problem, objective: str, opts: Optimizers,
                        regen: bool = False) -> tuple[GaitSolution, list[GaitSolution]]:
    """The sinusoidal speed solve and, for the energy and wall-force objectives, the
    sinusoidal profile NLP's answer from each of its converged starts (the family's energy
    landscape at a fixed speed has several branches, e.g. a short and a long period).

    Returns
    -------
    (GaitSolution, list of GaitSolution)
        The speed solve, and the successful answers (distinct starts; empty for the speed
        objective or when none succeeds).
    """
    base = opts.sinusoid().solve(problem)
    base.objective, base.regen = "speed", regen
    if objective == "speed" or not base.success:
        return base, []
    starts = [s for s in base.starts if s.converged and s.z is not None]
    sin = opts.sinusoid()
    tr = sin.transcription
    prof = opts.profile(1, sinusoid=True)
    sides = np.array(tr.point_sides).ravel()
    out: list[GaitSolution] = []
    for k, s in enumerate(starts):
        if opts.progress:
            opts.progress(k, len(starts), f"sinusoid {objective} start {k + 1}/{len(starts)}")
        w4, XL, XR = tr.split(s.z)
        g = Gait(abs(float(w4[0])), float(w4[1]), float(w4[2]), float(w4[3]))
        st = ProfileStart(FreeFormGait.from_sinusoid(g, 1).vector(1), XL, XR)
        st.lam_g, st.lam_x = sinusoid_duals(s.lam_g, s.lam_x, sin.rows, sides, prof)
        sol = prof.solve(problem, st, objective, regen, duals=True)
        if sol.success:
            out.append(sol)
    return base, out


def best_sinusoid(problem: Problem, objective: str, opts: Optimizers, regen: bool = False,
                  warm: GaitSolution | None = None) -> GaitSolution:
    """The sinusoidal family's best answer for the objective (module docstring, step 1).

    For the energy and wall-force objectives the sinusoidal profile NLP is solved from every
    converged start of the sinusoidal speed solve and the best is kept
    (:func:`sinusoid_candidates`); with ``warm`` (a neighbouring answer of the same family)
    from it alone, falling back to the multistart when that fails.
    """
    if warm is not None and objective != "speed":
        prof = opts.profile(1, sinusoid=True)
        sol = prof.solve(problem, ProfileStart.of(warm, prof, opts.sinusoid()), objective, regen,
                         duals="near")
        if sol.success:
            sol.message += " (warm-started from a neighbouring answer)"
            return sol
    t0 = time.perf_counter()
    base, found = sinusoid_candidates(problem, objective, opts, regen)
    if objective == "speed" or not base.success:
        return base
    if not found:
        base.message += f"; the sinusoidal {objective} solve failed from every start"
        return base
    best = min(found, key=lambda sol: objective_value(sol, objective))
    best.starts_tried = len([s for s in base.starts if s.converged])
    best.starts_converged = len(found)
    best.iterations = [i for sol in found for i in sol.iterations]
    best.solve_time_s = time.perf_counter() - t0
    return best


def optimize_gait(problem: Problem, robot: RobotParams | None = None, objective: str = "speed",
                  free_form: bool = False, harmonics: int = 4, regen: bool = False,
                  crank_rate_min: float = DEFAULT_CRANK_RATE_MIN,
                  progress: Callable[[int, int, str], None] | None = None,
                  optimizers: Optimizers | None = None) -> GaitSolution:
    """The best gait of a family for an objective (module docstring).

    Parameters
    ----------
    problem : Problem
        Heading, target speed (required for ``energy`` and ``wall-force``), bounds, limits.
    objective : {"speed", "energy", "wall-force"}
        The fastest (or the target speed with the regularisation, as
        :class:`GaitOptimizer`), the least electrical energy per metre, or the least peak
        wall force, at the target speed.
    free_form : bool
        Free-form profiles of ``harmonics`` harmonics, warm-started from the best sinusoid.
    regen : bool
        Count the motors' negative power as recovered.
    crank_rate_min : float
        The crank's least rate as a multiple of its mean (free-form), in [0, 1).

    Returns
    -------
    GaitSolution
        ``baseline`` holds the sinusoid a free-form answer started from.

    Raises
    ------
    InputError
        Bad objective, harmonics, crank rate or problem.
    """
    check_objective(objective, problem)
    if free_form:
        harmonics = check_harmonics(harmonics)
    crank_rate_min = check_crank_rate(crank_rate_min)
    if problem.robust:
        raise InputError("free-form and energy/wall-force objectives do not take --robust")
    opts = optimizers or Optimizers(robot, problem.nodes_per_phase, progress)
    t0 = time.perf_counter()
    sin = best_sinusoid(problem, objective, opts, regen)
    sin.regen = regen
    if not free_form or sin.gait is None or not sin.success:
        if free_form and sin.gait is not None:
            sin.message += "; no free-form solve (the sinusoidal start did not succeed)"
        return sin
    return free_form_from(problem, sin, objective, opts, harmonics, regen, crank_rate_min, t0)


def free_form_from(problem: Problem, start: GaitSolution, objective: str, opts: Optimizers,
                   harmonics: int, regen: bool, crank_rate_min: float,
                   t0: float | None = None, baseline: GaitSolution | None = None,
                   duals: bool | str = True) -> GaitSolution:
    """The free-form answer warm-started from ``start`` (a solution of either family),
    checked against ``baseline`` (default: ``start``): never worse on the objective."""
    t0 = time.perf_counter() if t0 is None else t0
    baseline = start if baseline is None else baseline
    prof = opts.profile(harmonics)
    if opts.progress:
        opts.progress(0, 1, f"free-form {objective} solve ({harmonics} harmonics)")
    if objective == "speed" and problem.speed is not None:
        sol = _as_free_form(baseline, harmonics, "a target speed with the speed objective: the "
                            "sinusoid, written as a free-form gait, is the smoothest answer")
    else:
        sol = prof.solve(problem, ProfileStart.of(start, prof, opts.sinusoid()), objective,
                         regen, crank_rate_min, duals=duals)
        if objective_value(sol, objective) > objective_value(baseline, objective) + 1e-9 * (
                1 + abs(objective_value(baseline, objective))):
            why = (sol.message if not sol.success else
                   f"it came out worse ({_figure(sol, objective)} against the sinusoid's "
                   f"{_figure(baseline, objective)})")
            sol = _as_free_form(baseline, harmonics, f"the free-form solve did not improve on "
                                f"the sinusoid ({why}); the sinusoid is the answer")
    sol.baseline = _summary(baseline)
    sol.objective, sol.regen = objective, regen
    sol.solve_time_s = time.perf_counter() - t0
    return sol


def _figure(sol: GaitSolution, objective: str) -> str:
    v = objective_value(sol, objective)
    if objective == "speed":
        return f"{-v:.6g} m/s"
    return f"{v:.6g} {'J/m' if objective == 'energy' else 'N'}"


def _as_free_form(sol: GaitSolution, harmonics: int, why: str) -> GaitSolution:
    """A copy of a sinusoidal solution with its gait written as a free-form one."""
    import copy

    out = copy.copy(sol)
    if isinstance(sol.gait, Gait):
        out.gait = FreeFormGait.from_sinusoid(sol.gait, harmonics)
        out.outside_validated = (out.gait.outside_validated(sol.robot)
                                 if sol.robot is not None else [])
    out.energetics = sol.energetics
    out.message = f"{sol.message}; {why}"
    return out


__all__ = ["CRANK_COEF_MAX", "DEFAULT_CRANK_RATE_MIN", "OBJECTIVES",
           "Optimizers", "ProfileOptimizer", "ProfileStart", "best_sinusoid",
           "sinusoid_candidates",
           "check_crank_rate", "check_harmonics", "check_objective", "free_form_from",
           "objective_value", "optimize_gait", "verified_velocity"]
