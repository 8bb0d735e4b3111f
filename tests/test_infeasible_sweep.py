"""Target speeds beyond reach answered from the seeding sweep (issue 21): the same closest gait
as the full multistart, from one polishing start, and never for a reachable target."""

from __future__ import annotations

import math

import numpy as np
import pytest

from gaitopt.core.problem import Problem
from gaitopt.optim import optimizer
from gaitopt.optim.optimizer import GaitOptimizer


@pytest.fixture(scope="module")
def opt():
    return GaitOptimizer()


def vec(g):
    return np.array([g.Am, g.Om, g.phim, g.tp])


@pytest.mark.parametrize("heading,speed", [(90.0, 0.6), (0.0, 0.5)])
def test_far_beyond_reach_is_infeasible_from_the_sweep(opt, monkeypatch, heading, speed):
    problem = Problem(heading_deg=heading, speed=speed)
    early = opt.solve(problem)
    assert early.status == "infeasible" and early.starts_tried == 1, early.message
    assert "seeding sweep" in early.message
    monkeypatch.setattr(optimizer, "SWEEP_REACH_MARGIN", math.inf)  # the full multistart
    full = opt.solve(problem)
    assert full.status == "infeasible" and full.starts_tried == problem.starts
    np.testing.assert_allclose(vec(early.gait), vec(full.gait), rtol=1e-6, atol=1e-6)
    np.testing.assert_allclose(early.velocity, full.velocity, atol=1e-7)
    assert early.verified_velocity is not None
    assert np.allclose(early.verified_velocity, early.velocity, atol=2e-3)


def test_a_reachable_target_takes_the_ordinary_solve(opt, monkeypatch):
    problem = Problem(heading_deg=90.0, speed=0.2)
    ref = opt.solve(problem)
    assert ref.status == "success" and ref.starts_tried == problem.starts
    # a trigger far too eager: the polished gait reaches the target, so the ordinary solve
    # decides, with the same answer
    monkeypatch.setattr(optimizer, "SWEEP_REACH_MARGIN", 0.1)
    sol = opt.solve(problem)
    assert sol.status == "success" and sol.starts_tried == problem.starts
    np.testing.assert_allclose(vec(sol.gait), vec(ref.gait), rtol=1e-6, atol=1e-8)
    assert sol.speed == pytest.approx(0.2, rel=1e-6)
