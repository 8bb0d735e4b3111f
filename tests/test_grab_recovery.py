"""Failed grabs in the closed loop: the fall without recovery, and the recovery (keep
holding, sense the miss with the claw servo, bring the failed arm round again, re-grab; the
steering re-plans the rest), on a single gait and on the plan of notebook 07."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_run import run

from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import default_robot_path, load_robot
from gaitopt.export import setpoints, write_setpoints
from gaitopt.plan.planner import plan_path
from gaitopt.plan.recovery import Recovery, repeat_stride
from gaitopt.plan.steer import plan_table
from gaitopt.sim.closedloop import GrabFailures, run_closed_loop

ROBOT = load_robot()
GAIT = Gait.from_degrees(0, -5, 180, 1.0)
GOAL, VIA, TOL = np.array([0.6, 1.4]), np.array([0.0, 0.7]), 0.05


@pytest.fixture(scope="module")
def gait_csv(tmp_path_factory):
    path = tmp_path_factory.mktemp("grab") / "gait.csv"
    write_setpoints(setpoints(GAIT, ROBOT, strides=5), path)
    return path


@pytest.fixture(scope="module")
def plan_csv(gait_library, tmp_path_factory):
    plan = plan_path(GOAL, [VIA], tol=TOL, library=gait_library)
    assert plan.success, plan.message
    path = tmp_path_factory.mktemp("grab-plan") / "plan.csv"
    write_setpoints(plan_table(plan, ROBOT, gait_library), path)
    return path


@pytest.fixture(scope="module")
def plant_file(tmp_path_factory):
    text = default_robot_path().read_text()
    text = text.replace("F = 2.5 ", "F = 3.25 ").replace("C = 17.5 ", "C = 22.75 ")
    path = tmp_path_factory.mktemp("grab-plant") / "plant.toml"
    path.write_text(text)
    return path


@pytest.mark.parametrize("nth", [3, 4])  # the right hand at mid-stride, the left at its end
def test_without_recovery_the_robot_falls(gait_csv, nth):
    res = run_closed_loop(gait_csv, ROBOT, grab_failures=GrabFailures(nth=(nth,)))
    assert not res.success and "fell" in res.message and f"grab {nth}" in res.message
    ev = res.failed_grabs[0]
    assert ev["attempt"] == nth and ev["hand"] == ("R" if nth % 2 else "L")
    assert not ev["recovered"] and len(res.switch_times) == nth - 1
    # it fell when the table opened the holding hand, a claw overlap after the miss
    assert res.t[-1] == pytest.approx(ev["t_s"] + ROBOT.claw_overlap, abs=2e-3)


@pytest.mark.parametrize("nth", [3, 4])
def test_recovery_repeats_the_stride_and_climbs_on(gait_csv, nth):
    nominal = run_closed_loop(gait_csv, ROBOT)
    res = run_closed_loop(gait_csv, ROBOT, grab_failures=GrabFailures(nth=(nth,)),
                          on_failed_grab=Recovery(ROBOT))
    assert res.success, res.message
    ev = res.failed_grabs[0]
    assert ev["recovered"] and ev["regrab_t_s"] - ev["t_s"] == pytest.approx(GAIT.tp, abs=2e-3)
    assert ev["detected_t_s"] - ev["t_s"] == pytest.approx(ROBOT.claw_close_time, abs=3e-3)
    # every stride of the table is still climbed, one stride later: no stride is lost (the
    # end differs from the nominal by a transient, far less than a stride) and the strides
    # after the re-grab climb at the gait's speed
    assert len(res.switch_times) == len(nominal.switch_times)
    stride = np.hypot(*(nominal.footholds[-1] - nominal.footholds[-3]))
    assert np.hypot(*(res.final_foothold - nominal.final_foothold)) < 0.3 * stride
    last = np.hypot(*(res.footholds[-1] - res.footholds[-3]))
    assert last == pytest.approx(stride, rel=0.05)
    assert res.t[-1] == pytest.approx(nominal.t[-1] + GAIT.tp, abs=2e-3)
    # the motors saw no jump (the table spliced continuously) and tracked as well as ever
    assert res.tracking()["motor_L"]["peak_rad"] < 2 * nominal.tracking()["motor_L"]["peak_rad"]


def test_repeat_stride_adds_one_stride_to_its_leg():
    from gaitopt.core.schedule import Leg, Schedule

    a, b = Gait.from_degrees(0, -5, 180, 0.7), Gait.from_degrees(8, 7, 181, 0.86)
    sch = Schedule((Leg(a, 3), Leg(b, 2, 2)))
    twice = repeat_stride(sch, 1)
    assert [leg.strides for leg in twice.legs] == [4, 2]
    with pytest.raises(ValueError, match="transition"):
        repeat_stride(sch, 3)  # strides 4-5 are the transition


def test_failures_are_seeded_draws():
    fa, fb, fc = (GrabFailures(prob=0.3, seed=s) for s in (5, 5, 6))
    a, b, c = ([f.fails(k) for k in range(1, 400)] for f in (fa, fb, fc))
    assert a == b and a != c and 0.2 < np.mean(a) < 0.4
    assert GrabFailures(nth=(2,)).fails(2) and not GrabFailures(nth=(2,)).fails(3)
    with pytest.raises(InputError):
        GrabFailures(prob=1.5)


def test_plan_of_notebook_07_falls_without_recovery_and_reaches_the_goal_with_it(
        plan_csv, plant_file, capsys):
    code, out, err = run(capsys, "controller", str(plan_csv), "--fail-grab", "3", "--json")
    d = json.loads(out)
    assert code == 1 and d["status"] == "failed" and "fell" in d["message"]
    assert d["grabs"]["failed"] == 1 and d["grabs"]["recovered"] == 0
    for extra in ([], ["--plant-robot", str(plant_file), "--backlash-deg", "4.5"]):
        code, out, err = run(capsys, "controller", str(plan_csv), "--fail-grab", "3",
                             "--recover", "--steer", "--json", *extra)
        d = json.loads(out)
        assert code == 0, err
        assert d["grabs"]["recovered"] == 1 and d["grabs"]["events"][0]["time_lost_s"] > 0
        miss = np.hypot(*(np.array(d["final_foothold_m"]) - GOAL))
        assert miss <= TOL, (extra, miss)


@pytest.mark.parametrize("nth", [8, 9])  # before the plan's transition stride, and in it
def test_a_failure_next_to_a_transition_recovers_too(plan_csv, capsys, nth):
    """The transition stride cannot be played twice: its motion goes on and only the claws
    change, so the robot is a stride short, which the steering makes up."""
    code, out, err = run(capsys, "controller", str(plan_csv), "--fail-grab", str(nth),
                         "--recover", "--steer", "--json")
    d = json.loads(out)
    assert code == 0, err
    assert d["grabs"]["recovered"] == 1
    assert np.hypot(*(np.array(d["final_foothold_m"]) - GOAL)) <= TOL


@pytest.mark.parametrize("argv,needle", [
    (["--fail-grab", "0"], "--fail-grab"), (["--fail-grab", "99"], "the table has 10 grabs"),
    (["--fail-grab-prob", "1.5"], "--fail-grab-prob"),
    (["--fail-grab-prob", "nan"], "--fail-grab-prob"),
    (["--fail-grab", "3", "--recover", "--ideal"], "--recover"),
])
def test_bad_failure_options_are_one_line(gait_csv, tmp_path, capsys, argv, needle):
    plot = tmp_path / "p.png"
    code, out, err = run(capsys, "controller", str(gait_csv), *argv, "--plot", str(plot))
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and needle in err
    assert not plot.exists()
