"""Benchmark: the closed-loop run (4 strides at 1 kHz) against the open loop and real time.

Run:  python3 bench/bench_controller.py [--repeats 9] [--sim-calls 50] [--micro-calls 2000]
                                        [--warm-processes 3]

What it measures for the default gait (Am 0, Om -5, phim 180 deg, tp 2 s), a setpoint table
of 4 strides at the robot file's 1000 Hz (``gaitopt.export.setpoint_table.setpoints`` with its defaults:
positioning ramp + one-period spin-up + the 4 strides), written once to a temporary folder:

1. In one process, after a warm-up, interleaved round by round (``--repeats`` rounds):
   ``run_closed_loop(table.csv, robot)`` with the default DC motors (what
   ``gaitopt controller table.csv`` runs), with ``ideal=True`` and with
   ``backlash_deg=5``; its parts: ``gaitopt.controller.load_table`` (CSV parse + validation),
   the ``PositionLoop`` set-up, ``ClosedLoopResult.to_dict()`` (the CLI's summary), and the
   tick loop by difference (the run's own ``wall_time_s``, which starts after the table
   load, minus the set-up and minus the 8-step reference ``simulate`` the run does at its
   end); the export (``setpoints`` and ``write_setpoints``); and the named baseline, the
   open-loop ``gaitopt.simulate`` of the same gait and number of steps (8 = 4 strides).
   Real time is the other baseline: simulated seconds / wall seconds is the real-time factor.
2. Per-call costs of the pieces of one tick (``--micro-calls`` calls each, per round): the
   compiled ``control_tick`` (motor update with the body's load, backlash, body; one C call
   into preset buffers) and the controller's ``PositionLoop.step``.
3. One-time costs, each in a fresh subprocess (``python -c``): import, the first and the
   second closed-loop run, then ``import gaitopt.views.plotting``; with an empty compiled-code
   cache (GAITOPT_CACHE_DIR = a new temporary folder: CasADi graphs, C generation,
   compilation, loading) and then with that cache warm; and the whole
   ``python -m gaitopt.cli controller table.csv`` command with the warm cache. The user's
   own cache is not touched by the subprocesses.

Medians and interquartile ranges are reported; never used as a test assertion.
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

import casadi as ca
import numpy as np
from machine import cpu_name  # bench/machine.py (the script's own folder)

import gaitopt as g
from gaitopt.controller import PositionLoop, load_table
from gaitopt.export import setpoints, write_setpoints
from gaitopt.sim.closedloop import run_closed_loop
from gaitopt.sim.plant import callers as plant_callers

GAIT_DEG = (0.0, -5.0, 180.0, 2.0)
STRIDES = 4
STEPS = 2 * STRIDES
TARGET_S = 2.0

_CHILD = r"""
import json, time
t0 = time.perf_counter()
import gaitopt as g
from gaitopt.sim.closedloop import run_closed_loop
t1 = time.perf_counter()
robot = g.load_robot()
t2 = time.perf_counter()
r = run_closed_loop({table!r}, robot)
t3 = time.perf_counter()
run_closed_loop({table!r}, robot)
t4 = time.perf_counter()
import gaitopt.views.plotting
t5 = time.perf_counter()
print(json.dumps({{"import": t1 - t0, "first": t3 - t2, "second": t4 - t3,
                  "plotting": t5 - t4, "success": r.success}}))
"""


def child_timing(cache: str, table: Path) -> dict:
    env = dict(os.environ, GAITOPT_CACHE_DIR=cache)
    out = subprocess.run([sys.executable, "-c", _CHILD.format(table=str(table))], env=env,
                         capture_output=True, text=True, check=True)
    return json.loads(out.stdout.strip().splitlines()[-1])


def cli_timing(cache: str, table: Path) -> tuple[float, int, str]:
    env = dict(os.environ, GAITOPT_CACHE_DIR=cache)
    t0 = time.perf_counter()
    proc = subprocess.run([sys.executable, "-m", "gaitopt.cli", "controller", str(table)],
                          env=env, capture_output=True, text=True)
    err = (proc.stderr.strip().splitlines() or [""])[-1]
    return time.perf_counter() - t0, proc.returncode, err




def stats(v: list[float]) -> tuple[float, float, float]:
    return float(np.median(v)), float(np.percentile(v, 25)), float(np.percentile(v, 75))


def micro_inputs(table_path: Path, robot: g.RobotParams) -> dict:
    """Representative per-tick inputs of the controller (counts at the start of the gait)."""
    table = load_table(table_path, robot)
    k = int(np.searchsorted(table.t, table.sidecar.gait_start_s))
    return {"table": table, "k": k, "counts": np.floor(table.phi[:, k] * robot.counts_per_rad)}


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=9)
    ap.add_argument("--sim-calls", type=int, default=50,
                    help="open-loop simulate calls per round (default 50)")
    ap.add_argument("--micro-calls", type=int, default=2000,
                    help="calls per round of each per-tick piece (default 2000)")
    ap.add_argument("--warm-processes", type=int, default=3)
    args = ap.parse_args()
    clock = time.perf_counter
    robot = g.load_robot()
    gait = g.Gait.from_degrees(*GAIT_DEG)
    work = Path(tempfile.mkdtemp(prefix="gaitopt-bench-controller-"))
    try:
        table_path = work / "table.csv"
        t0 = clock()
        table = setpoints(gait, robot, strides=STRIDES)
        write_setpoints(table, table_path)
        first_export = clock() - t0
        meta = table.sidecar
        n, rate = meta.rows, meta.rate_hz
        sim_s = n / rate  # every tick advances 1 / rate
        ramp = meta.ramp
        size_mb = table_path.stat().st_size / 1e6

        # --- warm-up: graphs, compiled libraries (disk cache), callers -----------------
        t0 = clock()
        runs = {"default": {}, "ideal": {"ideal": True}, "backlash": {"backlash_deg": 5.0}}
        results = {k: run_closed_loop(table_path, robot, **kw) for k, kw in runs.items()}
        for _ in range(20):
            g.simulate(gait, robot, steps=STEPS)
        warm = clock() - t0
        for k, r in results.items():
            if not r.success:
                raise SystemExit(f"closed-loop run {k} failed: {r.message}")
        mi = micro_inputs(table_path, robot)
        _, step = plant_callers()  # its buffers hold the state the last warm-up run left
        loop = PositionLoop(mi["table"], robot)
        pieces = {
            "p_ctick": step,
            "p_step": lambda: loop.tick(mi["k"], mi["counts"]),
        }
        for f in pieces.values():
            for _ in range(100):
                f()

        # --- interleaved repeats ------------------------------------------------------
        keys = ["setpoints", "write", "load", "setup", "to_dict", "sim"] + \
            [f"{k}_{w}" for k in runs for w in ("total", "wall")] + list(pieces)
        times: dict[str, list[float]] = {k: [] for k in keys}
        export_path = work / "export.csv"
        for _ in range(args.repeats):
            t0 = clock()
            tab = setpoints(gait, robot, strides=STRIDES)
            t1 = clock()
            write_setpoints(tab, export_path, force=True)
            t2 = clock()
            times["setpoints"].append(t1 - t0)
            times["write"].append(t2 - t1)
            t0 = clock()
            tb = load_table(table_path, robot)
            t1 = clock()
            PositionLoop(tb, robot)
            t2 = clock()
            times["load"].append(t1 - t0)
            times["setup"].append(t2 - t1)
            for k, kw in runs.items():
                t0 = clock()
                r = run_closed_loop(table_path, robot, **kw)
                t1 = clock()
                times[f"{k}_total"].append(t1 - t0)
                times[f"{k}_wall"].append(r.wall_time_s)
                if k == "default":
                    t0 = clock()
                    r.to_dict()
                    times["to_dict"].append(clock() - t0)
            t0 = clock()
            for _ in range(args.sim_calls):
                g.simulate(gait, robot, steps=STEPS)
            times["sim"].append((clock() - t0) / args.sim_calls)
            for name, f in pieces.items():
                t0 = clock()
                for _ in range(args.micro_calls):
                    f()
                times[name].append((clock() - t0) / args.micro_calls)
        st = {k: stats(v) for k, v in times.items()}
        med = {k: v[0] for k, v in st.items()}

        # --- one-time costs in fresh processes -----------------------------------------
        cache = tempfile.mkdtemp(prefix="gaitopt-bench-cache-")
        try:
            cold = child_timing(cache, table_path)
            warm_p = [child_timing(cache, table_path) for _ in range(args.warm_processes)]
            cli = [cli_timing(cache, table_path) for _ in range(args.warm_processes)]
        finally:
            shutil.rmtree(cache, ignore_errors=True)
    finally:
        shutil.rmtree(work, ignore_errors=True)

    # --- report ------------------------------------------------------------------------
    print(f"## Closed loop, gait (Am, Om, phim, tp) = (0, -5, 180 deg, 2 s), {STRIDES} strides "
          f"at {rate:g} Hz\n")
    print(f"{cpu_name()}, {os.cpu_count()} CPUs; python {platform.python_version()}, numpy "
          f"{np.__version__}, casadi {ca.__version__}; {time.strftime('%Y-%m-%d')}; "
          f"{args.repeats} interleaved rounds, medians (IQR)\n")
    print(f"table: {n} ticks = {sim_s:.3f} s simulated: ramp {ramp['total_s']:.3f} s "
          f"(positioning {ramp['position_s']:.3f} s + spin-up {ramp['spin_up_s']:.3f} s) + "
          f"{STRIDES} strides x {gait.tp:g} s = {STRIDES * gait.tp:g} s; CSV {size_mb:.1f} MB; "
          f"{len(results['default'].switch_times)} hand switches")
    print(f"warm-up (graphs, compiled libraries, first runs): {warm:.2f} s; first export "
          f"{first_export:.3f} s\n")

    def ms(k: str, scale: float = 1e3, fmt: str = ".1f") -> str:
        m, lo, hi = st[k]
        return f"{m * scale:{fmt}} | {lo * scale:{fmt}}-{hi * scale:{fmt}}"

    base = med["default_total"]
    sim = med["sim"]
    print("| what | median (ms) | IQR (ms) | per tick (us) | real-time factor | time / open-loop "
          "`simulate` | time / default run |")
    print("|---|---:|---:|---:|---:|---:|---:|")
    labels = {"default": "`run_closed_loop(table.csv, robot)`, default DC motors",
              "ideal": "`run_closed_loop(..., ideal=True)`, ideal motors",
              "backlash": "`run_closed_loop(..., backlash_deg=5)`, DC motors + 5 deg backlash"}
    for k, lab in labels.items():
        m = med[f"{k}_total"]
        print(f"| {lab} | {ms(f'{k}_total')} | {m / n * 1e6:.0f} | {sim_s / m:.1f} "
              f"| {m / sim:.0f} | {m / base:.2f} |")
    loop_s = [w - s - setup for w, s, setup in
              zip(times["default_wall"], [sim] * args.repeats, times["setup"])]
    times["loop"] = loop_s
    st["loop"] = stats(loop_s)
    lm = st["loop"][0]
    print(f"| - of which `load_table` (read + parse + validate the CSV and sidecar) | {ms('load')} "
          f"| {med['load'] / n * 1e6:.1f} | | | {med['load'] / base:.2f} |")
    print(f"| - of which `PositionLoop` set-up (reference gradients, feed-forward) | "
          f"{ms('setup', fmt='.2f')} | | | | {med['setup'] / base:.3f} |")
    print(f"| - of which the tick loop (by difference) | {ms('loop')} | {lm / n * 1e6:.0f} "
          f"| | | {lm / base:.2f} |")
    print(f"| - of which the 8-step reference `simulate` at the end (= baseline below) | "
          f"{sim * 1e3:.2f} | | | | | {sim / base:.4f} |")
    print(f"| `ClosedLoopResult.to_dict()` (the CLI's summary, tracking errors) | "
          f"{ms('to_dict', fmt='.2f')} | | | | {med['to_dict'] / base:.3f} |")
    print(f"| baseline: open-loop `gaitopt.simulate(gait, robot, steps={STEPS})` ({STEPS} steps "
          f"= {STEPS * gait.tp / 2:g} s, no ramp) | "
          f"{ms('sim', fmt='.3f')} | | {STEPS * gait.tp / 2 / sim:.0f} | 1 | {sim / base:.5f} |")
    print(f"| baseline: real time ({n} ticks at {rate:g} Hz) | {sim_s * 1e3:.0f} | | "
          f"{1e6 / rate:.0f} | 1 | {sim_s / sim:.0f} | {sim_s / base:.2f} |")
    print(f"| export: `setpoints(gait, robot, strides={STRIDES})` | {ms('setpoints')} | "
          f"| | | {med['setpoints'] / base:.3f} |")
    print(f"| export: `write_setpoints` ({size_mb:.1f} MB CSV + JSON, atomic) | {ms('write')} | "
          f"| | | {med['write'] / base:.3f} |")

    print("\n| piece of one tick (default motors) | calls per tick | median per call (us) "
          "| IQR (us) |")
    print("|---|---:|---:|---:|")
    plabels = [("p_ctick", "compiled `control_tick` (motors, load, backlash, body; one "
                "`BufferedCaller` evaluation, 17 inputs, 13 outputs)", 1),
               ("p_step", "`PositionLoop.tick` (PID + feed-forward, numpy)", 1)]
    for k, lab, calls in plabels:
        print(f"| {lab} | {calls} | {ms(k, 1e6, '.1f')} |")
    listed = med["p_ctick"] + med["p_step"]
    print(f"| rest of the tick (buffer copies, records, claws in `run_closed_loop`, by "
          f"difference) | | {lm / n * 1e6 - listed * 1e6:.1f} | |")

    warm_first = float(np.median([w["first"] for w in warm_p]))
    warm_second = float(np.median([w["second"] for w in warm_p]))
    imp = float(np.median([cold["import"]] + [w["import"] for w in warm_p]))
    cli_t = float(np.median([c[0] for c in cli]))
    plot_imp = float(np.median([cold["plotting"]] + [w["plotting"] for w in warm_p]))
    for c in cli:
        if c[1] != 0:
            print(f"\nnote: a CLI run exited with status {c[1]}: {c[2]}")
    cli_rc = sorted({c[1] for c in cli})
    print("\n| one-time cost (fresh process) | time (s) |")
    print("|---|---:|")
    print(f"| `import gaitopt` + `gaitopt.sim.closedloop` (median of {1 + len(warm_p)}) | {imp:.3f} |")
    print(f"| first run, empty cache (graphs + C codegen + compile + load + run) "
          f"| {cold['first']:.2f} |")
    print(f"| second run in that process | {cold['second']:.2f} |")
    print(f"| first run, warm cache (graphs + codegen for the key + load + run), median of "
          f"{len(warm_p)} | {warm_first:.2f} |")
    print(f"| second run in a warm-cache process, median of {len(warm_p)} | {warm_second:.2f} |")
    print(f"| `import gaitopt.views.plotting` (matplotlib), which `gaitopt controller` needs only "
          f"for --plot (median of {1 + len(warm_p)}) | {plot_imp:.3f} |")
    print(f"| whole `python -m gaitopt.cli controller table.csv`, warm cache, median of "
          f"{len(cli)} (exit status {', '.join(map(str, cli_rc))}) | {cli_t:.2f} |")

    print(f"\ntarget: {STRIDES}-stride closed-loop run at {rate:g} Hz in <= {TARGET_S:g} s: "
          f"{'met' if base <= TARGET_S else 'NOT met'} (median {base:.2f} s, IQR "
          f"{st['default_total'][1]:.2f}-{st['default_total'][2]:.2f} s, slowest of "
          f"{args.repeats} rounds {max(times['default_total']):.2f} s; median = "
          f"{base / TARGET_S:.2f} x the target; ideal motors "
          f"{med['ideal_total'] / TARGET_S:.2f} x, "
          f"5 deg backlash {med['backlash_total'] / TARGET_S:.2f} x); "
          f"{sim_s / base:.1f}x faster than real time; {base / sim:.0f}x the open-loop simulate")


if __name__ == "__main__":
    main()
