"""Gait transitions: one stride that blends gait A into gait B, continuous for every motor.

The prescribed motion is periodic in the stride phase sigma = t / tp (eqs. 13, 14):

    theta_m = Am cos(2 pi sigma + phim) + Om                              (13)
    c_L = 2 pi sigma - (theta_m - Om),   c_R = c_L + pi                   (14)

with the left hand attached for sigma in [0, 1/2] and the right for [1/2, 1] (switches,
eqs. 9-12, at sigma = 1/2 and 1). A transition stride makes the gait parameters smooth
functions of sigma,

    w(sigma) = w_A + b(sigma) (w_B - w_A),   b = 10 s^3 - 15 s^4 + 6 s^5,

for Om, tp and the swing as the complex amplitude z = Am exp(i phim) (eq. 13 is then
theta_m = Re(z exp(2 pi i sigma)) + Om: blending z rather than Am and phim apart takes phim
the short way round and has no singularity where Am = 0), so b, b', b'' are 0 at sigma = 0
and b = 1, b' = b'' = 0 at sigma = 1: the motion starts exactly as gait A's stride and ends
exactly as gait B's, and every motor angle (eq. 15: arm N (2 pi sigma + Om(sigma) - theta_m_home),
sprawl Ns (theta_m - theta_m_home)) has continuous speed and acceleration. Time runs as
t(sigma) = integral of tp(sigma), so the stride lasts (tp_A + tp_B) / 2. With w_A = w_B it is
the ordinary stride.

A change the motors cannot make in one stride (the sprawl motor, geared Ns = 540, turns the
sprawl at a few tens of deg/s) is spread over m strides: stride j of the transition blends
with b(u), u = (j + sigma) / m (:attr:`gaitopt.core.schedule.Stride.window`), and
:func:`resolve_schedule` picks the fewest m that keep every motor within its limit.

The stance ODE (eqs. 2-8) is integrated in sigma: d theta / d sigma = tp(sigma) theta_dot,
d theta_dot / d sigma = tp(sigma) theta_ddot, with the time derivatives of r, psi and theta_m
by AD through d/dt = (1 / tp(sigma)) d/d sigma, by the same fixed-step RK4 as the ordinary
stride (:mod:`gaitopt.model.stance`) on the same sample grid (:mod:`gaitopt.model.phase`).

When either gait of a transition is free-form, the stride, its motor speeds and angles are
the free-form family's blend (:mod:`gaitopt.model.freeform_transition`, of which two
sinusoids are a member pair: the same motion); :func:`resolve_schedule` and
:func:`schedule_motor_angles` take legs of both families.
"""

from __future__ import annotations

import math
from functools import cache, lru_cache
from types import SimpleNamespace
from typing import Any

import casadi as ca
import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import MAX_TRANSITION_STRIDES, Leg, Schedule, Stride, blend

from . import freeform_transition as fft
from .drive import peak_motor_speeds
from .kinematics import LEFT, RIGHT, body_angle
from .params import GAIT_NAMES, N_PARAM, param_vector, unpack
from .phase import MOTION_NAMES, phase_motion_outputs, phase_rk4, stride_time
from .reset import switch_state

_CA = SimpleNamespace(cos=ca.cos, sin=ca.sin, atan2=ca.atan2)
_NP = SimpleNamespace(cos=np.cos, sin=np.sin, atan2=np.arctan2)
_RPM = 60 / (2 * math.pi)


def blended_gait(u: Any, wA: Any, wB: Any, f: Any = _CA) -> dict[str, Any]:
    """The blended gait at blend argument u of a transition from wA to wB.

    Om and tp: w = wA + b(u) (wB - wA) (:func:`gaitopt.core.schedule.blend`); the swing as
    the complex amplitude z = Am exp(i phim), blended the same way. ``wA``, ``wB``: (Am rad,
    Om rad, phim rad, tp s) as sequences; ``f`` supplies cos, sin (CasADi's by default,
    numpy's for arrays).

    Returns
    -------
    dict
        ``zx``, ``zy`` (rad: Am cos phim, Am sin phim), ``Om`` (rad), ``tp`` (s).
    """
    b = blend(u)
    za = (wA[0] * f.cos(wA[2]), wA[0] * f.sin(wA[2]))
    zb = (wB[0] * f.cos(wB[2]), wB[0] * f.sin(wB[2]))
    return {"zx": za[0] + b * (zb[0] - za[0]), "zy": za[1] + b * (zb[1] - za[1]),
            "Om": wA[1] + b * (wB[1] - wA[1]), "tp": wA[3] + b * (wB[3] - wA[3])}


def phase_sprawl(sigma: Any, q: dict[str, Any], f: Any = _CA) -> Any:
    """Sprawl angle theta_m (rad) at phase sigma: Re(z exp(2 pi i sigma)) + Om (eq. 13).

    The same as Am cos(2 pi sigma + phim) + Om, with ``q`` from :func:`blended_gait`.
    """
    ph = 2 * math.pi * sigma
    return q["zx"] * f.cos(ph) - q["zy"] * f.sin(ph) + q["Om"]  # (13)


def phase_of_time(tau: np.ndarray, stride: Stride) -> np.ndarray:
    """Phase sigma of a stride at times tau (s) since its start (inverse of :func:`stride_time`,
    by Newton's method: the time is increasing, dt/dsigma = tp(sigma) > 0). Outside the
    stride the phase continues at the end's period.
    """
    tau = np.asarray(tau, dtype=float)
    a, b = stride.start.tp, stride.end.tp
    if not stride.is_transition:
        return tau / a
    u0, du = stride.window
    T = stride.duration
    s = np.clip(tau / T, 0.0, 1.0)
    for _ in range(40):
        tp = a + blend(u0 + du * s) * (b - a)
        step = (stride_time(s, a, b, u0, du) - tau) / tp
        s = np.clip(s - step, 0.0, 1.0)
        if np.max(np.abs(step), initial=0.0) < 1e-14:
            break
    tp_end = a + blend(u0 + du) * (b - a)
    return np.where(tau > T, 1.0 + (tau - T) / tp_end, np.where(tau < 0, tau / a, s))


def phase_motor_angles(sigma_total: Any, u: Any, wA: Any, wB: Any, home: Any, N: Any,
                       Ns: Any, f: Any = _CA) -> tuple[Any, Any, Any]:
    """Motor-shaft angles (phi_L, phi_R, phi_S), rad, at a phase of a schedule.

    ``sigma_total`` = strides before this one + the stride's phase sigma (the arm motors keep
    turning), ``u`` the blend argument there (:func:`blended_gait`). Eq. (15) with the home
    constant: phi_L = phi_R = N (2 pi sigma_total + Om - theta_m_home), phi_S = Ns (theta_m -
    theta_m_home) with theta_m of eq. (13) in phase; for an ordinary stride (wA = wB) this
    is :func:`gaitopt.model.drive.motor_angles` at s = sigma_total tp.
    """
    q = blended_gait(u, wA, wB, f)
    thm = phase_sprawl(sigma_total, q, f)  # (13)
    arm = N * (2 * math.pi * sigma_total + q["Om"] - home)  # (15)
    return arm, arm, Ns * (thm - home)


def _gait_vector(g: Gait) -> list[float]:
    return [g.Am, g.Om, g.phim, g.tp]


@cache
def phase_motion() -> ca.Function:
    """CasADi Function of a transition's prescribed motion at phase sigma, with time derivatives.

    Returns
    -------
    casadi.Function
        ``motion(sigma, pA, pB, win) -> (uL, uR, thm, rL, rR, psiL, psiR, rdL, rdR,
        psiddL, psiddR, thmdd, tp)``: pA, pB parameter vectors
        (:data:`gaitopt.model.PARAM_NAMES`; the physical entries are pA's), win = (u0, du)
        the blend window (:attr:`gaitopt.core.schedule.Stride.window`); arm lengths (m,
        eq. 14), sprawl (rad, eq. 13), r (m, eq. 1), psi (rad, eq. 4), r_dot (m/s), psi_ddot
        and theta_m_ddot (rad/s^2) by AD with d/dt = (1/tp(sigma)) d/dsigma, and tp(sigma)
        (s).
    """
    sigma = ca.SX.sym("sigma")
    pA, pB, win = ca.SX.sym("pA", N_PARAM), ca.SX.sym("pB", N_PARAM), ca.SX.sym("win", 2)
    qA, qB = unpack(pA), unpack(pB)
    w = blended_gait(win[0] + win[1] * sigma, [qA[n] for n in GAIT_NAMES],
                     [qB[n] for n in GAIT_NAMES])
    thm = phase_sprawl(sigma, w)  # (13) in phase
    c_left = 2 * ca.pi * sigma - (thm - w["Om"])  # (14) left crank, in phase
    # (14) the right crank half a turn later
    outs = phase_motion_outputs(sigma, c_left, c_left + ca.pi, thm, w["tp"], qA)
    return ca.Function("phase_motion", [sigma, pA, pB, win], outs, ["sigma", "pA", "pB", "win"],
                       MOTION_NAMES)


def _side_terms(side: int, sigma: Any, pA: Any, pB: Any, win: Any) -> dict[str, Any]:
    k = phase_motion()(sigma=sigma, pA=pA, pB=pB, win=win)
    s, o = ("L", "R") if side == LEFT else ("R", "L")
    return {"r": k["r" + s], "rd": k["rd" + s], "psi": k["psi" + s], "psidd": k["psidd" + s],
            "r_o": k["r" + o], "psi_o": k["psi" + o], "thm": k["thm"], "thmdd": k["thmdd"],
            "tp": k["tp"]}


@cache
def _phase_tables(side: int, samples: int, substeps: int) -> ca.Function:
    """EOM coefficients (r, r_dot, drive) and tp at the RK4 stage phases of one step, and
    (r, psi, theta_m, t) of the attached arm at the samples (cf. stance.phase_tables)."""
    n = samples * substeps
    sigma, pA, pB = ca.SX.sym("sigma"), ca.SX.sym("pA", N_PARAM), ca.SX.sym("pB", N_PARAM)
    win = ca.SX.sym("win", 2)
    k = _side_terms(side, sigma, pA, pB, win)
    rg = unpack(pA)["Rg"]
    coef = ca.vertcat(k["r"], k["rd"], side * rg**2 * (k["psidd"] + k["thmdd"]), k["tp"])
    t = stride_time(sigma, unpack(pA)["tp"], unpack(pB)["tp"], win[0], win[1])
    kin = ca.vertcat(k["r"], k["psi"], k["thm"], t)
    coef_f = ca.Function("coef", [sigma, pA, pB, win], [ca.cse(coef)])
    kin_f = ca.Function("kin", [sigma, pA, pB, win], [ca.cse(kin)])
    a = 0.0 if side == LEFT else 0.5
    pa, pb, wn = ca.MX.sym("pA", N_PARAM), ca.MX.sym("pB", N_PARAM), ca.MX.sym("win", 2)
    coefs = coef_f.map(2 * n + 1)(ca.DM(a + 0.5 * np.linspace(0, 1, 2 * n + 1)).T, pa, pb, wn)
    kins = kin_f.map(samples + 1)(ca.DM(a + 0.5 * np.linspace(0, 1, samples + 1)).T, pa, pb, wn)
    return ca.Function(f"transition_tables_{'L' if side == LEFT else 'R'}", [pa, pb, wn],
                       [coefs, kins])


@cache
def transition_stride(samples: int = 20, substeps: int = 2) -> ca.Function:
    """One transition stride from gait A to gait B (two steps, two hand switches).

    Parameters
    ----------
    samples, substeps : int
        Output samples per step and RK4 steps per sample (the ordinary stride's defaults,
        :data:`gaitopt.model.stance.DEFAULT_SAMPLES` and ``DEFAULT_SUBSTEPS``).

    Returns
    -------
    casadi.Function
        ``transition(x[2], hand[2], pA, pB, win[2]) -> (X[2 x 2(S+1)], com[2 x 2(S+1)],
        thb[1 x 2(S+1)], x2[2], feet[2 x 2], t[1 x 2(S+1)])``: the same outputs as the
        ordinary stride of :func:`gaitopt.model.stance.stride_functions` (stance state,
        COM in m and body orientation in rad on both steps' sample grids, the left-stance
        state after the stride, the footholds grabbed at the two switches in m) plus the
        sample times since the stride's start (s). x is the left-stance state at the start,
        hand the left foothold (m), win = (u0, du) the blend window of the stride
        (:attr:`gaitopt.core.schedule.Stride.window`; (0, 0) with pA = pB: ordinary).
    """
    x_in, hand_in = ca.MX.sym("x", 2), ca.MX.sym("hand", 2)
    pA, pB, win = ca.MX.sym("pA", N_PARAM), ca.MX.sym("pB", N_PARAM), ca.MX.sym("win", 2)
    rk4 = phase_rk4(samples, substeps)
    x, hand = x_in, hand_in
    xs, coms, thbs, feet, ts = [], [], [], [], []
    for side, s_end in ((LEFT, 0.5), (RIGHT, 1.0)):
        coefs, kins = _phase_tables(side, samples, substeps)(pA, pB, win)
        X = ca.horzcat(x, rk4(x, coefs, pA))
        r, psi, thm, t = (kins[i, :] for i in range(4))
        coms.append(ca.repmat(hand, 1, samples + 1)
                    + ca.repmat(r, 2, 1) * ca.vertcat(ca.cos(X[0, :]), ca.sin(X[0, :])))
        thbs.append(body_angle(side, X[0, :], psi, thm))  # section 3
        k = _side_terms(side, s_end, pA, pB, win)
        x, hand = switch_state(side, X[:, -1], hand, k["r"], k["rd"], k["r_o"],
                               k["psi"] + k["psi_o"], k["thm"])  # (9)-(12)
        xs.append(X)
        feet.append(hand)
        ts.append(t)
    return ca.Function(f"transition_rk4_{samples}x{substeps}", [x_in, hand_in, pA, pB, win],
                       [ca.horzcat(*xs), ca.horzcat(*coms), ca.horzcat(*thbs), x,
                        ca.horzcat(*feet), ca.horzcat(*ts)],
                       ["x", "hand", "pA", "pB", "win"], ["X", "com", "thb", "x2", "feet", "t"])


@cache
def _motor_speed_function() -> ca.Function:
    """(sigma, wA, wB, m, drive) -> motor-shaft speeds (rad/s) at phase sigma of a whole
    transition of m strides (sigma in [0, m]), by AD with d/dt = (1/tp) d/dsigma."""
    sigma, m = ca.SX.sym("sigma"), ca.SX.sym("m")
    wA, wB, drive = ca.SX.sym("wA", 4), ca.SX.sym("wB", 4), ca.SX.sym("drive", 3)
    phi = ca.vertcat(*phase_motor_angles(sigma, sigma / m, wA, wB, drive[0], drive[1],
                                         drive[2]))
    tp = blended_gait(sigma / m, wA, wB)["tp"]
    return ca.Function("transition_motor_speeds", [sigma, wA, wB, m, drive],
                       [ca.jacobian(phi, sigma) / tp])


def transition_motor_speeds(gA: Gait | FreeFormGait, gB: Gait | FreeFormGait,
                            robot: RobotParams, strides: int = 1,
                            n: int = 201) -> dict[str, float]:
    """Peak motor-shaft speeds (rad/s) over a transition of ``strides`` strides from gA to gB.

    The speeds (d phi / dt by AD) are sampled at n phases per stride; returns the largest
    magnitude of the arm motors (``"arm"``) and of the sprawl motor (``"sprawl"``). Cached
    per (gaits, drive, strides, n): the steering asks for the same ones again and again.
    When either gait is free-form the transition is the free-form family's blend
    (:func:`gaitopt.model.freeform_transition.transition_motor_speeds`).
    """
    if is_freeform_pair(gA, gB):
        return fft.transition_motor_speeds(gA, gB, robot, strides, n)
    return dict(_peak_speeds(gA, gB, robot.home_sprawl, robot.N, robot.Ns, int(strides), int(n)))


@lru_cache(maxsize=4096)
def _peak_speeds(gA: Gait, gB: Gait, home: float, N: float, Ns: float, strides: int,
                 n: int) -> tuple[tuple[str, float], ...]:
    k = n * strides
    sig = np.linspace(0.0, float(strides), k)
    w = np.abs(np.array(_mapped_speeds(k)(sig[None, :], _gait_vector(gA), _gait_vector(gB),
                                          strides, [home, N, Ns])))
    return (("arm", float(w[:2].max())), ("sprawl", float(w[2].max())))


@cache
def _mapped_speeds(k: int) -> ca.Function:
    return _motor_speed_function().map(k)


_LIMITS = (("arm", "arm_motor_speed_max"), ("sprawl", "sprawl_motor_speed_max"))


def is_freeform_pair(gA: Gait | FreeFormGait, gB: Gait | FreeFormGait) -> bool:
    """True when a transition from gA to gB goes through the free-form family (either gait
    is free-form); two sinusoids keep the sinusoidal transition of this module."""
    return isinstance(gA, FreeFormGait) or isinstance(gB, FreeFormGait)


def gait_peak_speeds(gait: Gait | FreeFormGait, robot: RobotParams) -> dict[str, float]:
    """Peak motor-shaft speeds (rad/s, ``"arm"``, ``"sprawl"``) of one gait's strides (eq. 15)."""
    if isinstance(gait, FreeFormGait):
        return gait.peak_motor_speeds(robot.N, robot.Ns)
    return peak_motor_speeds(gait.Am, gait.tp, robot.N, robot.Ns)


def transition_length(gA: Gait | FreeFormGait, gB: Gait | FreeFormGait,
                      robot: RobotParams) -> int | None:
    """The fewest strides (1..MAX_TRANSITION_STRIDES) of a transition from gA to gB within
    the robot's motor speed limits, or None when even the longest exceeds them."""
    for m in range(1, MAX_TRANSITION_STRIDES + 1):
        if not _over_limits(transition_motor_speeds(gA, gB, robot, m), robot):
            return m
    return None


def resolve_schedule(schedule: Schedule, robot: RobotParams) -> Schedule:
    """Check a schedule against the robot and give every transition its number of strides.

    Every leg's gait must keep the arm geometry valid (:meth:`Gait.check_geometry`) and its
    peak motor speeds (eq. 15) within the robot file's limits, and so must every transition
    (speeds sampled along it); a transition without ``transition_strides`` gets the fewest
    strides that stay within the limits.

    Returns
    -------
    Schedule
        The schedule with every needed ``transition_strides`` set.

    Raises
    ------
    InputError
        Naming the leg (1-based) and the limit.
    """
    legs = list(schedule.legs)
    # the leg is named when there are several: a one-gait schedule reads as that gait's export
    for i, leg in enumerate(legs):
        which = f"leg {i + 1}: " if len(legs) > 1 else ""
        try:
            leg.gait.check_geometry(robot)
        except InputError as exc:
            raise InputError(f"{which}{exc}") from None
        peaks = gait_peak_speeds(leg.gait, robot)  # (15)
        over = _over_limits(peaks, robot)
        if over:
            raise InputError(f"{which}the gait {over}")
        if not schedule.needs_transition(i):
            continue
        prev = legs[i - 1].gait
        m = leg.transition_strides
        if m is None:
            m = transition_length(prev, leg.gait, robot)
            if m is None:
                over = _over_limits(transition_motor_speeds(prev, leg.gait, robot,
                                                            MAX_TRANSITION_STRIDES), robot)
                raise InputError(f"leg {i + 1}: even a transition of {MAX_TRANSITION_STRIDES} "
                                 f"strides from leg {i} {over}")
            legs[i] = Leg(leg.gait, leg.strides, m)
        else:
            over = _over_limits(transition_motor_speeds(prev, leg.gait, robot, m), robot)
            if over:
                raise InputError(f"leg {i + 1}: the transition of {m} stride(s) from leg {i} "
                                 f"{over} (more transition_strides spread it out)")
    return Schedule(tuple(legs))


def _over_limits(peaks: dict[str, float], robot: RobotParams) -> str:
    """'' within the limits, else what is exceeded ('needs N rpm at the ... motor, above ...',
    or for a free-form transition whose crank would turn backwards 'reverses an arm motor')."""
    if peaks.get("arm_min", 1.0) <= 0:
        return (f"reverses an arm motor (its speed falls to {peaks['arm_min'] * _RPM:.0f} rpm; "
                "a crank turns forward only)")
    for name, key in _LIMITS:
        lim = getattr(robot, key)
        if peaks[name] > lim * (1 + 1e-9):
            return (f"needs {peaks[name] * _RPM:.0f} rpm at the {name} motor, above "
                    f"limits.{key}_rpm = {lim * _RPM:.0f} rpm of {robot.source}")
    return ""


def schedule_motor_angles(schedule: Schedule, robot: RobotParams, s: np.ndarray) -> np.ndarray:
    """Motor-shaft angles (phi_L, phi_R, phi_S), rad, of a schedule at gait times s (s).

    Gait time 0 is the start of the first stride; before it (s < 0, the export's ramp) the
    first gait continues backwards; after the last stride its gait continues. Each stride
    is evaluated in its phase (:func:`phase_motor_angles`), so transitions are included and
    the arm motor angle accumulates 2 pi N per stride.

    Returns
    -------
    ndarray, shape (3, len(s))
    """
    s = np.asarray(s, dtype=float)
    strides = schedule.strides()
    starts = stride_starts(strides)
    k = np.clip(np.searchsorted(starts, s, side="right") - 1, 0, len(strides) - 1)
    out = np.empty((3, s.size))
    drive = (robot.home_sprawl, robot.N, robot.Ns)
    for j in np.unique(k):
        sel = k == j
        st = strides[j]
        sigma = phase_of_time(s[sel] - starts[j], st)
        u0, du = st.window
        u = np.clip(u0 + du * sigma, 0.0, 1.0)
        if is_freeform_pair(st.start, st.end):  # the free-form family's profiles (eq. 15)
            out[:, sel] = fft.numeric_blended_motor_angles(
                j + sigma, u, fft.profile_vector(st.start), fft.profile_vector(st.end), *drive)
            continue
        out[:, sel] = np.vstack(phase_motor_angles(j + sigma, u, _gait_vector(st.start),
                                                   _gait_vector(st.end), *drive, f=_NP))
    return out


def stride_starts(strides: list[Stride]) -> np.ndarray:
    """Gait times (s) of the starts of the strides, and of the end of the last one."""
    return np.concatenate([[0.0], np.cumsum([st.duration for st in strides])])


def switch_times(schedule: Schedule) -> np.ndarray:
    """Gait times (s) of every hand switch of a schedule: two per stride (sigma = 1/2, 1)."""
    strides = schedule.strides()
    starts = stride_starts(strides)
    out = []
    for j, st in enumerate(strides):
        u0, du = st.window
        out += [starts[j] + stride_time(0.5, st.start.tp, st.end.tp, u0, du), starts[j + 1]]
    return np.array(out)


def stride_parameters(stride: Stride, robot: RobotParams) -> tuple[np.ndarray, np.ndarray,
                                                                     np.ndarray]:
    """(pA, pB, win) of a stride between sinusoidal gaits: their parameter vectors and its
    blend window (a free-form stride: :func:`gaitopt.sim.freeform.freeform_params`)."""
    if not (isinstance(stride.start, Gait) and isinstance(stride.end, Gait)):
        raise TypeError("stride_parameters takes a stride of sinusoidal gaits")
    return (param_vector(stride.start, robot), param_vector(stride.end, robot),
            np.array(stride.window))


__all__ = ["blended_gait", "gait_peak_speeds", "is_freeform_pair", "phase_motion",
           "phase_motor_angles", "phase_of_time", "phase_rk4", "phase_sprawl",
           "resolve_schedule", "schedule_motor_angles", "stride_parameters", "stride_starts",
           "stride_time", "switch_times", "transition_length", "transition_motor_speeds",
           "transition_stride"]
