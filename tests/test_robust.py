"""Robust gaits: one gait for several model scenarios (the resistance F, C over a box),
checked by simulating each scenario with the independent scipy model."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy_model as ref
from cli_run import run

import gaitopt as g
from gaitopt.core.errors import InputError
from gaitopt.core.problem import Problem, box_scenarios, load_problem, parse_robust
from gaitopt.optim.optimizer import GaitOptimizer
from gaitopt.optim.robust import scenario_robot

ROBOT = g.load_robot()
BOX = parse_robust("F=0.7:1.3,C=0.7:1.3")


@pytest.fixture(scope="module")
def opt():
    return GaitOptimizer(ROBOT)


def scipy_velocity(gait, robot, steps=24):
    """Steady velocity over the second half of an independent scipy run (m/s)."""
    fh = ref.footholds(gait.Am, gait.Om, gait.phim, gait.tp, robot, steps=steps,
                       rtol=1e-9, atol=1e-11)
    return (fh[-1] - fh[steps // 2]) / ((steps - steps // 2) * gait.tp / 2)


def heading_error(v, heading):
    return abs((math.degrees(math.atan2(v[1], v[0])) - heading + 180) % 360 - 180)


def test_box_has_its_corners_and_centre():
    assert len(BOX) == 5
    assert (("C", 1.0), ("F", 1.0)) in BOX and (("C", 0.7), ("F", 1.3)) in BOX
    assert len(box_scenarios({"F": (0.8, 1.2), "C": (1, 1), "m": (0.9, 1.1)})) == 4 + 1
    with pytest.raises(InputError, match="robust"):
        parse_robust("F=0.7-1.3")
    with pytest.raises(InputError, match="kt"):
        scenario_robot(ROBOT, (("kt", 0.8),))


@pytest.fixture(scope="module")
def lateral(opt):
    return opt.solve(Problem(heading_deg=0, robust=BOX)), opt.solve(Problem(heading_deg=0))


def test_robust_gait_keeps_every_scenario_on_the_heading(lateral):
    sol, _ = lateral
    assert sol.status == "success", sol.message
    assert len(sol.scenarios) == 5 and sol.stable
    for sc in sol.scenarios:
        robot = scenario_robot(ROBOT, tuple(sc.factors.items()))
        v = scipy_velocity(sol.gait, robot)  # the independent model, each scenario
        assert heading_error(v, 0) <= sol.heading_tol_deg + 0.05
        assert v[0] >= sol.worst_speed * (1 - 0.01)
        assert np.allclose(v, sc.velocity, atol=2e-3 * max(np.hypot(*v), 0.05))
        assert all(abs(m) < 1 for m in sc.floquet_multipliers)
    assert sol.worst_heading_error_deg <= sol.heading_tol_deg + 1e-6


def test_nominal_optimum_misses_the_tolerance_and_robustness_costs_speed(lateral):
    sol, nominal = lateral
    errs = [heading_error(scipy_velocity(nominal.gait, scenario_robot(ROBOT, sc)), 0)
            for sc in BOX]
    assert max(errs) > 2 * sol.heading_tol_deg, "the nominal gait drifts off in some scenario"
    assert sol.worst_speed < nominal.speed
    tol = {a.name: a for a in sol.active_constraints}["heading_tol"]
    assert tol.sensitivity > 0, "a wider tolerance buys speed"


@pytest.mark.slow  # about 20 s: the robust NLP's closest-tolerance solve
def test_unreachable_tolerance_is_infeasible_with_the_smallest_one(capsys):
    code, out, err = run(capsys, "optimize", "--heading", "0", "--robust", "C=0.7:1.3",
                         "--heading-tol", "0.5", "--json", "--starts", "2", "--problem",
                         str(Path(__file__).parent / "data" / "short_period.toml"))
    obj = json.loads(out)
    assert code == 3 and obj["status"] == "infeasible" and obj["gait"] is not None
    rb = obj["robust"]
    assert rb["smallest_tol_deg"] > 0.5 and "smallest tolerance" in obj["message"]
    assert rb["worst_heading_error_deg"] == pytest.approx(rb["smallest_tol_deg"], abs=1e-3)
    gait = g.Gait.from_degrees(*(obj["gait"][k] for k in ("Am", "Om", "phim", "tp")))
    errs = [heading_error(scipy_velocity(gait, scenario_robot(ROBOT, sc)), 0)
            for sc in parse_robust("C=0.7:1.3")]
    assert max(errs) == pytest.approx(rb["smallest_tol_deg"], abs=0.05)


def test_problem_file_robust_table(tmp_path):
    p = tmp_path / "r.toml"
    p.write_text('description = "x"\n[target]\nheading_deg = 30\n[robust]\nheading_tol_deg = 2\n'
                 'box = { F = [0.8, 1.2], C = [0.9, 1.1] }\n')
    pr = load_problem(p)
    assert len(pr.robust) == 5 and pr.heading_tol_deg == 2
    p.write_text('[robust]\nscenarios = [{ F = 0.7 }, { C = 1.3, F = 1.1 }]\n')
    assert load_problem(p).robust == ((("F", 0.7),), (("C", 1.3), ("F", 1.1)))
    p.write_text('[robust]\nscenarios = [{ F = -1 }]\n')
    with pytest.raises(InputError, match="F"):
        load_problem(p)


def test_cli_robust_json(capsys):
    code, out, err = run(capsys, "optimize", "--heading", "90", "--robust", "C=0.7:1.3",
                         "--heading-tol", "2", "--json", "--starts", "1")
    assert code == 0, err
    rb = json.loads(out)["robust"]
    assert rb["heading_tol_deg"] == 2 and len(rb["scenarios"]) == 3
    for sc in rb["scenarios"]:
        assert {"factors", "velocity", "heading_deg", "floquet_multipliers"} <= set(sc)
        assert abs(sc["heading_deg"] - 90) <= 2 + 1e-6


@pytest.mark.parametrize("argv,needle", [
    (["--robust", "kt=0.7:1.3"], "kt"), (["--robust", "F=a:b"], "--robust"),
    (["--robust", "F=0.7:1.3", "--heading-tol", "0"], "--heading-tol"),
    (["--robust", "F=0.7:1.3", "--speed", "0.1"], "robust")])
def test_cli_robust_bad_input(capsys, argv, needle):
    code, out, err = run(capsys, "optimize", *argv)
    assert code == 2 and out == "" and needle in err and len(err.strip().splitlines()) == 1
