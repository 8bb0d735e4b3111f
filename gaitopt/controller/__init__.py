"""The robot side: what an sbRIO-style real-time controller runs on a setpoint table.

It reads only what a real embedded target would have: the setpoint table (CSV and its JSON
sidecar, written by ``gaitopt export``) and the robot description (TOML), and imports
nothing of gaitopt's model, simulation or optimiser (a test checks this). The closed-loop
simulation (:mod:`gaitopt.sim.closedloop`) runs this loop against motor models and the
climbing model.
"""

from gaitopt.core.schedule import MAX_STRIDES

from .loop import PositionLoop
from .sidecar import FORMAT, MAX_ROWS, Sidecar, read_sidecar
from .table import (
    REQUIRED,
    Table,
    allowed_ranges,
    check_ranges,
    load_table,
    parse_table,
    splice_table,
    table_sha256,
)

__all__ = ["FORMAT", "MAX_ROWS", "MAX_STRIDES", "REQUIRED", "PositionLoop", "Sidecar",
           "Table", "allowed_ranges", "check_ranges", "load_table", "parse_table",
           "read_sidecar", "splice_table", "table_sha256"]
