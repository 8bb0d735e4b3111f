"""Gait optimisation: a periodic, checked gait for a desired heading and speed.

:class:`GaitOptimizer` builds the multiple-shooting NLP (:mod:`gaitopt.optim.shooting`) once per
robot and node count and solves it with IPOPT for any :class:`gaitopt.core.problem.Problem`:

* heading, fastest: maximise v . d subject to v . n = 0 (d the heading's unit vector, n its
  normal), so the orbit climbs exactly on the heading;
* heading and speed (or a velocity vector): v . d = speed and v . n = 0 as constraints, the
  regularisation as the objective; when that has no solution, least squares to the target
  velocity gives the closest reachable one;
* plus optional regularisation: ``swing_weight * (Am / 10 deg)^2`` and
  ``motor_speed_weight`` times the sum of the squared peak motor speeds over their limits,
  both against speed terms measured in units of 0.1 m/s.

The landscape is multi-modal (phim is periodic, left and right are mirror images, tp
resonates), so IPOPT is started from the best points of a coarse sweep of forward
simulations and the best converged solution is kept. Each answer is checked by an
independent forward simulation from the upright start and by the Floquet multipliers of the
stride map. A heading the model cannot reach is reported as ``infeasible`` with the closest
reachable heading.
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any, Callable

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.gait import Gait
from gaitopt.core.problem import STEPS_PER_PHASE, Problem
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.optim.shooting import stride, stride_map
from gaitopt.simulation import Climb, simulate, steady_velocity

SUCCESS, INFEASIBLE, FAILED = "success", "infeasible", "failed"
V_REF = 0.1  # m/s, scale of the speed terms of the objective
SWING_REF = 10 * math.pi / 180  # rad, scale of the swing regularisation
MIN_SPEED = 1e-4  # m/s: a "fastest" orbit slower than this on its heading stands still
CONVERGED = {"Solve_Succeeded", "Solved_To_Acceptable_Level"}
_P = ("dx", "dy", "nx", "ny", "speed", "w_fast", "w_ls", "w_cos", "w_swing", "w_motor")
DEG = math.pi / 180


@dataclass
class GaitSolution(Climb):
    """Outcome of :meth:`GaitOptimizer.solve`.

    Attributes
    ----------
    status : str
        ``"success"``, ``"infeasible"`` (target unreachable within the bounds: the fields
        describe the closest achievable gait) or ``"failed"`` (IPOPT's reason in message).
    message : str
        Human-readable outcome.
    gait : Gait or None
        Optimised gait parameters.
    velocity : ndarray, shape (2,)
        Stride velocity of the periodic orbit, m/s.
    verified_velocity : ndarray, shape (2,)
        Steady velocity of an independent forward simulation from the upright start, m/s.
    verified_steps : int
        Steps of that simulation.
    floquet_multipliers : ndarray of complex, shape (2,)
        Eigenvalues of the stride map's Jacobian at the periodic orbit.
    stable : bool
        All Floquet multipliers have magnitude below 1.
    periodicity_residual : float
        Largest continuity/reset/periodicity defect at the solution (rad, rad/s).
    solve_time_s : float
        Wall time of the whole solve (seeding sweep, IPOPT starts, verification), s.
    starts_tried, starts_converged : int
        IPOPT starts made and how many converged.
    iterations : list of int
        IPOPT iterations per start.
    orbit : dict
        Node states ``XL``, ``XR`` (2 x M) of the periodic orbit.
    """

    status: str
    message: str
    problem: Problem
    gait: Gait | None = None
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    verified_velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    verified_steps: int = 0
    floquet_multipliers: np.ndarray = field(default_factory=lambda: np.full(2, np.nan + 0j))
    stable: bool = False
    periodicity_residual: float = math.nan
    solve_time_s: float = 0.0
    starts_tried: int = 0
    starts_converged: int = 0
    iterations: list[int] = field(default_factory=list)
    orbit: dict[str, np.ndarray] = field(default_factory=dict)
    peak_motor_speed_rpm: dict[str, float] = field(default_factory=dict)

    @property
    def success(self) -> bool:
        """True when the target was met."""
        return self.status == SUCCESS

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object). Units: m/s, deg, s."""
        vv = self.verified_velocity
        return {
            "status": self.status, "message": self.message,
            "target": {"heading_deg": self.problem.heading_deg, "speed": self.problem.speed,
                       "problem": self.problem.name},
            "gait": self.gait.degrees() if self.gait else None,
            "velocity": self.velocity.tolist(), "speed": self.speed,
            "heading_deg": self.heading_deg,
            "verified": {"velocity": vv.tolist(), "steps": self.verified_steps,
                         "speed": float(np.hypot(*vv)),
                         "heading_deg": float(np.degrees(np.arctan2(vv[1], vv[0]))),
                         "velocity_error": float(np.hypot(*(vv - self.velocity)))},
            "floquet_multipliers": np.abs(self.floquet_multipliers).tolist(),
            "stable": self.stable, "periodicity_residual": self.periodicity_residual,
            "solve_time_s": self.solve_time_s,
            "starts": {"tried": self.starts_tried, "converged": self.starts_converged},
            "iterations": self.iterations, "peak_motor_speed_rpm": self.peak_motor_speed_rpm,
            "units": {"velocity": "m/s", "gait": "Am, Om, phim in deg; tp in s"},
        }


@dataclass(frozen=True)
class Limits:
    """Bounds of one solve, SI units, from the robot file and the problem."""

    Am: tuple[float, float]
    Om: tuple[float, float]
    phim: tuple[float, float]
    tp: tuple[float, float]
    sprawl: tuple[float, float]
    arm_speed_max: float
    sprawl_speed_max: float


def limits(problem: Problem, robot: RobotParams) -> Limits:
    """Intersect the problem's bounds with the robot's limits (the problem can only tighten)."""
    from gaitopt.core.errors import InputError

    geo_lo, geo_hi = robot.sprawl_geometry_limits
    sprawl = (max(robot.sprawl_min, geo_lo + DEG), min(robot.sprawl_max, geo_hi - DEG))
    tp_arm = 2 * math.pi * robot.N / robot.arm_motor_speed_max  # arm motor: N 2 pi / tp <= max
    tp = (max(problem.tp_s[0], robot.tp_min, tp_arm), min(problem.tp_s[1], robot.tp_max))
    Am = (problem.Am_deg[0] * DEG, min(problem.Am_deg[1] * DEG, (sprawl[1] - sprawl[0]) / 2))
    Om = (max(problem.Om_deg[0] * DEG, sprawl[0]), min(problem.Om_deg[1] * DEG, sprawl[1]))
    phim = tuple(v * DEG for v in problem.phim_deg)
    for name, (lo, hi), unit, k in (("tp_s", tp, "s", 1), ("Am_deg", Am, "deg", 1 / DEG),
                                    ("Om_deg", Om, "deg", 1 / DEG)):
        if lo > hi:
            raise InputError(f"bounds.{name}: empty range [{lo * k:.4g}, {hi * k:.4g}] {unit} "
                             "after applying the robot's limits")
    return Limits(Am=Am, Om=Om, phim=phim, tp=tp, sprawl=sprawl,  # type: ignore[arg-type]
                  arm_speed_max=robot.arm_motor_speed_max,
                  sprawl_speed_max=robot.sprawl_motor_speed_max)


class GaitOptimizer:
    """Multiple-shooting gait optimiser for one robot; build once, solve many problems.

    Parameters
    ----------
    robot : RobotParams, optional
        Robot description (default: the paper's robot).
    nodes_per_phase : int
        Shooting nodes per stance phase (a divisor of 40).
    progress : callable, optional
        ``progress(done, total, text)`` called during a solve (the CLI draws a bar with it).
    """

    def __init__(self, robot: RobotParams | None = None, nodes_per_phase: int = 4,
                 progress: Callable[[int, int, str], None] | None = None) -> None:
        self.robot = load_robot() if robot is None else robot
        Problem(nodes_per_phase=nodes_per_phase)  # validates the node count
        self.nodes = nodes_per_phase
        self.progress = progress
        self._seed_cache: dict[tuple, tuple[np.ndarray, np.ndarray]] = {}
        t0 = time.perf_counter()
        self._build()
        self.build_time_s = time.perf_counter() - t0

    # ------------------------------------------------------------------ NLP
    def _build(self) -> None:
        rob = self.robot
        tr = stride(self.nodes)
        self._stride = tr
        phys = ca.DM([float(getattr(rob, n)) for n in model.PHYS_NAMES])
        sub = lambda e: ca.substitute(e, tr.phys, phys)  # noqa: E731  (robot fixed per build)
        v = sub(tr.velocity)
        par = ca.MX.sym("par", len(_P))
        P = {name: par[i] for i, name in enumerate(_P)}
        d, n = ca.vertcat(P["dx"], P["dy"]), ca.vertcat(P["nx"], P["ny"])
        Am, Om, tp = tr.w[0], tr.w[1], tr.w[3]
        vd, vn = ca.dot(v, d), ca.dot(v, n)
        omega = 2 * ca.pi / tp
        sprawl_rate = rob.Ns * Am * omega  # peak sprawl motor speed, rad/s (theta_m' = Am w)
        arm_rate = rob.N * omega  # arm motor speed, rad/s (eq. 15)
        f = (P["w_fast"] * (-vd / V_REF)
             + P["w_ls"] * (((vd - P["speed"]) / V_REF) ** 2 + (vn / V_REF) ** 2)
             + P["w_cos"] * (-vd / ca.sqrt(ca.dot(v, v) + 1e-8))
             + P["w_swing"] * (Am / SWING_REF) ** 2
             + P["w_motor"] * ((sprawl_rate / rob.sprawl_motor_speed_max) ** 2
                               + (arm_rate / rob.arm_motor_speed_max) ** 2))
        g = ca.vertcat(sub(tr.defects), vn, vd - P["speed"], Om - Am, Om + Am,
                       rob.Ns * Am * 2 * ca.pi - rob.sprawl_motor_speed_max * tp)
        self._n_defects = tr.defects.numel()
        opts = {"expand": True, "print_time": False, "ipopt.print_level": 0, "ipopt.sb": "yes",
                "ipopt.tol": 1e-9, "ipopt.constr_viol_tol": 1e-10, "ipopt.max_iter": 150,
                "ipopt.hessian_approximation": "limited-memory"}
        self._solver = ca.nlpsol("gait_nlp", "ipopt", {"x": tr.z, "f": f, "g": g, "p": par}, opts)
        self._g = ca.Function("g", [tr.z, par], [g]).expand()
        self._v = ca.Function("v", [tr.z], [v]).expand()
        self._phys = np.array(phys).ravel()

    def _bounds(self, lim: Limits, heading: bool, speed: bool = False) -> dict[str, np.ndarray]:
        """Variable and constraint bounds; ``heading``/``speed`` make v.n = 0 / v.d = speed."""
        nz = 4 + 4 * self.nodes
        lbx, ubx = np.full(nz, -np.inf), np.full(nz, np.inf)
        lbx[:4] = [lim.Am[0], lim.Om[0], lim.phim[0], lim.tp[0]]
        ubx[:4] = [lim.Am[1], lim.Om[1], lim.phim[1], lim.tp[1]]
        if lim.phim[1] - lim.phim[0] >= 2 * math.pi:  # phim is periodic: no artificial wall
            lbx[2], ubx[2] = -np.inf, np.inf
        nd = self._n_defects
        free = (-np.inf, np.inf)
        vn, vs = (0.0, 0.0) if heading else free, (0.0, 0.0) if speed else free
        lbg = np.concatenate([np.zeros(nd), [vn[0], vs[0], lim.sprawl[0], -np.inf, -np.inf]])
        ubg = np.concatenate([np.zeros(nd), [vn[1], vs[1], np.inf, lim.sprawl[1], 0.0]])
        return {"lbx": lbx, "ubx": ubx, "lbg": lbg, "ubg": ubg}

    # ---------------------------------------------------------------- seeds
    def _sweep(self, lim: Limits) -> tuple[np.ndarray, np.ndarray]:
        """Coarse grid of gaits within the limits and their steady velocities (8 steps)."""
        key = (lim.Am, lim.Om, lim.phim, lim.tp, lim.sprawl)
        if key in self._seed_cache:
            return self._seed_cache[key]
        Ams = np.linspace(lim.Am[0], lim.Am[1], 5)
        Oms = np.linspace(lim.Om[0], lim.Om[1], 7)
        span = min(lim.phim[1] - lim.phim[0], 2 * math.pi)
        phims = lim.phim[0] + span * np.arange(8) / (8 if span >= 2 * math.pi else 7)
        tps = np.geomspace(lim.tp[0], lim.tp[1], 5)
        grid = np.array(np.meshgrid(Ams, Oms, phims, tps, indexing="ij")).reshape(4, -1).T
        ok = ((grid[:, 1] - grid[:, 0] >= lim.sprawl[0] - 1e-12)
              & (grid[:, 1] + grid[:, 0] <= lim.sprawl[1] + 1e-12)
              & (self.robot.Ns * grid[:, 0] * 2 * np.pi / grid[:, 3] <= lim.sprawl_speed_max))
        grid = grid[ok]
        vel = np.full((len(grid), 2), np.nan)
        for i, w in enumerate(grid):
            res = simulate(Gait(*w), self.robot, steps=8, samples=self.nodes,
                           substeps=STEPS_PER_PHASE // self.nodes)
            if res.success:
                vel[i] = res.velocity
            if self.progress and i % 32 == 0:
                self.progress(i, len(grid), "seeding sweep")
        self._seed_cache[key] = (grid, vel)
        return grid, vel

    def _initial_guess(self, w: np.ndarray) -> np.ndarray | None:
        """Decision vector from a forward simulation: the node states of its last stride."""
        m = self.nodes
        res = simulate(Gait(*w), self.robot, steps=8, samples=m, substeps=STEPS_PER_PHASE // m)
        if not res.success:
            return None
        X = np.vstack([res.theta, res.theta_dot])
        left, right = X[:, 6 * (m + 1):6 * (m + 1) + m], X[:, 7 * (m + 1):7 * (m + 1) + m]
        return np.concatenate([w, left.ravel(order="F"), right.ravel(order="F")])

    # ---------------------------------------------------------------- solve
    def solve(self, problem: Problem) -> GaitSolution:
        """Solve a gait design problem; never raises for an unreachable target.

        Raises
        ------
        InputError
            When the problem's bounds are inconsistent with the robot's limits, or its node
            count differs from the optimiser's.
        """
        from gaitopt.core.errors import InputError

        if problem.nodes_per_phase != self.nodes:
            raise InputError(f"solver.nodes_per_phase = {problem.nodes_per_phase} differs from "
                             f"this optimiser's {self.nodes}; build a GaitOptimizer for it")
        t0 = time.perf_counter()
        lim = limits(problem, self.robot)
        psi = problem.heading_deg * DEG
        d, n = np.array([math.cos(psi), math.sin(psi)]), np.array([-math.sin(psi), math.cos(psi)])
        grid, vel = self._sweep(lim)
        fastest = problem.speed is None
        reg = [problem.swing_weight, problem.motor_speed_weight]
        if fastest:  # maximise v.d on the heading (v.n = 0)
            score = vel @ d - 2 * np.abs(vel @ n)
            par = [*d, *n, 0.0, 1.0, 0.0, 0.0, *reg]
        else:  # v = speed d as constraints; the objective is the regularisation alone
            score = -np.hypot(*(vel - problem.speed * d).T)
            par = [*d, *n, problem.speed, 0.0, 0.0, 0.0, *reg]
        seeds = self._pick(grid, np.where(np.isfinite(score), score, -np.inf), problem.starts)
        runs = self._run_starts(seeds, par, self._bounds(lim, True, not fastest), "start")
        sol = GaitSolution(status=FAILED, message="", problem=problem, starts_tried=len(seeds),
                           starts_converged=sum(r["ok"] for r in runs),
                           iterations=[r["iter"] for r in runs])
        good = [r for r in runs if r["ok"]]
        if good:
            self._fill(sol, min(good, key=lambda r: r["f"]), lim)
            if fastest and sol.velocity @ d < MIN_SPEED:
                sol.status = INFEASIBLE
                sol.message = (f"heading {problem.heading_deg:g} deg is not reachable within "
                               f"the bounds: the best periodic gait on it stands still")
            else:
                sol.status = SUCCESS
                sol.message = f"{problem.target_text}: {sol.speed:.4g} m/s"
        else:
            # What is reachable? Fastest: maximise the cosine to the heading; speed: least
            # squares to the target velocity; both without the target constraints.
            par_c = ([*d, *n, 0.0, 0.0, 0.0, 1.0, 0.0, 0.0] if fastest
                     else [*d, *n, problem.speed, 0.0, 1.0, 0.0, 0.0, 0.0])
            closest = self._run_starts(seeds, par_c, self._bounds(lim, False), "closest")
            ok = [r for r in closest if r["ok"]]
            reasons = sorted({r["status"] for r in runs})
            if not ok:
                sol.message = f"IPOPT failed from every start: {', '.join(reasons)}"
            else:
                self._fill(sol, min(ok, key=lambda r: r["f"]), lim)
                miss = abs((sol.heading_deg - problem.heading_deg + 180) % 360 - 180)
                short = not fastest and abs(sol.speed - problem.speed) > 0.005 * problem.speed
                if miss > 0.5 or short:
                    sol.status = INFEASIBLE
                    sol.message = (f"{problem.target_text} is not reachable within the bounds;"
                                   f" closest: {sol.speed:.4g} m/s on heading "
                                   f"{sol.heading_deg:.1f} deg")
                else:
                    sol.message = (f"IPOPT failed from every start ({', '.join(reasons)}), "
                                   "although the target is reachable")
        sol.solve_time_s = time.perf_counter() - t0
        return sol

    def _pick(self, grid: np.ndarray, score: np.ndarray, k: int) -> list[np.ndarray]:
        """The k best-scoring grid points, skipping near-duplicates."""
        scale = np.array([10 * DEG, 10 * DEG, 60 * DEG, 0.3])
        chosen: list[np.ndarray] = []

        def distance(a: np.ndarray, b: np.ndarray) -> float:
            diff = np.abs(a - b)
            diff[2] = abs((a[2] - b[2] + math.pi) % (2 * math.pi) - math.pi)  # phim is periodic
            return float(np.max(diff / scale))

        for i in np.argsort(-score):
            if not np.isfinite(score[i]):
                break
            if all(distance(grid[i], c) > 1 for c in chosen):
                chosen.append(grid[i])
            if len(chosen) == k:
                break
        return chosen

    def _run_starts(self, seeds: list[np.ndarray], par: list[float], bounds: dict,
                    label: str) -> list[dict[str, Any]]:
        runs = []
        for i, w in enumerate(seeds):
            if self.progress:
                self.progress(i, len(seeds), f"IPOPT {label} {i + 1}/{len(seeds)}")
            z0 = self._initial_guess(w)
            if z0 is None:
                runs.append({"ok": False, "status": "seed simulation failed", "iter": 0})
                continue
            out = self._solver(x0=z0, p=par, **bounds)
            st = self._solver.stats()
            z = np.array(out["x"]).ravel()
            runs.append({"ok": st["return_status"] in CONVERGED, "status": st["return_status"],
                         "iter": int(st["iter_count"]), "f": float(out["f"]), "z": z,
                         "par": par})
        if self.progress:
            self.progress(len(seeds), len(seeds), f"IPOPT {label}s done")
        return runs

    def _fill(self, sol: GaitSolution, run: dict[str, Any], lim: Limits) -> None:
        """Gait, orbit, periodicity, Floquet multipliers and verification of one solution."""
        z, m = run["z"], self.nodes
        Am, Om, phim, tp = z[:4]
        phim = phim % (2 * math.pi) if lim.phim[1] - lim.phim[0] >= 2 * math.pi else phim
        if Am < 1e-8:  # without a sprawl swing the phase has no meaning: report the nominal pi
            Am, phim = 0.0, math.pi
        sol.gait = Gait(Am, Om, phim, tp)
        sol.velocity = np.array(self._v(z)).ravel()
        g = np.array(self._g(z, run["par"])).ravel()
        sol.periodicity_residual = float(np.max(np.abs(g[:self._n_defects])))
        XL = z[4:4 + 2 * m].reshape(2, m, order="F")
        XR = z[4 + 2 * m:].reshape(2, m, order="F")
        sol.orbit = {"XL": XL, "XR": XR}
        J = np.array(stride_map(m)(XL[:, 0], z[:4], self._phys)[1])
        sol.floquet_multipliers = np.linalg.eigvals(J)
        sol.stable = bool(np.all(np.abs(sol.floquet_multipliers) < 1))
        steps = sol.problem.verify_steps
        res = simulate(sol.gait, self.robot, steps=steps)
        if res.success:  # steady: the second half of the run, well past the transient
            half = (steps // 2) & ~1
            sol.verified_velocity, _ = steady_velocity(res.footholds[half - 2:], tp)
        sol.verified_steps = steps
        rob = self.robot
        sol.peak_motor_speed_rpm = {
            "arm": rob.N * 2 * math.pi / tp * 60 / (2 * math.pi),
            "sprawl": rob.Ns * Am * 2 * math.pi / tp * 60 / (2 * math.pi)}


def optimize(problem: Problem, robot: RobotParams | None = None,
             progress: Callable[[int, int, str], None] | None = None) -> GaitSolution:
    """Build an optimiser for ``robot`` and solve ``problem`` (see :class:`GaitOptimizer`)."""
    return GaitOptimizer(robot, problem.nodes_per_phase, progress).solve(problem)
