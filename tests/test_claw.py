"""Attachment: the claw engagement model, slipping grabs in the hybrid model, and what the
hardware check admits, against every climb the paper reports (spec section 9).

The robot climbed (all at the fitted F, C): tp 2 s, Am 0 at Om -5 deg (a few per cent
slower than the model) and Om 0 (clearly slower: the claws slid before they held); Om -5,
Am 0 at tp 1.5 and 1 s; the lateral gaits of Fig. 10 at tp 2 s, (Om, Am) = (5, 10), (10,
15), (15, 20) deg. It could not climb at tp 2 s, Am 0, Om +5 deg (it swung in place).
"""

from __future__ import annotations

import json
import math

import numpy as np
import pytest
from cli_run import run

import gaitopt as g
from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.robot import default_robot_path, load_robot
from gaitopt.sim.feasibility import check_gait, grab_table

ROBOT = load_robot()
CLIMBED = {"Om -5, tp 2": (0, -5, 180, 2.0), "Om 0, tp 2": (0, 0, 180, 2.0),
           "Om -5, tp 1.5": (0, -5, 180, 1.5), "Om -5, tp 1": (0, -5, 180, 1.0),
           "lateral 5, 10": (10, 5, 180, 2.0), "lateral 10, 15": (15, 10, 180, 2.0),
           "lateral 15, 20": (20, 15, 180, 2.0)}
FAILED = (0, 5, 180, 2.0)  # Om +5 deg at tp 2 s: could not climb


def runs(gd, steps=20):
    gait = g.Gait.from_degrees(*gd)
    return g.simulate(gait, ROBOT, steps=steps), g.simulate(gait, ROBOT, steps=steps,
                                                            claw_slip=True)


def kept(clean, slip):
    v = clean.velocity
    return float(np.dot(slip.velocity, v) / np.dot(v, v))


def test_hook_speed_orders_the_vertical_gaits_as_the_robot_behaved():
    hook = [max(gr["hook_speed"] for gr in grab_table(runs((0, om, 180, 2.0))[0])[-2:])
            for om in (-5, 0, 5)]
    assert hook[0] < ROBOT.claw_catch_speed < hook[1] < hook[2]
    assert max(gr["hook_speed"] for gr in grab_table(runs((0, -5, 180, 1.0))[0])[-2:]) < 0


def test_slipping_grabs_reproduce_the_vertical_climbs():
    """Om -5: within 2 % of the clean-grab climb; Om 0: slower; Om +5: no headway."""
    results = {om: runs((0, om, 180, 2.0)) for om in (-5, 0, 5)}
    assert kept(*results[-5]) == pytest.approx(1.0, abs=0.02)
    assert results[0][1].velocity[1] < 0.9 * results[0][0].velocity[1]
    clean5, slip5 = results[5]
    assert abs(slip5.velocity[1]) < 0.1 * clean5.velocity[1], "Om +5 still climbs"


def test_slips_are_a_translation_of_the_clean_climb():
    """The stance dynamics do not depend on where the hand is (eqs. 2-12): a slide moves the
    rest of the climb and nothing else, so the slipping run's stance states equal the clean
    run's, each foothold is the clean one plus the slides so far (along each grabbing arm),
    and the energy the slides take is m g times their drop."""
    clean, slip = runs((15, 10, 180, 2.0), steps=8)
    np.testing.assert_allclose(slip.theta, clean.theta, atol=1e-12)
    np.testing.assert_allclose(slip.theta_dot, clean.theta_dot, atol=1e-12)
    grabs = grab_table(clean)
    p = model.param_vector(clean.gait, ROBOT)
    per = len(clean.t) // 8
    last = np.arange(8) * per + per - 1
    e = model.grabs(p, clean.t[last], np.vstack([clean.theta[last], clean.theta_dot[last]]),
                    np.where(np.arange(8) % 2 == 0, 1, -1))["e_arm"]
    slides = -np.array([gr["slip_m"] for gr in grabs])[:, None] * e
    expected = clean.footholds.copy()
    expected[1:] += np.cumsum(slides, axis=0)
    np.testing.assert_allclose(slip.footholds, expected, atol=1e-9)
    np.testing.assert_allclose(slip.slips[:, 0], [gr["slip_m"] for gr in grabs], atol=1e-9)
    assert (slip.slips[:, 0] > 0).any()


def test_clean_grabs_change_nothing():
    clean, slip = runs((0, -5, 180, 1.0), steps=8)  # the hands fall onto the wall
    assert (slip.slips[:, 0] == 0).all()
    np.testing.assert_array_equal(slip.footholds, clean.footholds)
    np.testing.assert_array_equal(slip.com, clean.com)


def test_a_slide_is_along_the_grabbing_arm_towards_the_body():
    clean, slip = runs((0, 0, 180, 2.0), steps=4)
    arms = g.sim.arm_state(clean, clean.t)
    k = 2 * (len(clean.t) // 4) - 1  # the end of step 2: the left hand grabs
    pose = model.body_pose(ROBOT, clean.com[k], clean.theta_b[k], arms["uL"][k], arms["uR"][k],
                           arms["thm"][k])
    arm = pose["hands"][0] - pose["shoulders"][0]
    assert slip.slips[0, 0] == 0  # the first grab, from the upright start, holds at once
    d = slip.footholds[2] - clean.footholds[2]
    assert np.hypot(*d) > 0.005
    assert np.dot(d, arm) / (np.hypot(*d) * np.hypot(*arm)) == pytest.approx(-1, abs=1e-6)


@pytest.mark.parametrize("gd", CLIMBED.values(), ids=CLIMBED.keys())
def test_every_gait_the_robot_climbed_passes_the_hardware_check(gd):
    check = check_gait(g.Gait.from_degrees(*gd), ROBOT)
    assert check.ok, check.violations
    assert check.headway_kept >= ROBOT.claw_min_headway


def test_the_gait_that_could_not_climb_is_refused_naming_the_claw(tmp_path, capsys):
    check = check_gait(g.Gait.from_degrees(*FAILED), ROBOT)
    assert not check.ok and check.headway_kept < 0.1 and check.slipping
    assert any("claw" in v for v in check.violations)
    out = tmp_path / "t.csv"
    code, stdout, err = run(capsys, "export", "--Om", "5", "--tp", "2", "-o", str(out))
    assert code == 2 and len(err.strip().splitlines()) == 1 and "claw" in err
    assert not out.exists() and not out.with_suffix(".json").exists()


def test_export_marks_a_slipping_gait(tmp_path, capsys):
    out = tmp_path / "t.csv"
    code, stdout, err = run(capsys, "export", "--Om", "0", "--tp", "2", "-o", str(out))
    assert code == 0, err
    hw = json.loads(out.with_suffix(".json").read_text())["hardware_check"]
    assert hw["slipping"] is True and 0.5 < hw["headway_kept"] < 0.95
    assert "slipping grabs" in stdout


def test_simulate_claw_slip_json(capsys):
    code, out, err = run(capsys, "simulate", "--Om", "0", "--tp", "2", "--claw-slip", "--json")
    d = json.loads(out)
    assert code == 0 and d["claw_slip"] is True and len(d["slips"]) == d["steps"]
    assert d["velocity"][1] < d["clean_velocity"][1] and d["slip_total_m"] > 0
    assert {"step", "hand", "t_s", "slip_m", "hook_speed"} <= set(d["slips"][0])
    code, out, err = run(capsys, "simulate", "--Om", "5", "--tp", "2", "--claw-slip",
                         "--steps", "20")
    assert code == 0 and "slides before the hooks hold" in out


@pytest.mark.parametrize("old,new,needle", [
    ("catch_speed = 0.03", "", "missing key claw.catch_speed"),
    ("slip_time_s = 0.9", "slip_time_s = -1", "claw.slip_time_s"),
    ("min_headway = 0.5", "min_headway = 1.5", "claw.min_headway"),
    ("catch_speed = 0.03", "catch_speed = nan", "claw.catch_speed"),
    ("catch_speed = 0.03", "grab_rise_speed_max = 0.04\ncatch_speed = 0.03",
     "replaced in gaitopt 0.2"),
])
def test_a_bad_claw_section_is_one_line(tmp_path, capsys, old, new, needle):
    text = default_robot_path().read_text()
    assert old in text
    path = tmp_path / "robot.toml"
    path.write_text(text.replace(old, new, 1))
    with pytest.raises(InputError) as exc:
        load_robot(path)
    assert needle in str(exc.value) and "\n" not in str(exc.value)
    code, out, err = run(capsys, "simulate", "--robot", str(path), "--claw-slip")
    assert code == 2 and out == "" and len(err.strip().splitlines()) == 1


def test_slip_law_is_zero_up_to_the_catch_speed_and_linear_beyond():
    v = np.array([-0.2, 0.0, 0.03, 0.05, 0.1])
    s = model.claw_slip(v, 0.03, 0.9)
    np.testing.assert_allclose(s, [0, 0, 0, 0.9 * 0.02, 0.9 * 0.07], atol=1e-15)
    assert math.isclose(float(model.claw_slip(np.array(0.1), 0.1, 5.0)), 0.0)
