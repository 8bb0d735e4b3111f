"""Designs the robot can execute: motor effort, claw engagement, claw time, the
validated range as constraints; what limits a gait; the closed loop as the final check."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt import model
from gaitopt.core.problem import Problem, load_problem
from gaitopt.core.robot import default_robot_path
from gaitopt.model.params import param_vector
from gaitopt.optim.check import closed_loop_check
from gaitopt.optim.optimizer import GaitOptimizer
from gaitopt.sim.feasibility import check_gait, grab_table

ROBOT = g.load_robot()
ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def opt():
    return GaitOptimizer(ROBOT)


@pytest.fixture(scope="module")
def vertical(opt):
    return opt.solve(Problem(heading_deg=90))


def names(sol):
    return {a.name for a in sol.active_constraints}


# ---------------------------------------------------------------- the motor model
def test_steady_relation_is_the_closed_loops_motor_model_at_rest_in_its_frame():
    rng = np.random.default_rng(1)
    m = model.motor_vector(ROBOT)
    w, a, tau = rng.normal(0, 300, 5), rng.normal(0, 3e4, 5), rng.normal(0, 0.05, 5)
    V, i = model.steady_voltage_current(w, a, tau, m)
    # J a = kt i - b w - tau with i = (V - ke w) / R: the dynamic model the closed loop steps
    assert np.allclose(ROBOT.motor_inertia * a, model.motor_drive_torque(V, w, m) - tau,
                       rtol=1e-12, atol=1e-15)
    assert np.allclose(model.armature_current(V, w, m), i, rtol=1e-12)


def test_motor_load_power_balances_the_bodys_energy():
    """Independent check of the load reflected to the motors: the power the three motors put
    into the massless arms, sum(tau w), is the rate of the body's mechanical energy plus the
    power the wall's resistance dissipates (finite differences of the energy, in this test
    only)."""
    gait = g.Gait.from_degrees(12, 4, 200, 1.2)
    S, steps = 400, 4
    res = g.simulate(gait, ROBOT, steps=steps, samples=S, substeps=1)
    p = param_vector(gait, ROBOT)
    drive = np.array([ROBOT.home_sprawl, ROBOT.N, ROBOT.Ns])
    for st in (2, 3):
        side = model.LEFT if st % 2 == 0 else model.RIGHT
        idx = np.arange(st * (S + 1), (st + 1) * (S + 1))
        t, th, thd = res.t[idx], res.theta[idx], res.theta_dot[idx]
        k = model.kinematics()(t=t[None, :], p=p)
        s = "L" if side == model.LEFT else "R"
        r, rd = (np.array(k[n + s]).ravel() for n in ("r", "rd"))
        thb = th - side * (np.array(k["psi" + s]).ravel() + np.array(k["thm"]).ravel()) + np.pi / 2
        dt = t[1] - t[0]
        E = (0.5 * ROBOT.m * (rd**2 + r**2 * thd**2) + 0.5 * ROBOT.m * ROBOT.Rg**2
             * np.gradient(thb, dt) ** 2 + ROBOT.m * ROBOT.g * r * np.sin(th))
        v = np.sqrt(rd**2 + r**2 * thd**2 + ROBOT.eps**2)
        p_diss = (ROBOT.F * r * thd / v + ROBOT.C * r * thd) * r * thd
        _, _, tau, w = (np.array(a) for a in model.motor_effort().map(len(t))(
            np.vstack([th, thd]), side, t, p, drive, model.motor_vector(ROBOT)))
        p_in = (tau * w).sum(axis=0)
        inner = slice(5, -5)
        assert np.max(np.abs(p_in)) > 5.0, "the motors do real work here"
        assert np.allclose(p_in[inner], (np.gradient(E, dt) + p_diss)[inner],
                           atol=2e-3 * np.max(np.abs(p_in)))


# ---------------------------------------------------------------- claw engagement
def steady_grabs(gd, steps=20):
    res = g.simulate(g.Gait.from_degrees(*gd), ROBOT, steps=steps)
    return grab_table(res)[-2:]


def test_grab_velocity_against_finite_differences_of_the_drawn_hand():
    """The grabbing hand's velocity from AD against the hand of body_pose (the drawing's
    geometry), differentiated numerically along a densely sampled run."""
    gait = g.Gait.from_degrees(10, 5, 170, 1.3)
    S = 2000
    res = g.simulate(gait, ROBOT, steps=3, samples=S, substeps=1)
    arms = g.sim.arm_state(res, res.t)
    k = 2 * (S + 1) - 1  # the end of step 2 (right stance): the left hand grabs
    hands = [model.body_pose(ROBOT, res.com[j], res.theta_b[j], arms["uL"][j], arms["uR"][j],
                             arms["thm"][j])["hands"][0] for j in (k - 2, k - 1, k)]
    fd = (3 * hands[2] - 4 * hands[1] + hands[0]) / (2 * (res.t[k] - res.t[k - 1]))  # 2nd order
    grab = grab_table(res)[1]
    assert grab["hand"] == "L"
    assert np.allclose(grab["velocity"], fd, atol=1e-3 * np.hypot(*fd))


# ---------------------------------------------------------------- constraints, active, moving
def test_default_vertical_gait_is_limited_by_the_arm_motor_voltage(vertical):
    kin = GaitOptimizer(ROBOT).solve(Problem(heading_deg=90, hardware_limits=False))
    assert "arm_motor_voltage" in names(vertical)
    vlim = ROBOT.voltage_margin * ROBOT.voltage_max
    assert max(vertical.peak_voltage_V.values()) == pytest.approx(vlim, rel=1e-6)
    assert vertical.gait is not None and kin.gait is not None
    assert vertical.gait.tp > kin.gait.tp + 0.05 and vertical.speed < kin.speed
    assert max(kin.peak_voltage_V.values()) > ROBOT.voltage_max, "unconstrained: past supply"
    assert "limited by: arm motor voltage" in vertical.limited_by()


def test_sensitivity_predicts_a_re_solve(vertical):
    act = {a.name: a for a in vertical.active_constraints}["arm_motor_voltage"]
    d = 0.01
    relaxed = GaitOptimizer(ROBOT.replace(voltage_margin=ROBOT.voltage_margin + d)).solve(
        Problem(heading_deg=90))
    predicted = act.sensitivity * d * ROBOT.voltage_max
    assert relaxed.speed - vertical.speed == pytest.approx(predicted, rel=0.05)
    assert act.unit == "V" and act.bound == pytest.approx(21.6)


def test_current_limits_are_active_and_slow_the_gait(vertical):
    """The peak current against current_peak_max, and the RMS over a stride against the
    continuous rating current_rms_max; the export's independent simulation agrees."""
    low = ROBOT.replace(current_peak_max=2.4)
    sol = GaitOptimizer(low).solve(Problem(heading_deg=90))
    assert sol.success and "arm_motor_current" in names(sol)
    assert max(sol.peak_current_A.values()) == pytest.approx(2.4, rel=1e-6)
    assert sol.gait is not None and vertical.gait is not None
    assert sol.gait.tp > vertical.gait.tp and sol.speed < vertical.speed
    rms = check_gait(vertical.gait, ROBOT).rms_current_A["L"]
    low = ROBOT.replace(current_rms_max=0.97 * rms)
    sol = GaitOptimizer(low).solve(Problem(heading_deg=90))
    assert sol.success and "motor_rms_current" in names(sol) and sol.speed < vertical.speed
    assert sol.gait is not None
    checked = check_gait(sol.gait, low)
    assert checked.rms_current_A["L"] == pytest.approx(low.current_rms_max, rel=2e-3)


def test_sprawl_motor_voltage_limits_the_diagonal(opt):
    sol = opt.solve(Problem(heading_deg=45))
    assert "sprawl_motor_voltage" in names(sol)
    kin = opt.solve(Problem(heading_deg=45, hardware_limits=False))
    assert sol.speed < kin.speed


def test_claw_limit_is_active_and_keeps_the_grabs_clean(opt):
    """The optimiser designs grabs that hold at once: the hook speed at most the catch speed."""
    problem = Problem(heading_deg=90, tp_s=(1.4, 2.0))
    sol = opt.solve(problem)
    assert sol.success and "claw_grab" in names(sol)
    assert max(gr["hook_speed"] for gr in sol.grabs) == pytest.approx(
        ROBOT.claw_catch_speed, abs=1e-6)
    assert max(gr["slip_m"] for gr in sol.grabs) == pytest.approx(0, abs=1e-6)
    loose = GaitOptimizer(ROBOT.replace(claw_catch_speed=0.08)).solve(problem)
    assert loose.speed > sol.speed
    checked = check_gait(sol.gait, ROBOT)  # the export's independent simulation agrees
    assert checked.ok and max(gr["hook_speed"] for gr in checked.grabs) == pytest.approx(
        ROBOT.claw_catch_speed, abs=1e-4)


def test_claw_close_time_bounds_the_step():
    slow = ROBOT.replace(claw_close_time=0.35)
    sol = GaitOptimizer(slow).solve(Problem(heading_deg=90))
    assert sol.gait is not None
    assert sol.gait.tp == pytest.approx(2 * (0.35 + ROBOT.claw_overlap), rel=1e-6)
    assert "claw close time" in names(sol)
    act = {a.name: a for a in sol.active_constraints}["claw close time"]
    assert act.unit == "s" and act.sensitivity < 0, "a slower claw costs speed"


def test_within_validated_keeps_the_gait_in_the_tested_range(opt, vertical):
    assert vertical.extrapolated and "tp" in vertical.outside_validated[0]
    sol = opt.solve(Problem(heading_deg=90, within_validated=True))
    assert sol.success and not sol.extrapolated
    lo, hi = ROBOT.validated_tp
    assert lo - 1e-9 <= sol.gait.tp <= hi + 1e-9
    assert "validated range" in names(sol) and sol.speed < vertical.speed


# ---------------------------------------------------------------- closed loop, export
def test_default_gait_runs_in_the_closed_loop(vertical):
    chk = closed_loop_check(vertical.gait, ROBOT, vertical.velocity, vertical.peak_voltage_V,
                            vertical.peak_current_A)
    assert chk.status == "success"
    assert not chk.reached_supply
    assert chk.velocity_error <= 0.05
    err = chk.effort_errors()
    assert err["voltage"] <= 0.10 and err["current"] <= 0.10


def test_export_refuses_gaits_beyond_the_hardware_limits(tmp_path, capsys):
    out = tmp_path / "x.csv"
    for argv, needle in ((["--Om", "5", "--tp", "2"], "claw.min_headway"),
                         (["--tp", "0.55"], "voltage_margin")):
        code, stdout, err = run(capsys, "export", *argv, "-o", str(out))
        assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1, err
        assert needle in err and not out.exists()
    code, stdout, err = run(capsys, "export", "--Om", "5", "--tp", "2", "--no-hardware-check",
                            "-o", str(out))
    assert code == 0 and out.exists()
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["hardware_check"] is None and meta["extrapolated"] is False
    robot = tmp_path / "robot.toml"
    robot.write_text(default_robot_path().read_text().replace("close_time_s = 0.15",
                                                              "close_time_s = 0.5"))
    code, _, err = run(capsys, "export", "--tp", "1.0", "--robot", str(robot), "-o",
                       str(tmp_path / "y.csv"))
    assert code == 2 and "claw.close_time_s" in err


# ---------------------------------------------------------------- output
def test_simulate_reports_grabs_and_extrapolation(capsys):
    code, out, err = run(capsys, "simulate", "--tp", "0.8", "--json")
    obj = json.loads(out)
    assert code == 0 and obj["extrapolated"] is True and "tp" in obj["outside_validated"][0]
    assert len(obj["grabs"]) == obj["steps"]
    assert {"hand", "t_s", "hook_speed", "slip_m", "rise_speed", "speed"} <= set(obj["grabs"][0])
    code, out, err = run(capsys, "simulate", "--tp", "1.5")
    assert "extrapolated" not in out and "claw engagement" in out
    code, out, err = run(capsys, "simulate", "--tp", "0.8")
    assert "extrapolated: tp 0.8 s" in out


def test_controller_json_flags_extrapolation(tmp_path, capsys):
    out = tmp_path / "t.csv"
    code, _, err = run(capsys, "export", "--tp", "0.8", "--strides", "1", "-o", str(out))
    assert code == 0, err
    code, stdout, err = run(capsys, "controller", str(out), "--json", "--ideal")
    assert code == 0 and json.loads(stdout)["extrapolated"] is True


def test_optimize_json_and_text_say_what_limits_the_gait(capsys):
    code, out, err = run(capsys, "optimize", "--json", "--starts", "2")
    obj = json.loads(out)
    assert code == 0 and obj["extrapolated"] is True
    act = obj["active_constraints"]
    assert act and {"name", "value", "bound", "sensitivity", "unit"} <= set(act[0])
    assert "arm_motor_voltage" in {a["name"] for a in act}
    assert set(obj["peak_voltage_V"]) == {"L", "R", "S"} and len(obj["grabs"]) == 2
    code, out, err = run(capsys, "optimize", "--starts", "2", "--within-validated")
    assert code == 0 and "limited by:" in out and "extrapolated" not in out


def test_problem_files_use_the_full_physical_constraints():
    for path in sorted((ROOT / "problems").glob("*.toml")):
        pr = load_problem(path)
        assert pr.hardware_limits, path.name


BAD_ROBOT = {
    "validated missing": ("[validated]", "[validated_x]", "validated"),
    "validated not a pair": ("tp_s = [1.0, 2.0]", "tp_s = 1.0", "validated.tp_s"),
    "validated reversed": ("tp_s = [1.0, 2.0]", "tp_s = [2.0, 1.0]", "validated.tp_s"),
    "margin above 1": ("voltage_margin = 0.9", "voltage_margin = 1.2", "voltage_margin"),
    "current zero": ("current_peak_max = 5.0", "current_peak_max = 0", "current_peak_max"),
}


@pytest.mark.parametrize("old,new,needle", BAD_ROBOT.values(), ids=BAD_ROBOT.keys())
def test_bad_robot_file_limits(tmp_path, capsys, old, new, needle):
    path = tmp_path / "robot.toml"
    text = default_robot_path().read_text()
    assert old in text
    path.write_text(text.replace(old, new, 1))
    code, out, err = run(capsys, "simulate", "--robot", str(path))
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1
