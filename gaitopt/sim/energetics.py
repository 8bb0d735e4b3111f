"""What a gait costs: electrical energy per metre, cost of transport, peak wall force.

For any gait, sinusoidal or free-form, on the steady stride of a run from the upright start
(the run settles onto the periodic orbit within a few strides, section 7), sampled at every
RK4 step (:func:`gaitopt.sim.feasibility.steady_stride`):

* **electrical energy** of the stride, E = integral over the stride of sum over the three
  motors of max(V i, 0) dt (V the voltage and i the current that hold the prescribed motion
  against the body's load, :func:`gaitopt.model.drive.motor_effort`): a motor that is
  driven backwards by its load (V i < 0) is taken to waste that power in its H-bridge;
  with ``regen`` the negative power counts as recovered (sum of V i). Trapezoidal rule on
  each step's RK4 grid;
* **energy per metre** along the heading, E / (v . d tp) (J/m), with d the heading's unit
  vector (default: the climb's own direction, so the distance is the distance climbed);
* **cost of transport** E / (m g dh), dh = v_y tp the height gained per stride, for climbs
  that gain height (v_y > 0); None otherwise (a traverse or a descent gains no potential
  energy to compare with);
* **peak wall force**: the largest magnitude of the wall's force on the attached hand over
  the stride, N (:func:`gaitopt.model.drive.load_and_force`; the weight of the hanging body,
  m g = 49 N for the paper's robot, is its static part). The reset map's impulse at a hand
  switch (eqs. 9-12 change the velocity at once) is not a force of the stance model and is
  not counted.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.sim.feasibility import CHECK_STEPS, steady_stride

#: Slowest climb (m/s along the heading, or upwards) whose energy per metre or cost of
#: transport is reported; slower ones are None (the figure would be meaningless).
MIN_SPEED = 1e-4


@dataclass
class Energetics:
    """The energy and force figures of a gait's steady stride (SI units).

    Attributes
    ----------
    energy_per_stride_J : float
        Electrical energy of one stride, J.
    energy_per_m_J : float or None
        Per metre along the heading, J/m (None below :data:`MIN_SPEED`).
    cost_of_transport : float or None
        E / (m g dh), dimensionless (None unless the climb gains height).
    peak_wall_force_N : float
        Largest magnitude of the wall's force on the attached hand over the stride, N.
    mean_power_W : float
        E / tp, W.
    motor_energy_J : dict
        Per motor (``L``, ``R``, ``S``) its share of E, J.
    regen : bool
        Negative power counted as recovered.
    velocity : ndarray, shape (2,)
        The stride's velocity, m/s.
    heading_deg : float
        The heading the distance is measured along, deg.
    """

    energy_per_stride_J: float
    energy_per_m_J: float | None
    cost_of_transport: float | None
    peak_wall_force_N: float
    mean_power_W: float
    motor_energy_J: dict[str, float] = field(default_factory=dict)
    regen: bool = False
    velocity: np.ndarray = field(default_factory=lambda: np.full(2, np.nan))
    heading_deg: float = math.nan

    def to_dict(self) -> dict[str, Any]:
        """The three figures and the rest, as JSON (J, J/m, N, W)."""
        return {"energy_per_m_J": self.energy_per_m_J,
                "cost_of_transport": self.cost_of_transport,
                "peak_wall_force_N": self.peak_wall_force_N,
                "energy_per_stride_J": self.energy_per_stride_J,
                "mean_power_W": self.mean_power_W, "motor_energy_J": self.motor_energy_J,
                "regen": self.regen, "heading_deg": self.heading_deg}


def stride_integral(values: np.ndarray, t: np.ndarray) -> np.ndarray:
    """Trapezoidal integral over a stride sampled on both steps' grids (each step's start
    and end included): values (..., n) at times t (n,), n even."""
    n = len(t) // 2
    total = 0.0
    for k in (0, 1):
        sl = slice(k * n, (k + 1) * n)
        v, tt = values[..., sl], t[sl]
        total = total + (((v[..., 1:] + v[..., :-1]) / 2) * np.diff(tt)).sum(axis=-1)
    return np.asarray(total)


def figures(V: np.ndarray, i: np.ndarray, F: np.ndarray, t: np.ndarray, velocity: np.ndarray,
            tp: float, robot: RobotParams, heading_deg: float | None = None,
            regen: bool = False) -> Energetics:
    """The figures from a stride's samples: V, i (3 x n), F (2 x n), times t (n,), the
    stride's velocity (m/s), tp (s); ``heading_deg`` None measures along the velocity."""
    power = V * i
    if not regen:
        power = np.maximum(power, 0.0)
    per_motor = stride_integral(power, t)
    energy = float(per_motor.sum())
    v = np.asarray(velocity, float)
    if heading_deg is None:
        heading_deg = math.degrees(math.atan2(v[1], v[0]))
    d = np.array([math.cos(math.radians(heading_deg)), math.sin(math.radians(heading_deg))])
    along = float(v @ d)
    per_m = float(energy / (along * tp)) if along > MIN_SPEED else None
    cot = float(energy / (robot.m * robot.g * v[1] * tp)) if v[1] > MIN_SPEED else None
    peak = float(np.max(np.hypot(F[0], F[1]))) if F.size else math.nan
    return Energetics(energy_per_stride_J=energy, energy_per_m_J=per_m, cost_of_transport=cot,
                      peak_wall_force_N=peak, mean_power_W=energy / tp,
                      motor_energy_J=dict(zip(MOTORS, per_motor.tolist())), regen=regen,
                      velocity=v, heading_deg=float(heading_deg))


def gait_energetics(gait: Gait | FreeFormGait, robot: RobotParams,
                    heading_deg: float | None = None, regen: bool = False,
                    steps: int = CHECK_STEPS) -> Energetics | None:
    """The figures of a gait's steady stride (module docstring); None when the run fails.

    The stride's velocity is its foothold displacement over the stride, over tp.
    """
    res, st = steady_stride(gait, robot, steps)
    if not res.success:
        return None
    fh = res.footholds
    n = len(fh) - 1
    n -= n % 2
    velocity = (fh[n] - fh[n - 2]) / gait.tp
    return figures(st["V"], st["i"], st["F"], st["t"], velocity, gait.tp, robot, heading_deg,
                   regen)


def stride_profiles(gait: Gait | FreeFormGait, robot: RobotParams,
                    steps: int = CHECK_STEPS) -> dict[str, np.ndarray] | None:
    """What the motors and the wall do over a gait's steady stride (for drawing).

    Returns
    -------
    dict or None
        ``t`` (n,) s from the stride's start, ``side`` (+1 left attached), ``theta_m`` (rad),
        ``u_L``, ``u_R`` (m), ``V``, ``i`` (3 x n: L, R, S motors; V, A), ``power`` (3 x n,
        W), ``F`` (2 x n, N) and ``F_mag`` (n,) N the wall's force on the attached hand;
        None when the run fails.
    """
    from gaitopt.sim.sinusoid import arm_state

    res, st = steady_stride(gait, robot, steps)
    if not res.success:
        return None
    arms = arm_state(res, st["t"])
    return {"t": st["t"] - st["t"][0], "side": st["side"], "theta_m": arms["thm"],
            "u_L": arms["uL"], "u_R": arms["uR"], "V": st["V"], "i": st["i"],
            "power": st["V"] * st["i"], "F": st["F"], "F_mag": np.hypot(*st["F"])}


__all__ = ["Energetics", "MIN_SPEED", "figures", "gait_energetics", "stride_integral",
           "stride_profiles"]
