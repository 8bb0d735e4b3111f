"""Library-level contracts: input validation, the compile cache, documentation."""

from __future__ import annotations

import importlib
import inspect
import math
import os
import pkgutil
import warnings

import casadi as ca
import numpy as np
import pytest

import gaitopt
from gaitopt.core.errors import InputError
from gaitopt.model import codegen


def test_bad_arguments_raise_valueerror_naming_them():
    gait = gaitopt.Gait.from_degrees(0, -5, 180, 2)
    cases = [
        (lambda: gaitopt.simulate(gait, steps=0), "steps"),
        (lambda: gaitopt.simulate(gait, steps=2.0), "steps"),  # type: ignore[arg-type]
        (lambda: gaitopt.simulate(gait, theta_b0=math.nan), "theta_b0"),
        (lambda: gaitopt.simulate(gait, method="euler"), "method"),
        (lambda: gaitopt.Gait.from_degrees(0, -5, 180, 0), "tp"),
        (lambda: gaitopt.Gait.from_degrees(math.nan, -5, 180, 1), "Am"),
        (lambda: gaitopt.Gait.from_degrees(0, -5, "180", 1), "phim"),  # type: ignore[arg-type]
        (lambda: gaitopt.simulate(gaitopt.Gait.from_degrees(10, 30, 180, 1)), "sprawl"),
        (lambda: gaitopt.load_robot("/nonexistent.toml"), "robot file"),
        (lambda: gaitopt.load_robot().replace(mass=3.0), "mass"),
        (lambda: gaitopt.load_robot().replace(m=-1.0), "body.m"),
        (lambda: gaitopt.load_robot().replace(l2=0.01), "l2"),
    ]
    for fn, needle in cases:
        with pytest.raises(ValueError) as info:
            fn()
        assert isinstance(info.value, InputError)
        msg = str(info.value)
        assert needle in msg and "\n" not in msg, msg


def test_compiled_equals_casadi_evaluator():
    gait = gaitopt.Gait.from_degrees(10, 5, 160, 1.3)
    a = gaitopt.simulate(gait)
    b = gaitopt.simulate(gait, use_compiled=False)
    assert np.allclose(a.footholds, b.footholds, atol=1e-12, rtol=0)
    assert np.allclose(a.com, b.com, atol=1e-12, rtol=0)


def _toy(name: str, k: float) -> ca.Function:
    x = ca.SX.sym("x")
    return ca.Function(name, [x], [k * ca.sin(x)])


def test_compile_cache_is_keyed_by_the_model(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    f1 = codegen.compiled(_toy("toy_cache", 2.0))
    libs = sorted(tmp_path.glob("toy_cache_*.so"))
    assert len(libs) == 1 and float(f1(0.5)) == pytest.approx(2 * math.sin(0.5))
    mtime = libs[0].stat().st_mtime_ns
    codegen._loaded.clear()  # as a new process would
    f1b = codegen.compiled(_toy("toy_cache", 2.0))
    assert libs[0].stat().st_mtime_ns == mtime, "an unchanged model is loaded, not recompiled"
    assert float(f1b(0.5)) == pytest.approx(2 * math.sin(0.5))
    f2 = codegen.compiled(_toy("toy_cache", 3.0))  # same name, changed model
    assert len(list(tmp_path.glob("toy_cache_*.so"))) == 2
    assert float(f2(0.5)) == pytest.approx(3 * math.sin(0.5))


def test_portable_and_custom_flags_build_their_own_library(tmp_path, monkeypatch):
    """GAITOPT_PORTABLE_BUILD=1 drops -march=native, GAITOPT_CFLAGS replaces the flags, and
    each set of flags is its own library in the cache (never one built with other flags)."""
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "_loaded", {})
    for var in ("GAITOPT_PORTABLE_BUILD", "GAITOPT_CFLAGS"):
        monkeypatch.delenv(var, raising=False)
    native = codegen.cflags()
    assert "-march=native" in native and "-shared" in native
    monkeypatch.setenv("GAITOPT_PORTABLE_BUILD", "1")
    portable = codegen.cflags()
    assert not any("native" in f for f in portable) and "-shared" in portable
    monkeypatch.setenv("GAITOPT_CFLAGS", "-O1 -DGAITOPT_PROBE='1'")
    custom = codegen.cflags()
    assert custom[:2] == ("-O1", "-DGAITOPT_PROBE=1") and "-shared" in custom
    if codegen.find_compiler() is None:
        pytest.skip("no C compiler on this machine")
    cc = codegen.find_compiler()
    idents = {codegen.build_identity(cc, f) for f in (native, portable, custom)}
    assert len(idents) == 3
    cpu = [ln.strip() for ln in open("/proc/cpuinfo") if ln.startswith(("flags", "Features"))
           ] if os.path.exists("/proc/cpuinfo") else []
    if cpu:  # the CPU's features key a -march=native build only
        assert cpu[0] in codegen.build_identity(cc, native)
        assert cpu[0] not in codegen.build_identity(cc, portable)
    values = []
    for env in ({}, {"GAITOPT_PORTABLE_BUILD": "1"}, {"GAITOPT_CFLAGS": "-O1"}):
        for var in ("GAITOPT_PORTABLE_BUILD", "GAITOPT_CFLAGS"):
            monkeypatch.delenv(var, raising=False)
        for var, value in env.items():
            monkeypatch.setenv(var, value)
        f = codegen.compiled(_toy("toy_flags", 2.0))
        assert f.is_a("External")
        values.append(float(f(0.5)))
    assert len(list(tmp_path.glob("toy_flags_*.so"))) == 3, "one library per set of flags"
    # 2 sin(0.5) through libm: a few ulp apart at most whatever the flags
    assert values == pytest.approx([2 * math.sin(0.5)] * 3, rel=1e-14)


@pytest.mark.parametrize("var,value,needle", [
    ("GAITOPT_PORTABLE_BUILD", "yes", "GAITOPT_PORTABLE_BUILD must be 0 or 1"),
    ("GAITOPT_CFLAGS", "-O2 '-DX", "GAITOPT_CFLAGS cannot be split"),
])
def test_bad_build_switches_are_one_line(monkeypatch, var, value, needle):
    monkeypatch.setenv(var, value)
    with pytest.raises(InputError) as info:
        codegen.cflags()
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_no_compiler_falls_back_with_one_warning(monkeypatch):
    monkeypatch.setattr(codegen, "find_compiler", lambda: None)
    monkeypatch.setattr(codegen, "_warned", False)
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        f = codegen.compiled(_toy("toy_fallback", 2.0))
        g = codegen.compiled(_toy("toy_fallback2", 2.0))
    msgs = [w for w in caught if "compiler" in str(w.message)]
    assert len(msgs) == 1
    assert float(f(0.3)) == pytest.approx(2 * math.sin(0.3)) and float(g(0.3)) == float(f(0.3))


PUBLIC_MODULES = sorted(m.name for m in pkgutil.walk_packages(gaitopt.__path__, "gaitopt.")
                        if not m.name.endswith("__main__"))


@pytest.mark.parametrize("modname", PUBLIC_MODULES)
def test_every_public_function_is_documented(modname):
    mod = importlib.import_module(modname)
    assert mod.__doc__, f"{modname} has no module docstring"
    for name, obj in vars(mod).items():
        if name.startswith("_") or getattr(obj, "__module__", None) != modname:
            continue
        if inspect.isfunction(obj) or inspect.isclass(obj):
            assert inspect.getdoc(obj), f"{modname}.{name} has no docstring"


def test_misspelled_keyword_is_rejected():
    gait = gaitopt.Gait.from_degrees(0, -5, 180, 2)
    with pytest.raises(TypeError):
        gaitopt.simulate(gait, step=4)  # type: ignore[call-arg]  # the misspelling under test


def test_the_faces_type_imports_are_its_lazy_names():
    """The package face imports its names on first use (``_LAZY``); its TYPE_CHECKING block
    tells type checkers the same names from the same modules, so the two cannot drift."""
    import ast

    tree = ast.parse(inspect.getsource(gaitopt))
    block = next(n for n in tree.body if isinstance(n, ast.If)
                 and isinstance(n.test, ast.Name) and n.test.id == "TYPE_CHECKING")
    typed = {a.name: n.module for n in block.body if isinstance(n, ast.ImportFrom)
             for a in n.names}
    assert typed == gaitopt._LAZY
