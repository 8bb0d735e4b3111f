"""Kinematics of the climbing template: the prescribed arm motion and the body's pose.

Eqs. (1), (4), (13), (14) of Ko et al. (2016) and the body orientation of section 3 of
``shared/spec/model.md``. The functions taking CasADi symbols also accept plain floats, so
the numeric callers (drawing, the closed loop's start) use the same lines. Sides are
``LEFT = +1`` and ``RIGHT = -1``; the right-hand relations are the mirror images of the
left-hand ones.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from .params import N_PARAM, unpack

LEFT = 1
RIGHT = -1


def sprawl(t: Any, q: dict[str, Any]) -> Any:
    """Sprawl angle theta_m(t) = Am cos(w t + phim) + Om, rad (eq. 13)."""
    w = 2 * ca.pi / q["tp"]
    return q["Am"] * ca.cos(w * t + q["phim"]) + q["Om"]  # (13)


def crank_slider(c: Any, q: dict[str, Any]) -> Any:
    """Arm length u(c) = ln + l1 cos c + sqrt(l2^2 - l1^2 sin^2 c), m (crank-slider)."""
    return q["ln"] + q["l1"] * ca.cos(c) + ca.sqrt(q["l2"] ** 2 - q["l1"] ** 2 * ca.sin(c) ** 2)


def arm_lengths(t: Any, q: dict[str, Any]) -> tuple[Any, Any, Any]:
    """Left and right arm lengths uL, uR (m) and sprawl theta_m (rad) at time t (eq. 14)."""
    w = 2 * ca.pi / q["tp"]
    thm = sprawl(t, q)
    c_left = w * t - (thm - q["Om"])  # (14) left crank
    c_right = w * t + ca.pi - (thm - q["Om"])  # (14) right crank, half a turn later
    return crank_slider(c_left, q), crank_slider(c_right, q), thm


def hand_geometry(u: Any, thm: Any, q: dict[str, Any]) -> tuple[Any, Any]:
    """Hand-COM distance r (m, eq. 1) and hand angle psi (rad, eq. 4) for one arm."""
    a = q["a"]
    r = ca.sqrt(a**2 + u**2 - 2 * a * u * ca.cos(thm + q["alpha"] + ca.pi / 2))  # (1)
    psi = ca.acos((u**2 + r**2 - a**2) / (2 * u * r))  # (4)
    return r, psi


def body_angle(side: Any, theta: Any, psi: Any, thm: Any) -> Any:
    """Body orientation theta_b (rad, 0 = upright) from the stance angle (section 3).

    theta_b = theta_L - psi_L - theta_m + pi/2 (left hand attached),
    theta_b = theta_R + psi_R + theta_m + pi/2 (right hand attached); ``side`` +1 or -1.
    """
    return theta - side * (psi + thm) + ca.pi / 2


def stance_angle(side: Any, theta_b: Any, psi: Any, thm: Any) -> Any:
    """Stance angle theta (rad) that gives body orientation theta_b: :func:`body_angle` inverted."""
    return theta_b + side * (psi + thm) - ca.pi / 2


@cache
def kinematics() -> ca.Function:
    """CasADi Function of the prescribed motion and its AD time derivatives.

    Returns
    -------
    casadi.Function
        ``kin(t, p) -> (uL, uR, thm, rL, rR, psiL, psiR, rdL, rdR, psiddL, psiddR, thmdd)``
        with t in s and p the parameter vector (:data:`gaitopt.model.params.PARAM_NAMES`);
        lengths in m, angles in rad, rates in m/s, accelerations in rad/s^2.
    """
    t = ca.SX.sym("t")
    p = ca.SX.sym("p", N_PARAM)
    q = unpack(p)
    u_l, u_r, thm = arm_lengths(t, q)
    return ca.Function("kinematics", [t, p], motion_terms(t, u_l, u_r, thm, q), ["t", "p"],
                       list(KINEMATICS_OUT))


#: Outputs of :func:`kinematics` (and of every prescribed motion's kinematics), in order.
KINEMATICS_OUT = ("uL", "uR", "thm", "rL", "rR", "psiL", "psiR", "rdL", "rdR", "psiddL",
                  "psiddR", "thmdd")


def motion_terms(t: ca.SX, u_l: ca.SX, u_r: ca.SX, thm: ca.SX, q: dict[str, Any]) -> list:
    """The outputs :data:`KINEMATICS_OUT` of a prescribed motion given as expressions of t.

    ``u_l``, ``u_r`` (m) and ``thm`` (rad) are the arm lengths and the sprawl as functions
    of the symbol t (s); r (eq. 1), psi (eq. 4) follow, and the time derivatives by AD.
    """
    r_l, psi_l = hand_geometry(u_l, thm, q)
    r_r, psi_r = hand_geometry(u_r, thm, q)

    def d(e: ca.SX) -> ca.SX:
        return ca.jacobian(e, t)  # exact time derivative by AD

    return [u_l, u_r, thm, r_l, r_r, psi_l, psi_r,
            d(r_l), d(r_r), d(d(psi_l)), d(d(psi_r)), d(d(thm))]


def side_terms(side: int, t: Any, p: Any) -> dict[str, Any]:
    """The prescribed-motion terms of the attached arm (``side``) and the other one at t."""
    k = kinematics()(t=t, p=p)
    s = "L" if side == LEFT else "R"
    o = "R" if side == LEFT else "L"
    return {"r": k["r" + s], "rd": k["rd" + s], "psi": k["psi" + s], "psidd": k["psidd" + s],
            "r_o": k["r" + o], "rd_o": k["rd" + o], "psi_o": k["psi" + o],
            "thm": k["thm"], "thmdd": k["thmdd"]}


@cache
def pose() -> ca.Function:
    """COM position (m) and body orientation theta_b (rad, 0 = upright) in stance.

    ``pose(side, t, x, hand, p) -> (com, thb)`` with side = +1 (left) or -1 (right);
    theta_b from :func:`body_angle`.
    """
    side = ca.SX.sym("side")
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    hand = ca.SX.sym("hand", 2)
    p = ca.SX.sym("p", N_PARAM)
    k = kinematics()(t=t, p=p)
    r, psi = attached((k["rL"], k["rR"]), side), attached((k["psiL"], k["psiR"]), side)
    com = hand + r * ca.vertcat(ca.cos(x[0]), ca.sin(x[0]))
    thb = body_angle(side, x[0], psi, k["thm"])
    return ca.Function("pose", [side, t, x, hand, p], [com, thb],
                       ["side", "t", "x", "hand", "p"], ["com", "thb"])


@cache
def initial_stance_angle() -> ca.Function:
    """Left-stance angle theta_L (rad) that gives body orientation thb0 at time t0.

    ``theta_L = thb0 + psi_L + theta_m - pi/2`` (:func:`stance_angle` of the left hand).
    """
    t = ca.SX.sym("t")
    thb0 = ca.SX.sym("thb0")
    p = ca.SX.sym("p", N_PARAM)
    k = kinematics()(t=t, p=p)
    return ca.Function("theta_L0", [t, thb0, p], [stance_angle(LEFT, thb0, k["psiL"], k["thm"])],
                       ["t", "thb0", "p"], ["theta_L"])


def shoulder(side: Any, a: Any, alpha: Any) -> tuple[Any, Any]:
    """Shoulder position in the body frame, m: (-a cos alpha, a sin alpha) for the left.

    Floats give floats; CasADi symbols give symbols.
    """
    return (-side * a * ca.cos(alpha), a * ca.sin(alpha))


def arm_direction(side: Any, thm: Any) -> tuple[Any, Any]:
    """Unit vector of an arm in the body frame: (-sin theta_m, cos theta_m) for the left."""
    return (-side * ca.sin(thm), ca.cos(thm))


def attached(v: Any, side: Any) -> Any:
    """The attached arm's entry of a (left, right) pair; ``side`` +1 or -1, may be symbolic
    (the swinging arm's is ``attached(v, -side)``)."""
    left = (side + 1) / 2
    return left * v[0] + (1 - left) * v[1]


def rotation(angle: Any) -> Any:
    """Rotation matrix (2 x 2) by ``angle`` (rad), body frame to wall frame for theta_b:
    numpy for a float, CasADi for a symbol."""
    if isinstance(angle, (ca.SX, ca.MX, ca.DM)):
        cs: Any = ca.cos(angle)  # the type of angle
        sn: Any = ca.sin(angle)
        return ca.vertcat(ca.horzcat(cs, -sn), ca.horzcat(sn, cs))
    c, s = math.cos(angle), math.sin(angle)
    return np.array([[c, -s], [s, c]])


def body_pose(robot: Any, com: np.ndarray, theta_b: float, u_left: float, u_right: float,
              theta_m: float) -> dict[str, np.ndarray]:
    """World-frame geometry of the body at one instant (section 3), m, for drawing.

    Parameters
    ----------
    robot : RobotParams
        Gives a, alpha and the body's width and length.
    com : ndarray, shape (2,)
        COM position, m.
    theta_b, theta_m : float
        Body orientation and sprawl, rad.
    u_left, u_right : float
        Arm lengths, m.

    Returns
    -------
    dict
        ``corners`` (4, 2) of the body rectangle; ``shoulders`` and ``hands`` (2, 2), rows
        left then right.
    """
    rot = rotation(float(theta_b))
    w, h = robot.width / 2, robot.length / 2
    corners = np.array([[-w, -h], [w, -h], [w, h], [-w, h]])
    shoulders, hands = [], []
    for side, u in ((LEFT, u_left), (RIGHT, u_right)):
        s = np.array(shoulder(side, robot.a, robot.alpha))
        shoulders.append(s)
        hands.append(s + u * np.array(arm_direction(side, theta_m)))
    return {"corners": corners @ rot.T + com, "shoulders": np.array(shoulders) @ rot.T + com,
            "hands": np.array(hands) @ rot.T + com}
