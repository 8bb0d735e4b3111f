"""Benchmark: whole `gaitopt optimize` processes against their own solve time (issue 21).

Run:  python3 bench/bench_main_job.py [--reps 7] [--gaitopt PATH]

Every figure is a whole process timed from outside (``subprocess.run`` between two
``time.perf_counter`` readings: interpreter start-up, imports, loading the NLP from the disk
cache, the solve, the report, exit), on a warm cache (one untimed run of each command first),
the commands interleaved round by round. Four questions, each a ratio taken run by run:

1. ``gaitopt optimize --json``: the process's wall time against its own reported
   ``solve_time_s``; target wall <= 1.3 solve + 0.3 s, so the ratio
   wall / (1.3 solve + 0.3 s) must be <= 1;
2. ``gaitopt optimize --json --plot gait.png`` (the README's first command, with the JSON so
   that the solve time is reported): target wall <= 1.3 solve + 0.3 s + the figure's own
   time, the figure's time measured in its own fresh process (matplotlib imported, the 8-step
   simulation, the figure drawn and saved as the command does);
3. ``--heading 45 --robust F=0.8:1.2,C=0.8:1.2,m=0.95:1.05`` (9 scenarios) against
   ``--heading 45 --robust F=0.8:1.2`` (3 scenarios); target <= 2;
4. ``--speed 0.6`` (infeasible) against ``--speed 0.3`` (a feasible solve of the same kind);
   target <= 2.

And a one-time cost: a fresh process's ``import gaitopt`` and first ``simulate`` after numpy
and CasADi are imported (gaitopt's modules, the compiled library found by its recipe with no
graph built, the run); ``--baseline-tree DIR`` times the same child with another source
tree first on ``PYTHONPATH`` (e.g. the tree before issue 21, ``git worktree add``), side by
side.

Prints the CPU (from /proc/cpuinfo), the load average before and after, medians with the
interquartile range.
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
from machine import cpu_name  # bench/machine.py (the script's own folder)

FIGURE = r"""
import time
t0 = time.perf_counter()
from gaitopt.core.gait import Gait
from gaitopt.core.robot import load_robot
from gaitopt.core.fileio import write_atomic
t1 = time.perf_counter()
from gaitopt.sim.sinusoid import simulate
from gaitopt.views.plotting import plot_climb
res = simulate(Gait.from_degrees(0, -5, 180, 0.6317), load_robot(), steps=8)
write_atomic({out!r}, lambda tmp: plot_climb(res, title="optimised gait\nline two")
             .savefig(tmp, dpi=130, format="png"))
t2 = time.perf_counter()
print(t2 - t1)
"""


FIRST_SIMULATE = r"""
import time
import numpy, casadi  # the libraries' own import is not gaitopt's
t0 = time.perf_counter()
import gaitopt
res = gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 2))
t1 = time.perf_counter()
gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 2))
print(t1 - t0, time.perf_counter() - t1)
"""




def load() -> str:
    try:
        return " ".join(Path("/proc/loadavg").read_text().split()[:3])
    except OSError:
        return "?"


def run(cmd: list[str]) -> tuple[float, dict | None, str]:
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True)
    wall = time.perf_counter() - t0
    out = None
    for line in proc.stdout.splitlines()[::-1]:
        if line.startswith("{"):
            out = json.loads(line)
            break
    return wall, out, proc.stdout


def q(v: list[float]) -> str:
    a = np.percentile(v, [25, 50, 75])
    return f"{a[1]:.3f} ({a[0]:.3f}-{a[2]:.3f})"


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=7)
    ap.add_argument("--gaitopt", default=shutil.which("gaitopt") or "gaitopt",
                    help="the gaitopt command to time (default: the one on PATH)")
    ap.add_argument("--python", default=sys.executable,
                    help="the Python of that installation (for the figure's own time)")
    ap.add_argument("--baseline-tree", metavar="DIR",
                    help="also time the first simulate of this source tree (PYTHONPATH)")
    args = ap.parse_args()
    tmp = Path(tempfile.mkdtemp(prefix="bench-main-"))
    png = str(tmp / "gait.png")
    g = args.gaitopt
    cmds = {
        "json": [g, "optimize", "--json"],
        "plot": [g, "optimize", "--json", "--plot", png, "--force"],
        "robust3": [g, "optimize", "--heading", "45", "--robust", "F=0.8:1.2", "--json"],
        "robust9": [g, "optimize", "--heading", "45", "--robust",
                    "F=0.8:1.2,C=0.8:1.2,m=0.95:1.05", "--json"],
        "feasible": [g, "optimize", "--speed", "0.3", "--json"],
        "infeasible": [g, "optimize", "--speed", "0.6", "--json"],
    }
    figure = [args.python, "-c", FIGURE.format(out=str(tmp / "figure.png"))]
    first = [args.python, "-c", FIRST_SIMULATE]
    load0 = load()
    for c in cmds.values():  # warm the cache: compiled libraries, NLPs, indexes
        run(c)
    wall: dict[str, list[float]] = {k: [] for k in cmds}
    solve: dict[str, list[float]] = {k: [] for k in cmds}
    status: dict[str, str] = {}
    fig: list[float] = []
    sim1: list[float] = []
    sim2: list[float] = []
    base1: list[float] = []
    for _ in range(args.reps):
        for k, c in cmds.items():
            w, out, _ = run(c)
            wall[k].append(w)
            solve[k].append(float(out["solve_time_s"]) if out else float("nan"))
            status[k] = out["status"] if out else "no JSON"
        fig.append(float(subprocess.run(figure, capture_output=True, text=True,
                                        check=True).stdout.strip().splitlines()[-1]))
        a, b = subprocess.run(first, capture_output=True, text=True,
                              check=True).stdout.split()[-2:]
        sim1.append(float(a))
        sim2.append(float(b))
        if args.baseline_tree:
            env = dict(os.environ, PYTHONPATH=args.baseline_tree)
            base1.append(float(subprocess.run(first, capture_output=True, text=True, env=env,
                                              check=True).stdout.split()[-2]))
    shutil.rmtree(tmp, ignore_errors=True)
    W = {k: np.array(v) for k, v in wall.items()}
    S = {k: np.array(v) for k, v in solve.items()}
    F = np.array(fig)
    print(f"{cpu_name()}, {len(os.sched_getaffinity(0))} CPUs; python "
          f"{platform.python_version()}; {args.reps} interleaved rounds, medians (IQR); "
          f"load average {load0} before, {load()} after\n")
    print("| command | status | whole process (s) | reported solve (s) | target (s) | "
          "whole / target |")
    print("|---|---|---:|---:|---|---:|")
    for k, label in (("json", "`optimize --json`"),
                     ("plot", "`optimize --json --plot gait.png`")):
        target = 1.3 * S[k] + 0.3 + (F if k == "plot" else 0.0)
        what = "1.3 solve + 0.3" + (" + figure" if k == "plot" else "")
        print(f"| {label} | {status[k]} | {q(list(W[k]))} | {q(list(S[k]))} | {what} = "
              f"{q(list(target))} | {q(list(W[k] / target))} |")
    print(f"\nthe figure's own time (fresh process: matplotlib, 8-step simulation, draw, "
          f"save): {q(fig)} s; `--plot` minus `--json`, run by run: "
          f"{q(list(W['plot'] - W['json']))} s\n")
    print("| command | status | whole process (s) | against | whole process (s) | ratio |")
    print("|---|---|---:|---|---:|---:|")
    for a, b, la, lb in (("robust9", "robust3", "`--heading 45 --robust F=0.8:1.2,C=0.8:1.2,"
                          "m=0.95:1.05` (9 scenarios)", "`--robust F=0.8:1.2` (3 scenarios)"),
                         ("infeasible", "feasible", "`--speed 0.6` (infeasible)",
                          "`--speed 0.3` (feasible)")):
        print(f"| {la} | {status[a]} | {q(list(W[a]))} | {lb}, {status[b]} | {q(list(W[b]))} | "
              f"{q(list(W[a] / W[b]))} |")
    print(f"\na fresh process's `import gaitopt` and first `simulate` after numpy and CasADi "
          f"(warm cache): {q(sim1)} s; its second `simulate`: {q([1000 * x for x in sim2])} ms")
    if base1:
        print(f"the same in {args.baseline_tree}: {q(base1)} s; ratio, run by run: "
              f"{q(list(np.array(sim1) / np.array(base1)))}")


if __name__ == "__main__":
    main()
