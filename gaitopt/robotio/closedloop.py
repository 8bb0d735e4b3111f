"""Closed-loop simulation: the sbRIO position loop, DC motors and the hybrid climbing model.

Per control tick (dt = 1 / rate):

1. the controller (:mod:`gaitopt.controller`, which sees only the table, the robot file and
   the encoder counts) returns three saturated PWM voltages and the claw commands;
2. each DC motor (armature resistance R, torque and back-EMF constants kt, ke, rotor inertia
   J, viscous friction b; inductance neglected) is advanced exactly over the tick with the
   voltage and the load torque held: J phi'' = kt (V - ke phi') / R - b phi' - tau_load;
3. the sprawl output follows the sprawl motor through an optional backlash (dead band of
   +-backlash: the output is held inside the gap and dragged at its edges);
4. the arm lengths and sprawl that the motors achieve (with their AD derivatives,
   :func:`gaitopt.model.drive_jets`) drive the stance EOM over the tick (RK4 with the
   coefficients at the tick ends and their mean at the midpoint);
5. a hand switch (reset map, eqs. 9-12, with the achieved geometry) happens when the
   swinging hand's claws close, after the optional servo delay;
6. the load on the motors for the next tick comes from the force the wall puts on the
   attached hand, F = m a_COM - m g - F_resistance: its component along the arm (tension T)
   loads the crank through the crank-slider slope (tau = -T du/dc / N), its moment about
   the shoulder loads the sprawl drive. Gearbox losses and the arms' mass are neglected.

The motor model (:func:`gaitopt.model.motor_drive_torque`,
:func:`gaitopt.model.armature_current`) is the one the optimiser's effort constraints use in
its steady form (:func:`gaitopt.model.steady_voltage_current`).

With ``ideal=True`` the motors follow the table exactly (infinite bandwidth): the check that
the loop reproduces the open-loop model.

Parts 2-4 and 6 are one compiled CasADi Function (:func:`control_tick`), evaluated into fixed
buffers (:class:`gaitopt.model.codegen.BufferedCaller`); Python runs the controller and the claws.
"""

from __future__ import annotations

import math
import threading
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.results import Result, Status
from gaitopt.core.robot import RobotParams
from gaitopt.model import stance
from gaitopt.model.codegen import BufferedCaller, NumpyCaller, compiled
from gaitopt.model.params import param_vector
from gaitopt.robotio.export import SetpointTable, counts_per_rad
from gaitopt.robotio.sensors import SensorModel, SwitchReading
from gaitopt.simulation import simulate, steady_velocity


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


def _callers() -> tuple[NumpyCaller, BufferedCaller]:
    if not hasattr(_local, "callers"):
        _local.callers = (NumpyCaller(compiled(plant_tick())),
                          BufferedCaller(compiled(control_tick())))
    return _local.callers


@dataclass
class ClosedLoopResult(Result):
    """Outcome of :func:`run_closed_loop` (SI units unless a name says otherwise).

    The arrays are sampled at the table's instants ``t`` (the last axis): the achieved
    state at t[j] next to the setpoint at t[j]; ``voltage`` is the PWM held over the tick
    that ends at t[j] (0 at t[0]), ``current`` the armature current at t[j]. The sprawl
    backlash starts centred in its gap (an assumption: the paper does not say where the
    play sits after homing), so the first motion of the sprawl motor up to the half-width
    moves no arm. ``theta_b`` is the body orientation (rad) and ``attached`` the hand on the
    wall (+1 left, -1 right) at each instant; ``splice_times`` the table times (s) from
    which a steering loop replaced the rest of the table; ``table_meta`` the sidecar of the
    table as it ran (the last splice's).
    """

    status: Status
    message: str
    gait: Gait
    t: np.ndarray
    phi_ref: np.ndarray
    phi: np.ndarray
    voltage: np.ndarray
    current: np.ndarray
    u_ref: np.ndarray
    u: np.ndarray
    theta_m_ref: np.ndarray
    theta_m: np.ndarray
    com: np.ndarray
    footholds: np.ndarray
    switch_times: np.ndarray
    velocity_achieved: np.ndarray
    velocity_ideal: np.ndarray
    ideal_com: np.ndarray
    theta_b: np.ndarray = field(default_factory=lambda: np.zeros(0))
    attached: np.ndarray = field(default_factory=lambda: np.zeros(0, dtype=np.int64))
    splice_times: np.ndarray = field(default_factory=lambda: np.zeros(0))
    table_meta: dict[str, Any] = field(default_factory=dict, repr=False)
    wall_time_s: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)

    @property
    def final_foothold(self) -> np.ndarray:
        """The last left-hand foothold grabbed (the end of the last whole stride), m."""
        fh = self.footholds
        return fh[(len(fh) - 1) - (len(fh) - 1) % 2]

    def tracking(self) -> dict[str, dict[str, float]]:
        """RMS and peak tracking errors per motor (motor rad) and at the arm (mm, deg)."""
        out: dict[str, dict[str, float]] = {}
        for i, name in enumerate(("L", "R", "S")):
            e = self.phi[i] - self.phi_ref[i]
            out[f"motor_{name}"] = {"rms_rad": float(np.sqrt(np.mean(e**2))),
                                    "peak_rad": float(np.max(np.abs(e)))}
        for i, name in enumerate(("L", "R")):
            e = (self.u[i] - self.u_ref[i]) * 1e3
            out[f"arm_{name}"] = {"rms_mm": float(np.sqrt(np.mean(e**2))),
                                  "peak_mm": float(np.max(np.abs(e)))}
        e = np.degrees(self.theta_m - self.theta_m_ref)
        out["sprawl"] = {"rms_deg": float(np.sqrt(np.mean(e**2))),
                         "peak_deg": float(np.max(np.abs(e)))}
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object)."""
        va, vi = self.velocity_achieved, self.velocity_ideal
        return {**super().to_dict(), "gait": self.gait.degrees(),
                "velocity_ideal": vi.tolist(), "velocity_achieved": va.tolist(),
                "speed_ideal": float(np.hypot(*vi)), "speed_achieved": float(np.hypot(*va)),
                "velocity_ratio": float(np.dot(va, vi) / max(np.dot(vi, vi), 1e-300)),
                "tracking": self.tracking(),
                "peak_voltage_V": float(np.max(np.abs(self.voltage))),
                "peak_current_A": float(np.max(np.abs(self.current))),
                "switches": len(self.switch_times), "wall_time_s": self.wall_time_s,
                "final_foothold_m": self.final_foothold.tolist(),
                "footholds_m": self.footholds.tolist(),
                "replans": len(self.splice_times), "settings": self.settings,
                "units": {"velocity": "m/s", "motor": "rad at the motor shaft",
                          "arm": "mm", "sprawl": "deg"}}


def run_closed_loop(table_path: str | Path | SetpointTable, robot: RobotParams,
                    ideal: bool = False, backlash_deg: float = 0.0,
                    claw_delay_s: float = 0.0, plant_robot: RobotParams | None = None,
                    on_switch: Callable[[SwitchReading], Any] | None = None,
                    sensors: SensorModel | None = None,
                    reference: Any = None) -> ClosedLoopResult:
    """Run the position loop on a setpoint table, closed with the motors and the model.

    Parameters
    ----------
    table_path : str, Path or SetpointTable
        Setpoint table CSV (with its JSON sidecar) from :mod:`gaitopt.robotio.export`, or
        the table in memory (:func:`gaitopt.robotio.export.setpoints`): the controller then
        reads its CSV text and sidecar exactly as it would read the files.
    robot : RobotParams
        The controller's robot file: the one the table was made for (its gains and motor
        constants drive the feed-forward).
    ideal : bool
        Infinite-bandwidth motors: the achieved motion is the table's.
    backlash_deg : float
        Sprawl backlash half-width, deg (>= 0; the paper observed about 5).
    claw_delay_s : float
        Claw servo delay, s (>= 0, shorter than the claw overlap so a hand always holds).
    plant_robot : RobotParams, optional
        The robot that is actually climbing (its body, arms, resistance F and C, drive and
        motors): the model side of the loop. Default: ``robot``. A different file makes
        model error testable (the controller and the plan still believe ``robot``).
    on_switch : callable, optional
        The outer loop: called at every hand switch with the sensors' :class:`SwitchReading`
        (what the robot measures, not the model's state); it may return a
        :class:`gaitopt.controller.Table` segment, spliced into the running table from its
        first tick on (:func:`gaitopt.controller.splice_table`: continuous at the motors).
    sensors : SensorModel, optional
        Noise of those readings (default: :class:`SensorModel`'s).
    reference : object, optional
        The open-loop path to compare with (``com`` (n, 2) and ``footholds`` (k, 2), m,
        e.g. a :class:`gaitopt.plan.schedule.ScheduleResult`); default: the simulation of
        the table's gait when it has one leg, none for a schedule.

    Raises
    ------
    InputError
        Bad table or sidecar, or bad options.
    """
    from gaitopt.controller import PositionLoop, load_table, parse_table, splice_table

    if not (math.isfinite(backlash_deg) and 0 <= backlash_deg < 30):
        raise InputError(f"backlash = {backlash_deg!r} deg must be in [0, 30) deg")
    if isinstance(table_path, SetpointTable):
        table = parse_table(table_path.csv_text(), table_path.meta, robot)
    else:
        table = load_table(table_path, robot)
    overlap = float(table.meta.get("claw_overlap_s", 0.0))
    if not (math.isfinite(claw_delay_s) and 0 <= claw_delay_s <= overlap):
        raise InputError(f"claw delay = {claw_delay_s!r} s must be in [0, claw overlap = "
                         f"{overlap:g}] s, or both hands would be open")
    try:
        gd = table.meta["gait"]
        gait = Gait.from_degrees(gd["Am"], gd["Om"], gd["phim"], gd["tp"])
    except (KeyError, TypeError):
        raise InputError(f"sidecar of {table_path}: field gait (Am, Om, phim, tp) missing") from None
    plant_rob = robot if plant_robot is None else plant_robot
    sensors = SensorModel() if sensors is None else sensors
    wall0 = time.perf_counter()
    p = np.array(param_vector(gait, plant_rob))  # only the physical entries enter the plant
    n, dt = len(table.t), 1.0 / table.rate
    loop = PositionLoop(table, robot)
    # plant: the attached arm's EOM coefficients at the start and after a switch;
    # control: everything else of a control tick, one compiled call per tick
    plant, control = _callers()
    switch = model.switch_geometry()
    arg, res = control.arg, control.res
    cpr = counts_per_rad(plant_rob)  # the quadrature encoders
    delay = int(round(claw_delay_s * table.rate))
    ref_tab = _ideal_reference(table.phi, dt)
    arg["motor"][:] = (*model.motor_vector(plant_rob), math.radians(backlash_deg))
    arg["p"][:], arg["home"][:], arg["N"][:] = p, plant_rob.home_sprawl, plant_rob.N
    arg["Ns"][:], arg["dt"][:], arg["ideal"][:] = plant_rob.Ns, dt, float(ideal)
    arg["volts"][:], arg["ref"][:] = 0.0, 0.0
    side, hand = model.LEFT, np.zeros(2)
    phi = table.phi[:, 0].copy()
    y = plant_rob.home_sprawl + phi[2] / plant_rob.Ns  # sprawl output (after backlash)
    consts = (p, plant_rob.home_sprawl, plant_rob.N, dt)
    q = np.array([phi[0], phi[1], y])
    geo0 = dict(zip(PLANT_OUT, plant(np.zeros(2), side, np.zeros(3), q, np.zeros(3),
                                     np.zeros(3), hand, *consts)))
    psi_left = geo0["geo"][GEO.index("psi_L"), 0]
    x = np.array([model.stance_angle(model.LEFT, 0.0, psi_left, y), 0.0])  # upright (section 7)
    arg["x"][:], arg["c0"][:], arg["side"][:], arg["hand"][:] = x, geo0["c1"].ravel(), side, hand
    arg["phi"][:], arg["w"][:], arg["y"][:], arg["engaged"][:] = phi, 0.0, y, 1.0
    # Records at the table's instants t[j]: the state there; voltage: over the tick ending there.
    rec = {"phi": np.zeros((n, 3)), "v": np.zeros((n, 3)), "i": np.zeros((n, 3)),
           "u": np.zeros((n, 2)), "thm": np.zeros(n), "com": np.zeros((n, 2)),
           "thb": np.zeros(n), "side": np.zeros(n, dtype=np.int64)}
    r0 = geo0["c1"][0, 0]  # attached hand to COM distance
    rec["phi"][0], rec["u"][0], rec["thm"][0] = phi, geo0["u"].ravel(), y
    rec["com"][0] = hand + r0 * np.array([math.cos(x[0]), math.sin(x[0])])
    rec["side"][0] = side
    footholds, switch_times, splices = [hand.copy()], [], []
    claws = np.ascontiguousarray(table.claw.T)  # (n, 2)
    prev_claw = claws[0]
    new = 1  # index of the swinging hand (right while the left one holds)
    status, message = Status.SUCCESS, ""
    j, k = 0, 0
    while k < n - 1:  # the tick from t[k] to t[k + 1]
        j = k + 1
        if ideal:
            arg["ref"][:] = ref_tab[j]  # the motors are where the table says at the tick end
        else:  # the controller reads the encoders at t[k] and holds its PWM over the tick
            arg["volts"][:] = rec["v"][j] = loop.tick(k, np.floor(arg["phi"] * cpr))[0]
        control()
        x1 = res["x1"]
        rec["phi"][j], rec["i"][j], rec["thm"][j] = res["phi1"], res["current"], res["y1"][0]
        rec["u"][j], rec["com"][j], rec["side"][j] = res["u"], res["com"], side
        rec["thb"][j] = res["thb"][0]  # section 3, in the compiled tick
        if not (math.isfinite(x1[0]) and math.isfinite(x1[1])):
            status, message = Status.FAILED, f"the body motion diverged at t = {table.t[j]:.3f} s"
            break
        arg["x"][:], arg["c0"][:], arg["phi"][:] = x1, res["c1"], res["phi1"]
        arg["w"][:], arg["y"][:], arg["engaged"][:] = res["w1"], res["y1"], res["engaged1"]
        claw = claws[max(j - delay, 0)]  # the servos act after their delay
        k = j
        if claw[new] == 1 and prev_claw[new] == 0:  # it grips: switch hands (eqs. 9-12)
            g = dict(zip(GEO, res["geo"]))
            old, grab = ("L", "R") if side == model.LEFT else ("R", "L")
            xn, hn = switch(side, x1, hand, g["r_" + old], g["rd_" + old], g["r_" + grab],
                            g["psi_L"] + g["psi_R"], g["theta_m"])
            x, hand = np.array(xn).ravel(), np.array(hn).ravel()
            side, new = -side, 1 - new
            footholds.append(hand.copy())
            switch_times.append(table.t[j])
            c0 = plant(x, side, arg["c0"], res["q1"], res["qd1"], res["qdd1"], hand,
                       *consts)[PLANT_OUT.index("c1")].ravel()  # coefficients of the new stance
            arg["x"][:], arg["c0"][:], arg["side"][:], arg["hand"][:] = x, c0, side, hand
            if on_switch is not None:
                psi_new = g["psi_L" if side == model.LEFT else "psi_R"]
                reading = sensors.read(
                    len(switch_times), j, float(table.t[j]), int(side),
                    np.floor(res["phi1"] * cpr), model.body_angle(side, x[0], psi_new,
                                                                  g["theta_m"]),
                    g["theta_m"], plant_rob.home_sprawl + res["phi1"][2] / plant_rob.Ns,
                    samples=max(1, int(overlap * table.rate)))
                segment = on_switch(reading)
                if segment is not None:
                    if segment.t[0] <= table.t[j] + 0.5 * dt:
                        raise InputError(f"the steering's table segment starts at t = "
                                         f"{segment.t[0]:.3f} s, not after the switch at "
                                         f"t = {table.t[j]:.3f} s")
                    table = splice_table(table, segment)
                    loop.retarget(table)
                    n = len(table.t)
                    claws = np.ascontiguousarray(table.claw.T)
                    ref_tab = _ideal_reference(table.phi, dt) if ideal else ref_tab
                    rec = {key: _fit(a, n) for key, a in rec.items()}
                    splices.append(float(segment.t[0]))
        elif claw[0] == 0 and claw[1] == 0:
            status, message = Status.FAILED, f"both hands open at t = {table.t[j]:.3f} s"
            break
        prev_claw = claw
    if status == Status.SUCCESS:
        message = f"ran {n - 1} ticks at {table.rate:g} Hz" + (
            f"; the steering re-planned {len(splices)} times" if on_switch else "")
    m = j + 1
    fh = np.array(footholds)
    legs = table.meta.get("schedule") or [None]
    ideal_run = reference
    if ideal_run is None and len(legs) == 1:
        steps = len(fh) - 1
        ideal_run = simulate(gait, robot, steps=max(steps, 1))
    t0 = float(table.meta.get("gait_start_s", 0.0))
    va, vi = _velocities(fh, np.array(switch_times), gait, t0, len(legs) == 1, ideal_run,
                         status)
    cols = table.columns
    if "u_L" in cols and "theta_m" in cols:
        u_ref = np.vstack([cols["u_L"], cols["u_R"]])
        thm_ref = cols["theta_m"]
    else:  # a spliced table carries the controller's columns only: the arms from the drive
        thm_ref = robot.home_sprawl + table.phi[2] / robot.Ns
        geo = {"ln": robot.ln, "l1": robot.l1, "l2": robot.l2}
        u_ref = np.full((2, n), np.nan)
        for i, side in enumerate((model.LEFT, model.RIGHT)):  # u(c) of eq. 14's crank angle
            c = model.crank_angle(side, table.phi[i, :m], thm_ref[:m], robot.home_sprawl,
                                  robot.N)
            u_ref[i, :m] = np.array(model.crank_slider(c, geo)).ravel()
    ideal_com = (np.zeros((0, 2)) if ideal_run is None
                 else ideal_run.com + (fh[0] - ideal_run.footholds[0]))
    return ClosedLoopResult(
        status=status, message=message, gait=gait, t=table.t[:m], phi_ref=table.phi[:, :m],
        phi=rec["phi"][:m].T, voltage=rec["v"][:m].T, current=rec["i"][:m].T,
        u_ref=u_ref[:, :m], u=rec["u"][:m].T, theta_m_ref=thm_ref[:m], theta_m=rec["thm"][:m],
        com=rec["com"][:m], footholds=fh, switch_times=np.array(switch_times),
        velocity_achieved=va, velocity_ideal=vi, ideal_com=ideal_com,
        theta_b=rec["thb"][:m], attached=rec["side"][:m], splice_times=np.array(splices),
        table_meta=table.meta, wall_time_s=time.perf_counter() - wall0,
        settings={"ideal": ideal, "backlash_deg": backlash_deg, "claw_delay_s": claw_delay_s,
                  "rate_hz": table.rate, "gait_start_s": t0,
                  "plant_robot": {"name": plant_rob.name, "file": plant_rob.source,
                                  "F": plant_rob.F, "C": plant_rob.C},
                  "steered": on_switch is not None,
                  "sensors": sensors.to_dict() if on_switch is not None else None})


def _ideal_reference(phi: np.ndarray, dt: float) -> np.ndarray:
    """(n, 9): the table's angles, speeds and accelerations (the ideal motors' motion)."""
    w = np.gradient(phi, dt, axis=1)
    return np.ascontiguousarray(np.vstack([phi, w, np.gradient(w, dt, axis=1)]).T)


def _fit(a: np.ndarray, n: int) -> np.ndarray:
    """``a`` cut or zero-padded along its first axis to n rows."""
    if len(a) >= n:
        return a[:n]
    return np.concatenate([a, np.zeros((n - len(a),) + a.shape[1:], dtype=a.dtype)])


def _velocities(fh: np.ndarray, switch_times: np.ndarray, gait: Gait, t0: float, single: bool,
                ideal_run: Any, status: Status) -> tuple[np.ndarray, np.ndarray]:
    """Achieved and ideal velocity (m/s): steady over whole strides for one gait; for a
    schedule, the mean over the run (last left foothold minus the first, over its time)."""
    nan = np.full(2, np.nan)
    steps = len(fh) - 1
    if single:
        va = steady_velocity(fh, gait.tp)[0] if steps >= 2 and status == Status.SUCCESS else nan
        ok = ideal_run is not None and getattr(ideal_run, "success", True)
        vi = getattr(ideal_run, "velocity", nan) if ok else nan
        return va, vi
    last = steps - steps % 2
    va = ((fh[last] - fh[0]) / (switch_times[last - 1] - t0)
          if last >= 2 and status == Status.SUCCESS else nan)
    vi = nan
    if ideal_run is not None and hasattr(ideal_run, "stride_times"):
        vi = (ideal_run.footholds[-1] - ideal_run.footholds[0]) / ideal_run.stride_times[-1]
    return va, vi
