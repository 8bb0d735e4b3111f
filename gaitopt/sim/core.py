"""The stride core: the one loop that steps the hybrid model, stride by stride.

A climb is a chain of stance phases, each a pendulum about the attached hand (eqs. 2-8),
joined by the reset map at every hand switch (eqs. 9-12). Whatever the motors play, a
stride is the same two links of that chain: the left stance and the switch to the right
hand, then the right stance and the switch back (section 6). In the spirit of scipy's
``OdeSolver`` protocol and its one driver ``solve_ivp``, the work is split in two:

* a :class:`StrideProfile` (an actuation profile: what the motors play) advances n climbs
  side by side through stride j from any state and foothold, and says how long its two
  steps last. The sinusoidal gait (:class:`gaitopt.sim.sinusoid.SinusoidProfile`, the
  compiled stride), a schedule with its transitions
  (:class:`gaitopt.sim.schedule.ScheduleProfile`) and the fit's steps with their forward
  sensitivities (:class:`gaitopt.fit.predict.SensitivityProfile`) are profiles;
* :func:`run_strides` is the one loop over strides. It carries the state and the foothold
  from stride to stride, keeps the footholds and the per-step outputs the driver asks for,
  finds the first step of each climb whose state is not finite (the one divergence check:
  RK4 and the reset map carry NaN and inf on to the foothold grabbed at the step's end) and
  says where in one message (:func:`diverged_message`), and stops that climb there.

The closed loop (:mod:`gaitopt.sim.closedloop`) advances under the controller one control
tick at a time rather than a stride at a time; it uses the same divergence message.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Protocol

import numpy as np

#: Largest number of stance phases of one run (a bound on the work one call asks for).
MAX_STEPS = 100_000


@dataclass
class Piece:
    """What a profile returns for one stride of its n climbs (arrays lead with the climb axis).

    Attributes
    ----------
    x : ndarray, shape (n, d)
        Left-stance state after the stride: (theta rad, theta_dot rad/s), then anything the
        profile carries along with it (e.g. the fit's sensitivities).
    hand : ndarray, shape (n, h)
        Left foothold after the stride (m), then anything carried along with it.
    feet : ndarray, shape (n, 2, 2)
        The footholds grabbed at the stride's two switches, m.
    steps : dict of ndarray
        Per-step outputs, each of shape (n, 2, ...): index 0 of the second axis is the left
        stance (the stride's first step), 1 the right one. Every output is part of the
        divergence check.
    """

    x: np.ndarray
    hand: np.ndarray
    feet: np.ndarray
    steps: dict[str, np.ndarray] = field(default_factory=dict)


class StrideProfile(Protocol):
    """An actuation profile: what the motors play over each stride of n climbs."""

    #: Climbs advanced side by side.
    n: int
    #: Appended to a divergence message (what to try), or ''.
    hint: str

    def durations(self, j: int) -> np.ndarray:
        """Durations of stride j's two steps (left stance, right stance), s, shape (n, 2)."""
        ...

    def stride(self, j: int, x: np.ndarray, hand: np.ndarray, steps: int = 2) -> Piece:
        """Advance the n climbs through stride j (0-based) from left-stance state ``x``
        (n, d) and left foothold ``hand`` (n, h). ``steps`` = 1 asks only for the first
        step (the run ends inside this stride): a profile may then skip the second."""
        ...


@dataclass
class StrideRun:
    """Outcome of :func:`run_strides` for n climbs of ``steps`` steps.

    Attributes
    ----------
    footholds : ndarray, shape (steps + 1, n, 2)
        The first foothold, then the one grabbed at every switch, m; NaN from the switch of
        a climb's first non-finite step on.
    steps : dict of ndarray
        The recorded per-step outputs, each of shape (n, steps, ...) (NaN from a climb's
        first non-finite step on).
    times : ndarray, shape (steps + 1, n)
        Start of every step and the end of the last, s.
    done : ndarray of int, shape (n,)
        Steps completed with a finite state.
    errors : list of str
        Per climb: '' or the divergence message.
    x, hand : ndarray, shapes (n, d) and (n, h)
        Per climb, the state and foothold (with what is carried) after its last whole
        stride with a finite state (the start when there is none): where a continuation
        would start.
    """

    footholds: np.ndarray
    steps: dict[str, np.ndarray]
    times: np.ndarray
    done: np.ndarray
    errors: list[str]
    x: np.ndarray
    hand: np.ndarray

    @property
    def ok(self) -> np.ndarray:
        """Per climb: True where every step stayed finite."""
        return np.array([not e for e in self.errors], dtype=bool)


def diverged_message(step: int, t0: float, t1: float, hint: str = "") -> str:
    """The one message of a climb whose state became non-finite in step ``step`` (1-based),
    which ran from t0 to t1 (s)."""
    return (f"integration failed in step {step} (t = {t0:.3f}..{t1:.3f} s): non-finite "
            f"state, the motion diverged{hint}")


def run_strides(profile: StrideProfile, x0: np.ndarray, hand0: np.ndarray, steps: int,
                record: Sequence[str] = (), t0: float | np.ndarray = 0.0) -> StrideRun:
    """Step n climbs through ``steps`` stance phases of a profile: the one stride loop.

    Parameters
    ----------
    profile : StrideProfile
        What the motors play, stride by stride.
    x0 : ndarray, shape (n, d)
        Left-stance state at the start (with whatever the profile carries along).
    hand0 : ndarray, shape (n, h)
        Left foothold at the start (m, first two entries), with whatever is carried along.
    steps : int
        Stance phases to run (1..:data:`MAX_STEPS`); an odd count ends after a left stance.
    record : sequence of str
        Names of the profile's per-step outputs to keep (:attr:`Piece.steps`).
    t0 : float or ndarray, shape (n,)
        Time of the start, s.

    Returns
    -------
    StrideRun
        A climb whose state becomes non-finite stops there with its message; the others go
        on. The loop ends early once every climb has stopped.
    """
    n = profile.n
    x, hand = np.asarray(x0, dtype=float), np.asarray(hand0, dtype=float)
    feet = np.full((steps + 1, n, 2), np.nan)
    feet[0] = hand[:, :2]
    times = np.full((steps + 1, n), np.nan)
    times[0] = t0
    rec: dict[str, np.ndarray] = {}
    alive = np.ones(n, dtype=bool)
    live = n  # climbs still going
    done = np.full(n, steps, dtype=int)
    errors = [""] * n
    x_end, hand_end = x.copy(), hand.copy()
    for j in range((steps + 1) // 2):
        k, m = 2 * j, min(2, steps - 2 * j)  # the stride's first step (0-based), its steps
        piece = profile.stride(j, x, hand, m)
        dur = profile.durations(j)
        times[k + 1] = times[k] + dur[:, 0]
        if m == 2:
            times[k + 2] = times[k] + (dur[:, 0] + dur[:, 1])  # as a cumulative sum
        feet[k + 1:k + 1 + m] = piece.feet[:, :m].transpose(1, 0, 2)
        outs = [piece.feet, *piece.steps.values()]
        ok = None  # every output finite: a non-finite value makes its sum non-finite
        if not math.isfinite(sum(float(np.sum(out[:, :m])) for out in outs)):
            ok = np.isfinite(piece.feet[:, :m]).all(axis=2)  # which climbs and steps: (n, m)
            for out in piece.steps.values():
                ok &= np.isfinite(out[:, :m].reshape(n, m, -1)).all(axis=2)
        for name in record:
            out = piece.steps[name]
            if name not in rec:
                rec[name] = np.full((n, steps) + out.shape[2:], np.nan)
            rec[name][:, k:k + m] = out[:, :m]
        if ok is not None and not ok.all():  # the one divergence check: the first
            for g in np.flatnonzero(alive & ~ok.all(axis=1)):  # non-finite step of each climb
                bad = k + int(np.argmin(ok[g]))
                errors[g] = diverged_message(bad + 1, float(times[bad, g]),
                                             float(times[bad + 1, g]), profile.hint)
                done[g] = bad
                alive[g] = False
                live -= 1
        x, hand = piece.x, piece.hand
        if m == 2:
            if live == n:
                x_end[...], hand_end[...] = x, hand
            else:
                x_end[alive], hand_end[alive] = x[alive], hand[alive]
        if live == 0:
            break
    for g in np.flatnonzero(~alive):  # nothing of a climb after its failed step
        feet[done[g] + 1:, g] = np.nan
        for out in rec.values():
            out[g, done[g]:] = np.nan
    return StrideRun(footholds=feet, steps=rec, times=times, done=done, errors=errors,
                     x=x_end, hand=hand_end)
