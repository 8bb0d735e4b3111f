"""The free-form gait's prescribed motion in CasADi: the same model, other motor profiles.

A free-form gait (:mod:`gaitopt.core.freeform`) replaces eqs. (13), (14) by harmonic series
over the stride phase sigma = t / tp:

    theta_m = Om + sum_k a_k cos(2 pi k sigma) + b_k sin(2 pi k sigma)
    rho_L   = 2 pi sigma + sum_k c_k cos(2 pi k sigma) + d_k sin(2 pi k sigma)
    rho_R   = rho_L(sigma - 1/2) + 2 pi                (the left's profile half a stride later)
    c_L = rho_L - (theta_m - Om),  c_R = rho_R - (theta_m - Om)             (14)
    u   = ln + l1 cos c + sqrt(l2^2 - l1^2 sin^2 c)                         (crank-slider)

and the motor angles (eq. 15 with the home constant) phi_L = N (rho_L + Om - home), phi_R =
N (rho_R - pi + Om - home), phi_S = Ns (theta_m - home). Everything downstream is the
paper's model unchanged: r, psi (eqs. 1, 4) and the time derivatives by AD (d/dt =
(1/tp) d/dsigma), the stance ODE (eqs. 2-8), the reset map (eqs. 9-12), the claws, the
motor loads. The Functions here take the model's parameter vector p (its tp, Om and the
physical entries; Am and phim are not used) and the shape vector h = (a_1..a_K, b_1..b_K,
c_1..c_K, d_1..d_K) in rad. With a_1 = Am cos phim, b_1 = -Am sin phim and every other
entry 0 they compute the sinusoidal gait's motion (to rounding).
"""

from __future__ import annotations

from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from . import stance
from .claw import claw_slip, grab_terms
from .drive import EFFORT_OUT, effort_terms
from .kinematics import (
    KINEMATICS_OUT,
    LEFT,
    RIGHT,
    body_angle,
    crank_slider,
    motion_terms,
    stance_angle,
)
from .params import N_PARAM, unpack
from .reset import switch_state


def harmonic_series(sigma: Any, cos: Any, sin: Any, sign: float = 1.0) -> Any:
    """sum_k sign^k (cos_k cos(2 pi k sigma) + sin_k sin(2 pi k sigma)), k = 1..len(cos).

    CasADi (or float) expression; cos(2 pi k sigma) and sin(2 pi k sigma) by the angle-sum
    recurrence from the first harmonic. ``sign`` = -1 shifts the series by half a period.
    """
    c1, s1 = ca.cos(2 * ca.pi * sigma), ca.sin(2 * ca.pi * sigma)
    ck, sk = c1, s1
    total = 0
    for k in range(cos.shape[0] if hasattr(cos, "shape") else len(cos)):
        f = sign ** (k + 1)
        total = total + f * (cos[k] * ck + sin[k] * sk)
        ck, sk = ck * c1 - sk * s1, sk * c1 + ck * s1
    return total


def split_shape(h: Any, harmonics: int) -> tuple[Any, Any, Any, Any]:
    """(a, b, c, d) of a shape vector h of 4 K entries."""
    k = harmonics
    return h[0:k], h[k:2 * k], h[2 * k:3 * k], h[3 * k:4 * k]


def profiles(sigma: Any, q: dict[str, Any], h: Any, harmonics: int) -> tuple[Any, Any, Any]:
    """Sprawl theta_m (rad) and the crank rotations rho_L, rho_R relative to the body (rad,
    each from the left crank's home) at phase sigma (module docstring)."""
    a, b, c, d = split_shape(h, harmonics)
    thm = q["Om"] + harmonic_series(sigma, a, b)
    rho_l = 2 * ca.pi * sigma + harmonic_series(sigma, c, d)
    rho_r = 2 * ca.pi * sigma + ca.pi + harmonic_series(sigma, c, d, -1.0)  # half a stride on
    return thm, rho_l, rho_r


def arm_lengths(t: Any, q: dict[str, Any], h: Any, harmonics: int) -> tuple[Any, Any, Any]:
    """Left and right arm lengths (m) and the sprawl (rad) at time t (s) (eq. 14)."""
    thm, rho_l, rho_r = profiles(t / q["tp"], q, h, harmonics)
    swing = thm - q["Om"]  # the slider's rail turns with the sprawl
    return crank_slider(rho_l - swing, q), crank_slider(rho_r - swing, q), thm


def motor_angles(t: Any, q: dict[str, Any], h: Any, harmonics: int, home: Any,
                 N: Any) -> tuple[Any, Any, Any]:
    """Motor-shaft angles of the arms (rad, from home) and the sprawl theta_m (rad) at time t
    (eq. 15): phi_L = N (rho_L + Om - home), phi_R = N (rho_R - pi + Om - home)."""
    thm, rho_l, rho_r = profiles(t / q["tp"], q, h, harmonics)
    return N * (rho_l + q["Om"] - home), N * (rho_r - ca.pi + q["Om"] - home), thm


@cache
def kinematics(harmonics: int) -> ca.Function:
    """The free-form motion and its AD time derivatives: ``kin(t, p, h)`` with the outputs
    of :func:`gaitopt.model.kinematics.kinematics` (:data:`KINEMATICS_OUT`)."""
    t, p, h = ca.SX.sym("t"), ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    q = unpack(p)
    u_l, u_r, thm = arm_lengths(t, q, h, harmonics)
    return ca.Function(f"freeform_kinematics_{harmonics}", [t, p, h],
                       motion_terms(t, u_l, u_r, thm, q), ["t", "p", "h"], list(KINEMATICS_OUT))


def side_terms(side: int, t: Any, p: Any, h: Any, harmonics: int) -> dict[str, Any]:
    """The attached arm's (``side``) and the other arm's motion terms at t."""
    k = kinematics(harmonics)(t=t, p=p, h=h)
    s, o = ("L", "R") if side == LEFT else ("R", "L")
    return {"r": k["r" + s], "rd": k["rd" + s], "psi": k["psi" + s], "psidd": k["psidd" + s],
            "r_o": k["r" + o], "rd_o": k["rd" + o], "psi_o": k["psi" + o],
            "thm": k["thm"], "thmdd": k["thmdd"]}


@cache
def phase_tables(side: int, samples: int, substeps: int, harmonics: int) -> ca.Function:
    """The free-form twin of :func:`gaitopt.model.stance.phase_tables`.

    ``tables(p, h, ta, dt) -> (coefs[3 x 2n+1], kin[3 x S+1])``: the EOM coefficients (r,
    r_dot, drive = side Rg^2 (psi_dd + theta_m_dd)) at the RK4 step ends and midpoints of
    [ta, ta + dt] and (r, psi, theta_m) of the attached arm at its S + 1 sample times.
    """
    n = samples * substeps
    t, p_sx, h_sx = ca.SX.sym("t"), ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    k = side_terms(side, t, p_sx, h_sx, harmonics)
    rg = unpack(p_sx)["Rg"]
    coef = ca.Function("coef", [t, p_sx, h_sx],
                       [ca.cse(ca.vertcat(k["r"], k["rd"], side * rg**2 * (k["psidd"]
                                                                           + k["thmdd"])))])
    kin = ca.Function("kin", [t, p_sx, h_sx], [ca.cse(ca.vertcat(k["r"], k["psi"], k["thm"]))])
    p, h = ca.MX.sym("p", N_PARAM), ca.MX.sym("h", 4 * harmonics)
    ta, dt = ca.MX.sym("ta"), ca.MX.sym("dt")
    coefs = coef.map(2 * n + 1)(ta + dt * ca.DM(np.linspace(0.0, 1.0, 2 * n + 1)).T, p, h)
    kins = kin.map(samples + 1)(ta + dt * ca.DM(np.linspace(0.0, 1.0, samples + 1)).T, p, h)
    tag = "L" if side == LEFT else "R"
    return ca.Function(f"freeform_tables_{tag}_{samples}x{substeps}_{harmonics}",
                       [p, h, ta, dt], [coefs, kins], ["p", "h", "ta", "dt"], ["coefs", "kin"])


@cache
def reset_map(side: int, harmonics: int) -> ca.Function:
    """The hand switch from ``side`` (eqs. 9-12): ``reset(ts, x, hand, p, h) -> (x_new,
    hand_new)``, as :func:`gaitopt.model.reset.reset_map`."""
    ts, x, hand = ca.SX.sym("ts"), ca.SX.sym("x", 2), ca.SX.sym("hand", 2)
    p, h = ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    k = side_terms(side, ts, p, h, harmonics)
    x_new, hand_new = switch_state(side, x, hand, k["r"], k["rd"], k["r_o"],
                                   k["psi"] + k["psi_o"], k["thm"])  # (9)-(12)
    return ca.Function("freeform_reset", [ts, x, hand, p, h], [x_new, hand_new],
                       ["ts", "x", "hand", "p", "h"], ["x_new", "hand_new"])


@cache
def initial_stance_angle(harmonics: int) -> ca.Function:
    """Left-stance angle for body orientation thb0 at t0: ``theta_L0(t0, thb0, p, h)``."""
    t, thb0 = ca.SX.sym("t"), ca.SX.sym("thb0")
    p, h = ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    k = kinematics(harmonics)(t=t, p=p, h=h)
    return ca.Function("freeform_theta_L0", [t, thb0, p, h],
                       [stance_angle(LEFT, thb0, k["psiL"], k["thm"])],
                       ["t", "thb0", "p", "h"], ["theta_L"])


@cache
def grab_velocity(harmonics: int) -> ca.Function:
    """:func:`gaitopt.model.claw.grab_velocity` of the free-form motion:
    ``grab(x, side, t, p, h) -> (v[2], rise, speed, hook, e_arm[2])`` (m/s)."""
    x, side, t = ca.SX.sym("x", 2), ca.SX.sym("side"), ca.SX.sym("t")
    p, h = ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    outs = grab_terms(x, side, t, kinematics(harmonics)(t=t, p=p, h=h), unpack(p))
    return ca.Function("freeform_grab_velocity", [x, side, t, p, h], outs,
                       ["x", "side", "t", "p", "h"], ["v", "rise", "speed", "hook", "e_arm"])


@cache
def effort_and_force(side: int | None, harmonics: int) -> ca.Function:
    """Motor voltage, current, load, speed and the wall's force on the attached hand along
    the free-form motion (:func:`gaitopt.model.drive.effort_terms`).

    ``effort(x[2], [side], t, p, h, drive[3], motor[5]) -> (V[3], i[3], tau[3], w[3],
    F[2])``, ``side`` absent when fixed; drive = (home sprawl rad, N, Ns).
    """
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    side_in = [ca.SX.sym("side")] if side is None else []
    sd = side_in[0] if side is None else side
    p, h = ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    drive, m = ca.SX.sym("drive", 3), ca.SX.sym("motor", 5)
    phi_l, phi_r, thm = motor_angles(t, unpack(p), h, harmonics, drive[0], drive[1])
    outs = effort_terms(x, sd, t, ca.vertcat(phi_l, phi_r, thm), p, drive, m)
    names = ["x", *(["side"] if side_in else []), "t", "p", "h", "drive", "motor"]
    return ca.Function(f"freeform_effort_{harmonics}", [x, *side_in, t, p, h, drive, m], outs,
                       names, list(EFFORT_OUT))


@cache
def motor_angle_function(harmonics: int) -> ca.Function:
    """``angles(t, p, h, home, N) -> (phi_L, phi_R, theta_m)`` (rad) and their time rates."""
    t, p, h = ca.SX.sym("t"), ca.SX.sym("p", N_PARAM), ca.SX.sym("h", 4 * harmonics)
    home, n_arm = ca.SX.sym("home"), ca.SX.sym("N")
    q = ca.vertcat(*motor_angles(t, unpack(p), h, harmonics, home, n_arm))
    return ca.Function(f"freeform_motor_angles_{harmonics}", [t, p, h, home, n_arm],
                       [q, ca.jacobian(q, t)], ["t", "p", "h", "home", "N"], ["q", "qd"])


@cache
def stride_functions(samples: int = stance.DEFAULT_SAMPLES,
                     substeps: int = stance.DEFAULT_SUBSTEPS, harmonics: int = 8,
                     slip: bool = False) -> tuple[ca.Function, ca.Function]:
    """The free-form twin of :func:`gaitopt.model.stance.stride_functions` (RK4).

    Returns
    -------
    start : casadi.Function
        ``start(p, h, thb0) -> (x0[2], cL, kL, cR, kR)``.
    stride : casadi.Function
        ``stride(x[2], hand[2], p, h, cL, kL, cR, kR[, claw]) -> (X, com, thb, x2, feet[,
        slip])`` with the outputs of the sinusoidal stride.
    """
    p, h = ca.MX.sym("p", N_PARAM), ca.MX.sym("h", 4 * harmonics)
    thb0 = ca.MX.sym("thb0")
    half = unpack(p)["tp"] / 2
    ta = {LEFT: 0, RIGHT: half}
    tabs = [phase_tables(side, samples, substeps, harmonics)(p, h, ta[side], half)
            for side in (LEFT, RIGHT)]
    x0 = ca.vertcat(initial_stance_angle(harmonics)(0, thb0, p, h), 0)
    tag = f"{'slip_' if slip else ''}rk4_{samples}x{substeps}_{harmonics}"
    start = ca.Function(f"freeform_start_{tag}", [p, h, thb0], [x0, *tabs[0], *tabs[1]],
                        ["p", "h", "thb0"], ["x0", "cL", "kL", "cR", "kR"])
    x_in, hand_in = ca.MX.sym("x", 2), ca.MX.sym("hand", 2)
    n = samples * substeps
    coefs = {LEFT: ca.MX.sym("cL", 3, 2 * n + 1), RIGHT: ca.MX.sym("cR", 3, 2 * n + 1)}
    kins = {LEFT: ca.MX.sym("kL", 3, samples + 1), RIGHT: ca.MX.sym("kR", 3, samples + 1)}
    core = stance.rk4_core(samples, substeps)
    claw = ca.MX.sym("claw", 2)
    x, hand = x_in, hand_in
    xs, coms, thbs, feet, slips = [], [], [], [], []
    for side in (LEFT, RIGHT):
        X = ca.horzcat(x, core(x, coefs[side], p, half))
        r, psi, thm = (kins[side][i, :] for i in range(3))
        coms.append(ca.repmat(hand, 1, samples + 1)
                    + ca.repmat(r, 2, 1) * ca.vertcat(ca.cos(X[0, :]), ca.sin(X[0, :])))
        thbs.append(body_angle(side, X[0, :], psi, thm))  # section 3
        ts = ta[side] + half
        x, hand = reset_map(side, harmonics)(ts, X[:, -1], hand, p, h)  # (9)-(12)
        if slip:  # the grab's slip event (gaitopt.model.claw)
            g = grab_velocity(harmonics)(x=X[:, -1], side=side, t=ts, p=p, h=h)
            s = claw_slip(g["hook"], claw[0], claw[1])
            hand = hand - s * g["e_arm"]
            slips.append(ca.vertcat(s, g["hook"]))
        xs.append(X)
        feet.append(hand)
    ins = [x_in, hand_in, p, h, coefs[LEFT], kins[LEFT], coefs[RIGHT], kins[RIGHT]]
    names_in = ["x", "hand", "p", "h", "cL", "kL", "cR", "kR"]
    outs = [ca.horzcat(*xs), ca.horzcat(*coms), ca.horzcat(*thbs), x, ca.horzcat(*feet)]
    names_out = ["X", "com", "thb", "x2", "feet"]
    if slip:
        ins, names_in = ins + [claw], names_in + ["claw"]
        outs, names_out = outs + [ca.horzcat(*slips)], names_out + ["slip"]
    stride = ca.Function(f"freeform_stride_{tag}", ins, outs, names_in, names_out)
    return start, stride


__all__ = ["arm_lengths", "effort_and_force", "grab_velocity", "harmonic_series",
           "numeric_motor_angles", "stance_coefficients",
           "initial_stance_angle", "kinematics", "motor_angle_function", "motor_angles",
           "phase_tables", "profiles", "reset_map", "side_terms", "split_shape",
           "stride_functions"]


def numeric_motor_angles(gait: Any, robot: Any, s: np.ndarray) -> np.ndarray:
    """Motor-shaft angles (phi_L, phi_R, phi_S), rad from home, of a free-form gait at gait
    times s (s), numerically (:func:`motor_angles` and phi_S = Ns (theta_m - home)); the
    arm motors accumulate 2 pi N per stride. Returns shape (3, len(s))."""
    sigma = np.asarray(s, dtype=float) / gait.tp
    home, N, Ns = robot.home_sprawl, robot.N, robot.Ns
    return np.vstack([N * (gait.crank(sigma, 0, LEFT) + gait.Om - home),
                      N * (gait.crank(sigma, 0, RIGHT) - np.pi + gait.Om - home),
                      Ns * (gait.sprawl(sigma) - home)])


def stance_coefficients(side: int, t: Any, p: Any, h: Any, harmonics: int) -> Any:
    """The free-form twin of :func:`gaitopt.model.dynamics.stance_coefficients`: (r m,
    r_dot m/s, drive = side Rg^2 (psi_dd + theta_m_dd) rad/s^2) at time t."""
    k = side_terms(side, t, p, h, harmonics)
    return ca.vertcat(k["r"], k["rd"], side * unpack(p)["Rg"] ** 2 * (k["psidd"] + k["thmdd"]))
