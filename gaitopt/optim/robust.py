"""Robust gaits: one gait for several model scenarios at once (multi-model shooting).

The model's resistance F and C were fitted to one robot on one wall; other values give other
orbits and headings. A robust problem lists scenarios (factors on robot-file values, e.g. the
corners and the centre of ``F = 0.7:1.3, C = 0.7:1.3``) and asks for one gait that works in
all of them. The NLP carries one periodic orbit per scenario, all driven by the same gait
(multiple shooting as in :mod:`gaitopt.optim.shooting`, a stride per scenario with its own
physical parameters), and

* maximises the worst-case speed along the heading, t <= v_k . d for every scenario k;
* keeps every scenario's heading within the tolerance: abs(v_k . n) <= tan(tol) v_k . d;
* applies the gait's bounds once and the hardware limits (motor effort, claws) to every
  scenario's orbit.

Stability is checked, not constrained: a smooth constraint on the Floquet multipliers (the
Schur conditions on the 2 x 2 stride Jacobian, abs(det J) < 1, abs(tr J) < 1 + det J) would put
the Jacobian of the whole RK4 chain into the constraints and second derivatives into every
iteration, for orbits that in this strongly damped model come out with abs(lambda) of about 0.4
(notebook 03). So each converged start's orbits are checked by their multipliers, best first,
and the first start that is stable in every scenario is the answer; if none is, the answer
says so (``failed``). When no gait meets the tolerance, the same NLP minimises the tolerance
instead (every scenario still climbing along the heading) and the answer is ``infeasible``
with the smallest tolerance achievable and its gait.
"""

from __future__ import annotations

import dataclasses
import math
import time
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.problem import Problem, Scenario
from gaitopt.core.results import Status
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.optim import seeds, terms
from gaitopt.optim.active import ActiveConstraint, active_constraints
from gaitopt.optim.limits import DEG, Limits, limits
from gaitopt.optim.nlp_cache import StrideLayout
from gaitopt.optim.report import grab_list, peak_motor_speed_rpm, solved_gait, verified_velocity
from gaitopt.optim.robust_solution import RobustSolution, ScenarioResult
from gaitopt.optim.seeds import Start, ipopt_run
from gaitopt.optim.shooting import stride, stride_map
from gaitopt.optim.terms import IPOPT_OPTIONS, MIN_SPEED

MAX_TAN = math.tan(math.radians(89.0))  # the largest tolerance the NLP may try
#: Robot-file names a scenario may scale: the model's physical parameters (they enter the orbit).
SCALABLE = model.PHYS_NAMES


def scenario_robot(robot: RobotParams, scenario: Scenario) -> RobotParams:
    """The robot of one scenario: each named value times its factor.

    Raises
    ------
    InputError
        A name that is not a physical model parameter.
    """
    for name, _ in scenario:
        if name not in SCALABLE:
            raise InputError(f"robust scenario: {name!r} cannot be varied; allowed: "
                             f"{', '.join(SCALABLE)} (the model's physical parameters; motor "
                             "constants and limits apply as in the robot file)")
    return robot.replace(**{n: f * getattr(robot, n) for n, f in scenario})


@cache
def _scenario_parts(robot: RobotParams, nodes: int
                    ) -> tuple[ca.Function, ca.Function, terms.Rows]:
    """One scenario of the robust NLP as a Function expanded to scalar operations, the
    Jacobian of its rows, and where its per-scenario blocks sit in its ``g``.

    ``scenario(w, t, s, XL, XR, phys, direction, normal) -> (g, worst, tol, v, V, i, rise,
    speed, hook)``: the per-scenario constraint rows (the orbit's defects, the hardware
    limits), t - v . d, the two heading-tolerance rows |v . n| <= s v . d, the stride
    velocity (m/s), motor voltage (V) and current (A) at every sample, and the grabbing
    hand's rise, speed and hook speed at both switches (m/s).

    ``scenario_jac(same inputs) -> jac``: the Jacobian of (g, worst, tol) with respect to
    (w, t, s, vec XL, vec XR), in scalar operations.
    """
    w = ca.MX.sym("w", model.N_GAIT)
    t, s = ca.MX.sym("t"), ca.MX.sym("s")
    d, n = ca.MX.sym("direction", 2), ca.MX.sym("normal", 2)
    tr = stride(nodes, w, tag="_k")
    c = terms.Context.of(tr, {"direction": d, "normal": n, "speed": 0.0, "phys": tr.phys},
                         robot)
    g, rows = terms.constraints(c, tuple(b for b in terms.BLOCKS if b.per_scenario))
    eff, grab = c.effort(), c.grabs()
    fun = ca.Function("robust_scenario", [w, t, s, tr.XL, tr.XR, tr.phys, d, n],
                      [g, t - c.along,
                       ca.vertcat(c.across - s * c.along, -c.across - s * c.along),
                       c.velocity, eff["V"], eff["i"], grab["rise"], grab["speed"],
                       grab["hook"]],
                      ["w", "t", "s", "XL", "XR", "phys", "direction", "normal"],
                      ["g", "worst", "tol", "v", "V", "i", "rise", "speed", "hook"])
    sx = fun.expand()
    ins = sx.sx_in()
    rows_out = ca.vertcat(*sx.call(ins)[:3])  # g, worst, tol
    own = ca.vertcat(ins[0], ins[1], ins[2], ca.vec(ins[3]), ca.vec(ins[4]))
    jac = ca.Function("robust_scenario_jac", ins, [ca.jacobian(rows_out, own)],
                      sx.name_in(), ["jac"])
    return sx, jac, rows


class RobustNLP:
    """The multi-model NLP for K scenarios, built once per robot, node count and K.

    Decision vector: the gait (4), the worst-case speed t (m/s), the tangent of the heading
    tolerance s, then each scenario's node states. Parameters: the heading's d and n, the
    objective's weights on -t / V_REF and on s, each scenario's physical parameters.

    The scenarios share one stride: a Function of one scenario (its orbit's defects and
    hardware rows, its worst-case and tolerance rows, its velocity, effort and grabs, from
    the gait, t, s, its node states and physical parameters), expanded to scalar operations
    once and mapped over the K scenarios' columns (``Function.map``), so that building the
    NLP and its derivatives costs the same for any K (one stride's graph, not K copies).
    """

    def __init__(self, robot: RobotParams, nodes: int, n_scenarios: int) -> None:
        self.robot, self.nodes, self.K = robot, nodes, n_scenarios
        K, M = n_scenarios, nodes
        w = ca.MX.sym("w", model.N_GAIT)
        t, s = ca.MX.sym("t"), ca.MX.sym("s")
        d, n = ca.MX.sym("direction", 2), ca.MX.sym("normal", 2)
        w_t, w_s = ca.MX.sym("w_t"), ca.MX.sym("w_s")
        scen, scen_jac, self._scenario_rows = _scenario_parts(robot, nodes)
        X = ca.MX.sym("X", 4 * M, K)  # column k: vec(XL_k), vec(XR_k)
        P = ca.MX.sym("phys", len(model.PHYS_NAMES), K)
        par = ca.vertcat(d, n, w_t, w_s, ca.vec(P))
        self.n_fixed_par = 6
        z = ca.vertcat(w, t, s, ca.vec(X))
        args = (w, t, s, ca.reshape(X[:2 * M, :], 2, M * K), ca.reshape(X[2 * M:, :], 2, M * K),
                P, d, n)
        out = scen.map(K)(*args)
        res = dict(zip(scen.name_out(), out))
        tr0 = stride(nodes, w, tag="_gait")  # the gait-only rows (sprawl, motor speed)
        ctx0 = terms.Context.of(tr0, {"direction": d, "normal": n, "speed": 0.0,
                                      "phys": tr0.phys}, robot)
        gait_blocks = tuple(b for b in terms.BLOCKS if not b.per_scenario and not b.target)
        g_gait, rows_gait = terms.constraints(ctx0, gait_blocks)
        slices, at = dict(rows_gait.slices), rows_gait.total
        blocks = list(gait_blocks)
        per = self._scenario_rows.total
        for k in range(K):  # the mapped rows, scenario by scenario (vec of rows x K)
            for name, sl in self._scenario_rows.slices.items():
                slices[f"{name}[{k}]"] = slice(sl.start + at + k * per, sl.stop + at + k * per)
            blocks += [dataclasses.replace(b, name=f"{b.name}[{k}]",
                                           label=f"{b.label} (scenario {k + 1})")
                       for b in terms.BLOCKS if b.per_scenario]
        at += K * per
        for name, e in (("worst_case", res["worst"]), ("heading_tol", res["tol"])):
            slices[name] = slice(at, at + e.numel())
            at += e.numel()
        g_all = ca.vertcat(g_gait, ca.vec(res["g"]), ca.vec(res["worst"]), ca.vec(res["tol"]))
        self.rows = terms.Rows(slices)
        self.blocks = tuple(blocks)
        self.z, self.w, self.t, self.s, self.par = z, w, t, s, par
        f = w_t * (-t / terms.V_REF) + w_s * s
        self._nlp = {"x": z, "f": f, "g": g_all, "p": par}
        # IPOPT's constraint Jacobian assembled from the mapped scenario Jacobians: each
        # scenario's rows depend on the shared (w, t, s) and on its own node states only
        J = ca.horzsplit(scen_jac.map(K)(*args), 2 + model.N_GAIT + 4 * M)
        shared = [Jk[:, :2 + model.N_GAIT] for Jk in J]
        own = [Jk[:, 2 + model.N_GAIT:] for Jk in J]
        r = per

        def rows(a: int, b: int) -> ca.MX:
            return ca.horzcat(ca.vertcat(*[Jk[a:b, :] for Jk in shared]),
                              ca.diagcat(*[Jk[a:b, :] for Jk in own]))

        jac_gait = ca.horzcat(ca.jacobian(g_gait, w), ca.MX(g_gait.numel(), 2 + 4 * M * K))
        jac_g = ca.vertcat(jac_gait, rows(0, r), rows(r, r + 1), rows(r + 1, r + 3))
        jac_fun = ca.Function("nlp_jac_g", [z, par], [g_all, jac_g], ["x", "p"],
                              ["g", "jac_g_x"])
        self._options = {**IPOPT_OPTIONS, "expand": False,  # the scenario is already SX
                         "cache": {"nlp_jac_g": jac_fun}}
        self.solver = ca.nlpsol("robust_nlp", "ipopt", self._nlp,
                                {**self._options, "ipopt.max_iter": ROBUST_MAX_ITER})
        self._closest: ca.Function | None = None
        self.g = ca.Function("g", [z, par], [g_all])
        self.v = ca.Function("v", [z, par], [res["v"]])
        split = {name: ca.horzsplit(res[name], res[name].size2() // K)
                 for name in ("V", "i", "rise", "speed", "hook")}
        self.effort = ca.Function("effort", [z, par], split["V"] + split["i"])
        self.grabs = ca.Function("grabs", [z, par], split["rise"] + split["speed"]
                                 + split["hook"])
        self.n_z = z.numel()
        self.layout = StrideLayout(nodes, model.N_GAIT + 4 * M)  # one scenario's z

    @property
    def closest_solver(self) -> ca.Function:
        """The same NLP with more iterations, for the smallest tolerance (built on first use:
        an infeasible robust problem is the rare case, and it takes IPOPT longer)."""
        if self._closest is None:
            self._closest = ca.nlpsol("robust_closest", "ipopt", self._nlp,
                                      {**self._options, "ipopt.max_iter": CLOSEST_MAX_ITER})
        return self._closest

    def split(self, z: np.ndarray
              ) -> tuple[np.ndarray, float, float, list[tuple[np.ndarray, np.ndarray]]]:
        """(gait, t, s, [(XL, XR) per scenario]) of a decision vector."""
        ng, m = model.N_GAIT, self.nodes
        per = 4 * m
        nodes = []
        for k in range(self.K):
            a = ng + 2 + k * per
            nodes.append((z[a:a + 2 * m].reshape(2, m, order="F"),
                          z[a + 2 * m:a + per].reshape(2, m, order="F")))
        return z[:ng], float(z[ng]), float(z[ng + 1]), nodes

    def bounds(self, lim: Limits, tan_tol: float | None) -> dict[str, np.ndarray]:
        """Bounds; ``tan_tol`` None: the tolerance is free (minimised), t >= MIN_SPEED."""
        lbx, ubx = np.full(self.n_z, -np.inf), np.full(self.n_z, np.inf)
        for name in model.GAIT_NAMES:
            if name == "phim" and lim.phim_free:
                continue
            lbx[model.INDEX[name]], ubx[model.INDEX[name]] = lim.gait_bounds(name)
        it, is_ = model.N_GAIT, model.N_GAIT + 1
        if tan_tol is None:
            lbx[it], lbx[is_], ubx[is_] = MIN_SPEED, 0.0, MAX_TAN
        else:
            lbx[is_] = ubx[is_] = tan_tol
        lbg, ubg = terms.constraint_bounds(self.rows, lim, None, self.blocks)
        for name in ("worst_case", "heading_tol"):
            lbg[self.rows.slices[name]], ubg[self.rows.slices[name]] = -np.inf, 0.0
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}


def _initial_guess(nlp: RobustNLP, gait: np.ndarray, robots: list[RobotParams],
                   d: np.ndarray, tan_tol: float) -> np.ndarray | None:
    parts, along = [], []
    for rob in robots:
        res = seeds.simulate_on_grid(gait, rob, nlp.nodes)
        z0 = seeds.guess_from(res, gait, nlp.layout)
        if z0 is None:
            return None
        parts.append(z0[model.N_GAIT:])
        along.append(float(res.velocity @ d))
    return np.concatenate([gait, [min(along), tan_tol], *parts])


ROBUST_STARTS = 2  # at most this many robust starts (each costs about K nominal ones); the
# next is tried only when a start is not converged and stable in every scenario
ROBUST_MAX_ITER = 60  # a robust start that needs more has started in the wrong basin
CLOSEST_MAX_ITER = 300  # the smallest-tolerance problem, from starts that failed
EXCESS_WEIGHT = 10.0  # seed score: m/s of speed per m/s across the heading beyond the tolerance


def _robust_score(vel: np.ndarray, d: np.ndarray, n: np.ndarray, tan_tol: float) -> np.ndarray:
    """Seed score from each scenario's simulated velocity, (K, m, 2): the worst speed along
    the heading, less EXCESS_WEIGHT times the worst excess over the heading tolerance (m/s)."""
    along, across = vel @ d, np.abs(vel @ n)
    excess = np.clip(across - tan_tol * along, 0.0, None)
    return along.min(axis=0) - EXCESS_WEIGHT * excess.max(axis=0)


def _robust_seeds(opt: Any, problem: Problem, lim: Limits, robots: list[RobotParams],
                  d: np.ndarray, n: np.ndarray, tan_tol: float) -> list[np.ndarray]:
    """Seeds of the robust starts, best first by :func:`_robust_score`: the distinct optima of
    the nominal problem's starts (the nominal multi-start has explored the landscape) and the
    points of the seeding sweep, each simulated in every scenario (the sweep's runs cached)."""
    nominal = opt.solve(dataclasses.replace(problem, robust=()))
    lo = np.array([lim.gait_bounds(nm)[0] for nm in model.GAIT_NAMES])
    hi = np.array([lim.gait_bounds(nm)[1] for nm in model.GAIT_NAMES])
    if lim.phim_free:
        i = model.INDEX["phim"]
        lo[i], hi[i] = -np.inf, np.inf
    ends = np.array([np.clip(r.z[:model.N_GAIT], lo, hi)  # IPOPT may end a hair outside
                     for r in nominal.starts if r.converged]).reshape(-1, model.N_GAIT)
    sweeps = [opt.seed_sweep(lim, r) for r in robots]  # the same grid, each scenario's run
    grid, vel = sweeps[0][0], np.stack([v for _, v in sweeps])
    if len(ends):
        end_vel = np.stack([seeds.sweep_velocities(ends, r, opt.nodes) for r in robots])
        grid, vel = np.vstack([ends, grid]), np.concatenate([end_vel, vel], axis=1)
    score = _robust_score(vel, d, n, tan_tol)
    k = max(1, min(ROBUST_STARTS, problem.starts))
    return seeds.pick(grid, np.where(np.isfinite(score), score, -np.inf), k)


def solve_robust(opt: Any, problem: Problem) -> RobustSolution:
    """Solve a robust problem with the optimiser ``opt`` (:class:`GaitOptimizer`).

    Raises
    ------
    InputError
        Bad scenario names, or bounds inconsistent with the robot's limits.
    """
    t0 = time.perf_counter()
    robot = opt.robot
    robots = [scenario_robot(robot, sc) for sc in problem.robust]
    lim = limits(problem, robot)
    nlp = opt.robust_nlp(len(robots))
    psi = problem.heading_deg * DEG
    d, n = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
    phys = np.concatenate([model.phys_vector(r) for r in robots])
    tan_tol = math.tan(math.radians(problem.heading_tol_deg))
    picked = _robust_seeds(opt, problem, lim, robots, d, n, tan_tol)
    sol = RobustSolution(status=Status.FAILED, message="", problem=problem, robot=robot,
                         heading_tol_deg=problem.heading_tol_deg)

    def run(par: np.ndarray, bounds: dict, label: str, solver: ca.Function = nlp.solver,
            enough: Any = None) -> list[Start]:
        """The starts in turn, until ``enough(start)`` says the latest one is the answer."""
        out: list[Start] = []
        for i, w in enumerate(picked):
            if out and enough is not None and enough(out[-1]):
                break
            if opt.progress:
                opt.progress(i, len(picked), f"robust IPOPT {label} {i + 1}/{len(picked)}")
            z0 = _initial_guess(nlp, w, robots, d, tan_tol)
            if z0 is None:
                out.append(Start(seed=w, status="seed simulation failed"))
                continue
            out.append(ipopt_run(solver, {"x0": z0, "p": par, **bounds}, w))
        return out

    filled: list[Start] = []  # the start ``sol`` was last filled from

    def answers(r: Start) -> bool:
        """Fill ``sol`` from ``r`` (once) and say whether its orbit is stable and moving in
        every scenario."""
        if not filled or filled[-1] is not r:
            _fill(sol, nlp, r, lim, robots, problem)
            filled.append(r)
        return all(s.stable for s in sol.scenarios) and sol.worst_speed >= MIN_SPEED

    def stable_everywhere(r: Start) -> bool:
        """A converged start that :func:`answers`: the seeds come best first (the nominal
        multistart explored the landscape), so the next start is tried only when this one
        is not the answer."""
        return r.converged and answers(r)

    par = np.concatenate([d, n, [1.0, 0.0], phys])
    runs = run(par, nlp.bounds(lim, tan_tol), "start", enough=stable_everywhere)
    sol.starts_tried, sol.iterations = len(runs), [r.iterations for r in runs]
    sol.starts_converged = sum(r.converged for r in runs)
    good = sorted((r for r in runs if r.converged), key=lambda r: r.objective)
    for r in good:  # best first; the first stable in every scenario is the answer
        if answers(r):
            sol.status = Status.SUCCESS
            sol.message = (f"{problem.target_text}, robust over {len(robots)} scenarios: worst "
                           f"case {sol.worst_speed:.4g} m/s within {problem.heading_tol_deg:g} deg")
            break
    else:
        if good:
            sol.message = ("no converged start is stable in every scenario"
                           if sol.worst_speed >= MIN_SPEED else
                           "the best robust gait stands still in some scenario")
            sol.status = Status.INFEASIBLE if sol.worst_speed < MIN_SPEED else Status.FAILED
        else:
            closest = [r for r in run(np.concatenate([d, n, [0.0, 1.0], phys]),
                                      nlp.bounds(lim, None), "smallest tolerance",
                                      nlp.closest_solver) if r.converged]
            if not closest:
                reasons = ", ".join(sorted({r.status for r in runs}))
                sol.message = f"IPOPT failed from every start: {reasons}"
            else:
                best = min(closest, key=lambda r: r.objective)
                _fill(sol, nlp, best, lim, robots, problem)
                sol.smallest_tol_deg = math.degrees(math.atan(nlp.split(best.z)[2]))
                sol.status = Status.INFEASIBLE
                sol.message = (f"no gait keeps every scenario within {problem.heading_tol_deg:g} "
                               f"deg of heading {problem.heading_deg:g} deg; the smallest "
                               f"tolerance achievable is {sol.smallest_tol_deg:.2f} deg")
    sol.solve_time_s = time.perf_counter() - t0
    return sol


def _fill(sol: RobustSolution, nlp: RobustNLP, run: Start, lim: Limits,
          robots: list[RobotParams], problem: Problem) -> None:
    """Gait, scenarios (orbits, multipliers, verification, effort, grabs) and active limits."""
    z, par, lam_g, lam_x = run.arrays()
    w, t, s, nodes = nlp.split(z)
    sol.gait = solved_gait(w, lim.phim_free)
    V = np.array(nlp.v(z, par))
    eff = [np.abs(np.array(a)) for a in nlp.effort(z, par)]
    gr = [np.array(a).ravel() for a in nlp.grabs(z, par)]
    K = nlp.K
    psi = problem.heading_deg * DEG
    d = np.array([math.cos(psi), math.sin(psi)])
    tp = sol.gait.tp
    sol.scenarios = []
    for k, rob in enumerate(robots):
        phys = model.phys_vector(rob)
        J = np.array(stride_map(nlp.nodes)(nodes[k][0][:, 0], w, phys)[1])
        mult = np.linalg.eigvals(J)
        sol.scenarios.append(ScenarioResult(
            factors=dict(problem.robust[k]), velocity=V[:, k],
            verified_velocity=verified_velocity(sol.gait, rob, problem.verify_steps),
            floquet_multipliers=mult, stable=bool(np.all(np.abs(mult) < 1)),
            peak_voltage_V=dict(zip(MOTORS, eff[k].max(axis=1).tolist())),
            peak_current_A=dict(zip(MOTORS, eff[K + k].max(axis=1).tolist())),
            grabs=grab_list(tp, gr[k], gr[K + k], gr[2 * K + k], nlp.robot)))
    along = np.array([sc.velocity @ d for sc in sol.scenarios])
    errors = [abs((sc.heading_deg - problem.heading_deg + 180) % 360 - 180)
              for sc in sol.scenarios]
    worst = int(np.argmin(along))
    sol.worst_speed = float(along.min())
    sol.worst_heading_error_deg = float(max(errors))
    ws = sol.scenarios[worst]
    sol.velocity, sol.verified_velocity = ws.velocity, ws.verified_velocity
    sol.verified_steps = problem.verify_steps
    mags = [np.abs(sc.floquet_multipliers).max() for sc in sol.scenarios]
    sol.floquet_multipliers = sol.scenarios[int(np.argmax(mags))].floquet_multipliers
    sol.stable = all(sc.stable for sc in sol.scenarios)
    g = np.array(nlp.g(z, par)).ravel()
    sol.periodicity_residual = float(max(np.max(np.abs(g[nlp.rows.slices[f"defects[{k}]"]]))
                                         for k in range(K)))
    sol.orbit = {"XL": nodes[worst][0], "XR": nodes[worst][1]}
    nominal = sol.robot
    if nominal is None:  # robust_solve makes every solution with its robot
        raise ValueError("a robust solution needs its nominal robot")
    sol.peak_motor_speed_rpm = peak_motor_speed_rpm(sol.gait, nominal)
    sol.peak_voltage_V = {m: max(sc.peak_voltage_V[m] for sc in sol.scenarios) for m in MOTORS}
    sol.peak_current_A = {m: max(sc.peak_current_A[m] for sc in sol.scenarios) for m in MOTORS}
    sol.grabs = max((sc.grabs for sc in sol.scenarios),
                    key=lambda gs: max(x["hook_speed"] for x in gs))
    sol.outside_validated = sol.gait.outside_validated(nominal)
    b = run.bounds
    act = active_constraints(g, lam_g, b["lbg"], b["ubg"], nlp.rows, nlp.blocks, z,
                             lam_x, b["lbx"], b["ubx"], lim, nominal)
    i_s = model.N_GAIT + 1
    if b["lbx"][i_s] == b["ubx"][i_s]:  # the tolerance, fixed: what it costs
        tol = math.atan(s)
        act.append(ActiveConstraint("heading_tol", "heading tolerance", math.degrees(tol),
                                    math.degrees(tol), float(terms.V_REF * lam_x[i_s]
                                                             / math.cos(tol) ** 2 * DEG), "deg"))
    sol.active_constraints = sorted(act, key=lambda a: -abs(a.sensitivity * (a.bound or 1.0)))
