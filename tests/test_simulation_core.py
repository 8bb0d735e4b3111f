"""The batch simulation of the sinusoidal gait, its compiled unit and the caches around it."""

from __future__ import annotations

import math
import os
import shutil
import subprocess
import sys
import textwrap
import warnings

import numpy as np
import pytest

import gaitopt
from gaitopt.core.errors import InputError
from gaitopt.core.results import Status
from gaitopt.core.robot import default_robot_path, load_robot
from gaitopt.model import codegen
from gaitopt.model.params import param_columns
from gaitopt.sim import sinusoid as simulation

ROBOT = load_robot()
DEG = math.pi / 180


def gait_columns(*gaits):
    return np.array([[g.Am, g.Om, g.phim, g.tp] for g in gaits]).T


def test_batch_equals_one_by_one():
    gaits = [gaitopt.Gait.from_degrees(*g) for g in
             ((0, -5, 180, 2), (10, 5, 160, 1.3), (15, 10, 180, 2), (20, 15, 200, 1))]
    thb0 = np.array([0.0, 10.0, -20.0, 5.0]) * DEG
    P = param_columns(gait_columns(*gaits), ROBOT)
    for threads in (1, 2):
        batch = simulation.simulate_batch(P, thb0, steps=9, threads=threads)
        assert batch.success and len(batch) == 4
        for j, g in enumerate(gaits):
            one = gaitopt.simulate(g, ROBOT, steps=9, theta_b0=float(thb0[j]))
            np.testing.assert_allclose(batch.footholds[:, j], one.footholds, rtol=0, atol=1e-13)
            np.testing.assert_allclose(batch.velocity[j], one.velocity, rtol=0, atol=1e-13)


def test_step_counts_are_prefixes_of_each_other():
    """Running the stride loop longer does not change the earlier steps (odd counts too)."""
    gait = gaitopt.Gait.from_degrees(10, 5, 180, 1.5)
    long = gaitopt.simulate(gait, ROBOT, steps=13)
    for steps in (1, 2, 5, 8):
        short = gaitopt.simulate(gait, ROBOT, steps=steps)
        np.testing.assert_array_equal(short.footholds, long.footholds[:steps + 1])
        n = len(short.t)
        np.testing.assert_array_equal(short.com, long.com[:n])
        np.testing.assert_array_equal(short.theta_b, long.theta_b[:n])


def test_failed_points_carry_their_reason_and_the_rest_is_unaffected():
    good = gaitopt.Gait.from_degrees(0, -5, 180, 2)
    cols = gait_columns(good, good, good)
    cols[1, 1] = 80 * DEG  # a degenerate sprawl range
    P = param_columns(cols, ROBOT, {"C": np.array([17.5, 17.5, -1.0])})
    res = simulation.simulate_batch(P, 0.0, steps=4)
    assert res.statuses == [Status.SUCCESS, Status.FAILED, Status.FAILED]
    assert res.status == Status.FAILED and not res.success
    assert "degenerate" in res.messages[1] and res.messages[2].startswith("C = -1")
    assert np.isnan(res.velocity[1:]).all()
    one = gaitopt.simulate(good, ROBOT, steps=4)
    np.testing.assert_allclose(res.velocity[0], one.velocity, atol=1e-14, rtol=0)


def test_bad_settings_are_one_line_errors():
    P = param_columns(gait_columns(gaitopt.Gait.from_degrees(0, -5, 180, 2)), ROBOT)
    for kw, needle in (({"steps": 0}, "steps"), ({"steps": simulation.MAX_STEPS + 1}, "steps"),
                       ({"threads": 0}, "threads"), ({"method": "euler"}, "method")):
        with pytest.raises(InputError, match=needle):
            simulation.simulate_batch(P, **kw)
    with pytest.raises(InputError, match="shape"):
        simulation.simulate_batch(P[:5])


def test_one_library_per_setting_whatever_the_step_count(tmp_path, monkeypatch):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "_loaded", {})
    simulation.simulation_unit.cache_clear()
    monkeypatch.setattr(simulation, "_local", type(simulation._local)())
    try:
        gait = gaitopt.Gait.from_degrees(0, -5, 180, 2)
        for steps in (2, 8, 31, 120):
            assert gaitopt.simulate(gait, ROBOT, steps=steps).success
        libs = sorted(p.name for p in tmp_path.glob("*.so"))
        assert len(libs) == 1 and libs[0].startswith("sim_rk4_20x2_"), libs
        assert (tmp_path / (libs[0] + ".sha256")).exists()
    finally:
        simulation.simulation_unit.cache_clear()


# ------------------------------------------------------------------ the compile cache
def _toy(k: float):
    import casadi as ca

    x = ca.SX.sym("x")
    return ca.Function("toy_damage", [x], [k * ca.sin(x)])


@pytest.mark.parametrize("damage", ["truncate", "garbage", "empty"])
def test_a_damaged_library_is_rebuilt(tmp_path, monkeypatch, damage):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    # Separate processes: one that had the library loaded would crash on the file damaged
    # in place under its mapping (what os.replace in the cache avoids).
    script = textwrap.dedent("""
        import casadi as ca, math
        from gaitopt.model import codegen
        x = ca.SX.sym("x")
        f = codegen.compiled(ca.Function("toy_damage", [x], [2.0 * ca.sin(x)]))
        assert abs(float(f(0.5)) - 2 * math.sin(0.5)) < 1e-12
        assert type(f).__name__ == "Function" and f.is_a("External"), "not compiled"
    """)
    env = dict(os.environ, GAITOPT_CACHE_DIR=str(tmp_path))

    def run():
        return subprocess.run([sys.executable, "-c", script], env=env, capture_output=True,
                              text=True, timeout=300)

    first = run()
    assert first.returncode == 0, first.stderr
    lib = next(tmp_path.glob("toy_damage_*.so"))
    data = lib.read_bytes()
    lib.write_bytes({"truncate": data[:len(data) // 3], "garbage": os.urandom(len(data)),
                     "empty": b""}[damage])
    proc = run()  # must neither crash nor fall back: it rebuilds
    assert proc.returncode == 0, proc.stderr
    assert "warning" not in proc.stderr.lower(), "a damaged library is rebuilt, not bypassed"
    assert lib.read_bytes() != b"" and codegen._verified(lib)


@pytest.mark.parametrize("case", ["read-only dir", "dir is a file"])
def test_an_unwritable_cache_falls_back_with_one_warning(tmp_path, monkeypatch, case):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    if case == "read-only dir":
        target = tmp_path / "ro"
        target.mkdir()
        target.chmod(0o500)
        if os.access(target, os.W_OK):  # root ignores permissions
            target.chmod(0o700)
            pytest.skip("running as root: a read-only folder is still writable")
    else:
        target = tmp_path / "plain-file"
        target.write_text("not a folder")
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(target))
    monkeypatch.setattr(codegen, "_loaded", {})
    monkeypatch.setattr(codegen, "_warned", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        f = codegen.compiled(_toy(3.0))
        g = codegen.compiled(_toy(4.0))
    msgs = [str(w.message) for w in caught]
    assert len(msgs) == 1 and "cache" in msgs[0] and "\n" not in msgs[0], msgs
    assert float(f(0.5)) == pytest.approx(3 * math.sin(0.5))
    assert float(g(0.5)) == pytest.approx(4 * math.sin(0.5))


def test_stale_build_folders_are_removed(tmp_path, monkeypatch):
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "_loaded", {})
    monkeypatch.setattr(codegen, "_swept", set())
    old, new = tmp_path / "tmpold", tmp_path / "tmpnew"
    for d in (old, new):
        d.mkdir()
        (d / "unit.c").write_text("/* left by a killed build */")
    week = 7 * 24 * 3600
    os.utime(old, (os.path.getatime(old) - week, os.path.getmtime(old) - week))
    codegen.compiled(_toy(5.0))
    assert not old.exists() and new.exists()


def test_the_cache_key_names_the_compiler_and_cpu():
    cc = codegen.find_compiler()
    if cc is None:
        pytest.skip("no C compiler on this machine")
    ident = codegen.build_identity(cc)
    version = subprocess.run([cc, "--version"], capture_output=True, text=True).stdout
    assert version.splitlines()[0] in ident
    if "-march=native" in codegen.cflags() and os.path.exists("/proc/cpuinfo"):
        flags = [ln for ln in open("/proc/cpuinfo") if ln.startswith(("flags", "Features"))]
        assert not flags or flags[0].strip() in ident


# ------------------------------------------------------------------ the default robot
def test_the_default_robot_is_read_once_and_again_when_it_changes(tmp_path):
    assert load_robot() is load_robot()
    f = tmp_path / "r.toml"
    shutil.copy(default_robot_path(), f)
    a = load_robot(f)
    assert load_robot(f) is a
    f.write_text(f.read_text().replace("C = 17.5", "C = 20.0"))
    b = load_robot(f)
    assert b.C == 20.0 and a.C == 17.5
