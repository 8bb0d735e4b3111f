"""Benchmark: one 8-step forward simulation, gaitopt (compiled C RK4) vs the scipy model.

Run:  /tmp/venv/bin/python bench/bench_simulate.py [--reps-gaitopt 200] [--reps-scipy 30]

What it measures, in one process (default gait Am 0, Om -5, phim 180 deg, tp 2 s, 8 steps):

1. Accuracy. Reference footholds: the scipy model (tests/scipy_model.py) with DOP853 at
   rtol 1e-12, atol 1e-14; gaitopt's CVODES result is checked against it. gaitopt's default
   (RK4, 40 fixed steps per phase) has a footholds error e_rk4 against it.
2. Matching accuracy for scipy. For each scipy method an rtol grid (atol = 1e-2 rtol) is
   searched; the chosen rtol is the loosest one whose footholds error, and that of every
   tighter grid value, is at most 2 e_rk4 (this favours scipy slightly).
3. Time. After a warm-up, gaitopt's ``g.simulate(gait, robot)`` (the user-facing call,
   including the Python wrapper) and the raw compiled CasADi Function, and each scipy
   variant at its chosen rtol, are timed interleaved round by round; medians are reported.
4. One-time costs, each in a fresh subprocess: the first ``simulate`` call with an empty
   cache (GAITOPT_CACHE_DIR = a new temp dir: CasADi graph, C code generation, compilation,
   loading) and then the first call with that cache warm (graph, code generation for the
   cache key, loading the library), plus ``import gaitopt``.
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

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
import scipy_model as sm  # noqa: E402

import gaitopt as g  # noqa: E402
from gaitopt.model.params import param_vector  # noqa: E402
from gaitopt.sim.core import run_strides  # noqa: E402
from gaitopt.sim.sinusoid import TRAJECTORY, profile  # noqa: E402

GAIT_DEG = (0.0, -5.0, 180.0, 2.0)
STEPS = 8
RTOL_GRID = [1e-2, 3e-3, 1e-3, 3e-4, 1e-4, 3e-5, 1e-5, 3e-6, 1e-6, 3e-7, 1e-7, 1e-8]
SCIPY_METHODS = ["DOP853", "RK45", "LSODA"]
REF_TOL = {"rtol": 1e-12, "atol": 1e-14}

_CHILD = r"""
import json, time
t0 = time.perf_counter()
import gaitopt as g
t1 = time.perf_counter()
gait = g.Gait.from_degrees(*{gait})
robot = g.load_robot()
t2 = time.perf_counter()
r = g.simulate(gait, robot, steps={steps})
t3 = time.perf_counter()
g.simulate(gait, robot, steps={steps})
t4 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "first": t3 - t2, "second": t4 - t3,
                  "success": r.success}}))
"""


def child_timing(cache: str) -> dict:
    env = dict(os.environ, GAITOPT_CACHE_DIR=cache)
    code = _CHILD.format(gait=GAIT_DEG, steps=STEPS)
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True,
                         text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def err(fh: np.ndarray, ref: np.ndarray) -> float:
    return float(np.abs(fh - ref).max())


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps-gaitopt", type=int, default=200)
    ap.add_argument("--reps-scipy", type=int, default=30)
    ap.add_argument("--warm-processes", type=int, default=3)
    args = ap.parse_args()

    robot = g.load_robot()
    gait = g.Gait.from_degrees(*GAIT_DEG)
    sgait = sm.gait_from_degrees(*GAIT_DEG)

    # --- accuracy -------------------------------------------------------------------
    ref = sm.simulate(*sgait, robot, steps=STEPS, **REF_TOL)
    rk4 = g.simulate(gait, robot, steps=STEPS)
    cvodes = g.simulate(gait, robot, steps=STEPS, method="cvodes")
    assert rk4.success and cvodes.success
    e_rk4 = err(rk4.footholds, ref.footholds)
    e_cvodes = err(cvodes.footholds, ref.footholds)
    target = 2 * e_rk4
    print(f"reference: scipy DOP853 rtol {REF_TOL['rtol']:g} atol {REF_TOL['atol']:g}, "
          f"nfev {ref.nfev}")
    print(f"gaitopt rk4 footholds error    {e_rk4:.2e} m")
    print(f"gaitopt cvodes footholds error {e_cvodes:.2e} m")
    print(f"\nrtol search (atol = 1e-2 rtol), accept error <= 2 x rk4 error = {target:.2e} m")
    chosen: dict[str, dict] = {}
    for meth in SCIPY_METHODS:
        rows = []
        for rtol in RTOL_GRID:
            r = sm.simulate(*sgait, robot, steps=STEPS, rtol=rtol, atol=1e-2 * rtol, method=meth)
            rows.append((rtol, err(r.footholds, ref.footholds), r.nfev))
        print(f"  {meth:7s} " + "  ".join(f"{rt:.0e}:{e:.1e}" for rt, e, _ in rows))
        for i, (rtol, e, nfev) in enumerate(rows):
            if all(ee <= target for _, ee, _ in rows[i:]):
                chosen[meth] = {"rtol": rtol, "err": e, "nfev": nfev}
                break
        else:
            raise SystemExit(f"{meth}: no rtol on the grid reaches {target:.2e} m")
        c = chosen[meth]
        print(f"  {meth:7s} chosen rtol {c['rtol']:g}: error {c['err']:.2e} m, nfev {c['nfev']}")

    # --- timing (interleaved) ------------------------------------------------------
    unit = profile(20, 2, "rk4", True, 1, 1)  # the compiled start + stride, bound to buffers
    p = param_vector(gait, robot)[:, None]
    thb0 = np.zeros(1)

    def raw(p, _thb0):
        run_strides(unit, unit.begin(p, thb0), np.zeros((1, 2)), STEPS, TRAJECTORY)
    per_round = max(1, args.reps_gaitopt // args.reps_scipy)
    times: dict[str, list[float]] = {"gaitopt": [], "raw": []} | {m: [] for m in chosen}

    def run_scipy(meth: str) -> None:
        c = chosen[meth]
        sm.simulate(*sgait, robot, steps=STEPS, rtol=c["rtol"], atol=1e-2 * c["rtol"],
                    method=meth)

    for _ in range(20):  # warm-up
        g.simulate(gait, robot, steps=STEPS)
        raw(p, 0.0)
    for meth in chosen:
        run_scipy(meth)
    clock = time.perf_counter
    for _ in range(args.reps_scipy):
        for _ in range(per_round):
            t0 = clock()
            g.simulate(gait, robot, steps=STEPS)
            t1 = clock()
            raw(p, 0.0)
            t2 = clock()
            times["gaitopt"].append(t1 - t0)
            times["raw"].append(t2 - t1)
        for meth in chosen:
            t0 = clock()
            run_scipy(meth)
            times[meth].append(clock() - t0)
    med = {k: float(np.median(v)) for k, v in times.items()}
    q = {k: (float(np.percentile(v, 25)), float(np.percentile(v, 75))) for k, v in times.items()}

    # --- one-time costs in fresh processes -----------------------------------------
    tmp = tempfile.mkdtemp(prefix="gaitopt-bench-cache-")
    try:
        cold = child_timing(tmp)
        warm = [child_timing(tmp) for _ in range(args.warm_processes)]
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    warm_first = float(np.median([w["first"] for w in warm]))
    imp = float(np.median([cold["import"]] + [w["import"] for w in warm]))

    # --- report --------------------------------------------------------------------
    n_rk4 = STEPS * 40 * 4  # 8 phases x 40 RK4 steps x 4 stages
    best_scipy = min(chosen, key=lambda m: med[m])
    print("\n## Forward simulation, 8 steps, gait (Am, Om, phim, tp) = (0, -5, 180 deg, 2 s)\n")
    print(f"python {platform.python_version()}, numpy {np.__version__}, "
          f"scipy {__import__('scipy').__version__}, casadi {__import__('casadi').__version__}; "
          f"{len(times['gaitopt'])} gaitopt / {args.reps_scipy} scipy repeats, interleaved\n")
    print("| method | median time per 8-step simulation (ms) | IQR (ms) | footholds error vs reference (m) "
          "| RHS evaluations | time / gaitopt default |")
    print("|---|---:|---:|---:|---:|---:|")
    base = med["gaitopt"]
    print(f"| gaitopt `g.simulate(gait, robot)` (compiled C, RK4 40 steps/phase) | {base * 1e3:.3f} "
          f"| {q['gaitopt'][0] * 1e3:.3f}-{q['gaitopt'][1] * 1e3:.3f} | {e_rk4:.1e} | {n_rk4} | 1 |")
    print(f"| gaitopt compiled unit only (start + stride loop, no checks or result assembly) | {med['raw'] * 1e3:.3f} "
          f"| {q['raw'][0] * 1e3:.3f}-{q['raw'][1] * 1e3:.3f} | {e_rk4:.1e} | {n_rk4} "
          f"| {med['raw'] / base:.2f} |")
    for meth, c in chosen.items():
        print(f"| scipy model, solve_ivp {meth} rtol {c['rtol']:g} atol {1e-2 * c['rtol']:g} "
              f"| {med[meth] * 1e3:.2f} | {q[meth][0] * 1e3:.2f}-{q[meth][1] * 1e3:.2f} "
              f"| {c['err']:.1e} | {c['nfev']} | {med[meth] / base:.1f} |")
    print(f"\nfastest scipy variant at matching accuracy: {best_scipy}, "
          f"{med[best_scipy] / base:.1f}x slower than gaitopt's default call "
          f"({med[best_scipy] / med['raw']:.1f}x vs the bare compiled call); "
          f"DOP853 (the reference method) {med['DOP853'] / base:.1f}x")
    print(f"targets: >= 50x faster than scipy: {'met' if med[best_scipy] / base >= 50 else 'NOT met'} "
          f"(DOP853: {'met' if med['DOP853'] / base >= 50 else 'NOT met'}); "
          f"<= 1 ms per 8-step simulation: {'met' if base <= 1e-3 else 'NOT met'}")
    print("\n| one-time cost (fresh process) | time (s) |")
    print("|---|---:|")
    print(f"| `import gaitopt` (median of {1 + len(warm)}) | {imp:.3f} |")
    print(f"| first `simulate`, empty cache (graph + C codegen + compile + load + run) "
          f"| {cold['first']:.3f} |")
    print(f"| first `simulate`, warm cache (graph + codegen for the key + load + run), "
          f"median of {len(warm)} | {warm_first:.3f} |")
    print(f"| second `simulate` in the cold process | {cold['second']:.4f} |")


if __name__ == "__main__":
    main()
