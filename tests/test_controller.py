"""The simulated sbRIO loop closed with motors and the model; bad setpoint tables."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt.core.robot import default_robot_path
from gaitopt.export import setpoints, write_setpoints
from gaitopt.sim.closedloop import run_closed_loop

ROBOT = g.load_robot()
PAPER_GAITS = {"fig8_Om-5": (0, -5, 180, 2.0), "fig8_Om5": (0, 5, 180, 2.0),
               "fig9_tp1": (0, -5, 180, 1.0), "fig10_Om10_Am15": (15, 10, 180, 2.0)}


@pytest.fixture(scope="module")
def tables(tmp_path_factory):
    folder = tmp_path_factory.mktemp("tables")
    paths = {}
    for name, gd in PAPER_GAITS.items():
        paths[name] = folder / f"{name}.csv"
        # the paper's gaits, some beyond the assumed claw limit (Om +5 deg, Fig. 10 at tp 2 s)
        write_setpoints(setpoints(g.Gait.from_degrees(*gd), ROBOT, strides=4,
                                  check_hardware=False), paths[name])
    return paths


@pytest.mark.parametrize("name", PAPER_GAITS)
def test_ideal_motors_reproduce_the_open_loop_velocity(tables, name):
    res = run_closed_loop(tables[name], ROBOT, ideal=True)
    assert res.success, res.message
    assert len(res.switch_times) == 8
    err = np.hypot(*(res.velocity_achieved - res.velocity_ideal))
    assert err <= 0.01 * np.hypot(*res.velocity_ideal)


def test_ideal_motors_track_exactly_at_the_tables_instants(tables):
    """Achieved and setpoint are compared at the same instant: ideal motors have no error."""
    res = run_closed_loop(tables["fig10_Om10_Am15"], ROBOT, ideal=True)
    assert res.t.shape == (res.phi.shape[1],) and res.t[0] == 0.0
    np.testing.assert_array_equal(res.phi, res.phi_ref)  # exact: ideal motors copy the reference
    np.testing.assert_allclose(res.u, res.u_ref, atol=1e-12)
    np.testing.assert_allclose(res.theta_m, res.theta_m_ref, atol=1e-12)
    tr = res.tracking()
    assert tr["motor_L"]["peak_rad"] == 0.0 and tr["arm_R"]["peak_mm"] < 1e-9


def test_swinging_arm_tracks_without_a_one_tick_lag(tables):
    """The unloaded (swinging) arm motor follows its setpoint closely: the error is not the
    w dt (0.17 rad here) a comparison of the state after a tick with the setpoint before it
    would show."""
    res = run_closed_loop(tables["fig8_Om-5"], ROBOT)
    table = setpoints(g.Gait.from_degrees(*PAPER_GAITS["fig8_Om-5"]), ROBOT, strides=4)
    swing = (table.data["claw_L"] == 0) & (res.t > table.sidecar.gait_start_s)
    err = (res.phi[0] - res.phi_ref[0])[swing]
    w_dt = np.gradient(res.phi_ref[0], res.t)[swing] / ROBOT.control_rate
    assert np.mean(w_dt) > 0.1, "the premise: the arm motor turns fast"
    assert abs(np.mean(err)) < 0.05 * np.mean(w_dt)


@pytest.mark.parametrize("name", PAPER_GAITS)
def test_default_motors_stay_within_20_percent(tables, name):
    res = run_closed_loop(tables[name], ROBOT)
    assert res.success, res.message
    err = np.hypot(*(res.velocity_achieved - res.velocity_ideal))
    assert err <= 0.2 * np.hypot(*res.velocity_ideal)
    tr = res.tracking()
    assert tr["arm_L"]["rms_mm"] > 0, "real motors do not track perfectly"
    assert np.max(np.abs(res.voltage)) <= ROBOT.voltage_max + 1e-12


def test_backlash_costs_the_lateral_gait_its_lateral_velocity(tables):
    plain = run_closed_loop(tables["fig10_Om10_Am15"], ROBOT)
    slack = run_closed_loop(tables["fig10_Om10_Am15"], ROBOT, backlash_deg=5.0)
    assert slack.success
    assert slack.velocity_achieved[0] < 0.85 * plain.velocity_achieved[0]
    assert slack.tracking()["sprawl"]["peak_deg"] == pytest.approx(5.0, abs=0.5)


def test_claw_delay_shifts_the_switches(tables):
    base = run_closed_loop(tables["fig8_Om-5"], ROBOT, ideal=True)
    late = run_closed_loop(tables["fig8_Om-5"], ROBOT, ideal=True, claw_delay_s=0.03)
    # the last switch falls after the table's end once delayed
    assert len(late.switch_times) == len(base.switch_times) - 1
    np.testing.assert_allclose(late.switch_times - base.switch_times[:-1], 0.03, atol=1.5e-3)


def test_load_matches_statics_of_a_hanging_body():
    """Hanging at rest straight below the hand, the wall carries the weight m g; the crank
    feels its component along the arm, the sprawl drive its moment about the shoulder."""
    from gaitopt import model
    from gaitopt.model import motor_load as plant_load
    from gaitopt.model.params import param_vector

    R = ROBOT
    p = param_vector(g.Gait.from_degrees(0, 0, 180, 2.0), R)
    for phi_l, thm in ((0.0, R.home_sprawl), (40.0, 0.2), (120.0, -0.05)):
        q = np.array([phi_l, 0.0, thm])
        jets = model.drive_jets()(q, np.zeros(3), np.zeros(3), p, R.home_sprawl, R.N)
        u, r, psi, du_dc = (float(jets[i][0]) for i in (0, 2, 5, 7))
        theta = -np.pi / 2  # COM straight below the hand: an equilibrium at rest
        tau, _ = plant_load()(np.array([theta, 0.0]), 1, q, np.zeros(3), np.zeros(3),
                              np.array(p), R.home_sprawl, R.N, R.Ns)
        tau = np.array(tau).ravel()
        # geometry from section 3, independently: COM, body orientation, shoulder, hand
        com = r * np.array([np.cos(theta), np.sin(theta)])
        thb = theta - psi - thm + np.pi / 2
        rot = np.array([[np.cos(thb), -np.sin(thb)], [np.sin(thb), np.cos(thb)]])
        shoulder = com + rot @ np.array([-R.a * np.cos(R.alpha), R.a * np.sin(R.alpha)])
        arm = -shoulder  # the hand is at the origin
        assert np.hypot(*arm) == pytest.approx(u, abs=1e-12)
        e = arm / u
        f_pin = np.array([0.0, R.m * R.g])
        tension = f_pin @ e
        moment = arm[0] * f_pin[1] - arm[1] * f_pin[0]
        assert float(tau[0]) == pytest.approx(-tension * du_dc / R.N, rel=1e-9, abs=1e-12)
        assert float(tau[1]) == 0.0, "the swinging arm is massless: no load"
        assert float(tau[2]) == pytest.approx((-moment + tension * du_dc) / R.Ns, rel=1e-9,
                                              abs=1e-12)


def _table(tmp_path, edit=None, meta_edit=None, rebind=True):
    """An exported table, edited; with ``rebind`` the sidecar's csv_sha256 and rows are
    made to match the edited table (so the checks behind the binding are reached)."""
    path = tmp_path / "t.csv"
    write_setpoints(setpoints(g.Gait.from_degrees(0, -5, 180, 2.0), ROBOT, strides=1), path)
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    if edit:
        lines = path.read_text().splitlines()
        path.write_text("\n".join(edit(lines)) + "\n")
        if rebind:
            meta.update(csv_sha256=hashlib.sha256(path.read_bytes()).hexdigest(),
                        rows=len(path.read_text().splitlines()) - 1)
    if meta_edit:
        meta_edit(meta)
    side.write_text(json.dumps(meta))
    return path


def _drop_column(lines):
    return [",".join(v for i, v in enumerate(ln.split(",")) if i != 2) for ln in lines]


def _swap_rows(lines):
    lines[10], lines[11] = lines[11], lines[10]
    return lines


def _skip_row(lines):
    return lines[:50] + lines[51:]


def _nan(lines):
    parts = lines[20].split(",")
    parts[3] = "nan"
    lines[20] = ",".join(parts)
    return lines


def _text(lines):
    parts = lines[7].split(",")
    parts[1] = "abc"
    lines[7] = ",".join(parts)
    return lines


BAD = {
    "missing column": (_drop_column, None, "missing column(s) phi_R"),
    "non-monotonic time": (_swap_rows, None, "row 12"),
    "irregular time": (_skip_row, None, "row 51"),
    "nan": (_nan, None, "row 21, field phi_S"),
    "non-numeric": (_text, None, "row 8, column phi_L = 'abc' is not a number"),
    "rate mismatch": (None, lambda m: m.update(rate_hz=500.0), "rate_hz = 500"),
    "other robot": (None, lambda m: m["robot"].update(sha256="0" * 64), "made for robot file"),
}


@pytest.mark.parametrize("edit,meta_edit,needle", BAD.values(), ids=BAD.keys())
def test_bad_table_exits_2_with_one_line(tmp_path, capsys, edit, meta_edit, needle):
    path = _table(tmp_path, edit, meta_edit)
    png = tmp_path / "cl.png"
    code, out, err = run(capsys, "controller", str(path), "--plot", str(png), "--json")
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not png.exists()


def test_table_for_another_robot_file(tmp_path, capsys):
    path = _table(tmp_path)
    other = tmp_path / "other.toml"
    other.write_text(default_robot_path().read_text().replace("kp = 13.0", "kp = 10.0"))
    code, _, err = run(capsys, "controller", str(path), "--robot", str(other))
    assert code == 2 and "made for robot file" in err


@pytest.mark.parametrize("argv,needle", [(["--backlash-deg", "-1"], "backlash"),
                                         (["--claw-delay", "1"], "claw delay")])
def test_bad_options(tmp_path, capsys, argv, needle):
    code, _, err = run(capsys, "controller", str(_table(tmp_path)), *argv)
    assert code == 2 and needle in err


def test_cli_json_and_plot(tables, tmp_path, capsys):
    png = tmp_path / "cl.png"
    code, out, err = run(capsys, "controller", str(tables["fig9_tp1"]), "--json", "--plot",
                         str(png))
    assert code == 0, err
    obj = json.loads(out)
    for key in ("status", "message", "velocity_ideal", "velocity_achieved", "tracking",
                "peak_voltage_V", "peak_current_A"):
        assert key in obj
    for m in "LRS":
        assert {"rms_rad", "peak_rad"} <= set(obj["tracking"][f"motor_{m}"])
    assert {"rms_mm", "peak_mm"} <= set(obj["tracking"]["arm_L"])
    assert {"rms_deg", "peak_deg"} <= set(obj["tracking"]["sprawl"])
    assert png.read_bytes()[:4] == b"\x89PNG"
