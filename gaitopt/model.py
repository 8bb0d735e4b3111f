"""The hybrid two-arm climbing model of Ko et al. (2016) as CasADi expressions.

Everything here is symbolic: the gait parameters (Am, Om, phim, tp) and the physical
parameters (m, Rg, a, alpha, ln, l1, l2, g, F, C, eps) are inputs of the CasADi Functions,
so the same expressions serve forward simulation, sensitivities and optimisation.
Time derivatives of the prescribed motion are taken by CasADi's AD, never by finite
differences. Equation numbers refer to the paper; signs follow ``shared/spec/model.md``.

Sides are encoded as ``LEFT = +1`` and ``RIGHT = -1``; the right-hand equations are the
mirror images of the left-hand ones.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca

#: Names of the gait parameters in the parameter vector (rad, rad, rad, s).
GAIT_NAMES: tuple[str, ...] = ("Am", "Om", "phim", "tp")
#: Names of the physical parameters in the parameter vector (SI units, alpha in rad).
PHYS_NAMES: tuple[str, ...] = ("m", "Rg", "a", "alpha", "ln", "l1", "l2", "g", "F", "C", "eps")
#: Full parameter vector layout: gait parameters, then physical parameters.
PARAM_NAMES: tuple[str, ...] = GAIT_NAMES + PHYS_NAMES
N_PARAM = len(PARAM_NAMES)

LEFT = 1
RIGHT = -1


def _unpack(p: ca.SX) -> dict[str, ca.SX]:
    return {name: p[i] for i, name in enumerate(PARAM_NAMES)}


def sprawl(t: ca.SX, q: dict[str, ca.SX]) -> ca.SX:
    """Sprawl angle theta_m(t) = Am cos(w t + phim) + Om, rad (eq. 13)."""
    w = 2 * ca.pi / q["tp"]
    return q["Am"] * ca.cos(w * t + q["phim"]) + q["Om"]  # (13)


def crank_slider(c: ca.SX, q: dict[str, ca.SX]) -> ca.SX:
    """Arm length u(c) = ln + l1 cos c + sqrt(l2^2 - l1^2 sin^2 c), m (crank-slider)."""
    return q["ln"] + q["l1"] * ca.cos(c) + ca.sqrt(q["l2"] ** 2 - q["l1"] ** 2 * ca.sin(c) ** 2)


def arm_lengths(t: ca.SX, q: dict[str, ca.SX]) -> tuple[ca.SX, ca.SX, ca.SX]:
    """Left and right arm lengths uL, uR (m) and sprawl theta_m (rad) at time t (eq. 14)."""
    w = 2 * ca.pi / q["tp"]
    thm = sprawl(t, q)
    c_left = w * t - (thm - q["Om"])  # (14) left crank
    c_right = w * t + ca.pi - (thm - q["Om"])  # (14) right crank, half a turn later
    return crank_slider(c_left, q), crank_slider(c_right, q), thm


def hand_geometry(u: ca.SX, thm: ca.SX, q: dict[str, ca.SX]) -> tuple[ca.SX, ca.SX]:
    """Hand-COM distance r (m, eq. 1) and hand angle psi (rad, eq. 4) for one arm."""
    a = q["a"]
    r = ca.sqrt(a**2 + u**2 - 2 * a * u * ca.cos(thm + q["alpha"] + ca.pi / 2))  # (1)
    psi = ca.acos((u**2 + r**2 - a**2) / (2 * u * r))  # (4)
    return r, psi


@lru_cache(maxsize=None)
def kinematics() -> ca.Function:
    """CasADi Function of the prescribed motion and its AD time derivatives.

    Returns
    -------
    casadi.Function
        ``kin(t, p) -> (uL, uR, thm, rL, rR, psiL, psiR, rdL, rdR, psiddL, psiddR, thmdd)``
        with t in s and p the parameter vector (:data:`PARAM_NAMES`); lengths in m, angles
        in rad, rates in m/s, accelerations in rad/s^2.
    """
    t = ca.SX.sym("t")
    p = ca.SX.sym("p", N_PARAM)
    q = _unpack(p)
    u_l, u_r, thm = arm_lengths(t, q)
    r_l, psi_l = hand_geometry(u_l, thm, q)
    r_r, psi_r = hand_geometry(u_r, thm, q)

    def d(e: ca.SX) -> ca.SX:
        return ca.jacobian(e, t)  # exact time derivative by AD

    outs = [u_l, u_r, thm, r_l, r_r, psi_l, psi_r,
            d(r_l), d(r_r), d(d(psi_l)), d(d(psi_r)), d(d(thm))]
    names = ["uL", "uR", "thm", "rL", "rR", "psiL", "psiR",
             "rdL", "rdR", "psiddL", "psiddR", "thmdd"]
    return ca.Function("kinematics", [t, p], outs, ["t", "p"], names)


def _side_terms(side: int, t: ca.SX, p: ca.SX) -> dict[str, ca.SX]:
    k = kinematics()(t=t, p=p)
    s = "L" if side == LEFT else "R"
    o = "R" if side == LEFT else "L"
    return {"r": k["r" + s], "rd": k["rd" + s], "psi": k["psi" + s], "psidd": k["psidd" + s],
            "r_o": k["r" + o], "rd_o": k["rd" + o], "psi_o": k["psi" + o],
            "thm": k["thm"], "thmdd": k["thmdd"]}


def stance_coefficients(side: int, t: ca.SX, p: ca.SX) -> ca.SX:
    """Time-only coefficients of the stance EOM: (r m, r_dot m/s, drive rad/s^2).

    ``drive = side * Rg^2 (psi_dd + thm_dd)`` is the prescribed-motion term of eqs. (5)/(6)
    divided by m; none of the three depends on the stance state, so an integrator can
    evaluate them once per stage time.
    """
    q = _unpack(p)
    k = _side_terms(side, t, p)
    return ca.vertcat(k["r"], k["rd"], side * q["Rg"] ** 2 * (k["psidd"] + k["thmdd"]))


def acceleration_from_coefficients(x: ca.SX, c: ca.SX, p: ca.SX) -> ca.SX:
    """Stance angular acceleration theta_dd (rad/s^2) from eqs. (2), (3), (5)-(8).

    ``m (r^2 + Rg^2) th_dd + 2 m r rd th_d + m g r cos th = side m Rg^2 (psi_dd + thm_dd) + Q``
    with ``Q = -F r^2 th_d / sqrt(rd^2 + r^2 th_d^2 + eps^2) - C r^2 th_d`` (the Coulomb
    term regularised by eps, m/s); ``c`` from :func:`stance_coefficients`.
    """
    q = _unpack(p)
    th, thd = x[0], x[1]
    r, rd, drive = c[0], c[1], c[2]
    speed = ca.sqrt(rd**2 + r**2 * thd**2 + q["eps"] ** 2)  # regularised |v_COM rel. hand|
    gen_force = (-q["F"] * r**2 * thd / speed - q["C"] * r**2 * thd) / q["m"]  # (7), (8)
    rhs = drive + gen_force - 2 * r * rd * thd - q["g"] * r * ca.cos(th)  # (5) left, (6) right
    return rhs / (r**2 + q["Rg"] ** 2)


def stance_acceleration(side: int, t: ca.SX, x: ca.SX, p: ca.SX) -> ca.SX:
    """Stance angular acceleration theta_dd (rad/s^2) of ``side`` at time t (eqs. 5, 6)."""
    return acceleration_from_coefficients(x, stance_coefficients(side, t, p), p)


@lru_cache(maxsize=None)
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


def switch_state(side: int | ca.SX, x: ca.SX, hand: ca.SX, r_old: ca.SX, rd_old: ca.SX,
                 r_new: ca.SX, psi_sum: ca.SX, thm: ca.SX) -> tuple[ca.SX, ca.SX]:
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


@lru_cache(maxsize=None)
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
    k = _side_terms(side, ts, p)
    x_new, hand_new = switch_state(side, x, hand, k["r"], k["rd"], k["r_o"],
                                   k["psi"] + k["psi_o"], k["thm"])
    return ca.Function("reset", [ts, x, hand, p], [x_new, hand_new],
                       ["ts", "x", "hand", "p"], ["x_new", "hand_new"])


@lru_cache(maxsize=None)
def pose() -> ca.Function:
    """COM position (m) and body orientation theta_b (rad, 0 = upright) in stance.

    ``pose(side, t, x, hand, p) -> (com, thb)`` with side = +1 (left) or -1 (right).
    theta_b = theta_L - psi_L - theta_m + pi/2 (left), theta_R + psi_R + theta_m + pi/2
    (right) (section 3).
    """
    side = ca.SX.sym("side")
    t = ca.SX.sym("t")
    x = ca.SX.sym("x", 2)
    hand = ca.SX.sym("hand", 2)
    p = ca.SX.sym("p", N_PARAM)
    k = kinematics()(t=t, p=p)
    is_left = (side + 1) / 2
    r = is_left * k["rL"] + (1 - is_left) * k["rR"]
    psi = is_left * k["psiL"] + (1 - is_left) * k["psiR"]
    com = hand + r * ca.vertcat(ca.cos(x[0]), ca.sin(x[0]))
    thb = x[0] - side * (psi + k["thm"]) + ca.pi / 2
    return ca.Function("pose", [side, t, x, hand, p], [com, thb],
                       ["side", "t", "x", "hand", "p"], ["com", "thb"])


@lru_cache(maxsize=None)
def initial_stance_angle() -> ca.Function:
    """Left-stance angle theta_L (rad) that gives body orientation thb0 at time t0.

    ``theta_L = thb0 + psi_L + theta_m - pi/2`` (inverse of the section 3 relation).
    """
    t = ca.SX.sym("t")
    thb0 = ca.SX.sym("thb0")
    p = ca.SX.sym("p", N_PARAM)
    k = kinematics()(t=t, p=p)
    return ca.Function("theta_L0", [t, thb0, p], [thb0 + k["psiL"] + k["thm"] - ca.pi / 2],
                       ["t", "thb0", "p"], ["theta_L"])


#: Crank angle of each arm at the home pose (rad): left at full extension, right retracted.
CRANK_HOME = {LEFT: 0.0, RIGHT: ca.pi}


@lru_cache(maxsize=None)
def drive_jets() -> ca.Function:
    """Arm geometry from the achieved motor angles and their time derivatives (section 9).

    The crank of each arm turns by phi / N relative to the body, the sprawl is theta_m; the
    slider's rail turns with the sprawl, so c = phi / N - (theta_m - theta_m_home) + c_home
    (eq. 14 with the home calibration; c_home in :data:`CRANK_HOME`). Derivatives by AD
    (chain rule through ``jtimes``).

    Returns
    -------
    casadi.Function
        ``jets(q[3], qd[3], qdd[3], p, home, N) -> (u[2], ud[2], r[2], rd[2], rdd[2], psi[2],
        drive[2], du_dc[2])`` with q = (phi_L rad, phi_R rad, theta_m rad) and derivatives;
        per arm (left, right): length u (m) and rate, hand-COM distance r (eq. 1) with its
        first and second derivatives, hand angle psi (eq. 4), the EOM drive term
        side Rg^2 (psi_dd + theta_m_dd) (rad/s^2, cf. :func:`stance_coefficients`) and the
        crank-slider slope du/dc (m/rad).
    """
    qv, qd, qdd = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("qdd", 3)
    p = ca.SX.sym("p", N_PARAM)
    home, n_ratio = ca.SX.sym("home"), ca.SX.sym("N")
    q = _unpack(p)
    thm = qv[2]
    outs: dict[str, list[ca.SX]] = {k: [] for k in ("u", "ud", "r", "rd", "rdd", "psi", "drive",
                                                    "du_dc")}

    def dt(e: ca.SX) -> ca.SX:
        return ca.jtimes(e, qv, qd)

    def dtt(e: ca.SX) -> ca.SX:
        return ca.jtimes(dt(e), qv, qd) + ca.jtimes(e, qv, qdd)

    for i, side in enumerate((LEFT, RIGHT)):
        c = qv[i] / n_ratio - (thm - home) + CRANK_HOME[side]  # (14) with the home constant
        u = crank_slider(c, q)
        r, psi = hand_geometry(u, thm, q)
        outs["u"].append(u), outs["ud"].append(dt(u))
        outs["r"].append(r), outs["rd"].append(dt(r)), outs["rdd"].append(dtt(r))
        outs["psi"].append(psi)
        outs["drive"].append(side * q["Rg"] ** 2 * (dtt(psi) + dtt(thm)))
        outs["du_dc"].append(ca.jacobian(u, qv[i]) * n_ratio)
    names = list(outs)
    return ca.Function("drive_jets", [qv, qd, qdd, p, home, n_ratio],
                       [ca.cse(ca.vertcat(*outs[k])) for k in names],
                       ["q", "qd", "qdd", "p", "home", "N"], names)
