"""What the explorer shows of one gait: the climb, its velocity, stability and hardware needs.

:func:`gait_view` computes, for one :class:`~gaitopt.explore.fields.Settings`:

* the climb of ``gaitopt simulate`` (:func:`gaitopt.simulate`, from rest, left hand at the
  origin): the COM path, the footholds and the body at a few instants, drawn as
  :func:`gaitopt.views.plotting.plot_climb` draws them (the body rectangle of
  :func:`gaitopt.model.body_pose`, the attached arm solid, the swinging one dashed), and the
  steady velocity, speed and heading;
* the Floquet multipliers of the periodic orbit: the left-stance state at the start of a
  stride, taken from a 20-step run and refined by Newton's method on x = P(x) with the stride
  map P and its Jacobian (:func:`gaitopt.optim.shooting.stride_map`: the simulation's own RK4),
  the multipliers being the eigenvalues of dP/dx there (the gait is stable when all
  abs(lambda) < 1);
* the hardware check of ``gaitopt export`` (:func:`gaitopt.sim.feasibility.check_gait`:
  peak motor voltage and current on the steady stride, the claw engagement per grab, the
  claw closing time), the robot file's ``[limits]`` (sprawl range, tp range, motor speeds,
  :meth:`gaitopt.Gait.check_limits`) and the validated range, as readout rows that say
  whether each limit holds;
* the motor profiles over the steady stride: motor-shaft angles (eq. 15: the arm motors
  turn on at phi_L = phi_R = N omega s from the stride's start s = 0; the sprawl motor
  phi_S = Ns (theta_m - theta_m_home) from home), voltage and current
  (:func:`gaitopt.sim.feasibility.steady_effort`).

Everything is plain numbers (numpy arrays, floats, text): the page only draws it.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from typing import Any, cast

import numpy as np

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.explore.fields import Settings
from gaitopt.optim.shooting import stride_map
from gaitopt.sim.feasibility import CHECK_STEPS, check_gait, steady_effort

#: Instants (spread over the run) at which the body is drawn, as ``plot_climb`` does.
BODIES = 4
#: Newton iterations on the periodic orbit, and the residual (rad, rad/s) accepted.
NEWTON_ITERATIONS = 8
ORBIT_TOLERANCE = 1e-9
#: Shooting nodes of the stride map (any divisor of the 40 RK4 steps gives the same map).
NODES = 4
RPM = 60 / (2 * math.pi)


@dataclass
class Limit:
    """One row of the hardware readout.

    Attributes
    ----------
    name : str
        What is checked, e.g. ``"voltage L"``.
    value : str
        The gait's value with its unit.
    bound : str
        The limit with its unit and where it comes from.
    ok : bool
        The limit holds (False: shown in red, or amber for a warning).
    warning : bool
        Not a limit but a warning (the validated range): the gait may still be exported.
    source : str
        The robot-file keys the limit comes from.
    """

    name: str
    value: str
    bound: str
    ok: bool
    warning: bool = False
    source: str = ""


@dataclass
class GaitView:
    """Everything the page shows of one gait (SI units unless a name says otherwise).

    Attributes
    ----------
    settings : Settings
        The explorer's inputs.
    ok : bool
        The simulation ran; when False only ``message`` is meaningful.
    message : str
        What was simulated, or why it failed (one line).
    com : ndarray, shape (n, 2)
        COM path, m.
    footholds : ndarray, shape (steps + 1, 2)
        Footholds, m (even rows left hand, odd rows right hand).
    bodies : list of dict
        Per drawn instant: ``corners`` (4, 2) of the body, ``shoulders`` and ``hands``
        (2, 2; left, right), ``attached`` (+1 left, -1 right), m.
    velocity : ndarray, shape (2,)
        Steady velocity of the simulation (as ``gaitopt simulate``), m/s.
    speed, heading_deg : float
        Its magnitude (m/s) and direction (deg, 90 = up, 0 = right).
    floquet : ndarray of complex, shape (2,)
        Floquet multipliers of the periodic orbit (NaN when no orbit was found).
    orbit : ndarray, shape (2,)
        The orbit's left-stance state at the start of a stride (theta rad, theta_dot rad/s;
        NaN when none was found).
    orbit_message : str
        How the orbit was found, or why not.
    limits : list of Limit
        The hardware readout.
    profile : dict of ndarray
        Over the steady stride: ``t`` (s from its start), ``phi_L``, ``phi_R`` (arm
        motor-shaft angles turned since the stride's start, rad), ``phi_S`` (sprawl
        motor-shaft angle from home, rad), ``V_L``, ``V_R``, ``V_S`` (V), ``i_L``, ``i_R``,
        ``i_S`` (A).
    """

    settings: Settings
    ok: bool
    message: str
    com: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    footholds: np.ndarray = field(default_factory=lambda: np.zeros((0, 2)))
    bodies: list[dict[str, Any]] = field(default_factory=list)
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    speed: float = math.nan
    heading_deg: float = math.nan
    floquet: np.ndarray = field(default_factory=lambda: np.full(2, np.nan + 0j))
    orbit: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    orbit_message: str = ""
    limits: list[Limit] = field(default_factory=list)
    profile: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def stable(self) -> bool:
        """All Floquet multipliers inside the unit circle."""
        return bool(np.all(np.abs(self.floquet) < 1))

    @property
    def violations(self) -> list[str]:
        """Names of the readout rows whose limit does not hold (warnings left out)."""
        return [lim.name for lim in self.limits if not lim.ok and not lim.warning]

    @property
    def warnings(self) -> list[str]:
        """Names of the warning rows that are raised (a slipping grab, the validated range)."""
        return [lim.name for lim in self.limits if not lim.ok and lim.warning]


@cache
def _stride_map() -> Any:
    """The stride map of :data:`NODES` nodes, expanded to SX (twice as fast to evaluate)."""
    return stride_map(NODES).expand()


def periodic_orbit(gait: Gait, robot: RobotParams,
                   x_guess: np.ndarray) -> tuple[np.ndarray, np.ndarray, float]:
    """The periodic orbit's left-stance state at t = 0 and its Floquet multipliers.

    Newton's method on x - P(x) = 0, P the stride map (the simulation's RK4), from
    ``x_guess`` (theta rad, theta_dot rad/s), e.g. the state of a forward simulation at the
    start of a late stride.

    Returns
    -------
    x0 : ndarray, shape (2,)
        The fixed point (rad, rad/s).
    multipliers : ndarray of complex, shape (2,)
        Eigenvalues of dP/dx at ``x0``.
    residual : float
        max abs(P(x0) - x0) (rad, rad/s); NaN when the map was not finite.
    """
    P = _stride_map()
    w = np.array([gait.Am, gait.Om, gait.phim, gait.tp])
    phys = model.phys_vector(robot)
    x = np.asarray(x_guess, float).copy()
    J = np.eye(2)
    residual = math.nan
    for _ in range(NEWTON_ITERATIONS):
        x1, J, _ = (np.array(a) for a in P(x, w, phys))
        x1 = x1.ravel()
        r = x1 - x
        residual = float(np.max(np.abs(r)))
        if not np.isfinite(residual):
            return x, np.full(2, np.nan + 0j), math.nan
        if residual < ORBIT_TOLERANCE:
            break
        try:
            x = x + np.linalg.solve(np.eye(2) - J, r)  # (I - J) dx = P(x) - x
        except np.linalg.LinAlgError:
            break
    else:
        x1, J, _ = (np.array(a) for a in P(x, w, phys))
        residual = float(np.max(np.abs(x1.ravel() - x)))
    return x, np.linalg.eigvals(J), residual


def draw_bodies(result: Any, count: int = BODIES) -> list[dict[str, Any]]:
    """The body and arms at ``count`` instants spread over a simulated run (as plot_climb)."""
    if count <= 0 or len(result.t) == 0:
        return []
    idx = np.unique(np.linspace(0, len(result.t) - 1, count).round().astype(int))
    k = model.kinematics()(t=result.t[idx][None, :], p=model.param_vector(result.gait,
                                                                          result.robot))
    arms = {n: np.array(k[n]).ravel() for n in ("uL", "uR", "thm")}
    out = []
    for j, i in enumerate(idx):
        pose = model.body_pose(result.robot, result.com[i], float(result.theta_b[i]),
                               float(arms["uL"][j]), float(arms["uR"][j]),
                               float(arms["thm"][j]))
        out.append({"corners": np.asarray(pose["corners"]),
                    "shoulders": np.asarray(pose["shoulders"]),
                    "hands": np.asarray(pose["hands"]), "attached": int(result.hand[i])})
    return out


def motor_profile(gait: Gait, robot: RobotParams) -> tuple[dict[str, np.ndarray], Any]:
    """Motor angles, voltage and current over the steady stride, and the checking run.

    Returns
    -------
    profile : dict of ndarray
        See :attr:`GaitView.profile` (empty when the checking run failed).
    run : SimResult
        The 20-step checking run (:func:`gaitopt.sim.feasibility.steady_effort`).
    """
    run, V, i = steady_effort(gait, robot)
    if not run.success or V.shape[1] == 0:
        return {}, run
    n = V.shape[1]
    t = run.t[-n:]
    s = t - t[0]
    q = model.unpack(model.param_vector(gait, robot))
    phi_arm, thm = model.motor_angles(t, q, robot.home_sprawl, robot.N)  # (15), (13)
    phi_arm, thm = np.asarray(phi_arm, float).ravel(), np.asarray(thm, float).ravel()
    phi_arm = phi_arm - phi_arm[0]  # the arms turn on: from the stride's start
    profile = {"t": s, "phi_L": phi_arm, "phi_R": phi_arm.copy(),
               "phi_S": robot.Ns * (thm - robot.home_sprawl)}
    for j, m in enumerate(MOTORS):
        profile[f"V_{m}"] = V[j]
        profile[f"i_{m}"] = i[j]
    return profile, run


def hardware_rows(gait: Gait, robot: RobotParams) -> list[Limit]:
    """The readout of :func:`gaitopt.sim.feasibility.check_gait` and the ``[limits]``."""
    rows: list[Limit] = []
    check = check_gait(gait, robot)
    if not check.success:
        return [Limit("hardware check", "failed", check.message, False)]
    vlim = robot.voltage_margin * robot.voltage_max
    tol = 1 + 1e-4  # as check_gait: a gait the optimiser put on a limit is on it
    for m in MOTORS:
        v = check.peak_voltage_V[m]
        rows.append(Limit(f"voltage {m}", f"{v:.2f} V", f"≤ {vlim:.2f} V", v <= vlim * tol,
                          source="limits.voltage_margin × motor.voltage_max"))
    for m in MOTORS:
        a = check.peak_current_A[m]
        rows.append(Limit(f"current {m}", f"{a:.2f} A", f"≤ {robot.current_peak_max:g} A",
                          a <= robot.current_peak_max * tol, source="motor.current_peak_max"))
    for m in MOTORS:
        a = check.rms_current_A[m]
        rows.append(Limit(f"RMS current {m}", f"{a:.2f} A", f"≤ {robot.current_rms_max:g} A",
                          a <= robot.current_rms_max * tol, source="motor.current_rms_max"))
    lim = robot.claw_catch_speed
    for g in check.grabs:  # a slipping grab is a warning; losing the headway is a violation
        rows.append(Limit(f"claw, {g['hand']} grab",
                          f"hook {g['hook_speed']:+.3f} m/s, slides {1e3 * g['slip_m']:.0f} mm",
                          f"holds ≤ {lim:g} m/s", g["slip_m"] <= 0, warning=True,
                          source="claw.catch_speed, claw.slip_time_s"))
    kept = check.headway_kept
    rows.append(Limit("climb kept with slips", f"{100 * kept:.0f} %",
                      f"≥ {100 * robot.claw_min_headway:.0f} %",
                      kept >= robot.claw_min_headway - 1e-4, source="claw.min_headway"))
    need = robot.claw_close_time + robot.claw_overlap
    rows.append(Limit("claw closing", f"tp/2 = {gait.tp / 2:.3f} s", f"≥ {need:.3f} s",
                      gait.tp / 2 >= need * (1 - 1e-12) - 1e-12,
                      source="claw.close_time_s + controller.claw_overlap_s"))
    pk = model.peak_motor_speeds(gait.Am, gait.tp, robot.N, robot.Ns)
    for name, key, limit in (("arm motor speed", "arm", robot.arm_motor_speed_max),
                             ("sprawl motor speed", "sprawl", robot.sprawl_motor_speed_max)):
        rows.append(Limit(name, f"{float(pk[key]) * RPM:.0f} rpm", f"≤ {limit * RPM:.0f} rpm",
                          float(pk[key]) <= limit * tol,
                          source=f"limits.{key}_motor_speed_max_rpm"))
    lo, hi = math.degrees(gait.Om - gait.Am), math.degrees(gait.Om + gait.Am)
    smin, smax = math.degrees(robot.sprawl_min), math.degrees(robot.sprawl_max)
    rows.append(Limit("sprawl range", f"{lo:.1f}..{hi:.1f} deg", f"{smin:g}..{smax:g} deg",
                      smin - 1e-6 <= lo and hi <= smax + 1e-6,  # as Gait.check_limits
                      source="limits.sprawl_min_deg, limits.sprawl_max_deg"))
    rows.append(Limit("period", f"{gait.tp:.3f} s", f"{robot.tp_min:g}..{robot.tp_max:g} s",
                      robot.tp_min - 1e-9 <= gait.tp <= robot.tp_max + 1e-9,
                      source="limits.tp_min, limits.tp_max"))
    outside = gait.outside_validated(robot)
    names = [w.split()[0] for w in outside]
    (t0, t1), (a0, a1), (o0, o1) = (robot.validated_tp, robot.validated_Am, robot.validated_Om)
    rows.append(Limit("validated range", f"outside: {', '.join(names)}" if outside else "inside",
                      f"tp {t0:g}..{t1:g} s, Am {math.degrees(a0):g}..{math.degrees(a1):g}°, "
                      f"Om {math.degrees(o0):g}..{math.degrees(o1):g}°", not outside,
                      warning=True, source="[validated]: " + "; ".join(outside)))
    return rows


def gait_view(settings: Settings, base: RobotParams) -> GaitView:
    """Simulate, check and describe one gait (see the module docstring).

    Parameters
    ----------
    settings : Settings
        The gait, F, C, theta_b(0) and step count.
    base : RobotParams
        The robot (its F and C are replaced by the settings').

    Returns
    -------
    GaitView
        ``ok`` False, with the reason in ``message``, when the gait cannot be simulated (a
        degenerate arm geometry, a diverged integration); never raises for such a gait.
    """
    from gaitopt import simulate as face_simulate  # the public face: the core may move

    simulate = cast(Callable[..., Any], face_simulate)
    robot = settings.robot(base)
    gait = settings.gait()
    try:
        res = simulate(gait, robot, steps=settings.steps,
                       theta_b0=math.radians(settings.theta_b0))
    except InputError as exc:
        return GaitView(settings, False, " ".join(str(exc).split()))
    if not res.success:
        return GaitView(settings, False, res.message)
    view = GaitView(settings, True, res.message, com=np.asarray(res.com),
                    footholds=np.asarray(res.footholds), bodies=draw_bodies(res),
                    velocity=np.asarray(res.velocity, float), speed=res.speed,
                    heading_deg=res.heading_deg)
    view.profile, run = motor_profile(gait, robot)
    if run.success:
        per = len(run.t) // CHECK_STEPS
        start = (CHECK_STEPS - 2) * per  # the last stride's left stance begins here
        guess = np.array([run.theta[start], run.theta_dot[start]])
        x0, mult, residual = periodic_orbit(gait, robot, guess)
        if np.isfinite(residual) and residual < 1e-6:
            view.floquet, view.orbit = mult, x0
            view.orbit_message = (f"periodic orbit at theta {math.degrees(x0[0]):.2f} deg, "
                                  f"residual {residual:.1e}")
        else:
            view.orbit_message = "no periodic orbit found near the 20-step run"
    else:
        view.orbit_message = f"the checking run failed: {run.message}"
    view.limits = hardware_rows(gait, robot)
    return view


__all__ = ["GaitView", "Limit", "draw_bodies", "gait_view", "hardware_rows", "motor_profile",
           "periodic_orbit"]
