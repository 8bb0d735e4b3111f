"""Calibration by nonlinear least squares on the recorded COM positions.

The unknowns are the fitted robot-file parameters (F and C by default) and, per run, the
nuisance unknowns: the time offset (recording time of the gait's t = 0), the origin
(recording coordinates of the first left-hand foothold) and optionally a camera rotation.
The residuals are predicted minus measured COM at every sample,

    r_i = origin + R(phi) COM_model(t_i - offset; params) - xy_i,

both coordinates (``method="xy"``) or x only (``"lateral"``, as the paper did). The model's
COM and its exact sensitivities come from :mod:`gaitopt.fit.predict` (CasADi forward AD
through the RK4 steps and the reset maps, cubic Hermite in time); the solver is the bounded
Levenberg-Marquardt of :mod:`gaitopt.fit.lm`.

The cost is multi-modal in the time offset (every step looks alike), so each run's offset
is first scanned on a fine grid at the starting parameters (the origin solved in closed
form at each grid point), seeded also from the first large motion in the data; the best
few local minima are refined with the parameters held, and full fits start from them. The
uncertainty is sigma^2 (J^T J)^-1 at the optimum, sigma^2 = norm(r)^2 / (m - n).
"""

from __future__ import annotations

import dataclasses
import math
import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import fmt
from gaitopt.core.results import Status
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.fit.data import (
    MAX_ITER,
    MAX_SAMPLES_PER_STRIDE,
    MAX_STARTS,
    MAX_TOTAL_STEPS,
    Run,
    check_run,
    decimate,
    noise_level,
)
from gaitopt.fit.lm import LMResult, levenberg_marquardt
from gaitopt.fit.offset_scan import offset_costs, scan_grid
from gaitopt.fit.parameters import DEFAULT_PARAMS, FIT_PARAMS, parse_params
from gaitopt.fit.predict import DEFAULT_NODES, Prediction, Predictor, gait_inputs
from gaitopt.fit.result import FitResult, RunFit
from gaitopt.fit.uncertainty import correlation, covariance, identifiability

METHODS = ("xy", "lateral")
#: Largest camera rotation searched, rad.
MAX_ROTATION = math.radians(20)
#: How far before the first sample the gait may have started, in strides.
EARLY_STRIDES = 2.0
#: A fit whose RMS residual exceeds this many times the data's own noise
#: (:func:`gaitopt.fit.data.noise_level`) does not describe the data: failed.
RESIDUAL_NOISE_RATIO = 10.0
#: ... unless the residual is below this, m (noise-free or coarsely quantised data, whose
#: noise estimate is near zero, against the prediction's own error of a fraction of a mm).
RESIDUAL_FLOOR_M = 0.01
#: Most points of the dense fitted COM path kept for plots.
MAX_PATH_POINTS = 50_000
#: A full-fit start is abandoned once the minimum of its linearised residuals is more than this
#: many times the best converged start's sum of squares (:meth:`Calibration.solve`).
ABANDON_RATIO = 4.0


class _Screen:
    """The test of :meth:`Calibration.solve` that ends a full-fit start in another basin: the
    minimum of its residuals linearised where it stands (what the Gauss-Newton model says
    any step from there can reach) is above ``ratio`` times the best converged cost of
    ``tried``."""

    def __init__(self, tried: list[LMResult], ratio: float | None) -> None:
        conv = [r.cost for r in tried if r.converged]
        self.bound = ratio * min(conv) if conv and ratio is not None else math.inf

    def __call__(self, iterations: int, cost: float, model_min: float) -> str:
        if model_min > self.bound:
            return (f"abandoned at iteration {iterations}: the minimum of the linearised "
                    f"residuals, {model_min:.3g}, is above {self.bound:.3g} (another basin)")
        return ""


@dataclass
class _Setup:
    """One run prepared for the fit: its predictor and the columns of its unknowns."""

    run: Run
    predictor: Predictor
    off_bounds: tuple[float, float]
    cols: dict[str, int]
    raw_samples: int = 0  # the recording's samples before a decimation


def rotation(phi: float) -> tuple[np.ndarray, np.ndarray]:
    """The camera rotation matrix R(phi) and its derivative dR/dphi (phi in rad)."""
    c, s = math.cos(phi), math.sin(phi)
    return np.array([[c, -s], [s, c]]), np.array([[-s, -c], [c, -s]])


class Calibration:
    """The least-squares problem of one set of runs; :meth:`solve` fits it.

    Parameters are as :func:`fit`.
    """

    def __init__(self, runs: Sequence[Run], robot: RobotParams | None = None,
                 params: Sequence[str] | str = DEFAULT_PARAMS, method: str = "xy",
                 fit_rotation: bool = False, nodes: int = DEFAULT_NODES,
                 use_compiled: bool = True) -> None:
        self.robot = load_robot() if robot is None else robot
        if not isinstance(self.robot, RobotParams):
            raise InputError(f"robot must be a gaitopt.RobotParams, got {type(robot).__name__}")
        self.names = parse_params(params)
        if method not in METHODS:
            raise InputError(f"method must be one of {', '.join(METHODS)}, got {method!r}")
        runs = list(runs)
        if not runs:
            raise InputError("give at least one run (a recording and its gait)")
        self.method, self.fit_rotation = method, bool(fit_rotation)
        self.specs = [FIT_PARAMS[n] for n in self.names]
        self.attrs = tuple(s.attr for s in self.specs)
        k = len(self.names)
        z_lo = [s.to_si(s.lower) for s in self.specs]  # bounds and start of z, SI units
        z_hi = [s.to_si(s.upper) for s in self.specs]
        z_start = [float(getattr(self.robot, a)) for a in self.attrs]

        def unknown(lower: float, upper: float, start: float) -> None:
            z_lo.append(lower)
            z_hi.append(upper)
            z_start.append(start)

        col = k
        self.setups: list[_Setup] = []
        #: What was done to the data, one line each (a dense recording decimated).
        self.notes: list[str] = []
        for i, run in enumerate(runs, start=1):
            if not isinstance(run, Run):
                raise InputError(f"run {i} must be a gaitopt.fit.Run, got {type(run).__name__}")
            check_run(run, self.robot, f"run {i} ({run.file})")
            raw = len(run.recording.t)
            rec, block = decimate(run.recording, run.gait.tp)
            if block > 1:
                self.notes.append(
                    f"{run.file}: {len(run.recording.t)} samples at "
                    f"{1 / run.recording.sample_period:.4g} Hz averaged in blocks of {block} to "
                    f"{len(rec.t)} ({1 / rec.sample_period:.4g} Hz, at most "
                    f"{MAX_SAMPLES_PER_STRIDE} per stride: the model resolves tp / "
                    f"{2 * nodes} = {1000 * run.gait.tp / (2 * nodes):.3g} ms)")
                run = dataclasses.replace(run, recording=rec)
            t, tp = run.recording.t, run.gait.tp
            lo = t[0] - EARLY_STRIDES * tp if run.time_offset is None else run.time_offset
            hi = t[-1] - 2 * tp if run.time_offset is None else run.time_offset
            steps = int(math.ceil((t[-1] - lo) / (tp / 2) + 1e-9)) + 1
            cols: dict[str, int] = {}
            if run.time_offset is None:
                cols["offset"], col = col, col + 1
                unknown(lo, hi, 0.5 * (lo + hi))
            if run.origin is None:
                for name in ("ox", "oy") if method == "xy" else ("ox",):
                    cols[name], col = col, col + 1
                    unknown(-np.inf, np.inf, 0.0)
            if self.fit_rotation:
                cols["rot"], col = col, col + 1
                unknown(-MAX_ROTATION, MAX_ROTATION, 0.0)
            total_steps = steps + sum(x.predictor.steps for x in self.setups)
            if total_steps > MAX_TOTAL_STEPS:
                raise InputError(f"the runs span {total_steps} steps with run {i} ({run.file}); "
                                 f"one fit takes at most {MAX_TOTAL_STEPS}: fit fewer or "
                                 "shorter runs")
            pred = Predictor(steps, self.attrs, nodes, use_compiled,
                             gait_inputs(run.gait, self.robot)[2])
            self.setups.append(_Setup(run, pred, (lo, hi), cols, raw))
        self.z_lo, self.z_hi = np.array(z_lo), np.array(z_hi)
        self.z_start = np.array(z_start)
        self.n_unknowns = col

    # ---------------------------------------------------------------- the model
    def robot_at(self, z: np.ndarray) -> RobotParams:
        """The robot with the fitted parameters of z (InputError when out of its range)."""
        return self.robot.replace(**{a: float(v) for a, v in zip(self.attrs, z)})

    def trajectories(self, z: np.ndarray, full: bool = False) -> list[Prediction] | None:
        """Each run's simulated trajectory at the parameters of z; None if one fails.

        Only the steps the run's samples reach at the time offset of z are simulated, or
        (``full``) every step any allowed offset needs.
        """
        try:
            robot = self.robot_at(z)
            for s in self.setups:
                s.run.gait.check_geometry(robot)
        except InputError:
            return None
        out = []
        for s in self.setups:
            steps = None
            if not full:
                off = self.nuisance(s, z)[0]
                steps = int(math.ceil((s.run.recording.t[-1] - off) / (s.run.gait.tp / 2)
                                      + 1e-9)) + 1
            p, shape, _ = gait_inputs(s.run.gait, robot)
            tr = s.predictor.simulate(p, s.run.theta_b0, steps, shape)
            if tr is None:
                return None
            out.append(tr)
        return out

    def nuisance(self, s: _Setup, z: np.ndarray) -> tuple[float, np.ndarray, float]:
        """Time offset (s), origin (m) and rotation (rad) of run s in z."""
        c, run = s.cols, s.run
        if "offset" in c:
            off = float(z[c["offset"]])
        elif run.time_offset is not None:
            off = run.time_offset
        else:  # an unknown offset always has a column in z
            raise RuntimeError(f"run {run.file}: its time offset is neither given nor fitted")
        if run.origin is not None:
            origin = np.array(run.origin, dtype=float)
        else:
            origin = np.array([z[c["ox"]], z[c["oy"]] if "oy" in c else 0.0])
        return off, origin, float(z[c["rot"]]) if "rot" in c else 0.0

    def run_residual(self, s: _Setup, tr: Prediction, z: np.ndarray, jac: bool = True,
                     params: bool = True) -> tuple[np.ndarray, np.ndarray | None]:
        """Residuals (predicted - measured, m) of one run and their Jacobian in z
        (``params`` False: the fitted parameters' columns left zero, for a nuisance-only
        refinement)."""
        off, origin, phi = self.nuisance(s, z)
        rec = s.run.recording
        com, rate, dpar = tr.at(rec.t - off, sensitivities=jac and params)
        R, dR = rotation(phi)
        res = origin + com @ R.T - rec.xy
        keep = slice(0, 1) if self.method == "lateral" else slice(0, 2)
        r = res[:, keep].ravel()
        if not jac:
            return r, None
        if params and dpar is None:  # Prediction.at gives them whenever they are asked for
            raise RuntimeError("the trajectory gave no parameter sensitivities")
        J = np.zeros((len(r), self.n_unknowns))
        k = len(self.names)
        if dpar is not None:
            J[:, :k] = np.einsum("ij,njk->nik", R, dpar)[:, keep].reshape(len(r), k)
        c = s.cols
        if "offset" in c:
            J[:, c["offset"]] = (-(rate @ R.T))[:, keep].ravel()
        for axis, name in ((0, "ox"), (1, "oy")):
            if name in c:
                e = np.zeros((len(rec.t), 2))
                e[:, axis] = 1.0
                J[:, c[name]] = e[:, keep].ravel()
        if "rot" in c:
            J[:, c["rot"]] = (com @ dR.T)[:, keep].ravel()
        return r, J

    def residuals(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray] | None:
        """All residuals (m) and the Jacobian at z; None where the model fails."""
        trs = self.trajectories(z)
        if trs is None:
            return None
        parts = [self.run_residual_jacobian(s, tr, z) for s, tr in zip(self.setups, trs)]
        return np.concatenate([p[0] for p in parts]), np.vstack([p[1] for p in parts])

    def run_residual_jacobian(self, s: _Setup, tr: Prediction, z: np.ndarray
                              ) -> tuple[np.ndarray, np.ndarray]:
        """:meth:`run_residual` with its Jacobian (never None)."""
        r, J = self.run_residual(s, tr, z, jac=True)
        if J is None:
            raise RuntimeError("run_residual gave no Jacobian")
        return r, J

    # ---------------------------------------------------------------- starts
    def offset_candidates(self, s: _Setup, tr: Prediction, count: int) -> list[float]:
        """Time offsets (s) at the best local minima of the cost over a fine offset grid.

        At every grid offset the origin is solved in closed form (its least-squares value,
        the mean difference); the grid spacing is the sample period over the smallest
        integer that makes it at most half the sample period and tp / 100, and the model is
        evaluated once on the grid of gait times all offsets share
        (:func:`gaitopt.fit.offset_scan.offset_costs`: O(L log L) for L samples). The seed
        from the first large motion in the data is added.
        """
        rec, (lo, hi) = s.run.recording, s.off_bounds
        if hi <= lo:
            return [lo]
        delta, n_off = scan_grid(lo, hi, rec.sample_period,
                                 min(rec.sample_period / 2, s.run.gait.tp / 100))
        grid = lo + delta * np.arange(n_off)
        axes = 1 if self.method == "lateral" else 2
        costs = offset_costs(rec.t, rec.xy[:, :axes], lo, delta, n_off,
                             lambda tau: tr.at(tau, sensitivities=False)[0],
                             None if s.run.origin is None else np.asarray(s.run.origin))
        interior = np.r_[True, costs[1:] <= costs[:-1]] & np.r_[costs[:-1] <= costs[1:], True]
        order = [i for i in np.argsort(costs) if interior[i]]
        picked: list[float] = []
        onset = self.onset_seed(s, tr)
        if onset is not None and lo <= onset <= hi:
            picked.append(onset)
        sep = s.run.gait.tp / 8
        for i in order:
            if len(picked) >= count + (onset is not None):
                break
            if all(abs(grid[i] - q) > sep for q in picked):
                picked.append(float(grid[i]))
        return picked

    @staticmethod
    def onset_seed(s: _Setup, tr: Prediction) -> float | None:
        """Offset (s) that lines up the data's first large motion with the model's.

        The data's noise is estimated from its second differences; a motion is large when
        the COM leaves its position over the first samples by max(10 mm, 6 noise). None
        when the recording does not begin at rest.
        """
        rec = s.run.recording
        d2 = np.diff(rec.xy, 2, axis=0)
        noise = 1.4826 * float(np.median(np.abs(d2 - np.median(d2, axis=0)))) / math.sqrt(6)
        thresh = max(0.01, 6 * noise)
        base = np.median(rec.xy[:3], axis=0)
        moved = np.linalg.norm(rec.xy - base, axis=1) > thresh
        if not moved.any() or np.argmax(moved) < 3:
            return None
        tau = np.linspace(0.0, tr.end, 40 * tr.steps + 1)
        com = tr.at(tau, sensitivities=False)[0]
        m_moved = np.linalg.norm(com - com[0], axis=1) > thresh
        if not m_moved.any():
            return None
        return float(rec.t[np.argmax(moved)] - tau[np.argmax(m_moved)])

    def refine_nuisance(self, s: _Setup, tr: Prediction, z: np.ndarray, off: float
                        ) -> tuple[float, np.ndarray]:
        """Least-squares offset, origin and rotation of one run with the parameters held."""
        cols = [c for name, c in s.cols.items()]
        z = z.copy()
        if "offset" in s.cols:
            z[s.cols["offset"]] = off
        if s.run.origin is None:
            com = tr.at(s.run.recording.t - off, sensitivities=False)[0]
            mean = (s.run.recording.xy - com).mean(axis=0)
            for axis, name in ((0, "ox"), (1, "oy")):
                if name in s.cols:
                    z[s.cols[name]] = mean[axis]

        def fun(zn: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
            zz = z.copy()
            zz[cols] = zn
            r, J = self.run_residual(s, tr, zz, params=False)
            if J is None:
                raise RuntimeError("run_residual gave no Jacobian")
            return r, J[:, cols]

        res = levenberg_marquardt(fun, z[cols], self.z_lo[cols], self.z_hi[cols], max_iter=50)
        if res is None:  # not evaluable here (fun never fails): this start ranks last
            return math.inf, z
        z[cols] = res.z
        return res.cost, z

    # ---------------------------------------------------------------- solve
    def solve(self, starts: int = 4, max_iter: int = 100,
              progress: Callable[[int, int, str], None] | None = None,
              abandon_ratio: float | None = ABANDON_RATIO) -> FitResult:
        """Fit from several starts; the best converged one is the answer.

        Parameters
        ----------
        starts : int
            Full fits started, each from a different combination of the runs' best time
            offsets (1..:data:`MAX_STARTS`).
        max_iter : int
            Levenberg-Marquardt iterations per full fit (1..:data:`MAX_ITER`).
        progress : callable, optional
            ``progress(done, total, text)``.
        abandon_ratio : float or None
            A start is abandoned as soon as the minimum of its residuals linearised where it
            stands (the sum of squares the Gauss-Newton model says a step can reach) is more
            than this many times the best converged start's sum of squares: it is in another
            basin (typically the gait shifted by a stride) and cannot be the answer (on the
            test recordings that minimum, at a start's first iteration, is within 1.4x of
            where the start ends). None: every start runs to convergence (the same answer,
            slower).
        """
        for name, v, hi in (("starts", starts, MAX_STARTS), ("max_iter", max_iter, MAX_ITER)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 1 <= v <= hi:
                raise InputError(f"{name} must be an integer in 1..{hi}, got {fmt(v)}")
        # overflow in absurd data is found below (a non-finite fit is failed), not warned of
        with np.errstate(over="ignore", invalid="ignore", divide="ignore"):
            return self._solve(starts, max_iter, progress, abandon_ratio)

    def _solve(self, starts: int, max_iter: int,
               progress: Callable[[int, int, str], None] | None,
               abandon_ratio: float | None) -> FitResult:
        t_start = time.perf_counter()
        z0 = self.z_start.copy()
        k = len(self.names)
        trs = self.trajectories(z0, full=True)
        if trs is None:
            return self._failed("the model cannot be simulated at the starting values of the "
                                "robot file", z0, t_start)
        per_run: list[list[np.ndarray]] = []
        for s, tr in zip(self.setups, trs):
            cands = self.offset_candidates(s, tr, starts) if "offset" in s.cols else \
                [self.nuisance(s, z0)[0]]
            refined = sorted((self.refine_nuisance(s, tr, z0, off) for off in cands),
                             key=lambda cz: cz[0])
            per_run.append([zz for _, zz in refined])
        tried: list[LMResult] = []
        seen: set[tuple] = set()
        total = starts
        for j in range(starts):
            z = z0.copy()
            for s, zs in zip(self.setups, per_run):
                zj = zs[min(j, len(zs) - 1)]
                for c in s.cols.values():
                    z[c] = zj[c]
            key = tuple(np.round(z[k:], 6))
            if progress is not None:
                progress(j, total, f"fit from start {j + 1}/{starts}")
            if key in seen:
                continue
            seen.add(key)
            res = levenberg_marquardt(self.residuals, z, self.z_lo, self.z_hi, max_iter=max_iter,
                                      stop=_Screen(tried, abandon_ratio))
            if res is not None:
                tried.append(res)
        if progress is not None:
            progress(total, total, "fit done")
        if not tried:
            return self._failed("the model cannot be simulated at any start", z0, t_start)
        best = min(tried, key=lambda r: r.cost)  # the lowest cost of all starts ...
        if not best.converged:  # ... is the answer only if its solver converged
            conv = [r for r in tried if r.converged and r.cost <= best.cost * (1 + 1e-9)]
            if not conv:
                return self._failed(f"the best start did not converge: {best.message}",
                                    best.z, t_start, best, len(seen))
            best = conv[0]
        return self._result(best, len(seen), t_start)

    # ---------------------------------------------------------------- results
    def _run_fits(self, z: np.ndarray, trs: list[Prediction], sd: np.ndarray) -> list[RunFit]:
        out = []
        for s, tr in zip(self.setups, trs):
            rec = s.run.recording
            off, origin, phi = self.nuisance(s, z)
            R, _ = rotation(phi)
            com = tr.at(rec.t - off, sensitivities=False)[0]
            if self.method == "lateral" and s.run.origin is None:
                origin[1] = float(np.mean(rec.xy[:, 1] - (com @ R.T)[:, 1]))
            fitted = origin + com @ R.T
            r = (fitted - rec.xy)[:, :1 if self.method == "lateral" else 2]
            path_t = np.linspace(rec.t[0], rec.t[-1],
                                 min(max(20 * len(rec.t), 400), MAX_PATH_POINTS))
            path = origin + tr.at(path_t - off, sensitivities=False)[0] @ R.T
            c = s.cols
            se: dict[str, object] = {}
            if "offset" in c:
                se["time_offset_s"] = float(sd[c["offset"]])
            if "ox" in c:
                se["origin_m"] = [float(sd[c["ox"]]), float(sd[c["oy"]]) if "oy" in c
                                  else math.nan]
            if "rot" in c:
                se["rotation_deg"] = math.degrees(float(sd[c["rot"]]))
            shown = min(tr.steps, int(math.ceil((rec.t[-1] - off) / tr.half - 1e-9)))
            out.append(RunFit(
                file=s.run.file, sha256=rec.sha256, time_offset_s=off,
                origin_m=(float(origin[0]), float(origin[1])), rotation_deg=math.degrees(phi),
                rms_residual_m=float(np.sqrt(np.mean(r * r))), samples=s.raw_samples or len(rec.t),
                samples_used=len(rec.t), t=rec.t,
                measured=rec.xy, fitted=fitted, path_t=path_t, path=path,
                footholds=origin + tr.footholds[:max(shown, 0) + 1] @ R.T, stderr=se))
        return out

    def _result(self, res: LMResult, n_starts: int, t_start: float) -> FitResult:
        k = len(self.names)
        sd, corr = correlation(covariance(res.J, res.r, res.cost))
        corr = corr[:k, :k]
        params = {s.key: s.from_si(float(v)) for s, v in zip(self.specs, res.z[:k])}
        stderr = {s.key: abs(s.from_si(float(v))) for s, v in zip(self.specs, sd[:k])}
        trs = self.trajectories(res.z)
        if trs is None:  # evaluated by the solver, so not expected
            return self._failed("the model cannot be simulated at the fitted values", res.z,
                                t_start, res, n_starts)
        runs = self._run_fits(res.z, trs, sd)
        rms = float(np.sqrt(np.mean(res.r ** 2)))
        poor, warnings = identifiability(self.specs, params, stderr)
        for st in self.setups:
            if "offset" in st.cols and res.z[st.cols["offset"]] >= st.off_bounds[1] - 1e-9:
                return self._failed(
                    f"{st.run.file}: the gait's start was placed at the latest time allowed "
                    f"({st.off_bounds[1]:.3f} s): the recording holds less than two strides "
                    "of gait after it", res.z, t_start, res, n_starts)
        problem = self.implausible(res, sd, runs)
        if problem:
            return self._failed(problem, res.z, t_start, res, n_starts)
        robot = self.robot_at(res.z)
        values = ", ".join(f"{n} = {params[n]:.4g} +- {stderr[n]:.2g} {FIT_PARAMS[n].unit}"
                           for n in self.names)
        message = f"converged ({res.message}; {res.iterations} iterations)" + \
            (f": {values}" if values else "")
        if warnings:
            message += "; WARNING: " + "; ".join(warnings)
        return FitResult(status=Status.SUCCESS, message=message, params=params, stderr=stderr,
                         correlation=corr, rms_residual_m=rms, identifiable=not poor,
                         warnings=warnings, runs=runs, method=self.method, robot=robot,
                         start_robot=self.robot, units={n: FIT_PARAMS[n].unit for n in self.names},
                         solve_time_s=time.perf_counter() - t_start,
                         iterations=res.iterations, starts=n_starts, notes=list(self.notes))

    def implausible(self, res: LMResult, sd: np.ndarray, runs: list[RunFit]) -> str:
        """Why a converged fit is not a calibration, or ''.

        A fit whose residuals, Jacobian, values, time offsets or origins are not finite, or
        whose standard errors are NaN (an infinite one marks a direction the data do not
        determine, which is warned of), describes no data; nor does one whose RMS residual
        in a run exceeds :data:`RESIDUAL_NOISE_RATIO` times that run's own noise (and
        :data:`RESIDUAL_FLOOR_M`): the model cannot follow the recording (another gait, a
        unit slip, corrupt cells).
        """
        if not (np.isfinite(res.r).all() and np.isfinite(res.J).all()
                and np.isfinite(res.z).all()):
            return ("the fit is not finite (residuals or values overflow): the recording's "
                    "numbers are not a climb of this robot")
        if np.isnan(sd).any():
            return "the standard errors are not finite: the fit describes no data"
        axes = slice(0, 1) if self.method == "lateral" else slice(0, 2)
        for s, r in zip(self.setups, runs):
            if not (math.isfinite(r.time_offset_s) and all(map(math.isfinite, r.origin_m))
                    and math.isfinite(r.rms_residual_m)):
                return f"{r.file}: the fitted time offset or origin is not finite"
            noise = noise_level(s.run.recording.xy[:, axes])
            limit = max(RESIDUAL_NOISE_RATIO * noise, RESIDUAL_FLOOR_M)
            if r.rms_residual_m > limit:
                return (f"{r.file}: the RMS residual {1000 * r.rms_residual_m:.3g} mm is far "
                        f"above the data's own noise ({1000 * noise:.3g} mm; at most "
                        f"{1000 * limit:.3g} mm): the model does not follow this recording "
                        "(another gait, a unit slip or corrupt cells?)")
        return ""

    def _failed(self, message: str, z: np.ndarray, t_start: float, res: LMResult | None = None,
                n_starts: int = 0) -> FitResult:
        k = len(self.names)
        trs = self.trajectories(z)
        runs = self._run_fits(z, trs, np.full(self.n_unknowns, np.nan)) if trs else []
        return FitResult(
            status=Status.FAILED, message=message,
            params={s.key: s.from_si(float(v)) for s, v in zip(self.specs, z[:k])},
            stderr={n: math.nan for n in self.names}, correlation=np.full((k, k), np.nan),
            rms_residual_m=float(np.sqrt(np.mean(res.r ** 2))) if res is not None else math.nan,
            identifiable=False, warnings=[], runs=runs, method=self.method, robot=None,
            start_robot=self.robot, units={n: FIT_PARAMS[n].unit for n in self.names},
            solve_time_s=time.perf_counter() - t_start,
            iterations=res.iterations if res is not None else 0, starts=n_starts,
            notes=list(self.notes))


def fit(runs: Sequence[Run], robot: RobotParams | None = None,
        params: Sequence[str] | str = DEFAULT_PARAMS, method: str = "xy",
        fit_rotation: bool = False, starts: int = 4, max_iter: int = 100,
        nodes: int = DEFAULT_NODES, use_compiled: bool = True,
        progress: Callable[[int, int, str], None] | None = None) -> FitResult:
    """Calibrate robot-file parameters to recorded climbs by nonlinear least squares.

    Parameters
    ----------
    runs : sequence of Run
        Recordings with their gaits (:func:`gaitopt.fit.load_runs`, :class:`gaitopt.fit.Run`).
    robot : RobotParams, optional
        The robot to calibrate: its values start the fit and fill everything not fitted
        (default: the paper's robot).
    params : str or sequence of str
        Robot-file keys to fit (``"F,C"`` default; any of :data:`gaitopt.fit.FIT_PARAMS`).
    method : {"xy", "lateral"}
        Fit both COM coordinates, or x only (the paper's lateral least squares).
    fit_rotation : bool
        Also estimate each run's camera rotation against the wall.
    starts : int
        Full fits started from different time offsets (1..:data:`MAX_STARTS`).
    max_iter : int
        Levenberg-Marquardt iterations per start (1..:data:`MAX_ITER`).
    nodes : int
        RK4 steps (interpolation nodes) per step of the prediction.
    use_compiled : bool
        Evaluate the model as compiled C (cached on disk).
    progress : callable, optional
        ``progress(done, total, text)``.

    Returns
    -------
    FitResult
        ``status`` "success" or "failed" (the solver's reason in ``message``); the fitted
        values with standard errors, correlations and identifiability; per run the time
        offset, origin and residuals; on success the calibrated ``robot``.

    Raises
    ------
    InputError
        For a bad argument or run (the message names it and what is allowed).
    """
    cal = Calibration(runs, robot, params, method, fit_rotation, nodes, use_compiled)
    return cal.solve(starts=starts, max_iter=max_iter, progress=progress)
