"""The robust NLP's scenarios as one mapped stride (issue 21): the constraint Jacobian that
IPOPT is handed, assembled from the mapped scenario Jacobians, against CasADi's own Jacobian
of the constraints, and the NLP's graph against the number of scenarios."""

from __future__ import annotations

import casadi as ca
import numpy as np
import pytest

from gaitopt import model
from gaitopt.core.robot import load_robot
from gaitopt.optim.robust import RobustNLP

ROBOT = load_robot()


@pytest.fixture(scope="module")
def nlp3():
    return RobustNLP(ROBOT, 4, 3)


def _point(nlp: RobustNLP, seed: int = 0) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    z = np.concatenate([[0.15, 0.05, 3.0, 0.8, 0.2, 0.05],
                        rng.normal(0.0, 0.3, nlp.n_z - model.N_GAIT - 2)])
    phys = [model.phys_vector(ROBOT.replace(F=f * ROBOT.F)) for f in (0.8, 1.0, 1.2)]
    par = np.concatenate([[0.6, 0.8, -0.8, 0.6, 1.0, 0.0], *phys])
    return z, par


def test_the_assembled_jacobian_is_casadis(nlp3):
    z, par = _point(nlp3)
    g, J = nlp3.solver.get_function("nlp_jac_g")(z, par)
    ref = ca.Function("ref", [nlp3.z, nlp3.par], [ca.jacobian(nlp3._nlp["g"], nlp3.z)])
    want = np.array(ca.densify(ref(z, par)))
    got = np.array(ca.densify(J))
    assert got.shape == want.shape == (nlp3.rows.total, nlp3.n_z)
    np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-9 * max(1.0, np.abs(want).max()))
    np.testing.assert_allclose(np.array(g).ravel(), np.array(nlp3.g(z, par)).ravel(),
                               rtol=1e-12, atol=1e-12)


def test_each_scenario_sees_its_own_physics(nlp3):
    """Scenario k's rows change with its own physical parameters only."""
    z, par = _point(nlp3)
    g0 = np.array(nlp3.g(z, par)).ravel()
    bumped = par.copy()
    n_phys = len(model.PHYS_NAMES)
    bumped[6 + n_phys + model.PHYS_NAMES.index("C")] *= 1.5  # scenario 2's damping
    g1 = np.array(nlp3.g(z, bumped)).ravel()
    for k in range(3):
        sl = nlp3.rows.slices[f"defects[{k}]"]
        moved = not np.allclose(g0[sl], g1[sl])
        assert moved == (k == 1), k


def test_the_graph_does_not_grow_with_the_scenarios(nlp3):
    nine = RobustNLP(ROBOT, 4, 9)
    a = ca.Function("g3", [nlp3.z, nlp3.par], [nlp3._nlp["g"]]).n_nodes()
    b = ca.Function("g9", [nine.z, nine.par], [nine._nlp["g"]]).n_nodes()
    assert b < 1.5 * a, (a, b)  # an unrolled NLP would be 3x
    per = nlp3._scenario_rows.total + 3  # its rows, worst case, two tolerance rows
    assert nine.rows.total - nlp3.rows.total == 6 * per


def _unrolled_g(nlp: RobustNLP) -> ca.Function:
    """The robust constraints built the way they were before the map: one stride per
    scenario, each with its own context, stacked in the same order (gait rows, each
    scenario's blocks, worst case, tolerance)."""
    from gaitopt.optim import terms
    from gaitopt.optim.shooting import stride

    K, M = nlp.K, nlp.nodes
    w = ca.MX.sym("w", model.N_GAIT)
    t, s = ca.MX.sym("t"), ca.MX.sym("s")
    strides = [stride(M, w, tag=f"_{k}") for k in range(K)]
    d, n = ca.MX.sym("direction", 2), ca.MX.sym("normal", 2)
    w_t, w_s = ca.MX.sym("w_t"), ca.MX.sym("w_s")
    par = ca.vertcat(d, n, w_t, w_s, *[tr.phys for tr in strides])
    z = ca.vertcat(w, t, s, *[ca.vertcat(ca.vec(tr.XL), ca.vec(tr.XR)) for tr in strides])
    ctxs = [terms.Context.of(tr, {"direction": d, "normal": n, "speed": 0.0,
                                  "phys": tr.phys}, ROBOT) for tr in strides]
    gait_blocks = tuple(b for b in terms.BLOCKS if not b.per_scenario and not b.target)
    exprs = [terms.constraints(ctxs[0], gait_blocks)[0]]
    for c in ctxs:
        exprs.append(terms.constraints(c, tuple(b for b in terms.BLOCKS if b.per_scenario))[0])
    exprs.append(ca.vertcat(*[t - c.along for c in ctxs]))
    exprs.append(ca.vertcat(*[ca.vertcat(c.across - s * c.along, -c.across - s * c.along)
                              for c in ctxs]))
    return ca.Function("unrolled", [z, par], [ca.vertcat(*exprs)])


def test_the_mapped_constraints_are_the_unrolled_ones(nlp3):
    z, par = _point(nlp3, seed=4)
    want = np.array(_unrolled_g(nlp3)(z, par)).ravel()
    got = np.array(nlp3.g(z, par)).ravel()
    assert got.shape == want.shape
    np.testing.assert_allclose(got, want, rtol=1e-12, atol=1e-12)
