"""Benchmark: the gait library's warm re-solve, a plan through two waypoints, re-planning per
stride, and the steered closed loop against the unsteered one (issue 12).

1. Warm re-solve: ``GaitLibrary.gait(h)`` for headings 7.5 deg from the library's entries
   (15 deg grid; a fresh library object per repeat, so nothing is cached in memory), against
   the named baseline, the optimiser's cold solve (seeding sweep and multistart) of the same
   problem, and against the same re-solves with the NLP in CasADi's evaluator instead of
   compiled C (``GaitLibrary(compiled=False)``).
2. Plan: ``plan_path`` through two waypoints with a warm library (its grid from the disk
   cache, loaded in the timing; the gaits for the legs' headings re-solved warm), against
   the named baseline, building the library cold.
3. Re-plan per stride: the steering's time per stride in the steered closed loop (F, C +30 %
   and 4.5 deg of backlash in the plant).
4. Steered against unsteered closed loop on the same plan's table and plant: wall time of
   the run and per control tick (the steered climb takes more strides: the plant is slower);
   and both on the design robot as the plant (no model error: the same climb).

Run from the repository root:  python3 bench/bench_plan.py   (the first run compiles the gait
NLP, about 10 s, and builds the library into the compile cache; GAITOPT_CACHE_DIR chooses it).
"""

from __future__ import annotations

import statistics
import tempfile
import time
from pathlib import Path

import numpy as np

REPEATS = 5
HEADINGS = tuple(float(h) for h in range(-180, 180, 15))
GOAL, VIA = (0.3, 1.8), [(0.0, 0.7), (0.45, 1.2)]


def clock() -> float:
    """Wall clock, s."""
    return time.perf_counter()


def main() -> None:
    from gaitopt.controller import load_table
    from gaitopt.core.problem import Problem
    from gaitopt.core.robot import load_robot
    from gaitopt.export.setpoint_table import write_setpoints
    from gaitopt.optim.optimizer import GaitOptimizer
    from gaitopt.plan.library import GaitLibrary, library_robot
    from gaitopt.plan.planner import plan_path
    from gaitopt.plan.steer import plan_table, steering_for
    from gaitopt.sim.closedloop import run_closed_loop
    from gaitopt.sim.sensors import SensorModel

    robot = load_robot()
    t0 = clock()
    lib = GaitLibrary(robot, headings_deg=HEADINGS)
    first = clock() - t0
    print(f"library ({len(HEADINGS)} headings x {len(lib.fractions)} speeds): "
          f"{'loaded from the cache' if lib.loaded_from_cache else 'computed'} in {first:.2f} s")
    cold_opt = GaitOptimizer(library_robot(robot, lib.margin))
    cold_opt.solve(Problem(heading_deg=90))  # warm-up: NLP and seeding sweep in memory

    # 1. warm re-solve vs cold solve (and vs the same re-solve in CasADi's evaluator), interleaved
    warm, warm_vm, cold, iters = [], [], [], []
    for _ in range(REPEATS):
        fresh = GaitLibrary(robot, headings_deg=HEADINGS)
        fresh_vm = GaitLibrary(robot, headings_deg=HEADINGS, compiled=False)
        for h in (7.5, 52.5, 97.5, 142.5, -127.5):
            t = clock()
            sol = fresh.gait(h)
            warm.append(clock() - t)
            iters.append(sol.iterations[0])
            t = clock()
            fresh_vm.gait(h)
            warm_vm.append(clock() - t)
        t = clock()
        cold_opt.solve(Problem(heading_deg=52.5))
        cold.append(clock() - t)
    # 2. plan through two waypoints: warm library vs building the library cold
    plans, builds = [], []
    for _ in range(REPEATS):
        t = clock()
        fresh = GaitLibrary(robot, headings_deg=HEADINGS)
        plan = plan_path(GOAL, VIA, library=fresh)
        plans.append(clock() - t)
    for _ in range(2):
        t = clock()
        GaitLibrary(robot, headings_deg=HEADINGS, cache=False)
        builds.append(clock() - t)
    # 3, 4. steered vs unsteered closed loop
    work = Path(tempfile.mkdtemp(prefix="bench-plan-"))
    path = write_setpoints(plan_table(plan, robot, lib), work / "plan.csv")
    plant = robot.replace(F=robot.F * 1.3, C=robot.C * 1.3)
    open_t, steer_t, open_ticks, steer_ticks, replan, misses = [], [], [], [], [], []
    same_open, same_steer, same_open_ticks, same_steer_ticks, same_miss = [], [], [], [], []
    for r in range(REPEATS):
        t = clock()
        res = run_closed_loop(path, robot, plant_robot=plant, backlash_deg=4.5)
        open_t.append(clock() - t)
        open_ticks.append(len(res.t))
        miss_open = float(np.hypot(*(res.final_foothold - GOAL)))
        steering = steering_for(load_table(path, robot).sidecar, robot, lib)
        t = clock()
        res = run_closed_loop(path, robot, plant_robot=plant, backlash_deg=4.5,
                              on_switch=steering, sensors=SensorModel(seed=r))
        steer_t.append(clock() - t)
        steer_ticks.append(len(res.t))
        replan += [x for x in steering.log.replan_times_s if x > 1e-4]  # re-plans, not skips
        misses.append(float(np.hypot(*(res.final_foothold - GOAL))))
        # the same plan on the design robot itself: no model error, so both runs climb the
        # planned strides and the ratio is the steering's own cost over one climb
        t = clock()
        res = run_closed_loop(path, robot)
        same_open.append(clock() - t)
        same_open_ticks.append(len(res.t))
        steering = steering_for(load_table(path, robot).sidecar, robot, lib)
        t = clock()
        res = run_closed_loop(path, robot, on_switch=steering, sensors=SensorModel(seed=r))
        same_steer.append(clock() - t)
        same_steer_ticks.append(len(res.t))
        same_miss.append(float(np.hypot(*(res.final_foothold - GOAL))))
    med = statistics.median
    print(f"\nplan: {plan.message}; {len(plan.schedule.legs)} legs\n")
    print("| what | median | baseline (median) | ratio |")
    print("|---|---:|---:|---:|")
    print(f"| warm re-solve from the library's neighbours (7.5 deg away), {len(warm)} solves, "
          f"{med(iters)} IPOPT iterations median | {1e3 * med(warm):.1f} ms | cold solve "
          f"{1e3 * med(cold):.0f} ms | {med(warm) / med(cold):.3f} |")
    print(f"| the same warm re-solves, compiled NLP (max {1e3 * max(warm):.1f} ms) | "
          f"{1e3 * med(warm):.1f} ms | in CasADi's evaluator {1e3 * med(warm_vm):.1f} ms | "
          f"{med(warm) / med(warm_vm):.2f} |")
    print(f"| plan through two waypoints, warm library (grid from the disk cache) | "
          f"{med(plans):.2f} s | library built cold {med(builds):.1f} s | "
          f"{med(plans) / med(builds):.3f} |")
    print(f"| re-plan per stride in the steered loop ({len(replan)} re-plans; max "
          f"{1e3 * max(replan):.1f} ms) | {1e3 * med(replan):.1f} ms | | |")
    print(f"| steered closed-loop run ({med(steer_ticks)} ticks, goal missed by "
          f"{1e3 * med(misses):.0f} mm median, max {1e3 * max(misses):.0f} mm) | "
          f"{med(steer_t):.2f} s | unsteered {med(open_t):.2f} s ({med(open_ticks)} ticks, "
          f"missed by {1e3 * miss_open:.0f} mm) | {med(steer_t) / med(open_t):.2f} |")
    print(f"| steered run, plant = design robot ({med(same_steer_ticks)} ticks, goal missed by "
          f"{1e3 * med(same_miss):.0f} mm median) | {med(same_steer):.2f} s | unsteered "
          f"{med(same_open):.2f} s ({med(same_open_ticks)} ticks) | "
          f"{med(same_steer) / med(same_open):.2f} |")
    per_s = med([a / b for a, b in zip(steer_t, steer_ticks)])
    per_o = med([a / b for a, b in zip(open_t, open_ticks)])
    print(f"| steered closed loop per control tick | {1e6 * per_s:.1f} us | unsteered "
          f"{1e6 * per_o:.1f} us | {per_s / per_o:.2f} |")


if __name__ == "__main__":
    main()
