"""The gait NLP compiled to C (gaitopt.optim.compiled_nlp) against CasADi's evaluator.

Two evaluation paths of one NLP: the MX graph's functions generated to C and compiled, and
the graph expanded to scalar operations in CasADi's virtual machine. They must give the same
numbers, the same solutions, and the compiled one must fall back when it cannot compile.
"""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from gaitopt.core.problem import Problem
from gaitopt.model import codegen
from gaitopt.optim import terms
from gaitopt.optim.compiled_nlp import NLP_FUNCTIONS
from gaitopt.optim.optimizer import GaitOptimizer


def vec(gait):
    return np.array([gait.Am, gait.Om, gait.phim, gait.tp])


@pytest.fixture(scope="module")
def pair():
    """The evaluator's optimiser and the compiled one for the paper's robot."""
    return GaitOptimizer(), GaitOptimizer(compiled=True)


def test_compiled_functions_equal_the_evaluators(pair):
    vm, cc = pair
    assert cc.compiled and not vm.compiled
    rng = np.random.default_rng(3)
    z = np.concatenate([[0.2, 0.05, 3.0, 1.2], rng.normal(0, 0.3, vm._stride.n_z - 4)])
    p = terms.parameter_values(terms.GOALS["fastest"], Problem(heading_deg=60), vm.robot)
    for name in NLP_FUNCTIONS:
        a = vm._solver.get_function(name)(z, p)
        b = cc._solver.get_function(name)(z, p)
        assert cc._solver.get_function(name).is_a("External"), name
        for x, y in zip(a if isinstance(a, tuple) else (a,), b if isinstance(b, tuple) else (b,)):
            x, y = np.array(ca.densify(x)), np.array(ca.densify(y))
            assert x.shape == y.shape
            np.testing.assert_allclose(y, x, rtol=1e-10, atol=1e-10 * max(1, np.abs(x).max()))


@pytest.mark.parametrize("heading", [90.0, 30.0])
def test_compiled_solver_finds_the_same_gait(pair, heading):
    vm, cc = pair
    a, b = (o.solve(Problem(heading_deg=heading)) for o in pair)
    assert a.status == b.status == "success"
    # The two paths agree to rounding per evaluation (above), so IPOPT may take other
    # iterates (and another number of them) but stops within its tol 1e-9 of the same
    # optimum on both: rtol 1e-6 on the gait leaves room for the optimum's conditioning and
    # is far below the distance between distinct local optima (degrees, tenths of a second).
    np.testing.assert_allclose(vec(b.gait), vec(a.gait), rtol=1e-6, atol=1e-8)
    np.testing.assert_allclose(b.velocity, a.velocity, atol=1e-8)
    np.testing.assert_allclose(np.abs(b.floquet_multipliers), np.abs(a.floquet_multipliers),
                               atol=1e-7)
    assert b.peak_voltage_V == pytest.approx(a.peak_voltage_V, rel=1e-7)
    # A warm re-solve from a neighbour 5 deg away is one IPOPT start (no multistart) and
    # lands on the cold answer. Its iteration count is not compared: it differs between
    # CPUs, BLAS kernels and builds (33 warm vs 29 cold was seen on an AMD EPYC Zen 2).
    w = cc.solve(Problem(heading_deg=heading), warm=cc.solve(Problem(heading_deg=heading - 5)))
    assert w.success and w.starts_tried == 1 and len(w.iterations) == 1
    np.testing.assert_allclose(vec(w.gait), vec(a.gait), rtol=1e-6, atol=1e-8)


def test_without_a_compiler_it_uses_the_evaluator(monkeypatch):
    monkeypatch.setenv("GAITOPT_NO_COMPILE", "1")
    opt = GaitOptimizer(compiled=True)
    assert not opt.compiled
    assert not opt._solver.get_function("nlp_jac_g").is_a("External")
    assert opt.solve(Problem(heading_deg=90)).status == "success"


def test_the_compile_is_announced_once(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    monkeypatch.setattr(codegen, "_loaded", {})
    x = ca.SX.sym("x", 2)
    f = ca.Function("announce_probe", [x], [ca.sin(x) * 3])
    said = []
    codegen.compiled_library("announce_probe", [f], lambda: said.append(1))
    codegen._loaded.clear()  # a second process: the library comes from the disk cache
    out = codegen.compiled_library("announce_probe", [f], lambda: said.append(2))
    assert said == [1]
    assert out[0].is_a("External")
