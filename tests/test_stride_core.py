"""The stride core (gaitopt.sim.core) and its drivers against the paths it replaced.

``tests/data/core_reference.json`` holds what the four separate stride loops of gaitopt 0.1
computed (the one-gait and batch simulation, the schedule, the fit's sensitivity steps and
the closed loop), written by those loops themselves before they were replaced. Every driver
of the core must give the same numbers. The tolerance is not bit-for-bit: the reference
was made by a ``-march=native`` build on one CPU, and fused multiply-adds or another BLAS
kernel change the last bits, and the file keeps 12 significant digits; 1e-9 (m, rad,
rad/s; relative for the sensitivities) plus 1e-10 relative (the motor angles reach 1000 rad)
is far above both and a thousand times below any physical difference.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pytest

from gaitopt.core.gait import Gait
from gaitopt.core.robot import load_robot
from gaitopt.core.schedule import Leg, Schedule
from gaitopt.export import setpoints
from gaitopt.fit.predict import Predictor
from gaitopt.model.params import param_columns, param_vector
from gaitopt.sim import (
    Piece,
    run_closed_loop,
    run_strides,
    simulate,
    simulate_batch,
    simulate_schedule,
)
from gaitopt.sim.core import diverged_message

REF = json.loads((Path(__file__).parent / "data" / "core_reference.json").read_text())
ROBOT = load_robot()
DEG = math.pi / 180
TOL = 1e-9


def close(a, b, atol=TOL):
    np.testing.assert_allclose(np.asarray(a, dtype=float), np.asarray(b, dtype=float),
                               rtol=1e-10, atol=atol)


@pytest.mark.parametrize("case", REF["simulate"], ids=lambda c: str(c["gait_deg"]))
def test_simulate_gives_the_old_numbers(case):
    r = simulate(Gait.from_degrees(*case["gait_deg"]), ROBOT, steps=case["steps"],
                 theta_b0=case["theta_b0_deg"] * DEG)
    assert r.success
    for key in ("footholds", "velocity", "t", "theta", "theta_dot", "com", "theta_b"):
        close(getattr(r, key), case[key])


def test_cvodes_gives_the_old_numbers():
    case = REF["simulate_cvodes"]
    r = simulate(Gait.from_degrees(*case["gait_deg"]), ROBOT, steps=case["steps"],
                 method="cvodes")
    close(r.footholds, case["footholds"], 1e-8)  # an adaptive integrator: its own tolerance
    close(r.com, case["com"], 1e-8)


def test_batch_gives_the_old_numbers():
    case = REF["batch"]
    gaits = [(g, t) for g, t in ((c["gait_deg"], c["theta_b0_deg"]) for c in REF["simulate"])]
    P = param_columns(np.array([[g[0] * DEG, g[1] * DEG, g[2] * DEG, g[3]]
                                for g, _ in gaits]).T, ROBOT)
    b = simulate_batch(P, np.array([t for _, t in gaits]) * DEG, steps=case["steps"],
                       trajectories=True)
    assert b.success
    close(b.footholds, case["footholds"])
    close(b.velocity, case["velocity"])
    close(b.trajectory["com"], case["com"])


def _schedule(legs):
    return Schedule(tuple(Leg(Gait.from_degrees(*g), n) for g, n in legs))


def test_schedule_gives_the_old_numbers():
    case = REF["schedule"]
    s = simulate_schedule(_schedule(case["legs"]), ROBOT, theta_b0=case["theta_b0_deg"] * DEG)
    assert s.success
    for key in ("footholds", "t", "com", "theta", "theta_b", "final_state", "stride_times"):
        close(getattr(s, key), case[key])
    cont = REF["schedule_continued"]
    c = simulate_schedule(_schedule(cont["legs"]), ROBOT, x0=np.array(cont["x0"]),
                          hand0=np.array(cont["hand0"]),
                          after=Gait.from_degrees(*cont["after_deg"]))
    for key in ("footholds", "com", "final_state"):
        close(getattr(c, key), cont[key])


def test_fit_prediction_gives_the_old_numbers():
    case = REF["predictor"]
    p = np.array(param_vector(Gait.from_degrees(*case["gait_deg"]), ROBOT)).ravel()
    tr = Predictor(case["steps"], tuple(case["names"])).simulate(p, case["theta_b0_deg"] * DEG)
    assert tr is not None
    close(tr.Y, case["Y"])
    close(tr.footholds, case["footholds"])
    scale = np.max(np.abs(case["dY"]))  # sensitivities per N and per N s/m: relative
    close(np.asarray(tr.dY) / scale, np.asarray(case["dY"]) / scale)
    close(tr.dfootholds, case["dfootholds"], TOL * scale)


@pytest.mark.parametrize("name", ["real", "ideal"])
def test_closed_loop_gives_the_old_numbers(name):
    case = REF["closed_loop"][name]
    g = Gait.from_degrees(*case["gait_deg"])
    res = run_closed_loop(setpoints(g, ROBOT, strides=case["strides"], check_hardware=False),
                          ROBOT, **case["options"])
    assert res.success, res.message
    close(res.footholds, case["footholds"])
    close(res.switch_times, case["switch_times"])
    close(res.com[::10], case["com"])
    close(res.phi[:, ::10], case["phi"])
    close(res.theta_b[::10], case["theta_b"])
    close(res.current[:, ::10], case["current"], 1e-7)  # A, through the motors' implicit step
    close(res.velocity_achieved, case["velocity_achieved"])


# ------------------------------------------------------------------ the core itself
class Toy:
    """A made-up profile: two climbs, state (x, v) moving one unit per step; the second
    climb's state becomes infinite in step 4 (its second stride's right stance)."""

    n, hint = 2, " (toy)"

    def durations(self, j):
        return np.full((2, 2), 0.5 + j)

    def stride(self, j, x, hand, steps=2):
        X = np.stack([x + 1, x + 2], axis=1)[:, :, None, :]  # (n, 2 steps, 1 sample, 2)
        if j == 1:
            X[1, 1] = np.inf
        feet = hand[:, None, :] + np.array([[1.0, 0.0], [2.0, 0.0]])
        feet[~np.isfinite(X).all(axis=(2, 3))] = np.nan  # a bad step's foothold is NaN
        return Piece(x=X[:, 1, 0], hand=feet[:, 1], feet=feet, steps={"X": X})


def test_core_carries_state_and_stops_a_diverged_climb_only():
    run = run_strides(Toy(), np.zeros((2, 2)), np.zeros((2, 2)), 7, ("X",))
    assert run.errors[0] == "" and run.done[0] == 7
    assert run.done[1] == 3 and "step 4" in run.errors[1] and run.errors[1].endswith("(toy)")
    # stride j's steps last 0.5 + j s: step 4 ran from 0.5 + 0.5 + 1.5 = 2.5 s to 4 s
    assert run.errors[1] == diverged_message(4, 2.5, 4.0, " (toy)")
    close(run.footholds[:, 0, 0], np.arange(8))  # one unit per step, 7 steps
    assert np.isfinite(run.footholds[:4, 1]).all() and np.isnan(run.footholds[4:, 1]).all()
    assert np.isnan(run.steps["X"][1, 3:]).all() and np.isfinite(run.steps["X"][1, :3]).all()
    # where a continuation would start: climb 0 after its 3 whole strides, climb 1 after 1
    close(run.x[:, 0], [6.0, 2.0])
    close(run.times[:, 0], np.cumsum([0, 0.5, 0.5, 1.5, 1.5, 2.5, 2.5, 3.5]))


def test_an_odd_step_count_asks_for_the_first_half_of_the_last_stride():
    asked = []

    class Half(Toy):
        def stride(self, j, x, hand, steps=2):
            asked.append(steps)
            return super().stride(j, x, hand, steps)

    run_strides(Half(), np.zeros((2, 2)), np.zeros((2, 2)), 5)
    assert asked == [2, 2, 1]
