"""The robot side: what an sbRIO-style real-time controller runs on a setpoint table.

It reads only what a real embedded target would have: the setpoint table (CSV and its JSON
sidecar, written by ``gaitopt export``) and the robot description (TOML), and imports
nothing of gaitopt's model, simulation or optimiser (a test checks this). The closed-loop
simulation (:mod:`gaitopt.sim.closedloop`) runs this loop against motor models and the
climbing model.
"""

from __future__ import annotations

import importlib

TYPE_CHECKING = False  # type checkers take it as true (importing typing costs start-up time)
if TYPE_CHECKING:  # the types of the lazy names below, for type checkers only
    from gaitopt.core.schedule import MAX_STRIDES as MAX_STRIDES

    from .loop import PositionLoop as PositionLoop
    from .sidecar import FORMAT as FORMAT
    from .sidecar import MAX_ROWS as MAX_ROWS
    from .sidecar import Sidecar as Sidecar
    from .sidecar import read_sidecar as read_sidecar
    from .table import REQUIRED as REQUIRED
    from .table import Table as Table
    from .table import allowed_ranges as allowed_ranges
    from .table import check_ranges as check_ranges
    from .table import load_table as load_table
    from .table import parse_table as parse_table
    from .table import splice_table as splice_table
    from .table import table_sha256 as table_sha256

#: Where each public name lives; imported on first use (PEP 562), so that a reader of one
#: module (the sidecar's row limit, say) does not load the loop and the table parser.
_LAZY = {"MAX_STRIDES": "gaitopt.core.schedule", "PositionLoop": ".loop",
         "FORMAT": ".sidecar", "MAX_ROWS": ".sidecar", "Sidecar": ".sidecar",
         "read_sidecar": ".sidecar",
         **{name: ".table" for name in ("REQUIRED", "Table", "allowed_ranges", "check_ranges",
                                        "load_table", "parse_table", "splice_table",
                                        "table_sha256")}}

__all__ = ["FORMAT", "MAX_ROWS", "MAX_STRIDES", "REQUIRED", "PositionLoop", "Sidecar",
           "Table", "allowed_ranges", "check_ranges", "load_table", "parse_table",
           "read_sidecar", "splice_table", "table_sha256"]


def __getattr__(name: str) -> object:
    if name in _LAZY:
        value = getattr(importlib.import_module(_LAZY[name], __name__), name)
        globals()[name] = value
        return value
    raise AttributeError(f"module 'gaitopt.controller' has no attribute {name!r}")


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
