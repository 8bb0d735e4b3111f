"""The robot side: what an sbRIO-style real-time controller runs on a setpoint table.

It reads only what a real embedded target would have: the setpoint table (CSV and its JSON
sidecar, written by ``gaitopt export``) and the robot description (TOML), and imports
nothing of gaitopt's model, simulation or optimiser (a test checks this). The closed-loop
simulation (:mod:`gaitopt.robotio.closedloop`) runs this loop against motor models and the
climbing model.
"""

from .loop import MOTORS, PositionLoop
from .table import REQUIRED, Table, load_table, parse_table, splice_table, table_sha256

__all__ = ["MOTORS", "REQUIRED", "PositionLoop", "Table", "load_table", "parse_table",
           "splice_table", "table_sha256"]
