"""The explorer's long work, run in a worker process: the optimiser, the cloud, the export.

The page hands these functions to a one-process pool (:class:`Worker`), so that an IPOPT
solve (about a second), the velocity cloud (about a second once per robot) or an export
never holds up the redraw, and so that CasADi, which builds Functions in no thread-safe way
(:mod:`gaitopt.sim.sinusoid` guards its own builds with a lock), builds the optimiser's NLP in
another process than the one drawing the gaits. Every function takes and returns plain,
picklable data; bad input is an :class:`~gaitopt.core.errors.InputError` with one line.
"""

from __future__ import annotations

import math
import multiprocessing
import os
import signal
from concurrent.futures import Future, ProcessPoolExecutor
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path
from typing import Any, cast

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path
from gaitopt.core.gait import Gait
from gaitopt.core.problem import problem_from_target
from gaitopt.core.robot import RobotParams

#: The worker process's optimisers, one per robot (every value, F and C included).
_OPTIMIZERS: dict[str, Any] = {}
#: Strides of an exported table after its ramp (``gaitopt export``'s default).
EXPORT_STRIDES = 4


def _robot_key(robot: RobotParams) -> str:
    return repr(sorted((k, repr(v)) for k, v in vars(robot).items()))


def optimizer_for(robot: RobotParams) -> Any:
    """The worker's :class:`gaitopt.GaitOptimizer` of ``robot`` (built on first use)."""
    from gaitopt.optim.optimizer import GaitOptimizer

    key = _robot_key(robot)
    if key not in _OPTIMIZERS:
        if len(_OPTIMIZERS) >= 4:
            _OPTIMIZERS.clear()
        _OPTIMIZERS[key] = GaitOptimizer(robot)
    return _OPTIMIZERS[key]


def solution_dict(sol: Any, target: str) -> dict[str, Any]:
    """The parts of a :class:`gaitopt.GaitSolution` the page shows (plain data)."""
    gait = sol.gait.degrees() if sol.gait is not None else None
    return {"status": str(sol.status), "message": " ".join(str(sol.message).split()),
            "target": target, "gait": gait,
            "velocity": [float(v) for v in sol.velocity], "speed": float(sol.speed),
            "heading_deg": float(sol.heading_deg), "stable": bool(sol.stable),
            "floquet": [float(abs(m)) for m in sol.floquet_multipliers],
            "solve_time_s": float(sol.solve_time_s)}


def fastest_on_heading(robot: RobotParams, heading_deg: float) -> dict[str, Any]:
    """The fastest gait on a heading (deg), as ``gaitopt optimize --heading H``."""
    if not math.isfinite(heading_deg):
        raise InputError(f"heading = {heading_deg} deg must be a finite number")
    problem = problem_from_target(heading_deg=float(heading_deg))
    return solution_dict(optimizer_for(robot).solve(problem),
                         f"fastest on heading {heading_deg:.4f} deg")


def gait_for_velocity(robot: RobotParams, vx: float, vy: float) -> dict[str, Any]:
    """The gait of a velocity (m/s), as ``gaitopt optimize --velocity VX VY``."""
    if not (math.isfinite(vx) and math.isfinite(vy)) or math.hypot(vx, vy) == 0:
        raise InputError(f"velocity ({vx}, {vy}) m/s must be finite and not zero")
    problem = problem_from_target(velocity=(float(vx), float(vy)))
    return solution_dict(optimizer_for(robot).solve(problem),
                         f"velocity ({vx:+.4f}, {vy:+.4f}) m/s")


def cloud(robot: RobotParams, use_cache: bool = True) -> dict[str, Any]:
    """The robot's reachable-velocity cloud (:func:`gaitopt.explore.cloud.reachable_cloud`);
    ``use_cache`` False for a robot changed in the page (F, C), which is not kept on disk."""
    from gaitopt.explore.cloud import reachable_cloud

    c = reachable_cloud(robot, use_cache=use_cache)
    return {"gaits": c.gaits, "velocity": c.velocity, "loaded": c.loaded, "path": str(c.path)}


def prepare(robot: RobotParams) -> str:
    """Build the robot's optimiser ahead of the first click; says how long it took."""
    opt = optimizer_for(robot)
    return f"optimiser ready (built in {opt.build_time_s:.2f} s)"


def export_gait(robot: RobotParams, gait_deg: dict[str, float], path: str) -> str:
    """Write the setpoint table and sidecar of a gait, as ``gaitopt export`` does.

    The same table and checks (the robot's ``[limits]``, motor speeds, the hardware check),
    :data:`EXPORT_STRIDES` strides after the ramp at the robot file's rate; a path relative
    to the server's working folder; never an existing file overwritten.

    Returns
    -------
    str
        One line: what was written.

    Raises
    ------
    InputError
        A bad path, an existing table or sidecar, or a gait the export refuses (naming the
        limit).
    """
    from gaitopt import setpoints as face_setpoints  # the public face
    from gaitopt import write_setpoints as face_write

    setpoints, write_setpoints = cast(Any, face_setpoints), cast(Any, face_write)

    text = str(path).strip()
    if not text:
        raise InputError("export path is empty: type a file name ending in .csv")
    p = Path(os.path.expanduser(text))
    if not p.is_absolute():
        p = Path.cwd() / p
    for q in (p, p.with_suffix(".json")):
        if p.suffix.lower() == ".csv" and os.path.lexists(q):
            raise InputError(f"{q} exists: the explorer never overwrites a file; type another "
                             "path")
    check_output_path(p, "export path", (".csv",), force=False)
    gait = Gait.from_degrees(gait_deg["Am"], gait_deg["Om"], gait_deg["phim"], gait_deg["tp"])
    table = setpoints(gait, robot, strides=EXPORT_STRIDES)
    out = write_setpoints(table, p, force=False)
    side = table.sidecar
    return (f"wrote {out} and {out.with_suffix('.json').name}: {side.rows} rows at "
            f"{side.rate_hz:g} Hz, ramp {side.ramp['total_s']:.3f} s, then "
            f"{side.strides} strides")


def _init_worker() -> None:
    """In the worker: Ctrl-C is the server's to handle (no traceback from here)."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    np.seterr(all="ignore")


class Worker:
    """One worker process for the explorer's long work (spawned: no state shared with the
    server's threads); ``submit`` returns a Future."""

    def __init__(self) -> None:
        self._pool = self._new_pool()

    @staticmethod
    def _new_pool() -> ProcessPoolExecutor:
        return ProcessPoolExecutor(max_workers=1, mp_context=multiprocessing.get_context("spawn"),
                                   initializer=_init_worker)

    def submit(self, fn: Any, *args: Any) -> Future:
        """Run ``fn(*args)`` in the worker (a new worker if the last one died: its work in
        progress failed with BrokenProcessPool)."""
        try:
            return self._pool.submit(fn, *args)
        except BrokenProcessPool:
            self._pool.shutdown(wait=False, cancel_futures=True)
            self._pool = self._new_pool()
            return self._pool.submit(fn, *args)

    def close(self) -> None:
        """Stop the worker now, work in progress dropped."""
        processes = list(getattr(self._pool, "_processes", {}).values())
        self._pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            if proc.is_alive():
                proc.terminate()
        for proc in processes:
            proc.join(5)


__all__ = ["EXPORT_STRIDES", "Worker", "cloud", "export_gait", "fastest_on_heading",
           "gait_for_velocity", "optimizer_for", "prepare", "solution_dict"]
