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

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # type checkers take it as true (importing typing costs start-up time)
if TYPE_CHECKING:  # the types of the lazy names below, for type checkers only
    from gaitopt.sim.closedloop import run_closed_loop as run_closed_loop
    from gaitopt.sim.core import MAX_STEPS as MAX_STEPS
    from gaitopt.sim.core import Piece as Piece
    from gaitopt.sim.core import StrideProfile as StrideProfile
    from gaitopt.sim.core import StrideRun as StrideRun
    from gaitopt.sim.core import run_strides as run_strides
    from gaitopt.sim.freeform import simulate_freeform as simulate_freeform
    from gaitopt.sim.freeform import simulate_gait as simulate_gait
    from gaitopt.sim.results import BatchResult as BatchResult
    from gaitopt.sim.results import ClosedLoopResult as ClosedLoopResult
    from gaitopt.sim.results import ScheduleResult as ScheduleResult
    from gaitopt.sim.results import SimResult as SimResult
    from gaitopt.sim.schedule import simulate_schedule as simulate_schedule
    from gaitopt.sim.sinusoid import arm_state as arm_state
    from gaitopt.sim.sinusoid import simulate as simulate
    from gaitopt.sim.sinusoid import simulate_batch as simulate_batch
    from gaitopt.sim.sinusoid import steady_velocity as steady_velocity

#: Where each public name lives; imported on first use (PEP 562), so that a caller of the
#: sinusoidal simulation does not pay for the closed loop and its controller.
_LAZY = {"run_closed_loop": "closedloop",
         "MAX_STEPS": "core", "Piece": "core", "StrideProfile": "core", "StrideRun": "core",
         "run_strides": "core", "simulate_freeform": "freeform", "simulate_gait": "freeform",
         "BatchResult": "results", "ClosedLoopResult": "results", "ScheduleResult": "results",
         "SimResult": "results",
         "simulate_schedule": "schedule",
         "arm_state": "sinusoid", "simulate": "sinusoid", "simulate_batch": "sinusoid",
         "steady_velocity": "sinusoid"}

__all__ = ["MAX_STEPS", "BatchResult", "ClosedLoopResult", "Piece", "ScheduleResult",
           "SimResult", "StrideProfile", "StrideRun", "arm_state", "run_closed_loop",
           "run_strides", "simulate", "simulate_batch", "simulate_freeform", "simulate_gait",
           "simulate_schedule", "steady_velocity"]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"gaitopt.sim.{_LAZY[name]}"), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'gaitopt.sim' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
