"""Claw engagement at a grab: how the swinging hand meets the wall at the hand switch.

The swinging hand's claws close when its arm reaches full extension at the switch (section
9). The paper saw the claws slide on the wall before they held when the swing was large: at
tp = 2 s and Am = 0 the robot climbed at Om = -5 deg, was 20 % slower than the model at
Om = 0 and could not climb at Om = +5 deg. The measure that orders those gaits as the robot
behaved, and that also passes the gaits the robot climbed at shorter periods, is the
**grab rise speed**: the upward velocity of the grabbing hand relative to the wall at the
switch. Spiny claws hold when they are dragged down the wall and skid when they are dragged
up it: in the model the grabbing hand rises at 0.029, 0.063 and 0.110 m/s for Om = -5, 0,
+5 deg at tp = 2 s, and falls onto the wall (-0.17 m/s) at tp = 1 s, Om = -5 deg, where the
robot climbed fastest. The hand's speed magnitude and its lateral component are returned too
(the magnitude orders the three tp = 2 s gaits as well, but would fail the tp = 1 s gait the
robot climbed; the lateral component does not order them).
"""

from __future__ import annotations

from functools import cache

import casadi as ca
import numpy as np

from .kinematics import arm_direction, attached, body_angle, kinematics, rotation, shoulder
from .params import N_PARAM, unpack


@cache
def grab_velocity() -> ca.Function:
    """Velocity of the swinging hand relative to the wall (m/s), in stance on ``side``.

    The swinging hand is at COM + R(theta_b) (shoulder + u e_arm) of the other side (section
    3); its velocity is the total time derivative along the stance motion, d/dt + theta_dot
    d/dtheta (by AD). At the switch time it is the velocity with which the grabbing hand
    meets the wall.

    Returns
    -------
    casadi.Function
        ``grab(x[2], side, t, p) -> (v[2], rise, speed)``: the velocity (x right, y up),
        its upward component (m/s, > 0 rising) and its magnitude (m/s), for the stance state
        x = (theta rad, theta_dot rad/s) of hand ``side`` (+1 left attached) at time t (s).
    """
    x, side, t = ca.SX.sym("x", 2), ca.SX.sym("side"), ca.SX.sym("t")
    p = ca.SX.sym("p", N_PARAM)
    th = ca.SX.sym("th")
    q = unpack(p)
    k = kinematics()(t=t, p=p)
    r, psi = attached((k["rL"], k["rR"]), side), attached((k["psiL"], k["psiR"]), side)
    u_swing = attached((k["uL"], k["uR"]), -side)
    thm = k["thm"]
    thb = body_angle(side, th, psi, thm)
    rot = rotation(thb)
    sx, sy = shoulder(-side, q["a"], q["alpha"])
    dx, dy = arm_direction(-side, thm)
    hand = r * ca.vertcat(ca.cos(th), ca.sin(th)) + rot @ ca.vertcat(sx + u_swing * dx,
                                                                       sy + u_swing * dy)
    v = ca.jacobian(hand, t) + ca.jacobian(hand, th) * x[1]
    v = ca.substitute(v, th, x[0])
    return ca.Function("grab_velocity", [x, side, t, p], [v, v[1], ca.norm_2(v)],
                       ["x", "side", "t", "p"], ["v", "rise", "speed"])


def grabs(p: np.ndarray, times: np.ndarray, states: np.ndarray, sides: np.ndarray) -> dict:
    """The engagement measures of several grabs (numeric).

    Parameters
    ----------
    p : ndarray
        Parameter vector (:data:`gaitopt.model.params.PARAM_NAMES`).
    times : ndarray, shape (n,)
        Switch times, s.
    states : ndarray, shape (2, n)
        Stance state of the old hand just before each switch (theta rad, theta_dot rad/s).
    sides : ndarray, shape (n,)
        The old (attached) hand of each switch, +1 left, -1 right; the other one grabs.

    Returns
    -------
    dict
        ``velocity`` (n, 2) m/s, ``rise`` (n,) m/s (upward speed), ``speed`` (n,) m/s.
    """
    n = len(times)
    if n == 0:
        return {"velocity": np.zeros((0, 2)), "rise": np.zeros(0), "speed": np.zeros(0)}
    v, rise, speed = grab_velocity().map(n)(np.asarray(states, float).reshape(2, n),
                                            np.asarray(sides, float)[None, :],
                                            np.asarray(times, float)[None, :], p)
    return {"velocity": np.array(v).T, "rise": np.array(rise).ravel(),
            "speed": np.array(speed).ravel()}
