"""The ``gaitopt simulate`` command: output contract and bad input."""

from __future__ import annotations

import csv
import json
import math
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
from cli_run import run

from gaitopt.core.robot import default_robot_path


def test_default_json_contract(capsys):
    code, out, err = run(capsys, "simulate", "--json")
    assert code == 0, err
    lines = out.strip().splitlines()
    assert len(lines) == 1, "--json must print exactly one JSON object"
    obj = json.loads(lines[0])
    assert obj["gait"] == {"kind": "sinusoid", "Am": 0.0, "Om": -5.0, "phim": 180.0, "tp": 2.0}
    assert obj["steps"] == 8
    fh = np.array(obj["footholds"])
    assert fh.shape == (9, 2)
    assert fh[0].tolist() == [0.0, 0.0], "the left hand starts at the origin"
    # velocity = (footholds[-1] - footholds[2]) / ((steps - 2) tp / 2): the spec's definition
    v = (fh[-1] - fh[2]) / ((8 - 2) * 2.0 / 2)
    assert np.allclose(obj["velocity"], v, atol=1e-12)
    assert obj["speed"] == pytest.approx(math.hypot(*v))
    assert obj["heading_deg"] == pytest.approx(math.degrees(math.atan2(v[1], v[0])))
    assert obj["velocity"][1] > 0.03, "the paper's default gait climbs"
    assert abs(obj["heading_deg"] - 90) < 1.0, "Am = 0 climbs straight up"


def test_few_steps_uses_all_and_says_so(capsys):
    code, out, _ = run(capsys, "simulate", "--steps", "2", "--json")
    obj = json.loads(out)
    fh = np.array(obj["footholds"])
    assert code == 0 and fh.shape == (3, 2)
    assert np.allclose(obj["velocity"], (fh[-1] - fh[0]) / (2 * 2.0 / 2))
    assert "fewer than 4 steps" in obj["message"]
    code, out, _ = run(capsys, "simulate", "--steps", "3")
    assert "fewer than 4 steps" in out


def test_human_summary_has_stride_table(capsys):
    code, out, _ = run(capsys, "simulate", "--tp", "1.5", "--steps", "6")
    assert code == 0
    assert "heading" in out and "m/s" in out
    rows = [ln for ln in out.splitlines() if ln.strip()[:1].isdigit()]
    assert len(rows) == 3, "one table row per whole stride"


def test_options_change_the_result(capsys):
    base = json.loads(run(capsys, "simulate", "--json")[1])
    for extra in (["--F", "10"], ["--C", "30"], ["--theta-b0", "20"], ["--Om", "5"],
                  ["--method", "cvodes"]):
        other = json.loads(run(capsys, "simulate", "--json", *extra)[1])
        assert other["footholds"] != base["footholds"], extra
    # theta_b0 only changes the transient: the steady velocity is the same gait (finding v)
    tilted = json.loads(run(capsys, "simulate", "--json", "--theta-b0", "20", "--steps", "10")[1])
    upright = json.loads(run(capsys, "simulate", "--json", "--steps", "10")[1])
    assert np.allclose(tilted["velocity"], upright["velocity"], atol=2e-4)


def test_plot_and_csv_files(tmp_path, capsys):
    png, table = tmp_path / "climb.png", tmp_path / "climb.csv"
    code, out, err = run(capsys, "simulate", "--Am", "10", "--Om", "5", "--steps", "4",
                         "--plot", str(png), "--csv", str(table), "--json")
    assert code == 0, err
    assert png.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n" and png.stat().st_size > 10_000
    with table.open() as f:
        rows = list(csv.DictReader(f))
    assert len(rows) == 4 * 21
    assert {"t_s", "hand", "com_x_m", "com_y_m", "theta_b_rad", "u_L_m"} <= set(rows[0])
    # the COM is r away from the attached foothold, r from eq. (1) with the recorded u, theta_m
    from gaitopt.core.robot import load_robot
    rob = load_robot()
    for row in rows[::7]:
        u = float(row["u_L_m"] if row["hand"] == "L" else row["u_R_m"])
        thm = float(row["theta_m_rad"])
        r = math.sqrt(rob.a**2 + u**2 + 2 * rob.a * u * math.sin(thm + rob.alpha))
        d = math.hypot(float(row["com_x_m"]) - float(row["foothold_x_m"]),
                       float(row["com_y_m"]) - float(row["foothold_y_m"]))
        assert d == pytest.approx(r, abs=1e-9)
    obj = json.loads(out)
    assert float(rows[-1]["foothold_y_m"]) == pytest.approx(obj["footholds"][-2][1])


def _robot_file(tmp_path: Path, old: str, new: str) -> str:
    text = default_robot_path().read_text()
    assert old in text
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(old, new, 1))
    return str(path)


BAD = {
    "tp zero": (["--tp", "0"], "tp"),
    "tp negative": (["--tp", "-1"], "tp"),
    "tp nan": (["--tp", "nan"], "tp"),
    "Am inf": (["--Am", "inf"], "Am"),
    "Am negative": (["--Am", "-3"], "Am"),
    "steps zero": (["--steps", "0"], "steps"),
    "steps not int": (["--steps", "2.5"], "steps"),
    "degenerate sprawl": (["--Om", "30", "--Am", "10"], "sprawl"),
    "F negative": (["--F", "-1"], "F"),
    "C nan": (["--C", "nan"], "C"),
    "theta_b0 out of range": (["--theta-b0", "95"], "theta-b0"),
    "theta_b0 nan": (["--theta-b0", "nan"], "theta-b0"),
    "missing robot file": (["--robot", "/nonexistent/robot.toml"], "robot file"),
    "unknown method": (["--method", "euler"], "method"),
    "unknown option": (["--speed", "3"], "--speed"),
}


@pytest.mark.parametrize("argv,needle", BAD.values(), ids=BAD.keys())
def test_bad_input_exits_2_with_one_line(tmp_path, capsys, argv, needle):
    png = tmp_path / "out.png"
    code, out, err = run(capsys, "simulate", *argv, "--plot", str(png))
    assert code == 2
    lines = err.strip().splitlines()
    assert len(lines) == 1, err
    assert needle in lines[0]
    assert "Traceback" not in err and out == ""
    assert not png.exists(), "nothing is written on bad input"


ROBOT_BAD = {
    "negative mass": ("m = 5.0 ", "m = -5.0 ", "body.m"),
    "l2 <= l1": ("l2 = 0.105", "l2 = 0.05", "l2"),
    "unknown key": ("Rg = 0.11547", "Rg = 0.11547\nmass = 5", "unknown key body.mass"),
    "missing key": ("Rg = 0.11547", "", "missing key body.Rg"),
    "not a number": ("g = 9.81", 'g = "9.81"', "environment.g"),
    "bad toml": ("[arm]", "[arm", "TOML"),
}


@pytest.mark.parametrize("old,new,needle", ROBOT_BAD.values(), ids=ROBOT_BAD.keys())
def test_bad_robot_file_exits_2(tmp_path, capsys, old, new, needle):
    path = _robot_file(tmp_path, old, new)
    code, out, err = run(capsys, "simulate", "--robot", path, "--csv", str(tmp_path / "x.csv"))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "x.csv").exists()


def test_integrator_failure_exits_1_with_message(capsys, tmp_path):
    # A viscous damping of 1e6 N s/m makes the stance ODE far too stiff for fixed-step RK4.
    png = tmp_path / "x.png"
    code, out, err = run(capsys, "simulate", "--C", "1e6", "--json", "--plot", str(png))
    assert code == 1
    obj = json.loads(out)
    assert obj["status"] == "failed" and "step 1" in obj["message"]
    assert obj["velocity"] == [None, None]
    assert "Traceback" not in err and "diverged" in err
    assert not png.exists()
    # CVODES (implicit BDF) copes with the same stiff setting
    code, out, _ = run(capsys, "simulate", "--C", "1e6", "--json", "--method", "cvodes",
                       "--steps", "2")
    assert code == 0 and json.loads(out)["status"] == "success"


def test_console_script_no_traceback():
    """The installed entry point behaves like main(): exit 2, one line, no traceback."""
    proc = subprocess.run([sys.executable, "-m", "gaitopt.cli", "simulate", "--tp", "-2"],
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 2
    assert proc.stderr.strip().count("\n") == 0 and "tp" in proc.stderr
    assert "Traceback" not in proc.stderr


def test_output_into_a_closed_pipe_is_not_a_traceback():
    """`gaitopt simulate | head -1`: the reader quits early; no traceback, exit 141 (SIGPIPE)."""
    # the child waits for a byte on stdin, sent once its stdout is closed: no race on time
    proc = subprocess.Popen([sys.executable, "-c", "import sys; sys.stdin.read(1); from "
                             "gaitopt.cli import main; raise SystemExit(main(['simulate']))"],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE)
    assert proc.stdin is not None and proc.stdout is not None and proc.stderr is not None
    proc.stdout.close()  # the reader is gone before the summary is printed
    proc.stdin.write(b"go")
    proc.stdin.close()
    err = proc.stderr.read()
    proc.wait(timeout=120)
    assert "Traceback" not in err.decode(), err.decode()
    assert proc.returncode == 141


def test_console_script_runs_blas_on_one_thread_unless_told(monkeypatch):
    """The console script sets the BLAS thread counts to 1 before numpy loads, keeping a
    value the user set (OpenBLAS commits ~32 MB per thread at import, one per core)."""
    import gaitopt.cli as cli

    monkeypatch.delenv("OPENBLAS_NUM_THREADS", raising=False)
    monkeypatch.setenv("MKL_NUM_THREADS", "4")
    monkeypatch.delenv("OMP_NUM_THREADS", raising=False)
    cli.single_threaded_blas()
    assert os.environ["OPENBLAS_NUM_THREADS"] == "1" and os.environ["OMP_NUM_THREADS"] == "1"
    assert os.environ["MKL_NUM_THREADS"] == "4"
