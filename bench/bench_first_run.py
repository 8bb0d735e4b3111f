"""Benchmark: the first simulation's cost against the step count, and the default robot.

Run:  python3 bench/bench_first_run.py [--baseline COMMIT] [--steps 8,120,200] [--repeats 2]

1. First run. For each step count, a fresh Python process with an EMPTY compile cache times
   its first ``gaitopt.simulate(gait, steps=N)`` (CasADi graph, C code generation, compile,
   load and run) and then a second one. Side by side in the same series: the baseline, the
   layout before issue 8 (default commit ce4170a, whose compiled unit was the whole unrolled
   N-step chain), extracted with ``git archive`` into a temporary folder and run the same way
   (its ``robot`` package on the path). The processes are interleaved version by version.
2. Default robot. In one process, ``simulate(gait)`` (robot read from the default file) and
   ``simulate(gait, robot)`` interleaved, medians of many calls.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parent.parent
CHILD = r"""
import json, sys, time
t0 = time.perf_counter()
import gaitopt
t1 = time.perf_counter()
gait = gaitopt.Gait.from_degrees(0, -5, 180, 2)
r = gaitopt.simulate(gait, steps=int(sys.argv[1]))
t2 = time.perf_counter()
gaitopt.simulate(gait, steps=int(sys.argv[1]))
t3 = time.perf_counter()
assert r.success, r.message
print(json.dumps({"import": t1 - t0, "first": t2 - t1, "second": t3 - t2,
                  "vy": float(r.velocity[1])}))
"""


def child(src: Path, steps: int, timeout: float) -> dict:
    with tempfile.TemporaryDirectory(prefix="gaitopt-first-run-") as cache:
        env = dict(os.environ, GAITOPT_CACHE_DIR=cache, PYTHONPATH=str(src))
        t0 = time.perf_counter()
        try:
            proc = subprocess.run([sys.executable, "-c", CHILD, str(steps)], cwd=src, env=env,
                                  capture_output=True, text=True, timeout=timeout)
        except subprocess.TimeoutExpired:
            return {"first": float("nan"), "timeout": time.perf_counter() - t0}
        if proc.returncode != 0:
            raise SystemExit(f"child failed ({src}, {steps} steps):\n{proc.stderr}")
        return json.loads(proc.stdout.strip().splitlines()[-1])


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--baseline", default="ce4170a", help="commit of the baseline (default "
                    "ce4170a, before issue 8); '' to skip it")
    ap.add_argument("--steps", default="8,120,200", help="step counts (default 8,120,200)")
    ap.add_argument("--repeats", type=int, default=2, help="processes per cell (default 2)")
    ap.add_argument("--timeout", type=float, default=400, help="s per baseline process")
    ap.add_argument("--calls", type=int, default=2000, help="calls per default-robot series")
    args = ap.parse_args()
    steps = [int(s) for s in args.steps.split(",")]
    versions = {"this tree": ROOT}
    tmp = tempfile.TemporaryDirectory(prefix="gaitopt-baseline-")
    if args.baseline:
        archive = subprocess.run(["git", "-C", str(ROOT), "archive", args.baseline],
                                 capture_output=True, check=True).stdout
        subprocess.run(["tar", "-x", "-C", tmp.name], input=archive, check=True)
        versions[f"baseline {args.baseline}"] = Path(tmp.name)
    cells: dict[tuple[str, int], list[dict]] = {}
    for _ in range(args.repeats):
        for n in steps:
            for name, src in versions.items():
                cells.setdefault((name, n), []).append(child(src, n, args.timeout))
    tmp.cleanup()
    print(f"python {sys.version.split()[0]}; {os.cpu_count()} CPUs; empty compile cache per "
          f"process; medians of {args.repeats} processes\n")
    print("| version | steps | first `simulate` (s, compile included) | second (ms) "
          "| first / first at 8 steps |")
    print("|---|---:|---:|---:|---:|")
    for name in versions:
        base = np.median([c["first"] for c in cells[(name, steps[0])]])
        for n in steps:
            cs = cells[(name, n)]
            first = float(np.median([c["first"] for c in cs]))
            if any("timeout" in c for c in cs):
                print(f"| {name} | {n} | > {args.timeout:.0f} (timed out) | | |")
                continue
            second = float(np.median([c["second"] for c in cs])) * 1e3
            print(f"| {name} | {n} | {first:.2f} | {second:.3f} | {first / base:.2f} |")

    import gaitopt

    gait = gaitopt.Gait.from_degrees(0, -5, 180, 2)
    robot = gaitopt.load_robot()
    gaitopt.simulate(gait, robot)
    times: dict[str, list[float]] = {"default": [], "explicit": []}
    clock = time.perf_counter
    for _ in range(args.calls):
        t0 = clock()
        gaitopt.simulate(gait)
        t1 = clock()
        gaitopt.simulate(gait, robot)
        t2 = clock()
        times["default"].append(t1 - t0)
        times["explicit"].append(t2 - t1)
    med = {k: float(np.median(v)) * 1e3 for k, v in times.items()}
    print(f"\n| call ({args.calls} each, interleaved) | median (ms) |")
    print("|---|---:|")
    print(f"| `simulate(gait, steps=8)`, default robot | {med['default']:.3f} |")
    print(f"| `simulate(gait, robot, steps=8)` | {med['explicit']:.3f} |")
    print(f"\nratio default / explicit: {med['default'] / med['explicit']:.2f} (target <= 1.5)")


if __name__ == "__main__":
    main()
