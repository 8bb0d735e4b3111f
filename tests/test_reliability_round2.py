"""Issue 18, reliability round 2: device paths, absurd finite values, work that sizes itself
from input, and a table cut inside a stride (RELIABILITY.md, "Round 2").

The devices are private ones made with mknod in the test's folder (a null device and a full
one, as root), never the machine's /dev/null, so a regression cannot replace it; a FIFO and
the process's standard output need no root.
"""

from __future__ import annotations

import errno
import hashlib
import json
import math
import os
import platform
import re
import stat
import subprocess
import sys
import threading
import warnings
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt.core import fileio
from gaitopt.core.errors import DeviceError, InputError
from gaitopt.core.robot import (
    PHYSICAL,
    RANGES,
    SCHEMA,
    default_robot_path,
    load_robot,
    range_text,
)

ROOT = Path(__file__).resolve().parents[1]
ENTRY = "import sys; from gaitopt.cli import main; sys.exit(main())"  # the console script
GAIT_ARGS = ["--Am", "0", "--Om", "-5", "--phim", "180", "--tp", "2"]
_NUMBER = re.compile(r"(?<![\w.])[-+]?(\d+\.?\d*|\.\d+)(e[-+]?\d+)?(?![\w.])")


def noting(seen: list, item: object, then: Callable[..., Any], *args: Any, **kwargs: Any) -> Any:
    """For a stand-in: append ``item`` to ``seen``, then return ``then(*args, **kwargs)``."""
    seen.append(item)
    return then(*args, **kwargs)


def one_line(code, err, codes=(2,)):
    assert code in codes, (code, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err
    assert "internal error" not in err, err


def short_numbers(text: str) -> None:
    """No number of more than 6 significant digits outside quotes and paths."""
    shown = re.sub(r"'[^']*'|\"[^\"]*\"|\S*/\S*", "", text)
    for m in _NUMBER.finditer(shown):
        mantissa = re.split(r"[eE]", m.group(0))[0]
        digits = mantissa.replace("-", "").replace("+", "").replace(".", "").strip("0")
        assert len(digits) <= 6, (m.group(0), text)


def files(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*"))
            if p.is_file() and not p.is_symlink()}


# ------------------------------------------------------------------ 1. devices
@pytest.fixture
def devices(tmp_path):
    """A private null device (1, 3) and full device (1, 7) made with mknod (root)."""
    d = tmp_path / "dev"
    d.mkdir()
    if not sys.platform.startswith("linux") or os.geteuid() != 0:
        pytest.skip("making device nodes needs root on Linux")
    try:
        os.mknod(d / "null", 0o666 | stat.S_IFCHR, os.makedev(1, 3))
        os.mknod(d / "full", 0o666 | stat.S_IFCHR, os.makedev(1, 7))
        with open(d / "null", "wb") as fh:
            fh.write(b"x")
    except OSError as exc:
        pytest.skip(f"cannot make device nodes here: {exc.strerror}")
    return d


def still_device(path: Path, minor: int) -> None:
    st = os.lstat(path)
    assert stat.S_ISCHR(st.st_mode) and os.major(st.st_rdev) == 1, path
    assert os.minor(st.st_rdev) == minor, path


@pytest.fixture(scope="module")
def inputs(tmp_path_factory):
    """What the writers read: a setpoint table, a recorded climb, a schedule file."""
    d = tmp_path_factory.mktemp("inputs")
    g.write_setpoints(g.setpoints(g.Gait.from_degrees(0, -5, 180, 2), g.load_robot(),
                                  strides=1), d / "t.csv")
    from gaitopt.fit import synthetic_recording, write_recording

    t, xy = synthetic_recording(g.Gait.from_degrees(0, -5, 180, 2.0),
                                g.load_robot().replace(F=3.5, C=22.0), duration=10, rate=30)
    write_recording(d / "climb.csv", t, xy)
    (d / "s.toml").write_text("[[leg]]\nAm = 0.0\nOm = -5.0\nphim = 180.0\ntp = 1.0\n"
                              "strides = 2\n")
    return d


#: Every writer of every command: argv with {out} for the target; {other} a regular file
#: the command also writes (the sweep's CSV beside its --plot).
WRITERS = {
    "simulate --csv": ["simulate", "--steps", "2", "--csv", "{out}"],
    "simulate --plot": ["simulate", "--steps", "2", "--plot", "{out}"],
    "simulate --schedule --csv": ["simulate", "--schedule", "{sched}", "--csv", "{out}"],
    "figure -o": ["figure", "fig8", "--steps", "4", "--quick", "-o", "{out}"],
    "animate -o": ["animate", "--steps", "1", "--tp", "0.5", "--fps", "4", "-o", "{out}"],
    "export -o": ["export", "--strides", "1", "-o", "{out}"],
    "controller --plot": ["controller", "{table}", "--ideal", "--plot", "{out}"],
    "optimize --plot": ["optimize", "--starts", "1", "--plot", "{out}"],
    "optimize --export": ["optimize", "--starts", "1", "--export", "{out}"],
    "sweep -o": ["sweep", "--Om", "-5,0", "--steps", "4", "-o", "{out}"],
    "sweep --plot": ["sweep", "--Om", "-5,0", "--steps", "4", "-o", "{other}", "--plot",
                     "{out}"],
    "fit -o": ["fit", "{climb}", *GAIT_ARGS, "-o", "{out}"],
    "fit --plot": ["fit", "{climb}", *GAIT_ARGS, "--plot", "{out}"],
    "plan --plot": ["plan", "--to", "0", "1", "--heading-step", "30", "--plot", "{out}"],
    "plan --export": ["plan", "--to", "0", "1", "--heading-step", "30", "--export", "{out}"],
}
#: The plan needs the session's gait library (built once, about a minute): slow.
_SLOW = {"plan --plot", "plan --export"}
WRITER_PARAMS = [pytest.param(k, marks=pytest.mark.slow) if k in _SLOW else k for k in WRITERS]


def _argv(name: str, out: Path, folder: Path, inputs: Path) -> list[str]:
    subs = {"out": str(out), "other": str(folder / "other.csv"), "table": str(inputs / "t.csv"),
            "climb": str(inputs / "climb.csv"), "sched": str(inputs / "s.toml")}
    return [a.format(**subs) for a in WRITERS[name]]


@pytest.mark.parametrize("name", WRITER_PARAMS)
@pytest.mark.parametrize("force", [False, True], ids=["no-force", "force"])
def test_a_null_device_is_written_into_never_replaced(request, devices, inputs, capsys, name,
                                                      force):
    if name in _SLOW:
        request.getfixturevalue("gait_library")
    null = devices / "null"
    before = files(devices.parent)
    code, out, err = run(capsys, *_argv(name, null, devices.parent, inputs),
                         *(["--force"] if force else []))
    assert code == 0, err
    still_device(null, 3)
    after = files(devices.parent)
    after.pop("other.csv", None), after.pop("other.json", None)  # the sweep's own CSV
    assert after == before, "nothing created beside the device, nothing replaced"


@pytest.mark.parametrize("name", WRITER_PARAMS)
def test_a_full_device_is_exit_1_one_line_and_nothing_written(request, devices, inputs,
                                                              capsys, name):
    if name in _SLOW:
        request.getfixturevalue("gait_library")
    full = devices / "full"
    before = files(devices.parent)
    code, out, err = run(capsys, *_argv(name, full, devices.parent, inputs))
    one_line(code, err, codes=(1,))
    assert f"cannot write {str(full)!r}: No space left on device" in err
    still_device(full, 7)
    after = files(devices.parent)
    if name == "sweep --plot":  # its rows are on disk before the plot (resumable), complete
        rows = after.pop("other.csv").decode().splitlines()
        assert len(rows) == 3 and after.pop("other.json")
    assert after == before


def test_two_outputs_are_all_or_nothing(devices, inputs, capsys, tmp_path):
    """The second output on /dev/full: the first (a new file, or an old one) unchanged."""
    png, old = tmp_path / "new.png", tmp_path / "old.toml"
    old.write_text("the user's file")
    code, _, err = run(capsys, "simulate", "--steps", "2", "--plot", str(png), "--csv",
                       str(devices / "full"))
    one_line(code, err, codes=(1,))
    code, _, err = run(capsys, "fit", str(inputs / "climb.csv"), *GAIT_ARGS, "-o", str(old),
                       "--force", "--plot", str(devices / "full"))
    one_line(code, err, codes=(1,))
    assert not png.exists() and old.read_text() == "the user's file"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["dev", "old.toml"]


def test_output_group_commits_devices_first_then_files_in_order(tmp_path, devices):
    a, b = tmp_path / "a.csv", tmp_path / "a.json"
    order: list[str] = []
    real = os.replace
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(os, "replace", lambda s, d: noting(order, Path(d).name, real, s, d))
        with fileio.output_group():
            fileio.write_text_atomic(a, "table")
            fileio.write_text_atomic(b, "sidecar")
            fileio.write_text_atomic(devices / "null", "into the device")
            assert not a.exists() and not b.exists()  # nothing moved before the end
    assert order == ["a.csv", "a.json"] and a.read_text() == "table"
    with pytest.raises(DeviceError, match="No space left on device"):
        with fileio.output_group():
            fileio.write_text_atomic(a, "new table")
            fileio.write_text_atomic(devices / "full", "x")
    assert a.read_text() == "table"  # the device failed first: the file is the old one
    with pytest.raises(RuntimeError), fileio.output_group():
        fileio.write_text_atomic(a, "newer")
        raise RuntimeError
    assert a.read_text() == "table"
    assert sorted(p.name for p in tmp_path.iterdir()) == ["a.csv", "a.json", "dev"]


def _read_fifo(path: Path, into: list) -> threading.Thread:
    th = threading.Thread(target=lambda: into.append(path.read_bytes()), daemon=True)
    th.start()
    return th


@pytest.mark.parametrize("cmd", ["simulate", "sweep", "export"])
def test_a_fifo_gets_the_bytes_of_the_file(tmp_path, capsys, cmd):
    fifo, ref = tmp_path / "pipe", tmp_path / "ref.csv"
    os.mkfifo(fifo)
    argv = {"simulate": ["simulate", "--steps", "2", "--csv"],
            "sweep": ["sweep", "--Om", "-5,0", "--steps", "4", "-o"],
            "export": ["export", "--strides", "1", "-o"]}[cmd]
    code, _, err = run(capsys, *argv, str(ref))
    assert code == 0, err
    got: list[bytes] = []
    th = _read_fifo(fifo, got)
    code, _, err = run(capsys, *argv, str(fifo))
    th.join(60)
    assert code == 0, err
    assert got == [ref.read_bytes()]
    assert stat.S_ISFIFO(os.lstat(fifo).st_mode)
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted(
        ["pipe", "ref.csv", *(["ref.json"] if cmd != "simulate" else [])])


def _cli(*argv: str, stdout=subprocess.PIPE) -> subprocess.CompletedProcess:
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    return subprocess.run([sys.executable, "-c", ENTRY, *argv], env=env, stdout=stdout,
                          stderr=subprocess.PIPE, timeout=300)


def test_dev_stdout_gets_the_data_and_the_report_goes_to_stderr(tmp_path):
    ref = tmp_path / "ref.csv"
    assert _cli("simulate", "--steps", "2", "--csv", str(ref)).returncode == 0
    piped = _cli("simulate", "--steps", "2", "--csv", "/dev/stdout")
    assert piped.returncode == 0, piped.stderr
    assert piped.stdout == ref.read_bytes() and b"steady velocity" in piped.stderr
    out = tmp_path / "redirected.txt"  # `> file`: /dev/stdout is then a regular file
    with open(out, "wb") as fh:
        proc = _cli("simulate", "--steps", "2", "--csv", "/dev/stdout", stdout=fh)
    assert proc.returncode == 0, proc.stderr
    assert out.read_bytes() == ref.read_bytes()
    sweep = _cli("sweep", "--Om", "-5,0", "--steps", "4", "-o", "/dev/stdout")
    assert sweep.returncode == 0, sweep.stderr
    assert sweep.stdout.decode().splitlines()[0].startswith("Am_deg,Om_deg")
    assert len(sweep.stdout.splitlines()) == 3


def test_a_device_cannot_be_resumed_and_gets_no_record(tmp_path, capsys, devices):
    code, _, err = run(capsys, "sweep", "--Om", "-5,0", "-o", str(devices / "null"),
                       "--resume")
    one_line(code, err)
    assert "device" in err and "--resume" in err
    assert sorted(p.name for p in devices.iterdir()) == ["full", "null"]


def test_a_regular_file_still_needs_force(tmp_path, capsys):
    old = tmp_path / "old.csv"
    old.write_text("the user's file")
    code, _, err = run(capsys, "simulate", "--steps", "2", "--csv", str(old))
    one_line(code, err)
    assert "--force" in err and old.read_text() == "the user's file"


def test_is_device_and_open_device():
    assert fileio.is_device("/dev/null") and not fileio.is_device(__file__)
    assert not fileio.is_device(ROOT) and not fileio.is_device(ROOT / "no such file")
    with pytest.raises(DeviceError):
        fileio.open_device(ROOT / "no such file")
    err = fileio.device_error("/dev/x", OSError(errno.EIO, "Input/output error"))
    assert isinstance(err, OSError) and err.strerror == "cannot write '/dev/x': Input/output error"
    assert isinstance(fileio.device_error("p", BrokenPipeError(errno.EPIPE, "x")),
                      BrokenPipeError)


# ------------------------------------------------------------------ 2. absurd finite values
@pytest.fixture(scope="module")
def climb(inputs):
    return inputs / "climb.csv"


def _edit_cell(src: Path, dst: Path, line: int, column: int, value: str) -> Path:
    lines = src.read_text().splitlines()
    cells = lines[line - 1].split(",")
    cells[column] = value
    lines[line - 1] = ",".join(cells)
    dst.write_text("\n".join(lines) + "\n")
    return dst


@pytest.mark.parametrize("line,column,value,needle", [
    (151, 1, "1e300", "x = 1e+300 m is not a measurement"),
    (151, 2, "-1e300", "y = -1e+300 m is not a measurement"),
    (151, 2, "1e6", "y = 1e+06 m is not a measurement"),
    (151, 1, "50", "far outside the recording's own range"),
    (302, 0, "1e300", "t = 1e+300 s is not a measurement"),  # the last row: no order error
    (302, 0, "1000", "t = 1000 s is far outside the recording's own range"),
    (2, 0, "-1e5", "far outside"),
], ids=["x 1e300", "y -1e300", "y 1e6", "x 50 m", "last t 1e300", "last t 1000",
        "first t -1e5"])
def test_a_cell_far_outside_the_recording_is_bad_input_naming_the_row(
        climb, tmp_path, capsys, line, column, value, needle):
    bad = _edit_cell(climb, tmp_path / "bad.csv", line, column, value)
    out = tmp_path / "fitted.toml"
    code, stdout, err = run(capsys, "fit", str(bad), *GAIT_ARGS, "-o", str(out))
    one_line(code, err)
    assert f"row {line}" in err and needle in err and str(bad) in err and stdout == ""
    short_numbers(err)
    assert not out.exists()


def test_rest_then_a_long_climb_is_not_an_outlier():
    """The 1 % tails and a floor of 1 m: a robot that hangs still for 20 s, then climbs
    3 m in the last 10 % of the samples, is data."""
    from gaitopt.fit.data import check_cells

    n = 1000
    t = np.arange(n) / 30
    y = np.where(np.arange(n) < 900, 0.0, (np.arange(n) - 900) * 0.03)
    arr = np.column_stack([t, np.zeros(n), y])
    check_cells(arr, np.arange(2, n + 2), "climb.csv")
    arr[500, 1] = 11.5  # 11.5 m beyond a range of width 0 (floor 1 m): 10 extents and more
    with pytest.raises(InputError, match="row 502: x = 11.5 m is far outside"):
        check_cells(arr, np.arange(2, n + 2), "climb.csv")


def test_a_finite_spike_fails_the_fit_and_writes_nothing(climb, tmp_path, capsys):
    """A 2 m spike in one cell is inside the range check; the fit's residual is then far
    above the data's own noise: failed (exit 1), no robot file."""
    bad = _edit_cell(climb, tmp_path / "spike.csv", 151, 2, "2.0")
    out = tmp_path / "fitted.toml"
    code, stdout, err = run(capsys, "fit", str(bad), *GAIT_ARGS, "-o", str(out), "--json")
    one_line(code, err, codes=(1,))
    assert "far above the data's own noise" in err and not out.exists()
    assert json.loads(stdout)["status"] == "failed"


def test_a_recording_of_another_gait_is_not_a_calibration(climb, tmp_path, capsys):
    out = tmp_path / "fitted.toml"
    code, _, err = run(capsys, "fit", str(climb), "--Am", "10", "--Om", "5", "--phim", "180",
                       "--tp", "1.5", "-o", str(out))
    one_line(code, err, codes=(1,))
    # failed either way: no start converges, or the best one is far from the data
    assert ("far above the data's own noise" in err or "did not converge" in err)
    assert not out.exists()


def test_a_non_finite_fit_is_failed_in_the_library(climb):
    """A Recording made in memory (not read from a file) with a 1e300 cell."""
    from gaitopt.fit import Run, fit
    from gaitopt.fit.data import read_recording

    rec = read_recording(climb)
    xy = rec.xy.copy()
    xy[150, 0] = 1e300
    bad = type(rec)(path=rec.path, t=rec.t, xy=xy, sha256=rec.sha256, rows=rec.rows)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # and no overflow warnings
        res = fit([Run(recording=bad, gait=g.Gait.from_degrees(0, -5, 180, 2.0))])
    assert not res.success and res.robot is None
    assert "not finite" in res.message or "far above" in res.message


def test_noise_level_recovers_the_noise_of_a_smooth_climb():
    """Independent check of the noise estimate: white noise of 3 mm on a climb sampled at
    30 Hz (tp = 2 s) is estimated within 10 %."""
    from gaitopt.fit.data import noise_level

    rng = np.random.default_rng(3)
    t = np.arange(600) / 30
    smooth = np.column_stack([0.02 * np.sin(math.pi * t), 0.09 * t])
    est = noise_level(smooth + rng.normal(0, 0.003, smooth.shape))
    assert est == pytest.approx(0.003, rel=0.1)
    assert noise_level(smooth) < 1e-4


# ------------------------------------------------------------------ 2/5. dense recordings
@pytest.fixture(scope="module")
def dense(tmp_path_factory):
    """A 20 s recording at 1 kHz (20,001 rows) of the 'true' robot (F 3.5 N, C 22 N s/m)."""
    from gaitopt.fit import synthetic_recording, write_recording

    d = tmp_path_factory.mktemp("dense")
    t, xy = synthetic_recording(g.Gait.from_degrees(0, -5, 180, 2.0),
                                g.load_robot().replace(F=3.5, C=22.0), duration=20,
                                rate=1000, noise=0.002, seed=5)
    return write_recording(d / "dense.csv", t, xy)


def test_a_dense_recording_is_averaged_down_saying_so(dense, capsys, tmp_path):
    code, out, err = run(capsys, "fit", str(dense), *GAIT_ARGS, "--json")
    assert code == 0, err
    obj = json.loads(out)
    r = obj["runs"][0]
    assert r["samples"] == 20001 and r["samples_used"] <= 160 * 10 + 1
    assert "gaitopt fit: note:" in err and "averaged in blocks" in err
    for name, truth in (("F", 3.5), ("C", 22.0)):  # unbiased within 4 standard errors
        assert abs(obj["params"][name] - truth) < 4 * obj["stderr"][name] + 1e-3 * truth


def test_averaging_keeps_the_standard_errors(monkeypatch):
    """The mean of k samples carries their information: a 600 Hz recording (block of 2 at
    tp = 2 s) fitted averaged and not gives the same values within a standard error and
    standard errors within 15 %."""
    from gaitopt.fit import Run, fit, solve, synthetic_recording
    from gaitopt.fit.data import Recording

    t, xy = synthetic_recording(g.Gait.from_degrees(0, -5, 180, 2.0),
                                g.load_robot().replace(F=3.5, C=22.0), duration=10,
                                rate=600, noise=0.003, seed=8)
    rec = Recording(path=Path("r.csv"), t=t, xy=xy, sha256="", rows=np.arange(len(t)) + 2)
    run_ = Run(recording=rec, gait=g.Gait.from_degrees(0, -5, 180, 2.0))
    averaged = fit([run_])
    assert averaged.runs[0].samples_used < len(t) and averaged.notes
    monkeypatch.setattr(solve, "decimate", lambda r, tp: (r, 1))
    full = fit([run_])
    assert full.runs[0].samples_used == len(t) and not full.notes
    for k in ("F", "C"):
        assert abs(averaged.params[k] - full.params[k]) < full.stderr[k]
        assert averaged.stderr[k] == pytest.approx(full.stderr[k], rel=0.15)


def test_decimate_is_block_means():
    from gaitopt.fit.data import Recording, decimate

    t = np.arange(10) / 1000.0
    xy = np.column_stack([np.arange(10.0), np.arange(10.0) ** 2])
    rec = Recording(path=Path("r.csv"), t=t, xy=xy, sha256="", rows=np.arange(10) + 2)
    out, k = decimate(rec, tp=0.004, per_stride=1)  # 4 samples a stride -> blocks of 4
    assert k == 4
    np.testing.assert_allclose(out.t, [t[:4].mean(), t[4:8].mean(), t[8:].mean()])
    np.testing.assert_allclose(out.xy[:, 1], [np.mean([0, 1, 4, 9]), np.mean([16, 25, 36, 49]),
                                              np.mean([64, 81])])
    assert list(out.rows) == [2, 6, 10]
    assert decimate(rec, tp=0.1)[1] == 1  # 100 per stride at tp = 0.1 s: not dense
    assert decimate(rec, tp=1.0)[1] == 7  # 1000 per stride: blocks of 7 give 143 (<= 160)


@pytest.mark.slow
def test_a_200000_row_recording_fits_within_a_few_hundred_mb(tmp_path):
    """Peak memory of the whole command (a child process), measured by getrusage, beside
    that of the same fit on a tenth of the rows: what the process holds whatever the data
    (Python, CasADi, the BLAS library's per-thread buffers, which grow with the machine's
    core count) is the short fit's; what the long one adds is what the data costs."""
    from gaitopt.fit import synthetic_recording, write_recording

    t, xy = synthetic_recording(g.Gait.from_degrees(0, -5, 180, 2.0),
                                g.load_robot().replace(F=3.5, C=22.0), duration=200,
                                rate=1000, noise=0.002, seed=6)
    path = write_recording(tmp_path / "long.csv", t, xy)
    short = write_recording(tmp_path / "short.csv", t[:20001], xy[:20001])
    code = ("import resource, sys; from gaitopt.cli import main; rc = main(sys.argv[1:]); "
            "print(resource.getrusage(resource.RUSAGE_SELF).ru_maxrss, file=sys.stderr); "
            "sys.exit(rc)")
    env = dict(os.environ, PYTHONPATH=str(ROOT))

    def peak_mb(rec: Path) -> tuple[float, dict]:
        proc = subprocess.run([sys.executable, "-c", code, "fit", str(rec), *GAIT_ARGS,
                               "--json"], env=env, capture_output=True, text=True, timeout=900)
        assert proc.returncode == 0, proc.stderr
        # ru_maxrss is in kB on Linux
        return int(proc.stderr.strip().splitlines()[-1]) / 1024, json.loads(proc.stdout)

    # a first fit compiles the fit's model into the (session's) cache, generating its C code
    # in the process: measure the fits after it, not a one-off compile
    peak_mb(short)
    base, _ = peak_mb(short)
    peak, obj = peak_mb(path)
    where = f"{platform.machine()}, {os.cpu_count()} CPUs: short fit {base:.0f} MB"
    assert peak - base < 300, (peak, where)  # 10.6 GB before the bound (issue 18)
    assert obj["runs"][0]["samples"] == 200001 and obj["status"] == "success"


@pytest.mark.parametrize("argv,needle", [
    (["--starts", "101"], "--starts = 101 must be an integer in 1..100"),
    (["--max-iter", "1001"], "--max-iter = 1001 must be an integer in 1..1000"),
    (["--max-iter", "0"], "1..1000"),
    (["--time-offset", "-1e6"], "at most 400"),
])
def test_fit_options_are_bounded(climb, capsys, monkeypatch, argv, needle):
    from gaitopt.fit import solve

    monkeypatch.setattr(solve, "Predictor", lambda *a, **k: pytest.fail("reached the work"))
    code, _, err = run(capsys, "fit", str(climb), *GAIT_ARGS, *argv)
    one_line(code, err)
    assert needle in err


def test_a_recording_longer_than_the_bound_is_refused_before_any_work(tmp_path, capsys,
                                                                     monkeypatch):
    from gaitopt.fit import solve
    from gaitopt.fit.data import MAX_FIT_STEPS

    n = int((MAX_FIT_STEPS / 2 * 2.0) * 30) + 60  # 30 Hz beyond MAX_FIT_STEPS steps of 1 s
    rows = "".join(f"{i / 30:.6f},0.0,{0.001 * i:.6f}\n" for i in range(n))
    path = tmp_path / "long.csv"
    path.write_text("t,x,y\n" + rows)
    monkeypatch.setattr(solve, "Predictor", lambda *a, **k: pytest.fail("reached the work"))
    code, _, err = run(capsys, "fit", str(path), *GAIT_ARGS)
    one_line(code, err)
    assert f"a fit takes at most {MAX_FIT_STEPS}" in err
    code, out, _ = run(capsys, "fit", "--help")
    assert f"at most {MAX_FIT_STEPS} steps" in " ".join(out.split())


# ------------------------------------------------------------------ 3. robot ranges
def _robot_text(section: str, key: str, value: str) -> str:
    text, out, sec = default_robot_path().read_text(), [], None
    for ln in text.splitlines():
        m = re.match(r"^\[(\w+)\]", ln)
        if m:
            sec = m.group(1)
        if sec == section and re.match(rf"^{key} = ", ln):
            ln = f"{key} = {value}"
        out.append(ln)
    return "\n".join(out) + "\n"


ALL_KEYS = [(s, k) for s, keys in PHYSICAL.items() for k in keys]


@pytest.mark.parametrize("section,key", ALL_KEYS, ids=[f"{s}.{k}" for s, k in ALL_KEYS])
def test_every_robot_value_has_a_physical_range_checked_on_load(tmp_path, section, key):
    lo, hi = PHYSICAL[section][key]
    pair = section in RANGES
    path = tmp_path / "r.toml"
    for bad in (1e300, -1e300, hi * 10 + 1, (lo - 1 if lo <= 0 else lo / 10)):
        path.write_text(_robot_text(section, key, f"[{bad!r}, {bad!r}]" if pair else repr(bad)))
        with pytest.raises(InputError) as info:
            load_robot(path)
        msg = str(info.value)
        assert f"robot file {path}: {section}.{key}" in msg, msg
        assert len(msg.splitlines()) == 1
        short_numbers(msg)
    huge = "1" + "0" * 400  # a TOML integer beyond any float
    path.write_text(_robot_text(section, key, f"[{huge}, {huge}]" if pair else huge))
    with pytest.raises(InputError, match=re.escape(f"{section}.{key}")) as info:
        load_robot(path)
    short_numbers(str(info.value))


@pytest.mark.parametrize("edit,needle", [
    (("body", "m", "1e300"), "body.m = 1e+300 kg must be in [0.001, 10000] kg"),
    (("motor", "voltage_max", "1e300"), "motor.voltage_max = 1e+300 V must be in"),
    (("resistance", "C", "1e300"), "resistance.C = 1e+300 N s/m must be in"),
    (("arm", "l2", "1e300"), "arm.l2 = 1e+300 m must be in"),
])
@pytest.mark.parametrize("cmd", ["simulate", "optimize", "export"])
def test_the_issues_robot_files_are_exit_2_naming_the_key(tmp_path, capsys, edit, needle,
                                                         cmd):
    path = tmp_path / "r.toml"
    path.write_text(_robot_text(*edit))
    argv = {"simulate": [], "optimize": ["--starts", "1"],
            "export": ["-o", str(tmp_path / "t.csv")]}[cmd]
    code, out, err = run(capsys, cmd, "--robot", str(path), *argv)
    one_line(code, err)
    assert needle in err and str(path) in err and out == ""
    short_numbers(err)
    assert sorted(p.name for p in tmp_path.iterdir()) == ["r.toml"]


def test_the_robot_files_comments_state_the_ranges():
    """Each value's comment in robot/ko2016.toml gives the range the loader checks."""
    section = None
    seen = set()
    for ln in default_robot_path().read_text().splitlines():
        m = re.match(r"^\[(\w+)\]", ln)
        if m:
            section = m.group(1)
        m = re.match(r"^(\w+) = ", ln)
        if m and section in PHYSICAL and m.group(1) in PHYSICAL[section]:
            key = m.group(1)
            assert range_text(section, key) in ln, (section, key, ln)
            seen.add((section, key))
    assert seen == set(ALL_KEYS)


def test_the_docs_state_the_ranges():
    """docs/cli.md's table of robot-file ranges is PHYSICAL's, key by key."""
    text = (ROOT / "docs" / "cli.md").read_text()
    rows = dict(re.findall(r"^\| `(\w+\.\w+)` \| [^|]+ \| ([^|]+) \|$", text, re.M))
    assert set(rows) == {f"{s}.{k}" for s, k in ALL_KEYS}
    for s, k in ALL_KEYS:
        assert "in " + rows[f"{s}.{k}"].strip() == range_text(s, k), (s, k)


def test_every_robot_file_and_robots_ten_times_larger_or_smaller_load():
    for path in sorted((ROOT / "robot").glob("*.toml")):
        load_robot(path)
    base = load_robot()
    lengths = ("Rg", "a", "width", "length", "ln", "l1", "l2")
    for s in (10.0, 0.1):  # every length scaled, the mass by s^3, the resistance with it
        big = base.replace(**{k: getattr(base, k) * s for k in lengths}, m=base.m * s**3,
                           F=base.F * s**3, C=base.C * s**2.5)
        assert big.m == pytest.approx(base.m * s**3)
    for key in ("m", "F", "C", "voltage_max", "current_rms_max", "current_peak_max", "kt", "ke",
                "N", "Ns"):
        for s in (10.0, 0.1):  # and every value alone ten times the paper's, or a tenth
            base.replace(**{key: getattr(base, key) * s})


def test_the_fits_bounds_lie_inside_the_robot_files_ranges():
    """A fitted value is always a valid robot-file value."""
    from gaitopt.fit.parameters import FIT_PARAMS

    for key, spec in FIT_PARAMS.items():
        lo, hi = PHYSICAL[spec.section][key]
        assert lo <= spec.lower and spec.upper <= hi, key


def test_numbers_in_messages_have_at_most_6_significant_digits():
    assert fileio.fmt(10**400) == "a 401-digit integer" and fileio.fmt(0.1 + 0.2) == "0.3"
    assert fileio.fmt(123456789) == "1.23457e+08" and fileio.fmt(-1e300) == "-1e+300"
    for text in ("body.m = 1e+300 kg", fileio.fmt(1 / 3), fileio.fmt(2**60)):
        short_numbers(text)
    with pytest.raises(InputError) as info:
        load_robot().replace(F=1e19 + 12345.678)
    short_numbers(str(info.value))
    assert "resistance.F" in str(info.value)


HUGE = "1" + "0" * 400  # an integer of TOML or JSON beyond any float


@pytest.mark.parametrize("name,text,argv,needle", [
    ("p.toml", f"[target]\nheading_deg = {HUGE}\n", ["optimize", "--problem"], "heading_deg"),
    ("p.toml", f"[bounds]\ntp_s = [0.5, {HUGE}]\n", ["optimize", "--problem"], "bounds.tp_s"),
    ("s.toml", f"[[leg]]\nAm = {HUGE}\nOm = -5.0\nphim = 180.0\ntp = 1.0\nstrides = 2\n",
     ["simulate", "--schedule"], "leg 1: Am"),
    ("g.toml", f"[sweep]\nOm = [{HUGE}]\n", ["sweep", "-o", "{dir}/o.csv", "--grid"], "Om"),
    ("r.toml", f'[[run]]\nfile = "c.csv"\nAm = 0\nOm = -5\nphim = 180\ntp = {HUGE}\n',
     ["fit", "--runs"], "tp"),
], ids=["problem heading", "problem bounds", "schedule Am", "grid Om", "runs tp"])
def test_a_400_digit_integer_in_any_file_is_one_line_exit_2(tmp_path, capsys, name, text, argv,
                                                            needle):
    """They were internal errors (OverflowError converting the integer to a float)."""
    path = tmp_path / name
    path.write_text(text)
    code, out, err = run(capsys, *[a.format(dir=tmp_path) for a in argv], str(path))
    one_line(code, err)
    assert needle in err and "a 401-digit integer" in err
    short_numbers(err)


def test_a_400_digit_integer_in_a_sidecar_is_one_line_exit_2(tmp_path, capsys):
    t = _export(tmp_path / "t.csv")
    side = t.with_suffix(".json")
    side.write_text(side.read_text().replace('"rows": ', f'"rows": {HUGE}, "_was": ', 1))
    code, _, err = run(capsys, "controller", str(t), "--ideal")
    one_line(code, err)
    assert "rows must be an integer" in err and "a 401-digit integer" in err


def test_integers_beyond_pythons_4300_digit_limit_are_one_line(tmp_path, capsys):
    """tomllib and json refuse them with a ValueError; argparse quotes them back."""
    huge = "1" + "0" * 5000
    assert fileio.fmt(int(huge[:4000])) == "a 4000-digit integer"
    r = tmp_path / "r.toml"
    r.write_text(_robot_text("body", "m", huge))
    code, _, err = run(capsys, "simulate", "--robot", str(r))
    one_line(code, err)
    assert "not valid TOML (an integer of more than 4300 digits)" in err
    code, _, err = run(capsys, "simulate", "--steps", huge)
    one_line(code, err)
    assert len(err) < 200
    t = _export(tmp_path / "t.csv")
    side = t.with_suffix(".json")
    side.write_text(side.read_text().replace('"rows": ', f'"rows": {huge}, "_was": ', 1))
    code, _, err = run(capsys, "controller", str(t), "--ideal")
    one_line(code, err)
    assert "not valid JSON" in err


def test_schema_and_ranges_cover_the_same_keys():
    assert {s for s in PHYSICAL} == set(SCHEMA) | set(RANGES)
    for s, keys in SCHEMA.items():
        assert set(keys) == set(PHYSICAL[s])


# ------------------------------------------------------------------ 4. sweep grid values
#: Values around the single-gait commands' bounds, per sweep parameter (its flag's unit).
VALUES = {"F": ["-1", "0", "10000", "10000.01", "1e19"], "C": ["-1", "0", "1e9", "1.01e9"],
          "tp": ["0.05", "0.1", "20", "25"], "Am": ["-1", "0", "10"],
          "theta_b0": ["-90", "-89", "89", "95"], "Om": ["-5", "38", "80"]}


def test_sweep_rows_meet_the_single_gait_checks(tmp_path, capsys):
    """One validation: a value simulate refuses (exit 2) is a failed sweep row with the
    reason of the same check, a value it accepts is a row like its run (success, or the
    same integration failure)."""
    for name, values in VALUES.items():
        flag = "--" + name.replace("_", "-")
        out = tmp_path / f"{name}.csv"
        code, _, err = run(capsys, "sweep", flag, ",".join(values), "--steps", "4", "-o",
                           str(out))
        assert code == 0, err
        rows = out.read_text().splitlines()[1:]
        assert len(rows) == len(values)
        for v, row in zip(values, rows):
            code, _, err = run(capsys, "simulate", flag, v, "--steps", "4")
            success = row.split(",")[11]
            if code == 2:
                assert success == "false", (name, v, row)
                reason = row.split(",", 12)[12]
                assert name in reason or "sprawl" in reason, (name, v, reason)
                assert "diverged" not in reason
            else:
                assert success == ("true" if code == 0 else "false"), (name, v, row, err)


def test_sweep_F_1e19_is_the_same_check_as_simulate(tmp_path, capsys):
    code, _, err = run(capsys, "simulate", "--F", "1e19")
    one_line(code, err)
    out = tmp_path / "s.csv"
    code, _, _ = run(capsys, "sweep", "--F", "1e19", "-o", str(out))
    assert code == 0
    row = out.read_text().splitlines()[1]
    assert ",false," in row
    assert err.split("error: --", 1)[1].strip() in row  # the very message, without "--"
    from gaitopt import sweep as sw

    res = sw.sweep({"C": [17.5, 2e9]}, steps=4)
    assert list(res.ok) == [True, False] and "resistance.C" in res.reason[1]


# ------------------------------------------------------------------ 5. bounded work
def test_plan_refuses_too_many_waypoints_before_any_work(capsys, monkeypatch):
    from gaitopt.plan import library
    from gaitopt.plan.planner import MAX_WAYPOINTS, plan_path

    monkeypatch.setattr(library, "GaitLibrary", lambda *a, **k: pytest.fail("reached the work"))
    via = [f"{0.01 * (i % 2):.2f} {0.1 * i:.1f}" for i in range(1, MAX_WAYPOINTS + 2)]
    code, out, err = run(capsys, "plan", "--to", "0", "30", "--via", *" ".join(via).split())
    one_line(code, err)
    assert f"{MAX_WAYPOINTS + 1} waypoints; a plan takes at most {MAX_WAYPOINTS}" in err
    with pytest.raises(InputError, match=f"at most {MAX_WAYPOINTS}"):
        plan_path((0, 30), [(0.0, 0.1 * i) for i in range(1, MAX_WAYPOINTS + 2)])
    code, out, _ = run(capsys, "plan", "--help")
    assert f"at most {MAX_WAYPOINTS} waypoints" in " ".join(out.split())


@pytest.mark.slow
def test_plan_work_grows_linearly_with_the_waypoints(gait_library, monkeypatch):
    """The whole schedule is simulated from rest once per plan (it was after every leg, so
    the work grew with the square of the waypoints), and the strides simulated per
    waypoint stay about the same from 3 to 9 waypoints."""
    from gaitopt.plan import planner

    calls: list[tuple[int, int]] = []  # (legs in the schedule, strides simulated)
    real = planner.simulate_schedule

    def counting(schedule, *a, **k):
        res = real(schedule, *a, **k)
        calls.append((len(schedule.legs), res.strides))
        return res

    monkeypatch.setattr(planner, "simulate_schedule", counting)
    per = {}
    for k in (3, 9):
        calls.clear()
        via = [(0.1 * (-1) ** i, 0.3 * i) for i in range(1, k + 1)]
        plan = planner.plan_path((0.0, 0.3 * k + 0.4), via, library=gait_library)
        assert plan.success, plan.message
        assert sum(1 for legs, _ in calls if legs > 1) == 1, calls  # the final path only
        per[k] = sum(n for _, n in calls) / k
    assert per[9] < 1.5 * per[3], per


def test_a_schedule_is_bounded_in_all(tmp_path, capsys):
    from gaitopt.core.schedule import MAX_LEGS, MAX_STRIDES, Leg, Schedule

    leg = "[[leg]]\nAm = {am}\nOm = -5.0\nphim = 180.0\ntp = 1.0\nstrides = 5000\n\n"
    path = tmp_path / "s.toml"
    path.write_text("".join(leg.format(am=5 * (i % 2)) for i in range(3)))
    for cmd in (["simulate"], ["export", "-o", str(tmp_path / "t.csv")]):
        code, out, err = run(capsys, *cmd, "--schedule", str(path))
        one_line(code, err)
        assert f"15000 strides in all; a schedule takes at most {MAX_STRIDES}" in err
    gait = g.Gait.from_degrees(0, -5, 180, 1.0)
    with pytest.raises(InputError, match=f"at most {MAX_LEGS}"):
        Schedule(tuple(Leg(gait, 1) for _ in range(MAX_LEGS + 1)))
    Schedule((Leg(gait, MAX_STRIDES),))  # one leg of the most strides is still a schedule
    code, out, _ = run(capsys, "simulate", "--help")
    assert "at most 1000 legs and 10000 strides in all" in " ".join(out.split())
    assert sorted(p.name for p in tmp_path.iterdir()) == ["s.toml"]


def test_a_sweep_estimated_over_an_hour_says_so_before_it_starts(tmp_path, capsys,
                                                                  monkeypatch):
    from gaitopt import sweep as sw
    from gaitopt.core.progress import duration
    from gaitopt.sweep import run as sweep_run

    robot = g.load_robot()
    small = sw.make_grid({"Om": [-5, 0, 5]})
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a short sweep: the rough estimate, not a word
        assert sweep_run.announce_estimate(small, robot, 8, 2) == pytest.approx(
            sweep_run.estimate_seconds(3, 8, 2))
    big = sw.make_grid({"Om": "0:30:0.0001", "tp": "0.5:2:0.1"})  # 4.8 million points
    assert sweep_run.estimate_seconds(len(big), 200, 2) > sweep_run.LONG_SWEEP_S / 10
    timed: list[object] = []
    monkeypatch.setattr(sweep_run, "measured_estimate",
                        lambda *a, **k: noting(timed, a[0], lambda: 7200.0))
    with pytest.warns(sweep_run.LongSweepWarning, match=re.escape(f"about {duration(7200)}")):
        assert sweep_run.announce_estimate(big, robot, 200, 2) == 7200.0
    assert timed == [big]  # a long one is timed on a sample of its own points
    monkeypatch.setattr(sweep_run, "measured_estimate", lambda *a, **k: 1800.0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        sweep_run.announce_estimate(big, robot, 200, 2)  # timed at half an hour: silent
    events = []

    def first_chunk(*a, **k):  # the work: interrupted at once (Ctrl-C)
        events.append("work")
        raise KeyboardInterrupt

    monkeypatch.setattr(sweep_run, "_chunks", first_chunk)
    monkeypatch.setattr(sweep_run, "POINT_STEP_S", 1000.0)  # 8 points x 8 steps: "long"
    monkeypatch.setattr(sweep_run, "measured_estimate",
                        lambda *a, **k: noting(events, "timed", lambda: 7200.0))
    real_warn = warnings.warn
    monkeypatch.setattr(sweep_run.warnings, "warn",
                        lambda *a, **k: noting(events, "warned", real_warn, *a, **k))
    code, _, err = run(capsys, "sweep", "--Om", "-5:30:5", "-o", str(tmp_path / "s.csv"))
    assert code == 130 and events == ["timed", "warned", "work"]
    assert "estimated to take about 2.0 h, more than an hour" in err and "--resume" in err
    with pytest.warns(sweep_run.LongSweepWarning):
        with pytest.raises(KeyboardInterrupt):
            sw.sweep({"Om": [-5, 0, 5]}, steps=8)


def test_the_estimate_times_a_sample_spread_over_the_grid(monkeypatch):
    from gaitopt import sweep as sw
    from gaitopt.sweep import run as sweep_run

    seen: list[np.ndarray] = []
    real = sweep_run.evaluate_block
    monkeypatch.setattr(sweep_run, "evaluate_block",
                        lambda block, *a: noting(seen, block.copy(), real, block, *a))
    grid = sw.make_grid({"Om": "-5:15:0.01"})  # 2001 points
    est = sweep_run.measured_estimate(grid, g.load_robot(), 4, 1, start=1000)
    assert est > 0 and [b.shape[1] for b in seen] == [1, sweep_run.SAMPLE_POINTS]
    om = seen[1][1]
    assert om[0] == pytest.approx(grid.block(1000, 1001)[1, 0]) and om[-1] == pytest.approx(15)


def test_the_progress_bar_shows_the_estimate(capsys):
    from gaitopt.core.progress import Progress, duration

    with Progress(10, "sweep", enabled=True, estimate_s=7200.0) as bar:
        bar.update(5)
    err = capsys.readouterr().err
    assert "est. 2.0 h" in err
    assert duration(40) == "40.0 s" and duration(600) == "10 min"
    assert duration(3 * 86400) == "3.0 days" and duration(float("nan")) == "?"


# ------------------------------------------------------------------ 6. a table cut mid-stride
def _export(path: Path, gait=(10, 5, 180, 1.0), strides=3, **kw) -> Path:
    g.write_setpoints(g.setpoints(g.Gait.from_degrees(*gait), g.load_robot(), strides=strides,
                                  **kw), path, force=True)
    return path


def _rebind(path: Path, lines: list[bytes], **meta_changes) -> None:
    """Write the table's lines and make the sidecar vouch for them (hash, rows)."""
    data = b"".join(lines)
    path.write_bytes(data)
    side = path.with_suffix(".json")
    meta = json.loads(side.read_text())
    meta.update(csv_sha256=hashlib.sha256(data).hexdigest(), rows=len(lines) - 1,
                **meta_changes)
    side.write_text(json.dumps(meta))


@pytest.mark.parametrize("cut", [1, 250, 700], ids=["one tick", "a quarter stride",
                                                    "most of a stride"])
def test_a_table_cut_inside_a_stride_is_refused_though_its_sidecar_matches(tmp_path, capsys,
                                                                          cut):
    t = _export(tmp_path / "t.csv")
    lines = t.read_bytes().splitlines(keepends=True)
    _rebind(t, lines[:len(lines) - cut])
    code, out, err = run(capsys, "controller", str(t), "--ideal")
    one_line(code, err)
    assert "ends inside the 3 strides its sidecar declares" in err and str(t) in err
    with pytest.raises(InputError, match="ends inside"):
        g.controller.load_table(t, g.load_robot())


def test_a_table_cut_at_a_stride_with_its_sidecar_declaring_fewer_strides_runs(tmp_path,
                                                                              capsys):
    """Not over-eager: a whole stride less (1000 ticks at tp = 1 s), declared so, is a
    valid table; declared strides that disagree with the schedule are refused."""
    t = _export(tmp_path / "t.csv")
    lines = t.read_bytes().splitlines(keepends=True)
    sidecar = t.with_suffix(".json").read_bytes()
    meta = json.loads(sidecar)
    legs = [dict(meta["schedule"][0], strides=2)]
    _rebind(t, lines[:len(lines) - 1000], strides=2, schedule=legs)
    code, out, err = run(capsys, "controller", str(t), "--ideal")
    assert code == 0, err
    t.with_suffix(".json").write_bytes(sidecar)
    _rebind(t, lines[:len(lines) - 1000], strides=2)  # the schedule still says 3
    code, out, err = run(capsys, "controller", str(t), "--ideal")
    one_line(code, err)
    assert "declares 2 strides, its schedule 3" in err


def test_a_table_extended_past_its_strides_is_refused(tmp_path, capsys):
    t = _export(tmp_path / "t.csv")
    lines = t.read_bytes().splitlines(keepends=True)
    last = lines[-1].decode().split(",")
    extra = []
    for k in range(1, 3):  # two more ticks holding the last pose
        row = list(last)
        row[0] = repr(float(last[0]) + k / 1000)
        extra.append(",".join(row).encode())
    _rebind(t, lines + extra)
    code, _, err = run(capsys, "controller", str(t), "--ideal")
    one_line(code, err)
    assert "runs past" in err


def test_every_exported_table_ends_where_its_strides_end(tmp_path):
    """The check holds every table export writes (gaits, rates, strides, a schedule)."""
    from gaitopt.controller.table import check_table_end

    for gait, strides, rate in (((0, -5, 180, 2.0), 1, 1000.0), ((10, 5, 180, 1.0), 3, 333.0),
                                ((15, 10, 120, 1.5), 2, 100.0), ((0, 35, 180, 0.7), 4, 977.0)):
        tab = g.setpoints(g.Gait.from_degrees(*gait), g.load_robot(), strides=strides,
                          rate=rate, check_hardware=False)
        check_table_end(tab.sidecar, float(tab.data["t"][-1]), "t.csv")
        with pytest.raises(InputError, match="ends inside"):
            check_table_end(tab.sidecar, float(tab.data["t"][-2]), "t.csv")
    from gaitopt.core.schedule import load_schedule
    from gaitopt.export import schedule_setpoints

    sched = tmp_path / "s.toml"
    sched.write_text("[[leg]]\nAm = 0.0\nOm = -5.0\nphim = 180.0\ntp = 1.0\nstrides = 2\n\n"
                     "[[leg]]\nAm = 10.0\nOm = 5.0\nphim = 180.0\ntp = 1.5\nstrides = 1\n"
                     "transition_strides = 2\n")
    tab = schedule_setpoints(load_schedule(sched), g.load_robot(), check_hardware=False)
    check_table_end(tab.sidecar, float(tab.data["t"][-1]), "s.csv")
    with pytest.raises(InputError, match="ends inside"):
        check_table_end(tab.sidecar, float(tab.data["t"][-500]), "s.csv")

