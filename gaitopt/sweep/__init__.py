"""Parameter sweeps: many gaits simulated at once, written to CSV row by row.

A sweep is a grid over any of the gait parameters (Am, Om, phim in deg; tp in s), the
resistance (F in N, C in N s/m) and the initial body orientation (theta_b0 in deg); the
parameters not swept take their defaults (Am 0, Om -5, phim 180 deg, tp 2 s, the robot's F
and C, theta_b0 0 deg). Every point is one forward simulation from rest
(:func:`gaitopt.simulate`'s compiled RK4 Function, evaluated many columns at a time with
CasADi's ``map`` in threads) and its steady velocity
(:func:`gaitopt.sim.sinusoid.steady_velocity`). A point that cannot be simulated (input outside
the model, such as a degenerate sprawl range, or a diverged integration) is a row with
``success`` false and the reason, never an aborted sweep.

The CSV (one row per point, inputs first, in the grid's order, the last parameter varying
fastest) is written chunk by chunk, each chunk appended with one write and fsync'd, so an
interrupted sweep leaves a valid prefix, which :func:`sweep_to_csv` with ``resume=True``
continues; the result is byte-identical to an uninterrupted run. Chunks can be computed on
a dask.distributed cluster (optional dependency ``gaitopt[dask]``) with the same code.
"""

from .evaluate import default_threads, evaluate_block
from .grid import (
                   DEFAULTS,
                   MAX_POINTS,
                   MAX_STEPS,
                   PARAMS,
                   UNITS,
                   Grid,
                   load_grid_file,
                   make_grid,
                   parse_values,
)
from .run import sweep, sweep_to_csv
from .table import (
                   CHUNK_SIZE,
                   COLUMNS,
                   HEADER,
                   INPUT_COLUMNS,
                   OUTPUT_COLUMNS,
                   SweepResult,
                   format_rows,
)

__all__ = ["CHUNK_SIZE", "COLUMNS", "DEFAULTS", "HEADER", "INPUT_COLUMNS", "MAX_POINTS",
           "MAX_STEPS", "OUTPUT_COLUMNS", "PARAMS", "UNITS", "Grid", "SweepResult",
           "default_threads", "evaluate_block", "format_rows", "load_grid_file", "make_grid",
           "parse_values", "sweep", "sweep_to_csv"]
