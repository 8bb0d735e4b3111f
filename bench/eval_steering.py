"""Steering accuracy over several plans (issue 12): how far from the goal the steered climb
ends when the plant is not the design model.

Not a timing benchmark: for each plan, the steered closed loop (``controller --steer``) on a
plant with F and C 30 % above the design robot's and 4.5 deg of sprawl backlash, over
``--seeds`` sensor-noise seeds; the distance from the goal to the final left foothold (m),
median, worst and how many seeds end beyond the plan's tolerance. The plans: notebook 07's
(around an obstacle), the benchmark's two-waypoint plan (bench_plan.py), and goals up-left,
lateral-right, left, and up after a waypoint.

Run from the repository root:  python3 bench/eval_steering.py [--seeds 12]
(it builds the 15-deg and 30-deg gait libraries into the compile cache on its first run).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

#: (name, goal m, waypoints m, library heading step deg)
PLANS = (
    ("notebook 07: around the obstacle", (0.6, 1.4), [(0.0, 0.7)], 30),
    ("bench_plan: two waypoints", (0.3, 1.8), [(0.0, 0.7), (0.45, 1.2)], 15),
    ("lateral goal right", (0.8, 0.6), [], 15),
    ("up-left goal", (-0.5, 1.3), [], 15),
    ("up after a waypoint right", (0.5, 1.5), [(0.5, 0.5)], 15),
    ("left goal", (-0.7, 0.7), [], 30),
)


def main() -> None:
    from gaitopt.controller import load_table
    from gaitopt.core.robot import load_robot
    from gaitopt.export.setpoint_table import write_setpoints
    from gaitopt.plan.library import GaitLibrary
    from gaitopt.plan.planner import plan_path
    from gaitopt.plan.steer import plan_table, steering_for
    from gaitopt.sim.closedloop import run_closed_loop
    from gaitopt.sim.sensors import SensorModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12, help="sensor-noise seeds per plan")
    seeds = ap.parse_args().seeds
    robot = load_robot()
    plant = robot.replace(F=robot.F * 1.3, C=robot.C * 1.3)
    libs = {step: GaitLibrary(robot, headings_deg=tuple(float(h) for h in range(-180, 180, step)))
            for step in (15, 30)}
    work = Path(tempfile.mkdtemp(prefix="eval-steering-"))
    print(f"plant: F, C x 1.3, 4.5 deg backlash; {seeds} seeds per plan\n")
    print("| plan | tolerance | open loop | steered median | steered worst | beyond tolerance |")
    print("|---|---:|---:|---:|---:|---:|")
    for i, (name, goal, via, step) in enumerate(PLANS):
        lib, goal = libs[step], np.array(goal)
        plan = plan_path(goal, via, library=lib)
        path = write_setpoints(plan_table(plan, robot, lib), work / f"plan{i}.csv")
        res = run_closed_loop(path, robot, plant_robot=plant, backlash_deg=4.5)
        open_miss = float(np.hypot(*(res.final_foothold - goal)))
        misses = []
        for seed in range(seeds):
            steering = steering_for(load_table(path, robot).sidecar, robot, lib)
            res = run_closed_loop(path, robot, plant_robot=plant, backlash_deg=4.5,
                                  on_switch=steering, sensors=SensorModel(seed=seed))
            misses.append(float(np.hypot(*(res.final_foothold - goal))))
        m = np.array(misses)
        print(f"| {name} | {1e3 * plan.tol:.0f} mm | {1e3 * open_miss:.0f} mm | "
              f"{1e3 * np.median(m):.0f} mm | {1e3 * m.max():.0f} mm | "
              f"{int((m > plan.tol).sum())}/{seeds} |", flush=True)


if __name__ == "__main__":
    main()
