"""Parameter sweeps (gaitopt.sweep): rows against single simulations, failures, resume, dask,
the command line and the paper's findings (model.md section 8) on sweep data."""

from __future__ import annotations

import csv
import importlib.util
import io
import itertools
import math
import os
import sys

import numpy as np
import pytest
from cli_run import run

import gaitopt
from gaitopt import sweep as sw
from gaitopt.core.errors import InputError
from gaitopt.sweep import run as sweep_run

ROBOT = gaitopt.load_robot()


def simulate_point(Am=0.0, Om=-5.0, phim=180.0, tp=2.0, F=ROBOT.F, C=ROBOT.C, theta_b0=0.0,
                   steps=8):
    """One gaitopt.simulate call for a sweep point (deg, s, N, N s/m)."""
    gait = gaitopt.Gait.from_degrees(Am, Om, phim, tp)
    return gaitopt.simulate(gait, ROBOT.replace(F=F, C=C), steps=steps,
                            theta_b0=math.radians(theta_b0))


def read_rows(text: str) -> list[dict[str, str]]:
    return list(csv.DictReader(io.StringIO(text)))


def run_cli(monkeypatch, capsys, *argv: str) -> tuple[int, str, str]:
    return run(capsys, *argv)


# ------------------------------------------------------------------ values
@pytest.mark.parametrize("text, expected", [
    ("1,2,3", [1, 2, 3]),
    (" 4 ", [4]),
    ("0:1:0.25", [0, 0.25, 0.5, 0.75, 1]),
    ("2:1:-0.5", [2, 1.5, 1]),
    ("-5:15:5", [-5, 0, 5, 10, 15]),
    ("0:0.95:0.1", [i / 10 for i in range(10)]),  # stop not on the grid: left out
    ("0:1:0.1", [i / 10 for i in range(11)]),  # decimal steps: 0.3, not 0.30000000000000004
    ("1e-3:3e-3:1e-3", [0.001, 0.002, 0.003]),
])
def test_parse_values(text, expected):
    got = sw.parse_values(text, "Om")
    assert got.tolist() == expected  # exact: each value is the decimal one, correctly rounded


@pytest.mark.parametrize("text, fragment", [
    ("1:2", "start:stop:step"), ("1:5:0", "non-zero"), ("5:1:1", "sign"), ("nan", "finite"),
    ("1,inf", "finite"), ("1,,2", "empty"), ("abc", "not a number"), ("", "empty"),
    ("0:1e9:1e-3", "at most"),
])
def test_parse_values_rejects(text, fragment):
    with pytest.raises(InputError, match=fragment) as info:
        sw.parse_values(text, "tp")
    assert "tp" in str(info.value) and "\n" not in str(info.value)


def test_grid_order_is_the_product_with_the_last_parameter_fastest():
    res = sw.sweep({"Om": [-5, 5], "tp": [1, 2], "theta_b0": [0, 20]})
    ins = res.inputs
    got = list(zip(ins["Om"], ins["tp"], ins["theta_b0"]))
    assert got == list(itertools.product([-5, 5], [1, 2], [0, 20]))
    assert set(ins["Am"]) == {0} and set(ins["phim"]) == {180}
    assert set(ins["F"]) == {ROBOT.F} and set(ins["C"]) == {ROBOT.C}


# ------------------------------------------------------------------ rows = single simulations
def test_rows_equal_single_simulations():
    grid: dict[str, list[float]] = {"Am": [0, 10], "Om": [-5, 5], "tp": [1, 1.5],
                                    "F": [2.5, 6], "C": [17.5, 40], "theta_b0": [0, -20]}
    res = sw.sweep(grid, chunk_size=7, threads=2)  # chunks that do not divide the grid
    rows = read_rows(res.to_csv())
    assert len(rows) == len(res) == 64
    for pt, row in zip(itertools.product(*grid.values()), rows):
        kw = dict(zip(grid, pt))
        ref = simulate_point(**kw)
        assert ref.success, ref.message
        assert [float(row[c]) for c in ("Am_deg", "Om_deg", "tp_s", "F_N", "C_Ns_per_m",
                                        "theta_b0_deg")] == list(pt)
        assert row["success"] == "true" and row["reason"] == ""
        v = [float(row["vx_m_s"]), float(row["vy_m_s"])]
        np.testing.assert_allclose(v, ref.velocity, rtol=1e-12, atol=1e-15)
        assert float(row["speed_m_s"]) == pytest.approx(ref.speed, rel=1e-12)
        assert float(row["heading_deg"]) == pytest.approx(ref.heading_deg, rel=1e-12, abs=1e-12)


def test_other_step_counts_and_serial_evaluation():
    grid = {"Om": [-5, 0], "tp": [1, 2]}
    for steps in (3, 10):
        res = sw.sweep(grid, steps=steps, threads=1)
        for i, (om, tp) in enumerate(itertools.product([-5, 0], [1, 2])):
            ref = simulate_point(Om=om, tp=tp, steps=steps)
            np.testing.assert_allclose(res.velocity[i], ref.velocity, rtol=1e-12, atol=1e-15)


def test_failed_points_are_rows_with_their_reason():
    # Om 40: the sprawl range leaves the arm geometry; tp 4 s with C = 1000 N s/m: RK4 diverges
    grid: dict[str, list[float]] = {"Om": [-5, 40], "tp": [2, 4], "C": [17.5, 1000]}
    res = sw.sweep(grid)
    rows = read_rows(res.to_csv())
    assert len(rows) == 8
    n_failed = 0
    for (om, tp, c), row, ok, reason, v in zip(itertools.product(*grid.values()), rows,
                                                res.ok, res.reason, res.velocity):
        gait = gaitopt.Gait.from_degrees(0, om, 180, tp)
        try:
            ref = gaitopt.simulate(gait, ROBOT.replace(C=c))
            expect_ok, expect_reason = ref.success, "" if ref.success else ref.message
        except InputError as exc:
            expect_ok, expect_reason = False, str(exc)
        assert (row["success"] == "true") == expect_ok == ok
        assert row["reason"] == reason == expect_reason
        if not expect_ok:
            n_failed += 1
            assert row["vx_m_s"] == row["speed_m_s"] == "" and np.isnan(v).all()
        else:
            np.testing.assert_allclose(v, ref.velocity, rtol=1e-12, atol=1e-15)
    assert n_failed == 5  # four geometry rows and the diverged one
    assert "diverged" in res.reason[3] and "step 4" in res.reason[3]
    assert "degenerate" in res.reason[4]


def test_an_evaluation_error_falls_back_to_single_points(monkeypatch):
    """A compiled call that raises for the whole chunk is retried gait by gait."""
    from gaitopt.sim import sinusoid as simulation

    grid = {"Om": [-5, 40], "tp": [1, 4], "C": [17.5, 1000]}
    ref = sw.sweep(grid)
    real = simulation.profile
    failed = []

    class Boom:
        def begin(self, *args):
            failed.append(1)
            raise RuntimeError("simulated evaluation error")

    def failing(samples, substeps, method, use_compiled, n, threads, slip=False):
        return (Boom() if n > 1
                else real(samples, substeps, method, use_compiled, n, threads, slip))

    monkeypatch.setattr(simulation, "profile", failing)
    res = sw.sweep(grid)
    assert failed, "the batched call was not tried"
    # gait by gait against the batch: the same compiled stride, mapped or not; equal to
    # rounding (1e-13 m/s: 1e-12 of the speeds), not bit for bit across the two paths
    np.testing.assert_allclose(res.velocity, ref.velocity, rtol=0, atol=1e-13)
    assert res.ok.tolist() == ref.ok.tolist()
    assert [bool(r) for r in res.reason] == [bool(r) for r in ref.reason]


@pytest.mark.parametrize("point, fragment", [
    ({"Am": -1.0}, "Am"), ({"tp": 0.0}, "tp"), ({"tp": -1.0}, "tp"), ({"F": -1.0}, "F"),
    ({"C": -0.5}, "C"), ({"theta_b0": 95.0}, "theta_b0"), ({"theta_b0": -90.0}, "theta_b0"),
])
def test_points_outside_the_model_are_failed_rows(point, fragment):
    name, bad = next(iter(point.items()))
    res = sw.sweep({name: [bad, sw.DEFAULTS.get(name, getattr(ROBOT, name, 0.0))]})
    assert res.ok.tolist() == [False, True]
    assert fragment in res.reason[0] and "\n" not in res.reason[0]
    if name in ("Am", "tp"):  # the library's own message for a bad gait
        with pytest.raises(InputError) as info:
            simulate_point(**point)
        assert res.reason[0] == str(info.value)


# ------------------------------------------------------------------ resume
GRID = {"Om": [-5, 0, 5], "tp": [1, 2], "theta_b0": [0, 30], "C": [17.5, 1000]}


class Stop(Exception):
    pass


def test_resume_after_an_interruption_gives_the_same_bytes(tmp_path):
    full_path = tmp_path / "full.csv"
    full, kept = sw.sweep_to_csv(full_path, GRID, chunk_size=5)
    full_bytes = full_path.read_bytes()
    assert kept == 0 and full_bytes == full.to_csv().encode()
    assert full_bytes == sw.sweep(GRID).to_csv().encode()  # chunking does not matter

    part = tmp_path / "part.csv"

    def stop_after_two(done, total):
        if done >= 10:
            raise Stop

    with pytest.raises(Stop):
        sw.sweep_to_csv(part, GRID, chunk_size=5, on_chunk=stop_after_two)
    text = part.read_text()
    assert len(text.splitlines()) == 1 + 10 and full_bytes.startswith(text.encode())
    res, kept = sw.sweep_to_csv(part, GRID, chunk_size=7, resume=True)
    assert kept == 10 and part.read_bytes() == full_bytes
    assert res.to_csv().encode() == full_bytes  # kept rows are read back into the result


def _with_record(p, grid=GRID, robot=ROBOT, steps=8):
    """Write the settings record that sweep_to_csv would have written beside ``p``."""
    from gaitopt.sweep import record

    record.write_record(p, record.fingerprint(sw.make_grid(grid, robot), robot, steps))
    return p


def test_resume_from_a_prefix_cut_inside_a_row(tmp_path):
    full = sw.sweep(GRID).to_csv().encode()
    lines = full.splitlines(keepends=True)
    for cut in (len(lines[0]),  # header only
                sum(map(len, lines[:8])) + 17,  # inside row 8 (a half-written line)
                len(full)):  # complete: nothing to do
        p = tmp_path / f"cut{cut}.csv"
        p.write_bytes(full[:cut])
        _with_record(p)
        sw.sweep_to_csv(p, GRID, resume=True)
        assert p.read_bytes() == full, cut
    fresh = tmp_path / "missing.csv"  # --resume without a file starts afresh
    sw.sweep_to_csv(fresh, GRID, resume=True)
    assert fresh.read_bytes() == full


def test_resume_refuses_another_sweeps_file(tmp_path):
    p = tmp_path / "a.csv"
    p.write_bytes(sw.sweep(GRID).to_csv().encode()[:900])
    _with_record(p)
    before = p.read_bytes()
    with pytest.raises(InputError, match="different sweep"):
        sw.sweep_to_csv(p, dict(GRID, C=[17.5, 999]), resume=True)
    with pytest.raises(InputError, match="other settings: --steps: 8 in the file, 10 now"):
        sw.sweep_to_csv(p, GRID, steps=10, resume=True)
    with pytest.raises(InputError, match="other settings: the robot's parameters"):
        sw.sweep_to_csv(p, GRID, robot=ROBOT.replace(m=5.5), resume=True)
    other = tmp_path / "other.csv"
    other.write_text("x,y\n1,2\n")
    with pytest.raises(InputError, match="not a gaitopt sweep CSV"):
        sw.sweep_to_csv(other, GRID, resume=True)
    with pytest.raises(InputError, match="exists"):
        sw.sweep_to_csv(p, GRID)
    assert p.read_bytes() == before and other.read_text() == "x,y\n1,2\n"


def test_cli_resume_after_keyboard_interrupt(tmp_path, monkeypatch, capsys):
    args = ["sweep", "--Om=-5:5:5", "--tp", "1,2", "--C", "17.5,1000", "--chunk-size", "4"]
    ref = tmp_path / "ref.csv"
    code, out, err = run_cli(monkeypatch, capsys, *args, "-o", str(ref))
    assert code == 0, err
    real = sw.evaluate_block
    calls = []

    def flaky(*a, **k):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt
        return real(*a, **k)

    monkeypatch.setattr(sweep_run, "evaluate_block", flaky)
    out_csv = tmp_path / "out.csv"
    code, _, err = run_cli(monkeypatch, capsys, *args, "-o", str(out_csv))
    assert code == 130 and "interrupted" in err
    assert len(out_csv.read_text().splitlines()) == 1 + 8  # header and two whole chunks
    monkeypatch.setattr(sw, "evaluate_block", real)
    code, _, err = run_cli(monkeypatch, capsys, *args, "-o", str(out_csv))
    assert code == 2 and "--force" in err  # an existing file needs --resume or --force
    code, out, err = run_cli(monkeypatch, capsys, *args, "-o", str(out_csv), "--resume")
    assert code == 0, err
    assert "8 rows kept" in out and out_csv.read_bytes() == ref.read_bytes()


# ------------------------------------------------------------------ dask
needs_dask = pytest.mark.skipif(importlib.util.find_spec("distributed") is None,
                                reason="dask.distributed not installed (pip install '.[test]')")


@pytest.fixture(scope="module")
def thread_cluster():
    from distributed import Client, LocalCluster

    with LocalCluster(n_workers=2, threads_per_worker=1, processes=False,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        yield cluster, client


@needs_dask
def test_dask_rows_equal_the_local_sweep(thread_cluster, tmp_path):
    _, client = thread_cluster
    local = sw.sweep(GRID).to_csv()
    remote = sw.sweep(GRID, chunk_size=3, dask_client=client)
    assert remote.to_csv() == local
    p = tmp_path / "d.csv"
    sw.sweep_to_csv(p, GRID, chunk_size=4, dask_client=client)
    assert p.read_text() == local


@pytest.mark.slow  # starts a local cluster of worker processes (several seconds)
@needs_dask
def test_dask_process_workers_import_gaitopt():
    from distributed import Client, LocalCluster

    grid = {"Om": [-5, 5], "tp": [1, 1.5, 2], "F": [2.5, 5]}
    with LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                      dashboard_address=":0") as cluster, Client(cluster) as client:
        pids = set(client.run(os.getpid).values())
        remote = sw.sweep(grid, chunk_size=3, dask_client=client).to_csv()
    assert os.getpid() not in pids and len(pids) == 2
    assert remote == sw.sweep(grid).to_csv()


@needs_dask
def test_cli_dask_equals_local(thread_cluster, tmp_path, monkeypatch, capsys):
    cluster, _ = thread_cluster
    args = ["sweep", "--Om", "-5,5", "--tp", "1:2:0.5", "--theta-b0=-20,20"]
    code, _, err = run_cli(monkeypatch, capsys, *args, "-o", str(tmp_path / "l.csv"))
    assert code == 0, err
    code, _, err = run_cli(monkeypatch, capsys, *args, "-o", str(tmp_path / "d.csv"),
                           "--dask", cluster.scheduler_address, "--chunk-size", "5")
    assert code == 0, err
    assert (tmp_path / "d.csv").read_bytes() == (tmp_path / "l.csv").read_bytes()


def test_missing_dask_is_one_line(tmp_path, monkeypatch, capsys):
    monkeypatch.setitem(sys.modules, "distributed", None)  # import distributed -> ImportError
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "-o", "x.csv", "--dask", "tcp://h:1")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "gaitopt[dask]" in err
    with pytest.raises(InputError, match="dask"):
        sw.sweep({"Om": [0, 1]}, dask_client=object())
    assert os.listdir(tmp_path) == []


# ------------------------------------------------------------------ command line
def test_cli_writes_the_library_csv_and_a_plot(tmp_path, monkeypatch, capsys):
    grid_file = tmp_path / "g.toml"
    grid_file.write_text('steps = 8\n[sweep]\nOm = "-5:5:5"\ntp = [1, 2]\nC = 20\n')
    out = tmp_path / "s.csv"
    code, stdout, err = run_cli(monkeypatch, capsys, "sweep", "--grid", str(grid_file),
                                "--tp", "1.5,2", "-o", str(out), "--plot", str(tmp_path / "s.png"))
    assert code == 0, err
    expect = sw.sweep({"Om": [-5, 0, 5], "tp": [1.5, 2], "C": [20.0]})  # --tp overrides the file
    assert out.read_text() == expect.to_csv()
    assert "6 points" in stdout and "0 failed" in stdout
    png = (tmp_path / "s.png").read_bytes()
    assert png[:8] == b"\x89PNG\r\n\x1a\n" and len(png) > 10_000
    # a 2-D grid with many values of the second parameter: a heatmap
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--Am", "0:20:5", "--Om=-5:30:5",
                           "--tp", "1", "-o", str(tmp_path / "h.csv"), "--plot",
                           str(tmp_path / "h.png"))
    assert code == 0, err
    assert (tmp_path / "h.png").read_bytes()[:4] == b"\x89PNG"


def test_cli_zip(tmp_path, monkeypatch, capsys):
    out = tmp_path / "z.csv"
    # a value starting with "-" after a space is a value, not an option
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--Am", "0,10,15", "--Om", "-5,5,10",
                           "--zip", "-o", str(out))
    assert code == 0, err
    rows = read_rows(out.read_text())
    assert [(float(r["Am_deg"]), float(r["Om_deg"])) for r in rows] == [(0, -5), (10, 5), (15, 10)]
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--theta-b0", "-40:40:40", "-o",
                           str(tmp_path / "t.csv"))
    assert code == 0, err
    assert [float(r["theta_b0_deg"]) for r in read_rows((tmp_path / "t.csv").read_text())] == [
        -40, 0, 40]


@pytest.mark.parametrize("argv, fragment", [
    (["--Om", "1:2"], "start:stop:step"),
    (["--Om", "1:5:0"], "non-zero"),
    (["--tp", "nan"], "finite"),
    (["--F", "1,inf"], "finite"),
    (["--Xm", "1"], "unrecognized"),
    (["--steps", "0"], "--steps"),
    (["--chunk-size", "0"], "--chunk-size"),
    (["--Am", "1,2", "--Om", "1,2,3", "--zip"], "same length"),
    (["--resume", "--force"], "cannot be combined"),
    (["--plot", "p.jpg"], ".png"),
    (["--grid", "missing.toml"], "cannot be read"),
    (["--grid", "bad.toml"], "unknown key"),
    (["--grid", "badval.toml"], "finite"),
    (["--robot", "nope.toml"], "robot file"),
])
def test_cli_bad_input_is_one_line_and_writes_nothing(argv, fragment, tmp_path, monkeypatch,
                                                       capsys):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "bad.toml").write_text("[sweep]\nOm = [1]\n[extra]\nx = 1\n")
    (tmp_path / "badval.toml").write_text("[sweep]\nOm = [1, nan]\n")
    before = sorted(os.listdir(tmp_path))
    code, out, err = run_cli(monkeypatch, capsys, "sweep", *argv, "-o", "out.csv")
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and fragment in err, err
    assert sorted(os.listdir(tmp_path)) == before


def test_cli_missing_output_and_existing_file(tmp_path, monkeypatch, capsys):
    monkeypatch.chdir(tmp_path)
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--Om", "1,2")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "-o" in err
    assert os.listdir(tmp_path) == []
    (tmp_path / "out.csv").write_text("keep me\n")
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--Om", "1,2", "-o", "out.csv")
    assert code == 2 and len(err.strip().splitlines()) == 1 and "--force" in err
    assert (tmp_path / "out.csv").read_text() == "keep me\n"
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--Om", "1,2", "-o", "out.csv", "--force")
    assert code == 0, err
    assert (tmp_path / "out.csv").read_text() == sw.sweep({"Om": [1, 2]}).to_csv()


# ------------------------------------------------------------------ findings (model.md §8)
def by(res: sw.SweepResult, **fixed) -> np.ndarray:
    """Velocities of the points whose inputs equal ``fixed``, in grid order."""
    sel = np.ones(len(res), dtype=bool)
    for k, v in fixed.items():
        sel &= res.inputs[k] == v
    assert res.ok[sel].all()
    return res.velocity[sel]


def test_finding_iii_larger_offset_climbs_slower_most_at_short_periods():
    res = sw.sweep({"Om": "-5:15:5", "tp": [1, 2]})
    vy1, vy2 = by(res, tp=1)[:, 1], by(res, tp=2)[:, 1]
    assert (np.diff(vy1) < 0).all() and (np.diff(vy2) < 0).all()
    assert vy1[0] - vy1[2] > 1.5 * (vy2[0] - vy2[2])  # Om -5 -> 5: the stronger fall at tp 1
    assert vy1[-1] < 0 and vy2[-1] < 0  # some settings climb down


def test_finding_iv_shorter_period_climbs_faster():
    res = sw.sweep({"tp": [2, 1.5, 1]})
    assert (np.diff(res.velocity[:, 1]) > 0).all()
    assert (np.abs(res.heading_deg - 90) < 1).all()


def test_finding_ii_larger_swing_more_lateral_motion():
    # Fig. 10: Om - Am = -5 deg, the robot's minimum sprawl
    for tp in (1, 1.5, 2):
        res = sw.sweep({"Am": [0, 10, 15, 20], "Om": [-5, 5, 10, 15], "tp": [tp]}, zip=True)
        assert res.ok.all()
        assert (np.diff(np.abs(res.velocity[:, 0])) > 0).all(), tp
        assert abs(res.velocity[0, 0]) < 1e-3 and abs(res.velocity[-1, 0]) > 0.09


def test_finding_i_larger_resistance_climbs_faster():
    scale = np.array([1.0, 2.0, 4.0])  # from the fitted values upward
    for tp in (1, 1.5, 2):
        res = sw.sweep({"F": ROBOT.F * scale, "C": ROBOT.C * scale, "tp": [tp]}, zip=True)
        assert res.ok.all()
        assert (np.diff(res.speed) > 0).all(), tp
        assert (np.abs(res.heading_deg - 90) < 1).all()


def test_finding_v_initial_orientation_does_not_change_the_steady_gait():
    grid = {"Om": [-5, 0], "tp": [1, 1.5, 2], "theta_b0": "-40:40:10"}
    steady, first = sw.sweep(grid, steps=8), sw.sweep(grid, steps=2)
    for om, tp in itertools.product([-5, 0], [1, 1.5, 2]):
        v, v2 = by(steady, Om=om, tp=tp), by(first, Om=om, tp=tp)
        assert len(v) == 9
        spread, spread2 = np.ptp(v, axis=0).max(), np.ptp(v2, axis=0).max()
        assert spread < 0.1 * np.abs(v[:, 1]).mean(), (om, tp)
        assert spread < 0.2 * spread2, (om, tp)  # the first stride varies widely, then converges


def test_grid_file_settings(tmp_path, monkeypatch, capsys):
    f = tmp_path / "fig10.toml"
    f.write_text('steps = 10\nzip = true\n[sweep]\nAm = [5, 10, 15]\nOm = "0:10:5"\ntp = 1\n')
    out = tmp_path / "fig10.csv"
    code, _, err = run_cli(monkeypatch, capsys, "sweep", "--grid", str(f), "-o", str(out))
    assert code == 0, err
    expect = sw.sweep({"Am": [5, 10, 15], "Om": [0, 5, 10], "tp": [1]}, steps=10, zip=True)
    assert out.read_text() == expect.to_csv() and len(expect) == 3
    for i, (am, om) in enumerate([(5, 0), (10, 5), (15, 10)]):
        ref = simulate_point(Am=am, Om=om, tp=1, steps=10)
        np.testing.assert_allclose(expect.velocity[i], ref.velocity, rtol=1e-12, atol=1e-15)
