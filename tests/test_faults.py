"""Fault injection: ``kill -9`` at random moments during export, sweep and compile.

Each trial starts the real command in a subprocess and sends SIGKILL after a random delay
(seeded, spread over the command's whole run: imports, work and writes). Afterwards every
target must be old, new or absent (never a mix the reader would accept), and the next run
must work. Ten trials each.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

from gaitopt.controller import load_table
from gaitopt.core.errors import InputError
from gaitopt.core.robot import load_robot
from gaitopt.model import codegen

ROOT = Path(__file__).resolve().parents[1]
TRIALS = 10
ENTRY = "import sys; from gaitopt.cli import main; sys.exit(main())"


def _env(**extra: str) -> dict[str, str]:
    return dict(os.environ, PYTHONPATH=str(ROOT), **extra)


def _timed(argv: list[str], env: dict[str, str]) -> float:
    t0 = time.perf_counter()
    proc = subprocess.run(argv, env=env, capture_output=True, text=True, timeout=600)
    assert proc.returncode == 0, proc.stderr
    return time.perf_counter() - t0


def _killed(argv: list[str], env: dict[str, str], delay: float) -> int:
    proc = subprocess.Popen(argv, env=env, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    time.sleep(delay)
    proc.send_signal(signal.SIGKILL)
    return proc.wait(timeout=600)


def _delays(seed: int, total: float) -> np.ndarray:
    return np.random.default_rng(seed).uniform(0.0, total * 1.1, TRIALS)


def test_kill_during_export_leaves_old_new_or_a_refused_pair(tmp_path):
    robot = load_robot()
    old_args = ["export", "--strides", "1", "--Am", "10", "--Om", "5", "--tp", "1.5",
                "--no-hardware-check"]
    new_args = ["export", "--strides", "20"]  # about 8 MB: a long write
    ref = tmp_path / "ref"
    ref.mkdir()
    env = _env()
    total = _timed([sys.executable, "-c", ENTRY, *new_args, "-o", str(ref / "t.csv")], env)
    new = {s: (ref / f"t{s}").read_bytes() for s in (".csv", ".json")}
    work = tmp_path / "work"
    work.mkdir()
    target = work / "t.csv"
    outcomes = set()
    for delay in _delays(1, total):
        subprocess.run([sys.executable, "-c", ENTRY, *old_args, "-o", str(target), "--force"],
                       env=env, check=True, capture_output=True, timeout=600)
        old = {s: target.with_suffix(s).read_bytes() for s in (".csv", ".json")}
        _killed([sys.executable, "-c", ENTRY, *new_args, "-o", str(target), "--force"], env,
                delay)
        state = tuple("old" if target.with_suffix(s).read_bytes() == old[s] else
                      "new" if target.with_suffix(s).read_bytes() == new[s] else "mixed"
                      for s in (".csv", ".json"))
        assert "mixed" not in state, (delay, state)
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
        proc = subprocess.run([sys.executable, "-c", ENTRY, *new_args, "-o", str(target),
                               "--force"], env=env, capture_output=True, text=True,
                              timeout=600)
        assert proc.returncode == 0, proc.stderr  # the next run works
        assert target.read_bytes() == new[".csv"]
        assert not [p for p in work.iterdir() if p.name.startswith(".")], "stale ones removed"
    assert ("old", "old") in outcomes or ("new", "new") in outcomes


def test_kill_during_sweep_then_resume_gives_the_uninterrupted_file(tmp_path):
    args = ["sweep", "--Om", "-5:15:0.25", "--tp", "1:2:0.25", "--chunk-size", "25",
            "--threads", "1"]
    env = _env()
    ref = tmp_path / "ref.csv"
    total = _timed([sys.executable, "-c", ENTRY, *args, "-o", str(ref)], env)
    full = ref.read_bytes()
    for k, delay in enumerate(_delays(2, total)):
        out = tmp_path / f"s{k}.csv"
        _killed([sys.executable, "-c", ENTRY, *args, "-o", str(out)], env, delay)
        if out.exists():
            assert full.startswith(out.read_bytes()[:out.read_bytes().rfind(b"\n") + 1])
        proc = subprocess.run([sys.executable, "-c", ENTRY, *args, "-o", str(out), "--resume"],
                              env=env, capture_output=True, text=True, timeout=600)
        assert proc.returncode == 0, (delay, proc.stderr)
        assert out.read_bytes() == full, delay


COMPILE = textwrap.dedent("""
    import casadi as ca
    from gaitopt.model import codegen
    x = ca.SX.sym("x", 8)
    e = x
    for k in range(200):  # a unit that takes a second or two to compile
        e = ca.sin(e * (1 + k / 100)) + ca.cos(ca.vertcat(e[1:], e[0])) * x
    f = codegen.compiled(ca.Function("fault_toy", [x], [e]))
    assert f.is_a("External"), "not compiled"
    print(float(f(ca.DM.ones(8))[0]))
""")


def test_kill_during_compile_then_the_next_run_works(tmp_path):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    cache = tmp_path / "cache"
    ref = subprocess.run([sys.executable, "-c", COMPILE], env=_env(GAITOPT_CACHE_DIR=str(
        tmp_path / "ref-cache")), capture_output=True, text=True, timeout=600)
    assert ref.returncode == 0, ref.stderr
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-c", COMPILE], env=_env(GAITOPT_CACHE_DIR=str(
        tmp_path / "timing-cache")), capture_output=True, timeout=600, check=True)
    total = time.perf_counter() - t0
    env = _env(GAITOPT_CACHE_DIR=str(cache))
    for delay in _delays(3, total):
        for p in cache.glob("fault_toy_*"):  # each trial compiles afresh
            p.unlink()
        _killed([sys.executable, "-c", COMPILE], env, delay)
        for lib in cache.glob("fault_toy_*.so"):  # a library is complete or not there
            assert codegen._verified(lib) or not Path(f"{lib}.sha256").exists()
        proc = subprocess.run([sys.executable, "-c", COMPILE], env=env, capture_output=True,
                              text=True, timeout=600)
        assert proc.returncode == 0, (delay, proc.stderr)
        assert "warning" not in proc.stderr.lower(), proc.stderr
        assert proc.stdout == ref.stdout  # the same numbers
        libs = list(cache.glob("fault_toy_*.so"))
        assert len(libs) == 1 and codegen._verified(libs[0])
