"""From a designed gait to the robot and back: setpoint tables and the closed loop.

:mod:`~gaitopt.robotio.export` writes the motor setpoint table (CSV plus JSON sidecar) that
the robot's real-time controller reads; :mod:`~gaitopt.robotio.closedloop` runs the robot
side (:mod:`gaitopt.controller`) on such a table against DC-motor models and the climbing
model.
"""
