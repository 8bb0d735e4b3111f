"""Gait optimisation: targets met in independent simulation, periodic, bounded, checked."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest
import scipy_model as ref  # the independent scipy implementation
from cli_run import run
from scipy.integrate import solve_ivp

import gaitopt as g
from gaitopt.core.problem import Problem, load_problem
from gaitopt.optim.optimizer import GaitOptimizer, limits

ROOT = Path(__file__).resolve().parents[1]
ROBOT = g.load_robot()


@pytest.fixture(scope="module")
def opt():
    return GaitOptimizer(ROBOT)


def scipy_steady_velocity(gait, steps=24):
    """Steady velocity over the second half of an independent scipy run (m/s)."""
    fh = ref.footholds(gait.Am, gait.Om, gait.phim, gait.tp, ROBOT, steps=steps,
                       rtol=1e-9, atol=1e-11)
    half = steps // 2
    return (fh[-1] - fh[half]) / ((steps - half) * gait.tp / 2)


def heading_error(v, heading_deg):
    return abs((math.degrees(math.atan2(v[1], v[0])) - heading_deg + 180) % 360 - 180)


def assert_within_bounds(sol, problem):
    lim = limits(problem, ROBOT)
    gt = sol.gait
    eps = 1e-7
    assert lim.Am[0] - eps <= gt.Am <= lim.Am[1] + eps
    assert lim.tp[0] - eps <= gt.tp <= lim.tp[1] + eps
    assert gt.Om - gt.Am >= ROBOT.sprawl_min - eps, "robot's minimum sprawl (-5 deg)"
    assert gt.Om + gt.Am <= ROBOT.sprawl_max + eps
    arm = ROBOT.N * 2 * math.pi / gt.tp
    sprawl = ROBOT.Ns * gt.Am * 2 * math.pi / gt.tp
    assert arm <= ROBOT.arm_motor_speed_max * (1 + 1e-6)
    assert sprawl <= ROBOT.sprawl_motor_speed_max * (1 + 1e-6)


TARGETS = [(90, None), (45, None), (-45 + 180, None), (0, 0.1), (180, 0.1), (90, 0.1),
           (45, 0.05), (-30, None)]


@pytest.mark.parametrize("heading,speed", TARGETS)
def test_target_met_in_independent_simulation(opt, heading, speed):
    problem = Problem(heading_deg=heading, speed=speed)
    sol = opt.solve(problem)
    assert sol.status == "success", sol.message
    v = scipy_steady_velocity(sol.gait)
    assert heading_error(v, heading) < 1.0
    want = sol.speed if speed is None else speed
    assert math.hypot(*v) == pytest.approx(want, rel=0.02)
    assert sol.periodicity_residual < 1e-8
    assert_within_bounds(sol, problem)
    assert sol.starts_converged >= 1 and sol.starts_tried == problem.starts
    # the optimiser's own verification agrees with the orbit
    assert np.allclose(sol.verified_velocity, sol.velocity, atol=2e-3)


def scipy_stride(gait, x0):
    """One stride of the scipy model from left-stance state x0 at t = 0."""
    md = ref.Model.make(gait.Am, gait.Om, gait.phim, gait.tp, ROBOT)
    x, hand = np.asarray(x0, float), np.zeros(2)
    for k, side in enumerate((ref.LEFT, ref.RIGHT)):
        ta, tb = k * gait.tp / 2, (k + 1) * gait.tp / 2
        sol = solve_ivp(lambda t, y, s=side: ref.stance_rhs(md, s, t, y), (ta, tb), x,
                        method="DOP853", rtol=1e-11, atol=1e-12)
        x, hand = ref.reset(md, side, tb, sol.y[:, -1], hand)
    return x


@pytest.mark.parametrize("heading", [90, 45])
def test_floquet_multipliers_match_finite_differences_of_scipy(opt, heading):
    sol = opt.solve(Problem(heading_deg=heading))
    x_star = sol.orbit["XL"][:, 0]
    # the optimised node state is (to RK4 accuracy) a fixed point of the scipy stride map
    assert np.allclose(scipy_stride(sol.gait, x_star), x_star, atol=1e-3)
    h = 1e-5
    J = np.column_stack([(scipy_stride(sol.gait, x_star + h * e)
                          - scipy_stride(sol.gait, x_star - h * e)) / (2 * h)
                         for e in np.eye(2)])
    mags = np.sort(np.abs(np.linalg.eigvals(J)))
    assert np.allclose(np.sort(np.abs(sol.floquet_multipliers)), mags, atol=5e-3)
    assert sol.stable == bool(np.all(mags < 1))


def test_fastest_vertical_beats_a_brute_force_grid(opt):
    # the kinematic bounds only: the grid below knows nothing of motor effort or claws
    problem = Problem(heading_deg=90, hardware_limits=False)
    sol = opt.solve(problem)
    lim = limits(problem, ROBOT)
    best = -np.inf
    for Am in np.radians([0, 4, 8, 12]):
        for Om in np.linspace(lim.Om[0], lim.Om[1], 9):
            for phim in np.radians([0, 90, 180, 270]):
                for tp in np.linspace(lim.tp[0], lim.tp[1], 8):
                    if (Om - Am < lim.sprawl[0] or Om + Am > lim.sprawl[1]
                            or ROBOT.Ns * Am * 2 * np.pi / tp > lim.sprawl_speed_max):
                        continue
                    r = g.simulate(g.Gait(Am, Om, phim, tp), ROBOT, steps=32)
                    if not r.success:
                        continue
                    # steady: the second half of the run (the transient decays as |lambda|^k)
                    v = (r.footholds[-1] - r.footholds[16]) / (16 * tp / 2)
                    if heading_error(v, 90) < 1.0:
                        best = max(best, v[1])
    assert np.isfinite(best)
    assert sol.velocity[1] >= best - 1e-4


def test_unreachable_speed_is_infeasible_with_closest(opt):
    sol = opt.solve(Problem(heading_deg=90, speed=3.0))
    assert sol.status == "infeasible"
    fastest = opt.solve(Problem(heading_deg=90))
    assert sol.speed == pytest.approx(fastest.speed, rel=1e-3), "closest = the fastest"


def test_unreachable_heading_is_infeasible_with_closest_heading(opt):
    # without swing (Am <= 2 deg) and little offset the robot cannot go sideways
    problem = Problem(heading_deg=0, Am_deg=(0, 2), Om_deg=(-5, 0), starts=2)
    sol = opt.solve(problem)
    assert sol.status == "infeasible" and "closest" in sol.message
    assert sol.gait is not None and heading_error(sol.velocity, 0) > 5


def test_regularisation_gives_a_gentler_gait(opt):
    plain = opt.solve(Problem(heading_deg=45))
    gentle = opt.solve(Problem(heading_deg=45, swing_weight=2.0, motor_speed_weight=0.5))
    assert gentle.status == "success"
    assert gentle.gait.Am < plain.gait.Am
    assert gentle.speed <= plain.speed + 1e-6


@pytest.mark.parametrize("path", sorted((ROOT / "problems").glob("*.toml")),
                         ids=lambda p: p.stem)
def test_problem_files_are_solved(opt, path):
    problem = load_problem(path)
    assert problem.description, "each problem file says what it is"
    sol = opt.solve(problem)
    assert sol.status == "success", sol.message
    v = scipy_steady_velocity(sol.gait)
    assert heading_error(v, problem.heading_deg) < 1.0
    if problem.speed is not None:
        assert math.hypot(*v) == pytest.approx(problem.speed, rel=0.02)
    assert_within_bounds(sol, problem)


def test_cli_json_contract(capsys, tmp_path):
    png = tmp_path / "gait.png"
    code, out, err = run(capsys, "optimize", "--heading", "45", "--json", "--plot", str(png))
    assert code == 0, err
    obj = json.loads(out)
    for key in ("status", "message", "gait", "velocity", "speed", "heading_deg", "verified",
                "floquet_multipliers", "stable", "solve_time_s", "starts"):
        assert key in obj
    assert obj["status"] == "success" and set(obj["gait"]) == {"kind", "Am", "Om", "phim", "tp"}
    assert abs(obj["heading_deg"] - 45) < 1e-4
    assert obj["verified"]["steps"] >= 8 and len(obj["verified"]["velocity"]) == 2
    assert obj["starts"]["converged"] <= obj["starts"]["tried"]
    assert png.read_bytes()[:4] == b"\x89PNG"


def test_cli_unreachable_exits_3(capsys):
    # 2 m/s: below the robot's geometric bound (2.78 m/s, which is exit 2 before any
    # solver), far above what any gait reaches: the optimiser reports it infeasible
    code, out, err = run(capsys, "optimize", "--speed", "2", "--json", "--starts", "2")
    assert code == 3 and json.loads(out)["status"] == "infeasible"
    code, out, err = run(capsys, "optimize", "--speed", "5", "--json", "--starts", "2")
    assert code == 2 and out == "" and "outside any physical speed" in err


def _problem(tmp_path, text):
    p = tmp_path / "p.toml"
    p.write_text(text)
    return str(p)


BAD = {
    "nan heading": (["--heading", "nan"], "heading"),
    "negative speed": (["--speed", "-0.1"], "speed"),
    "zero velocity": (["--velocity", "0", "0"], "velocity"),
    "velocity and heading": (["--velocity", "0.1", "0.1", "--heading", "45"], "velocity"),
    "zero starts": (["--starts", "0"], "starts"),
    "missing problem": (["--problem", "/nonexistent.toml"], "problem file"),
}


@pytest.mark.parametrize("argv,needle", BAD.values(), ids=BAD.keys())
def test_cli_bad_input_exits_2(capsys, tmp_path, argv, needle):
    code, out, err = run(capsys, "optimize", *argv, "--plot", str(tmp_path / "x.png"))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err
    assert not (tmp_path / "x.png").exists()


BAD_FILES = {
    "unknown key": ("[target]\nheading_deg = 90\nheadng = 3\n", "unknown key target.headng"),
    "unknown section": ("[targets]\nheading_deg = 90\n", "unknown key 'targets'"),
    "inconsistent bounds": ("[bounds]\ntp_s = [2.0, 1.0]\n", "bounds.tp_s"),
    "empty after robot limits": ("[bounds]\ntp_s = [5.0, 6.0]\n", "tp_s"),
    "bad speed": ("[target]\nspeed = \"fast\"\n", "target.speed"),
    "nan heading": ("[target]\nheading_deg = nan\n", "heading_deg"),
    "bad nodes": ("[solver]\nnodes_per_phase = 3\n", "nodes_per_phase"),
}


@pytest.mark.parametrize("text,needle", BAD_FILES.values(), ids=BAD_FILES.keys())
def test_cli_bad_problem_file_exits_2(capsys, tmp_path, text, needle):
    code, out, err = run(capsys, "optimize", "--problem", _problem(tmp_path, text))
    assert code == 2 and out == ""
    assert len(err.strip().splitlines()) == 1 and needle in err, err
