"""Strides integrated in their phase sigma: the time t(sigma) and the RK4 in sigma.

A transition stride (:mod:`gaitopt.model.transition`, :mod:`gaitopt.model.freeform_transition`)
has a period that varies over the stride, tp(sigma) = tp_A + b(u0 + du sigma) (tp_B - tp_A)
with the quintic b of :func:`gaitopt.core.schedule.blend`. Its time is t(sigma) = integral of
tp over [0, sigma], and its stance ODE (eqs. 2-8) is integrated in sigma, d x / d sigma =
tp(sigma) d x / d t, by the package's one fixed-step RK4
(:func:`gaitopt.model.stance.rk4_tabulated`) with tp(sigma) as the coefficient table's 4th row.
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import casadi as ca

from gaitopt.core.schedule import blend

from .kinematics import crank_slider, hand_geometry
from .params import N_PARAM
from .stance import rk4_tabulated, stance_rhs

__all__ = ["MOTION_NAMES", "phase_motion_outputs", "phase_rk4", "stride_time"]

#: Outputs of a transition's prescribed motion at a phase (``phase_motion`` Functions).
MOTION_NAMES = ["uL", "uR", "thm", "rL", "rR", "psiL", "psiR", "rdL", "rdR", "psiddL",
                "psiddR", "thmdd", "tp"]

#: Gauss-Legendre nodes and weights on [0, 1], exact for the quintic tp(sigma).
_GAUSS = ((0.5 - math.sqrt(15) / 10, 5 / 18), (0.5, 8 / 18), (0.5 + math.sqrt(15) / 10, 5 / 18))


def stride_time(sigma: Any, tpA: Any, tpB: Any, u0: Any, du: Any) -> Any:
    """Time since a stride's start at its phase sigma, s: the integral of tp over [0, sigma].

    tp(sigma) = tpA + b(u0 + du sigma) (tpB - tpA) is a quintic in sigma, so the 3-point
    Gauss-Legendre rule is exact; an ordinary stride (du = 0, tpA = tpB) gives tp sigma.
    """
    return sigma * sum(w * (tpA + blend(u0 + du * sigma * x) * (tpB - tpA)) for x, w in _GAUSS)


def phase_motion_outputs(sigma: ca.SX, c_left: ca.SX, c_right: ca.SX, thm: ca.SX, tp: ca.SX,
                         q: dict[str, Any]) -> list[ca.SX]:
    """A transition's prescribed motion at phase sigma from its crank angles (rad, relative
    to the slider's rail), sprawl theta_m (rad) and period tp(sigma) (s), in the order of
    :data:`MOTION_NAMES`: arm lengths (m, eq. 14), sprawl, r (m, eq. 1), psi (rad, eq. 4),
    r_dot (m/s), psi_ddot and theta_m_ddot (rad/s^2) by AD with d/dt = (1/tp) d/dsigma, tp.
    The physical parameters are ``q``'s (:func:`gaitopt.model.params.unpack`)."""
    u_l = crank_slider(c_left, q)  # (14)
    u_r = crank_slider(c_right, q)
    r_l, psi_l = hand_geometry(u_l, thm, q)  # (1), (4)
    r_r, psi_r = hand_geometry(u_r, thm, q)

    def d(e: ca.SX) -> ca.SX:
        return ca.jacobian(e, sigma) / tp  # d/dt = (1/tp(sigma)) d/dsigma, by AD

    return [u_l, u_r, thm, r_l, r_r, psi_l, psi_r, d(r_l), d(r_r), d(d(psi_l)), d(d(psi_r)),
            d(d(thm)), tp]


@cache
def phase_rk4(samples: int, substeps: int) -> ca.Function:
    """Fixed-step RK4 in sigma over one step (half a stride) with tabulated coefficients
    (:func:`gaitopt.model.stance.rk4_tabulated`; the table's 4th row is tp(sigma))."""
    def f(x: ca.SX, c: ca.SX, p: ca.SX) -> ca.SX:  # d/dsigma = tp(sigma) d/dt
        return c[3] * stance_rhs(x, c[:3], p)  # (2)-(8)

    rk4 = rk4_tabulated("phase_rk4_core", f, 4, samples, substeps)
    x0, coefs, p = ca.MX.sym("x0", 2), ca.MX.sym("coefs", 4, 2 * samples * substeps + 1), \
        ca.MX.sym("p", N_PARAM)
    return ca.Function("phase_rk4", [x0, coefs, p], [rk4(x0, coefs, p, 0.5)])
