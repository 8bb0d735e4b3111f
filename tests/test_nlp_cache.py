"""The disk cache that spares a new process the graphs (issue 21): compiled libraries found by
their recipe, the gait NLP loaded instead of built, and the main job's imports.

A cache is only worth having if what it loads is what would have been built: the tests run a
second process against the first one's cache and compare its answers with the evaluator's,
and damage the cache to see it rebuilt.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import textwrap

import casadi as ca
import numpy as np
import pytest

from gaitopt.core.gait import Gait
from gaitopt.model import codegen
from gaitopt.optim.nlp_cache import StrideLayout
from gaitopt.optim.shooting import stride

needs_cc = pytest.mark.skipif(codegen.find_compiler() is None, reason="no C compiler")


def _toy(k: float) -> list[ca.Function]:
    x = ca.SX.sym("x")
    return [ca.Function("toy_recipe", [x], [k * ca.sin(x)])]


@needs_cc
def test_a_recipe_finds_its_library_without_building(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "_by_recipe", {})
    built = []

    def build():
        built.append(1)
        return _toy(2.0)

    f = codegen.recipe_library("toy_recipe", {"k": 2}, ["toy_recipe"], build)[0]
    assert built == [1] and f.is_a("External")
    assert float(f(0.5)) == pytest.approx(2 * np.sin(0.5), rel=1e-14)
    codegen._by_recipe.clear()  # as a new process would
    g = codegen.recipe_library("toy_recipe", {"k": 2}, ["toy_recipe"], build)[0]
    assert built == [1], "an indexed recipe must not build its graph again"
    assert float(g(0.5)) == pytest.approx(2 * np.sin(0.5), rel=1e-14)
    # another recipe is another entry (and here, another library)
    codegen.recipe_library("toy_recipe", {"k": 3}, ["toy_recipe"], lambda: _toy(3.0))
    assert len(list((tmp_path / "index").glob("toy_recipe_*.json"))) == 2


@needs_cc
@pytest.mark.parametrize("damage", ["index", "library"])
def test_a_damaged_recipe_entry_is_rebuilt(tmp_path, monkeypatch, damage):
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "_by_recipe", {})
    monkeypatch.setattr(codegen, "_loaded", {})
    codegen.recipe_library("toy_recipe", {"k": 2}, ["toy_recipe"], lambda: _toy(2.0))
    entry = next((tmp_path / "index").glob("toy_recipe_*.json"))
    if damage == "index":
        entry.write_text("{not json")
    else:
        lib = tmp_path / json.loads(entry.read_text())["library"]
        bad = tmp_path / "bad.so"
        bad.write_bytes(b"garbage")
        os.replace(bad, lib)  # a new file: this process keeps its mapping of the old one
    codegen._by_recipe.clear()
    codegen._loaded.clear()
    built: list[int] = []

    def build():
        built.append(1)
        return _toy(2.0)

    f = codegen.recipe_library("toy_recipe", {"k": 2}, ["toy_recipe"], build)[0]
    assert built == [1]
    assert f.is_a("External") and float(f(0.5)) == pytest.approx(2 * np.sin(0.5), rel=1e-14)


def test_the_stride_layout_splits_as_the_transcription():
    tr = stride(4)
    layout = StrideLayout(4, tr.n_z)
    z = np.random.default_rng(1).normal(size=tr.n_z)
    for a, b in zip(tr.split(z), layout.split(z)):
        np.testing.assert_array_equal(a, b)
    parts = tr.split(z)
    np.testing.assert_array_equal(layout.join(*parts), tr.join(*parts))
    np.testing.assert_array_equal(layout.join(*parts), z)


# A second process: the gait NLP from the first one's cache, its answer as JSON.
_SOLVE = textwrap.dedent("""
    import json, sys
    from gaitopt.core.problem import Problem
    from gaitopt.optim.optimizer import GaitOptimizer
    from gaitopt.optim import nlp_cache
    built = []
    orig = nlp_cache.load_or_build
    def spy(*a, **k):
        out = orig(*a, **k)
        built.append(out is not None and out.built is not None)
        return out
    import gaitopt.optim.optimizer as O
    O.load_or_build = spy
    opt = GaitOptimizer(compiled=True)
    sol = opt.solve(Problem(heading_deg=float(sys.argv[1]), starts=3))
    g = sol.gait
    print(json.dumps({"compiled": opt.compiled, "built": built, "status": sol.status,
                      "gait": [g.Am, g.Om, g.phim, g.tp], "v": list(sol.velocity)}))
""")


def _second_process(cache: str, heading: float) -> dict:
    env = dict(os.environ, GAITOPT_CACHE_DIR=cache)
    proc = subprocess.run([sys.executable, "-c", _SOLVE, str(heading)], env=env,
                          capture_output=True, text=True, timeout=900)
    assert proc.returncode == 0, proc.stderr
    return json.loads(proc.stdout.strip().splitlines()[-1])


@needs_cc
@pytest.mark.slow
def test_a_new_process_loads_the_gait_nlp_and_finds_the_evaluators_gait(tmp_path):
    from gaitopt.core.problem import Problem
    from gaitopt.optim.optimizer import GaitOptimizer

    cache = os.environ["GAITOPT_CACHE_DIR"]  # the session's: compiled once for all tests
    _second_process(cache, 60.0)  # makes sure the NLP is in the cache
    out = _second_process(cache, 60.0)
    assert out["compiled"] and out["built"] == [False], "loaded, not built"
    ref = GaitOptimizer().solve(Problem(heading_deg=60.0, starts=3))  # CasADi's evaluator
    assert out["status"] == ref.status == "success" and isinstance(ref.gait, Gait)
    np.testing.assert_allclose(out["gait"], np.array([ref.gait.Am, ref.gait.Om, ref.gait.phim,
                                                      ref.gait.tp]), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(out["v"], ref.velocity, atol=1e-8)
    # a damaged oracle is rebuilt (and rewritten), never a crash or a wrong NLP
    for f in (os.path.join(cache, "nlp", n) for n in os.listdir(os.path.join(cache, "nlp"))):
        if f.endswith(".casadi"):
            with open(f, "wb") as fh:
                fh.write(b"\x00garbage")
    again = _second_process(cache, 60.0)
    assert again["built"] == [True]
    np.testing.assert_allclose(again["gait"], out["gait"], rtol=1e-9, atol=1e-10)
    assert _second_process(cache, 60.0)["built"] == [False]


_IMPORTS = textwrap.dedent("""
    import json, sys
    from gaitopt.cli.app import main
    code = main(["optimize", "--json", "--starts", "1", "--no-hardware-limits"])
    heavy = sorted(m for m in sys.modules if m.split(".")[0] == "matplotlib"
                   or m.startswith(("gaitopt.sweep", "gaitopt.fit", "gaitopt.plan",
                                    "gaitopt.sim.closedloop", "gaitopt.controller.loop")))
    print("IMPORTED " + json.dumps({"code": code, "heavy": heavy}))
""")


@needs_cc
@pytest.mark.slow
def test_the_main_job_imports_nothing_it_does_not_use():
    proc = subprocess.run([sys.executable, "-c", _IMPORTS], capture_output=True, text=True,
                          timeout=900, env=dict(os.environ))
    lines = [ln for ln in proc.stdout.splitlines() if ln.startswith("IMPORTED ")]
    assert lines, proc.stderr
    out = json.loads(lines[-1][len("IMPORTED "):])
    assert out["code"] == 0, proc.stderr
    assert out["heavy"] == [], f"optimize --json imported {out['heavy']}"


def test_one_subcommand_parses_as_in_the_whole_parser():
    import argparse

    from gaitopt.cli.app import COMMAND_MODULES, build_parser

    def subparsers(parser: argparse.ArgumentParser) -> dict[str, argparse.ArgumentParser]:
        act = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
        return dict(act.choices)

    full = subparsers(build_parser())
    assert set(full) == set(COMMAND_MODULES), "every command is mapped to its module"
    for name in full:
        alone = subparsers(build_parser([name, "--help"]))
        siblings = {n for n, m in COMMAND_MODULES.items() if m == COMMAND_MODULES[name]}
        assert name in alone and set(alone) <= siblings  # its module's commands only
        a = [(tuple(x.option_strings), x.dest, x.default) for x in full[name]._actions]
        b = [(tuple(x.option_strings), x.dest, x.default) for x in alone[name]._actions]
        assert a == b, name
    # a word that is no command gets the whole parser (and argparse's own error)
    assert set(subparsers(build_parser(["bogus"]))) == set(full)


_CONSOLE = textwrap.dedent("""
    import atexit, sys
    marker = sys.argv[1]
    atexit.register(lambda: open(marker, "w").write("exit functions ran"))
    sys.argv = ["gaitopt"] + sys.argv[2:]
    from gaitopt.cli import main
    sys.exit(main())
""")


@pytest.mark.parametrize("argv,code", [(["optimize", "--speed", "-1"], 2),
                                       (["simulate", "--steps", "2", "--json"], 0)])
def test_the_console_entry_ends_with_its_status_output_and_exit_functions(tmp_path, argv,
                                                                           code):
    marker = tmp_path / "atexit.txt"
    proc = subprocess.run([sys.executable, "-c", _CONSOLE, str(marker), *argv],
                          capture_output=True, text=True, timeout=600)
    assert proc.returncode == code, proc.stderr
    assert marker.read_text() == "exit functions ran"
    if code == 0:
        assert json.loads(proc.stdout)["status"] == "success"
    else:
        assert proc.stderr.count("\n") == 1 and "--speed" in proc.stderr
