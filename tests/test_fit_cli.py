"""The ``gaitopt fit`` command: output contract, the calibrated robot file, bad input."""

from __future__ import annotations

import contextlib
import io
import json
import math
from pathlib import Path

import fit_data as fd
import numpy as np
import pytest
from cli_run import run

from gaitopt.cli.app import main
from gaitopt.core.gait import Gait
from gaitopt.core.robot import SCHEMA, load_robot
from gaitopt.sim.sinusoid import simulate, steady_velocity

GAIT_ARGS = ["--Am", "0", "--Om", "-5", "--phim", "180", "--tp", "2"]
JSON_KEYS = {"status", "message", "params", "stderr", "correlation", "rms_residual_m",
             "identifiable", "runs", "solve_time_s"}
RUN_KEYS = {"file", "time_offset_s", "origin_m", "rms_residual_m", "samples"}


@pytest.fixture(scope="module")
def data(tmp_path_factory):
    """A folder with two recordings (tp 2 s and 1 s) and a runs file naming them."""
    d = tmp_path_factory.mktemp("fitcli")
    t, xy = fd.recording((0, -5, 180, 2.0), 8)
    fd.write_csv(d / "climb.csv", t, xy)
    t, xy = fd.recording((0, -5, 180, 1.0), 8, offset=0.7, seed=4)
    (d / "videos").mkdir()
    fd.write_csv(d / "videos" / "fast.csv", t, xy)
    (d / "runs.toml").write_text(
        '[[run]]\nfile = "climb.csv"\nAm = 0\nOm = -5\nphim = 180\ntp = 2\n\n'
        '[[run]]\nfile = "videos/fast.csv"\nAm = 0\nOm = -5\nphim = 180\ntp = 1.0\n'
        'theta_b0 = 0\n')
    return d


@pytest.fixture(scope="module")
def fitted(data, tmp_path_factory):
    """`gaitopt fit climb.csv ... --json -o fitted.toml --plot fit.png`, run once."""
    out = tmp_path_factory.mktemp("fitout")
    so, se = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(so), contextlib.redirect_stderr(se):
        code = main(["fit", str(data / "climb.csv"), *GAIT_ARGS, "--json",
                     "-o", str(out / "fitted.toml"), "--plot", str(out / "fit.png")])
    return code, json.loads(so.getvalue()), se.getvalue(), out


def test_json_contract(fitted, data):
    code, obj, err, _ = fitted
    assert code == 0, err
    assert set(obj) == JSON_KEYS
    assert obj["status"] == "success" and obj["identifiable"] is True
    assert list(obj["params"]) == ["F", "C"] and list(obj["stderr"]) == ["F", "C"]
    corr = np.array(obj["correlation"])
    # symmetric and on [-1, 1]; the tolerance is a few ulp: the covariance is a matrix
    # product whose two triangles may round differently with another BLAS kernel
    assert corr.shape == (2, 2) and np.allclose(np.diag(corr), 1)
    assert abs(corr[0, 1] - corr[1, 0]) < 1e-12 and abs(corr[0, 1]) <= 1
    assert len(obj["runs"]) == 1 and set(obj["runs"][0]) == RUN_KEYS
    r = obj["runs"][0]
    assert r["file"] == str(data / "climb.csv") and r["samples"] == 278
    assert abs(r["time_offset_s"] - fd.OFFSET) < 1 / fd.RATE
    assert math.dist(r["origin_m"], fd.ORIGIN) < 0.005
    for name in ("F", "C"):
        true = getattr(fd, f"TRUE_{name}")
        assert abs(obj["params"][name] - true) < min(0.1 * true, 3 * obj["stderr"][name])
    assert 0 < obj["solve_time_s"] < 60


def test_robot_file_is_complete_with_provenance(fitted, data):
    code, obj, _, out = fitted
    path = out / "fitted.toml"
    text = path.read_text()
    rob = load_robot(path)
    assert rob.F == obj["params"]["F"] and rob.C == obj["params"]["C"]  # exact round trip
    base = load_robot()
    for keys in SCHEMA.values():
        for key, (attr, *_rest) in keys.items():
            assert f"\n{key} = " in text, key
            if attr not in ("F", "C"):
                assert getattr(rob, attr) == pytest.approx(getattr(base, attr), rel=1e-14), attr
    import hashlib
    sha = hashlib.sha256((data / "climb.csv").read_bytes()).hexdigest()
    assert sha in text and "RMS residual" in text and "standard error" in text
    assert "FITTED" in text and "written by gaitopt fit" in text


def test_plot_is_written(fitted):
    assert (fitted[3] / "fit.png").read_bytes()[:4] == b"\x89PNG"


def test_fitted_robot_round_trips_through_simulate_and_optimize(fitted, capsys):
    _, obj, _, out = fitted
    path = str(out / "fitted.toml")
    rob = load_robot(path)
    code, stdout, err = run(capsys, "simulate", "--robot", path, "--json")
    assert code == 0, err
    sim = json.loads(stdout)
    assert sim["robot"]["F"] == obj["params"]["F"] and sim["robot"]["C"] == obj["params"]["C"]
    ref = simulate(Gait.from_degrees(0, -5, 180, 2), rob)
    assert np.allclose(sim["velocity"], ref.velocity, atol=1e-12)
    default = simulate(Gait.from_degrees(0, -5, 180, 2), load_robot())
    assert abs(ref.velocity[1] - default.velocity[1]) > 1e-3  # the calibration matters
    code, stdout, err = run(capsys, "optimize", "--robot", path, "--json", "--starts", "2")
    assert code == 0, err
    opt = json.loads(stdout)
    g = opt["gait"]
    steps = opt["verified"]["steps"]
    check = simulate(Gait.from_degrees(g["Am"], g["Om"], g["phim"], g["tp"]), rob, steps=steps)
    half = (steps // 2) & ~1  # the optimiser's verification: the run's second half
    v, _ = steady_velocity(check.footholds[half - 2:], g["tp"])
    assert np.allclose(opt["verified"]["velocity"], v, atol=1e-7)


def test_refuses_to_overwrite_without_force(fitted, data, capsys):
    path = fitted[3] / "fitted.toml"
    before = path.read_bytes()
    code, out, err = run(capsys, "fit", str(data / "climb.csv"), *GAIT_ARGS, "-o", str(path))
    assert code == 2 and out == "" and "--force" in err and len(err.strip().splitlines()) == 1
    assert path.read_bytes() == before
    code, out, err = run(capsys, "fit", str(data / "climb.csv"), *GAIT_ARGS, "-o", str(path),
                         "--force", "--time-offset", str(fd.OFFSET))
    assert code == 0, err
    assert load_robot(path).F != load_robot().F and "wrote" in out


def test_runs_file_with_two_tp(data, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)  # the run files are relative to the TOML, not to the cwd
    code, out, err = run(capsys, "fit", "--runs", str(data / "runs.toml"), "--json")
    assert code == 0, err
    obj = json.loads(out)
    assert [Path(r["file"]).name for r in obj["runs"]] == ["climb.csv", "fast.csv"]
    assert abs(obj["runs"][1]["time_offset_s"] - 0.7) < 1 / fd.RATE
    single = json.loads(run(capsys, "fit", str(data / "climb.csv"), *GAIT_ARGS, "--json")[1])
    for name in ("F", "C"):
        assert obj["stderr"][name] < single["stderr"][name]


def test_text_summary_and_lateral(data, capsys):
    code, out, err = run(capsys, "fit", str(data / "climb.csv"), *GAIT_ARGS, "--method",
                         "lateral", "--origin", *map(str, fd.ORIGIN))
    assert code == 0, err
    assert "lateral" in out and "RMS residual" in out and "x only" in out
    assert "correlation F-C" in out and "identifiable: yes" in out
    assert f"origin ({fd.ORIGIN[0]:.4f}, {fd.ORIGIN[1]:.4f}) m" in out  # as given


def test_not_identifiable_warns(data, capsys):
    code, out, err = run(capsys, "fit", str(data / "climb.csv"), *GAIT_ARGS, "--params",
                         "F,C,m", "--json")
    assert code == 0
    obj = json.loads(out)
    assert obj["identifiable"] is False and obj["stderr"]["m"] is None  # inf -> null
    assert "warning" in err and "not separately determined" in err


def test_failed_fit_exits_1_and_writes_nothing(data, capsys, tmp_path):
    out_toml, png = tmp_path / "f.toml", tmp_path / "f.png"
    code, out, err = run(capsys, "fit", str(data / "climb.csv"), *GAIT_ARGS, "--max-iter", "1",
                         "--starts", "1", "--json", "-o", str(out_toml), "--plot", str(png))
    assert code == 1
    obj = json.loads(out)
    assert obj["status"] == "failed" and "maximum number of iterations" in obj["message"]
    assert "maximum number of iterations" in err
    assert not out_toml.exists() and not png.exists()


def _csv(tmp_path: Path, text: str) -> str:
    p = tmp_path / "bad.csv"
    p.write_text(text)
    return str(p)


def _good_rows(n: int = 200, dt: float = 1 / 30) -> str:
    return "".join(f"{i * dt:.6f},{0.01 * math.sin(i / 5):.6f},{0.001 * i:.6f}\n"
                   for i in range(n))


BAD_CSV = {
    "missing column": ("t,x\n0,0\n", "row 1: missing column(s) y"),
    "nan cell": ("t,x,y\n" + _good_rows(5) + "0.2,nan,0\n" + _good_rows(3), "row 7: x = nan"),
    "inf cell": ("t,x,y\n" + _good_rows(3) + "0.1,0,inf\n", "row 5: y = inf"),
    "text cell": ("t,x,y\n0,0,0\n0.1,abc,0\n", "row 3: x = 'abc' is not a number"),
    "short row": ("t,x,y\n0,0,0\n0.1,0\n", "row 3"),
    "time not increasing": ("t,x,y\n0,0,0\n0.1,0,0\n0.1,0,0\n" + _good_rows(3),
                            "row 4: t = 0.1 s is not after"),
    "less than two strides": ("t,x,y\n" + _good_rows(100), "less than two strides"),
    "empty": ("", "empty file"),
}


@pytest.mark.parametrize("text,needle", BAD_CSV.values(), ids=BAD_CSV.keys())
def test_bad_recording_exits_2_naming_file_and_row(capsys, tmp_path, text, needle):
    path = _csv(tmp_path, text)
    code, out, err = run(capsys, "fit", path, *GAIT_ARGS, "-o", str(tmp_path / "o.toml"))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err and path in err, err
    assert not (tmp_path / "o.toml").exists()


def test_comments_and_extra_columns_are_accepted(tmp_path):
    from gaitopt.fit import read_recording

    p = tmp_path / "c.csv"
    p.write_text("# tracker export\nframe,t,x,y\n1,0.0,0.1,0.2\n2,0.1,0.1,0.3\n\n3,0.2,0.2,0.2\n")
    rec = read_recording(p)
    assert rec.t.tolist() == [0.0, 0.1, 0.2] and rec.xy[1].tolist() == [0.1, 0.3]
    assert rec.rows.tolist() == [3, 4, 6]


def _runs(tmp_path: Path, body: str) -> str:
    p = tmp_path / f"runs{len(list(tmp_path.glob('runs*.toml')))}.toml"
    p.write_text(body)
    return str(p)


def test_bad_arguments_exit_2(data, capsys, tmp_path):
    climb = str(data / "climb.csv")
    cases = [
        ([climb, *GAIT_ARGS, "--params", "F,Cd"], "unknown parameter 'Cd'; valid"),
        ([climb, "--Am", "0", "--Om", "-5"], "missing --phim (deg), --tp (s)"),
        ([climb, "--Am", "10", "--Om", "0", "--phim", "180", "--tp", "2"],
         "outside the robot's"),
        ([climb, *GAIT_ARGS[:-1], "9"], "tp = 9 s is outside"),
        ([climb, *GAIT_ARGS, "--time-offset", "8"], "less than two strides"),
        ([], "give a recording"),
        (["--runs", _runs(tmp_path, '[[run]]\nfile = "none.csv"\nAm = 0\nOm = -5\nphim = 180\n'
                          'tp = 2\n')], "none.csv' cannot be read"),
        (["--runs", _runs(tmp_path, '[[run]]\nfile = "x.csv"\nAm = 0\nOm = -5\nphim = 180\n')],
         "run 1: missing key tp"),
        (["--runs", _runs(tmp_path, '[[run]]\nfile = "x.csv"\nAm = 0\nOm = -5\nphim = 180\n'
                          'tp = 2\nspeed = 3\n')], "unknown key 'speed'"),
        (["--runs", str(data / "runs.toml"), "--tp", "2"], "runs file"),
        ([climb, *GAIT_ARGS, "--starts", "0"], "--starts"),
        ([climb, *GAIT_ARGS, "--plot", str(tmp_path / "x.jpg")], "--plot"),
    ]
    for argv, needle in cases:
        code, out, err = run(capsys, "fit", *argv)
        assert code == 2 and out == "", (argv, err)
        assert len(err.strip().splitlines()) == 1 and needle in err, (argv, err)
    code, _, err = run(capsys, "fit", climb, *GAIT_ARGS, "--params", "speed")
    assert "m, Rg, a, alpha_deg, ln, l1, l2, g, F, C, eps" in err
