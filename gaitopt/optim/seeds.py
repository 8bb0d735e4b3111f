"""Starts of the optimiser: a coarse sweep of forward simulations, the best distinct points.

The gait landscape is multi-modal (phim is periodic, left and right are mirror images, tp
resonates), so IPOPT is started from several seeds: the best-scoring points of a coarse grid
of gaits within the limits, each turned into a full decision vector (gait and node states)
by a forward simulation on the transcription's own grid. :class:`Start` is one IPOPT start
and its outcome.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from gaitopt import model
from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams
from gaitopt.model.params import param_columns
from gaitopt.model.stance import STEPS_PER_PHASE
from gaitopt.optim.limits import DEG, Limits
from gaitopt.optim.nlp_cache import StrideLayout
from gaitopt.optim.shooting import Transcription
from gaitopt.optim.terms import CONVERGED
from gaitopt.sim.sinusoid import simulate, simulate_batch

#: Seed distance scale per gait parameter (Am, Om, phim rad; tp s): closer seeds are duplicates.
SEED_SCALE = {"Am": 10 * DEG, "Om": 10 * DEG, "phim": 60 * DEG, "tp": 0.3}
SEED_STEPS = 8  # steps of each seeding simulation
SWEEP_CHUNK = 256  # gaits per batch call of the seeding sweep (the progress bar moves between)


@dataclass
class Start:
    """One IPOPT start and its outcome.

    Attributes
    ----------
    seed : ndarray, shape (4,)
        The seed gait (Am, Om, phim rad; tp s).
    converged : bool
        IPOPT reported success (or an acceptable level).
    status : str
        IPOPT's return status, or why no solve was made.
    iterations : int
        IPOPT iterations.
    objective : float
        Objective value at the end.
    z : ndarray or None
        Decision vector at the end.
    par : ndarray or None
        NLP parameter vector of the solve.
    lam_g, lam_x : ndarray or None
        IPOPT's multipliers of the constraints and of the variable bounds.
    bounds : dict
        The variable and constraint bounds of the solve (lbx, ubx, lbg, ubg).
    """

    seed: np.ndarray
    converged: bool = False
    status: str = ""
    iterations: int = 0
    objective: float = math.inf
    z: np.ndarray | None = None
    par: np.ndarray | None = None
    lam_g: np.ndarray | None = None
    lam_x: np.ndarray | None = None
    bounds: dict = field(default_factory=dict)

    def arrays(self) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """(z, par, lam_g, lam_x) of a start that IPOPT ran.

        Raises
        ------
        ValueError
            The start was never solved (its seed could not be simulated).
        """
        if self.z is None or self.par is None or self.lam_g is None or self.lam_x is None:
            raise ValueError(f"this start was not solved ({self.status or 'no solve'})")
        return self.z, self.par, self.lam_g, self.lam_x


def ipopt_run(ipopt: Any, start: dict[str, np.ndarray], seed: np.ndarray) -> Start:
    """Run ``ipopt`` from ``start`` (x0, p, the bounds and optionally the multipliers) and
    say where it ended (the start of gait ``seed``)."""
    out = ipopt(**start)
    st = ipopt.stats()
    bounds = {k: start[k] for k in ("lbx", "ubx", "lbg", "ubg")}
    return Start(seed=seed, converged=st["return_status"] in CONVERGED,
                 status=st["return_status"], iterations=int(st["iter_count"]),
                 objective=float(out["f"]), z=np.array(out["x"]).ravel(), par=start["p"],
                 lam_g=np.array(out["lam_g"]).ravel(), lam_x=np.array(out["lam_x"]).ravel(),
                 bounds=bounds)


def seed_grid(lim: Limits, robot: RobotParams) -> np.ndarray:
    """A coarse grid of gaits (rows Am, Om, phim, tp) within the limits, shape (n, 4)."""
    Ams = np.linspace(lim.Am[0], lim.Am[1], 5)
    Oms = np.linspace(lim.Om[0], lim.Om[1], 7)
    span = min(lim.phim[1] - lim.phim[0], 2 * math.pi)
    phims = lim.phim[0] + span * np.arange(8) / (8 if span >= 2 * math.pi else 7)
    tps = np.geomspace(lim.tp[0], lim.tp[1], 5)
    grid = np.array(np.meshgrid(Ams, Oms, phims, tps, indexing="ij")).reshape(4, -1).T
    g = dict(zip(model.GAIT_NAMES, grid.T))
    sprawl_speed = model.peak_motor_speeds(g["Am"], g["tp"], robot.N, robot.Ns)["sprawl"]
    ok = ((g["Om"] - g["Am"] >= lim.sprawl[0] - 1e-12)
          & (g["Om"] + g["Am"] <= lim.sprawl[1] + 1e-12)
          & (sprawl_speed <= lim.sprawl_speed_max))
    return grid[ok]


def simulate_on_grid(gait: np.ndarray, robot: RobotParams, nodes: int,
                     steps: int = SEED_STEPS):
    """Forward simulation sampled at the transcription's node times (SimResult)."""
    return simulate(Gait(*gait), robot, steps=steps, samples=nodes,
                    substeps=STEPS_PER_PHASE // nodes)


def sweep_velocities(grid: np.ndarray, robot: RobotParams, nodes: int,
                     progress: Callable[[int, int, str], None] | None = None) -> np.ndarray:
    """Steady velocity (m/s) of each grid gait, NaN where the simulation failed; (n, 2)."""
    vel = np.full((len(grid), 2), np.nan)
    for i0 in range(0, len(grid), SWEEP_CHUNK):  # the batch core, a chunk at a time
        block = np.asarray(grid[i0:i0 + SWEEP_CHUNK], float)
        if progress:
            progress(i0, len(grid), "seeding sweep")
        vel[i0:i0 + len(block)] = simulate_batch(
            param_columns(block.T, robot), 0.0, steps=SEED_STEPS, robot=robot, samples=nodes,
            substeps=STEPS_PER_PHASE // nodes).velocity
    return vel


def pick(grid: np.ndarray, score: np.ndarray, k: int) -> list[np.ndarray]:
    """The k best-scoring grid points, skipping near-duplicates (:data:`SEED_SCALE`)."""
    scale = np.array([SEED_SCALE[n] for n in model.GAIT_NAMES])
    i_phim = model.GAIT_NAMES.index("phim")
    chosen: list[np.ndarray] = []

    def distance(a: np.ndarray, b: np.ndarray) -> float:
        diff = np.abs(a - b)
        diff[i_phim] = abs((a[i_phim] - b[i_phim] + math.pi) % (2 * math.pi) - math.pi)
        return float(np.max(diff / scale))

    for i in np.argsort(-score):
        if not np.isfinite(score[i]):
            break
        if all(distance(grid[i], c) > 1 for c in chosen):
            chosen.append(grid[i])
        if len(chosen) == k:
            break
    return chosen


def initial_guess(gait: np.ndarray, robot: RobotParams, tr: Transcription | StrideLayout
                  ) -> np.ndarray | None:
    """Decision vector from a forward simulation: the node states of its last stride.

    Returns None when the simulation fails.
    """
    return guess_from(simulate_on_grid(gait, robot, tr.nodes), gait, tr)


def guess_from(res: Any, gait: np.ndarray, tr: Transcription | StrideLayout
               ) -> np.ndarray | None:
    """The decision vector of :func:`initial_guess` from its simulation ``res`` (SimResult)."""
    m = tr.nodes
    if not res.success:
        return None
    X = np.vstack([res.theta, res.theta_dot])
    per = m + 1  # each step's samples, its start included
    last = SEED_STEPS - 2  # the last stride: steps 7 (left) and 8 (right)
    left, right = X[:, last * per:last * per + m], X[:, (last + 1) * per:(last + 1) * per + m]
    return tr.join(gait, left, right)
