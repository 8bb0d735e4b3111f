"""Free-form optimisation: never worse than the best sinusoid, verified, exported, played.

Slow (IPOPT solves of the free-form NLP): marked ``slow``. The optimisers are built once per
module.
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run

from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gaitfile import load_gait
from gaitopt.core.problem import Problem
from gaitopt.core.robot import load_robot
from gaitopt.export import setpoints, write_setpoints
from gaitopt.optim.pareto import pareto_front
from gaitopt.optim.profiles import Optimizers, best_sinusoid, free_form_from, optimize_gait
from gaitopt.sim.energetics import gait_energetics
from gaitopt.sim.feasibility import check_gait
from gaitopt.sim.freeform import simulate_gait

pytestmark = pytest.mark.slow
ROBOT = load_robot()


@pytest.fixture(scope="module")
def opts():
    return Optimizers(ROBOT)


def _along(sol, heading):
    d = np.array([math.cos(math.radians(heading)), math.sin(math.radians(heading))])
    return float(sol.velocity @ d)


@pytest.mark.parametrize("heading", [90.0, 45.0, 0.0])
def test_free_form_is_never_slower_than_the_best_sinusoid(opts, heading):
    pr = Problem(heading_deg=heading)
    sin = best_sinusoid(pr, "speed", opts)
    ff = free_form_from(pr, sin, "speed", opts, 4, False, 0.25)
    assert sin.success and ff.success, ff.message
    assert isinstance(ff.gait, FreeFormGait)
    assert _along(ff, heading) >= _along(sin, heading) - 1e-9
    assert abs(ff.heading_deg - heading) < 1e-3
    # verified: an independent forward simulation from the upright start reaches the orbit
    assert np.hypot(*(ff.verified_velocity - ff.velocity)) < 2e-3 * ff.speed
    assert ff.stable and ff.periodicity_residual < 1e-8
    # the answer is a gait the robot can play: limits at the true extremes, hardware check
    ff.gait.check_limits(ROBOT)
    check = check_gait(ff.gait, ROBOT)
    assert not check.violations, check.violations
    fig = ff.figures()
    assert fig is not None and fig.energy_per_m_J is not None and fig.energy_per_m_J > 0
    assert fig.peak_wall_force_N > 0


def test_energy_and_wall_force_at_equal_speed(opts):
    """The done-when check: at 0.15 m/s straight up the free-form energy optimum uses no
    more energy per metre than the best sinusoid at that speed, the wall-force optimum has
    no larger peak force; both at the target speed, figures measured by simulation."""
    pr = Problem(heading_deg=90.0, speed=0.15)
    for objective, key in (("energy", "energy_per_m_J"), ("wall-force", "peak_wall_force_N")):
        sin = best_sinusoid(pr, objective, opts)
        ff = free_form_from(pr, sin, objective, opts, 4, False, 0.25)
        assert sin.success and ff.success, ff.message
        a, b = getattr(sin.figures(), key), getattr(ff.figures(), key)
        assert b <= a * (1 + 1e-9), (objective, a, b)
        for s in (sin, ff):
            assert s.gait is not None
            assert _along(s, 90.0) == pytest.approx(0.15, abs=1e-6)
            sim = gait_energetics(s.gait, ROBOT, heading_deg=90.0)
            assert getattr(sim, key) == pytest.approx(getattr(s.figures(), key), rel=1e-9)
        # the sinusoid of the energy objective is no worse than the fastest-gait solve's
        # gait slowed to the target (any sinusoid at 0.15 m/s from the speed solve)
        base = opts.sinusoid().solve(pr)
        assert objective_value_of(base, key) >= a * (1 - 1e-6)


def objective_value_of(sol, key):
    return getattr(gait_energetics(sol.gait, ROBOT, heading_deg=90.0), key)


def test_exported_free_form_optimum_climbs_as_claimed(opts, tmp_path):
    from table_player import play, steady_velocity

    pr = Problem(heading_deg=90.0)
    ff = optimize_gait(pr, ROBOT, free_form=True, harmonics=3, optimizers=opts)
    assert ff.success and isinstance(ff.gait, FreeFormGait)
    path = write_setpoints(setpoints(ff.gait, ROBOT, strides=12), tmp_path / "ff.csv")
    v = steady_velocity(play(path, ROBOT), 4)
    assert np.hypot(*(v - ff.velocity)) < 0.005 * ff.speed, (v, ff.velocity)


def test_cli_free_form_gait_file_json_and_closed_loop(tmp_path, capsys):
    gfile, table = tmp_path / "g.toml", tmp_path / "g.csv"
    code, out, err = run(capsys, "optimize", "--heading", "45", "--free-form", "--harmonics",
                         "2", "--json", "-o", str(gfile), "--export", str(table),
                         "--closed-loop", "--strides", "5")
    assert code == 0, err
    d = json.loads(out)
    for key in ("gait", "speed", "energy_per_m_J", "cost_of_transport", "peak_wall_force_N"):
        assert key in d
    assert d["gait"]["kind"] == "free-form" and d["gait_file"] == str(gfile)
    assert d["cost_of_transport"] > 0
    gait, info = load_gait(gfile)
    assert isinstance(gait, FreeFormGait) and gait.harmonics == 2
    assert d["closed_loop"]["status"] == "success"
    assert d["closed_loop"]["velocity_error"] < 0.05
    # the gait file simulates to the optimiser's orbit
    res = simulate_gait(gait, ROBOT, steps=40)
    assert np.hypot(*(res.velocity - np.array(d["velocity"]))) < 0.01 * d["speed"]
    side = json.loads(table.with_suffix(".json").read_text())
    assert side["gait"]["kind"] == "free-form" and side["gait_start_s"] > 0


def test_pareto_front_both_families(opts, tmp_path, capsys):
    front = pareto_front(90.0, "energy", [0.12, 0.15], ROBOT, harmonics=2, optimizers=opts)
    sin, ffv = front.values("sinusoid"), front.values("free-form")
    assert np.all(np.isfinite(sin)) and np.all(ffv <= sin * (1 + 1e-9))
    text = front.csv_text()
    assert text.splitlines()[0].startswith("speed_m_s,family,status")
    assert len(text.splitlines()) == 1 + 4
    out, png = tmp_path / "f.csv", tmp_path / "f.png"
    code, stdout, err = run(capsys, "pareto", "--heading", "90", "--objective", "wall-force",
                            "--speeds", "0.14:0.15:0.01", "--harmonics", "2", "-o", str(out),
                            "--plot", str(png))
    assert code == 0, err
    assert png.read_bytes()[:4] == b"\x89PNG" and len(out.read_text().splitlines()) == 5
