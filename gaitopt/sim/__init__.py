"""Simulation: the stride core and its drivers.

:mod:`~gaitopt.sim.core` holds the one loop that steps the hybrid model stride by stride
(stance phases chained by the reset map) for any actuation profile, with the one divergence
check. Its drivers: :mod:`~gaitopt.sim.sinusoid` (the sinusoidal gait, one or many at once),
:mod:`~gaitopt.sim.schedule` (several gaits in sequence with their transitions) and
:mod:`~gaitopt.sim.closedloop` (the robot's position loop closed with DC motors and the model,
tick by tick, on a setpoint table; its plant in :mod:`~gaitopt.sim.plant`, the steering's
sensors in :mod:`~gaitopt.sim.sensors`); the fit's sensitivities
(:mod:`gaitopt.fit.predict`) drive the same core. :mod:`~gaitopt.sim.feasibility` checks
whether the robot can execute a gait (motor effort, claw engagement) from its simulation.
What they return is in :mod:`~gaitopt.sim.results`.
"""

from gaitopt.sim.closedloop import run_closed_loop
from gaitopt.sim.core import MAX_STEPS, Piece, StrideProfile, StrideRun, run_strides
from gaitopt.sim.freeform import simulate_freeform, simulate_gait
from gaitopt.sim.results import BatchResult, ClosedLoopResult, ScheduleResult, SimResult
from gaitopt.sim.schedule import simulate_schedule
from gaitopt.sim.sinusoid import arm_state, simulate, simulate_batch, steady_velocity

__all__ = ["MAX_STEPS", "BatchResult", "ClosedLoopResult", "Piece", "ScheduleResult",
           "SimResult", "StrideProfile", "StrideRun", "arm_state", "run_closed_loop",
           "run_strides", "simulate", "simulate_batch", "simulate_freeform", "simulate_gait",
           "simulate_schedule", "steady_velocity"]
