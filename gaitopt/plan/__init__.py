"""Getting somewhere on the wall: schedules of gaits, the gait library, plans and steering.

* :mod:`~gaitopt.plan.schedule`: simulate a schedule (several gaits in sequence with
  transition strides between them) stride by stride from the actual state.
"""

from .schedule import ScheduleResult, simulate_schedule

__all__ = ["ScheduleResult", "simulate_schedule"]
