"""Getting somewhere on the wall: schedules of gaits, the gait library, plans and steering.

* :mod:`~gaitopt.plan.schedule`: simulate a schedule (several gaits in sequence with
  transition strides between them) stride by stride from the actual state;
* :mod:`~gaitopt.plan.library`: the optimiser's gaits over a grid of headings and speeds,
  cached on disk, with warm re-solves and interpolation for any heading;
* :mod:`~gaitopt.plan.planner`: a schedule through waypoints to a goal (``plan_path``);
* :mod:`~gaitopt.plan.steer`: the stride-level outer loop that estimates the footholds from
  the robot's sensors and re-plans the rest of the climb.
"""

from .schedule import ScheduleResult, simulate_schedule

__all__ = ["ScheduleResult", "simulate_schedule"]
