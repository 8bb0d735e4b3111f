"""Stance-phase equations of motion (eqs. 2, 3, 5-8 of Ko et al. 2016).

One stance phase is a pendulum about the attached hand with a prescribed, time-varying
hand-COM distance r(t). Lagrange's equation in the stance angle theta gives

    m (r^2 + Rg^2) th_dd + 2 m r rd th_d + m g r cos th = side m Rg^2 (psi_dd + thm_dd) + Q

with side = +1 for the left hand, -1 for the right (the mirror image), and the resistance
Q = r f_res of :func:`resistance_force`. Signs follow ``shared/spec/model.md`` section 5.
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca

from .kinematics import side_terms
from .params import N_PARAM, unpack


def stance_coefficients(side: int, t: Any, p: Any) -> Any:
    """Time-only coefficients of the stance EOM: (r m, r_dot m/s, drive rad/s^2).

    ``drive = side * Rg^2 (psi_dd + thm_dd)`` is the prescribed-motion term of eqs. (5)/(6)
    divided by m; none of the three depends on the stance state, so an integrator can
    evaluate them once per stage time.
    """
    q = unpack(p)
    k = side_terms(side, t, p)
    return ca.vertcat(k["r"], k["rd"], side * q["Rg"] ** 2 * (k["psidd"] + k["thmdd"]))


def resistance_force(r: Any, rd: Any, thd: Any, q: dict[str, Any]) -> Any:
    """Resultant resistance on the COM along e_theta, N (eqs. 7, 8): Q / r.

    ``-F r th_d / sqrt(rd^2 + r^2 th_d^2 + eps^2) - C r th_d``: Coulomb friction F (N) with
    its singularity at rest regularised by eps (m/s), and viscous damping C (N s/m), both
    acting only perpendicular to the hand-COM line.
    """
    speed = ca.sqrt(rd**2 + r**2 * thd**2 + q["eps"] ** 2)  # regularised |v_COM rel. hand|
    return -q["F"] * r * thd / speed - q["C"] * r * thd  # (7), (8)


def acceleration_from_coefficients(x: Any, c: Any, p: Any) -> Any:
    """Stance angular acceleration theta_dd (rad/s^2) from eqs. (2), (3), (5)-(8).

    ``c`` = (r, r_dot, drive) from :func:`stance_coefficients`; x = (theta, theta_dot).
    """
    q = unpack(p)
    th, thd = x[0], x[1]
    r, rd, drive = c[0], c[1], c[2]
    gen_force = r * resistance_force(r, rd, thd, q) / q["m"]  # Q / m
    rhs = drive + gen_force - 2 * r * rd * thd - q["g"] * r * ca.cos(th)  # (5) left, (6) right
    return rhs / (r**2 + q["Rg"] ** 2)


def stance_acceleration(side: int, t: Any, x: Any, p: Any) -> Any:
    """Stance angular acceleration theta_dd (rad/s^2) of ``side`` at time t (eqs. 5, 6)."""
    return acceleration_from_coefficients(x, stance_coefficients(side, t, p), p)


@cache
def stance_ode(side: int) -> dict[str, ca.SX]:
    """The stance ODE of one side on a normalised interval, as a CasADi DAE dict.

    The interval [ta, ta + h] of absolute time is mapped to tau in [0, 1], t = ta + tau h,
    so one integrator serves a whole stance phase (ta = phase start, h = tp/2) and any
    multiple-shooting sub-interval. Parameters: ``vertcat(p, ta, h)``.
    """
    tau = ca.SX.sym("tau")
    x = ca.SX.sym("x", 2)  # (theta rad, theta_dot rad/s)
    pp = ca.SX.sym("pp", N_PARAM + 2)
    p, ta, h = pp[:N_PARAM], pp[N_PARAM], pp[N_PARAM + 1]
    t = ta + tau * h
    ode = h * ca.vertcat(x[1], stance_acceleration(side, t, x, p))
    return {"t": tau, "x": x, "p": pp, "ode": ode}
