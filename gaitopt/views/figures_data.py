"""The numbers behind the paper's model figures (Ko et al. 2016, Figs. 3, 4, 5, 8, 9, 10).

Every figure has a ``figN_data`` function that runs the simulations and returns the numbers
behind it (a dict of numpy arrays, SI units); :mod:`gaitopt.views.figures` draws them.
Settings follow the spec (model.md section 8). ``quick=True`` (or the environment variable
``GAITOPT_QUICK=1``) shrinks the grids for CI. No matplotlib here.

Definitions used by the figures:

* *steady velocity*: :attr:`gaitopt.SimResult.velocity`, the foothold displacement after the
  first stride divided by its duration, m/s; the *speed* is its magnitude.
* *lateral swing*: peak-to-peak COM x over the last stride, m (:func:`lateral_swing`).
* *settled*: the last two stride velocities differ by less than ``SETTLED_TOL`` (m/s); points
  that are not settled within the simulated steps are drawn with open markers.
"""

from __future__ import annotations

import math
import os
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams, load_robot
from gaitopt.sim.results import SimResult
from gaitopt.sim.sinusoid import simulate

NAMES = ("fig3", "fig4", "fig5", "fig8", "fig9", "fig10")
QUICK_ENV = "GAITOPT_QUICK"
SETTLED_TOL = 0.005  # m/s
#: Fig. 4's (Om deg, tp s) cases and Fig. 5's (Am deg, Om deg) lines: Om - Am >= -5 deg,
#: the robot's minimum sprawl.
FIG4_CASES = ((-5.0, 1.0), (-5.0, 2.0), (5.0, 1.0), (5.0, 2.0))
FIG5_COMBOS = ((0.0, -5.0), (0.0, 5.0), (0.0, 15.0), (10.0, 5.0), (10.0, 15.0), (20.0, 15.0))
FIG5_TPS = (1.0, 1.5, 2.0)
FIG10_TP = 2.0  # s; the spec does not give Fig. 10's period


def quick_mode(quick: bool | None = None) -> bool:
    """``quick`` if given, else True when the environment sets ``GAITOPT_QUICK=1``."""
    return bool(quick) if quick is not None else os.environ.get(QUICK_ENV, "") == "1"


def lateral_swing(res: SimResult) -> float:
    """Peak-to-peak COM x over the last whole stride, m (NaN for a failed or short run)."""
    per_step = len(res.t) // max(res.steps, 1)
    if not res.success or res.steps < 2:
        return math.nan
    return float(np.ptp(res.com[(res.steps - 2) * per_step:, 0]))


def is_settled(res: SimResult, tol: float = SETTLED_TOL) -> bool:
    """True when the last two stride velocities differ by less than ``tol`` m/s."""
    sv = res.stride_velocity
    return bool(res.success and len(sv) >= 2 and np.hypot(*(sv[-1] - sv[-2])) < tol)


def step_velocity(res: SimResult) -> np.ndarray:
    """Foothold displacement of each step divided by tp/2, m/s, shape (steps, 2)."""
    return np.diff(res.footholds, axis=0) / (res.gait.tp / 2)


def _gait(Am: float, Om: float, tp: float) -> Gait:
    return Gait.from_degrees(Am=Am, Om=Om, phim=180.0, tp=tp)


def _check_steps(steps: int, minimum: int, what: str) -> None:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < minimum:
        raise InputError(f"steps must be an integer >= {minimum} for {what}, got {steps!r}")


def _robot(robot: RobotParams | None) -> RobotParams:
    return load_robot() if robot is None else robot


def fig3_data(robot: RobotParams | None = None, scales: np.ndarray | None = None,
              steps: int = 8, quick: bool | None = None) -> dict[str, Any]:
    """Climbing speed and lateral swing versus F and C (Om -5 deg, Am 0, tp 1 s, upright).

    Parameters
    ----------
    robot : RobotParams, optional
        Robot whose fitted F (N) and C (N s/m) are scaled; default the paper's.
    scales : array_like, optional
        Multiples of the fitted values; default 0.25..4 (quick: 0.5, 1, 2, 4).
    steps : int
        Stance phases per simulation (>= 4).
    quick : bool, optional
        Smaller default grid; default from ``GAITOPT_QUICK``.

    Returns
    -------
    dict
        ``scales``; ``F_N`` (N) and ``C_Nsm`` (N s/m), the scaled fitted values; for each mode
        ``"F"`` (F scaled, C fitted), ``"C"`` (C scaled, F fitted) and ``"FC"`` (both scaled) a
        dict with ``speed`` (m/s), ``vy`` (m/s), ``swing`` (m) and ``settled`` (bool) arrays.
    """
    rob = _robot(robot)
    _check_steps(steps, 4, "fig3")
    if scales is None:
        scales = np.array([0.5, 1, 2, 4]) if quick_mode(quick) else np.geomspace(0.25, 4, 17)
    scales = np.asarray(scales, dtype=float)
    gait = _gait(0, -5, 1.0)
    out: dict[str, Any] = {"scales": scales, "F_N": rob.F * scales, "C_Nsm": rob.C * scales,
                           "gait": gait, "steps": steps}
    for mode in ("F", "C", "FC"):
        rows = []
        for s in scales:
            changes = {k: getattr(rob, k) * s for k in ("F", "C") if k in mode}
            res = simulate(gait, rob.replace(**changes), steps=steps)
            rows.append((res.speed, res.velocity[1], lateral_swing(res), is_settled(res)))
        speed, vy, swing, settled = (np.array(c) for c in zip(*rows))
        out[mode] = {"speed": speed, "vy": vy, "swing": swing, "settled": settled.astype(bool)}
    return out


def fig4_data(robot: RobotParams | None = None, theta_b0_deg: np.ndarray | None = None,
              cases: tuple[tuple[float, float], ...] = FIG4_CASES, steps: int = 8,
              quick: bool | None = None) -> dict[str, Any]:
    """Step and stride velocities from initial body orientations theta_b(0), Am = 0.

    Parameters
    ----------
    robot : RobotParams, optional
        Robot; default the paper's.
    theta_b0_deg : array_like, optional
        Initial body orientations, deg; default -40..40 every 10 (quick: every 20).
    cases : sequence of (Om deg, tp s)
        Gaits to study.
    steps : int
        Stance phases (>= 6, so that a third stride exists).
    quick : bool, optional
        Smaller default grid; default from ``GAITOPT_QUICK``.

    Returns
    -------
    dict
        ``theta_b0_deg``, ``cases``; ``step_velocity`` and ``stride_velocity``: dicts from a
        case to arrays (n_theta, steps, 2) and (n_theta, steps // 2, 2), m/s.
    """
    rob = _robot(robot)
    _check_steps(steps, 6, "fig4 (three strides)")
    if theta_b0_deg is None:
        theta_b0_deg = np.arange(-40, 41, 20 if quick_mode(quick) else 10)
    th = np.asarray(theta_b0_deg, dtype=float)
    out: dict[str, Any] = {"theta_b0_deg": th, "cases": tuple(cases), "steps": steps,
                           "step_velocity": {}, "stride_velocity": {}}
    for Om, tp in cases:
        runs = [simulate(_gait(0, Om, tp), rob, steps=steps, theta_b0=math.radians(t)) for t in th]
        nan = np.full((steps, 2), np.nan)
        out["step_velocity"][(Om, tp)] = np.array(
            [step_velocity(r) if r.success else nan for r in runs])
        out["stride_velocity"][(Om, tp)] = np.array(
            [r.stride_velocity if r.success else nan[:steps // 2] for r in runs])
    return out


def fig5_data(robot: RobotParams | None = None, scales: np.ndarray | None = None,
              tps: tuple[float, ...] = FIG5_TPS,
              combos: tuple[tuple[float, float], ...] = FIG5_COMBOS, steps: int = 8,
              quick: bool | None = None) -> dict[str, Any]:
    """Steady COM velocity over resistant force (F & C scaled together), tp, Am and Om.

    Parameters
    ----------
    robot : RobotParams, optional
        Robot whose fitted F and C are scaled; default the paper's.
    scales : array_like, optional
        Multiples of the fitted (F, C); default 0.5..4 (quick: 0.5, 1, 2, 4).
    tps : sequence of float
        Periods, s.
    combos : sequence of (Am deg, Om deg)
        Sprawl amplitude and offset pairs.
    steps : int
        Stance phases (>= 4).
    quick : bool, optional
        Smaller default grid; default from ``GAITOPT_QUICK``.

    Returns
    -------
    dict
        ``scales``, ``tps``, ``combos``; ``velocity`` (n_tp, n_combo, n_scale, 2), m/s (NaN
        where the simulation failed); ``settled`` (n_tp, n_combo, n_scale) bool.
    """
    rob = _robot(robot)
    _check_steps(steps, 4, "fig5")
    if scales is None:
        scales = np.array([0.5, 1, 2, 4]) if quick_mode(quick) else np.geomspace(0.5, 4, 10)
    scales = np.asarray(scales, dtype=float)
    vel = np.full((len(tps), len(combos), len(scales), 2), np.nan)
    settled = np.zeros(vel.shape[:3], dtype=bool)
    robots = [rob.replace(F=rob.F * s, C=rob.C * s) for s in scales]
    for i, tp in enumerate(tps):
        for j, (Am, Om) in enumerate(combos):
            for k, r in enumerate(robots):
                res = simulate(_gait(Am, Om, tp), r, steps=steps)
                vel[i, j, k], settled[i, j, k] = res.velocity, is_settled(res)
    return {"scales": scales, "tps": tuple(tps), "combos": tuple(combos), "velocity": vel,
            "settled": settled, "steps": steps, "F": rob.F, "C": rob.C}


def trajectory_data(name: str, robot: RobotParams | None = None,
                    steps: int = 8) -> dict[str, Any]:
    """The three 8-step climbs of Fig. 8, 9 or 10.

    Parameters
    ----------
    name : {"fig8", "fig9", "fig10"}
        Fig. 8: tp 2 s, Am 0, Om -5/0/+5 deg; Fig. 9: Om -5 deg, Am 0, tp 2/1.5/1 s;
        Fig. 10: (Om, Am) = (5, 10), (10, 15), (15, 20) deg at tp = 2 s (not given by the spec).
    robot : RobotParams, optional
        Robot; default the paper's.
    steps : int
        Stance phases (>= 4).

    Returns
    -------
    dict
        ``title`` and ``runs``: a list of (panel label, SimResult).
    """
    rob = _robot(robot)
    _check_steps(steps, 4, name)
    if name == "fig8":
        cases = [(f"Om = {Om:g}°", _gait(0, Om, 2.0)) for Om in (-5, 0, 5)]
        title = f"Fig. 8: tp = 2 s, Am = 0, φm = 180°, {steps} steps"
    elif name == "fig9":
        cases = [(f"tp = {tp:g} s", _gait(0, -5, tp)) for tp in (2.0, 1.5, 1.0)]
        title = f"Fig. 9: Om = −5°, Am = 0, φm = 180°, {steps} steps"
    elif name == "fig10":
        cases = [(f"Om = {Om:g}°, Am = {Am:g}°", _gait(Am, Om, FIG10_TP))
                 for Om, Am in ((5, 10), (10, 15), (15, 20))]
        title = (f"Fig. 10: lateral climbing, Om − Am = −5°, φm = 180°, {steps} steps; "
                 f"tp = {FIG10_TP:g} s (assumed: the spec gives no period)")
    else:
        raise InputError(f"trajectory figure name must be fig8, fig9 or fig10, got {name!r}")
    return {"title": title, "runs": [(lab, simulate(g, rob, steps=steps)) for lab, g in cases]}


def figure_data(name: str, robot: RobotParams | None = None, steps: int = 8,
                quick: bool | None = None) -> dict[str, Any]:
    """The data of figure ``name`` (one of :data:`NAMES`)."""
    if name == "fig3":
        return fig3_data(robot, steps=steps, quick=quick)
    if name == "fig4":
        return fig4_data(robot, steps=steps, quick=quick)
    if name == "fig5":
        return fig5_data(robot, steps=steps, quick=quick)
    if name in ("fig8", "fig9", "fig10"):
        return trajectory_data(name, robot, steps=steps)
    raise InputError(f"figure name must be one of {', '.join(NAMES)}, got {name!r}")
