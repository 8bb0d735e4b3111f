"""The optimiser's NLP by name: terms, blocks, goals, the node check, the motor speeds."""

from __future__ import annotations

import math

import casadi as ca
import numpy as np
import pytest

import gaitopt as g
from gaitopt.core.errors import InputError
from gaitopt.core.problem import Problem
from gaitopt.model import stance
from gaitopt.optim import optimizer, terms
from gaitopt.optim.limits import check_nodes, limits

ROBOT = g.load_robot()


def test_goals_name_existing_terms_and_target_blocks():
    names = {t.name for t in terms.TERMS}
    targets = {b.name for b in terms.BLOCKS if b.target}
    for goal in terms.GOALS.values():
        assert set(goal.weights(Problem(swing_weight=1.0))) <= names, goal.name
        assert set(goal.targets) <= targets, goal.name
    assert len({b.name for b in terms.BLOCKS}) == len(terms.BLOCKS), "block names are unique"


def test_parameter_vector_by_name():
    pr = Problem(heading_deg=30, speed=0.2, swing_weight=0.5, motor_speed_weight=0.25)
    par = terms.parameter_values(terms.GOALS["speed"], pr, ROBOT)

    def get(name: str) -> np.ndarray:
        return par[terms.param_slice(name)]

    assert np.allclose(get("direction"), [math.cos(math.radians(30)), math.sin(math.radians(30))])
    assert get("direction") @ get("normal") == pytest.approx(0.0, abs=1e-15)
    assert get("speed")[0] == 0.2
    assert get("w_swing")[0] == 0.5 and get("w_motor_speed")[0] == 0.25
    assert get("w_fastest")[0] == 0.0, "a speed target does not maximise the speed"
    assert get("phys")[g.model.PHYS_NAMES.index("C")] == ROBOT.C
    with pytest.raises(KeyError):
        terms.param_slice("nope")


def test_terms_against_hand_formulas():
    """The motor-speed term is the sum of squared peak speeds over limits (eq. 15)."""
    Am, tp = math.radians(8), 0.9
    c = terms.Context(gait={"Am": Am, "Om": 0.0, "phim": math.pi, "tp": tp},
                      velocity=ca.DM([0.03, 0.04]), defects=ca.DM.zeros(1),
                      par={"direction": ca.DM([0.0, 1.0]), "normal": ca.DM([-1.0, 0.0]),
                           "speed": 0.0}, robot=ROBOT)
    w = 2 * math.pi / tp
    want = ((ROBOT.Ns * Am * w / ROBOT.sprawl_motor_speed_max) ** 2
            + (ROBOT.N * w / ROBOT.arm_motor_speed_max) ** 2)
    by = {t.name: t for t in terms.TERMS}
    assert float(by["motor_speed"].expr(c)) == pytest.approx(want, rel=1e-12)
    assert float(by["fastest"].expr(c)) == pytest.approx(-0.04 / terms.V_REF)
    assert float(by["closest_heading"].expr(c)) == pytest.approx(-0.8, rel=1e-5)


def test_node_count_checked_against_the_stance_integrator_before_any_build(monkeypatch):
    steps = stance.DEFAULT_SAMPLES * stance.DEFAULT_SUBSTEPS

    def no_build(*a, **k):
        raise AssertionError("the NLP was built before the node count was checked")

    monkeypatch.setattr(optimizer, "stride", no_build)
    bad = next(n for n in range(2, steps) if steps % n)
    with pytest.raises(InputError, match="solver.nodes_per_phase"):
        optimizer.GaitOptimizer(ROBOT, nodes_per_phase=bad)
    with pytest.raises(InputError, match=str(steps)):
        check_nodes(bad)
    Problem(nodes_per_phase=bad)  # plain data: the check is the optimiser's
    check_nodes(steps // 10)


def test_limits_name_what_sets_each_bound():
    lim = limits(Problem(), ROBOT)
    assert lim.by["tp_lo"] == "tp_min" and lim.by["Om_lo"] == "sprawl_min"
    slow = ROBOT.replace(arm_motor_speed_max=ROBOT.N * 2 * math.pi / 0.8)
    lim = limits(Problem(), slow)
    assert lim.tp[0] == pytest.approx(0.8) and lim.by["tp_lo"] == "arm motor speed"
    assert limits(Problem(tp_s=(1.0, 3.0)), ROBOT).by["tp_lo"] == "problem bounds"
