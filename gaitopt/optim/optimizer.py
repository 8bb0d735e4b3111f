"""Gait optimisation: a periodic, checked gait for a desired heading and speed.

:class:`GaitOptimizer` builds the multiple-shooting NLP (:mod:`gaitopt.optim.shooting`) once
per robot and node count and solves it with IPOPT for any
:class:`gaitopt.core.problem.Problem`. The NLP's pieces are named in
:mod:`gaitopt.optim.terms` (objective terms, constraint blocks, problem types):

* heading, fastest: maximise v . d subject to v . n = 0 (d the heading's unit vector, n its
  normal), so the orbit climbs exactly on the heading;
* heading and speed (or a velocity vector): v . d = speed and v . n = 0 as constraints, the
  regularisation as the objective; when that has no solution, least squares to the target
  velocity gives the closest reachable one;
* plus optional regularisation: ``swing_weight * (Am / 10 deg)^2`` and
  ``motor_speed_weight`` times the sum of the squared peak motor speeds over their limits,
  both against speed terms measured in units of 0.1 m/s.

The landscape is multi-modal, so IPOPT is started from the best points of a coarse sweep of
forward simulations (:mod:`gaitopt.optim.seeds`) and the best converged solution is kept.
Each answer is checked by an independent forward simulation from the upright start and by
the Floquet multipliers of the stride map. A heading the model cannot reach is reported as
``infeasible`` with the closest reachable heading.
"""

from __future__ import annotations

import math
import time
from collections.abc import Callable
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.problem import Problem
from gaitopt.core.robot import MOTORS, RobotParams, load_robot
from gaitopt.optim import seeds, terms
from gaitopt.optim.active import active_constraints
from gaitopt.optim.compiled_nlp import solver
from gaitopt.optim.limits import DEG, Limits, check_nodes, limits
from gaitopt.optim.nlp_cache import (
    Built,
    StrideLayout,
    load_or_build,
    robot_values,
    rows_layout,
    rows_of,
)
from gaitopt.optim.report import grab_list, peak_motor_speed_rpm, solved_gait, verified_velocity
from gaitopt.optim.seeds import Start, ipopt_run
from gaitopt.optim.shooting import stride, stride_map
from gaitopt.optim.solution import FAILED, INFEASIBLE, SUCCESS, GaitSolution
from gaitopt.optim.terms import IPOPT_OPTIONS, MIN_SPEED, WARM_DUAL_OPTIONS

__all__ = ["FAILED", "INFEASIBLE", "SUCCESS", "GaitOptimizer", "GaitSolution", "Limits",
           "limits", "optimize"]


#: Outputs of the report of a solution (``gait_report``): constraint rows, stride velocity
#: (m/s), motor voltage (V) and current (A) at every sample (3 x P), the grabbing hand's
#: velocity, rise and speed at both switches (m/s) and the Floquet matrix of the stride map.
REPORT = ("g", "v", "V", "i", "grab_v", "rise", "speed", "hook", "floquet")
#: A target speed more than this many times the seeding sweep's best speed along the heading
#: is answered ``infeasible`` from the sweep (one polishing start instead of the multistart):
#: the optimum on a heading is at most 1.11 times the sweep's best on the paper's robot (the
#: sweep knows no hardware limits, so it often over-estimates).
SWEEP_REACH_MARGIN = 1.25
#: What a progress bar says while the gait NLP compiles.
COMPILING = "compiling the gait NLP to C (once per machine and robot)"


class GaitOptimizer:
    """Multiple-shooting gait optimiser for one robot; build once, solve many problems.

    Parameters
    ----------
    robot : RobotParams, optional
        Robot description (default: the paper's robot).
    nodes_per_phase : int
        Shooting nodes per stance phase (a divisor of the RK4 steps per phase, 40).
    progress : callable, optional
        ``progress(done, total, text)`` called during a solve (the CLI draws a bar with it).
    compiled : bool
        Evaluate the NLP's per-iteration functions as compiled C
        (:mod:`gaitopt.optim.compiled_nlp`: the same NLP and answers, about 2x faster per
        solve), loaded with the NLP's graph and layout from the disk cache
        (:mod:`gaitopt.optim.nlp_cache`: tens of ms instead of building it). The first build
        for a robot's limits compiles for 10-60 s, once per machine; the gait library and
        :func:`optimize` use it. Without a compiler the evaluator is used (``self.compiled``
        says which one runs).
    on_compile : callable, optional
        Called just before that one-off compile; default: ``progress(0, 1, COMPILING)``.

    Raises
    ------
    InputError
        When ``nodes_per_phase`` does not divide the RK4 steps per phase (before any build).
    """

    def __init__(self, robot: RobotParams | None = None, nodes_per_phase: int = 4,
                 progress: Callable[[int, int, str], None] | None = None,
                 compiled: bool = False, on_compile: Callable[[], None] | None = None) -> None:
        check_nodes(nodes_per_phase)
        self.robot = load_robot() if robot is None else robot
        self.nodes = nodes_per_phase
        self.progress = progress
        self.compiled = bool(compiled)
        self._on_compile = on_compile or (lambda: progress and progress(0, 1, COMPILING))
        self._seed_cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        self._robust: dict[int, object] = {}
        t0 = time.perf_counter()
        self._build()
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ NLP
    def _build(self) -> None:
        if self.compiled and self._load_compiled():
            return
        self.compiled = False
        built = self._graph()
        self._stride = built.layout["transcription"]
        self._rows = built.layout["rows"]
        self._nlp: dict[str, Any] | ca.Function = built.nlp
        self._compiled_fns: dict[str, ca.Function] | None = None
        self._report = built.extra[0].expand()
        self._solver = solver("gait_nlp", built.nlp, IPOPT_OPTIONS, None)
        self._dual_solver: ca.Function | None = None  # built on first use

    def _graph(self) -> Built:
        """The NLP as a CasADi graph: expressions, the report, the transcription and rows."""
        tr = stride(self.nodes)
        par = terms.symbols(phys=tr.phys)
        ctx = terms.Context.of(tr, par, self.robot)
        g, rows = terms.constraints(ctx)
        nlp = {"x": tr.z, "f": terms.objective(ctx), "g": g, "p": par["all"]}
        eff, grab = ctx.effort(), ctx.grabs()
        _, floquet, _ = stride_map(self.nodes)(tr.XL[:, 0], tr.w, tr.phys)
        report = ca.Function("gait_report", [tr.z, par["all"]],
                             [g, tr.velocity, eff["V"], eff["i"], grab["v"], grab["rise"],
                              grab["speed"], grab["hook"], floquet], ["z", "p"], list(REPORT))
        return Built(nlp, [report], {"transcription": tr, "rows": rows})

    def _load_compiled(self) -> bool:
        """The compiled NLP from the disk cache (:mod:`gaitopt.optim.nlp_cache`), else built,
        compiled and saved; False when it cannot be compiled."""
        def build() -> Built:
            b = self._graph()
            tr = b.layout["transcription"]
            return Built(b.nlp, b.extra, {"n_z": tr.n_z, "rows": rows_layout(b.layout["rows"])})

        got = load_or_build("gait_nlp", {"robot": robot_values(self.robot), "nodes": self.nodes},
                            build, ["gait_report"], IPOPT_OPTIONS, self._on_compile)
        if got is None:
            return False
        self._stride = StrideLayout(self.nodes, int(got.layout["n_z"]))
        self._rows = rows_of(got.layout["rows"])
        self._nlp, self._compiled_fns, self._report = got.oracle, got.cache, got.extra[0]
        self._solver = solver("gait_nlp", got.oracle, IPOPT_OPTIONS, got.cache)
        self._dual_solver = None  # built on first use (compiled: 5 ms)
        return True

    @property
    def transcription(self):
        """The NLP's transcription (:class:`gaitopt.optim.shooting.Transcription`)."""
        return self._stride

    @property
    def rows(self) -> terms.Rows:
        """Where each constraint block's rows sit in the NLP's g."""
        return self._rows

    def dual_solver(self) -> ca.Function:
        """IPOPT started from given multipliers as well (:data:`WARM_DUAL_OPTIONS`)."""
        if self._dual_solver is None:
            self._dual_solver = solver("gait_nlp_dual", self._nlp,
                                       {**IPOPT_OPTIONS, **WARM_DUAL_OPTIONS}, self._compiled_fns)
        return self._dual_solver

    def _bounds(self, lim: Limits, goal: terms.Goal | None) -> dict[str, np.ndarray]:
        """Variable and constraint bounds; ``goal`` says which targets are enforced."""
        lbx, ubx = np.full(self._stride.n_z, -np.inf), np.full(self._stride.n_z, np.inf)
        for name in model.GAIT_NAMES:
            if name == "phim" and lim.phim_free:
                continue  # phim is periodic: no artificial wall
            lbx[model.INDEX[name]], ubx[model.INDEX[name]] = lim.gait_bounds(name)
        lbg, ubg = terms.constraint_bounds(self._rows, lim, goal)
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

    # ---------------------------------------------------------------- seeds
    def robust_nlp(self, n_scenarios: int):
        """The multi-model NLP for ``n_scenarios`` (built on first use, then reused)."""
        from gaitopt.optim.robust import RobustNLP

        if n_scenarios not in self._robust:
            self._robust[n_scenarios] = RobustNLP(self.robot, self.nodes, n_scenarios)
        return self._robust[n_scenarios]

    def seed_sweep(self, lim: Limits,
                   robot: RobotParams | None = None) -> tuple[np.ndarray, np.ndarray]:
        """The seeding sweep: a coarse grid of gaits within the limits (rows Am, Om, phim rad,
        tp s) and the steady velocity (m/s) of each on ``robot`` (default: the optimiser's),
        cached per limits and physical parameters."""
        rob = self.robot if robot is None else robot
        key = (lim.Am, lim.Om, lim.phim, lim.tp, lim.sprawl, tuple(model.phys_vector(rob)))
        if key not in self._seed_cache:
            grid = seeds.seed_grid(lim, self.robot)
            self._seed_cache[key] = (grid, seeds.sweep_velocities(grid, rob, self.nodes,
                                                                  self.progress))
        return self._seed_cache[key]

    # ---------------------------------------------------------------- solve
    def solve(self, problem: Problem, warm: GaitSolution | None = None,
              warm_duals: bool = False) -> GaitSolution:
        """Solve a gait design problem; never raises for an unreachable target.

        Parameters
        ----------
        problem : Problem
            The target, bounds, weights and solver settings.
        warm : GaitSolution, optional
            A solution of a neighbouring problem from this optimiser (e.g. the gait library's
            nearest heading): the seeding sweep and the multistart are skipped and IPOPT is
            started once from its gait and periodic orbit. When that start does not
            converge, the ordinary (cold) solve is made instead.
        warm_duals : bool
            Start IPOPT from ``warm.multipliers`` too (a primal-dual warm start, fewer
            iterations from a near neighbour); ignored when ``warm`` has none of this NLP's
            sizes.

        Raises
        ------
        InputError
            When the problem's bounds are inconsistent with the robot's limits, its node
            count differs from the optimiser's, or ``warm`` has no orbit of this node count.
        """
        from gaitopt.core.errors import InputError

        if problem.nodes_per_phase != self.nodes:
            raise InputError(f"solver.nodes_per_phase = {problem.nodes_per_phase} differs from "
                             f"this optimiser's {self.nodes}; build a GaitOptimizer for it")
        if problem.robust:
            from gaitopt.optim.robust import solve_robust

            return solve_robust(self, problem)
        t0 = time.perf_counter()
        lim = limits(problem, self.robot)
        if warm is not None:
            sol = self._solve_warm(problem, warm, lim, warm_duals)
            if sol is not None:
                sol.solve_time_s = time.perf_counter() - t0
                return sol
        psi = problem.heading_deg * DEG
        d, n = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
        grid, vel = self.seed_sweep(lim)
        fastest = problem.speed is None
        if fastest:  # maximise v.d on the heading (v.n = 0)
            goal, score = terms.GOALS["fastest"], vel @ d - 2 * np.abs(vel @ n)
        else:  # v = speed d as constraints; the objective is the regularisation alone
            goal, score = terms.GOALS["speed"], -np.hypot(*(vel - problem.speed * d).T)
            early = self._infeasible_from_sweep(problem, grid, vel, score, d, lim)
            if early is not None:
                early.solve_time_s = time.perf_counter() - t0
                return early
        picked = seeds.pick(grid, np.where(np.isfinite(score), score, -np.inf), problem.starts)
        runs = self._run_starts(picked, terms.parameter_values(goal, problem, self.robot),
                                self._bounds(lim, goal), "start")
        sol = GaitSolution(status=FAILED, message="", problem=problem, robot=self.robot,
                           starts_tried=len(picked),
                           starts_converged=sum(r.converged for r in runs),
                           iterations=[r.iterations for r in runs], starts=runs)
        good = [r for r in runs if r.converged]
        if good:
            self._fill(sol, min(good, key=lambda r: r.objective), lim)
            if fastest and sol.velocity @ d < MIN_SPEED:
                sol.status = INFEASIBLE
                sol.message = (f"heading {problem.heading_deg:g} deg is not reachable within "
                               f"the bounds: the best periodic gait on it stands still")
            else:
                sol.status = SUCCESS
                sol.message = f"{problem.target_text}: {sol.speed:.4g} m/s"
        else:
            self._closest(sol, picked, runs, lim, fastest)
        sol.solve_time_s = time.perf_counter() - t0
        return sol

    def _solve_warm(self, problem: Problem, warm: GaitSolution, lim: Limits,
                    duals: bool) -> GaitSolution | None:
        """One IPOPT start from ``warm``'s gait and orbit; None when it does not converge."""
        from gaitopt.core.errors import InputError

        XL, XR = (np.asarray(warm.orbit.get(k, np.zeros(0))) for k in ("XL", "XR"))
        if warm.gait is None or XL.shape != (2, self.nodes) or XR.shape != (2, self.nodes):
            raise InputError(f"warm start: needs a solution with a gait and a periodic orbit of "
                             f"{self.nodes} nodes per phase")
        fastest = problem.speed is None
        goal = terms.GOALS["fastest" if fastest else "speed"]
        w = np.array([getattr(warm.gait, name) for name in model.GAIT_NAMES])
        par = terms.parameter_values(goal, problem, self.robot)
        bounds = self._bounds(lim, goal)
        start = {"x0": self._stride.join(w, XL, XR), "p": par, **bounds}
        lam_g, lam_x = (np.asarray(warm.multipliers.get(k, ()), float) for k in ("lam_g",
                                                                                 "lam_x"))
        ipopt = self._solver
        if duals and lam_g.shape == (self._rows.total,) and lam_x.shape == (self._stride.n_z,):
            ipopt, start["lam_g0"], start["lam_x0"] = self.dual_solver(), lam_g, lam_x
        run = ipopt_run(ipopt, start, w)
        if not run.converged:
            return None
        sol = GaitSolution(status=SUCCESS, message="", problem=problem, robot=self.robot,
                           starts_tried=1, starts_converged=1, iterations=[run.iterations],
                           starts=[run])
        self._fill(sol, run, lim)
        psi = problem.heading_deg * DEG
        if fastest and sol.velocity @ np.array([math.cos(psi), math.sin(psi)]) < MIN_SPEED:
            return None  # no progress on the heading from here: let the cold solve decide
        sol.message = f"{problem.target_text}: {sol.speed:.4g} m/s (warm start)"
        return sol

    def _infeasible_from_sweep(self, problem: Problem, grid: np.ndarray, vel: np.ndarray,
                               score: np.ndarray, d: np.ndarray, lim: Limits
                               ) -> GaitSolution | None:
        """``infeasible`` straight from the seeding sweep, for a target speed clearly above
        every swept gait's speed along the heading (more than :data:`SWEEP_REACH_MARGIN`
        times the best): the closest swept gait polished by one start of the closest-velocity
        problem. None (the ordinary solve decides) when the target is within reach of the
        sweep, or when the polished gait reaches it after all."""
        target = problem.speed
        if target is None:  # the fastest gait is always reachable
            return None
        along = vel @ d
        finite = np.isfinite(along)
        reach = float(np.max(along[finite])) if finite.any() else 0.0
        if target <= SWEEP_REACH_MARGIN * max(reach, 0.0):
            return None
        picked = seeds.pick(grid, np.where(np.isfinite(score), score, -np.inf), 1)
        if not picked:
            return None
        goal = terms.GOALS["closest_velocity"]
        runs = self._run_starts(picked, terms.parameter_values(goal, problem, self.robot),
                                self._bounds(lim, goal), "closest")
        if not runs[0].converged:
            return None
        sol = GaitSolution(status=INFEASIBLE, message="", problem=problem, robot=self.robot,
                           starts_tried=1, starts_converged=1,
                           iterations=[runs[0].iterations], starts=runs)
        self._fill(sol, runs[0], lim)
        miss = abs((sol.heading_deg - problem.heading_deg + 180) % 360 - 180)
        if miss <= 0.5 and abs(sol.speed - target) <= 0.005 * target:
            return None  # reachable after all
        sol.message = (f"{problem.target_text} is not reachable within the bounds; closest: "
                       f"{sol.speed:.4g} m/s on heading {sol.heading_deg:.1f} deg (the "
                       f"seeding sweep's fastest gait along the heading makes {reach:.4g} "
                       f"m/s, less than {1 / SWEEP_REACH_MARGIN:.0%} of the target)")
        return sol

    def _closest(self, sol: GaitSolution, picked: list[np.ndarray], runs: list[Start],
                 lim: Limits, fastest: bool) -> None:
        """What is reachable, without the target constraints: the closest heading (fastest)
        or the closest velocity (least squares to the target)."""
        problem = sol.problem
        goal = terms.GOALS["closest_heading" if fastest else "closest_velocity"]
        closest = self._run_starts(picked, terms.parameter_values(goal, problem, self.robot),
                                   self._bounds(lim, goal), "closest")
        ok = [r for r in closest if r.converged]
        reasons = sorted({r.status for r in runs})
        if not ok:
            sol.message = f"IPOPT failed from every start: {', '.join(reasons)}"
            return
        self._fill(sol, min(ok, key=lambda r: r.objective), lim)
        miss = abs((sol.heading_deg - problem.heading_deg + 180) % 360 - 180)
        short = (problem.speed is not None  # (not the fastest)
                 and abs(sol.speed - problem.speed) > 0.005 * problem.speed)
        if miss > 0.5 or short:
            sol.status = INFEASIBLE
            sol.message = (f"{problem.target_text} is not reachable within the bounds;"
                           f" closest: {sol.speed:.4g} m/s on heading "
                           f"{sol.heading_deg:.1f} deg")
        else:
            sol.message = (f"IPOPT failed from every start ({', '.join(reasons)}), "
                           "although the target is reachable")

    def _run_starts(self, picked: list[np.ndarray], par: np.ndarray, bounds: dict,
                    label: str) -> list[Start]:
        runs = []
        for i, w in enumerate(picked):
            if self.progress:
                self.progress(i, len(picked), f"IPOPT {label} {i + 1}/{len(picked)}")
            z0 = seeds.initial_guess(w, self.robot, self._stride)
            if z0 is None:
                runs.append(Start(seed=w, status="seed simulation failed"))
                continue
            runs.append(ipopt_run(self._solver, {"x0": z0, "p": par, **bounds}, w))
        if self.progress:
            self.progress(len(picked), len(picked), f"IPOPT {label}s done")
        return runs

    def _fill(self, sol: GaitSolution, run: Start, lim: Limits) -> None:
        """Gait, orbit, periodicity, Floquet multipliers and verification of one solution."""
        z, par, lam_g, lam_x = run.arrays()
        w, XL, XR = self._stride.split(z)
        sol.gait = solved_gait(w, lim.phim_free)
        out = dict(zip(REPORT, (np.array(a) for a in self._report(z, par))))
        g = out["g"].ravel()
        sol.velocity = out["v"].ravel()
        sol.periodicity_residual = float(np.max(np.abs(g[self._rows.slices["defects"]])))
        sol.orbit = {"XL": XL, "XR": XR}
        sol.multipliers = {"lam_g": lam_g, "lam_x": lam_x}
        sol.floquet_multipliers = np.linalg.eigvals(out["floquet"])
        sol.stable = bool(np.all(np.abs(sol.floquet_multipliers) < 1))
        steps = sol.problem.verify_steps
        sol.verified_velocity = verified_velocity(sol.gait, self.robot, steps)
        sol.verified_steps = steps
        rob = self.robot
        sol.peak_motor_speed_rpm = peak_motor_speed_rpm(sol.gait, rob)
        V, i = np.abs(out["V"]), np.abs(out["i"])
        sol.peak_voltage_V = dict(zip(MOTORS, V.max(axis=1).tolist()))
        sol.peak_current_A = dict(zip(MOTORS, i.max(axis=1).tolist()))
        sol.grabs = grab_list(sol.gait.tp, out["rise"], out["speed"], out["hook"], self.robot,
                              out["grab_v"])
        sol.outside_validated = sol.gait.outside_validated(rob)
        b = run.bounds
        sol.active_constraints = active_constraints(
            g, lam_g, b["lbg"], b["ubg"], self._rows, terms.BLOCKS, z, lam_x,
            b["lbx"], b["ubx"], lim, rob)


def optimize(problem: Problem, robot: RobotParams | None = None,
             progress: Callable[[int, int, str], None] | None = None,
             compiled: bool = True) -> GaitSolution:
    """Build an optimiser for ``robot`` and solve ``problem`` (see :class:`GaitOptimizer`).

    ``compiled`` (default): the NLP compiled to C and loaded from the disk cache, compiled
    once per machine and robot limits on first use (``progress`` says so); False: CasADi's
    evaluator, built in this process (same answers).
    """
    return GaitOptimizer(robot, problem.nodes_per_phase, progress,
                         compiled=compiled).solve(problem)
