"""The free-form gait NLP by name: its parameters, objective terms and constraint blocks.

The counterpart of :mod:`gaitopt.optim.terms` for the profile transcription
(:mod:`gaitopt.optim.profile_shooting`); the orbit, target and hardware blocks are the
sinusoidal NLP's own (:data:`gaitopt.optim.terms.BLOCKS`: motor voltage and current at
every RK4 step, RMS current, the claws' hook speed at each grab), evaluated on the
free-form motion through :class:`ProfileContext`. What differs:

* the kinematic limits hold at every phase, not on four numbers: the sprawl within the
  robot's range, the sprawl and arm motor speeds within their limits and the crank rate
  at least ``crank_rate_min`` times its mean (so it never reverses) are rows at
  :data:`GRID` equally spaced phases plus watched phases (NLP parameters: the start's
  extremes, and any later solve's that fell between the rows), with small margins inside
  the limits (:mod:`gaitopt.optim.profiles`), so that the limits hold at the true extremes,
  not only on the grid; the sinusoidal family has its exact rows instead
  (:data:`SINUSOID_BLOCKS`: Om -+ Am, Am omega);
* the arm motors' voltage and current at every sample for both arms (a varying crank rate
  loads the swinging arm's motor too);
* the objective terms: ``fastest`` (minus the speed along the heading, in units of
  :data:`gaitopt.optim.terms.V_REF`), ``energy`` (electrical energy per metre along the
  heading at the target speed, in units of :data:`E_REF`) and ``wall_force`` (the epigraph
  variable: the squared peak wall force over :data:`F_REF` squared), plus ``smooth``, a
  small penalty on the higher harmonics' curvature.

The electrical power of a motor, V i, counts only where it is positive (a motor driven by
its load wastes that power in its H-bridge) unless ``regen`` = 1; the NLP smooths the
max(P, 0) as (P + sqrt(P^2 + w^2)) / 2 with w = :data:`POWER_SMOOTH_W` (its largest error,
w / 2 at P = 0, is 0.05 W per motor, below a per cent of the stride's mean power): smooth,
convex, and exact away from zero, where softplus would bias every sample.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.model import freeform as ff
from gaitopt.optim import terms
from gaitopt.optim.limits import RPM
from gaitopt.optim.profile_shooting import F_REF, profile_rates
from gaitopt.optim.terms import INF, V_REF, Block

E_REF = 100.0  # J/m, scale of the energy term
POWER_SMOOTH_W = 0.5  # W, smoothing width of max(V i, 0) in the NLP
GRID = 128  # phases of the profile limits' rows
#: The watched phases: theta_m's lowest and highest, theta_m' highest and lowest, rho'
#: highest and lowest ...
WATCH = ("sprawl_min", "sprawl_max", "sprawl_rate_max", "sprawl_rate_min", "crank_rate_max",
         "crank_rate_min")
#: ... of each of the solves of one answer (the exchange keeps every phase it has watched)
WATCH_ROUNDS = 3
N_WATCH = len(WATCH) * WATCH_ROUNDS
#: Which watched phases each profile block's rows include (indices into WATCH).
_WATCHED_BY = {"sprawl_min": (0,), "sprawl_max": (1,), "sprawl_rate": (2, 3),
               "crank_rate_max": (4,), "crank_rate_min": (5,)}

PARAMS: dict[str, int] = {"direction": 2, "normal": 2, "speed": 1,
                          "phys": len(model.PHYS_NAMES), "w_fastest": 1, "w_energy": 1,
                          "w_wall_force": 1, "w_smooth": 1, "regen": 1, "crank_rate_min": 1,
                          "watch": N_WATCH}


def symbols(phys: ca.MX) -> dict[str, ca.MX]:
    """MX symbols of :data:`PARAMS` (``phys`` given: the transcription's) and their
    concatenation (``"all"``)."""
    par = {name: (phys if name == "phys" else ca.MX.sym(name, n)) for name, n in PARAMS.items()}
    par["all"] = ca.vertcat(*[par[k] for k in PARAMS])
    return par


def parameter_values(values: dict[str, Any]) -> np.ndarray:
    """The numeric parameter vector from a dict of the entries (order of :data:`PARAMS`)."""
    out = []
    for k, n in PARAMS.items():
        v = np.asarray(values[k], float).ravel()
        if v.size != n:
            raise ValueError(f"NLP parameter {k} needs {n} values, got {v.size}")
        out.append(v)
    return np.concatenate(out)


@dataclass
class ProfileContext(terms.Context):
    """The symbols of a free-form NLP (:class:`gaitopt.optim.terms.Context` with the
    free-form motion's effort, grabs and profile rows)."""

    def effort(self) -> dict[str, Any]:
        """Motor voltage (V), current (A) and the wall's force on the attached hand (N) at
        every RK4 step of the orbit: ``V``, ``i`` (3 x P), ``F`` (2 x P), ``V_arm``,
        ``i_arm`` (both arm motors at every sample), ``V_sprawl``, ``i_sprawl``."""
        if "effort" not in self._cache:
            tr, r = self.stride, self.robot
            sides = np.array(tr.point_sides).ravel()
            consts = (self.p, tr.shape, np.array([r.home_sprawl, r.N, r.Ns]),
                      model.motor_vector(r))
            Vs, Is, Fs = [], [], []
            for sd in (model.LEFT, model.RIGHT):
                cols = np.flatnonzero(sides == sd)
                a, b = int(cols[0]), int(cols[-1]) + 1
                out = ff.effort_and_force(sd, tr.harmonics).map(b - a)(
                    tr.points[:, a:b], tr.point_times[:, a:b], *consts)
                Vs.append(out[0])
                Is.append(out[1])
                Fs.append(out[4])
            V, i, F = ca.horzcat(*Vs), ca.horzcat(*Is), ca.horzcat(*Fs)
            self._cache["effort"] = {"V": V, "i": i, "F": F, "V_arm": ca.vec(V[0:2, :]),
                                     "i_arm": ca.vec(i[0:2, :]), "V_sprawl": V[2, :].T,
                                     "i_sprawl": i[2, :].T}
        return self._cache["effort"]

    def grabs(self) -> dict[str, Any]:
        """The grabbing hand at the two switches (free-form
        :func:`gaitopt.model.freeform.grab_velocity`)."""
        if "grab" not in self._cache:
            tr = self.stride
            v, rise, speed, hook, _ = ff.grab_velocity(tr.harmonics).map(2)(
                tr.switch_states, tr.switch_sides, tr.switch_times, self.p, tr.shape)
            self._cache["grab"] = {"v": v, "rise": rise, "speed": speed, "hook": hook}
        return self._cache["grab"]

    def profile_rows(self, which: str) -> dict[str, Any]:
        """theta_m (rad), d theta_m / d sigma and d rho_L / d sigma (rad per stride) at the
        :data:`GRID` phases and the watched phases of ``which`` (a key of the blocks'
        watch table: every round's phases of the quantities that block limits)."""
        key = f"profile_{which}"
        if key not in self._cache:
            tr = self.stride
            n = len(WATCH)
            slots = [r * n + q for r in range(WATCH_ROUNDS) for q in _WATCHED_BY[which]]
            watch = ca.vertcat(*[self.par["watch"][i] for i in slots])
            sig = ca.horzcat(ca.DM(np.arange(GRID) / GRID).T, watch.T)
            thm, dthm, drho = profile_rates(tr.harmonics).map(GRID + len(slots))(sig, tr.w)
            self._cache[key] = {"thm": thm, "dthm": dthm, "drho": drho}
        return self._cache[key]

    def energy(self) -> Any:
        """Electrical energy of the stride, J (module docstring): trapezoidal over each
        step's RK4 grid of the smoothed positive power (or all of it with ``regen``)."""
        e = self.effort()
        P = e["V"] * e["i"]
        w = POWER_SMOOTH_W
        pos = (P + ca.sqrt(P**2 + w**2)) / 2
        P = self.par["regen"] * P + (1 - self.par["regen"]) * pos
        total = ca.sum1(P)  # 1 x n: all three motors
        n = total.shape[1] // 2
        dt = self.gait["tp"] / (2 * (n - 1))
        return sum(dt * (ca.sum2(total[:, k * n:(k + 1) * n])
                         - (total[:, k * n] + total[:, (k + 1) * n - 1]) / 2) for k in (0, 1))

    def wall_force_sq(self) -> Any:
        """``|F|^2 / F_REF^2`` of the wall's force on the attached hand at every sample."""
        F = self.effort()["F"]
        return (F[0, :] ** 2 + F[1, :] ** 2) / F_REF**2

    def smoothness(self) -> Any:
        """sum_k (k - 1)^2 k^2 (a_k^2 + b_k^2 + c_k^2 + d_k^2), rad^2: zero for a sinusoid."""
        tr = self.stride
        k = tr.harmonics
        a, b, c, d = ff.split_shape(tr.w[2:], k)
        wk = ca.DM([(j * (j - 1)) ** 2 for j in range(1, k + 1)])
        return ca.dot(wk, a**2 + b**2 + c**2 + d**2)


TERMS: tuple[terms.Term, ...] = (
    terms.Term("fastest", "minus the speed along the heading, in units of V_REF",
               lambda c: -c.along / V_REF),
    terms.Term("energy", "electrical energy per metre along the heading at the target speed, "
               "in units of E_REF", lambda c: _ctx(c).energy()
               / (ca.fmax(c.par["speed"], 1e-3) * c.gait["tp"]) / E_REF),
    terms.Term("wall_force", "the squared peak wall force over F_REF^2 (epigraph variable)",
               lambda c: c.stride.peak),
    terms.Term("smooth", "curvature of the higher harmonics, rad^2",
               lambda c: _ctx(c).smoothness()),
)


def objective(c: Any, names: tuple[str, ...] | None = None) -> Any:
    """The weighted sum of :data:`TERMS` (or of those named)."""
    return sum(c.par[f"w_{t.name}"] * t.expr(c) for t in TERMS
               if names is None or t.name in names)


def _ctx(c: Any) -> ProfileContext:
    """The context of a free-form NLP (the blocks below are built only on one)."""
    return c


def _sprawl_speed(c: Any) -> Any:
    r = c.robot
    rate = _ctx(c).profile_rows("sprawl_rate")["dthm"]
    return r.Ns * rate / c.gait["tp"] / r.sprawl_motor_speed_max


def _arm_speed(c: Any) -> Any:
    r = c.robot
    rate = _ctx(c).profile_rows("crank_rate_max")["drho"]
    return r.N * rate / c.gait["tp"] / r.arm_motor_speed_max


_BY_NAME = {b.name: b for b in terms.BLOCKS}
_REUSED = ("defects", "heading", "speed", "arm_motor_voltage", "sprawl_motor_voltage",
           "arm_motor_current", "sprawl_motor_current", "motor_rms_current", "claw_grab")

BLOCKS: tuple[Block, ...] = (
    *(_BY_NAME[n] for n in _REUSED[:3]),
    Block("sprawl_min", "minimum sprawl", "deg", lambda r: 1 / (math.pi / 180),
          lambda c: _ctx(c).profile_rows("sprawl_min")["thm"], lambda lim: (lim.sprawl[0], INF)),
    Block("sprawl_max", "maximum sprawl", "deg", lambda r: 1 / (math.pi / 180),
          lambda c: _ctx(c).profile_rows("sprawl_max")["thm"], lambda lim: (-INF, lim.sprawl[1])),
    Block("sprawl_motor_speed", "sprawl motor speed", "rpm",
          lambda r: r.sprawl_motor_speed_max * RPM, _sprawl_speed, lambda lim: (-1.0, 1.0),
          symmetric=True),
    Block("arm_motor_speed", "arm motor speed", "rpm", lambda r: r.arm_motor_speed_max * RPM,
          _arm_speed, lambda lim: (-INF, 1.0)),
    Block("crank_rate", "crank rate over its mean, minus the least allowed", "",
          lambda r: 1.0,
          lambda c: _ctx(c).profile_rows("crank_rate_min")["drho"] / (2 * math.pi)
          - c.par["crank_rate_min"],
          lambda lim: (0.0, INF)),
    *(_BY_NAME[n] for n in _REUSED[3:]),
    Block("wall_force_peak", "peak wall force (epigraph)", "", lambda r: 1.0,
          lambda c: _ctx(c).wall_force_sq().T - c.stride.peak, lambda lim: (-INF, 0.0),
          limit=False),
)


def _swing(c: Any) -> Any:
    """|a_1 - i b_1|: the first harmonic's amplitude, the sinusoid's Am (rad)."""
    w = c.stride.w
    k = c.stride.harmonics
    return ca.sqrt(w[2] ** 2 + w[2 + k] ** 2 + 1e-20)


#: The sinusoidal family's exact limits (one harmonic, constant crank rate): the sprawl
#: sweeps Om -+ Am and peaks at Am omega (cf. :data:`gaitopt.optim.terms.BLOCKS`), so the
#: sinusoidal profile NLP needs no watched phases to hold them at the extremes.
SINUSOID_BLOCKS: tuple[Block, ...] = (
    Block("sprawl_min_exact", "minimum sprawl Om - Am", "deg", lambda r: 1 / (math.pi / 180),
          lambda c: c.gait["Om"] - _swing(c), lambda lim: (lim.sprawl[0], INF)),
    Block("sprawl_max_exact", "maximum sprawl Om + Am", "deg", lambda r: 1 / (math.pi / 180),
          lambda c: c.gait["Om"] + _swing(c), lambda lim: (-INF, lim.sprawl[1])),
    Block("sprawl_motor_speed_exact", "sprawl motor speed", "rpm",
          lambda r: r.sprawl_motor_speed_max * RPM,
          lambda c: c.robot.Ns * _swing(c) * 2 * math.pi / c.gait["tp"]
          / c.robot.sprawl_motor_speed_max, lambda lim: (-INF, 1.0)),
)


__all__ = ["BLOCKS", "E_REF", "GRID", "N_WATCH", "PARAMS", "POWER_SMOOTH_W", "SINUSOID_BLOCKS",
           "TERMS", "WATCH", "WATCH_ROUNDS", "ProfileContext", "objective", "parameter_values",
           "symbols"]
