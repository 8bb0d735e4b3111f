"""Running a sweep: chunks in order (locally or on dask), into memory or a resumable CSV."""


from __future__ import annotations

import itertools
import os
import time
import warnings
from collections.abc import Callable, Iterator, Mapping
from pathlib import Path
from typing import Any

import numpy as np

from gaitopt.core.errors import InputError, OutputError
from gaitopt.core.fileio import (
    check_output_path,
    fmt,
    is_device,
    open_device,
    output_error,
    write_fd,
    write_text_atomic,
)
from gaitopt.core.progress import duration
from gaitopt.core.robot import RobotParams, load_robot

from .evaluate import default_threads, evaluate_block
from .grid import MAX_STEPS, Grid, make_grid
from .record import check_resume, fingerprint, record_path, write_record
from .table import CHUNK_SIZE, HEADER, SweepResult, append_rows, format_rows, read_prefix


# ------------------------------------------------------------------------ chunk scheduling
def check_settings(steps: int, chunk_size: int, threads: int, cli: bool = False) -> None:
    """Raise InputError for a step count, chunk size or thread count out of range."""
    for name, v, lo, hi in (("steps", steps, 1, MAX_STEPS), ("chunk_size", chunk_size, 1, 100_000),
                            ("threads", threads, 1, 256)):
        if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not lo <= v <= hi:
            shown = "--" + name.replace("_", "-") if cli else name
            raise InputError(f"{shown} must be an integer in {lo}..{hi}, got {fmt(v)}")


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
        raise InputError(NO_DASK) from None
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


#: Seconds per stance phase of one sweep point on one thread: the compiled RK4 stride mapped
#: over a chunk (8.4 us in the benchmark on the quiet 2-core development machine, 10,000
#: gaits x 8 steps in 0.67 s, BENCHMARKS.md; 25-50 us on it under a load of 4). The rough
#: estimate; a sweep it puts above a tenth of an hour is timed on a sample of its points.
POINT_STEP_S = 1.2e-5
#: A sweep whose estimate exceeds this (s) says so before it starts.
LONG_SWEEP_S = 3600.0
#: Points of the grid timed for the estimate of a long sweep (evenly spread over it).
SAMPLE_POINTS = 64


class LongSweepWarning(UserWarning):
    """A sweep is estimated to take more than :data:`LONG_SWEEP_S` (an hour)."""


def estimate_seconds(points: int, steps: int, threads: int) -> float:
    """Rough time of ``points`` sweep points of ``steps`` steps on ``threads`` threads, s
    (:data:`POINT_STEP_S` per point and step on one thread; no more threads than CPUs)."""
    return points * steps * POINT_STEP_S / max(1, min(int(threads), default_threads()))


def measured_estimate(grid: Grid, robot: RobotParams, steps: int, threads: int,
                      start: int = 0) -> float:
    """Time of the points ``start``.. of a sweep, s, from timing :data:`SAMPLE_POINTS` of them
    (evenly spread, so invalid and valid points count as they come) on this machine now,
    after a one-point warm-up (the compiled units loaded)."""
    n = len(grid) - start
    if n <= 0:
        return 0.0
    idx = np.unique(np.linspace(start, len(grid) - 1, min(n, SAMPLE_POINTS)).astype(np.int64))
    sample = np.hstack([grid.block(int(i), int(i) + 1) for i in idx])
    evaluate_block(sample[:, :1], robot, 1, 1)
    t0 = time.perf_counter()
    evaluate_block(sample, robot, steps, threads)
    return (time.perf_counter() - t0) * n / len(idx)


def announce_estimate(grid: Grid, robot: RobotParams, steps: int, threads: int,
                      start: int = 0, dask_client: Any = None) -> float | None:
    """The estimated time of a local sweep from point ``start`` on (s; None on dask, whose
    size is unknown): rough (:func:`estimate_seconds`), or measured
    (:func:`measured_estimate`) when the rough one exceeds a tenth of
    :data:`LONG_SWEEP_S`. Above :data:`LONG_SWEEP_S` a :class:`LongSweepWarning` says so
    before the work starts."""
    if dask_client is not None:
        return None
    points = len(grid) - start
    est = estimate_seconds(points, steps, threads)
    if est > LONG_SWEEP_S / 10:
        est = measured_estimate(grid, robot, steps, threads, start)
    if est > LONG_SWEEP_S:
        warnings.warn(f"gaitopt sweep: {points} points x {steps} steps are estimated to take "
                      f"about {duration(est)}, more than an hour, on "
                      f"{min(int(threads), default_threads())} thread(s) (timed on "
                      f"{min(points, SAMPLE_POINTS)} of them); Ctrl-C stops it and --resume "
                      "(resume=True) continues it from the rows written", LongSweepWarning,
                      stacklevel=3)
    return est


NO_DASK = ("dask is not installed: the --dask option (dask_client) needs dask.distributed, "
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
    from gaitopt.core.progress import Progress

    robot = load_robot() if robot is None else robot
    g = grid if isinstance(grid, Grid) else make_grid(grid, robot, zip=zip)
    threads = default_threads() if threads is None else threads
    check_settings(steps, chunk_size, threads)
    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    estimate = announce_estimate(g, robot, steps, threads, 0, dask_client)
    with Progress(len(g), "sweep", enabled=progress, estimate_s=estimate) as bar:
        for i0, i1, _, v, r in _chunks(g, robot, steps, 0, chunk_size, threads, dask_client):
            velocity[i0:i1], reasons[i0:i1] = v, r
            bar.update(i1 - i0)
    return SweepResult(g, velocity, reasons, steps, robot)


def _check_failed_rows(path: Path, grid: Grid, robot: RobotParams, steps: int,
                       reasons: list[str]) -> None:
    """Recompute the kept failed rows: their reasons (free text) must be this sweep's.

    A failed row's reason cannot be checked by its form alone; most failures are invalid
    inputs found without simulating, so this costs little.
    """
    failed = [i for i, r in enumerate(reasons) if r]
    for i0 in range(0, len(failed), CHUNK_SIZE):
        idx = failed[i0:i0 + CHUNK_SIZE]
        block = np.hstack([grid.block(i, i + 1) for i in idx])
        _, mine = evaluate_block(block, robot, steps, 1)
        for i, want in zip(idx, mine):
            if want != reasons[i]:
                raise InputError(f"--resume: row {i + 1} (line {i + 2}) of {str(path)!r}: its "
                                 "failure reason is not this sweep's: the file is damaged or "
                                 "was made with other settings")


def _sweep_into_device(p: Path, g: Grid, robot: RobotParams, steps: int, chunk_size: int,
                       threads: int, dask_client: Any, progress: bool | None,
                       on_chunk: Callable[[int, int], None] | None) -> SweepResult:
    """A sweep written into a device or FIFO (``-o /dev/stdout``): opened once, the header
    and the rows chunk by chunk, no settings record (nothing can sit beside a device) and
    so no resume."""
    from gaitopt.core.progress import Progress

    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    estimate = announce_estimate(g, robot, steps, threads, 0, dask_client)
    fd = open_device(p)
    try:
        write_fd(fd, HEADER.encode("utf-8"), p)
        with Progress(len(g), "sweep", enabled=progress, estimate_s=estimate) as bar:
            for i0, i1, block, v, r in _chunks(g, robot, steps, 0, chunk_size, threads,
                                               dask_client):
                write_fd(fd, format_rows(block, v, r).encode("utf-8"), p)
                velocity[i0:i1], reasons[i0:i1] = v, r
                bar.update(i1 - i0)
                if on_chunk is not None:
                    on_chunk(i1, len(g))
    finally:
        os.close(fd)
    return SweepResult(g, velocity, reasons, steps, robot)


def sweep_to_csv(path: str | Path, grid: Mapping[str, object] | Grid,
                 robot: RobotParams | None = None, steps: int = 8, *, zip: bool = False,
                 resume: bool = False, force: bool = False, chunk_size: int = CHUNK_SIZE,
                 threads: int | None = None, dask_client: Any = None,
                 progress: bool | None = False,
                 on_chunk: Callable[[int, int], None] | None = None) -> tuple[SweepResult, int]:
    """Run a sweep into a CSV file, chunk by chunk, resumable.

    The header is written atomically, then the settings record beside it (``FILE.json``,
    :mod:`gaitopt.sweep.record`: robot file hash, steps, default F and C, integrator, grid),
    then each chunk's rows are appended with one write and fsync'd, so an interruption
    leaves the header and whole rows (at worst a partial last line, which ``resume`` drops).
    With ``resume`` the rows present are checked (each must be its grid point's, as gaitopt
    writes it), the settings record must match the current settings, and the last row is
    recomputed; then the rows are kept and the rest computed and appended. The final file
    is byte-identical to an uninterrupted run's (:meth:`SweepResult.to_csv`).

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
        Bad grid or setting, bad path, an existing file (or settings record) without
        ``force`` or ``resume``, a file to resume that another sweep or other settings made,
        or a damaged row in it (named); the file is then untouched.
    OutputError
        A file cannot be written (full disk...); the rows written so far are kept.
    """
    from gaitopt.core.progress import Progress

    if resume and force:
        raise InputError("--resume and --force cannot be combined")
    robot = load_robot() if robot is None else robot
    g = grid if isinstance(grid, Grid) else make_grid(grid, robot, zip=zip)
    threads = default_threads() if threads is None else threads
    check_settings(steps, chunk_size, threads)
    p = check_output_path(path, "-o", (".csv",), force=force or resume)
    if is_device(p):
        if resume:
            raise InputError(f"--resume: -o {str(p)!r} is a device or FIFO, not a sweep file "
                             "to continue")
        return _sweep_into_device(p, g, robot, steps, chunk_size, threads, dask_client,
                                  progress, on_chunk), 0
    check_output_path(record_path(p), "settings record", (".json",), force=force or resume)
    current = fingerprint(g, robot, steps)
    velocity = np.full((len(g), 2), np.nan)
    reasons = [""] * len(g)
    kept, nbytes = 0, 0
    if resume and p.exists():
        kept, nbytes, v, r = read_prefix(p, g)
        check_resume(p, current, kept)
        _check_failed_rows(p, g, robot, steps, r)
        velocity[:kept], reasons[:kept] = v, r
        if kept and not r[-1]:  # (a failed last row was recomputed just above)
            last = evaluate_block(g.block(kept - 1, kept), robot, steps, 1)
            mine = format_rows(g.block(kept - 1, kept), *last)
            theirs = format_rows(g.block(kept - 1, kept), v[-1:], r[-1:])
            if mine != theirs:
                raise InputError(f"--resume: row {kept} of {str(p)!r} differs from its "
                                 "recomputation: it was made with another robot or --steps")
        elif not kept:
            write_record(p, current)  # a header-only file: its record may be another run's
        try:
            with open(p, "r+b") as fh:  # drop a partial last line
                fh.truncate(nbytes)
        except OSError as exc:
            raise output_error(p, exc) from None
    else:
        write_text_atomic(p, HEADER)  # the header first, then the record: see sweep.record
        write_record(p, current)
    estimate = announce_estimate(g, robot, steps, threads, kept, dask_client)
    try:
        fd = os.open(p, os.O_WRONLY | os.O_APPEND)
    except OSError as exc:
        raise output_error(p, exc) from None
    try:
        with Progress(len(g), "sweep", enabled=progress, estimate_s=estimate) as bar:
            bar.update(kept)
            for i0, i1, block, v, r in _chunks(g, robot, steps, kept, chunk_size, threads,
                                               dask_client):
                try:
                    append_rows(fd, format_rows(block, v, r))
                except OSError as exc:
                    raise OutputError(f"cannot write {str(p)!r}: {exc.strerror}; the {i0} rows "
                                      "before are kept: rerun with --resume") from None
                velocity[i0:i1], reasons[i0:i1] = v, r
                bar.update(i1 - i0)
                if on_chunk is not None:
                    on_chunk(i1, len(g))
    finally:
        os.close(fd)
    return SweepResult(g, velocity, reasons, steps, robot), kept
