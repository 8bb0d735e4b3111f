"""Free-form gaits: the family, its motion, the gait file, its table and its physics.

The optimiser's claims (free-form never worse than the sinusoid, the energy and wall-force
objectives) are in tests/test_freeform_optimize.py (slow).
"""

from __future__ import annotations

import json
import math
import re
from typing import Any

import numpy as np
import pytest
from cli_run import run

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.freeform import K_MAX, FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.gaitfile import gait_toml, load_gait, write_gait
from gaitopt.core.robot import load_robot
from gaitopt.export import setpoints, write_setpoints
from gaitopt.model import freeform as ff
from gaitopt.sim.energetics import gait_energetics
from gaitopt.sim.freeform import freeform_params, simulate_gait
from gaitopt.sim.sinusoid import simulate

ROBOT = load_robot()
DEG = math.pi / 180
GAITS = [(0, -5, 180, 0.63), (10, 5, 170, 1.5), (20, 15, 180, 2.0), (7, 2, 35, 1.0)]


def hand_made(tp: float = 1.0) -> FreeFormGait:
    """A free-form gait with harmonics in both profiles, inside the robot's limits."""
    return FreeFormGait(tp, -2 * DEG, (0.0, 1.0 * DEG), (0.8 * DEG, -0.3 * DEG),
                        (0.12, 0.02), (-0.05, 0.04))


# ------------------------------------------------------------------ the family
@pytest.mark.parametrize("gd", GAITS)
def test_the_sinusoid_is_a_member_both_ways(gd):
    g = Gait.from_degrees(*gd)
    f = FreeFormGait.from_sinusoid(g, 3)
    back = f.to_sinusoid()
    assert back.Om == g.Om and back.tp == g.tp
    assert back.Am == pytest.approx(g.Am, abs=1e-15)
    if g.Am > 0:
        assert abs((back.phim - g.phim + math.pi) % (2 * math.pi) - math.pi) < 1e-12
    # theta_m of eq. (13), written independently, against the free-form profile
    s = np.linspace(0, 1, 101)
    np.testing.assert_allclose(f.sprawl(s), g.Am * np.cos(2 * np.pi * s + g.phim) + g.Om,
                               atol=1e-15)
    np.testing.assert_allclose(f.crank(s), 2 * np.pi * s, atol=1e-15)
    # and a free-form gait with only a_1, b_1 maps to the sinusoid and back
    f2 = FreeFormGait(1.2, 0.1, (0.03, 0.0), (-0.04, 0.0), (0.0, 0.0), (0.0, 0.0))
    assert FreeFormGait.from_sinusoid(f2.to_sinusoid(), 2) == pytest.approx(f2) or np.allclose(
        FreeFormGait.from_sinusoid(f2.to_sinusoid(), 2).vector(), f2.vector(), atol=1e-15)


def test_a_free_form_gait_is_not_a_sinusoid():
    f = hand_made()
    assert not f.is_sinusoid()
    with pytest.raises(InputError, match="not a sinusoid"):
        f.to_sinusoid()


@pytest.mark.parametrize("gd", GAITS)
@pytest.mark.parametrize("slip", [False, True])
def test_the_sinusoid_simulates_identically_in_both_families(gd, slip):
    g = Gait.from_degrees(*gd)
    a = simulate(g, ROBOT, steps=12, claw_slip=slip)
    b = simulate_gait(FreeFormGait.from_sinusoid(g, 4), ROBOT, steps=12, claw_slip=slip)
    assert a.success and b.success
    for key in ("footholds", "theta", "theta_dot", "com", "theta_b", "velocity"):
        np.testing.assert_allclose(getattr(b, key), getattr(a, key), rtol=0, atol=1e-12)


def test_motion_derivatives_are_exact():
    """The AD time derivatives of the free-form motion against central differences."""
    g = hand_made(0.8)
    p, h = freeform_params(g, ROBOT)
    kin = ff.kinematics(K_MAX)
    t = np.linspace(0.01, 0.79, 23)
    dt = 1e-5

    def at(tt):
        k = kin(t=np.asarray(tt)[None, :], p=p, h=h)
        return {n: np.array(v).ravel() for n, v in k.items()}

    k0, kp, km = at(t), at(t + dt), at(t - dt)
    for s in "LR":
        np.testing.assert_allclose(k0["rd" + s], (kp["r" + s] - km["r" + s]) / (2 * dt),
                                   atol=1e-7)
        np.testing.assert_allclose(k0["psidd" + s], (kp["psi" + s] - 2 * k0["psi" + s]
                                                     + km["psi" + s]) / dt**2, atol=1e-3)
    np.testing.assert_allclose(k0["thmdd"], (kp["thm"] - 2 * k0["thm"] + km["thm"]) / dt**2,
                               atol=1e-3)
    np.testing.assert_allclose(k0["thm"], g.sprawl(t / g.tp), atol=1e-15)


def test_the_right_arm_plays_the_left_half_a_stride_later():
    g = hand_made(0.9)
    s = np.linspace(0.5, 3.0, 57)
    phi = ff.numeric_motor_angles(g, ROBOT, s)
    phi_late = ff.numeric_motor_angles(g, ROBOT, s - g.tp / 2)
    # the right crank turns as the left did half a stride before, half a turn on from its home
    np.testing.assert_allclose(phi[1], phi_late[0] + ROBOT.N * math.pi, atol=1e-9)
    # one turn of each crank per stride
    one = ff.numeric_motor_angles(g, ROBOT, s + g.tp) - phi
    np.testing.assert_allclose(one[:2], 2 * math.pi * ROBOT.N, atol=1e-9)
    np.testing.assert_allclose(one[2], 0.0, atol=1e-9)


# ------------------------------------------------------------------ bad gaits
@pytest.mark.parametrize("kwargs, match", [
    ({"Om": math.nan}, "Om must be a finite"),
    ({"sprawl_cos": (0.0, math.nan)}, r"sprawl_cos\[1\]"),
    ({"crank_sin": (0.0, math.inf)}, r"crank_sin\[1\]"),
    ({"crank_cos": (0.0,)}, "same number of harmonics"),
    ({"crank_cos": (1.2, 0.0)}, "crank must turn forward"),
    ({"tp": -1.0}, "tp = -1 s must be > 0"),
])
def test_bad_free_form_gaits_are_refused(kwargs, match):
    base: dict[str, Any] = dict(tp=1.0, Om=0.0, sprawl_cos=(0.0, 0.0), sprawl_sin=(0.0, 0.0),
                crank_cos=(0.0, 0.0), crank_sin=(0.0, 0.0))
    base.update(kwargs)
    with pytest.raises(InputError, match=match):
        FreeFormGait(**base)


def test_more_harmonics_than_the_bound_are_refused():
    z = (0.0,) * (K_MAX + 1)
    with pytest.raises(InputError, match=f"1..{K_MAX}"):
        FreeFormGait(1.0, 0.0, z, z, z, z)


def _ff_file(**change) -> str:
    d = {"kind": '"free-form"', "tp_s": "1.0", "Om_deg": "-2.0", "harmonics": "2",
         "crank_turns_per_stride": "1", "sprawl_cos_deg": "[0.0, 1.0]",
         "sprawl_sin_deg": "[0.5, -0.3]", "crank_cos_deg": "[5.0, 1.0]",
         "crank_sin_deg": "[-3.0, 2.0]"}
    d.update(change)
    return "".join(f"{k} = {v}\n" for k, v in d.items() if v is not None)


BAD_FILES = {
    "wrong kind": (_ff_file(kind='"spline"'), "kind must be 'sinusoid' or 'free-form'"),
    "no kind": (_ff_file(kind=None), "kind must be"),
    "NaN coefficient": (_ff_file(sprawl_sin_deg="[nan, 0.0]"), r"sprawl_sin_deg\[0\]"),
    "inf coefficient": (_ff_file(crank_cos_deg="[inf, 0.0]"), r"crank_cos_deg\[0\]"),
    "NaN period": (_ff_file(tp_s="nan"), "tp_s"),
    "lengths differ": (_ff_file(crank_sin_deg="[1.0]"), "same length"),
    "harmonics disagree": (_ff_file(harmonics="3"), "harmonics = 3 but"),
    "K beyond the bound": (_ff_file(harmonics="9", **{k: "[" + ", ".join(["0.0"] * 9) + "]"
                                                      for k in ("sprawl_cos_deg",
                                                                "sprawl_sin_deg",
                                                                "crank_cos_deg",
                                                                "crank_sin_deg")}),
                           "outside 1..8"),
    "not one turn": (_ff_file(crank_turns_per_stride="2"), "exactly one turn per stride"),
    "half a turn (not periodic)": (_ff_file(crank_turns_per_stride="0.5"),
                                   "not periodic"),
    "reversing crank": (_ff_file(crank_cos_deg="[70.0, 0.0]"), "crank must turn forward"),
    "unknown key": (_ff_file() + "Am_deg = 3\n", "unknown key 'Am_deg'"),
    "a string": (_ff_file(Om_deg='"minus two"'), "Om_deg"),
    "sinusoid with a free-form key": ('kind = "sinusoid"\nAm_deg = 0\nOm_deg = -5\nphim_deg = '
                                      '180\ntp_s = 1\nharmonics = 2\n', "unknown key"),
    "sinusoid missing tp": ('kind = "sinusoid"\nAm_deg = 0\nOm_deg = -5\nphim_deg = 180\n',
                            "missing key 'tp_s'"),
    "not TOML": ("kind = \n", "not valid TOML"),
}


@pytest.mark.parametrize("name", list(BAD_FILES))
def test_bad_gait_files_are_refused(tmp_path, name):
    text, match = BAD_FILES[name]
    p = tmp_path / "bad.toml"
    p.write_text(text)
    with pytest.raises(InputError, match=match):
        load_gait(p)


@pytest.mark.parametrize("name", ["wrong kind", "NaN coefficient", "reversing crank",
                                  "K beyond the bound", "not one turn"])
def test_bad_gait_files_exit_2_with_one_line_and_write_nothing(tmp_path, capsys, name):
    p = tmp_path / "bad.toml"
    p.write_text(BAD_FILES[name][0])
    out = tmp_path / "out.csv"
    code, stdout, err = run(capsys, "export", "--gait", str(p), "-o", str(out))
    assert code == 2 and err.count("\n") == 1 and "gait file" in err, err
    assert not out.exists() and not out.with_suffix(".json").exists()
    png = tmp_path / "climb.png"
    code, stdout, err = run(capsys, "simulate", "--gait", str(p), "--plot", str(png))
    assert code == 2 and err.count("\n") == 1 and not png.exists(), err


def test_cli_refuses_bad_free_form_options(tmp_path, capsys):
    for argv, match in ((["--free-form", "--harmonics", "9"], "1..8"),
                        (["--free-form", "--harmonics", "0"], "1..8"),
                        (["--objective", "energy"], "needs a target speed"),
                        (["--harmonics", "3"], "applies to --free-form"),
                        (["--regen"], "applies to --objective energy"),
                        (["--free-form", "--min-crank-rate", "1.5"], r"\[0, 1\)"),
                        (["-o", str(tmp_path / "gait.txt")], "must end in .toml")):
        code, out, err = run(capsys, "optimize", *argv)
        assert code == 2 and re.search(match, err), (argv, err)
        assert err.count("\n") == 1


def test_gait_file_of_the_wrong_kind_for_the_command(tmp_path, capsys):
    p = tmp_path / "ff.toml"
    write_gait(p, hand_made())
    code, out, err = run(capsys, "sweep", "--gait", str(p), "--F", "1,2", "-o",
                         str(tmp_path / "s.csv"))
    assert code == 2 and "sinusoidal gait" in err and err.count("\n") == 1, err
    assert not (tmp_path / "s.csv").exists()


# ------------------------------------------------------------------ the gait file
@pytest.mark.parametrize("gait", [hand_made(), Gait.from_degrees(10.5, 3.25, 171.0, 0.8734)],
                         ids=["free-form", "sinusoid"])
def test_gait_file_round_trip(tmp_path, gait):
    p = write_gait(tmp_path / "g.toml", gait, {"speed_m_s": 0.1, "stable": True})
    back, info = load_gait(p)
    assert type(back) is type(gait) and info["kind"] == gait.kind and len(info["sha256"]) == 64
    vec = (lambda g: g.vector()) if isinstance(gait, FreeFormGait) else (
        lambda g: np.array([g.Am, g.Om, g.phim, g.tp]))
    np.testing.assert_allclose(vec(back), vec(gait), rtol=1e-15, atol=1e-18)  # deg <-> rad
    with pytest.raises(InputError, match="exists"):
        write_gait(p, gait)
    assert "[solution]" in gait_toml(gait, {"speed_m_s": 0.1})


def test_simulate_takes_either_family_from_a_file(tmp_path, capsys):
    g = Gait.from_degrees(0, -5, 180, 1.0)
    for gait in (g, FreeFormGait.from_sinusoid(g, 2)):
        p = write_gait(tmp_path / f"{gait.kind}.toml", gait)
        code, out, err = run(capsys, "simulate", "--gait", str(p), "--json")
        assert code == 0, err
        d = json.loads(out)
        assert d["gait"]["kind"] == gait.kind and d["gait_file"]["sha256"]
        assert d["velocity"] == pytest.approx(simulate(g, ROBOT).velocity.tolist(), abs=1e-12)
        assert d["energy_per_m_J"] > 0 and d["peak_wall_force_N"] > ROBOT.m * ROBOT.g * 0.9
        assert d["cost_of_transport"] > 1  # more electrical energy than the height gained
    code, out, err = run(capsys, "simulate", "--gait", str(p), "--Am", "3")
    assert code == 2 and "drop --Am" in err


# ------------------------------------------------------------------ physics
@pytest.mark.parametrize("gait", [hand_made(0.7), Gait.from_degrees(10, 5, 170, 1.5)],
                         ids=["free-form", "sinusoid"])
def test_the_motors_work_is_the_bodys_energy_and_its_losses(gait):
    """Over a stance phase the motors' work on the body (the load torques of the wall force
    reflected through the drive, times the shaft speeds) equals the change of the body's
    energy T + V (section 5's T, V) minus the work of the resistance (eqs. 7, 8), all
    computed here from the simulated stance independently of the load model."""
    n = 400
    res = simulate_gait(gait, ROBOT, steps=12, samples=n, substeps=1, use_compiled=False)
    assert res.success
    per = n + 1
    drive, motor = np.array([ROBOT.home_sprawl, ROBOT.N, ROBOT.Ns]), model.motor_vector(ROBOT)
    for k in (10, 11):
        sl = slice(k * per, (k + 1) * per)
        t, th, thd = res.t[sl], res.theta[sl], res.theta_dot[sl]
        X, side = np.vstack([th, thd]), res.hand[sl].astype(float)
        if isinstance(gait, FreeFormGait):
            p, h = freeform_params(gait, ROBOT)
            out = ff.effort_and_force(None, K_MAX).map(per)(X, side[None], t[None], p, h, drive,
                                                            motor)
        else:
            out = model.effort_and_force().map(per)(X, side[None], t[None],
                                                    model.param_vector(gait, ROBOT), drive,
                                                    motor)
        work = np.trapezoid((np.array(out[2]) * np.array(out[3])).sum(axis=0), t)
        com = res.com[sl]
        hand = res.footholds[k]
        rel = com - hand
        rr = np.hypot(rel[:, 0], rel[:, 1])
        rd = np.gradient(rr, t)
        thb_d = np.gradient(res.theta_b[sl], t)
        T = 0.5 * ROBOT.m * (rd**2 + rr**2 * thd**2) + 0.5 * ROBOT.m * ROBOT.Rg**2 * thb_d**2
        V = ROBOT.m * ROBOT.g * rr * np.sin(th)
        speed = np.sqrt(rd**2 + rr**2 * thd**2 + ROBOT.eps**2)
        f_res = -ROBOT.F * rr * thd / speed - ROBOT.C * rr * thd
        balance = (T + V)[-1] - (T + V)[0] - np.trapezoid(f_res * rr * thd, t)
        assert work == pytest.approx(balance, rel=2e-3, abs=2e-3)


def test_the_wall_force_is_mass_times_acceleration_minus_gravity_and_resistance():
    g = hand_made(0.7)
    n = 400
    res = simulate_gait(g, ROBOT, steps=8, samples=n, substeps=1, use_compiled=False)
    per = n + 1
    sl = slice(6 * per, 7 * per)
    t, X = res.t[sl], np.vstack([res.theta[sl], res.theta_dot[sl]])
    p, h = freeform_params(g, ROBOT)
    out = ff.effort_and_force(None, K_MAX).map(per)(
        X, res.hand[sl][None].astype(float), t[None], p, h,
        np.array([ROBOT.home_sprawl, ROBOT.N, ROBOT.Ns]), model.motor_vector(ROBOT))
    F = np.array(out[4])
    com = res.com[sl]
    acc = np.gradient(np.gradient(com, t, axis=0), t, axis=0)
    rel = com - res.footholds[6]
    rr = np.hypot(rel[:, 0], rel[:, 1])
    thd, th = res.theta_dot[sl], res.theta[sl]
    e_t = np.vstack([-np.sin(th), np.cos(th)])
    rd = np.gradient(rr, t)
    f_res = (-ROBOT.F * rr * thd / np.sqrt(rd**2 + rr**2 * thd**2 + ROBOT.eps**2)
             - ROBOT.C * rr * thd)
    want = ROBOT.m * acc.T - ROBOT.m * np.array([[0.0], [-ROBOT.g]]) - f_res * e_t
    inner = slice(5, -5)  # one-sided differences at the ends
    np.testing.assert_allclose(F[:, inner], want[:, inner], atol=0.05 * ROBOT.m * ROBOT.g)


def test_energy_figures_of_either_family():
    g = Gait.from_degrees(0, -5, 180, 1.0)
    a = gait_energetics(g, ROBOT)
    b = gait_energetics(FreeFormGait.from_sinusoid(g, 3), ROBOT)
    assert a is not None and b is not None, "both gaits climb"
    assert a.energy_per_m_J == pytest.approx(b.energy_per_m_J, rel=1e-12)
    assert a.peak_wall_force_N == pytest.approx(b.peak_wall_force_N, rel=1e-12)
    # independently: E / (m g h) with h the height of a stride, and with regen less or equal
    assert a.cost_of_transport == pytest.approx(
        a.energy_per_stride_J / (ROBOT.m * ROBOT.g * a.velocity[1] * g.tp))
    r = gait_energetics(g, ROBOT, regen=True)
    assert r is not None
    assert r.energy_per_stride_J <= a.energy_per_stride_J
    # a traverse gains no height: no cost of transport
    lat = gait_energetics(Gait.from_degrees(15, 10, 180, 2.0), ROBOT)
    assert lat is not None
    assert abs(lat.velocity[1]) < 0.01 and (lat.cost_of_transport is None
                                           or lat.velocity[1] > 0)


# ------------------------------------------------------------------ the table
def test_free_form_table_defines_the_motion(tmp_path):
    """The exported table's u_L, u_R, theta_m and claw columns alone, played by an
    independent implementation, climb as the model says."""
    from table_player import play, steady_velocity

    g = hand_made(0.9)
    table = setpoints(g, ROBOT, strides=10, check_hardware=False)
    path = write_setpoints(table, tmp_path / "ff.csv")
    side = json.loads(path.with_suffix(".json").read_text())
    assert side["gait"]["kind"] == "free-form" and side["gait_start_s"] > 0
    d = table.data
    t0 = side["gait_start_s"]
    # the grabbing hand's claw column rises at every switch, tp/2 apart from the gait's start
    rises = {c: d["t"][1:][np.diff(d[c]) > 0] for c in ("claw_L", "claw_R")}
    want_R = t0 + g.tp / 2 + g.tp * np.arange(10)
    np.testing.assert_allclose(rises["claw_R"], want_R, atol=1.01e-3)
    np.testing.assert_allclose(rises["claw_L"], want_R + g.tp / 2, atol=1.01e-3)
    # u and theta_m on the gait are the model's free-form motion at gait time s
    sel = d["s"] >= 0
    p, h = freeform_params(g, ROBOT)
    k = ff.kinematics(K_MAX)(t=d["s"][sel][None, :], p=p, h=h)
    for col, name in (("u_L", "uL"), ("u_R", "uR"), ("theta_m", "thm")):
        np.testing.assert_allclose(d[col][sel], np.array(k[name]).ravel(), atol=1e-12)
    climb = play(path, ROBOT)
    v = steady_velocity(climb, 4)
    ref = simulate_gait(g, ROBOT, steps=40).velocity
    assert np.hypot(*(v - ref)) < 0.005 * np.hypot(*ref) + 2e-4, (v, ref)


def test_the_controller_plays_a_free_form_table(tmp_path, capsys):
    g = hand_made(0.9)
    gfile = write_gait(tmp_path / "ff.toml", g)
    code, out, err = run(capsys, "export", "--gait", str(gfile), "--strides", "6",
                         "--no-hardware-check", "-o", str(tmp_path / "ff.csv"))
    assert code == 0, err
    side = json.loads((tmp_path / "ff.json").read_text())
    assert side["gait_file"]["sha256"] == load_gait(gfile)[1]["sha256"]
    code, out, err = run(capsys, "controller", str(tmp_path / "ff.csv"), "--ideal", "--json")
    assert code == 0, err
    d = json.loads(out)
    ref = simulate_gait(g, ROBOT, steps=12).velocity
    assert np.hypot(*(np.array(d["velocity_achieved"]) - ref)) < 0.02 * np.hypot(*ref)
    # the table's ranges are checked against the free-form sidecar: a tampered gait fails
    side["gait"]["Om"] = 30.0
    (tmp_path / "ff.json").write_text(json.dumps(side))
    code, out, err = run(capsys, "controller", str(tmp_path / "ff.csv"))
    assert code == 2 and err.count("\n") == 1


# ------------------------------------------------------------------ fitting a recording
def test_the_fits_prediction_of_a_free_form_gait_is_the_simulation():
    """The fit's differentiable prediction (its own compiled steps with sensitivities) and
    the stride core's free-form stride give the same footholds and COM."""
    from gaitopt.fit.predict import Predictor, gait_inputs

    g = hand_made(0.9)
    p, shape, k = gait_inputs(g, ROBOT)
    pred = Predictor(8, ("F", "C"), harmonics=k).simulate(p, 0.0, shape=shape)
    sim = simulate_gait(g, ROBOT, steps=8, samples=40, substeps=1)
    assert pred is not None, "the prediction runs"
    np.testing.assert_allclose(pred.footholds, sim.footholds, atol=1e-10)
    np.testing.assert_allclose(pred.Y[:, :2, :].transpose(0, 2, 1).reshape(-1, 2), sim.com,
                               atol=1e-10)


def test_fit_takes_a_free_form_gait_file(tmp_path, capsys):
    from gaitopt.fit.synthetic import synthetic_recording, write_recording

    g = hand_made(0.9)
    true = ROBOT.replace(F=3.0, C=21.0)
    t, xy = synthetic_recording(g, true, duration=5.0, rate=60, noise=0.002,
                                time_offset=0.7, seed=1)
    rec = write_recording(tmp_path / "climb.csv", t, xy)
    gfile = write_gait(tmp_path / "g.toml", g)
    code, out, err = run(capsys, "fit", str(rec), "--gait", str(gfile), "--json")
    assert code == 0, err
    d = json.loads(out)
    for name, value in (("F", 3.0), ("C", 21.0)):
        assert abs(d["params"][name] - value) < 3 * d["stderr"][name] + 0.02 * value
    assert d["runs"][0]["time_offset_s"] == pytest.approx(0.7, abs=0.01)
    code, out, err = run(capsys, "fit", str(rec), "--gait", str(gfile), "--Am", "1")
    assert code == 2 and "drop --Am" in err


def test_a_runs_file_takes_gait_files_beside_numbers(tmp_path, capsys):
    """A runs file's [[run]] may give its gait as a file (here free-form) or as numbers
    (here sinusoidal): the fit of both runs recovers the F, C they were recorded with."""
    from gaitopt.fit.synthetic import synthetic_recording, write_recording

    true = ROBOT.replace(F=3.0, C=21.0)
    g = hand_made(0.9)
    t, xy = synthetic_recording(g, true, duration=5.0, rate=60, noise=0.002,
                                time_offset=0.7, seed=1)
    write_recording(tmp_path / "ff.csv", t, xy)
    t, xy = synthetic_recording(Gait.from_degrees(0, -5, 180, 1.2), true, duration=5.0,
                                rate=60, noise=0.002, time_offset=0.4, seed=2)
    write_recording(tmp_path / "sin.csv", t, xy)
    write_gait(tmp_path / "g.toml", g)
    runs = tmp_path / "runs.toml"
    runs.write_text('[[run]]\nfile = "ff.csv"\ngait = "g.toml"\n'
                    '[[run]]\nfile = "sin.csv"\nAm = 0\nOm = -5\nphim = 180\ntp = 1.2\n')
    code, out, err = run(capsys, "fit", "--runs", str(runs), "--json")
    assert code == 0, err
    d = json.loads(out)
    for name, value in (("F", 3.0), ("C", 21.0)):
        assert abs(d["params"][name] - value) < 3 * d["stderr"][name] + 0.02 * value
    assert [r["time_offset_s"] for r in d["runs"]] == pytest.approx([0.7, 0.4], abs=0.01)
    for bad, needle in (('gait = "g.toml"\ntp = 1.0', "drop tp"),
                        ('gait = "missing.toml"', "run 1"), ("gait = 3", "gait must be")):
        runs.write_text(f'[[run]]\nfile = "ff.csv"\n{bad}\n')
        code, out, err = run(capsys, "fit", "--runs", str(runs))
        assert code == 2 and needle in err and len(err.strip().splitlines()) == 1, err


def test_grab_recovery_refuses_a_free_form_table(tmp_path, capsys):
    table = write_setpoints(setpoints(hand_made(0.9), ROBOT, strides=3, check_hardware=False),
                            tmp_path / "ff.csv")
    code, out, err = run(capsys, "controller", str(table), "--fail-grab", "2", "--recover")
    assert code == 2 and "sinusoidal gaits" in err and err.count("\n") == 1, err


def test_a_schedule_leg_takes_a_gait_file_of_either_family(tmp_path, capsys):
    """(Free-form legs simulated and exported: tests/test_schedule_freeform.py.)"""
    from gaitopt.core.schedule import load_schedule

    write_gait(tmp_path / "a.toml", Gait.from_degrees(0, -5, 180, 1.0))
    write_gait(tmp_path / "ff.toml", hand_made())
    (tmp_path / "s.toml").write_text('[[leg]]\ngait = "a.toml"\nstrides = 2\n[[leg]]\nAm = 5\n'
                                     'Om = 0\nphim = 180\ntp = 1.2\nstrides = 1\n'
                                     '[[leg]]\ngait = "ff.toml"\nstrides = 2\n')
    sched = load_schedule(tmp_path / "s.toml")
    assert sched.legs[0].gait == load_gait(tmp_path / "a.toml")[0] and sched.legs[0].strides == 2
    free = sched.legs[2].gait
    assert isinstance(free, FreeFormGait) and free.tp == hand_made().tp
    np.testing.assert_allclose(free.shape(), hand_made().shape(), rtol=0, atol=1e-15)
    (tmp_path / "bad.toml").write_text('[[leg]]\ngait = "ff.toml"\nstrides = 2\nkind = "x"\n')
    code, out, err = run(capsys, "simulate", "--schedule", str(tmp_path / "bad.toml"))
    assert code == 2 and "drop kind" in err and err.count("\n") == 1, err
