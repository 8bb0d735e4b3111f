"""Parameter sweeps: many gaits simulated at once, written to CSV row by row.

A sweep is a grid over any of the gait parameters (Am, Om, phim in deg; tp in s), the
resistance (F in N, C in N s/m) and the initial body orientation (theta_b0 in deg); the
parameters not swept take their defaults (Am 0, Om -5, phim 180 deg, tp 2 s, the robot's F
and C, theta_b0 0 deg). Every point is one forward simulation from rest
(:func:`gaitopt.simulate`'s compiled RK4 Function, evaluated many columns at a time with
CasADi's ``map`` in threads) and its steady velocity
(:func:`gaitopt.simulation.steady_velocity`). A point that cannot be simulated (input outside
the model, such as a degenerate sprawl range, or a diverged integration) is a row with
``success`` false and the reason, never an aborted sweep.

The CSV (one row per point, inputs first, in the grid's order, the last parameter varying
fastest) is written chunk by chunk, each chunk appended with one write and fsync'd, so an
interrupted sweep leaves a valid prefix, which :func:`sweep_to_csv` with ``resume=True``
continues; the result is byte-identical to an uninterrupted run. Chunks can be computed on
a dask.distributed cluster (optional dependency ``gaitopt[dask]``) with the same code.
"""

from __future__ import annotations

import itertools
import os
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from .errors import InputError
from .fileio import check_output_path, write_text_atomic
from .robot import RobotParams, load_robot
from .sweep_eval import default_threads, evaluate_block
from .sweep_grid import (DEFAULTS, MAX_POINTS, MAX_STEPS, PARAMS, UNITS, Grid, load_grid_file,
                         make_grid, parse_values)
from .sweep_plot import plot_sweep
from .sweep_table import (CHUNK_SIZE, COLUMNS, HEADER, INPUT_COLUMNS, OUTPUT_COLUMNS,
                          SweepResult, _append, _read_prefix, format_rows)

__all__ = ["CHUNK_SIZE", "COLUMNS", "DEFAULTS", "HEADER", "INPUT_COLUMNS", "MAX_POINTS",
           "MAX_STEPS", "OUTPUT_COLUMNS", "PARAMS", "UNITS", "Grid", "SweepResult",
           "default_threads", "evaluate_block", "format_rows", "load_grid_file", "make_grid",
           "parse_values", "plot_sweep", "sweep", "sweep_to_csv"]


# ------------------------------------------------------------------------ chunk scheduling
def _check_settings(steps: int, chunk_size: int, threads: int, cli: bool = False) -> None:
    for name, v, lo, hi in (("steps", steps, 1, MAX_STEPS), ("chunk_size", chunk_size, 1, 100_000),
                            ("threads", threads, 1, 256)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            shown = "--" + name.replace("_", "-") if cli else name
            raise InputError(f"{shown} must be an integer in {lo}..{hi}, got {v!r}")


def _chunks(grid: Grid, robot: RobotParams, steps: int, start: int, chunk_size: int,
            threads: int, dask_client: Any = None
            ) -> Iterator[tuple[int, int, np.ndarray, np.ndarray, list[str]]]:
    """Yield (i0, i1, inputs, velocity, reasons) for the chunks from ``start`` on, in order."""
    bounds = [(i0, min(i0 + chunk_size, len(grid))) for i0 in range(start, len(grid), chunk_size)]
    if dask_client is None:
        for i0, i1 in bounds:
            block = grid.block(i0, i1)
            yield (i0, i1, block, *evaluate_block(block, robot, steps, threads))
        return
    try:
        from distributed import as_completed
    except ImportError:
        raise InputError(_NO_DASK) from None
    try:
        window = 2 * max(1, sum(dask_client.nthreads().values())) + 2
    except Exception:  # noqa: BLE001 - an unusual client: a fixed window
        window = 8
    todo = iter(enumerate(bounds))
    futures: dict[Any, int] = {}

    def submit(ac: Any = None) -> None:
        for k, (i0, i1) in itertools.islice(todo, 1):
            fut = dask_client.submit(evaluate_block, grid.block(i0, i1), robot, steps, 1,
                                     pure=False)
            futures[fut] = k
            if ac is not None:
                ac.add(fut)

    for _ in range(window):
        submit()
    done: dict[int, tuple[np.ndarray, list[str]]] = {}
    nxt = 0
    ac = as_completed(list(futures))
    for fut in ac:
        k = futures.pop(fut)
        done[k] = fut.result()
        submit(ac)
        while nxt in done:
            i0, i1 = bounds[nxt]
            yield (i0, i1, grid.block(i0, i1), *done.pop(nxt))
            nxt += 1


_NO_DASK = ("dask is not installed: the --dask option (dask_client) needs dask.distributed, "
            "pip install 'gaitopt[dask]'")


def sweep(grid: Mapping[str, object] | Grid, robot: RobotParams | None = None, steps: int = 8,
          *, zip: bool = False, chunk_size: int = CHUNK_SIZE, threads: int | None = None,
          dask_client: Any = None, progress: bool | None = False) -> SweepResult:
    """Simulate every point of a parameter grid.

    Parameters
    ----------
    grid : mapping of str to values, or Grid
        Parameter name to values (see :func:`make_grid`): Am, Om, phim in deg, tp in s, F in
        N, C in N s/m, theta_b0 in deg; the others take their defaults.
    robot : RobotParams, optional
        Default: the paper's robot.
    steps : int
        Stance phases per simulation (1..200); the steady velocity leaves the first stride out.
    zip : bool
        Pair the swept lists element by element instead of their Cartesian product.
    chunk_size : int
        Points per compiled call.
    threads : int, optional
        Threads per compiled call; default: the CPUs available.
    dask_client : distributed.Client, optional
        Compute the chunks on this dask cluster (one task per chunk, same code).
    progress : bool or None
        Progress bar on stderr: False off (default), None on a terminal only, True always.

    Returns
    -------
    SweepResult

    Raises
    ------
    InputError
        For a bad grid or setting; a point that cannot be simulated is a failed row instead.
    """
    from .progress import Progress

    robot = load_robot() if robot is None else robot
    g = grid if isinstance(grid, Grid) else make_grid(grid, robot, zip=zip)
    threads = default_threads() if threads is None else threads
    _check_settings(steps, chunk_size, threads)
    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    with Progress(len(g), "sweep", enabled=progress) as bar:
        for i0, i1, _, v, r in _chunks(g, robot, steps, 0, chunk_size, threads, dask_client):
            velocity[i0:i1], reasons[i0:i1] = v, r
            bar.update(i1 - i0)
    return SweepResult(g, velocity, reasons, steps, robot)


def sweep_to_csv(path: str | Path, grid: Mapping[str, object] | Grid,
                 robot: RobotParams | None = None, steps: int = 8, *, zip: bool = False,
                 resume: bool = False, force: bool = False, chunk_size: int = CHUNK_SIZE,
                 threads: int | None = None, dask_client: Any = None,
                 progress: bool | None = False,
                 on_chunk: Callable[[int, int], None] | None = None) -> tuple[SweepResult, int]:
    """Run a sweep into a CSV file, chunk by chunk, resumable.

    The header is written atomically, then each chunk's rows are appended with one write and
    fsync'd, so an interruption leaves the header and whole rows (at worst a partial last
    line, which ``resume`` drops). With ``resume`` the rows present are checked against the
    grid (the inputs of every row, and the last row recomputed, which catches a different
    robot or step count) and kept; the rest are computed and appended. The final file is
    byte-identical to an uninterrupted run's (:meth:`SweepResult.to_csv`).

    Parameters
    ----------
    path : str or Path
        Output CSV (``.csv``).
    grid, robot, steps, zip, chunk_size, threads, dask_client, progress
        As for :func:`sweep`.
    resume : bool
        Continue from the rows already in ``path`` (a missing file starts afresh).
    force : bool
        Overwrite an existing ``path`` (without ``resume``).
    on_chunk : callable, optional
        ``on_chunk(done, total)`` after each chunk is on disk (points done, in all).

    Returns
    -------
    (SweepResult, int)
        All rows, and how many were kept from the existing file.

    Raises
    ------
    InputError
        Bad grid or setting, bad path, an existing file without ``force`` or ``resume``, or
        a file to resume that another sweep made.
    """
    from .progress import Progress

    if resume and force:
        raise InputError("--resume and --force cannot be combined")
    robot = load_robot() if robot is None else robot
    g = grid if isinstance(grid, Grid) else make_grid(grid, robot, zip=zip)
    threads = default_threads() if threads is None else threads
    _check_settings(steps, chunk_size, threads)
    p = check_output_path(path, "-o", (".csv",), force=force or resume)
    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    kept, nbytes = 0, 0
    if resume and p.exists():
        kept, nbytes, v, r = _read_prefix(p, g)
        velocity[:kept], reasons[:kept] = v, r
        if kept:
            last = evaluate_block(g.block(kept - 1, kept), robot, steps, 1)
            mine = format_rows(g.block(kept - 1, kept), *last)
            theirs = format_rows(g.block(kept - 1, kept), v[-1:], r[-1:])
            if mine != theirs:
                raise InputError(f"--resume: row {kept} of {str(p)!r} differs from its "
                                 "recomputation: it was made with another robot or --steps")
        with open(p, "r+b") as fh:  # drop a partial last line
            fh.truncate(nbytes)
    else:
        write_text_atomic(p, HEADER)
    fd = os.open(p, os.O_WRONLY | os.O_APPEND)
    try:
        with Progress(len(g), "sweep", enabled=progress) as bar:
            bar.update(kept)
            for i0, i1, block, v, r in _chunks(g, robot, steps, kept, chunk_size, threads,
                                               dask_client):
                _append(fd, format_rows(block, v, r))
                velocity[i0:i1], reasons[i0:i1] = v, r
                bar.update(i1 - i0)
                if on_chunk is not None:
                    on_chunk(i1, len(g))
    finally:
        os.close(fd)
    return SweepResult(g, velocity, reasons, steps, robot), kept
