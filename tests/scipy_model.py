"""Independent numpy/scipy implementation of the hybrid two-arm climbing model.

This is the reference that ``gaitopt``'s CasADi model is checked against. It is written
from ``shared/spec/model.md`` alone and shares no code with ``gaitopt.model``: no CasADi,
no automatic differentiation. The time derivatives of the prescribed motion (r_dot,
psi_ddot, theta_m_ddot) are derived by hand below, the chain rule written out term by
term, so that agreement with gaitopt also checks CasADi's AD. Equation numbers (1)-(14)
are those of Ko et al. (2016) as restated in model.md; section numbers (section 3 etc.)
refer to model.md.

Conventions (model.md): x right, y up the wall, gravity -g y. theta is the world angle of
the vector attached hand -> COM. Left hand attached on [0, tp/2], right on [tp/2, tp], ...
Side is encoded as +1 (left) and -1 (right).

Units: SI throughout, angles in rad. Gait parameters are plain floats (Am, Om, phim in rad,
tp in s); the physical parameters come from a dict or any object with the attributes
m, Rg, a, alpha, ln, l1, l2, g, F, C, eps (e.g. ``gaitopt.RobotParams``, used as plain data).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from types import SimpleNamespace

import numpy as np
from scipy.integrate import solve_ivp

LEFT = 1
RIGHT = -1
PHYS_NAMES = ("m", "Rg", "a", "alpha", "ln", "l1", "l2", "g", "F", "C", "eps")

# Elementary functions for scalars (fast, used by the ODE right-hand side) and for arrays
# (used by the finite-difference checks). The kinematics below is written once against
# this small interface.
_SCALAR = SimpleNamespace(sin=math.sin, cos=math.cos, sqrt=math.sqrt, acos=math.acos)
_ARRAY = SimpleNamespace(sin=np.sin, cos=np.cos, sqrt=np.sqrt, acos=np.arccos)


@dataclass(frozen=True)
class Model:
    """Gait and physical parameters as plain floats (SI units, angles in rad)."""

    Am: float
    Om: float
    phim: float
    tp: float
    m: float
    Rg: float
    a: float
    alpha: float
    ln: float
    l1: float
    l2: float
    g: float
    F: float
    C: float
    eps: float

    @classmethod
    def make(cls, Am: float, Om: float, phim: float, tp: float, phys) -> Model:
        """Build from gait floats (rad, rad, rad, s) and a dict / attribute object."""
        get = phys.__getitem__ if isinstance(phys, dict) else lambda k: getattr(phys, k)
        return cls(float(Am), float(Om), float(phim), float(tp),
                   **{k: float(get(k)) for k in PHYS_NAMES})

    @property
    def omega(self) -> float:
        return 2.0 * math.pi / self.tp


def gait_from_degrees(Am_deg: float, Om_deg: float, phim_deg: float, tp: float
                      ) -> tuple[float, float, float, float]:
    """(Am, Om, phim, tp) in rad, rad, rad, s from degrees and seconds."""
    return math.radians(Am_deg), math.radians(Om_deg), math.radians(phim_deg), float(tp)


# ---------------------------------------------------------------------------------------
# Prescribed motion and its exact time derivatives (sections 3-4, eqs. 1, 4, 13, 14)
# ---------------------------------------------------------------------------------------

def sprawl(md: Model, t, f=_ARRAY):
    """theta_m and its first two time derivatives (eq. 13).

    theta_m   =  Am cos(w t + phim) + Om
    theta_m'  = -Am w   sin(w t + phim)
    theta_m'' = -Am w^2 cos(w t + phim)
    """
    w = md.omega
    ph = w * t + md.phim
    return (md.Am * f.cos(ph) + md.Om,          # (13)
            -md.Am * w * f.sin(ph),
            -md.Am * w * w * f.cos(ph))


def arm_length(md: Model, side: int, t, f=_ARRAY):
    """Arm length u of one side and its first two time derivatives (eq. 14).

    Crank angle c = w t + c0 - (theta_m - Om), c0 = 0 (left) or pi (right), so
        c' = w - theta_m',   c'' = -theta_m''.
    Crank-slider u(c) = ln + l1 cos c + S,  S = sqrt(l2^2 - l1^2 sin^2 c):
        du/dc   = -l1 sin c - l1^2 sin c cos c / S
        d2u/dc2 = -l1 cos c - l1^2 cos 2c / S - (l1^2 sin c cos c)^2 / S^3
      (from d/dc [q/S] = q'/S - q S'/S^2 with q = l1^2 sin c cos c, q' = l1^2 cos 2c and
       S' = -q/S).
    Chain rule: u' = u_c c',  u'' = u_cc c'^2 + u_c c''.
    """
    thm, thm_d, thm_dd = sprawl(md, t, f)
    c0 = 0.0 if side == LEFT else math.pi
    c = md.omega * t + c0 - (thm - md.Om)         # (14)
    c_d = md.omega - thm_d
    c_dd = -thm_dd
    sc, cc = f.sin(c), f.cos(c)
    S = f.sqrt(md.l2 ** 2 - md.l1 ** 2 * sc * sc)
    q = md.l1 ** 2 * sc * cc
    u = md.ln + md.l1 * cc + S                    # crank-slider
    u_c = -md.l1 * sc - q / S
    u_cc = -md.l1 * cc - md.l1 ** 2 * (cc * cc - sc * sc) / S - q * q / S ** 3
    u_d = u_c * c_d
    u_dd = u_cc * c_d * c_d + u_c * c_dd
    return u, u_d, u_dd


def hand_kinematics(md: Model, side: int, t, f=_ARRAY):
    """Everything the stance dynamics needs from the prescribed motion of one side.

    Returns a dict with u, r, psi (eqs. 1, 4), their time derivatives r_d, r_dd, psi_d,
    psi_dd, and theta_m, theta_m_d, theta_m_dd (eq. 13).

    Eq. (1): R = r^2 = a^2 + u^2 - 2 a u K,  K = cos(beta),  beta = theta_m + alpha + pi/2
        K'  = -sin(beta) theta_m'
        K'' = -cos(beta) theta_m'^2 - sin(beta) theta_m''
        R'  = 2 u u' - 2 a (u' K + u K')
        R'' = 2 u'^2 + 2 u u'' - 2 a (u'' K + 2 u' K' + u K'')
        r' = R' / (2 r),   r'' = (R''/2 - r'^2) / r            (from (r^2)'' = 2 r'^2 + 2 r r'')
    Eq. (4): psi = arccos(w),  w = Nw / Dw,  Nw = u^2 + R - a^2,  Dw = 2 u r
        Nw'  = 2 u u' + R',             Nw'' = 2 u'^2 + 2 u u'' + R''
        Dw'  = 2 (u' r + u r'),         Dw'' = 2 (u'' r + 2 u' r' + u r'')
        w'   = (Nw' - w Dw') / Dw,      w''  = (Nw'' - 2 w' Dw' - w Dw'') / Dw
        psi'  = -w' / sqrt(1 - w^2)
        psi'' = -w'' / sqrt(1 - w^2) - w w'^2 / (1 - w^2)^(3/2)
    """
    thm, thm_d, thm_dd = sprawl(md, t, f)
    u, u_d, u_dd = arm_length(md, side, t, f)
    a = md.a
    beta = thm + md.alpha + math.pi / 2
    K, sb = f.cos(beta), f.sin(beta)
    K_d = -sb * thm_d
    K_dd = -K * thm_d * thm_d - sb * thm_dd
    R = a * a + u * u - 2 * a * u * K                               # (1), squared
    R_d = 2 * u * u_d - 2 * a * (u_d * K + u * K_d)
    R_dd = 2 * u_d * u_d + 2 * u * u_dd - 2 * a * (u_dd * K + 2 * u_d * K_d + u * K_dd)
    r = f.sqrt(R)                                                    # (1)
    r_d = R_d / (2 * r)
    r_dd = (R_dd / 2 - r_d * r_d) / r
    Nw = u * u + R - a * a
    Nw_d = 2 * u * u_d + R_d
    Nw_dd = 2 * u_d * u_d + 2 * u * u_dd + R_dd
    Dw = 2 * u * r
    Dw_d = 2 * (u_d * r + u * r_d)
    Dw_dd = 2 * (u_dd * r + 2 * u_d * r_d + u * r_dd)
    w = Nw / Dw
    w_d = (Nw_d - w * Dw_d) / Dw
    w_dd = (Nw_dd - 2 * w_d * Dw_d - w * Dw_dd) / Dw
    s2 = 1 - w * w                                                   # sin^2 psi
    psi = f.acos(w)                                                  # (4)
    psi_d = -w_d / f.sqrt(s2)
    psi_dd = -w_dd / f.sqrt(s2) - w * w_d * w_d / (s2 * f.sqrt(s2))
    return {"u": u, "u_d": u_d, "r": r, "r_d": r_d, "r_dd": r_dd,
            "psi": psi, "psi_d": psi_d, "psi_dd": psi_dd,
            "thm": thm, "thm_d": thm_d, "thm_dd": thm_dd}


# ---------------------------------------------------------------------------------------
# Stance dynamics (section 5, eqs. 2, 3, 5-8)
# ---------------------------------------------------------------------------------------

def stance_rhs(md: Model, side: int, t: float, x) -> list[float]:
    """d/dt (theta, theta_dot) of one stance phase.

    m (r^2 + Rg^2) th'' + 2 m r r' th' + m g r cos th = side m Rg^2 (psi'' + theta_m'') + Q
    Q = -F r^2 th' / sqrt(r'^2 + r^2 th'^2 + eps^2) - C r^2 th'      (eps regularisation)
    side = +1: left stance, eq. (5); side = -1: right stance, eq. (6) (mirror, sign flip).
    """
    th, thd = float(x[0]), float(x[1])
    k = hand_kinematics(md, side, t, _SCALAR)
    r, rd = k["r"], k["r_d"]
    m, rg2 = md.m, md.Rg * md.Rg
    speed = math.sqrt(rd * rd + r * r * thd * thd + md.eps * md.eps)
    Q = -md.F * r * r * thd / speed - md.C * r * r * thd            # (7), (8)
    lhs_rest = 2 * m * r * rd * thd + m * md.g * r * math.cos(th)
    thdd = (side * m * rg2 * (k["psi_dd"] + k["thm_dd"]) + Q - lhs_rest) / (m * (r * r + rg2))
    return [thd, thdd]                                               # (5) / (6)


def body_angle(md: Model, side: int, t: float, th: float) -> float:
    """Body orientation theta_b (rad, 0 upright) in stance (section 3)."""
    k = hand_kinematics(md, side, t, _SCALAR)
    return th - side * (k["psi"] + k["thm"]) + math.pi / 2


def reset(md: Model, side: int, ts: float, x, hand):
    """Hand switch from ``side`` to the other side at time ts (eqs. 9-11 and mirror).

    L -> R:  th_R,i = th_L,f - (2 theta_m + psi_L + psi_R)                           (10)
             thd_R,i = (r_L' sin(th_L,f - th_R,i) + r_L thd_L,f cos(th_L,f - th_R,i)) / r_R  (11)
             new hand = old hand + r_L e(th_L,f) - r_R e(th_R,i),  e(a) = (cos a, sin a)  (9)
    R -> L:  th_L,i = th_R,f + (2 theta_m + psi_L + psi_R), and (9), (11) with L, R swapped.
    """
    old = hand_kinematics(md, side, ts, _SCALAR)
    new = hand_kinematics(md, -side, ts, _SCALAR)
    th_f, thd_f = float(x[0]), float(x[1])
    th_i = th_f - side * (2 * old["thm"] + old["psi"] + new["psi"])   # (10) / mirror
    d = th_f - th_i
    thd_i = (old["r_d"] * math.sin(d) + old["r"] * thd_f * math.cos(d)) / new["r"]  # (11)
    hand_new = (hand[0] + old["r"] * math.cos(th_f) - new["r"] * math.cos(th_i),  # (9)
                hand[1] + old["r"] * math.sin(th_f) - new["r"] * math.sin(th_i))
    return np.array([th_i, thd_i]), np.array(hand_new)


# ---------------------------------------------------------------------------------------
# Hybrid simulation (sections 6-7)
# ---------------------------------------------------------------------------------------

@dataclass
class RefResult:
    """Output of :func:`simulate`.

    footholds : (steps + 1, 2) m, the attached hand of each step then the last grabbed hand
    x_start, x_end : (steps, 2) stance state (theta rad, theta_dot rad/s) at each phase's
        start (after the reset) and end (before the reset)
    nfev : total number of right-hand-side evaluations over all phases
    """

    footholds: np.ndarray
    x_start: np.ndarray
    x_end: np.ndarray
    nfev: int


def simulate(Am: float, Om: float, phim: float, tp: float, phys, steps: int = 8,
             theta_b0: float = 0.0, rtol: float = 1e-11, atol: float = 1e-12,
             method: str = "DOP853") -> RefResult:
    """Simulate ``steps`` stance phases from rest, left hand attached at the origin.

    Gait parameters in rad, rad, rad, s; ``phys`` a dict or object of :data:`PHYS_NAMES`.
    Initial condition (section 7): t = 0, body orientation theta_b0, theta_dot = 0, so
    theta_L(0) = theta_b0 + psi_L(0) + theta_m(0) - pi/2 (inverse of section 3).
    """
    md = Model.make(Am, Om, phim, tp, phys)
    half = md.tp / 2
    k0 = hand_kinematics(md, LEFT, 0.0, _SCALAR)
    x = np.array([theta_b0 + k0["psi"] + k0["thm"] - math.pi / 2, 0.0])
    hand = np.zeros(2)
    footholds, xs, xe, nfev = [hand], [], [], 0
    side = LEFT
    for k in range(steps):
        ta, tb = k * half, (k + 1) * half
        sol = solve_ivp(lambda t, y, s=side: stance_rhs(md, s, t, y), (ta, tb), x,
                        method=method, rtol=rtol, atol=atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed in step {k + 1}: {sol.message}")
        nfev += sol.nfev
        xs.append(x)
        xe.append(sol.y[:, -1].copy())
        x, hand = reset(md, side, tb, sol.y[:, -1], hand)
        footholds.append(hand)
        side = -side
    return RefResult(np.array(footholds), np.array(xs), np.array(xe), int(nfev))


def footholds(Am: float, Om: float, phim: float, tp: float, phys, **kw) -> np.ndarray:
    """Footholds (steps + 1, 2) in m; keyword arguments as :func:`simulate`."""
    return simulate(Am, Om, phim, tp, phys, **kw).footholds


def count_rhs_evaluations(Am: float, Om: float, phim: float, tp: float, phys, **kw) -> int:
    """Number of right-hand-side evaluations of one simulation (arguments as :func:`simulate`)."""
    return simulate(Am, Om, phim, tp, phys, **kw).nfev


def com_at(Am: float, Om: float, phim: float, tp: float, phys, times, theta_b0: float = 0.0,
           rtol: float = 1e-10, atol: float = 1e-12, method: str = "DOP853") -> np.ndarray:
    """COM position (m), shape (n, 2), at gait times ``times`` (s, any order).

    Before t = 0 the robot hangs at rest in the initial pose (section 7: left hand at the
    origin, body orientation theta_b0), so the COM there is the initial one. From t = 0 the
    hybrid model is integrated phase by phase (as :func:`simulate`) and each phase's COM,
    hand + r(t) (cos theta, sin theta) (section 3), is evaluated at the requested times
    inside it (``solve_ivp``'s ``t_eval``).
    """
    md = Model.make(Am, Om, phim, tp, phys)
    times = np.asarray(times, dtype=float)
    out = np.empty((len(times), 2))
    half = md.tp / 2
    k0 = hand_kinematics(md, LEFT, 0.0, _SCALAR)
    x = np.array([theta_b0 + k0["psi"] + k0["thm"] - math.pi / 2, 0.0])
    rest = times < 0
    out[rest] = k0["r"] * np.array([math.cos(x[0]), math.sin(x[0])])
    hand = np.zeros(2)
    side = LEFT
    steps = int(math.ceil(times.max() / half)) if times.max() > 0 else 0
    for k in range(steps):
        ta, tb = k * half, (k + 1) * half
        inside = (times >= ta) & (times < tb) if k < steps - 1 else (times >= ta)
        t_eval = np.unique(np.r_[times[inside], tb])
        sol = solve_ivp(lambda t, y, s=side: stance_rhs(md, s, t, y), (ta, tb), x,
                        method=method, rtol=rtol, atol=atol, t_eval=t_eval)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed in step {k + 1}: {sol.message}")
        th = sol.y[0]
        r = hand_kinematics(md, side, sol.t, _ARRAY)["r"]
        com = hand + np.column_stack([r * np.cos(th), r * np.sin(th)])
        out[inside] = com[np.searchsorted(sol.t, times[inside])]
        x, hand = reset(md, side, tb, sol.y[:, -1], hand)
        side = -side
    return out
