"""Motor setpoint export: round trip through the drive, encoder counts, claws, ramp, files."""

from __future__ import annotations

import csv
import json
import math

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt import model
from gaitopt.export import SetpointTable, setpoints, write_setpoints
from gaitopt.model.params import param_vector

ROBOT = g.load_robot()
# The last one (the optimiser's fastest gait to the right) has a period that is not a whole
# number of ticks: the table's end must still reach its last switch.
GAITS = [(0, -5, 180, 2.0), (10, 5, 180, 1.5), (15, 10, 180, 2.0), (20, 15, 120, 2.0),
         (10.63, 14.27, 180.3, 0.8591)]


def read_csv(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    return {k: np.array([float(r[k]) for r in rows]) for k in rows[0]}


@pytest.fixture(scope="module", params=GAITS, ids=lambda gd: "Am{}_Om{}_phim{}_tp{}".format(*gd))
def exported(request, tmp_path_factory):
    gait = g.Gait.from_degrees(*request.param)
    path = tmp_path_factory.mktemp("export") / "table.csv"
    # the table's format for any gait: some of these exceed the assumed hardware limits
    write_setpoints(setpoints(gait, ROBOT, strides=3, check_hardware=False), path)
    return gait, read_csv(path), json.loads(path.with_suffix(".json").read_text())


def test_motor_angles_reproduce_arm_motion_through_the_drive(exported):
    gait, d, _ = exported
    R = ROBOT
    thm = R.home_sprawl + d["phi_S"] / R.Ns  # theta_m - theta_m_home = phi_S / Ns
    np.testing.assert_allclose(thm, d["theta_m"], atol=1e-9, rtol=0)
    for col, phi, home in (("u_L", d["phi_L"], 0.0), ("u_R", d["phi_R"], math.pi)):
        c = phi / R.N - (thm - R.home_sprawl) + home  # eq. 14 with the home calibration
        u = R.ln + R.l1 * np.cos(c) + np.sqrt(R.l2**2 - R.l1**2 * np.sin(c) ** 2)
        np.testing.assert_allclose(u, d[col], atol=1e-9, rtol=0)


def test_gait_part_is_the_models_prescribed_motion(exported):
    gait, d, meta = exported
    on = d["s"] >= 0
    s = d["s"][on][::37]
    k = model.kinematics()(t=s[None, :], p=param_vector(gait, ROBOT))
    np.testing.assert_allclose(d["u_L"][on][::37], np.array(k["uL"]).ravel(), atol=1e-9)
    np.testing.assert_allclose(d["u_R"][on][::37], np.array(k["uR"]).ravel(), atol=1e-9)
    np.testing.assert_allclose(d["theta_m"][on][::37], np.array(k["thm"]).ravel(), atol=1e-9)
    assert d["t"][on][0] == pytest.approx(meta["gait_start_s"], abs=1e-9)
    # the table ends at the last switch, or within the tick after it
    over = d["t"][-1] - meta["gait_start_s"] - 3 * gait.tp
    assert -1e-9 <= over < 1 / meta["rate_hz"]


def test_encoder_counts_match_angles(exported):
    _, d, meta = exported
    cpr = meta["counts_per_rev"] / (2 * math.pi)
    assert meta["counts_per_rev"] == 4 * ROBOT.encoder_ppr
    for m in "LRS":
        assert np.all(np.abs(d[f"enc_{m}"] - d[f"phi_{m}"] * cpr) <= 0.5 + 1e-6)
        assert np.all(d[f"enc_{m}"] == np.round(d[f"enc_{m}"]))


def test_claws_switch_once_per_step_and_never_both_open(exported):
    gait, d, meta = exported
    both_open = (d["claw_L"] == 0) & (d["claw_R"] == 0)
    assert not both_open.any()
    assert d["claw_L"][0] == 1 and d["claw_R"][0] == 0, "the left hand holds at the start"
    t0, half = meta["gait_start_s"], gait.tp / 2
    for claw in ("claw_L", "claw_R"):
        changes = d["t"][1:][np.diff(d[claw]) != 0]
        step = np.floor((changes - t0 + 1e-9) / half).astype(int)
        # each hand closes at one switch and opens at the next: 6 steps -> one change per step
        assert len(changes) == len(set(step)), "at most one change of a claw per step"
    closes = d["t"][1:][(np.diff(d["claw_L"]) + np.diff(d["claw_R"])) > 0]
    np.testing.assert_allclose(closes, t0 + half * np.arange(1, 7), atol=1.5e-3)


def test_table_starts_at_rest_at_home_and_ramps_smoothly(exported):
    gait, d, meta = exported
    dt = 1 / meta["rate_hz"]
    for m in "LRS":
        phi = d[f"phi_{m}"]
        assert phi[0] == 0.0 and abs(phi[1]) < 1e-4, "at rest at home"
        w = np.diff(phi) / dt
        lim = ROBOT.arm_motor_speed_max if m != "S" else ROBOT.sprawl_motor_speed_max
        assert np.max(np.abs(w)) <= lim * 1.001
        acc = np.diff(w) / dt
        # no jumps in speed anywhere (ramp, its joins, the gait): bounded acceleration
        assert np.max(np.abs(acc)) < 5 * np.percentile(np.abs(acc), 99.9) + 1e3
    ramp = meta["ramp"]
    assert ramp["total_s"] == pytest.approx(ramp["position_s"] + ramp["spin_up_s"])
    assert ramp["total_s"] == pytest.approx(meta["gait_start_s"])


def test_sidecar_describes_the_table(exported):
    gait, d, meta = exported
    assert meta["gait"] == pytest.approx({"kind": "sinusoid", **gait.degrees()})
    assert meta["robot"]["sha256"] == ROBOT.sha256
    assert meta["rate_hz"] == 1000.0 and meta["rows"] == len(d["t"])
    assert set(meta["columns"]) >= set(d)
    assert meta["gaitopt_version"] == g.__version__
    w = 2 * math.pi / gait.tp
    assert meta["peak_motor_speed_rpm"]["arm"] == pytest.approx(ROBOT.N * w * 60 / (2 * math.pi))


def test_cli_export_and_no_overwrite(tmp_path, capsys):
    out = tmp_path / "gait.csv"
    args = ["export", "--Am", "0", "--Om", "-5", "--tp", "2", "--strides", "2", "-o", str(out)]
    code, stdout, err = run(capsys, *args)
    assert code == 0, err
    assert "ramp" in stdout and out.exists() and out.with_suffix(".json").exists()
    before = out.read_bytes()
    code, _, err = run(capsys, *args[:-2], "--tp", "1.0", "-o", str(out))
    assert code == 2 and "--force" in err and out.read_bytes() == before
    code, _, _ = run(capsys, *args[:-2], "--tp", "1.0", "-o", str(out), "--force")
    assert code == 0 and out.read_bytes() != before


def test_cli_refuses_gait_beyond_motor_limits(tmp_path, capsys):
    out = tmp_path / "fast.csv"
    code, stdout, err = run(capsys, "export", "--tp", "0.3", "-o", str(out))
    assert code == 2 and stdout == "" and len(err.strip().splitlines()) == 1
    assert "arm_motor_speed_max_rpm" in err and "rpm" in err
    code, _, err = run(capsys, "export", "--Am", "20", "--Om", "15", "--tp", "0.8",
                       "-o", str(out))
    assert code == 2 and "sprawl_motor_speed_max_rpm" in err
    assert not out.exists() and not out.with_suffix(".json").exists()


@pytest.mark.parametrize("argv,needle", [
    (["--strides", "0"], "strides"), (["--rate", "nan"], "rate"), (["--claw-overlap", "5"],
                                                                   "overlap"),
    (["--Om", "40"], "sprawl"), (["--tp", "-1"], "tp")])
def test_cli_export_bad_input(tmp_path, capsys, argv, needle):
    out = tmp_path / "x.csv"
    code, stdout, err = run(capsys, "export", *argv, "-o", str(out))
    assert code == 2 and stdout == "" and needle in err and len(err.strip().splitlines()) == 1
    assert not out.exists()


def test_interrupted_write_leaves_no_file(tmp_path, monkeypatch):
    gait = g.Gait.from_degrees(0, -5, 180, 2)
    table = setpoints(gait, ROBOT, strides=1)
    out = tmp_path / "t.csv"

    def boom(self):
        raise KeyboardInterrupt

    monkeypatch.setattr(SetpointTable, "csv_text", boom)
    with pytest.raises(KeyboardInterrupt):
        write_setpoints(table, out)
    assert list(tmp_path.iterdir()) == [], "no partial or temporary file survives"


def test_optimize_export(tmp_path, capsys):
    out = tmp_path / "opt.csv"
    code, stdout, err = run(capsys, "optimize", "--heading", "60", "--starts", "2",
                            "--export", str(out), "--strides", "2", "--json")
    assert code == 0, err
    obj = json.loads(stdout)
    meta = json.loads(out.with_suffix(".json").read_text())
    assert meta["gait"] == pytest.approx(obj["gait"]) and "wrote" in obj["export"]
