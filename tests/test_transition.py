"""Gait transitions: the blended stride (model.transition) and its motors, checked against
the ordinary stride, an independent time-domain integration and the motor limits."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.integrate import solve_ivp
from scipy.optimize import brentq

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import load_robot
from gaitopt.core.schedule import Leg, Schedule, Stride, blend, blend_integral
from gaitopt.model import stance
from gaitopt.model.transition import (
    phase_of_time,
    resolve_schedule,
    schedule_motor_angles,
    stride_time,
    switch_times,
    transition_length,
    transition_motor_speeds,
    transition_stride,
)

ROBOT = load_robot()
VERTICAL = Gait.from_degrees(0, -5, 180, 0.5)
LATERAL = Gait.from_degrees(10, 15, 180, 0.86)
DIAGONAL = Gait.from_degrees(9.7, 4.7, 181.7, 0.83)


def test_blend_is_a_quintic_rest_to_rest():
    s = np.linspace(0, 1, 1001)
    b = blend(s)
    db = np.gradient(b, s)
    assert b[0] == 0 and b[-1] == 1 and np.all(np.diff(b) >= 0)
    assert abs(db[0]) < 1e-5 and abs(db[-1]) < 1e-5
    assert blend_integral(1.0) == pytest.approx(0.5)
    assert np.allclose(np.gradient(blend_integral(s), s), b, atol=1e-5)


def test_equal_gaits_give_the_ordinary_stride():
    """With pA = pB the transition stride is the simulation's stride, to rounding."""
    p = model.param_vector(LATERAL, ROBOT)
    start, ordinary = stance.stride_functions()
    x0, cL, kL, cR, kR = start(p, 0.1)
    x, hand = np.array([float(x0[0]), 0.3]), np.array([0.1, -0.2])
    a = ordinary(x, hand, p, cL, kL, cR, kR)
    b = transition_stride()(x, hand, p, p, [0.0, 0.0])
    for u, v in zip(a, b):
        np.testing.assert_allclose(np.array(v), np.array(u), rtol=0, atol=1e-12)
    t = np.array(b[5]).ravel()
    assert t[0] == 0 and t[-1] == pytest.approx(LATERAL.tp)
    assert t[20] == pytest.approx(LATERAL.tp / 2)


def _time_domain_transition(gA: Gait, gB: Gait, x0: np.ndarray, hand: np.ndarray):
    """An independent transition stride: the stance ODE in time t with the blended motion
    written from the spec, its derivatives by 5-point finite differences, scipy's DOP853 and
    the reset map written out (no gaitopt code)."""
    R = ROBOT
    za, zb = gA.Am * np.exp(1j * gA.phim), gB.Am * np.exp(1j * gB.phim)

    def sigma_of(t):  # gait A before the stride, gait B after it
        T = (gA.tp + gB.tp) / 2
        if t <= 0:
            return t / gA.tp
        if t >= T:
            return 1.0 + (t - T) / gB.tp
        return brentq(lambda s: gA.tp * s + (gB.tp - gA.tp) * (s**4 * (2.5 - 3 * s + s * s)) - t,
                      0, 1, xtol=1e-15)

    def motion(t):
        s = sigma_of(t)
        q = min(max(s, 0.0), 1.0)
        b = q**3 * (10 - 15 * q + 6 * q * q)
        z = za + b * (zb - za)
        Om = gA.Om + b * (gB.Om - gA.Om)
        thm = (z * np.exp(2j * np.pi * s)).real + Om  # eq. 13
        out = {"thm": thm}
        for side, c0 in (("L", 0.0), ("R", np.pi)):
            c = 2 * np.pi * s + c0 - (thm - Om)  # eq. 14
            u = R.ln + R.l1 * np.cos(c) + np.sqrt(R.l2**2 - R.l1**2 * np.sin(c) ** 2)
            r = np.sqrt(R.a**2 + u**2 - 2 * R.a * u * np.cos(thm + R.alpha + np.pi / 2))
            out["r" + side] = r
            out["psi" + side] = np.arccos((u**2 + r**2 - R.a**2) / (2 * u * r))
        return out

    def deriv(key, t, order):
        h = 2e-4
        f = [motion(t + k * h)[key] for k in (-2, -1, 0, 1, 2)]
        if order == 1:
            return (f[0] - 8 * f[1] + 8 * f[3] - f[4]) / (12 * h)
        return (-f[0] + 16 * f[1] - 30 * f[2] + 16 * f[3] - f[4]) / (12 * h * h)

    def rhs(t, x, side):
        s = "L" if side > 0 else "R"
        m = motion(t)
        r, rd = m["r" + s], deriv("r" + s, t, 1)
        drive = side * R.Rg**2 * (deriv("psi" + s, t, 2) + deriv("thm", t, 2))
        speed = math.sqrt(rd**2 + r**2 * x[1] ** 2 + R.eps**2)
        Q = -R.F * r * r * x[1] / speed - R.C * r * r * x[1]
        thdd = (R.m * drive + Q - 2 * R.m * r * rd * x[1] - R.m * R.g * r * math.cos(x[0])) / (
            R.m * (r * r + R.Rg**2))
        return [x[1], thdd]

    half = brentq(lambda t: sigma_of(t) - 0.5, 0, gA.tp + gB.tp)
    T = (gA.tp + gB.tp) / 2
    x, feet = np.array(x0, float), []
    for side, (ta, tb) in ((1, (0.0, half)), (-1, (half, T))):
        sol = solve_ivp(rhs, (ta, tb), x, args=(side,), method="DOP853", rtol=1e-10,
                        atol=1e-12)
        xf = sol.y[:, -1]
        m = motion(tb)
        o, n = ("L", "R") if side > 0 else ("R", "L")
        th_i = xf[0] - side * (2 * m["thm"] + m["psiL"] + m["psiR"])  # eq. 10
        d = xf[0] - th_i
        rd = deriv("r" + o, tb, 1)
        thd_i = (rd * math.sin(d) + m["r" + o] * xf[1] * math.cos(d)) / m["r" + n]  # eq. 11
        hand = hand + m["r" + o] * np.array([math.cos(xf[0]), math.sin(xf[0])]) \
            - m["r" + n] * np.array([math.cos(th_i), math.sin(th_i)])  # eq. 9
        x = np.array([th_i, thd_i])
        feet.append(hand.copy())
    return x, np.array(feet)


def test_transition_matches_an_independent_time_domain_integration():
    pA, pB = model.param_vector(VERTICAL, ROBOT), model.param_vector(DIAGONAL, ROBOT)
    x0, hand = np.array([-1.4, 0.5]), np.array([0.05, 0.3])
    out = transition_stride(40, 4)(x0, hand, pA, pB, [0.0, 1.0])
    x_ref, feet_ref = _time_domain_transition(VERTICAL, DIAGONAL, x0, hand)
    np.testing.assert_allclose(np.array(out[4]).T, feet_ref, atol=2e-6)
    np.testing.assert_allclose(np.array(out[3]).ravel(), x_ref, atol=2e-5)


def test_transition_time_and_its_inverse():
    st = Stride(VERTICAL, LATERAL, 1, 1, 3)
    u0, du = st.window
    T = st.duration
    assert stride_time(1.0, VERTICAL.tp, LATERAL.tp, u0, du) == pytest.approx(T, rel=1e-14)
    whole = sum(Stride(VERTICAL, LATERAL, 1, j, 3).duration for j in range(3))
    assert whole == pytest.approx(3 * (VERTICAL.tp + LATERAL.tp) / 2, rel=1e-14)
    s = np.linspace(0, 1, 17)
    t = stride_time(s, VERTICAL.tp, LATERAL.tp, u0, du)
    np.testing.assert_allclose(phase_of_time(t, st), s, atol=1e-12)


def test_motors_are_continuous_through_transitions():
    sch = resolve_schedule(Schedule((Leg(VERTICAL, 2), Leg(LATERAL, 2), Leg(VERTICAL, 1))), ROBOT)
    dt = 1e-4
    s = np.arange(-0.2, sch.duration + 0.1, dt)
    phi = schedule_motor_angles(sch, ROBOT, s)
    w = np.diff(phi, axis=1) / dt
    a = np.diff(w, axis=1) / dt
    # bounded acceleration everywhere: no jump of speed (which would be ~|dw| / dt = 1e4 x)
    assert np.max(np.abs(np.diff(w, axis=1))) < 0.05 * np.max(np.abs(w))
    assert np.max(np.abs(a)) < 50 * np.percentile(np.abs(a), 99)
    for i, key in ((0, "arm_motor_speed_max"), (2, "sprawl_motor_speed_max")):
        assert np.max(np.abs(w[i])) <= getattr(ROBOT, key) * 1.001
    # the arm motors turn 2 pi N per stride (eq. 15), plus N times the change of Om
    strides = sch.strides()
    at = schedule_motor_angles(sch, ROBOT, np.array([0.0, sch.duration]))
    assert at[0, 1] - at[0, 0] == pytest.approx(2 * np.pi * ROBOT.N * len(strides), rel=1e-12)
    assert len(switch_times(sch)) == 2 * len(strides)


def test_transition_length_is_the_fewest_strides_within_the_limits():
    m = transition_length(VERTICAL, LATERAL, ROBOT)
    assert m is not None and m > 1
    lim = ROBOT.sprawl_motor_speed_max
    assert transition_motor_speeds(VERTICAL, LATERAL, ROBOT, m)["sprawl"] <= lim * (1 + 1e-9)
    assert transition_motor_speeds(VERTICAL, LATERAL, ROBOT, m - 1)["sprawl"] > lim
    sch = resolve_schedule(Schedule((Leg(VERTICAL, 1), Leg(LATERAL, 1))), ROBOT)
    assert sch.legs[1].transition_strides == m


def test_a_transition_beyond_a_motor_limit_is_refused_naming_the_leg():
    with pytest.raises(InputError, match=r"leg 2: the transition of 1 stride\(s\) from leg 1 "
                       r"needs \d+ rpm at the sprawl motor"):
        resolve_schedule(Schedule((Leg(VERTICAL, 1), Leg(LATERAL, 1, 1))), ROBOT)
