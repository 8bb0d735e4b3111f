"""The reachable velocities: the steady velocity (vx, vy) of gaits spread over the gait space.

A grid over Am, Om, phim and tp inside the bounds ``gaitopt optimize`` uses
(:func:`gaitopt.optim.limits.limits` of the default problem: the sprawl range, the period
range with the arm motors' speed and the claws' closing time), kept where the sprawl motor
stays within its speed limit (Ns Am omega), simulated by the sweep core
(:func:`gaitopt.sweep.sweep`, 8 steps from rest, as ``gaitopt sweep``). The cloud is computed
once per robot (every value of it, F and C included) and kept in the compile cache folder
(:func:`gaitopt.model.codegen.cache_dir`)/``explore``, keyed by the hash of the robot's
values, the grid, the step count, the gaitopt version and the model's source; a damaged or
foreign file is recomputed, an unwritable folder only costs the recomputation next time.

The motor effort and claw limits are not applied to the cloud (they need a check per gait):
the optimiser, asked for a velocity in the cloud, enforces them and answers with the closest
gait that meets them when the target needs more.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np

from gaitopt import model
from gaitopt.core.errors import OutputError
from gaitopt.core.fileio import write_atomic
from gaitopt.core.problem import Problem
from gaitopt.core.robot import RobotParams
from gaitopt.core.version import __version__
from gaitopt.model.codegen import cache_dir
from gaitopt.optim.limits import limits

FORMAT = "gaitopt explore cloud 1"
#: Grid sizes per parameter (Am, Om, phim, tp) and the steps of each simulation.
SHAPE = {"Am": 7, "Om": 9, "phim": 24, "tp": 7}
STEPS = 8
GAIT_COLUMNS = ("Am", "Om", "phim", "tp")


@dataclass
class Cloud:
    """Gaits and their steady velocities.

    Attributes
    ----------
    gaits : ndarray, shape (n, 4)
        Am, Om, phim (deg), tp (s) of each point.
    velocity : ndarray, shape (n, 2)
        Steady velocity (vx, vy), m/s (failed points left out).
    loaded : bool
        Read from the cache (False: computed now).
    path : Path
        The cache file.
    """

    gaits: np.ndarray
    velocity: np.ndarray
    loaded: bool
    path: Path

    def __len__(self) -> int:
        return len(self.velocity)


def cloud_grid(robot: RobotParams) -> np.ndarray:
    """The gaits of the cloud (rows Am, Om, phim deg, tp s) within the robot's bounds."""
    lim = limits(Problem(), robot)
    Am = np.linspace(lim.Am[0], lim.Am[1], SHAPE["Am"])
    Om = np.linspace(lim.Om[0], lim.Om[1], SHAPE["Om"])
    phim = 2 * math.pi * np.arange(SHAPE["phim"]) / SHAPE["phim"]
    tp = np.geomspace(lim.tp[0], lim.tp[1], SHAPE["tp"])
    g = np.array(np.meshgrid(Am, Om, phim, tp, indexing="ij")).reshape(4, -1)
    sprawl_speed = model.peak_motor_speeds(g[0], g[3], robot.N, robot.Ns)["sprawl"]
    ok = ((g[1] - g[0] >= lim.sprawl[0] - 1e-12) & (g[1] + g[0] <= lim.sprawl[1] + 1e-12)
          & (np.asarray(sprawl_speed, float) <= lim.sprawl_speed_max))
    g = g[:, ok]
    return np.vstack([np.degrees(g[:3]), g[3:]]).T


@cache
def _model_source() -> str:
    """SHA-256 of the model's source files: a cloud made by other equations is not reused."""
    root = Path(model.__file__).resolve().parent
    h = hashlib.sha256()
    for f in sorted(root.glob("*.py")):
        h.update(f.name.encode() + f.read_bytes())
    return h.hexdigest()


def cloud_key(robot: RobotParams, grid: np.ndarray) -> str:
    """Hash of everything the cloud depends on."""
    rob = {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot)
           if f.name not in ("source", "sha256", "name")}
    text = json.dumps({"format": FORMAT, "version": __version__, "model": _model_source(),
                       "robot": rob, "steps": STEPS,
                       "grid": hashlib.sha256(np.ascontiguousarray(grid).tobytes()).hexdigest()},
                      sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:20]


def cloud_path(robot: RobotParams) -> Path:
    """The cache file of a robot's cloud."""
    return cache_dir() / "explore" / f"cloud_{cloud_key(robot, cloud_grid(robot))}.npz"


def _read(path: Path, key: str) -> tuple[np.ndarray, np.ndarray] | None:
    try:
        with np.load(path, allow_pickle=False) as data:
            if str(data["key"]) != key or str(data["format"]) != FORMAT:
                return None
            gaits, velocity = np.array(data["gaits"], float), np.array(data["velocity"], float)
        if gaits.ndim != 2 or gaits.shape[1] != 4 or velocity.shape != (len(gaits), 2) \
                or not np.isfinite(velocity).all():
            return None
        return gaits, velocity
    except (OSError, ValueError, KeyError, EOFError):
        return None  # missing, damaged or foreign: recompute


def reachable_cloud(robot: RobotParams, use_cache: bool = True) -> Cloud:
    """The cloud of reachable velocities of a robot (see the module docstring).

    Parameters
    ----------
    robot : RobotParams
        The robot, F and C included.
    use_cache : bool
        Read and write the disk cache.

    Returns
    -------
    Cloud
    """
    from gaitopt.sweep import sweep

    grid = cloud_grid(robot)
    key = cloud_key(robot, grid)
    path = cache_dir() / "explore" / f"cloud_{key}.npz"
    if use_cache:
        found = _read(path, key)
        if found is not None:
            return Cloud(found[0], found[1], True, path)
    res = sweep(dict(zip(GAIT_COLUMNS, grid.T, strict=True)), robot, steps=STEPS, zip=True)
    ok = res.ok & np.isfinite(res.velocity).all(axis=1)
    gaits, velocity = grid[ok], np.asarray(res.velocity)[ok]
    if use_cache:
        try:
            path.parent.mkdir(parents=True, exist_ok=True)
            write_atomic(path, lambda tmp: _save(tmp, key, gaits, velocity))
        except (OSError, OutputError):
            pass  # an unwritable cache only costs the recomputation next time
    return Cloud(gaits, velocity, False, path)


def _save(tmp: Path, key: str, gaits: np.ndarray, velocity: np.ndarray) -> None:
    with open(tmp, "wb") as fh:  # a file object: np.savez adds no suffix to it
        np.savez(fh, format=np.array(FORMAT), key=np.array(key), gaits=gaits,
                 velocity=velocity)


__all__ = ["Cloud", "cloud_grid", "cloud_key", "cloud_path", "reachable_cloud"]
