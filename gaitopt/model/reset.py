"""The hand switch: the reset map between stance phases (eqs. 9-12 of Ko et al. 2016).

At a switch from the old hand to the new one at time ts, the stance angle jumps so that the
body orientation is continuous (eq. 10), the rate so that the COM velocity component
perpendicular to the new hand-COM line is continuous (eq. 11), and the new foothold is where
the new hand is (eq. 9). Right to left is the mirror of left to right.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca

from .kinematics import side_terms
from .params import N_PARAM


def switch_state(side: Any, x: Any, hand: Any, r_old: Any, rd_old: Any, r_new: Any,
                 psi_sum: Any, thm: Any) -> tuple[Any, Any]:
    """The reset map (eqs. 9-12) in terms of the arm geometry at the switch.

    ``side`` is the old hand (+1 left, -1 right); r, r_dot of the old arm, r of the new one,
    psi_sum = psi_L + psi_R, theta_m; returns the new stance state and the new foothold (m).
    """
    th_f, thd_f = x[0], x[1]
    th_i = th_f - side * (2 * thm + psi_sum)  # (10) and its mirror
    dth = th_f - th_i
    thd_i = (rd_old * ca.sin(dth) + r_old * thd_f * ca.cos(dth)) / r_new  # (11)
    hand_new = hand + r_old * ca.vertcat(ca.cos(th_f), ca.sin(th_f)) \
        - r_new * ca.vertcat(ca.cos(th_i), ca.sin(th_i))  # (9)
    return ca.vertcat(th_i, thd_i), hand_new


@cache
def reset_map(side: int) -> ca.Function:
    """Hand switch from ``side`` to the other hand at time ts (eqs. 9-12).

    Returns
    -------
    casadi.Function
        ``reset(ts, x, hand, p) -> (x_new, hand_new)``: x = (theta, theta_dot) of the old
        stance at ts, hand = old foothold (m); x_new in the new hand's frame, hand_new the
        new foothold (m).
    """
    ts = ca.SX.sym("ts")
    x = ca.SX.sym("x", 2)
    hand = ca.SX.sym("hand", 2)
    p = ca.SX.sym("p", N_PARAM)
    k = side_terms(side, ts, p)
    x_new, hand_new = switch_state(side, x, hand, k["r"], k["rd"], k["r_o"],
                                   k["psi"] + k["psi_o"], k["thm"])
    return ca.Function("reset", [ts, x, hand, p], [x_new, hand_new],
                       ["ts", "x", "hand", "p"], ["x_new", "hand_new"])


@cache
def switch_geometry() -> ca.Function:
    """The reset map with the geometry given numerically (the closed loop's achieved arms).

    ``switch(side, x, hand, r_old, rd_old, r_new, psi_sum, thm) -> (x_new, hand_new)``.
    """
    side, x, hand = ca.SX.sym("side"), ca.SX.sym("x", 2), ca.SX.sym("hand", 2)
    r_old, rd_old, r_new = ca.SX.sym("r_old"), ca.SX.sym("rd_old"), ca.SX.sym("r_new")
    psi_sum, thm = ca.SX.sym("psi_sum"), ca.SX.sym("thm")
    x_new, hand_new = switch_state(side, x, hand, r_old, rd_old, r_new, psi_sum, thm)
    return ca.Function("switch", [side, x, hand, r_old, rd_old, r_new, psi_sum, thm],
                       [x_new, hand_new])
