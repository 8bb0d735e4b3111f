"""Schedules of gaits: the TOML file, the stride-by-stride simulation, simulate/export
--schedule and the closed loop on a schedule's table."""

from __future__ import annotations

import json

import numpy as np
import pytest
from cli_run import run

from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import load_robot
from gaitopt.core.schedule import Leg, Schedule, load_schedule
from gaitopt.export import schedule_setpoints, write_setpoints
from gaitopt.sim.closedloop import run_closed_loop
from gaitopt.sim.schedule import simulate_schedule
from gaitopt.sim.sinusoid import simulate

ROBOT = load_robot()
A = Gait.from_degrees(0, -5, 180, 0.7)
B = Gait.from_degrees(8, 7, 181, 0.86)

TOML = """
[[leg]]
Am = 0.0
Om = -5.0
phim = 180.0
tp = 0.7
strides = 3

[[leg]]
Am = 8.0
Om = 7.0
phim = 181.0
tp = 0.86
strides = 2
"""


@pytest.fixture
def schedule_file(tmp_path):
    p = tmp_path / "climb.toml"
    p.write_text(TOML)
    return p


def test_schedule_file_reads_legs_in_deg(schedule_file):
    sch = load_schedule(schedule_file)
    assert [leg.strides for leg in sch.legs] == [3, 2]
    assert sch.legs[1].gait == B


@pytest.mark.parametrize("edit,needle", [
    (("strides = 2", "strides = 0"), "leg 2: strides = 0"),
    (("tp = 0.86", "tp = nan"), "leg 2: tp must be a finite number"),
    (("Om = 7.0", "Om = 7.0\nspeed = 1"), "unknown key 'speed'"),
    (("phim = 181.0\n", ""), "missing key(s) phim"),
])
def test_bad_schedule_file_is_one_line(tmp_path, edit, needle):
    p = tmp_path / "bad.toml"
    p.write_text(TOML.replace(*edit))
    with pytest.raises(InputError) as exc:
        load_schedule(p)
    assert needle in str(exc.value) and "\n" not in str(exc.value)


def test_one_leg_is_the_ordinary_simulation():
    res = simulate_schedule(Schedule.single(B, 4), ROBOT)
    ref = simulate(B, ROBOT, steps=8)
    # Two drivers of the same stride equations: equal to rounding. 1e-12 m rather than bit
    # for bit, since nothing requires them to sum the step times or order the operations
    # alike (a real difference, such as a skipped reset, is millimetres).
    np.testing.assert_allclose(res.footholds, ref.footholds, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.com, ref.com, rtol=0, atol=1e-12)
    assert res.time_s == pytest.approx(4 * B.tp)


def test_a_schedule_continues_from_the_actual_state():
    """Legs A then B in one run equal A alone, then B continued from A's final state."""
    both = simulate_schedule(Schedule((Leg(A, 3), Leg(B, 2))), ROBOT)
    first = simulate_schedule(Schedule.single(A, 3), ROBOT)
    rest = simulate_schedule(Schedule.single(B, 2), ROBOT, x0=first.final_state,
                             hand0=first.final_foothold, after=A)
    np.testing.assert_allclose(both.footholds[6:], rest.footholds, atol=1e-12)
    m = both.schedule.legs[1].transition_strides
    assert m is not None
    assert both.strides == 3 + m + 2 and int(both.stride_transition.sum()) == m
    # no reset to upright: the second leg starts from the first one's moving state
    i = 3 * 2 * 21  # the first sample of stride 4
    np.testing.assert_allclose([both.theta[i], both.theta_dot[i]], first.final_state, atol=1e-12)
    assert abs(first.final_state[1]) > 0.1, "the body is swinging, not at rest"


def test_cli_simulate_schedule_json(schedule_file, tmp_path, capsys):
    png = tmp_path / "path.png"
    code, out, err = run(capsys, "simulate", "--schedule", str(schedule_file), "--json",
                         "--plot", str(png))
    assert code == 0, err
    obj = json.loads(out)
    sch = load_schedule(schedule_file)
    ref = simulate_schedule(sch, ROBOT)
    assert obj["final_foothold_m"] == pytest.approx(ref.final_foothold.tolist(), abs=1e-12)
    assert obj["time_s"] == pytest.approx(ref.time_s)
    assert len(obj["schedule"]) == 2 and obj["schedule"][1]["transition_strides"] >= 1
    assert png.stat().st_size > 10_000


def test_cli_simulate_schedule_bad_input(tmp_path, capsys):
    bad = tmp_path / "zero.toml"
    bad.write_text(TOML.replace("strides = 3", "strides = 0"))
    png = tmp_path / "p.png"
    code, out, err = run(capsys, "simulate", "--schedule", str(bad), "--plot", str(png))
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1 and "strides" in err
    assert not png.exists()


def test_export_schedule_is_one_continuous_table(schedule_file, tmp_path, capsys):
    out = tmp_path / "climb.csv"
    code, stdout, err = run(capsys, "export", "--schedule", str(schedule_file), "-o", str(out))
    assert code == 0, err
    meta = json.loads(out.with_suffix(".json").read_text())
    data = np.genfromtxt(out, delimiter=",", names=True)
    sch = load_schedule(schedule_file)
    strides = 5 + meta["schedule"][1]["transition_strides"]
    assert meta["strides"] == strides and len(meta["stride_start_s"]) == strides + 1
    dt = 1 / meta["rate_hz"]
    for col, lim in (("phi_L", ROBOT.arm_motor_speed_max),
                     ("phi_S", ROBOT.sprawl_motor_speed_max)):
        w = np.diff(data[col]) / dt
        assert np.max(np.abs(w)) <= lim * 1.002
        assert np.max(np.abs(np.diff(w))) < 0.02 * lim, "no jump in speed, ramp to the end"
    assert data["t"][-1] - meta["gait_start_s"] == pytest.approx(
        simulate_schedule(sch, ROBOT).time_s, abs=1e-3)


def test_ideal_closed_loop_on_a_schedule_follows_its_simulation(schedule_file, tmp_path):
    sch = load_schedule(schedule_file)
    path = tmp_path / "t.csv"
    write_setpoints(schedule_setpoints(sch, ROBOT), path)
    ref = simulate_schedule(sch, ROBOT)
    res = run_closed_loop(path, ROBOT, ideal=True, reference=ref)
    assert res.success, res.message
    assert len(res.footholds) == len(ref.footholds)
    assert np.max(np.hypot(*(res.footholds - ref.footholds).T)) < 0.01
    d = res.to_dict()
    assert d["final_foothold_m"] == pytest.approx(res.footholds[-1].tolist())


def test_export_refuses_a_transition_beyond_the_motors_naming_the_leg(schedule_file, tmp_path,
                                                                        capsys):
    fast = tmp_path / "fast.toml"
    fast.write_text(TOML.replace("Om = 7.0", "Om = 25.0").replace("strides = 2", "strides = 2\n"
                                                                  "transition_strides = 1"))
    out = tmp_path / "x.csv"
    code, stdout, err = run(capsys, "export", "--schedule", str(fast), "-o", str(out))
    assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1
    assert "leg 2: the transition" in err and "rpm" in err
    assert not out.exists() and not out.with_suffix(".json").exists()
