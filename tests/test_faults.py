"""Fault injection: ``kill -9`` at chosen moments during export, sweep and compile.

Each trial starts the real command in a subprocess and sends SIGKILL (to its process group,
so no orphaned compiler lingers) when an observable event of the phase under test happens:
at once (during the imports), when a temporary file or build folder appears, when the
target is replaced, when the output holds some rows. The kill is triggered by the event,
not by a delay measured beforehand, so a loaded machine makes a trial slower but does not
move it into another phase. Afterwards every target must be old, new or absent (never a mix
the reader would accept), and the next run must work. Slow (tens of processes): behind the
``slow`` marker, run by ``.ci/run``.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from collections.abc import Callable
from pathlib import Path

import pytest

from gaitopt.controller import load_table
from gaitopt.core.errors import InputError
from gaitopt.core.robot import load_robot
from gaitopt.model import codegen

pytestmark = pytest.mark.slow

ROOT = Path(__file__).resolve().parents[1]
ENTRY = "import sys; from gaitopt.cli import main; sys.exit(main())"
#: Seconds between two looks for the event (a small fraction of any phase's length).
POLL_S = 0.002


def _env(**extra: str) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT), **extra)


def _run(argv: list[str], env: dict[str, str]) -> subprocess.CompletedProcess[str]:
    return subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)


def _killed_when(argv: list[str], env: dict[str, str], event: Callable[[], bool]) -> bool:
    """Start ``argv``, SIGKILL its process group as soon as ``event()`` is true.

    Returns True when the kill landed (the command had not finished by itself when the event
    was seen), False when it finished first.
    """
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL, start_new_session=True)
    deadline = time.monotonic() + 600
    try:
        while proc.poll() is None and not event():
            if time.monotonic() > deadline:
                raise AssertionError(f"neither the event nor the end of {argv[-1]!r} in 600 s")
            time.sleep(POLL_S)
        if proc.poll() is not None:
            return False
        os.killpg(proc.pid, signal.SIGKILL)
        return proc.wait(timeout=600) == -signal.SIGKILL
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
            proc.wait(timeout=600)


def _at_once() -> bool:
    return True


def test_kill_during_export_leaves_old_new_or_a_refused_pair(tmp_path):
    robot = load_robot()
    old_args = ["export", "--strides", "1", "--Am", "10", "--Om", "5", "--tp", "1.5",
                "--no-hardware-check"]
    new_args = ["export", "--strides", "20"]  # about 8 MB: a long write
    ref = tmp_path / "ref"
    ref.mkdir()
    env = _env()
    proc = _run([sys.executable, "-c", ENTRY, *new_args, "-o", str(ref / "t.csv")], env)
    assert proc.returncode == 0, proc.stderr
    new = {s: (ref / f"t{s}").read_bytes() for s in (".csv", ".json")}
    work = tmp_path / "work"
    work.mkdir()
    target = work / "t.csv"
    old_inode = [0]

    def temporary() -> bool:  # the table's temporary is being written beside the target
        return any(p.name.startswith(".t.csv.") for p in work.iterdir())

    def replaced() -> bool:  # the new table is in place (its sidecar may not be yet)
        try:
            return target.stat().st_ino != old_inode[0]
        except OSError:
            return False

    phases = {"imports": _at_once, "temporary": temporary, "replaced": replaced}
    outcomes, landed = set(), set()
    for phase in [*phases, *phases]:
        subprocess.run([sys.executable, "-c", ENTRY, *old_args, "-o", str(target), "--force"],
                       env=env, check=True, capture_output=True, timeout=600)
        old = {s: target.with_suffix(s).read_bytes() for s in (".csv", ".json")}
        old_inode[0] = target.stat().st_ino
        if _killed_when([sys.executable, "-c", ENTRY, *new_args, "-o", str(target),
                         "--force"], env, phases[phase]):
            landed.add(phase)
        state = tuple("old" if target.with_suffix(s).read_bytes() == old[s] else
                      "new" if target.with_suffix(s).read_bytes() == new[s] else "mixed"
                      for s in (".csv", ".json"))
        assert "mixed" not in state, (phase, state)
        outcomes.add(state)
        if state[0] == state[1]:
            load_table(target, robot)  # a matching pair is accepted
        else:
            with pytest.raises(InputError, match="sidecar"):
                load_table(target, robot)  # new table beside the old sidecar: refused
        assert not [p for p in work.iterdir() if p.suffix not in (".csv", ".json")]
        hidden = [p for p in work.iterdir() if p.name.startswith(".")]
        for p in hidden:  # a killed writer's temporary: it is removed once a day old
            os.utime(p, (time.time() - 2 * 86400,) * 2)
        proc = _run([sys.executable, "-c", ENTRY, *new_args, "-o", str(target), "--force"],
                    env)
        assert proc.returncode == 0, proc.stderr  # the next run works
        assert target.read_bytes() == new[".csv"]
        assert not [p for p in work.iterdir() if p.name.startswith(".")], "stale ones removed"
    assert "imports" in landed and ("old", "old") in outcomes, (landed, outcomes)


def test_kill_during_sweep_then_resume_gives_the_uninterrupted_file(tmp_path):
    args = ["sweep", "--Om", "-5:15:0.25", "--tp", "1:2:0.25", "--chunk-size", "25",
            "--threads", "1"]
    env = _env()
    ref = tmp_path / "ref.csv"
    proc = _run([sys.executable, "-c", ENTRY, *args, "-o", str(ref)], env)
    assert proc.returncode == 0, proc.stderr
    full = ref.read_bytes()
    rows = full.count(b"\n") - 1

    def rows_written(out: Path, n: int) -> Callable[[], bool]:
        def seen() -> bool:
            try:
                return out.read_bytes().count(b"\n") - 1 >= n
            except OSError:
                return False
        return seen

    landed = []
    for k, n in enumerate([0, 1, rows // 2, 0, 1, rows // 2]):
        out = tmp_path / f"s{k}.csv"
        event = _at_once if n == 0 else rows_written(out, n)
        if _killed_when([sys.executable, "-c", ENTRY, *args, "-o", str(out)], env, event):
            landed.append(n)
        if out.exists():  # whole rows of the uninterrupted file, perhaps a partial last one
            part = out.read_bytes()
            assert full.startswith(part[:part.rfind(b"\n") + 1]), n
        proc = _run([sys.executable, "-c", ENTRY, *args, "-o", str(out), "--resume"], env)
        assert proc.returncode == 0, (n, proc.stderr)
        assert out.read_bytes() == full, n
    assert 0 in landed and any(n > 0 for n in landed), landed  # killed mid-sweep too


COMPILE = textwrap.dedent("""
    import casadi as ca
    from gaitopt.model import codegen
    x = ca.SX.sym("x", 8)
    e = x
    for k in range(60):  # a unit whose compile takes a few tenths of a second
        e = ca.sin(e * (1 + k / 100)) + ca.cos(ca.vertcat(e[1:], e[0])) * x
    f = codegen.compiled(ca.Function("fault_toy", [x], [e]))
    assert f.is_a("External"), "not compiled"
    print(float(f(ca.DM.ones(8))[0]))
""")


def test_kill_during_compile_then_the_next_run_works(tmp_path):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    cache = tmp_path / "cache"
    ref = _run([sys.executable, "-c", COMPILE], _env(GAITOPT_CACHE_DIR=str(
        tmp_path / "ref-cache")))
    assert ref.returncode == 0, ref.stderr
    env = _env(GAITOPT_CACHE_DIR=str(cache))

    def building(pattern: str) -> Callable[[], bool]:  # in the compile's temporary folder
        return lambda: any(cache.glob(f"tmp*/{pattern}"))

    phases = {"imports": _at_once, "compiler running": building("unit.c"),
              "library being written": building("fault_toy_*.so")}
    interrupted = set()
    for phase in [*phases, "compiler running", "library being written"]:
        for p in cache.glob("fault_toy_*"):  # each trial compiles afresh
            p.unlink()
        if _killed_when([sys.executable, "-c", COMPILE], env, phases[phase]) and not any(
                cache.glob("fault_toy_*.so")):
            interrupted.add(phase)
        for lib in cache.glob("fault_toy_*.so"):  # a library is complete or not there
            assert codegen._verified(lib) or not Path(f"{lib}.sha256").exists()
        proc = _run([sys.executable, "-c", COMPILE], env)
        assert proc.returncode == 0, (phase, proc.stderr)
        assert "warning" not in proc.stderr.lower(), proc.stderr
        assert proc.stdout == ref.stdout  # the same numbers (same flags, same machine)
        libs = list(cache.glob("fault_toy_*.so"))
        assert len(libs) == 1 and codegen._verified(libs[0])
    # the kill did land inside a compile (the poll sees the build folder within ms of a
    # compile that takes tenths of a second, on a loaded machine longer)
    assert "compiler running" in interrupted, interrupted
