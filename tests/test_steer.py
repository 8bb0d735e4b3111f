"""Stride-level steering: the foothold estimate from the sensors, the spliced table, the
plant with model error, and the demonstration (a plan around an obstacle, F and C 30 %
off and 4.5 deg of sprawl backlash: open loop misses, steered reaches the goal)."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_run import run

from gaitopt.controller import load_table, splice_table
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import default_robot_path, load_robot
from gaitopt.export import setpoints, write_setpoints
from gaitopt.plan.planner import plan_path, polyline_distance
from gaitopt.plan.steer import hand_vector, plan_table, steering_for
from gaitopt.sim.closedloop import run_closed_loop
from gaitopt.sim.sensors import SensorModel

ROBOT = load_robot()
GOAL, VIA, TOL = np.array([0.6, 1.4]), np.array([0.0, 0.7]), 0.05


@pytest.fixture(scope="module")
def plan_csv(gait_library, tmp_path_factory):
    plan = plan_path(GOAL, [VIA], tol=TOL, library=gait_library)
    assert plan.success, plan.message
    path = tmp_path_factory.mktemp("steer") / "plan.csv"
    write_setpoints(plan_table(plan, ROBOT, gait_library), path)
    return path


@pytest.fixture(scope="module")
def plant_file(tmp_path_factory):
    """The robot with F and C 30 % above the fitted values (the model's error)."""
    text = default_robot_path().read_text()
    text = text.replace("F = 2.5 ", "F = 3.25 ").replace("C = 17.5 ", "C = 22.75 ")
    path = tmp_path_factory.mktemp("plant") / "plant.toml"
    path.write_text(text)
    return path


def test_estimates_from_exact_sensors_are_the_true_footholds(plan_csv):
    """Dead reckoning through the arm kinematics: with noiseless sensors every foothold the
    estimate gives is the one the closed loop's model grabbed (the sensor-side geometry is
    an independent path to the same points)."""
    hands, seen = np.zeros(2), []

    def record(reading):
        nonlocal hands
        d = hand_vector(ROBOT, reading.counts, reading.theta_b, reading.theta_m)
        hands = hands + (d if reading.grabbed == -1 else -d)
        seen.append(hands.copy())
        return None

    res = run_closed_loop(plan_csv, ROBOT, backlash_deg=4.5, on_switch=record,
                          sensors=SensorModel(imu_sigma_deg=0, imu_bias_deg=0,
                                              sprawl_sigma_deg=0))
    est = np.array(seen)
    assert len(est) == len(res.footholds) - 1
    assert np.max(np.hypot(*(est - res.footholds[1:]).T)) < 2e-3  # the encoders' resolution


def _dead_reckoning(est: list[np.ndarray]):
    """An ``on_switch`` hook adding each switch's hand vector to a running hand estimate,
    appended to ``est``."""
    h = np.zeros(2)

    def record(reading):
        nonlocal h
        d = hand_vector(ROBOT, reading.counts, reading.theta_b, reading.theta_m)
        h = h + (d if reading.grabbed == -1 else -d)
        est.append(h.copy())
    return record


def test_the_motor_encoder_is_blind_to_the_sprawl_backlash(plan_csv):
    """Why the sprawl output sensor: reading the sprawl from its motor's encoder, the
    backlash moves every estimated hand by centimetres."""
    errs = {}
    for motor in (False, True):
        est: list[np.ndarray] = []
        record = _dead_reckoning(est)
        res = run_closed_loop(plan_csv, ROBOT, backlash_deg=4.5, on_switch=record,
                              sensors=SensorModel(imu_sigma_deg=0, imu_bias_deg=0,
                                                  sprawl_sigma_deg=0, use_motor_sprawl=motor))
        errs[motor] = np.max(np.hypot(*(np.array(est) - res.footholds[1:]).T))
    assert errs[False] < 2e-3 and errs[True] > 0.02


def test_splice_refuses_a_jump(plan_csv):
    table = load_table(plan_csv, ROBOT)
    k = 3000
    seg = type(table)(t=table.t[k:], phi=table.phi[:, k:].copy(), enc=table.enc[:, k:],
                      claw=table.claw[:, k:], rate=table.rate, sidecar=table.sidecar,
                      columns={c: v[k:] for c, v in table.columns.items()})
    same = splice_table(table, seg)
    np.testing.assert_array_equal(same.phi, table.phi)
    seg.phi[0, :] += 0.01  # 10 mrad at the left arm motor
    with pytest.raises(InputError, match="jumps"):
        splice_table(table, seg)


def test_steering_reaches_the_goal_the_open_loop_misses(plan_csv, plant_file):
    plant = load_robot(plant_file)
    open_loop = run_closed_loop(plan_csv, ROBOT, plant_robot=plant, backlash_deg=4.5)
    miss_open = np.hypot(*(open_loop.final_foothold - GOAL))
    assert miss_open > 4 * TOL, "the premise: model error and backlash take it off course"
    steering = steering_for(load_table(plan_csv, ROBOT).sidecar, ROBOT)
    steered = run_closed_loop(plan_csv, ROBOT, plant_robot=plant, backlash_deg=4.5,
                              on_switch=steering, sensors=SensorModel(seed=0))
    assert steered.success, steered.message
    assert np.hypot(*(steered.final_foothold - GOAL)) <= TOL
    assert polyline_distance(steered.footholds[0::2], VIA)[0] <= TOL
    assert len(steered.splice_times) >= 3
    # the spliced table never jumps: the setpoints stay smooth at the motors
    w = np.diff(steered.phi_ref, axis=1) * 1000
    assert np.max(np.abs(np.diff(w, axis=1))) < 0.02 * ROBOT.arm_motor_speed_max


def test_cli_controller_steer_and_final_foothold(plan_csv, plant_file, capsys):
    code, out, err = run(capsys, "controller", str(plan_csv), "--json")
    assert code == 0, err
    plain = json.loads(out)
    assert "final_foothold_m" in plain and plain["replans"] == 0
    code, out, err = run(capsys, "controller", str(plan_csv), "--plant-robot", str(plant_file),
                         "--backlash-deg", "4.5", "--steer", "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert obj["goal_miss_m"] <= TOL and obj["replans"] >= 3
    assert obj["settings"]["plant_robot"]["F"] == pytest.approx(3.25)
    assert obj["steering"]["replan_ms_median"] > 0


def test_cli_steer_bad_tables(plan_csv, tmp_path, capsys):
    plain = tmp_path / "gait.csv"
    write_setpoints(setpoints(Gait.from_degrees(0, -5, 180, 1.0), ROBOT, strides=2), plain)
    code, out, err = run(capsys, "controller", str(plain), "--steer")
    assert code == 2 and out == "" and "plan" in err and len(err.strip().splitlines()) == 1
    edited = tmp_path / "plan.csv"
    lines = plan_csv.read_text().splitlines()
    parts = lines[9].split(",")
    parts[1] = repr(float(parts[1]) + 1e-9)
    lines[9] = ",".join(parts)
    edited.write_text("\n".join(lines) + "\n")
    edited.with_suffix(".json").write_text(plan_csv.with_suffix(".json").read_text())
    code, out, err = run(capsys, "controller", str(edited), "--steer", "--json")
    assert code == 2 and out == "" and "does not match" in err


def test_final_approach_takes_no_new_gait_within_the_tolerance(plan_csv, gait_library):
    """Near the goal a new gait's first stride is predicted with a correction fitted on
    another gait (seen to overshoot by more than it could gain): within the tolerance the
    final gait is kept even when the goal lies off its line; farther away it is re-picked."""
    steering = steering_for(load_table(plan_csv, ROBOT).sidecar, ROBOT, gait_library)
    gait, stride = gait_library.interpolate(90.0, 0.4)
    cur = steering.strides[0].end
    assert isinstance(cur, Gait)
    for dist, kept in ((0.6 * TOL, True), (2 * TOL, False)):
        steering._final = (gait, stride)
        nxt = GOAL - np.array([dist, dist])  # the goal up-right, off the final gait's line up
        steering._final_approach(nxt, 1.0 + 0j, cur)
        assert (steering._final[0] is gait) == kept, dist
