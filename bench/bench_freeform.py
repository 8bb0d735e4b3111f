"""Benchmark: free-form gait solves against the sinusoidal ones, side by side (issue 20).

In one process, on one machine (the CPU is printed): for each heading the sinusoidal
solve (GaitOptimizer: seeding sweep, IPOPT starts, verification) and then the free-form
solves with K = 2, 3, 4 harmonics warm-started from it (one IPOPT start of the free-form
NLP, verification by simulation and Floquet multipliers). Every NLP is built once before
the timed solves (its build time is printed apart), the solves are repeated and the
medians reported; the ratio is free-form solve / sinusoidal solve. Then a 10-point Pareto
front (energy, 0.06..0.24 m/s straight up) for both families, timed whole (its NLPs
already built: the solves and verifications only; the first build is printed apart).

Run from the repository root:  python3 bench/bench_freeform.py [--quick]
"""

from __future__ import annotations

import statistics
import sys
import time

from machine import cpu_name  # bench/machine.py (the script's own folder)


def main() -> None:
    import os

    from gaitopt.core.problem import Problem
    from gaitopt.optim.pareto import pareto_front
    from gaitopt.optim.profiles import Optimizers, best_sinusoid, free_form_from

    quick = "--quick" in sys.argv
    repeats = 1 if quick else 3
    headings = (90.0, 45.0, 0.0)
    ks = (2, 4) if quick else (2, 3, 4)
    print(f"CPU: {cpu_name()} ({os.cpu_count()} logical CPUs; load average "
          f"{os.getloadavg()[0]:.1f} at the start)")
    opts = Optimizers()
    t = time.perf_counter()
    opts.sinusoid()
    builds = {"sinusoid": time.perf_counter() - t}
    for k in ks:
        t = time.perf_counter()
        opts.profile(k)
        builds[f"K={k}"] = time.perf_counter() - t
    t = time.perf_counter()
    opts.profile(1, sinusoid=True)
    builds["sinusoidal profile NLP"] = time.perf_counter() - t
    print("NLP builds (s): " + ", ".join(f"{k} {v:.1f}" for k, v in builds.items()) + "\n")
    for h in headings:  # warm-up: the seeding sweep's cache, the compiled simulation
        best_sinusoid(Problem(heading_deg=h), "speed", opts)
    print("| heading (deg) | sinusoid (m/s) | sinusoid solve (s) | K | free-form (m/s) | gain "
          "| free-form solve (s) | ratio | IPOPT iterations |")
    print("|---:|---:|---:|---:|---:|---:|---:|---:|---:|")
    for h in headings:
        pr = Problem(heading_deg=h)
        ts = []
        for _ in range(repeats):
            t = time.perf_counter()
            sin = best_sinusoid(pr, "speed", opts)
            ts.append(time.perf_counter() - t)
        t_sin = statistics.median(ts)
        for k in ks:
            tf = []
            for _ in range(repeats):
                t = time.perf_counter()
                ff = free_form_from(pr, sin, "speed", opts, k, False, 0.25)
                tf.append(time.perf_counter() - t)
            t_ff = statistics.median(tf)
            gain = 100 * (ff.speed / sin.speed - 1)
            print(f"| {h:g} | {sin.speed:.4f} | {t_sin:.2f} | {k} | {ff.speed:.4f} | "
                  f"{gain:+.1f} % | {t_ff:.2f} | {t_ff / t_sin:.2f} | "
                  f"{', '.join(map(str, ff.iterations))} |")
    speeds = [0.06 + 0.02 * i for i in range(10)]
    t = time.perf_counter()
    front = pareto_front(90.0, "energy", speeds, harmonics=4, optimizers=opts)
    wall = time.perf_counter() - t
    print(f"\n10-point Pareto front (energy, straight up, {speeds[0]:.2f}..{speeds[-1]:.2f} m/s, "
          f"both families, K = 4): {wall:.1f} s")
    print("| speed (m/s) | sinusoid (J/m) | free-form (J/m) | saving | solve s (sin, ff) |")
    print("|---:|---:|---:|---:|---:|")
    sin, ffv = front.values("sinusoid"), front.values("free-form")
    for i, v in enumerate(speeds):
        ps, pf = front.family("sinusoid")[i], front.family("free-form")[i]
        print(f"| {v:.2f} | {sin[i]:.1f} | {ffv[i]:.1f} | {100 * (sin[i] - ffv[i]) / sin[i]:.1f} "
              f"% | {ps.solve_time_s:.2f}, {pf.solve_time_s:.2f} |")
    print(f"\nload average at the end {os.getloadavg()[0]:.1f}")


if __name__ == "__main__":
    main()
