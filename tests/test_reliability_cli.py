"""Reliability of the command line: no silent overwrite, output failures, bounded work, the
tp floor, sweep resumes that cannot mix settings, Ctrl-C, clearer messages."""

from __future__ import annotations

import errno
import json
import os
import signal
import subprocess
import sys
import time
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt import sweep as sw
from gaitopt.core import fileio
from gaitopt.core.robot import default_robot_path

ROOT = Path(__file__).resolve().parents[1]


def one_line(code, err, codes=(2,)):
    assert code in codes, (code, err)
    assert len(err.strip().splitlines()) == 1 and "Traceback" not in err, err


def snapshot(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


# ------------------------------------------------------------------ no silent overwrite
def _table(tmp_path):
    p = tmp_path / "t.csv"
    g.write_setpoints(g.setpoints(g.Gait.from_degrees(0, -5, 180, 2), g.load_robot(),
                                  strides=1), p)
    return p


WRITERS = {  # argv with {out} for the target (suffix given) -> suffix
    "simulate --csv": (["simulate", "--steps", "2", "--csv", "{out}"], ".csv"),
    "simulate --plot": (["simulate", "--steps", "2", "--plot", "{out}"], ".png"),
    "figure -o": (["figure", "fig8", "--steps", "4", "--quick", "-o", "{out}"], ".png"),
    "animate -o": (["animate", "--steps", "1", "--tp", "0.5", "--fps", "4", "-o", "{out}"],
                   ".gif"),
    "controller --plot": (["controller", "{table}", "--ideal", "--plot", "{out}"], ".png"),
    "optimize --plot": (["optimize", "--starts", "1", "--plot", "{out}"], ".png"),
    "sweep --plot": (["sweep", "--Om", "-5,0", "-o", "{other}", "--plot", "{out}"], ".png"),
    "fit --plot": (["fit", "{other}", "--tp", "2", "--plot", "{out}"], ".png"),
    "plan --plot": (["plan", "--to", "0", "1", "--plot", "{out}"], ".png"),
    "plan --export": (["plan", "--to", "0", "1", "--export", "{out}"], ".csv"),
}


@pytest.mark.parametrize("argv,suffix", WRITERS.values(), ids=WRITERS.keys())
def test_every_writer_refuses_an_existing_target_without_force(tmp_path, capsys, argv, suffix):
    out = tmp_path / f"old{suffix}"
    out.write_bytes(b"the user's file")
    subs = {"out": str(out), "other": str(tmp_path / "s.csv")}
    if "{table}" in argv:
        subs["table"] = str(_table(tmp_path))
    before = snapshot(tmp_path)
    code, _, err = run(capsys, *[a.format(**subs) for a in argv])
    one_line(code, err)
    assert "--force" in err and snapshot(tmp_path) == before
    if argv[0] in ("simulate", "controller", "figure"):  # and replaced with --force
        code, _, err = run(capsys, *[a.format(**subs) for a in argv], "--force")
        assert code == 0, err
        assert out.read_bytes() != b"the user's file"


# ------------------------------------------------------------------ output failures
def _targets(tmp_path):
    afile = tmp_path / "plain"
    afile.write_text("x")
    (tmp_path / "adir.csv").mkdir()
    return {"a folder": (tmp_path / "adir.csv", "is a folder"),
            "missing folder": (tmp_path / "nope" / "t.csv", "does not exist"),
            "below a file": (afile / "t.csv", "is a file, not a folder")}


@pytest.mark.parametrize("case", ["a folder", "missing folder", "below a file"])
@pytest.mark.parametrize("cmd", ["export", "simulate", "sweep"])
def test_bad_output_paths_are_one_line_errors(tmp_path, capsys, case, cmd):
    target, needle = _targets(tmp_path)[case]
    argv = {"export": ["export", "-o", str(target), "--force"],
            "simulate": ["simulate", "--steps", "2", "--csv", str(target), "--force"],
            "sweep": ["sweep", "--Om", "-5,0", "-o", str(target), "--force"]}[cmd]
    before = snapshot(tmp_path)
    code, _, err = run(capsys, *argv)
    one_line(code, err)
    assert needle in err and str(target) in err
    assert snapshot(tmp_path) == before


@pytest.fixture
def tiny_fs(tmp_path):
    """A 96 kB tmpfs (root on Linux); skipped where it cannot be mounted."""
    d = tmp_path / "tiny"
    d.mkdir()
    if not sys.platform.startswith("linux") or os.geteuid() != 0:
        pytest.skip("mounting a tmpfs needs root on Linux")
    proc = subprocess.run(["mount", "-t", "tmpfs", "-o", "size=96k", "tmpfs", str(d)],
                          capture_output=True)
    if proc.returncode != 0:
        pytest.skip(f"cannot mount a tmpfs here: {proc.stderr.decode().strip()}")
    try:
        yield d
    finally:
        subprocess.run(["umount", "-l", str(d)], capture_output=True)


def _fill(folder: Path, leave: int) -> None:
    """Fill a small file system until about ``leave`` bytes are free."""
    st = os.statvfs(folder)
    free = st.f_bavail * st.f_frsize
    (folder / "filler").write_bytes(b"\0" * max(free - leave, 0))


def test_a_full_disk_keeps_the_old_files_and_no_temporaries(tiny_fs, capsys):
    table = tiny_fs / "t.csv"
    table.write_text("old table\n")
    table.with_suffix(".json").write_text("old sidecar\n")
    csv = tiny_fs / "sim.csv"
    csv.write_text("old trajectory\n")
    _fill(tiny_fs, 8192)
    before = snapshot(tiny_fs)
    for argv, target in ((["export", "-o", str(table), "--force"], table),
                         (["simulate", "--csv", str(csv), "--force"], csv),
                         (["sweep", "--Om", "-5:15:0.01", "-o", str(tiny_fs / "s.csv")],
                          tiny_fs / "s.csv")):
        code, _, err = run(capsys, *argv)
        one_line(code, err, codes=(1, 2))
        assert "No space left on device" in err and str(target) in err, err
        after = snapshot(tiny_fs)
        if argv[0] == "sweep":  # the header and whole rows stay, for --resume
            assert "--resume" in err
            after.pop("s.csv"), after.pop("s.json", None)
        assert after == before, "old files intact, no temporaries left"


def test_a_read_only_folder_is_refused_before_the_work(tiny_fs, capsys):
    old = tiny_fs / "t.csv"
    old.write_text("old\n")
    subprocess.run(["mount", "-o", "remount,ro", str(tiny_fs)], check=True)
    code, _, err = run(capsys, "export", "-o", str(old), "--force")
    one_line(code, err)
    assert "not writable" in err and old.read_text() == "old\n"


def test_a_failing_write_is_one_line_and_removes_its_temporary(tmp_path, capsys, monkeypatch):
    """ENOSPC where no tmpfs can be mounted: the write itself fails (patched)."""
    out = tmp_path / "t.csv"
    out.write_text("old\n")

    def full(self, *a, **k):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_bytes", full)
    monkeypatch.setattr(Path, "write_text", full)
    code, _, err = run(capsys, "export", "-o", str(out), "--force")
    one_line(code, err)
    assert "No space left on device" in err and str(out) in err
    assert snapshot(tmp_path) == {"t.csv": b"old\n"}


def test_stale_temporaries_of_killed_writers_are_removed(tmp_path, capsys):
    out = tmp_path / "t.csv"
    stale, young = tmp_path / ".t.csv.k1ll3d.csv", tmp_path / ".t.csv.runn1ng.csv"
    other = tmp_path / ".u.csv.k1ll3d.csv"  # another target's: not ours to remove
    for p in (stale, young, other):
        p.write_bytes(b"x" * 1000)
    two_days = time.time() - 2 * 24 * 3600
    for p in (stale, other):
        os.utime(p, (two_days, two_days))
    code, _, err = run(capsys, "export", "-o", str(out))
    assert code == 0, err
    assert not stale.exists() and young.exists() and other.exists()
    assert fileio.remove_stale_temporaries(tmp_path / "u.csv") == [other]


# ------------------------------------------------------------------ bounded work
@pytest.mark.parametrize("argv,needle", [
    (["simulate", "--steps", "10001"], "1..10000"),
    (["figure", "fig8", "-o", "{tmp}/f.png", "--steps", "201"], "..200"),
    (["animate", "--tp", "20", "--steps", "200", "--fps", "60", "-o", "{tmp}/a.gif"],
     "at most 12000"),
    (["export", "--strides", "10001", "-o", "{tmp}/t.csv"], "1..10000"),
    (["sweep", "--Om", "0:1000000:0.1", "-o", "{tmp}/s.csv"], "at most 5000000"),
    (["sweep", "--steps", "201", "--Om", "0", "-o", "{tmp}/s.csv"], "1..200"),
    (["optimize", "--starts", "101"], "1..100"),
])
def test_work_is_bounded_before_it_starts(tmp_path, capsys, argv, needle):
    code, _, err = run(capsys, *[a.format(tmp=tmp_path) for a in argv])
    one_line(code, err)
    assert needle in err and list(tmp_path.iterdir()) == []


@pytest.mark.parametrize("cmd,bound", [("simulate", "1..10000"), ("figure", "200"),
                                       ("animate", "12000"), ("export", "10000"),
                                       ("sweep", "5000000"), ("optimize", "1..100")])
def test_bounds_are_stated_in_help(capsys, cmd, bound):
    code, out, _ = run(capsys, cmd, "--help")
    assert code == 0 and bound in " ".join(out.split())


def test_verify_steps_is_bounded(tmp_path, capsys):
    p = tmp_path / "p.toml"
    p.write_text("[solver]\nverify_steps = 100000\n")
    code, _, err = run(capsys, "optimize", "--problem", str(p))
    one_line(code, err)
    assert f"problem file {p}: solver.verify_steps = 100000" in err and "8..1000" in err


def test_tp_has_a_physical_floor(tmp_path, capsys):
    for tp in ("1e-9", "0.05", "1e300", "25"):
        code, out, err = run(capsys, "simulate", "--tp", tp)
        one_line(code, err)
        assert "model's range [0.1, 20] s" in err and out == ""
    res = sw.sweep({"tp": [1e-9, 2.0]}, steps=4)
    assert list(res.ok) == [False, True] and "model's range" in res.reason[0]
    assert g.simulate(g.Gait.from_degrees(0, -5, 180, 0.1), steps=2).success


# ------------------------------------------------------------------ sweep resume
GRID = {"Om": [-5.0, 80.0, 0.0, 5.0], "tp": [1.0, 2.0]}  # Om 80: an invalid-input row


def _partial(tmp_path, rows, **kw):
    p = tmp_path / "s.csv"
    sw.sweep_to_csv(p, GRID, force=True, **kw)
    lines = p.read_bytes().splitlines(keepends=True)
    p.write_bytes(b"".join(lines[:1 + rows]))
    return p


def test_resume_refuses_other_settings_even_behind_a_failed_row(tmp_path):
    robot_file = tmp_path / "r.toml"
    robot_file.write_text(default_robot_path().read_text().replace("m = 5.0", "m = 5.5"))
    grid_f = dict(GRID, F=[2.5])  # F swept: its default shapes no row's inputs
    cases: list[tuple[dict[str, Any], dict[str, list[float]], str]] = [
             ({"steps": 10}, GRID, "--steps: 8 in the file, 10 now"),
             ({"robot": g.load_robot(robot_file)}, GRID, "the robot file"),
             ({"robot": g.load_robot().replace(F=3.0)}, grid_f,
              "the default F (N): 2.5 in the file, 3 now")]
    for kw, grid, needle in cases:
        p = _partial(tmp_path, 4)  # rows 3 and 4: Om = 80, failed before any simulation
        assert ",false," in p.read_text().splitlines()[-1]
        before = p.read_bytes(), p.with_suffix(".json").read_bytes()
        with pytest.raises(g.InputError, match="other settings") as info:
            sw.sweep_to_csv(p, grid, resume=True, **kw)
        assert needle in str(info.value)
        assert (p.read_bytes(), p.with_suffix(".json").read_bytes()) == before
    p = _partial(tmp_path, 4)
    res, kept = sw.sweep_to_csv(p, GRID, resume=True)
    assert kept == 4 and p.read_bytes() == res.to_csv().encode()


def test_a_header_only_file_resumes_whatever_its_record(tmp_path):
    p = _partial(tmp_path, 0, steps=10)
    res, kept = sw.sweep_to_csv(p, GRID, resume=True)  # steps 8 now: nothing to mix
    assert kept == 0 and json.loads(p.with_suffix(".json").read_text())["steps"] == 8
    assert p.read_bytes() == sw.sweep(GRID).to_csv().encode()


def test_rows_without_a_record_are_not_resumed(tmp_path):
    p = _partial(tmp_path, 3)
    p.with_suffix(".json").unlink()
    with pytest.raises(g.InputError, match="no settings record"):
        sw.sweep_to_csv(p, GRID, resume=True)


def _damage(p, row, column, edit):
    """Apply ``edit`` (bytes -> bytes) to one field of data row ``row`` (1-based); the
    reason (quoted, with commas) is edited within the line."""
    lines = p.read_bytes().splitlines(keepends=True)
    if column == "reason":
        assert b"degenerate" in lines[row]
        lines[row] = lines[row].replace(b"degenerate", b"degenerated")
        p.write_bytes(b"".join(lines))
        return
    fields = lines[row].rstrip(b"\n").split(b",")
    k = sw.COLUMNS.index(column)
    fields[k] = edit(fields[k])
    lines[row] = b",".join(fields) + b"\n"
    p.write_bytes(b"".join(lines))


@pytest.mark.parametrize("column,edit,needle", [
    ("success", lambda b: b"yes", "success = 'yes'"),
    ("success", lambda b: b"tru\xff", "not UTF-8"),
    ("vx_m_s", lambda b: b"x" + b, "vx_m_s = 'x"),
    ("vx_m_s", lambda b: b + b"1", "not as gaitopt writes it"),
    ("speed_m_s", lambda b: b"0.5", "not as gaitopt writes it"),
    ("reason", lambda b: b"x" + b, "failure reason is not this sweep's"),
])
def test_resume_from_a_damaged_row_names_it(tmp_path, capsys, column, edit, needle):
    p = _partial(tmp_path, 6)
    _damage(p, 3 if column == "reason" else 5, column, edit)  # row 3: Om = 80, failed
    before = p.read_bytes()
    code, _, err = run(capsys, "sweep", "--Om", "-5,80,0,5", "--tp", "1,2", "-o", str(p),
                       "--resume")
    one_line(code, err)
    row = 3 if column == "reason" else 5
    assert f"row {row} (line {row + 1})" in err and needle in err and p.read_bytes() == before


def test_a_sweep_csv_reads_with_the_csv_module(tmp_path):
    import csv

    p = tmp_path / "s.csv"
    sw.sweep_to_csv(p, GRID)
    rows = list(csv.DictReader(p.open()))
    assert len(rows) == 8 and set(rows[0]) == set(sw.COLUMNS)
    assert json.loads(p.with_suffix(".json").read_text())["grid"]["points"] == 8


def test_grid_values_must_be_flat(tmp_path, capsys):
    f = tmp_path / "g.toml"
    f.write_text("[sweep]\nAm = [[1, 2], [3, 4]]\n")
    code, _, err = run(capsys, "sweep", "--grid", str(f), "-o", str(tmp_path / "s.csv"))
    one_line(code, err)
    assert "flat list" in err
    with pytest.raises(g.InputError, match="flat list"):
        sw.make_grid({"Am": np.zeros((2, 2))})


# ------------------------------------------------------------------ optimize messages
@pytest.mark.parametrize("argv,needle", [
    (["--velocity", "1e300", "1e300"], "--velocity: 1.41421e+300 m/s is outside any physical"),
    (["--speed", "1e300"], "--speed: 1e+300 m/s is outside any physical speed"),
    (["--velocity", "nan", "1"], "--velocity VX VY must be two finite numbers"),
    (["--starts", "0"], "--starts = 0 must be an integer in 1..100"),
    (["--swing-weight", "-1"], "--swing-weight"),
])
def test_optimize_names_the_option_before_any_solver(capsys, monkeypatch, argv, needle):
    from gaitopt.optim import optimizer

    def no_solver(*a, **k):
        raise AssertionError("reached the solver")

    monkeypatch.setattr(optimizer, "optimize", no_solver)
    code, out, err = run(capsys, "optimize", *argv)
    one_line(code, err)
    assert needle in err and out == ""


def test_problem_file_errors_name_the_file(tmp_path, capsys):
    p = tmp_path / "p.toml"
    for text, needle in (('[bounds]\nAm_deg = [0, "x"]\n', "bounds.Am_deg"),
                         ("[target]\nvelocity = [1, 2, 3]\n", "target.velocity"),
                         ("[target]\nspeed = 1e300\n", "outside any physical speed")):
        p.write_text(text)
        code, _, err = run(capsys, "optimize", "--problem", str(p))
        one_line(code, err)
        assert str(p) in err and needle in err


def test_numbers_in_messages_are_short(tmp_path, capsys):
    code, _, err = run(capsys, "simulate", "--steps", "9" * 400)
    one_line(code, err)
    assert len(err) < 200
    code, _, err = run(capsys, "export", "--rate", str(0.1 + 0.2), "-o", str(tmp_path / "t.csv"))
    one_line(code, err)
    assert "0.3 Hz" in err and "0.30000000000000004" not in err


# ------------------------------------------------------------------ Ctrl-C and imports
ENTRY = "import sys; from gaitopt.cli import main; sys.exit(main())"  # the console script


def test_import_gaitopt_is_light_and_the_face_still_works():
    code = ("import sys, gaitopt; heavy = [m for m in ('casadi', 'numpy', 'matplotlib') "
            "if m in sys.modules]; assert not heavy, heavy; import gaitopt.cli; "
            "assert 'casadi' not in sys.modules; "
            "from gaitopt import model, Gait, simulate; "
            "r = gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 2), steps=2); "
            "assert r.success and model.LEFT == 1 and gaitopt.sim.sinusoid.MAX_STEPS > 0; "
            "print(gaitopt.__version__)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=ROOT, capture_output=True,
                          text=True, timeout=300)
    assert proc.returncode == 0, proc.stderr


def _rows(path: Path) -> int:
    try:
        return path.read_bytes().count(b"\n") - 1
    except OSError:
        return -1


def _loaded(pid: int, library: str) -> bool:
    """True once process ``pid`` has mapped a shared library whose path contains ``library``
    (Linux's /proc; elsewhere never, and that phase is sent at once instead)."""
    try:
        return library in Path(f"/proc/{pid}/maps").read_text()
    except OSError:
        return not Path("/proc/self/maps").exists()


def _default_sigint() -> None:
    """In the child before exec: Ctrl-C's default action, as a terminal gives a command (a
    test run started in the background of a shell inherits SIGINT ignored, and Python then
    installs no handler of its own)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def test_ctrl_c_at_any_moment_is_exit_130_and_one_line(tmp_path):
    """SIGINT at once, during the imports (CasADi's library being loaded), and during the work
    (after the first rows, after half of them): exit 130 and one line, or (delivered before
    Python installs its handler) killed by SIGINT, which a shell reports as 130 too; never a
    traceback. Each signal is sent on an observable event, so a loaded machine changes the
    test's time, not the phase the signal lands in."""
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    argv = ["sweep", "--Om", "-5:15:0.1", "--tp", "1:2:0.25", "--force", "--threads", "1",
            "--chunk-size", "20"]
    total = 201 * 5
    phases: dict[str, Callable[[subprocess.Popen, Path], bool]] = {
        "at once": lambda proc, out: True,
        "imports": lambda proc, out: _loaded(proc.pid, "casadi"),
        "first rows": lambda proc, out: _rows(out) >= 1,
        "half the rows": lambda proc, out: _rows(out) >= total // 2,
    }
    seen: dict[str, set[int]] = {}
    for k, phase in enumerate([*phases, *phases]):
        out = tmp_path / f"s{k}.csv"
        proc = subprocess.Popen([sys.executable, "-c", ENTRY, *argv, "-o", str(out)], env=env,
                                stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
                                preexec_fn=_default_sigint)
        deadline = time.monotonic() + 300
        while proc.poll() is None and not phases[phase](proc, out):
            assert time.monotonic() < deadline, phase
            time.sleep(0.002)
        if proc.poll() is None:
            proc.send_signal(signal.SIGINT)
        _, err = proc.communicate(timeout=300)
        assert "Traceback" not in err, (phase, err)
        if proc.returncode == 0:
            assert _rows(out) == total, phase  # it finished first, the whole file
            continue
        seen.setdefault(phase, set()).add(proc.returncode)
        assert proc.returncode in (130, -signal.SIGINT), (phase, proc.returncode, err)
        if proc.returncode == 130:
            assert err.strip() == "gaitopt: interrupted", (phase, err)
    # in the work, Python's handler is in place: the CLI's own one-line exit 130
    assert seen.get("first rows") == {130}, seen
