"""Recovery from a failed grab: keep holding, bring the failed arm round again, re-grab.

When a grab fails (:class:`gaitopt.sim.closedloop.FailedGrab`), the hand that holds stays on
the wall and the arms keep turning: the failed arm reaches full extension again one stride
later. The recovery is that stride played once more: the table from then on is the
schedule with the stride being played at the failed switch repeated (:func:`repeat_stride`:
the failed one's for a right hand at mid-stride, the next one for a left hand at a
stride's end, so that the repeat starts where the motors are), so every
later stride, transitions included, comes one stride later and the motors stay continuous
(the repeated stride is the same periodic motion). Its claws: the holding hand stays closed
and the failed one open until the repeated stride's first switch (plus the claw overlap),
where the failed hand grabs again. With the steering on (:class:`gaitopt.plan.steer.Steering`)
the plan it follows gets the same stride and the correction it fits skips it; the steering
then re-plans the rest from where the robot is. A failure in a transition stride is not
recovered (repeating part of a blend would break the motors' continuity): the hand lets go as
the table says.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gaitopt.controller import Table
from gaitopt.core.robot import RobotParams
from gaitopt.core.schedule import Leg, Schedule
from gaitopt.export import schedule_rows
from gaitopt.model.transition import resolve_schedule, stride_starts

__all__ = ["Recovery", "repeat_stride", "stride_of_switch"]


def stride_of_switch(switch: int) -> int:
    """The stride (0-based) whose switch is the table's ``switch`` (1-based): the right hand
    grabs at the middle of stride k (switch 2k + 1), the left at its end (2k + 2)."""
    return (switch - 1) // 2


def repeat_stride(schedule: Schedule, k: int) -> Schedule:
    """The schedule with its (ordinary) stride k played twice: its leg one stride longer.

    Raises
    ------
    ValueError
        When stride k is a transition stride or beyond the schedule.
    """
    strides = schedule.strides()
    if not 0 <= k < len(strides):
        raise ValueError(f"stride {k + 1} is beyond the schedule's {len(strides)}")
    st = strides[k]
    if st.is_transition:
        raise ValueError(f"stride {k + 1} is a transition stride")
    legs = list(schedule.legs)
    leg = legs[st.leg]
    legs[st.leg] = Leg(leg.gait, leg.strides + 1, leg.transition_strides)
    return Schedule(tuple(legs))


class Recovery:
    """The recovery callback of :func:`gaitopt.sim.closedloop.run_closed_loop`.

    Parameters
    ----------
    robot : RobotParams
        The controller's robot file (the one the table was made for).
    steering : Steering, optional
        The steering loop of the run, told of the repeated stride.
    """

    def __init__(self, robot: RobotParams, steering: Any = None) -> None:
        self.robot, self.steering = robot, steering
        self.refused: list[str] = []

    def __call__(self, ev: Any, table: Table) -> Table | None:
        """The table segment from the next tick on that lets the failed hand of ``ev`` grab
        again a stride later; None when the table ends first (``refused`` says why)."""
        side = table.sidecar
        schedule = (self.steering.schedule if self.steering is not None
                    else resolve_schedule(side.schedule_obj(), self.robot))
        strides = schedule.strides()
        k = stride_of_switch(ev.switch)
        # the stride the motors are playing from the failed switch on: the failed one's for
        # a right hand at mid-stride, the next one for a left hand at a stride's end
        j = k if ev.switch % 2 == 1 else k + 1
        first = int(round(ev.detected_t * table.rate)) + 1
        if j >= len(strides) or first >= len(table.t):
            self.refused.append(f"grab {ev.attempt}: the table ends there: not recovered")
            return None
        held, failed = ("L", "R").index(ev.holder), ("L", "R").index(ev.hand)
        if strides[j].is_transition:  # the same motion, the claws changed: a stride is lost
            t = table.t[first:]
            claw = _hold(table.claw[:, first:], t, side.claw_overlap_s, held, failed)
            if self.steering is not None:
                self.steering.skip(k, ev)
            return Table.of_rows(t, table.phi[:, first:], table.enc[:, first:], claw,
                                 table.rate, side)
        new = resolve_schedule(repeat_stride(schedule, j), self.robot)
        rows = schedule_rows(new, self.robot, table.rate, side.claw_overlap_s, first=first)
        claw = _hold(rows["claw"], rows["t"], side.claw_overlap_s, held, failed)
        starts = side.gait_start_s + stride_starts(new.strides())
        sidecar = side.replace(schedule=new.to_dicts(), rows=int(rows["rows"]),
                               strides=new.total_strides, stride_start_s=starts.tolist())
        if self.steering is not None:
            self.steering.repeat(k, ev, new, sidecar)
        return Table.of_rows(rows["t"], rows["phi"], rows["enc"], claw, table.rate, sidecar)


def _hold(claw: np.ndarray, t: np.ndarray, overlap: float, held: int,
          failed: int) -> np.ndarray:
    """The claw columns (2, n) at times t (s) with the holding hand kept closed through its
    next scheduled grab (plus the overlap: it holds on) and the failed hand open until it
    next closes after that: its re-grab, a stride after it failed."""
    out = claw.copy()

    def first_rise(col: np.ndarray, start: int = 0) -> int:
        prev = np.concatenate([[col[0]], col[:-1]])
        idx = np.flatnonzero((col == 1) & (prev == 0))
        idx = idx[idx >= start]
        return int(idx[0]) if len(idx) else len(col)

    rise = first_rise(out[held])  # where the holding hand was to grab next
    until = t[rise] + overlap if rise < len(t) else np.inf
    hold = t < until - 1e-9
    out[held, hold] = 1
    again = first_rise(out[failed], int(np.count_nonzero(hold)))
    out[failed, :again] = 0
    return out
