"""Transitions of the free-form family: one stride blending gait A's profiles into gait B's.

A free-form gait (:mod:`gaitopt.core.freeform`) is (tp, Om, h) with the shape vector h of
its harmonic coefficients; the sinusoidal gait (Am, Om, phim, tp) is the member with
a_1 = Am cos phim, b_1 = -Am sin phim and every other entry 0
(:meth:`gaitopt.core.freeform.FreeFormGait.from_sinusoid`). A transition stride between two
free-form gaits (or a sinusoid and a free-form gait) blends the whole profile vector with the
quintic b(u) of :mod:`gaitopt.model.transition`, u = u0 + du sigma (the stride's window):

    w(sigma) = w_A + b(u) (w_B - w_A)   for tp, Om and every coefficient of h

so at phase sigma the prescribed motion is the free-form one of the blended gait
(:func:`gaitopt.model.freeform.profiles`):

    theta_m = Om(u) + sum_k a_k(u) cos(2 pi k sigma) + b_k(u) sin(2 pi k sigma)   (13)
    rho_L   = 2 pi sigma + sum_k c_k(u) cos(2 pi k sigma) + d_k(u) sin(2 pi k sigma)
    c_L = rho_L - (theta_m - Om),  c_R = rho_R - (theta_m - Om)                    (14)

Because the series are linear in the coefficients, this is the profile blend
theta_m = theta_m,A + b (theta_m,B - theta_m,A) (and the same for rho); for two sinusoids
(a_1 - i b_1 = Am exp(i phim)) it is the sinusoidal transition's blend of the complex
amplitude z, so both paths compute the same motion (to rounding). b, b', b'' vanish at
u = 0 and b = 1, b' = b'' = 0 at u = 1, so the motion leaves A's stride and joins B's with
continuous motor angles, speeds and accelerations; with w_A = w_B it is the ordinary
free-form stride. Time runs as t(sigma) = integral of tp(sigma)
(:func:`gaitopt.model.transition.stride_time`).

The stance ODE (eqs. 2-8) is integrated in sigma (d/dsigma = tp(sigma) d/dt) by the same
fixed-step RK4 (:func:`gaitopt.model.stance.rk4_tabulated`) on the same sample grid as the
sinusoidal transition; the time derivatives of r, psi and theta_m are CasADi AD through
d/dt = (1 / tp(sigma)) d/dsigma. The Functions take the model's parameter vector p of each
gait (their tp, Om and the physical entries, p_A's used) and the shape vectors h_A, h_B of
:data:`gaitopt.core.freeform.K_MAX` harmonics.
"""

from __future__ import annotations

import math
from functools import cache, lru_cache
from typing import Any

import casadi as ca
import numpy as np

from gaitopt.core.freeform import K_MAX, FreeFormGait, series
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import MAX_TRANSITION_STRIDES, Stride, blend

from .freeform import profiles
from .kinematics import LEFT, RIGHT, body_angle
from .params import N_PARAM, param_vector, unpack
from .phase import MOTION_NAMES, phase_motion_outputs, phase_rk4, stride_time
from .reset import switch_state

__all__ = ["as_freeform", "blended_motor_angles", "blended_profiles", "freeform_parameters",
           "freeform_transition_stride", "numeric_blended_motor_angles", "phase_motion",
           "profile_vector", "stride_inputs", "transition_motor_speeds"]


def as_freeform(gait: Gait | FreeFormGait) -> FreeFormGait:
    """A gait of either family as a free-form gait (a sinusoid through
    :meth:`FreeFormGait.from_sinusoid`)."""
    return gait if isinstance(gait, FreeFormGait) else FreeFormGait.from_sinusoid(gait)


def profile_vector(gait: Gait | FreeFormGait) -> np.ndarray:
    """(tp s, Om rad, a, b, c, d rad) of a gait of either family, K_MAX harmonics."""
    return as_freeform(gait).vector(K_MAX)


def blended_profiles(sigma: Any, u: Any, wA: Any, wB: Any,
                     harmonics: int = K_MAX) -> tuple[Any, Any, Any, Any, Any]:
    """Sprawl theta_m (rad), crank rotations rho_L, rho_R (rad), Om (rad) and tp (s) of the
    blend at phase sigma, blend argument u: w = wA + b(u) (wB - wA) for every entry of the
    profile vectors wA, wB = (tp, Om, h) (CasADi expressions)."""
    w = wA + blend(u) * (wB - wA)
    q = {"Om": w[1], "tp": w[0]}
    thm, rho_l, rho_r = profiles(sigma, q, w[2:], harmonics)  # (13), the crank series
    return thm, rho_l, rho_r, q["Om"], q["tp"]


@cache
def phase_motion(harmonics: int = K_MAX) -> ca.Function:
    """The blended free-form motion at phase sigma, with AD time derivatives.

    Returns
    -------
    casadi.Function
        ``motion(sigma, pA, hA, pB, hB, win) -> (uL, uR, thm, rL, rR, psiL, psiR, rdL, rdR,
        psiddL, psiddR, thmdd, tp)``, the outputs of
        :func:`gaitopt.model.transition.phase_motion` (m, rad, m/s, rad/s^2, s); pA, pB the
        parameter vectors (tp, Om; pA's physical entries), hA, hB the shape vectors (rad),
        win = (u0, du) the blend window.
    """
    sigma, win = ca.SX.sym("sigma"), ca.SX.sym("win", 2)
    pA, pB = ca.SX.sym("pA", N_PARAM), ca.SX.sym("pB", N_PARAM)
    hA, hB = ca.SX.sym("hA", 4 * harmonics), ca.SX.sym("hB", 4 * harmonics)
    qA, qB = unpack(pA), unpack(pB)
    wA = ca.vertcat(qA["tp"], qA["Om"], hA)
    wB = ca.vertcat(qB["tp"], qB["Om"], hB)
    thm, rho_l, rho_r, om, tp = blended_profiles(sigma, win[0] + win[1] * sigma, wA, wB,
                                                 harmonics)
    swing = thm - om  # the slider's rail turns with the sprawl (14)
    outs = phase_motion_outputs(sigma, rho_l - swing, rho_r - swing, thm, tp, qA)
    return ca.Function(f"freeform_phase_motion_{harmonics}", [sigma, pA, hA, pB, hB, win], outs,
                       ["sigma", "pA", "hA", "pB", "hB", "win"], MOTION_NAMES)


def _side_terms(side: int, sigma: Any, args: list[Any], harmonics: int) -> dict[str, Any]:
    k = phase_motion(harmonics)(sigma, *args)
    names = phase_motion(harmonics).name_out()
    k = dict(zip(names, k, strict=True))
    s, o = ("L", "R") if side == LEFT else ("R", "L")
    return {"r": k["r" + s], "rd": k["rd" + s], "psi": k["psi" + s], "psidd": k["psidd" + s],
            "r_o": k["r" + o], "psi_o": k["psi" + o], "thm": k["thm"], "thmdd": k["thmdd"],
            "tp": k["tp"]}


@cache
def _phase_tables(side: int, samples: int, substeps: int, harmonics: int) -> ca.Function:
    """EOM coefficients (r, r_dot, drive) and tp at the RK4 stage phases of one step, and
    (r, psi, theta_m, t) of the attached arm at the samples (cf. the sinusoidal
    transition's tables)."""
    n = samples * substeps
    sigma = ca.SX.sym("sigma")
    sizes = (("pA", N_PARAM), ("hA", 4 * harmonics), ("pB", N_PARAM), ("hB", 4 * harmonics),
             ("win", 2))
    sx = [ca.SX.sym(name, size) for name, size in sizes]
    k = _side_terms(side, sigma, sx, harmonics)
    rg = unpack(sx[0])["Rg"]
    coef = ca.vertcat(k["r"], k["rd"], side * rg**2 * (k["psidd"] + k["thmdd"]), k["tp"])
    t = stride_time(sigma, unpack(sx[0])["tp"], unpack(sx[2])["tp"], sx[4][0], sx[4][1])
    kin = ca.vertcat(k["r"], k["psi"], k["thm"], t)
    coef_f = ca.Function("coef", [sigma, *sx], [ca.cse(coef)])
    kin_f = ca.Function("kin", [sigma, *sx], [ca.cse(kin)])
    a = 0.0 if side == LEFT else 0.5
    mx = [ca.MX.sym(name, size) for name, size in sizes]
    coefs = coef_f.map(2 * n + 1)(ca.DM(a + 0.5 * np.linspace(0, 1, 2 * n + 1)).T, *mx)
    kins = kin_f.map(samples + 1)(ca.DM(a + 0.5 * np.linspace(0, 1, samples + 1)).T, *mx)
    return ca.Function(f"freeform_transition_tables_{'L' if side == LEFT else 'R'}", mx,
                       [coefs, kins])


@cache
def freeform_transition_stride(samples: int = 20, substeps: int = 2,
                               harmonics: int = K_MAX) -> ca.Function:
    """One transition stride between two free-form gaits (two steps, two hand switches).

    Parameters
    ----------
    samples, substeps : int
        Output samples per step and RK4 steps per sample (the ordinary stride's defaults).
    harmonics : int
        Harmonics of the shape vectors.

    Returns
    -------
    casadi.Function
        ``transition(x[2], hand[2], pA, hA, pB, hB, win[2]) -> (X, com, thb, x2, feet, t)``:
        the outputs of :func:`gaitopt.model.transition.transition_stride` (stance state, COM
        m, body orientation rad on both steps' samples, the left-stance state after the
        stride, the footholds m grabbed at the two switches, the sample times s since the
        stride's start), from the left-stance state x and the left foothold hand (m).
    """
    x_in, hand_in = ca.MX.sym("x", 2), ca.MX.sym("hand", 2)
    args = [ca.MX.sym("pA", N_PARAM), ca.MX.sym("hA", 4 * harmonics), ca.MX.sym("pB", N_PARAM),
            ca.MX.sym("hB", 4 * harmonics), ca.MX.sym("win", 2)]
    rk4 = phase_rk4(samples, substeps)
    x, hand = x_in, hand_in
    xs, coms, thbs, feet, ts = [], [], [], [], []
    for side, s_end in ((LEFT, 0.5), (RIGHT, 1.0)):
        coefs, kins = _phase_tables(side, samples, substeps, harmonics)(*args)
        X = ca.horzcat(x, rk4(x, coefs, args[0]))  # (2)-(8) in sigma
        r, psi, thm, t = (kins[i, :] for i in range(4))
        coms.append(ca.repmat(hand, 1, samples + 1)
                    + ca.repmat(r, 2, 1) * ca.vertcat(ca.cos(X[0, :]), ca.sin(X[0, :])))
        thbs.append(body_angle(side, X[0, :], psi, thm))  # section 3
        k = _side_terms(side, s_end, args, harmonics)
        x, hand = switch_state(side, X[:, -1], hand, k["r"], k["rd"], k["r_o"],
                               k["psi"] + k["psi_o"], k["thm"])  # (9)-(12)
        xs.append(X)
        feet.append(hand)
        ts.append(t)
    return ca.Function(f"freeform_transition_rk4_{samples}x{substeps}_{harmonics}",
                       [x_in, hand_in, *args],
                       [ca.horzcat(*xs), ca.horzcat(*coms), ca.horzcat(*thbs), x,
                        ca.horzcat(*feet), ca.horzcat(*ts)],
                       ["x", "hand", "pA", "hA", "pB", "hB", "win"],
                       ["X", "com", "thb", "x2", "feet", "t"])


def blended_motor_angles(sigma_total: Any, u: Any, wA: Any, wB: Any, home: Any, N: Any,
                         Ns: Any, harmonics: int = K_MAX) -> tuple[Any, Any, Any]:
    """Motor-shaft angles (phi_L, phi_R, phi_S), rad, at a phase of a schedule (CasADi).

    ``sigma_total`` = strides before this one + the stride's phase (the arm motors keep
    turning), ``u`` the blend argument there, wA, wB the profile vectors
    (:func:`profile_vector`). Eq. (15) with the home constant: phi_L = N (rho_L + Om - home),
    phi_R = N (rho_R - pi + Om - home), phi_S = Ns (theta_m - home).
    """
    thm, rho_l, rho_r, om, _ = blended_profiles(sigma_total, u, wA, wB, harmonics)
    return (N * (rho_l + om - home), N * (rho_r - ca.pi + om - home),  # (15)
            Ns * (thm - home))


def numeric_blended_motor_angles(sigma_total: np.ndarray, u: np.ndarray, wA: np.ndarray,
                                 wB: np.ndarray, home: float, N: float,
                                 Ns: float) -> np.ndarray:
    """:func:`blended_motor_angles` in numpy, shape (3, n): each gait's profiles at the
    phases, then blended with b(u) (the series are linear in their coefficients)."""
    s = np.asarray(sigma_total, dtype=float)
    b = blend(np.asarray(u, dtype=float))
    out = []
    for w in (np.asarray(wA, float), np.asarray(wB, float)):
        k = (len(w) - 2) // 4
        a_, b_, c_, d_ = (w[2 + i * k:2 + (i + 1) * k] for i in range(4))
        out.append((w[1], series(s, a_, b_), series(s, c_, d_), series(s - 0.5, c_, d_)))
    (omA, spA, clA, crA), (omB, spB, clB, crB) = out
    om = omA + b * (omB - omA)
    thm = om + spA + b * (spB - spA)  # (13)
    rho_l = 2 * math.pi * s + clA + b * (clB - clA)
    rho_r = 2 * math.pi * s + math.pi + crA + b * (crB - crA)
    return np.vstack([N * (rho_l + om - home), N * (rho_r - math.pi + om - home),  # (15)
                      Ns * (thm - home)])


@cache
def _motor_speed_function(harmonics: int = K_MAX) -> ca.Function:
    """(sigma, wA, wB, m, drive) -> motor-shaft speeds (rad/s) at phase sigma of a whole
    transition of m strides (sigma in [0, m]), by AD with d/dt = (1/tp) d/dsigma."""
    sigma, m = ca.SX.sym("sigma"), ca.SX.sym("m")
    wA, wB = ca.SX.sym("wA", 2 + 4 * harmonics), ca.SX.sym("wB", 2 + 4 * harmonics)
    drive = ca.SX.sym("drive", 3)
    phi = ca.vertcat(*blended_motor_angles(sigma, sigma / m, wA, wB, drive[0], drive[1],
                                           drive[2], harmonics))
    tp = wA[0] + blend(sigma / m) * (wB[0] - wA[0])
    return ca.Function("freeform_transition_motor_speeds", [sigma, wA, wB, m, drive],
                       [ca.jacobian(phi, sigma) / tp])


@cache
def _mapped_speeds(k: int) -> ca.Function:
    return _motor_speed_function().map(k)


def transition_motor_speeds(gA: Gait | FreeFormGait, gB: Gait | FreeFormGait,
                            robot: RobotParams, strides: int = 1,
                            n: int = 201) -> dict[str, float]:
    """Peak motor-shaft speeds (rad/s) over a transition of ``strides`` strides from gA to gB
    through the free-form path, sampled at n phases per stride: ``"arm"`` (the larger of the
    two arm motors) and ``"sprawl"``, and ``"arm_min"``, the smallest signed arm motor speed
    (a crank turns forward only: the blend's rate b' (c_B - c_A) du can reverse it in a short
    transition between very different crank profiles). Cached per (gaits, drive, strides,
    n)."""
    if not 1 <= int(strides) <= MAX_TRANSITION_STRIDES:
        raise ValueError(f"strides = {strides} must be in 1..{MAX_TRANSITION_STRIDES}")
    return dict(_peak_speeds(as_freeform(gA), as_freeform(gB), robot.home_sprawl, robot.N,
                             robot.Ns, int(strides), int(n)))


@lru_cache(maxsize=1024)
def _peak_speeds(gA: FreeFormGait, gB: FreeFormGait, home: float, N: float, Ns: float,
                 strides: int, n: int) -> tuple[tuple[str, float], ...]:
    k = n * strides
    sig = np.linspace(0.0, float(strides), k)
    w = np.array(_mapped_speeds(k)(sig[None, :], profile_vector(gA), profile_vector(gB),
                                   strides, [home, N, Ns]))
    return (("arm", float(np.abs(w[:2]).max())), ("sprawl", float(np.abs(w[2]).max())),
            ("arm_min", float(w[:2].min())))


def freeform_parameters(gait: Gait | FreeFormGait,
                        robot: RobotParams) -> tuple[np.ndarray, np.ndarray]:
    """(p, h) of a gait of either family as a free-form gait: the model's parameter vector
    (tp, Om and the robot's physical entries; Am = 0, phim = pi unused) and the shape vector
    of K_MAX harmonics (rad); :func:`gaitopt.sim.freeform.freeform_params` of a free-form gait."""
    g = as_freeform(gait)
    return param_vector(Gait(0.0, g.Om, math.pi, g.tp), robot), g.shape(K_MAX)


def stride_inputs(stride: Stride, robot: RobotParams) -> list[np.ndarray]:
    """(pA, hA, pB, hB, win) of a stride through the free-form path
    (:func:`freeform_transition_stride`, :func:`phase_motion`)."""
    pA, hA = freeform_parameters(stride.start, robot)
    pB, hB = freeform_parameters(stride.end, robot)
    return [pA, hA, pB, hB, np.array(stride.window)]
