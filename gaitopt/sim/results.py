"""What the simulator returns: one gait, a batch of gaits, a schedule, a closed-loop run.

All are :class:`gaitopt.core.results.Result` objects (a named status, a message,
``success``); the sampled climbs are :class:`gaitopt.core.results.Trajectory` objects and
the one-gait result is also a :class:`gaitopt.core.results.Climb` (speed, heading).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt.controller.sidecar import Sidecar
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.gait import Gait
from gaitopt.core.results import Climb, Result, Status, Trajectory
from gaitopt.core.robot import MOTORS, RobotParams
from gaitopt.core.schedule import Schedule, Stride
from gaitopt.model import freeform_transition as fft
from gaitopt.model import stance
from gaitopt.model.transition import is_freeform_pair, phase_motion, stride_parameters


@dataclass
class SimResult(Trajectory, Climb, Result):
    """Outcome of :func:`gaitopt.sim.sinusoid`, in the spirit of scipy's ``OdeResult``.

    Attributes
    ----------
    gait : Gait
        The simulated gait parameters.
    steps : int
        Number of stance phases simulated (one step = one stance phase, a stride = two).
    t, theta, theta_dot, hand, com, theta_b
        The sampled climb (:class:`gaitopt.core.results.Trajectory`); each step's grid
        includes its start, so the switch times appear twice.
    footholds : ndarray, shape (steps + 1, 2)
        The attached hand of each step, then the hand grabbed at the end, m.
    stride_velocity : ndarray, shape (steps // 2, 2)
        Foothold displacement over each whole stride divided by tp, m/s.
    velocity : ndarray, shape (2,)
        Steady velocity over the whole strides after the first
        (:func:`gaitopt.sim.sinusoid.steady_velocity`), m/s; with fewer than 4 steps, over
        all steps (``transient_included`` is then True).
    status : Status
        ``"success"`` or ``"failed"``.
    message : str
        Human-readable outcome.
    slips : ndarray, shape (steps, 2), optional
        With slipping grabs (``simulate(..., claw_slip=True)``): for the grab at the end of
        every step, the slide of the new foothold back along its arm (m) and the hook speed
        with which the hand met the wall (m/s, :mod:`gaitopt.model.claw`).
    """

    gait: Gait | FreeFormGait
    steps: int
    stride_velocity: np.ndarray
    velocity: np.ndarray
    status: Status
    message: str
    transient_included: bool = False
    theta_b0: float = 0.0
    robot: RobotParams | None = field(default=None, repr=False)
    slips: np.ndarray | None = None


@dataclass
class BatchResult(Result):
    """Outcome of :func:`gaitopt.sim.simulate_batch`: one entry per gait (column), in order.

    Attributes
    ----------
    footholds : ndarray, shape (steps + 1, n, 2)
        Footholds of every gait, m (NaN from the step where a gait failed on).
    velocity : ndarray, shape (n, 2)
        Steady velocity (:func:`gaitopt.sim.sinusoid.steady_velocity`), m/s; NaN where a
        gait failed.
    statuses : list of Status
        Per gait: ``"success"`` or ``"failed"`` (input outside the model, or diverged).
    messages : list of str
        Per gait: what happened ('simulated N steps', or the reason it failed).
    status, message : Status, str
        The whole batch: success when every gait succeeded.
    trajectory : dict of ndarray, optional
        With ``trajectories=True``: ``X`` (n, 2, steps (S + 1)) stance state, ``com``
        (n, 2, steps (S + 1)) m, ``thb`` (n, steps (S + 1)) rad, on each step's S + 1
        sample times (start included).
    """

    footholds: np.ndarray
    velocity: np.ndarray
    statuses: list[Status]
    messages: list[str]
    status: Status
    message: str
    steps: int
    transient_included: bool = False
    trajectory: dict[str, np.ndarray] = field(default_factory=dict, repr=False)

    def __len__(self) -> int:
        return len(self.statuses)

    @property
    def ok(self) -> np.ndarray:
        """Per gait: True where it was simulated to the end."""
        return np.array([s == Status.SUCCESS for s in self.statuses], dtype=bool)


@dataclass
class ScheduleResult(Trajectory, Result):
    """Outcome of :func:`gaitopt.sim.simulate_schedule` (SI units; times from the first
    stride's start).

    Attributes
    ----------
    schedule : Schedule
        The simulated schedule, every transition's length resolved.
    stride_list : list of Stride
        The strides simulated, in order (transition strides included).
    t, theta, theta_dot, hand, com, theta_b
        The sampled climb (:class:`gaitopt.core.results.Trajectory`).
    footholds : ndarray, shape (2 K + 1, 2)
        The left foothold at the start, then the hand grabbed at every switch, m (K strides
        simulated).
    stride_times : ndarray, shape (K + 1,)
        Start of each stride and the end of the last, s.
    stride_legs : ndarray of int, shape (K,)
        Leg index (0-based) of each stride (a transition: the leg it leads into).
    stride_transition : ndarray of bool, shape (K,)
        Which strides are transition strides.
    final_state : ndarray, shape (2,)
        Left-stance state (theta rad, theta_dot rad/s) at the end, for a continuation.
    status, message
        ``"success"`` or ``"failed"`` (the motion diverged; the arrays end before the
        stride it diverged in).
    """

    schedule: Schedule
    stride_list: list[Stride]
    stride_times: np.ndarray
    stride_legs: np.ndarray
    stride_transition: np.ndarray
    final_state: np.ndarray
    status: Status
    message: str
    robot: RobotParams | None = field(default=None, repr=False)

    @property
    def final_foothold(self) -> np.ndarray:
        """The left foothold after the last stride, m."""
        return self.footholds[-1]

    @property
    def time_s(self) -> float:
        """Duration of the simulated strides, s."""
        return float(self.stride_times[-1])

    @property
    def strides(self) -> int:
        """Number of strides simulated (transitions included)."""
        return len(self.stride_legs)

    def arm_state(self) -> dict[str, np.ndarray]:
        """Arm lengths uL, uR (m) and sprawl theta_m (rad) at the samples (eqs. 13, 14)."""
        if self.robot is None:
            raise ValueError("the result carries no robot: simulate_schedule records it")
        robot = self.robot
        S = stance.DEFAULT_SAMPLES
        per = 2 * (S + 1)
        out = {k: np.empty(len(self.t)) for k in ("uL", "uR", "thm")}
        sig = np.concatenate([np.linspace(0, 0.5, S + 1), np.linspace(0.5, 1, S + 1)])
        for j, st in enumerate(self.stride_list):
            if is_freeform_pair(st.start, st.end):  # a free-form leg or transition
                k = fft.phase_motion().map(per)(sig[None, :], *fft.stride_inputs(st, robot))
            else:
                pA, pB, win = stride_parameters(st, robot)
                k = phase_motion().map(per)(sig[None, :], pA, pB, win)
            sl = slice(j * per, (j + 1) * per)
            for i, name in enumerate(("uL", "uR", "thm")):
                out[name][sl] = np.array(k[i]).ravel()
        return out

    def to_dict(self) -> dict[str, Any]:
        """Plain dict (the CLI's ``--json`` object). Units: m, s, deg."""
        return {**super().to_dict(), "schedule": self.schedule.to_dicts(),
                "strides": self.strides, "transition_strides": int(self.stride_transition.sum()),
                "footholds": self.footholds.tolist(),
                "final_foothold_m": self.final_foothold.tolist(), "time_s": self.time_s,
                "units": {"footholds": "m", "time_s": "s",
                          "schedule": "Am, Om, phim in deg; tp in s (a free-form leg: Om "
                                      "and its coefficients in deg)"}}


@dataclass
class ClosedLoopResult(Result):
    """Outcome of :func:`gaitopt.sim.closedloop.run_closed_loop` (SI units unless a name says
    otherwise).

    The arrays are sampled at the table's instants ``t`` (the last axis): the achieved
    state at t[j] next to the setpoint at t[j]; ``voltage`` is the PWM held over the tick
    that ends at t[j] (0 at t[0]), ``current`` the armature current at t[j]. The sprawl
    backlash starts centred in its gap (an assumption: the paper does not say where the
    play sits after homing), so the first motion of the sprawl motor up to the half-width
    moves no arm. ``theta_b`` is the body orientation (rad) and ``attached`` the hand on the
    wall (+1 left, -1 right) at each instant; ``splice_times`` the table times (s) from
    which a steering loop replaced the rest of the table; ``table_sidecar`` the sidecar of the
    table as it ran (the last splice's); ``failed_grabs`` the grabs that did not hold
    (:class:`gaitopt.sim.closedloop.FailedGrab` as dicts) and ``grab_attempts`` all grabs.
    """

    status: Status
    message: str
    gait: Gait | FreeFormGait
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
    table_sidecar: Sidecar | None = field(default=None, repr=False)
    wall_time_s: float = 0.0
    settings: dict[str, Any] = field(default_factory=dict)
    failed_grabs: list[dict[str, Any]] = field(default_factory=list)
    grab_attempts: int = 0

    @property
    def final_foothold(self) -> np.ndarray:
        """The last left-hand foothold grabbed (the end of the last whole stride), m."""
        fh = self.footholds
        return fh[(len(fh) - 1) - (len(fh) - 1) % 2]

    def tracking(self) -> dict[str, dict[str, float]]:
        """RMS and peak tracking errors per motor (motor rad) and at the arm (mm, deg)."""
        out: dict[str, dict[str, float]] = {}
        for i, name in enumerate(MOTORS):
            e = self.phi[i] - self.phi_ref[i]
            out[f"motor_{name}"] = {"rms_rad": float(np.sqrt(np.mean(e**2))),
                                    "peak_rad": float(np.max(np.abs(e)))}
        for i, name in enumerate(MOTORS[:2]):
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
                "grabs": {"attempts": self.grab_attempts,
                          "failed": len(self.failed_grabs),
                          "recovered": sum(1 for ev in self.failed_grabs if ev["recovered"]),
                          "events": self.failed_grabs},
                "units": {"velocity": "m/s", "motor": "rad at the motor shaft",
                          "arm": "mm", "sprawl": "deg"}}
