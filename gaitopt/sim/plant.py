"""The closed loop's plant: one control tick of the DC motors, the sprawl backlash and the body.

Per control tick (dt = 1 / rate), given the PWM voltages the controller holds over it:

1. each DC motor (armature resistance R, torque and back-EMF constants kt, ke, rotor inertia
   J, viscous friction b; inductance neglected) is advanced over the tick with the voltage
   and the load torque held: J phi'' = kt (V - ke phi') / R - b phi' - tau_load;
2. the sprawl output follows the sprawl motor through an optional backlash (dead band of
   +-backlash: the output is held inside the gap and dragged at its edges);
3. the arm lengths and sprawl that the motors achieve (with their AD derivatives,
   :func:`gaitopt.model.drive_jets`) drive the stance EOM over the tick (RK4 with the
   coefficients at the tick ends and their mean at the midpoint);
4. the load on the motors for the next tick comes from the force the wall puts on the
   attached hand, F = m a_COM - m g - F_resistance: its component along the arm (tension T)
   loads the crank through the crank-slider slope (tau = -T du/dc / N), its moment about
   the shoulder loads the sprawl drive. Gearbox losses and the arms' mass are neglected.

The motor model (:func:`gaitopt.model.motor_drive_torque`,
:func:`gaitopt.model.armature_current`) is the one the optimiser's effort constraints use in
its steady form (:func:`gaitopt.model.steady_voltage_current`). All of it is one compiled
CasADi Function (:func:`control_tick`), evaluated into fixed buffers
(:class:`gaitopt.model.codegen.BufferedCaller`); :mod:`gaitopt.sim.closedloop` runs the
controller, the claws and the hand switches around it.
"""

from __future__ import annotations

import threading
from functools import cache

import casadi as ca

from gaitopt import model
from gaitopt.model import stance
from gaitopt.model.codegen import BufferedCaller, NumpyCaller, compiled

__all__ = ["GEO", "PLANT_OUT", "callers", "control_tick", "plant_tick"]


def _symbols() -> dict[str, ca.SX]:
    names = {"x": 2, "side": 1, "c0": 3, "q": 3, "qd": 3, "qdd": 3, "hand": 2,
             "p": model.N_PARAM, "home": 1, "N": 1, "Ns": 1, "dt": 1}
    return {k: ca.SX.sym(k, n) for k, n in names.items()}


#: The entries of plant_tick's ``geo`` output, the arm geometry a hand switch needs.
GEO = ("r_L", "r_R", "rd_L", "rd_R", "psi_L", "psi_R", "theta_m")
#: The outputs of :func:`plant_tick`, in order.
PLANT_OUT = ("x1", "c1", "com", "thb", "geo", "u")


@cache
def plant_tick() -> ca.Function:
    """One tick of the body in stance, driven by the achieved motor motion.

    ``tick(x[2], side, c0[3], q[3], qd[3], qdd[3], hand[2], p, home, N, dt) ->
    (x1[2], c1[3], com[2], thb, geo[7], u[2])``: q = (phi_L rad, phi_R rad, theta_m rad) at
    the tick end with derivatives; the stance state after the tick (RK4 with the EOM
    coefficients c0 at the start, c1 at the end and their mean at the midpoint), c1 = (r,
    r_dot, drive) of the attached arm, the COM (m), theta_b (rad), the geometry for a switch
    (r_L, r_R, rd_L, rd_R, psi_L, psi_R, theta_m) and the achieved arm lengths (m).
    """
    s = _symbols()
    j = model.drive_jets()(q=s["q"], qd=s["qd"], qdd=s["qdd"], p=s["p"], home=s["home"],
                           N=s["N"])
    side = s["side"]
    r, psi = model.attached(j["r"], side), model.attached(j["psi"], side)
    c1 = ca.vertcat(r, model.attached(j["rd"], side), model.attached(j["drive"], side))
    c0 = s["c0"]
    x1 = stance.rk4_core(1, 1)(s["x"], ca.horzcat(c0, (c0 + c1) / 2, c1), s["p"], s["dt"])
    com = s["hand"] + r * ca.vertcat(ca.cos(x1[0]), ca.sin(x1[0]))
    thb = model.body_angle(side, x1[0], psi, s["q"][2])  # section 3
    geo = ca.vertcat(j["r"], j["rd"], j["psi"], s["q"][2])
    ins = ["x", "side", "c0", "q", "qd", "qdd", "hand", "p", "home", "N", "dt"]
    return ca.Function("plant_tick", [s[k] for k in ins], [x1, c1, com, thb, geo, j["u"]],
                       ins, list(PLANT_OUT))


@cache
def control_tick() -> ca.Function:
    """One control tick: motors (with the body's load), sprawl backlash, then the body.

    ``tick(x[2], side, c0[3], hand[2], phi[3], w[3], y, engaged, volts[3], ref[9], ideal,
    motor[6], p, home, N, Ns, dt) -> (x1[2], c1[3], com[2], thb, geo[7], u[2], phi1[3], w1[3],
    y1, engaged1, current[3], q1[3], qd1[3], qdd1[3])``. State at the tick start: body
    stance state x, EOM coefficients c0, attached hand position (m) and side; motor shaft
    angles phi (rad) and speeds w (rad/s); sprawl output y (rad) and whether the backlash
    is engaged. ``volts``: the PWM voltages held over the tick (V); ``ref``: the table's
    (phi, phi_dot, phi_ddot) at the tick's end, used instead of the motors when ``ideal``
    is 1; ``motor`` = (J kg m^2, kt N m/A,
    ke V s/rad, R ohm, b N m s/rad, backlash half-width rad).

    The motor update is implicit Euler in the speeds with the load's reflected inertia (the
    load is affine in the acceleration: tau = tau0 + S a, from
    :func:`gaitopt.model.drive.motor_load` at the
    tick-start state with zero acceleration), J a = kt (V - ke w) / R - b w - tau; the angle
    is advanced with the trapezoidal rule. Inside the backlash gap the sprawl drive carries
    no load and the sprawl output holds still; at the gap's edges it is dragged along.
    """
    s = _symbols()
    v = {k: ca.SX.sym(k, n) for k, n in (("phi", 3), ("w", 3), ("y", 1), ("engaged", 1),
                                          ("volts", 3), ("ref", 9), ("ideal", 1),
                                          ("motor", 6))}
    motor, gap = v["motor"][0:5], v["motor"][5]  # model.MOTOR_NAMES, backlash half-width
    J = motor[0]
    phi, w, y, dt = v["phi"], v["w"], v["y"], s["dt"]
    to_q = ca.vertcat(1, 1, 1 / s["Ns"])  # motor shaft -> (phi_L, phi_R, theta_m)
    mask0 = ca.diag(ca.vertcat(1, 1, v["engaged"]))  # no sprawl load inside the gap
    q0, qd0 = ca.vertcat(phi[0], phi[1], y), mask0 @ (w * to_q)
    tau0, slope = model.motor_load()(s["x"], s["side"], q0, qd0, ca.DM.zeros(3), s["p"], s["home"],
                               s["N"], s["Ns"])
    tau0, slope = mask0 @ tau0, mask0 @ slope @ ca.diag(to_q) @ mask0
    inertia = J * ca.DM.eye(3) + slope
    # implicit Euler of (J + S) w' = kt i - b w - tau0 (model.motor_drive_torque): the
    # residual is linear in the new speeds w1
    w1s = ca.SX.sym("w1", 3)
    resid = inertia @ (w1s - w) - dt * (model.motor_drive_torque(v["volts"], w1s, motor) - tau0)
    w_m = ca.solve(ca.jacobian(resid, w1s), -ca.substitute(resid, w1s, ca.DM.zeros(3)))
    ideal = v["ideal"]
    ref = v["ref"]
    phi1 = ca.if_else(ideal, ref[0:3], phi + dt * (w + w_m) / 2)
    w1 = ca.if_else(ideal, ref[3:6], w_m)
    acc1 = ca.if_else(ideal, ref[6:9], (w_m - w) / dt)
    xin = s["home"] + phi1[2] / s["Ns"]  # sprawl input side of the backlash
    push, pull = xin - y >= gap, xin - y <= -gap
    y1 = ca.if_else(push, xin - gap, ca.if_else(pull, xin + gap, y))
    engaged1 = ca.logic_or(push, pull)
    mask1 = ca.diag(ca.vertcat(1, 1, engaged1))
    q1, qd1, qdd1 = ca.vertcat(phi1[0], phi1[1], y1), mask1 @ (w1 * to_q), mask1 @ (acc1 * to_q)
    x1, c1, com, thb, geo, u = plant_tick()(s["x"], s["side"], s["c0"], q1, qd1, qdd1,
                                             s["hand"], s["p"], s["home"], s["N"], dt)
    current = ca.if_else(ideal, ca.DM.zeros(3), model.armature_current(v["volts"], w1, motor))
    ins = {**{k: s[k] for k in ("x", "side", "c0", "hand")}, **v,
           **{k: s[k] for k in ("p", "home", "N", "Ns", "dt")}}
    order = ["x", "side", "c0", "hand", "phi", "w", "y", "engaged", "volts", "ref", "ideal",
             "motor", "p", "home", "N", "Ns", "dt"]
    outs = {"x1": x1, "c1": c1, "com": com, "thb": thb, "geo": geo, "u": u, "phi1": phi1,
            "w1": w1,
            "y1": y1, "engaged1": engaged1, "current": current, "q1": q1, "qd1": qd1,
            "qdd1": qdd1}
    return ca.Function("control_tick", [ins[k] for k in order], list(outs.values()), order,
                       list(outs))


_local = threading.local()  # the callers hold buffers: one set per thread


def callers() -> tuple[NumpyCaller, BufferedCaller]:
    """This thread's compiled :func:`plant_tick` and :func:`control_tick` (cached on disk)."""
    if not hasattr(_local, "callers"):
        _local.callers = (NumpyCaller(compiled(plant_tick())),
                          BufferedCaller(compiled(control_tick())))
    return _local.callers
