"""Schedules with free-form legs: the free-form transition stride (identity with the
ordinary stride, agreement with the sinusoidal transition), a schedule file with a free-form
gait file, its simulation from the actual state and its exported table."""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.freeform import K_MAX, FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.gaitfile import write_gait
from gaitopt.core.robot import load_robot
from gaitopt.core.schedule import Leg, Schedule, Stride, load_schedule
from gaitopt.model import freeform as ff
from gaitopt.model import freeform_transition as fft
from gaitopt.model.transition import (
    resolve_schedule,
    schedule_motor_angles,
    transition_motor_speeds,
    transition_stride,
)
from gaitopt.sim.core import run_strides
from gaitopt.sim.freeform import FreeFormProfile, freeform_params, simulate_freeform
from gaitopt.sim.schedule import simulate_schedule

ROBOT = load_robot()
DEG = math.pi / 180
A = Gait.from_degrees(0, -5, 180, 0.7)
B = Gait.from_degrees(8, 7, 181, 0.86)


def hand_made(tp: float = 1.0) -> FreeFormGait:
    """A free-form gait with harmonics in both profiles, inside the robot's limits."""
    return FreeFormGait(tp, -2 * DEG, (0.0, 1.0 * DEG), (0.8 * DEG, -0.3 * DEG),
                        (0.12, 0.02), (-0.05, 0.04))


def _start(gait: FreeFormGait):
    p, h = freeform_params(gait, ROBOT)
    return p, h, np.array([0.2, 0.3]), np.array([0.1, -0.2])


# ------------------------------------------------------------------ the transition stride
@pytest.mark.parametrize("win", [(0.0, 0.0), (0.0, 1.0), (1 / 3, 1 / 3)])
def test_a_transition_between_equal_free_form_gaits_is_the_ordinary_stride(win):
    """pA = pB, hA = hB: whatever the window, the free-form stride of the simulation."""
    g = hand_made()
    p, h, x, hand = _start(g)
    start, ordinary = ff.stride_functions(harmonics=K_MAX)
    tables = start(p, h, 0.0)[1:]
    a = ordinary(x, hand, p, h, *tables)
    b = fft.freeform_transition_stride()(x, hand, p, h, p, h, list(win))
    for name, u, v in zip(("X", "com", "thb", "x2", "feet"), a, b):
        np.testing.assert_allclose(np.array(v), np.array(u), rtol=0, atol=1e-12, err_msg=name)
    t = np.array(b[5]).ravel()
    assert t[0] == 0 and t[-1] == pytest.approx(g.tp, rel=1e-14)


@pytest.mark.parametrize("gA,gB,win", [
    (A, B, (0.0, 1.0)),
    (B, A, (0.5, 0.5)),
    (Gait.from_degrees(10, 15, 170, 0.86), Gait.from_degrees(9.7, 4.7, 181.7, 0.83),
     (1 / 3, 1 / 3)),
])
def test_two_sinusoids_through_the_free_form_path_are_the_sinusoidal_transition(gA, gB, win):
    """The sinusoid is the free-form member a_1 = Am cos phim, b_1 = -Am sin phim, and the
    free-form blend of the coefficients is the sinusoidal blend of z = Am exp(i phim): the
    two transition strides agree to 1e-12 (rounding; the expressions are ordered
    differently), motor speeds and angles to 1e-9 relative."""
    fa, fb = FreeFormGait.from_sinusoid(gA, K_MAX), FreeFormGait.from_sinusoid(gB, K_MAX)
    pa, ha = freeform_params(fa, ROBOT)
    pb, hb = freeform_params(fb, ROBOT)
    x, hand = np.array([0.2, 0.3]), np.array([0.1, -0.2])
    sin = transition_stride()(x, hand, model.param_vector(gA, ROBOT),
                              model.param_vector(gB, ROBOT), list(win))
    free = fft.freeform_transition_stride()(x, hand, pa, ha, pb, hb, list(win))
    for name, u, v in zip(("X", "com", "thb", "x2", "feet", "t"), sin, free):
        np.testing.assert_allclose(np.array(v), np.array(u), rtol=0, atol=1e-12, err_msg=name)
    for m in (1, 3):
        ref = transition_motor_speeds(gA, gB, ROBOT, m)
        got = fft.transition_motor_speeds(fa, fb, ROBOT, m)
        for k in ref:
            assert got[k] == pytest.approx(ref[k], rel=1e-9)
    # the table's motor angles of a whole transition
    s = np.linspace(-0.2, 3.5, 400)
    legs = Schedule((Leg(gA, 1), Leg(gB, 1, 3)))
    mixed = Schedule((Leg(fa, 1), Leg(gB, 1, 3)))
    np.testing.assert_allclose(schedule_motor_angles(mixed, ROBOT, s),
                               schedule_motor_angles(legs, ROBOT, s), rtol=0, atol=1e-9)


def test_transitions_into_and_out_of_a_free_form_leg_respect_the_motor_limits():
    g = hand_made()
    sch = resolve_schedule(Schedule((Leg(A, 1), Leg(g, 1), Leg(B, 1))), ROBOT)
    for i in (1, 2):
        m = sch.legs[i].transition_strides
        assert m is not None and 1 <= m
        prev = sch.legs[i - 1].gait
        pk = transition_motor_speeds(prev, sch.legs[i].gait, ROBOT, m)
        assert pk["arm"] <= ROBOT.arm_motor_speed_max and \
            pk["sprawl"] <= ROBOT.sprawl_motor_speed_max
        if m > 1:  # the fewest strides: one fewer exceeds a limit
            pk = transition_motor_speeds(prev, sch.legs[i].gait, ROBOT, m - 1)
            assert (pk["arm"] > ROBOT.arm_motor_speed_max
                    or pk["sprawl"] > ROBOT.sprawl_motor_speed_max)
    with pytest.raises(InputError, match="leg 2: the transition of 1 stride"):
        far = FreeFormGait.from_sinusoid(Gait.from_degrees(10, 25, 180, 0.86))
        resolve_schedule(Schedule((Leg(A, 1), Leg(far, 1, 1))), ROBOT)


def test_motor_angles_are_continuous_through_free_form_transitions():
    g = hand_made()
    sch = resolve_schedule(Schedule((Leg(A, 2), Leg(g, 2), Leg(B, 1))), ROBOT)
    s = np.linspace(0, sch.duration, 40_001)
    phi = schedule_motor_angles(sch, ROBOT, s)
    w = np.diff(phi, axis=1) / np.diff(s)
    assert np.max(np.abs(np.diff(w, axis=1))) < 0.01 * np.max(np.abs(w)), "no jump in speed"
    # and on a free-form leg's strides the angles are the gait's own
    starts = np.concatenate([[0.0], np.cumsum([st.duration for st in sch.strides()])])
    j = next(i for i, st in enumerate(sch.strides()) if st == Stride(g, g, 1))
    tau = np.linspace(0, g.tp, 50)
    got = schedule_motor_angles(sch, ROBOT, starts[j] + tau)
    ref = ff.numeric_motor_angles(g, ROBOT, tau)
    np.testing.assert_allclose(got, ref + np.array([[2 * np.pi * ROBOT.N * j]] * 2 + [[0]]),
                               rtol=0, atol=1e-9)


# ------------------------------------------------------------------ schedule files
@pytest.fixture
def ff_schedule(tmp_path):
    write_gait(tmp_path / "ff.toml", hand_made())
    p = tmp_path / "climb.toml"
    p.write_text('[[leg]]\nAm = 0.0\nOm = -5.0\nphim = 180.0\ntp = 0.7\nstrides = 2\n\n'
                 '[[leg]]\ngait = "ff.toml"\nstrides = 3\n\n'
                 '[[leg]]\nAm = 8.0\nOm = 7.0\nphim = 181.0\ntp = 0.86\nstrides = 2\n')
    return p


def test_a_free_form_leg_simulates_from_the_state_the_previous_leg_left(ff_schedule, capsys):
    sch = load_schedule(ff_schedule)
    g = sch.legs[1].gait
    assert isinstance(g, FreeFormGait)
    assert g.shape() == pytest.approx(hand_made().shape(), abs=1e-15)
    code, out, err = run(capsys, "simulate", "--schedule", str(ff_schedule), "--json")
    assert code == 0, err
    obj = json.loads(out)
    res = simulate_schedule(sch, ROBOT)
    assert res.success, res.message
    assert obj["final_foothold_m"] == pytest.approx(res.final_foothold.tolist(), abs=1e-12)
    assert obj["schedule"][1]["kind"] == "free-form"
    # the free-form leg's strides: the free-form simulation of its gait started from the
    # state and foothold the transition into it left (no reset to upright)
    legs, trans = res.stride_legs, res.stride_transition
    first = int(np.flatnonzero((legs == 1) & ~trans)[0])
    k = 2 * first * 21  # its first sample
    x0 = np.array([res.theta[k], res.theta_dot[k]])
    assert abs(x0[1]) > 0.05, "the body is swinging at the leg's start"
    prof = FreeFormProfile(g, ROBOT, 20, 2)
    prof.begin(0.0)  # the time-only tables (the start state is not used)
    ref = run_strides(prof, x0[None, :], res.footholds[2 * first][None, :], 6, ("com",))
    np.testing.assert_allclose(res.footholds[2 * first:2 * first + 7], ref.footholds[:, 0],
                               rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.com[k:k + 6 * 21], ref.steps["com"][0].reshape(-1, 2),
                               rtol=0, atol=1e-12)


def test_a_one_leg_free_form_schedule_is_simulate_freeform():
    g = hand_made(0.9)
    res = simulate_schedule(Schedule.single(g, 3), ROBOT)
    ref = simulate_freeform(g, ROBOT, steps=6)
    np.testing.assert_allclose(res.footholds, ref.footholds, rtol=0, atol=1e-12)
    np.testing.assert_allclose(res.com, ref.com, rtol=0, atol=1e-12)
    assert res.time_s == pytest.approx(3 * g.tp)


@pytest.mark.parametrize("leg,needle", [
    ('gait = "missing.toml"\nstrides = 2', "leg 2: gait file"),
    ('gait = "ff.toml"\nOm = 3\nstrides = 2', "leg 2: gait = FILE gives the whole gait: drop Om"),
    ('gait = "bad.toml"\nstrides = 2', "leg 2: gait file"),
    ('gait = "ff.toml"\nstrides = 0', "leg 2: strides = 0"),
])
def test_a_bad_free_form_leg_exits_2_with_one_line(tmp_path, capsys, leg, needle):
    write_gait(tmp_path / "ff.toml", hand_made())
    (tmp_path / "bad.toml").write_text((tmp_path / "ff.toml").read_text()
                                       .replace("crank_cos_deg = [", "crank_cos_deg = [400, "))
    p = tmp_path / "s.toml"
    p.write_text(f'[[leg]]\nAm = 0\nOm = -5\nphim = 180\ntp = 0.7\nstrides = 1\n[[leg]]\n{leg}\n')
    code, out, err = run(capsys, "simulate", "--schedule", str(p))
    assert code == 2 and out == "" and err.count("\n") == 1, err
    assert needle in err and str(p) in err, err


def test_export_of_a_schedule_with_a_free_form_leg(ff_schedule, tmp_path, capsys):
    out = tmp_path / "climb.csv"
    code, stdout, err = run(capsys, "export", "--schedule", str(ff_schedule), "-o", str(out),
                            "--no-hardware-check")
    assert code == 0, err
    meta = json.loads(out.with_suffix(".json").read_text())
    data = np.genfromtxt(out, delimiter=",", names=True)
    assert list(data.dtype.names or ()) == ["t", "phi_L", "phi_R", "phi_S", "enc_L", "enc_R",
                                            "enc_S", "claw_L", "claw_R", "u_L", "u_R",
                                            "theta_m", "s"]
    sch = resolve_schedule(load_schedule(ff_schedule), ROBOT)
    assert meta["schedule"][1]["kind"] == "free-form" and meta["strides"] == sch.total_strides
    dt = 1 / meta["rate_hz"]
    for col, lim in (("phi_L", ROBOT.arm_motor_speed_max), ("phi_R", ROBOT.arm_motor_speed_max),
                     ("phi_S", ROBOT.sprawl_motor_speed_max)):
        w = np.diff(data[col]) / dt
        assert np.max(np.abs(w)) <= lim * 1.002
        assert np.max(np.abs(np.diff(w))) < 0.02 * lim, "no jump in speed, ramp to the end"
    gait = data["s"] >= 0
    np.testing.assert_allclose(np.vstack([data[c][gait] for c in ("phi_L", "phi_R", "phi_S")]),
                               schedule_motor_angles(sch, ROBOT, data["s"][gait]), atol=1e-9)
    # u and theta_m are the model's motion at the gait time: on the free-form leg, its own
    j = next(i for i, st in enumerate(sch.strides()) if not st.is_transition and st.leg == 1)
    t0 = sum(st.duration for st in sch.strides()[:j])
    on = gait & (data["s"] >= t0) & (data["s"] < t0 + sch.legs[1].gait.tp)
    kin = ff.kinematics(K_MAX)
    free = sch.legs[1].gait
    assert isinstance(free, FreeFormGait)
    p, h = freeform_params(free, ROBOT)
    ref = np.array([[float(v) for v in kin(s - t0, p, h)[:3]] for s in data["s"][on][::50]])
    got = np.vstack([data[c][on][::50] for c in ("u_L", "u_R", "theta_m")]).T
    np.testing.assert_allclose(got, ref, atol=1e-9)
    # the controller plays it (its sidecar's schedule reads back with the free-form leg)
    code, stdout, err = run(capsys, "controller", str(out), "--ideal", "--json")
    assert code == 0, err
    ref_sim = simulate_schedule(sch, ROBOT)
    d = json.loads(stdout)
    assert np.hypot(*(np.array(d["final_foothold_m"]) - ref_sim.final_foothold)) < 0.01
    # grab recovery re-plans with sinusoidal gaits: refused in one line
    code, stdout, err = run(capsys, "controller", str(out), "--fail-grab", "2", "--recover")
    assert code == 2 and "free-form legs" in err and err.count("\n") == 1, err


def test_a_transition_that_would_reverse_a_crank_takes_more_strides():
    """Each gait's crank turns forward, but blending very different crank profiles in one
    stride adds b' du (c_B - c_A) to the rate: the transition is spread until it stays
    forward, and a forced short one is refused naming the leg."""
    zero = (0.0, 0.0)
    fast_slow = FreeFormGait(1.2, -2 * DEG, zero, zero, (-0.32, -0.17), (0.85, 0.02))
    slow_fast = FreeFormGait(1.2, -2 * DEG, zero, zero, (0.34, -0.21), (0.09, -0.27))
    one = transition_motor_speeds(fast_slow, slow_fast, ROBOT, 1)
    assert one["arm_min"] < 0
    sch = resolve_schedule(Schedule((Leg(fast_slow, 1), Leg(slow_fast, 1))), ROBOT)
    m = sch.legs[1].transition_strides
    assert m is not None and m > 1
    assert transition_motor_speeds(fast_slow, slow_fast, ROBOT, m)["arm_min"] > 0
    with pytest.raises(InputError, match="leg 2: the transition of 1 stride.*reverses an arm"):
        resolve_schedule(Schedule((Leg(fast_slow, 1), Leg(slow_fast, 1, 1))), ROBOT)


def test_a_free_form_leg_dict_reads_back_and_bad_values_are_one_line():
    """The sidecar's schedule (Leg.to_dict of a free-form leg) reads back as the same gait;
    a bad value of such a dict names the leg and the key."""
    sch = Schedule((Leg(A, 2), Leg(hand_made(), 3, 2)))
    back = Schedule.from_dicts(sch.to_dicts())
    g = back.legs[1].gait
    assert isinstance(g, FreeFormGait) and back.legs[1].transition_strides == 2
    np.testing.assert_allclose(g.vector(), hand_made().vector(), rtol=1e-15, atol=1e-17)
    good = sch.to_dicts()[1]
    for key, value, needle in (("Om", 10**400, "leg 1: Om must be a finite number"),
                               ("tp", "1", "leg 1: tp must be a number"),
                               ("crank_cos_deg", [float("nan"), 0.0], "crank_cos_deg[0]"),
                               ("sprawl_sin_deg", 3.0, "sprawl_sin_deg must be a list"),
                               ("speed", 1.0, "unknown key 'speed'")):
        with pytest.raises(InputError) as exc:
            Schedule.from_dicts([{**good, key: value}])
        assert needle in str(exc.value) and "\n" not in str(exc.value), str(exc.value)
    with pytest.raises(InputError, match="leg 1: missing key.*crank_sin_deg"):
        Schedule.from_dicts([{k: v for k, v in good.items() if k != "crank_sin_deg"}])


def test_ideal_closed_loop_on_a_table_that_starts_with_a_free_form_leg(tmp_path):
    """The table's checks read the free-form first leg (its ramp start, its sprawl range):
    they raised KeyError 'Am' on such a sidecar."""
    from gaitopt.export import schedule_setpoints, write_setpoints
    from gaitopt.sim.closedloop import run_closed_loop

    sch = Schedule((Leg(hand_made(), 2), Leg(B, 2)))
    path = write_setpoints(schedule_setpoints(sch, ROBOT, check_hardware=False),
                           tmp_path / "t.csv")
    ref = simulate_schedule(sch, ROBOT)
    res = run_closed_loop(path, ROBOT, ideal=True, reference=ref)
    assert res.success, res.message
    assert len(res.footholds) == len(ref.footholds)
    # ~1 cm: the spin-up into a free-form gait leaves the body swinging unlike the
    # simulation's start at rest (a free-form gait's own table does the same: 9 mm)
    assert np.max(np.hypot(*(res.footholds - ref.footholds).T)) < 0.02
