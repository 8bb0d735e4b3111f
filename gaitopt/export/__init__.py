"""Motor setpoint tables for the robot's real-time controller: the design side's writer.

:mod:`~gaitopt.export.setpoint_table` samples a gait or a schedule into the table (CSV) the sbRIO
plays and writes it with its sidecar (JSON); the robot side reads and validates the pair in
:mod:`gaitopt.controller.table`, the one contract between design and robot.
"""

from gaitopt.export.setpoint_table import (
    COLUMN_MEANING,
    COLUMNS,
    SetpointTable,
    schedule_rows,
    schedule_setpoints,
    setpoints,
    write_setpoints,
)

__all__ = ["COLUMNS", "COLUMN_MEANING", "SetpointTable", "schedule_rows", "schedule_setpoints",
           "setpoints", "write_setpoints"]
