"""Benchmark: calibrating F and C to recorded climbs, gaitopt fit vs scipy least_squares.

Run:  python3 bench/bench_fit.py [--reps-gaitopt 7] [--reps-scipy 3]

Two tasks (issue 10), each on synthetic recordings made by the independent scipy model
(tests/scipy_model.py, DOP853 rtol 1e-10) at F = 3.5 N, C = 22 N s/m, sampled at 30 Hz with
3 mm noise, 1.2345 s of rest before the gait, a shifted origin:

* one run: the vertical gait (0, -5, 180 deg, tp 2 s), 8 steps;
* three runs: tp = 2, 1.5 and 1 s (Om -5 deg), 8 steps each.

Unknowns: F, C and per run the time offset and the origin (x, y). Measured side by side in
one process, interleaved, after a warm-up (so gaitopt's step Functions are compiled and
loaded):

1. ``gaitopt.fit.fit(runs)``: the whole user-facing fit (offset scan, nuisance refinement,
   4 full Levenberg-Marquardt starts, uncertainty, per-run results);
2. gaitopt's Levenberg-Marquardt alone from one start (the same start as 3);
3. ``scipy.optimize.least_squares`` (trust-region reflective, 2-point finite-difference
   Jacobian) over the scipy model from one start: the robot file's F, C, the true offset
   + 40 ms, the origin from the first samples. solve_ivp (DOP853) at three tolerances: the
   loosest on a grid whose COM error against the reference is at most twice gaitopt's
   ("matched"), and rtol 1e-4 and 1e-6 (tighter: a smoother finite-difference Jacobian,
   fewer iterations). The fastest of them is the baseline of the ratio, and one start near
   the true offset favours scipy too (no scan, no multistart).

Plus one-time costs in fresh processes: the first fit with an empty compile cache (C code
generation and compilation of the step Functions) and with a warm one.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
from scipy.optimize import least_squares

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
import fit_data as fd  # noqa: E402
import scipy_model as sm  # noqa: E402

from gaitopt.core.gait import Gait  # noqa: E402
from gaitopt.core.robot import load_robot  # noqa: E402
from gaitopt.fit import Recording, Run, fit  # noqa: E402
from gaitopt.fit.lm import levenberg_marquardt  # noqa: E402
from gaitopt.fit.solve import Calibration  # noqa: E402

ONE = [(0.0, -5.0, 180.0, 2.0)]
THREE = [(0.0, -5.0, 180.0, 2.0), (0.0, -5.0, 180.0, 1.5), (0.0, -5.0, 180.0, 1.0)]
RTOL_GRID = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 1e-7, 1e-8]

_CHILD = r"""
import json, sys, time
sys.path.insert(0, {tests!r})
import numpy as np
t0 = time.perf_counter()
import gaitopt
from gaitopt.core.gait import Gait
from gaitopt.fit import Recording, Run, fit
from gaitopt.core.robot import load_robot
d = json.load(open({data!r}))
runs = [Run(Recording(path=__import__("pathlib").Path("r.csv"), t=np.array(r["t"]),
                      xy=np.array(r["xy"]), sha256="", rows=np.arange(len(r["t"])) + 2),
            Gait.from_degrees(*r["gait"])) for r in d]
t1 = time.perf_counter()
res = fit(runs, load_robot())
t2 = time.perf_counter()
fit(runs, load_robot())
t3 = time.perf_counter()
print(json.dumps({{"first": t2 - t1, "second": t3 - t2, "success": res.success}}))
"""


def make_runs(gaits: list[tuple], seed0: int = 0) -> list[Run]:
    runs = []
    for i, gd in enumerate(gaits):
        t, xy = fd.recording(gd, 8, seed=seed0 + i)
        rec = Recording(path=Path(f"run{i}.csv"), t=t, xy=xy, sha256="",
                        rows=np.arange(len(t)) + 2)
        runs.append(Run(rec, Gait.from_degrees(*gd)))
    return runs


def scipy_problem(runs: list[Run], rtol: float):
    base = fd.phys()

    def residual(z):
        out = []
        for i, run in enumerate(runs):
            g, rec = run.gait, run.recording
            off, ox, oy = z[2 + 3 * i: 5 + 3 * i]
            com = sm.com_at(g.Am, g.Om, g.phim, g.tp, dict(base, F=z[0], C=z[1]), rec.t - off,
                            rtol=rtol, atol=1e-2 * rtol)
            out.append((np.array([ox, oy]) + com - rec.xy).ravel())
        return np.concatenate(out)

    rob = load_robot()
    z0 = [rob.F, rob.C]
    for run in runs:
        g = run.gait
        com0 = sm.com_at(g.Am, g.Om, g.phim, g.tp, dict(base, F=rob.F, C=rob.C),
                         np.array([-1.0]))[0]
        z0 += [fd.OFFSET + 0.04, *(run.recording.xy[:5].mean(axis=0) - com0)]
    return residual, np.array(z0)


def choose_rtol(runs: list[Run]) -> tuple[float, float, float]:
    """Loosest rtol whose COM error (vs rtol 1e-10) is <= 2 x gaitopt's prediction error."""
    from gaitopt.fit.predict import Predictor
    from gaitopt.model.params import param_vector

    run = runs[0]
    g = run.gait
    tau = run.recording.t - fd.OFFSET
    rob = load_robot().replace(F=fd.TRUE_F, C=fd.TRUE_C)
    ref = sm.com_at(g.Am, g.Om, g.phim, g.tp, fd.phys(), tau, rtol=1e-10, atol=1e-12)
    steps = int(np.ceil(tau[-1] / (g.tp / 2))) + 1
    ours = Predictor(steps, ("F", "C")).simulate(param_vector(g, rob), 0.0).at(tau)[0]
    e_ours = float(np.abs(ours - ref).max())
    for rtol in RTOL_GRID:
        e = float(np.abs(sm.com_at(g.Am, g.Om, g.phim, g.tp, fd.phys(), tau, rtol=rtol,
                                   atol=1e-2 * rtol) - ref).max())
        if e <= 2 * e_ours:
            return rtol, e, e_ours
    return RTOL_GRID[-1], e, e_ours


def child_timing(cache: str, runs: list[Run]) -> dict:
    with tempfile.NamedTemporaryFile("w", suffix=".json", delete=False) as f:
        json.dump([{"t": r.recording.t.tolist(), "xy": r.recording.xy.tolist(),
                    "gait": list(r.gait.degrees().values())} for r in runs], f)
        data = f.name
    try:
        env = dict(os.environ, GAITOPT_CACHE_DIR=cache)
        code = _CHILD.format(tests=str(HERE.parent / "tests"), data=data)
        out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                             text=True, check=True)
        return json.loads(out.stdout.strip().splitlines()[-1])
    finally:
        os.unlink(data)


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps-gaitopt", type=int, default=7)
    ap.add_argument("--reps-scipy", type=int, default=3)
    args = ap.parse_args()
    clock = time.perf_counter
    robot = load_robot()
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"scipy {__import__('scipy').__version__}, casadi {__import__('casadi').__version__}")
    rows = []
    for label, gaits in (("one run (tp 2 s, 8 steps)", ONE),
                         ("three runs (tp 2, 1.5, 1 s; 8 steps each)", THREE)):
        runs = make_runs(gaits)
        rtol, e_sp, e_ours = choose_rtol(runs)
        rtols = {"matched": rtol, "1e-4": 1e-4, "1e-6": 1e-6}
        problems = {k: scipy_problem(runs, v) for k, v in rtols.items()}
        z0 = problems["matched"][1]
        cal = Calibration(runs, robot)
        res = fit(runs, robot)  # warm-up: compile and load
        assert res.success, res.message
        t_fit, t_lm = [], []
        t_sp: dict[str, list[float]] = {k: [] for k in rtols}
        sp: dict[str, object] = {}
        lm = None
        for rep in range(max(args.reps_gaitopt, args.reps_scipy)):
            if rep < args.reps_gaitopt:
                t0 = clock()
                res = fit(runs, robot)
                t_fit.append(clock() - t0)
                t0 = clock()
                lm = levenberg_marquardt(cal.residuals, z0, cal.z_lo, cal.z_hi)
                t_lm.append(clock() - t0)
            if rep < args.reps_scipy:
                for k, (residual, _) in problems.items():
                    t0 = clock()
                    sp[k] = least_squares(residual, z0, x_scale="jac", xtol=1e-10, ftol=1e-10)
                    t_sp[k].append(clock() - t0)
        med = {"fit": float(np.median(t_fit)), "lm": float(np.median(t_lm))}
        med |= {k: float(np.median(v)) for k, v in t_sp.items()}
        rows.append((label, res, lm, sp, med, rtols, e_sp, e_ours))

    for label, res, lm, sp, med, rtols, e_sp, e_ours in rows:
        print(f"\n### {label}\n")
        print(f"matched scipy tolerance: DOP853 rtol {rtols['matched']:g} (COM error {e_sp:.1e} "
              f"m; gaitopt's prediction {e_ours:.1e} m)\n")
        print("| method | median time (s) | F (N) | C (N s/m) | cost 1/2 sum r^2 (m^2) "
              "| residual evaluations | time / gaitopt fit |")
        print("|---|---:|---:|---:|---:|---:|---:|")
        print(f"| `gaitopt.fit.fit` (scan + {res.starts} LM starts + uncertainty) "
              f"| {med['fit']:.3f} | {res.params['F']:.4f} | {res.params['C']:.4f} "
              f"| {0.5 * res.rms_residual_m ** 2 * sum(2 * r.samples for r in res.runs):.4e} "
              f"| - | 1 |")
        print(f"| gaitopt LM alone, one start (exact AD Jacobian) | {med['lm']:.3f} "
              f"| {lm.z[0]:.4f} | {lm.z[1]:.4f} | {lm.cost:.4e} | {lm.evaluations} "
              f"| {med['lm'] / med['fit']:.2f} |")
        for k, v in rtols.items():
            r = sp[k]
            print(f"| scipy `least_squares` over the scipy model, one start (2-point FD), "
                  f"DOP853 rtol {v:g}{' (matched)' if k == 'matched' else ''} "
                  f"| {med[k]:.2f} | {r.x[0]:.4f} | {r.x[1]:.4f} | {r.cost:.4e} "
                  f"| {r.nfev} + {r.njev} x {len(r.x)} | {med[k] / med['fit']:.1f} |")
        best = min(rtols, key=lambda k: med[k])
        print(f"\nfastest scipy variant (rtol {rtols[best]:g}) / gaitopt whole fit: "
              f"{med[best] / med['fit']:.1f}x; / gaitopt one start: "
              f"{med[best] / med['lm']:.1f}x")
    targets = (2.0, 5.0)
    print("\ntargets: one run <= 2 s warm: "
          f"{'met' if rows[0][4]['fit'] <= targets[0] else 'NOT met'} "
          f"({rows[0][4]['fit']:.3f} s); three runs <= 5 s: "
          f"{'met' if rows[1][4]['fit'] <= targets[1] else 'NOT met'} ({rows[1][4]['fit']:.3f} s)")

    tmp = tempfile.mkdtemp(prefix="gaitopt-bench-fit-cache-")
    try:
        runs = make_runs(ONE)
        cold = child_timing(tmp, runs)
        warm = child_timing(tmp, runs)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    print("\n| one-time cost (fresh process, one run) | time (s) |")
    print("|---|---:|")
    print(f"| first fit, empty compile cache (code generation + C compile of the step "
          f"Functions + fit) | {cold['first']:.2f} |")
    print(f"| first fit, warm cache (graph, codegen for the key, load + fit) | "
          f"{warm['first']:.2f} |")
    print(f"| second fit in that process | {warm['second']:.3f} |")


if __name__ == "__main__":
    main()
