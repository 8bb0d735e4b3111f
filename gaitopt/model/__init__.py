"""The hybrid two-arm climbing model of Ko et al. (2016) in CasADi, and its integration.

Everything in :mod:`~gaitopt.model.kinematics`, :mod:`~gaitopt.model.dynamics`,
:mod:`~gaitopt.model.reset` and :mod:`~gaitopt.model.drive` is symbolic: the gait parameters
(Am, Om, phim, tp) and the physical parameters are entries of one parameter vector
(:mod:`~gaitopt.model.params`), so the same expressions serve forward simulation,
sensitivities, optimisation and the closed loop. Time derivatives of the prescribed motion
are taken by CasADi's AD, never by finite differences. :mod:`~gaitopt.model.stance` integrates
a stance phase; :mod:`~gaitopt.model.codegen` compiles Functions to C and caches them.
Equation numbers refer to the paper; signs follow ``shared/spec/model.md``.

This package's namespace collects the equations, so ``from gaitopt import model`` then
``model.kinematics()`` or ``model.reset_map(model.LEFT)`` finds each of them.
"""

from .claw import claw_slip, grab_velocity, grabs
from .drive import (
                    CRANK_HOME,
                    MOTOR_NAMES,
                    armature_current,
                    crank_angle,
                    drive_jets,
                    effort_and_force,
                    effort_terms,
                    load_and_force,
                    motor_angles,
                    motor_drive_torque,
                    motor_effort,
                    motor_load,
                    motor_vector,
                    peak_motor_speeds,
                    steady_voltage_current,
)
from .dynamics import (
                    acceleration_from_coefficients,
                    resistance_force,
                    stance_acceleration,
                    stance_coefficients,
                    stance_ode,
)
from .kinematics import (
                    LEFT,
                    RIGHT,
                    arm_direction,
                    arm_lengths,
                    attached,
                    body_angle,
                    body_pose,
                    crank_slider,
                    hand_geometry,
                    initial_stance_angle,
                    kinematics,
                    pose,
                    shoulder,
                    side_terms,
                    sprawl,
                    stance_angle,
)
from .params import (
                    GAIT,
                    GAIT_NAMES,
                    INDEX,
                    N_GAIT,
                    N_PARAM,
                    PARAM_NAMES,
                    PHYS,
                    PHYS_NAMES,
                    param_columns,
                    param_vector,
                    phys_vector,
                    unpack,
)
from .reset import reset_map, switch_geometry, switch_state

__all__ = ["claw_slip", "grab_velocity", "grabs", "CRANK_HOME", "crank_angle", "MOTOR_NAMES",
           "effort_and_force", "effort_terms", "load_and_force",
           "armature_current", "motor_angles",
           "motor_drive_torque", "motor_effort", "motor_vector", "steady_voltage_current",
           "GAIT", "GAIT_NAMES", "INDEX", "LEFT", "N_GAIT", "N_PARAM",
           "PARAM_NAMES", "PHYS", "PHYS_NAMES", "RIGHT", "acceleration_from_coefficients",
           "arm_direction", "arm_lengths", "attached", "body_angle", "body_pose",
           "crank_slider", "drive_jets", "hand_geometry",
           "initial_stance_angle", "kinematics", "motor_load", "param_columns", "param_vector",
           "peak_motor_speeds", "phys_vector", "pose", "reset_map", "resistance_force",
           "shoulder", "side_terms", "sprawl", "stance_acceleration", "stance_angle",
           "stance_coefficients", "stance_ode", "switch_geometry", "switch_state", "unpack"]
