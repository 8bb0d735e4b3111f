"""Robustness to failed grabs: a Monte Carlo over grab failures on the plan of notebook 07.

Not a timing benchmark. The plan around the obstacle (goal (0.6, 1.4) m through (0, 0.7) m,
the 30-deg gait library), played by the steered closed loop on notebook 07's plant (F and C
30 % above the design robot's, 4.5 deg of sprawl backlash), with every grab failing with a
probability p (1, 2, 5, 10 %; ``--seeds`` seeds each, the same failure draws with and
without recovery). Without recovery a failed grab makes the robot fall; with it the holding
hand keeps holding, the claw servo senses the miss, the failed arm goes round again and
re-grabs, and the steering re-plans the rest. The table: how many runs reach the goal
(within the plan's 5 cm tolerance), the median time to the goal of those that do, and the
grabs failed and recovered; the figure, notebooks/figures/grab_failures.png.

Run from the repository root:  python3 bench/eval_grab_failures.py [--seeds 12] [--plot F]
(it builds the 30-deg gait library into the compile cache on its first run).
"""

from __future__ import annotations

import argparse
import tempfile
from pathlib import Path

import numpy as np

PROBS = (0.01, 0.02, 0.05, 0.10)
GOAL, VIA, TOL = (0.6, 1.4), [(0.0, 0.7)], 0.05


def main() -> None:
    from gaitopt.controller import load_table
    from gaitopt.core.progress import Progress
    from gaitopt.core.robot import load_robot
    from gaitopt.export import write_setpoints
    from gaitopt.plan.library import GaitLibrary
    from gaitopt.plan.planner import plan_path
    from gaitopt.plan.recovery import Recovery
    from gaitopt.plan.steer import plan_table, steering_for
    from gaitopt.sim.closedloop import GrabFailures, run_closed_loop
    from gaitopt.sim.sensors import SensorModel

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--seeds", type=int, default=12, help="failure seeds per probability")
    ap.add_argument("--plot", default="notebooks/figures/grab_failures.png",
                    help="the figure (PNG)")
    args = ap.parse_args()
    robot = load_robot()
    plant = robot.replace(F=robot.F * 1.3, C=robot.C * 1.3)
    lib = GaitLibrary(robot, headings_deg=tuple(float(h) for h in range(-180, 180, 30)))
    plan = plan_path(np.array(GOAL), VIA, tol=TOL, library=lib)
    path = write_setpoints(plan_table(plan, robot, lib),
                           Path(tempfile.mkdtemp(prefix="eval-grab-")) / "plan.csv")
    side = load_table(path, robot).sidecar
    runs: dict[tuple[float, bool], list[dict]] = {}
    with Progress(len(PROBS) * args.seeds * 2, "Monte Carlo over grab failures") as bar:
        for p in PROBS:
            for recover in (False, True):
                out = runs[p, recover] = []
                for seed in range(args.seeds):
                    steering = steering_for(side, robot, lib)
                    res = run_closed_loop(
                        path, robot, plant_robot=plant, backlash_deg=4.5, on_switch=steering,
                        sensors=SensorModel(seed=seed),
                        grab_failures=GrabFailures(prob=p, seed=1000 + seed),
                        on_failed_grab=Recovery(robot, steering) if recover else None)
                    miss = float(np.hypot(*(res.final_foothold - np.array(GOAL))))
                    t_goal = (float(res.switch_times[-1]) - side.gait_start_s
                              if len(res.switch_times) else np.nan)
                    out.append({"reached": res.success and miss <= TOL, "miss": miss,
                                "fell": not res.success,
                                "time": t_goal, "failed": len(res.failed_grabs),
                                "recovered": sum(e["recovered"] for e in res.failed_grabs)})
                    bar.update(1)
    nominal = run_closed_loop(path, robot, plant_robot=plant, backlash_deg=4.5,
                              on_switch=steering_for(side, robot, lib), sensors=SensorModel())
    t_nom = float(nominal.switch_times[-1]) - side.gait_start_s
    print(f"\nplan: {plan.message}\nplant: F, C x 1.3, 4.5 deg backlash; {args.seeds} seeds per "
          f"probability; no failure: time to the goal {t_nom:.2f} s\n")
    print("| failure probability per grab | recovery | reach the goal (5 cm) | fell | median miss "
          "(mm) | median time to goal (s) | grabs failed (mean) | recovered |")
    print("|---:|---|---:|---:|---:|---:|---:|---:|")
    for p in PROBS:
        for recover in (False, True):
            r = runs[p, recover]
            reached = [x for x in r if x["reached"]]
            t = np.median([x["time"] for x in reached]) if reached else float("nan")
            failed = sum(x["failed"] for x in r)
            rec = sum(x["recovered"] for x in r)
            fell = sum(x["fell"] for x in r)
            miss = np.median([x["miss"] for x in r if not x["fell"]]) if fell < len(r) else np.nan
            print(f"| {100 * p:.0f} % | {'yes' if recover else 'no'} | {len(reached)}/{len(r)} | "
                  f"{fell}/{len(r)} | {1e3 * miss:.0f} | {t:.2f} | {failed / len(r):.2f} | "
                  f"{rec}/{failed} |")
    _figure(runs, t_nom, args.seeds, Path(args.plot))


def _figure(runs: dict, t_nom: float, seeds: int, out: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, (a1, a2) = plt.subplots(1, 2, figsize=(10, 3.8), layout="constrained")
    for recover, color, label in ((False, "tab:red", "without recovery (a miss: the robot "
                                   "falls)"), (True, "tab:green", "with recovery")):
        rate = [100 * np.mean([x["reached"] for x in runs[p, recover]]) for p in PROBS]
        a1.plot([100 * p for p in PROBS], rate, "o-", color=color, label=label)
        for k, p in enumerate(PROBS):
            t = [x["time"] for x in runs[p, recover] if x["reached"]]
            if t:
                a2.scatter(np.full(len(t), 100 * p) + (0.15 if recover else -0.15), t,
                           color=color, alpha=0.6, s=18, label=label if k == 0 else None)
    a1.set_xlabel("grab failure probability per grab (%)")
    a1.set_ylabel(f"runs reaching the goal (%, {seeds} seeds)")
    a1.set_ylim(-5, 105)
    a1.set_title("Reaching the goal of notebook 07's plan")
    a1.legend(fontsize=8)
    a2.axhline(t_nom, color="0.4", ls="--", lw=0.9, label="no failure")
    a2.set_xlabel("grab failure probability per grab (%)")
    a2.set_ylabel("time to the goal (s)")
    a2.set_title("Time to the goal of the runs that reach it")
    a2.legend(fontsize=8)
    for a in (a1, a2):
        a.grid(True, lw=0.4, alpha=0.5)
    fig.suptitle("Failed grabs on the plan of notebook 07 (plant F, C +30 %, 4.5° backlash; "
                 "steered)", fontsize=10)
    out.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out, dpi=110)
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
