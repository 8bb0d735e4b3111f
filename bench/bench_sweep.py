"""Benchmark: a parameter sweep of 10,000 gaits x 8 steps against single simulations.

Run:  python3 bench/bench_sweep.py [--repeats 5] [--singles 1000] [--no-dask]

What it measures, in one process, after a warm-up (graph, compile or load from the disk
cache, the mapped Functions):

1. ``gaitopt.sweep.sweep(grid)``: the library sweep of a 10 x 10 x 10 x 10 grid over
   (Am, Om, phim, tp), all inside the arm geometry, 8 steps each, chunks of 500 points per
   compiled call in CasADi's ``map(..., "thread", T)``; with T = the CPUs (2 here) and T = 1.
2. ``gaitopt.sweep.sweep_to_csv``: the same into a CSV in a temporary folder (row formatting,
   one write + fsync per chunk).
3. The single-simulation costs on the grid's first ``--singles`` points: ``gaitopt.simulate``
   in a loop (the user-facing call), the compiled unit alone (``StrideRunner.run``: the start
   and the stride loop on fixed buffers, footholds only) and ``simulate_batch`` of one gait
   (the batch core the sweep calls, with its checks and velocity).
4. Optionally a dask LocalCluster of 2 single-threaded worker processes (cluster start-up
   excluded; on a 2-core machine this shows the overhead, not a speed-up).

Repeats are interleaved round by round; medians are reported.
"""

from __future__ import annotations

import argparse
import os
import platform
import tempfile
import time
from pathlib import Path

import casadi as ca
import numpy as np

import gaitopt as g
from gaitopt import sweep as sw
from gaitopt.model.params import param_vector
from gaitopt.sim.core import run_strides
from gaitopt.sim.sinusoid import profile

GRID = {"Am": np.linspace(0, 15, 10), "Om": np.linspace(-5, 20, 10),
        "phim": np.arange(10) * 36.0, "tp": np.linspace(0.5, 2.3, 10)}
STEPS = 8


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--singles", type=int, default=1000)
    ap.add_argument("--no-dask", action="store_true")
    args = ap.parse_args()
    clock = time.perf_counter
    robot = g.load_robot()
    grid = sw.make_grid(GRID, robot)
    n = len(grid)
    threads = sw.default_threads()

    t0 = clock()
    sw.sweep({"Om": [-5, 0]}, robot, STEPS)  # graph, compile or load, map Functions
    sw.sweep(grid, robot, STEPS, threads=1)
    first = sw.sweep(grid, robot, STEPS)
    warm = clock() - t0
    n_failed = int((~first.ok).sum())

    block = grid.block(0, args.singles)
    gaits = [g.Gait.from_degrees(*block[:4, i]) for i in range(args.singles)]
    ps = [param_vector(gt, robot) for gt in gaits]
    unit = profile(20, 2, "rk4", True, 1, 1)  # the compiled start + stride of one gait
    thb0 = np.zeros(1)
    ps = [p[:, None] for p in ps]

    def buf(p, _thb0):
        run_strides(unit, unit.begin(p, thb0), np.zeros((1, 2)), STEPS, ())

    def fun(p, _thb0):
        g.sim.simulate_batch(p, 0.0, steps=STEPS, robot=robot)

    for gt, p in zip(gaits[:20], ps[:20]):
        g.simulate(gt, robot, steps=STEPS), buf(p, 0.0), fun(p, 0.0)

    times: dict[str, list[float]] = {k: [] for k in
                                     ("sweep", "sweep1", "csv", "simulate", "buffer", "dm")}
    with tempfile.TemporaryDirectory() as tmp:
        for r in range(args.repeats):
            t0 = clock()
            sw.sweep(grid, robot, STEPS)
            times["sweep"].append(clock() - t0)
            t0 = clock()
            sw.sweep(grid, robot, STEPS, threads=1)
            times["sweep1"].append(clock() - t0)
            out = Path(tmp, f"s{r}.csv")
            t0 = clock()
            sw.sweep_to_csv(out, grid, robot, STEPS)
            times["csv"].append(clock() - t0)
            t0 = clock()
            for gt in gaits:
                g.simulate(gt, robot, steps=STEPS)
            times["simulate"].append((clock() - t0) / len(gaits))
            t0 = clock()
            for p in ps:
                buf(p, 0.0)
            times["buffer"].append((clock() - t0) / len(ps))
            t0 = clock()
            for p in ps:
                fun(p, 0.0)
            times["dm"].append((clock() - t0) / len(ps))
        csv_size = Path(tmp, "s0.csv").stat().st_size
    med = {k: float(np.median(v)) for k, v in times.items()}

    dask_row = None
    if not args.no_dask:
        from distributed import Client, LocalCluster

        with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                          dashboard_address=":0") as cluster, Client(cluster) as client:
            sw.sweep({"Om": [-5, 0], "tp": [1, 2]}, robot, STEPS, chunk_size=1,
                     dask_client=client)  # workers import gaitopt and load the library
            dts = []
            for _ in range(max(1, args.repeats // 2)):
                t0 = clock()
                res = sw.sweep(grid, robot, STEPS, dask_client=client)
                dts.append(clock() - t0)
            assert res.to_csv() == first.to_csv(), "dask rows differ from the local sweep"
            dask_row = float(np.median(dts))

    per = {k: med[k] / n for k in ("sweep", "sweep1", "csv")}
    print(f"python {platform.python_version()}, numpy {np.__version__}, casadi {ca.__version__}, "
          f"{os.cpu_count()} CPUs, {threads} threads per compiled call; grid {n} gaits x "
          f"{STEPS} steps ({n_failed} failed), chunks of {sw.CHUNK_SIZE}; medians of "
          f"{args.repeats} (single calls: {args.singles} gaits per repeat)\n")
    print(f"warm-up (graph, compile or load, mapped Functions, two sweeps): {warm:.2f} s\n")
    print("| what | time for 10,000 gaits (s) | per gait (ms) | per gait / `simulate` loop |")
    print("|---|---:|---:|---:|")
    base = med["simulate"]
    rows = [(f"`sweep(grid)`, {threads} threads (default)", med["sweep"], per["sweep"]),
            ("`sweep(grid, threads=1)`", med["sweep1"], per["sweep1"]),
            (f"`sweep_to_csv` ({csv_size / 1e6:.1f} MB CSV, fsync per chunk), {threads} threads",
             med["csv"], per["csv"])]
    if dask_row is not None:
        rows.append(("`sweep(grid, dask_client=...)`, LocalCluster 2 worker processes x 1 thread",
                     dask_row, dask_row / n))
    rows += [("`gaitopt.simulate` in a loop", base * n, base),
             ("compiled unit alone (`StrideRunner.run`, footholds only), loop", med["buffer"] * n,
              med["buffer"]),
             ("`simulate_batch` of one gait (checks + footholds + velocity), loop", med["dm"] * n,
              med["dm"])]
    for name, total, pg in rows:
        print(f"| {name} | {total:.3f} | {pg * 1e3:.4f} | {pg / base:.3f} |")
    print(f"\ntarget: 10,000 gaits x 8 steps in <= 5 s: "
          f"{'met' if med['csv'] <= 5 and med['sweep'] <= 5 else 'NOT met'}; "
          f"sweep / simulate-loop speed-up {base / per['sweep']:.1f}x, "
          f"/ bare buffer call {med['buffer'] / per['sweep']:.1f}x")


if __name__ == "__main__":
    main()
