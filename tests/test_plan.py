"""The gait library (cache, warm re-solves) and plans to a goal through waypoints."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run

from gaitopt.core.problem import Problem
from gaitopt.core.robot import load_robot
from gaitopt.optim.optimizer import GaitOptimizer
from gaitopt.plan.library import GaitLibrary, library_robot
from gaitopt.plan.planner import plan_path, polyline_distance
from gaitopt.sim.schedule import simulate_schedule

ROBOT = load_robot()
HEADINGS = tuple(float(h) for h in range(-180, 180, 30))


def test_library_comes_from_the_cache_and_survives_damage(gait_library):
    again = GaitLibrary(headings_deg=HEADINGS)
    assert again.loaded_from_cache and again.path == gait_library.path
    for key, e in gait_library.entries.items():
        f = again.entries[key]
        assert e.status == f.status and e.gait == f.gait
    gait_library.path.write_text('{"format": "gaitopt gait library 1", "key": ')  # truncated
    small = GaitLibrary(headings_deg=(-90.0, 30.0, 90.0), fractions=(1.0,), cache=True)
    assert not small.loaded_from_cache
    damaged = GaitLibrary(headings_deg=HEADINGS)  # recomputed, not a crash
    assert not damaged.loaded_from_cache and damaged.path.exists()
    assert json.loads(damaged.path.read_text())["key"] == damaged.key


def test_library_key_follows_the_robots_values():
    a = GaitLibrary(headings_deg=(-90.0, 30.0, 90.0), fractions=(1.0,), cache=False)
    heavier = ROBOT.replace(F=ROBOT.F * 1.3)
    assert GaitLibrary.__init__ is not None
    from gaitopt.plan.library import library_key

    assert library_key(heavier, a.problem, a.headings, a.fractions, a.margin) != a.key


def test_entries_are_the_fastest_on_their_headings(gait_library):
    e = gait_library.entries[(90.0, 1.0)]
    assert e.ok
    assert math.degrees(math.atan2(e.velocity[1], e.velocity[0])) == pytest.approx(90, abs=0.01)
    for (h, f), e in gait_library.entries.items():
        if e.ok and f < 1:
            fast = gait_library.entries[(h, 1.0)]
            assert np.hypot(*e.velocity) == pytest.approx(f * np.hypot(*fast.velocity), rel=1e-3)
            assert e.gait.tp == pytest.approx(fast.gait.tp, rel=1e-5)


def test_warm_resolve_equals_the_cold_solve(gait_library):
    warm = gait_library.gait(75.0)
    assert warm.success and warm.starts_tried == 1, "one IPOPT start, no multistart"
    cold = GaitOptimizer(library_robot(ROBOT, gait_library.margin)).solve(Problem(heading_deg=75))
    assert warm.speed == pytest.approx(cold.speed, rel=1e-6)
    assert warm.heading_deg == pytest.approx(75, abs=1e-6)
    gait, stride = gait_library.interpolate(75.0)
    assert abs(math.degrees(math.atan2(stride[1], stride[0])) - 75) < 2.0
    assert gait.Am >= 0


def test_dual_warm_start_lands_on_the_primal_warm_starts_gait(gait_library):
    """The entries keep IPOPT's multipliers through the disk cache; starting from them too
    changes the iterations, not the answer."""
    again = GaitLibrary(headings_deg=HEADINGS)
    assert again.loaded_from_cache
    rows = again.optimizer._rows.total
    for e in again.entries.values():
        if e.ok:
            assert e.multipliers["lam_g"].shape == (rows,)
            assert np.abs(e.multipliers["lam_g"]).max() > 0  # some limit is active
    problem = again._problem(-60.0)
    entry = again._start(-60.0, 1.0)
    assert entry is not None
    start = entry.solution(problem)
    primal = again.optimizer.solve(problem, warm=start)
    dual = again.optimizer.solve(problem, warm=start, warm_duals=True)
    assert primal.success and dual.success
    assert dual.gait is not None and primal.gait is not None
    assert dual.speed == pytest.approx(primal.speed, rel=1e-7)
    assert dual.gait.tp == pytest.approx(primal.gait.tp, rel=1e-6)
    assert dual.heading_deg == pytest.approx(-60, abs=1e-6)


@pytest.fixture(scope="module")
def obstacle_plan(gait_library):
    """Around a rectangular obstacle (x 0.25..0.6, y 0.1..0.62 m): straight up past its left
    side to a waypoint, then over its top-left corner to the goal."""
    return plan_path((0.6, 1.4), [(0.0, 0.7)], tol=0.05, library=gait_library)


OBSTACLE = (0.25, 0.1, 0.6, 0.62)


def test_plan_reaches_the_goal_through_the_waypoint(obstacle_plan):
    plan = obstacle_plan
    assert plan.success, plan.message
    # check the plan on an independent re-simulation of its schedule, transitions included
    sim = simulate_schedule(plan.schedule, ROBOT)
    pts = sim.footholds[0::2]
    assert polyline_distance(pts, np.array([0.0, 0.7]))[0] <= 0.05
    assert np.hypot(*(pts[-1] - (0.6, 1.4))) <= 0.05
    assert sim.time_s == pytest.approx(plan.time_s)
    x0, y0, x1, y1 = OBSTACLE
    for p in np.vstack([sim.com, sim.footholds]):
        assert not (x0 < p[0] < x1 and y0 < p[1] < y1), f"{p} is inside the obstacle"
    direct = np.linspace((0, 0), (0.6, 1.4), 50)
    assert any(x0 < p[0] < x1 and y0 < p[1] < y1 for p in direct), "the obstacle is in the way"


def test_waypoint_legs_climb_on_the_fastest_gait_for_their_heading(obstacle_plan, gait_library):
    plan = obstacle_plan
    leg = plan.schedule.legs[0]
    sim = simulate_schedule(plan.schedule, ROBOT)
    d = sim.footholds[6] - sim.footholds[4]  # an ordinary stride of the first leg
    heading = math.degrees(math.atan2(d[1], d[0]))
    best = gait_library.gait(heading)
    assert abs(leg.gait.Om - best.gait.Om) < math.radians(1.5) and leg.gait.tp == pytest.approx(
        best.gait.tp, rel=0.02)


def test_cli_plan_json_contract(gait_library, tmp_path, capsys):
    png, csv = tmp_path / "plan.png", tmp_path / "plan.csv"
    code, out, err = run(capsys, "plan", "--to", "0.6", "1.4", "--via", "0", "0.7",
                         "--heading-step", "30", "--json", "--plot", str(png), "--export", str(csv))
    assert code == 0, err
    obj = json.loads(out)
    for key in ("schedule", "final_foothold_m", "time_s", "status"):
        assert key in obj
    assert obj["status"] == "success" and len(obj["schedule"]) >= 2
    assert math.hypot(obj["final_foothold_m"][0] - 0.6, obj["final_foothold_m"][1] - 1.4) <= 0.05
    meta = json.loads(csv.with_suffix(".json").read_text())
    assert meta["plan"]["goal_m"] == [0.6, 1.4] and meta["schedule"] == obj["schedule"]
    assert png.stat().st_size > 10_000


def test_cli_plan_beyond_the_time_limit_is_infeasible(gait_library, tmp_path, capsys):
    csv = tmp_path / "p.csv"
    code, out, err = run(capsys, "plan", "--to", "0", "1.5", "--max-time", "2.0",
                         "--heading-step", "30", "--json", "--export", str(csv))
    assert code == 3, err
    obj = json.loads(out)
    assert obj["status"] == "infeasible" and "max-time" in obj["message"]
    closest = np.array(obj["closest_point_m"])
    assert 0.3 < closest[1] < 1.2 and abs(closest[0]) < 0.05 and not csv.exists()


@pytest.mark.parametrize("argv,needle", [
    (["--to", "nan", "1"], "--to"), (["--to", "1e6", "1"], "farther than"),
    (["--to", "0", "1", "--via", "0.3"], "pairs"), (["--to", "0", "1", "--tol", "0"], "--tol"),
    (["--to", "0", "1", "--max-time", "-1"], "--max-time")])
def test_cli_plan_bad_input(tmp_path, capsys, argv, needle):
    png = tmp_path / "p.png"
    code, out, err = run(capsys, "plan", *argv, "--plot", str(png))
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1
    assert not png.exists()
