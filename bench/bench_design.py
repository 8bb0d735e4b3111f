"""Benchmark: designs the robot can execute (issue 11): the hardware limits and robust gaits.

Measured side by side in one process (medians; the machine is noisy):

* nominal solves, warm (one GaitOptimizer, NLP built once, the seeding sweep cached), with
  the hardware limits (the default: motor voltage and current at every RK4 step of the
  orbit, claw engagement, claw time) against the baseline, the same problem with
  ``hardware_limits=False`` (the kinematic bounds of issue 3); target warm <= 1 s;
* robust solves over the 5 scenarios of ``F=0.7:1.3,C=0.7:1.3``, warm (the robust NLP built
  once; its nominal pre-solve and seeding sweeps included in the time), against the nominal
  solve of the same heading; target warm <= 2 s;
* the README's main job ``gaitopt optimize --plot gait.png`` as a fresh process (compiled
  simulation libraries in the disk cache), against ``--no-hardware-limits``.

Run from the repository root:  python3 bench/bench_design.py
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys
import tempfile
import time

HEADINGS = [90, 60, 45, 30, 0, -90]
ROBUST_HEADINGS = [90, 60, 45, 30, 0]
REPEATS = 3


def timed(fn):
    t = time.perf_counter()
    out = fn()
    return time.perf_counter() - t, out


def cli_seconds(args: list[str]) -> float:
    with tempfile.TemporaryDirectory() as tmp:
        t = time.perf_counter()
        subprocess.run([sys.executable, "-m", "gaitopt.cli", "optimize", "--plot",
                        os.path.join(tmp, "gait.png"), *args], check=True, capture_output=True)
        return time.perf_counter() - t


def main() -> None:
    from gaitopt.core.problem import Problem, parse_robust
    from gaitopt.optim.optimizer import GaitOptimizer

    cli_seconds([])  # the compiled simulation libraries in the disk cache
    build, opt = timed(GaitOptimizer)
    box = parse_robust("F=0.7:1.3,C=0.7:1.3")
    opt.solve(Problem(heading_deg=90))  # warm-up: the seeding sweep
    robust_build, _ = timed(lambda: opt.robust_nlp(len(box)))
    print(f"NLP build: nominal {build:.2f} s, robust over {len(box)} scenarios "
          f"{robust_build:.2f} s (each once per process); {REPEATS} repeats, medians\n")
    print("| heading (deg) | speed, kinematic (m/s) | speed, hardware (m/s) | limited by | "
          "warm, kinematic (s) | warm, hardware (s) | ratio |")
    print("|---:|---:|---:|---|---:|---:|---:|")
    nominal_warm = {}
    for h in HEADINGS:
        kin_t, hw_t = [], []
        for _ in range(REPEATS):  # interleaved
            t, kin = timed(lambda h=h: opt.solve(Problem(heading_deg=h, hardware_limits=False)))
            kin_t.append(t)
            t, hw = timed(lambda h=h: opt.solve(Problem(heading_deg=h)))
            hw_t.append(t)
        mk, mh = statistics.median(kin_t), statistics.median(hw_t)
        nominal_warm[h] = mh
        lim = "; ".join(a.name for a in hw.active_constraints) or "-"
        print(f"| {h} | {kin.speed:.4f} | {hw.speed:.4f} | {lim} | {mk:.3f} | {mh:.3f} | "
              f"{mh / mk:.1f} |")
    print(f"\nnominal warm with the hardware limits: median {statistics.median(nominal_warm.values()):.3f}"
          f" s, max {max(nominal_warm.values()):.3f} s (target <= 1 s)\n")
    opt.solve(Problem(heading_deg=90, robust=box))  # warm-up: the robust seeding sweeps
    print("| heading (deg) | worst-case speed (m/s) | worst heading error (deg) | IPOPT "
          "iterations per start | warm, nominal (s) | warm, robust (s) | ratio |")
    print("|---:|---:|---:|---|---:|---:|---:|")
    robust_warm = []
    for h in ROBUST_HEADINGS:
        ts = []
        for _ in range(REPEATS):
            t, sol = timed(lambda h=h: opt.solve(Problem(heading_deg=h, robust=box)))
            ts.append(t)
        m = statistics.median(ts)
        robust_warm.append(m)
        nom = nominal_warm.get(h) or statistics.median(
            timed(lambda h=h: opt.solve(Problem(heading_deg=h)))[0] for _ in range(REPEATS))
        print(f"| {h} | {sol.worst_speed:.4f} | {sol.worst_heading_error_deg:.2f} | "
              f"{', '.join(map(str, sol.iterations))} | {nom:.3f} | {m:.3f} | {m / nom:.1f} |")
    print(f"\nrobust warm over {len(box)} scenarios: median {statistics.median(robust_warm):.2f} s,"
          f" max {max(robust_warm):.2f} s (target <= 2 s)\n")
    hw_cli, kin_cli = [], []
    for _ in range(REPEATS):
        hw_cli.append(cli_seconds([]))
        kin_cli.append(cli_seconds(["--no-hardware-limits"]))
    print("| `gaitopt optimize --plot gait.png`, fresh process | median (s) |")
    print("|---|---:|")
    print(f"| with the hardware limits (default) | {statistics.median(hw_cli):.2f} |")
    print(f"| `--no-hardware-limits` (baseline) | {statistics.median(kin_cli):.2f} |")


if __name__ == "__main__":
    main()
