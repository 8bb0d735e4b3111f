"""Claw engagement at a grab: how the swinging hand meets the wall, and when it slips.

The swinging hand's claws close when its arm reaches full extension at the switch (section
9), and each hand's claws hook the wall the way the arm pulls them: the body hangs from the
hand through the arm, so the hooks hold a hand that is drawn back along its arm towards the
body and skate over the wall when the hand is dragged the other way. So the measure of a
grab is the **hook speed**: the velocity of the grabbing hand relative to the wall at the
switch, along its own arm, positive away from the body (:func:`grab_velocity`). The claws'
suspension takes up a little of that motion: up to the **catch speed** v_c (``[claw]
catch_speed``) the hooks catch at once. A hand arriving faster skates, and the hand slides
back along its arm, towards the body, before the hooks hold: the slip (:func:`claw_slip`)

    s = T_s max(0, v_hook - v_c)                     (the slide, m; along -e_arm)

grows with the excess speed, T_s (``[claw] slip_time_s``) the slide per unit excess speed.
In the hybrid model the slip is an explicit event after the reset map (eqs. 9-12): the new
foothold and the body with it move by -s e_arm, the stance state is kept (the dynamics
do not depend on where the hand is), and the energy m g s_y goes into the slide.

The two numbers are fitted to the paper's vertical gaits at tp = 2 s (Om -5 deg climbed
about as the model, Om 0 clearly slower, Om +5 could not climb) and checked against the
rest of what the paper reports (tp = 1.5 s and 1 s climbed, the three lateral gaits of
Fig. 10 climbed sideways with less lateral motion than the model): notebook 06, section 1,
compares this measure with the others tried (rise speed, hand speed, the wall force after
the grab).
"""

from __future__ import annotations

from functools import cache
from typing import Any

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
        ``grab(x[2], side, t, p) -> (v[2], rise, speed, hook, e_arm[2])``: the velocity (x
        right, y up), its upward component (m/s, > 0 rising), its magnitude (m/s), the hook
        speed v . e_arm (m/s, > 0: away from the body along the arm, against the hooks) and
        e_arm, the grabbing arm's direction (shoulder to hand) on the wall, for the stance
        state x = (theta rad, theta_dot rad/s) of hand ``side`` (+1 left attached) at time
        t (s).
    """
    x, side, t = ca.SX.sym("x", 2), ca.SX.sym("side"), ca.SX.sym("t")
    p = ca.SX.sym("p", N_PARAM)
    outs = grab_terms(x, side, t, kinematics()(t=t, p=p), unpack(p))
    return ca.Function("grab_velocity", [x, side, t, p], outs,
                       ["x", "side", "t", "p"], ["v", "rise", "speed", "hook", "e_arm"])


def grab_terms(x: ca.SX, side: ca.SX, t: ca.SX, k: dict[str, ca.SX],
               q: dict[str, Any]) -> list:
    """The outputs of :func:`grab_velocity` for a prescribed motion ``k`` (the outputs of
    :func:`gaitopt.model.kinematics.kinematics` as expressions of the symbol t), any family."""
    th = ca.SX.sym("th")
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
    e_arm = rot @ ca.vertcat(dx, dy)  # the grabbing arm on the wall, shoulder -> hand
    v, e_arm = ca.substitute(v, th, x[0]), ca.substitute(e_arm, th, x[0])
    return [v, v[1], ca.norm_2(v), ca.dot(v, e_arm), e_arm]


def claw_slip(hook: Any, catch_speed: Any, slip_time: Any) -> Any:
    """The slide of a grab before its hooks hold, m: T_s max(0, v_hook - v_c) (module doc).

    Works on numbers, numpy arrays and CasADi expressions alike.
    """
    if isinstance(hook, (ca.SX, ca.MX, ca.DM)):
        return slip_time * ca.fmax(0, hook - catch_speed)
    return slip_time * np.maximum(0.0, np.asarray(hook, dtype=float) - catch_speed)


def grabs(p: np.ndarray, times: np.ndarray, states: np.ndarray, sides: np.ndarray,
          claw: tuple[float, float] | None = None) -> dict:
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
    claw : (float, float), optional
        The claws' catch speed (m/s) and slip time (s): ``slip`` is then each grab's slide.

    Returns
    -------
    dict
        ``velocity`` (n, 2) m/s, ``rise`` (n,) m/s (upward speed), ``speed`` (n,) m/s,
        ``hook`` (n,) m/s (along the arm, away from the body), ``e_arm`` (n, 2), and with
        ``claw`` ``slip`` (n,) m.
    """
    n = len(times)
    if n == 0:
        out = {"velocity": np.zeros((0, 2)), "rise": np.zeros(0), "speed": np.zeros(0),
               "hook": np.zeros(0), "e_arm": np.zeros((0, 2))}
    else:
        v, rise, speed, hook, e_arm = grab_velocity().map(n)(
            np.asarray(states, float).reshape(2, n), np.asarray(sides, float)[None, :],
            np.asarray(times, float)[None, :], p)
        out = {"velocity": np.array(v).T, "rise": np.array(rise).ravel(),
               "speed": np.array(speed).ravel(), "hook": np.array(hook).ravel(),
               "e_arm": np.array(e_arm).T}
    if claw is not None:
        out["slip"] = claw_slip(out["hook"], *claw)
    return out
