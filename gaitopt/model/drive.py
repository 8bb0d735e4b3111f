"""The robot's drive (section 9, eq. 15): motor angles, arm geometry, motor loads and effort.

The arm motors turn continuously, phi_L / N = omega t (eq. 15); the crank angle that sets the
arm length is measured from the slider's rail, which turns with the sprawl, so
c = phi / N - (theta_m - theta_m_home) + c_home (eq. 14 with the home calibration). The sprawl
motor drives both arms through a reduction Ns: theta_m - theta_m_home = phi_S / Ns.

Each motor is a brushed DC motor without inductance (the robot file's ``[motor]``):
J phi'' = kt i - b phi' - tau_load with the armature current i = (V - ke phi') / R. The
closed loop integrates it (:func:`motor_drive_torque`, :func:`armature_current`); the
optimiser and the export check use its steady form, the voltage and current that hold a
prescribed motion against the load (:func:`steady_voltage_current`, :func:`motor_effort`).
"""

from __future__ import annotations

import math
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from .dynamics import acceleration_from_coefficients, resistance_force
from .kinematics import (
    LEFT,
    RIGHT,
    arm_direction,
    attached,
    body_angle,
    crank_slider,
    hand_geometry,
    rotation,
    sprawl,
)
from .params import N_PARAM, unpack

#: Crank angle of each arm at the home pose (rad): left at full extension, right retracted.
CRANK_HOME = {LEFT: 0.0, RIGHT: ca.pi}


def peak_motor_speeds(Am: Any, tp: Any, N: float, Ns: float) -> dict[str, Any]:
    """Peak motor-shaft speeds of a gait, rad/s: arm N omega (eq. 15), sprawl Ns Am omega.

    The arm motors turn at the constant N omega; the sprawl theta_m = Am cos(omega t + phim)
    + Om peaks at Am omega, times the reduction Ns at the motor. Works on floats and CasADi
    symbols (the optimiser's constraints).
    """
    w = 2 * ca.pi / tp
    return {"arm": N * w, "sprawl": Ns * Am * w}


def motor_angles(s: Any, q: dict[str, Any], home: Any, N: Any) -> tuple[Any, Any]:
    """Arm motor-shaft angle (rad) and sprawl angle theta_m (rad) at gait time s (s).

    phi_L = phi_R = N (omega s + Om - theta_m_home) (eq. 15 with the home constant; the right
    crank's home is half a turn from the left's) and theta_m of eq. (13)
    (:func:`gaitopt.model.kinematics.sprawl`); ``q`` the unpacked parameter vector.
    """
    w = 2 * math.pi / q["tp"]
    return N * (w * s + q["Om"] - home), sprawl(s, q)  # (15), (13)


def crank_angle(side: int, phi: Any, thm: Any, home: Any, N: Any) -> Any:
    """Crank angle c (rad) of arm ``side`` from its motor-shaft angle phi (rad) and the sprawl
    theta_m (rad): c = phi / N - (theta_m - home) + the crank's home (eq. 14 with the home
    constant; the right crank's home is half a turn from the left's). Floats or symbols."""
    return phi / N - (thm - home) + CRANK_HOME[side]  # (14)


@cache
def drive_jets() -> ca.Function:
    """Arm geometry from the achieved motor angles and their time derivatives (section 9).

    Derivatives by AD (chain rule through ``jtimes``).

    Returns
    -------
    casadi.Function
        ``jets(q[3], qd[3], qdd[3], p, home, N) -> (u[2], ud[2], r[2], rd[2], rdd[2], psi[2],
        drive[2], du_dc[2])`` with q = (phi_L rad, phi_R rad, theta_m rad) and derivatives;
        per arm (left, right): length u (m) and rate, hand-COM distance r (eq. 1) with its
        first and second derivatives, hand angle psi (eq. 4), the EOM drive term
        side Rg^2 (psi_dd + theta_m_dd) (rad/s^2, cf.
        :func:`gaitopt.model.dynamics.stance_coefficients`) and the crank-slider slope
        du/dc (m/rad).
    """
    qv, qd, qdd = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("qdd", 3)
    p = ca.SX.sym("p", N_PARAM)
    home, n_ratio = ca.SX.sym("home"), ca.SX.sym("N")
    q = unpack(p)
    thm = qv[2]
    outs: dict[str, list[ca.SX]] = {k: [] for k in ("u", "ud", "r", "rd", "rdd", "psi", "drive",
                                                    "du_dc")}

    def dt(e: ca.SX) -> ca.SX:
        return ca.jtimes(e, qv, qd)

    def dtt(e: ca.SX) -> ca.SX:
        return ca.jtimes(dt(e), qv, qd) + ca.jtimes(e, qv, qdd)

    for i, side in enumerate((LEFT, RIGHT)):
        c = crank_angle(side, qv[i], thm, home, n_ratio)
        u = crank_slider(c, q)
        r, psi = hand_geometry(u, thm, q)
        for name, value in (("u", u), ("ud", dt(u)), ("r", r), ("rd", dt(r)),
                            ("rdd", dtt(r))):
            outs[name].append(value)
        outs["psi"].append(psi)
        outs["drive"].append(side * q["Rg"] ** 2 * (dtt(psi) + dtt(thm)))
        outs["du_dc"].append(ca.jacobian(u, qv[i]) * n_ratio)
    names = list(outs)
    return ca.Function("drive_jets", [qv, qd, qdd, p, home, n_ratio],
                       [ca.cse(ca.vertcat(*outs[k])) for k in names],
                       ["q", "qd", "qdd", "p", "home", "N"], names)


@cache
def motor_load() -> ca.Function:
    """Motor load torques from the wall's force on the attached hand, and their slope.

    The wall's force on the attached hand is F = m a_COM - m g - F_resistance; its component
    along the arm (tension T) loads the crank through the crank-slider slope
    (tau = -T du/dc / N), its moment about the shoulder loads the sprawl drive. Gearbox
    losses and the arms' mass are neglected.

    Returns
    -------
    casadi.Function
        ``load(x[2], side, q[3], qd[3], qdd[3], p, home, N, Ns) -> (tau[3], dtau_dqdd[3x3])``:
        torques at the three motor shafts (N m) for the body in stance state x with the arms
        moving as (q, qd, qdd), and their derivative with respect to qdd (the body's inertia
        reflected through the drives: the load is affine in qdd).
    """
    x, side = ca.SX.sym("x", 2), ca.SX.sym("side")
    qv, qd, qdd = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("qdd", 3)
    p = ca.SX.sym("p", N_PARAM)
    home, n_arm, n_spr = ca.SX.sym("home"), ca.SX.sym("N"), ca.SX.sym("Ns")
    tau, _ = _load_terms(x, side, qv, qd, qdd, p, home, n_arm, n_spr)
    ins = [x, side, qv, qd, qdd, p, home, n_arm, n_spr]
    names = ["x", "side", "q", "qd", "qdd", "p", "home", "N", "Ns"]
    return ca.Function("motor_load", ins, [tau, ca.jacobian(tau, qdd)], names,
                       ["tau", "dtau_dqdd"])


@cache
def load_and_force() -> ca.Function:
    """The motor loads of :func:`motor_load` and the wall's force on the attached hand.

    Returns
    -------
    casadi.Function
        ``load(x[2], side, q[3], qd[3], qdd[3], p, home, N, Ns) -> (tau[3], F[2])``: the
        torques at the three motor shafts (N m) and the force the wall exerts on the
        attached hand, F = m a_COM - m g - F_resistance (N, wall frame: x right, y up).
    """
    x, side = ca.SX.sym("x", 2), ca.SX.sym("side")
    qv, qd, qdd = ca.SX.sym("q", 3), ca.SX.sym("qd", 3), ca.SX.sym("qdd", 3)
    p = ca.SX.sym("p", N_PARAM)
    home, n_arm, n_spr = ca.SX.sym("home"), ca.SX.sym("N"), ca.SX.sym("Ns")
    tau, f_pin = _load_terms(x, side, qv, qd, qdd, p, home, n_arm, n_spr)
    return ca.Function("load_and_force", [x, side, qv, qd, qdd, p, home, n_arm, n_spr],
                       [tau, f_pin], ["x", "side", "q", "qd", "qdd", "p", "home", "N", "Ns"],
                       ["tau", "F"])


def _load_terms(x: ca.SX, side: ca.SX, qv: ca.SX, qd: ca.SX, qdd: ca.SX, p: ca.SX,
                home: ca.SX, n_arm: ca.SX, n_spr: ca.SX) -> tuple[ca.SX, ca.SX]:
    """(tau[3] N m, F[2] N): the motor loads and the wall's force on the attached hand."""
    j = drive_jets()(q=qv, qd=qd, qdd=qdd, p=p, home=home, N=n_arm)
    r, rd, rdd = (attached(j[k], side) for k in ("r", "rd", "rdd"))
    psi, u, du_dc = (attached(j[k], side) for k in ("psi", "u", "du_dc"))
    c = ca.vertcat(r, rd, attached(j["drive"], side))
    th, thd = x[0], x[1]
    thdd = acceleration_from_coefficients(x, c, p)
    pr = unpack(p)
    e_r = ca.vertcat(ca.cos(th), ca.sin(th))
    e_t = ca.vertcat(-ca.sin(th), ca.cos(th))
    f_res = resistance_force(r, rd, thd, pr)
    acc = (rdd - r * thd**2) * e_r + (r * thdd + 2 * rd * thd) * e_t
    f_pin = pr["m"] * acc - pr["m"] * ca.vertcat(0, -pr["g"]) - f_res * e_t  # wall on hand
    thm = qv[2]
    thb = body_angle(side, th, psi, thm)
    rot = rotation(thb)
    e_arm = rot @ ca.vertcat(*arm_direction(side, thm))  # shoulder -> hand, world
    tension = ca.dot(f_pin, e_arm)
    moment = u * (e_arm[0] * f_pin[1] - e_arm[1] * f_pin[0])  # about the shoulder
    tau_arm = -tension * du_dc / n_arm  # crank power -T u_dot, the motor's share
    tau_spr = (-side * moment + tension * du_dc) / n_spr  # holds the arm and turns the rail
    left = (side + 1) / 2
    tau = ca.vertcat(left * tau_arm, (1 - left) * tau_arm, tau_spr)
    return tau, f_pin


#: The motor constants of :func:`motor_vector`, in order: rotor inertia J (kg m^2), torque
#: constant kt (N m/A), back-EMF constant ke (V s/rad), armature resistance R (ohm), viscous
#: friction b (N m s/rad).
MOTOR_NAMES: tuple[str, ...] = ("J", "kt", "ke", "R", "b")


def motor_vector(robot: Any) -> np.ndarray:
    """The robot file's motor constants in the order of :data:`MOTOR_NAMES` (SI units)."""
    return np.array([robot.motor_inertia, robot.kt, robot.ke, robot.motor_resistance,
                     robot.motor_friction])


def _motor(m: Any) -> dict[str, Any]:
    return {name: m[i] for i, name in enumerate(MOTOR_NAMES)}


def armature_current(V: Any, w: Any, m: Any) -> Any:
    """Armature current i = (V - ke w) / R (A) at voltage V (V) and shaft speed w (rad/s)."""
    c = _motor(m)
    return (V - c["ke"] * w) / c["R"]


def motor_drive_torque(V: Any, w: Any, m: Any) -> Any:
    """Net motor torque kt i - b w (N m): J w' = this - tau_load (the motor model)."""
    c = _motor(m)
    return c["kt"] * armature_current(V, w, m) - c["b"] * w


def steady_voltage_current(w: Any, a: Any, tau: Any, m: Any) -> tuple[Any, Any]:
    """Voltage (V) and current (A) that hold shaft speed w and acceleration a against tau.

    The motor model J a = kt i - b w - tau solved for the current, i = (J a + b w + tau) / kt,
    and the armature relation V = R i + ke w; ``m`` is :func:`motor_vector`.
    """
    c = _motor(m)
    i = (c["J"] * a + c["b"] * w + tau) / c["kt"]
    return c["R"] * i + c["ke"] * w, i


@cache
def motor_effort(side: int | None = None) -> ca.Function:
    """Voltage and current each motor needs to follow the gait exactly, with the body's load.

    The prescribed motion (:func:`motor_angles`, derivatives by AD), the load of the wall's
    force on the attached hand reflected through N and Ns (:func:`motor_load`) and the
    steady motor relation (:func:`steady_voltage_current`).

    Parameters
    ----------
    side : {None, 1, -1}
        None: the attached hand is an input; +1 / -1: fixed to the left / right hand (a
        smaller graph: the other arm's load terms vanish).

    Returns
    -------
    casadi.Function
        ``effort(x[2], side, t, p, drive[3], motor[5]) -> (V[3], i[3], tau[3], w[3])``: for
        the body in stance state x on hand ``side`` at gait time t (s), with drive = (home
        sprawl rad, N, Ns) and motor = :func:`motor_vector`; per motor (left arm, right arm,
        sprawl) the voltage (V), current (A), load torque (N m) and shaft speed (rad/s).
        With a fixed side the ``side`` input is absent.
    """
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    side_in = [ca.SX.sym("side")] if side is None else []
    side_x = side_in[0] if side is None else side  # the input, or the fixed side
    p, drive, m = ca.SX.sym("p", N_PARAM), ca.SX.sym("drive", 3), ca.SX.sym("motor", 5)
    home, n_arm, n_spr = drive[0], drive[1], drive[2]
    q = unpack(p)
    arm, thm = motor_angles(t, q, home, n_arm)
    qv = ca.vertcat(arm, arm, thm)
    qd = ca.jacobian(qv, t)
    qdd = ca.jacobian(qd, t)
    tau, _ = motor_load()(x, side_x, qv, qd, qdd, p, home, n_arm, n_spr)
    to_shaft = ca.vertcat(1, 1, n_spr)  # (phi_L, phi_R, theta_m) -> motor shafts
    w, a = qd * to_shaft, qdd * to_shaft
    V, i = steady_voltage_current(w, a, tau, m)
    names = ["x", *(["side"] if side_in else []), "t", "p", "drive", "motor"]
    return ca.Function("motor_effort", [x, *side_in, t, p, drive, m], [V, i, tau, w],
                       names, ["V", "i", "tau", "w"])


def effort_terms(x: ca.SX, side: Any, t: ca.SX, qv: ca.SX, p: ca.SX, drive: ca.SX,
                 m: ca.SX) -> list:
    """Voltage, current, load torque and shaft speed of the three motors and the wall's
    force on the attached hand, for any prescribed motion.

    ``qv`` = (phi_L, phi_R, theta_m) as expressions of the symbol t (the arm motors' shaft
    angles, rad, and the sprawl, rad); their speed and acceleration by AD; the load
    (:func:`load_and_force`) and the steady motor relation
    (:func:`steady_voltage_current`). Returns [V[3], i[3], tau[3], w[3], F[2]].
    """
    home, n_arm, n_spr = drive[0], drive[1], drive[2]
    qd = ca.jacobian(qv, t)
    qdd = ca.jacobian(qd, t)
    tau, force = load_and_force()(x, side, qv, qd, qdd, p, home, n_arm, n_spr)
    to_shaft = ca.vertcat(1, 1, n_spr)  # (phi_L, phi_R, theta_m) -> motor shafts
    w, a = qd * to_shaft, qdd * to_shaft
    V, i = steady_voltage_current(w, a, tau, m)
    return [V, i, tau, w, force]


#: Outputs of the effort-and-force Functions (:func:`effort_and_force`).
EFFORT_OUT = ("V", "i", "tau", "w", "F")


@cache
def effort_and_force(side: int | None = None) -> ca.Function:
    """:func:`motor_effort` of the sinusoidal gait with the wall's force on the attached hand.

    ``effort(x[2], [side], t, p, drive[3], motor[5]) -> (V[3], i[3], tau[3], w[3], F[2])``
    (``side`` absent when fixed); F in N (:func:`load_and_force`).
    """
    x, t = ca.SX.sym("x", 2), ca.SX.sym("t")
    side_in = [ca.SX.sym("side")] if side is None else []
    sd = side_in[0] if side is None else side
    p, drive, m = ca.SX.sym("p", N_PARAM), ca.SX.sym("drive", 3), ca.SX.sym("motor", 5)
    arm, thm = motor_angles(t, unpack(p), drive[0], drive[1])
    outs = effort_terms(x, sd, t, ca.vertcat(arm, arm, thm), p, drive, m)
    names = ["x", *(["side"] if side_in else []), "t", "p", "drive", "motor"]
    return ca.Function("effort_and_force", [x, *side_in, t, p, drive, m], outs, names,
                       list(EFFORT_OUT))
