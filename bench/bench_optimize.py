"""Benchmark: gait optimisation time per heading, cold and warm (issue 3).

cold: a fresh process per heading that imports gaitopt, builds the NLP, runs the seeding
      sweep and all IPOPT starts, and verifies the answer (compiled simulation libraries
      already in the disk cache, as after the first run on a machine);
warm: one GaitOptimizer reused for every heading (NLP built once; the seeding sweep is
      reused because the bounds are the same).

Run from the repository root:  python3 bench/bench_optimize.py
"""

from __future__ import annotations

import json
import statistics
import subprocess
import sys
import time

HEADINGS = [90, 60, 45, 30, 0, 120, 135, 150, 180, -30, -90]
REPEATS = 3
COLD = r"""
import json, time
t0 = time.perf_counter()
from gaitopt.optim.optimizer import GaitOptimizer
from gaitopt.core.problem import Problem
opt = GaitOptimizer()
t1 = time.perf_counter()
sol = opt.solve(Problem(heading_deg={h}))
t2 = time.perf_counter()
print(json.dumps({{"total": t2 - t0, "build": t1 - t0, "solve": t2 - t1,
                  "status": sol.status}}))
"""


def main() -> None:
    from gaitopt.core.problem import Problem
    from gaitopt.optim.optimizer import GaitOptimizer

    # make sure the compiled simulation libraries exist (a one-time cost per machine)
    subprocess.run([sys.executable, "-c", COLD.format(h=90)], check=True, capture_output=True)
    t0 = time.perf_counter()
    opt = GaitOptimizer()
    build = time.perf_counter() - t0
    opt.solve(Problem(heading_deg=90))  # warm-up: fills the seeding-sweep cache
    rows = []
    for h in HEADINGS:
        warm, cold = [], []
        for _ in range(REPEATS):  # interleave warm and cold runs
            t = time.perf_counter()
            sol = opt.solve(Problem(heading_deg=h))
            warm.append(time.perf_counter() - t)
            out = subprocess.run([sys.executable, "-c", COLD.format(h=h)], check=True,
                                 capture_output=True, text=True).stdout
            cold.append(json.loads(out.strip().splitlines()[-1])["total"])
        rows.append((h, sol, statistics.median(warm), statistics.median(cold)))
    print(f"NLP build (in process): {build:.2f} s; {REPEATS} repeats per heading, medians\n")
    print("| heading (deg) | status | speed (m/s) | Am, Om, phim (deg), tp (s) | starts converged "
          "| IPOPT iterations per start | warm (s) | cold (s) |")
    print("|---:|---|---:|---|---:|---|---:|---:|")
    for h, sol, w, c in rows:
        gd = sol.gait.degrees() if sol.gait else {}
        gtxt = (f"{gd['Am']:.1f}, {gd['Om']:.1f}, {gd['phim']:.0f}, {gd['tp']:.2f}"
                if gd else "-")
        print(f"| {h} | {sol.status} | {sol.speed:.4f} | {gtxt} | {sol.starts_converged}/"
              f"{sol.starts_tried} | {', '.join(map(str, sol.iterations))} | {w:.3f} | {c:.2f} |")
    warm_all = [w for *_, w, _ in rows]
    cold_all = [c for *_, c in rows]
    print(f"\nmedian over headings: warm {statistics.median(warm_all):.3f} s (max "
          f"{max(warm_all):.3f}), cold {statistics.median(cold_all):.2f} s (max "
          f"{max(cold_all):.2f}); targets warm <= 1 s, cold <= 10 s")


if __name__ == "__main__":
    main()
