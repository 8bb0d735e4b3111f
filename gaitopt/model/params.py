"""The model's parameter vector: named entries, one place to add a parameter.

Every CasADi Function of the model takes one parameter vector ``p``: the gait parameters
(Am, Om, phim, tp) followed by the physical parameters of the robot file that enter the
equations (m, Rg, a, alpha, ln, l1, l2, g, F, C, eps). Code reads entries by name
(:func:`unpack`, :data:`INDEX`), never by position, so adding a parameter touches only the
tuples below (and the robot file's schema).
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

import numpy as np

from gaitopt.core.gait import Gait
from gaitopt.core.robot import RobotParams

#: Names of the gait parameters (rad, rad, rad, s), in vector order.
GAIT_NAMES: tuple[str, ...] = ("Am", "Om", "phim", "tp")
#: Names of the physical parameters (SI units, alpha in rad), in vector order; each is an
#: attribute of :class:`gaitopt.core.robot.RobotParams`.
PHYS_NAMES: tuple[str, ...] = ("m", "Rg", "a", "alpha", "ln", "l1", "l2", "g", "F", "C", "eps")
#: The whole parameter vector: gait parameters, then physical parameters.
PARAM_NAMES: tuple[str, ...] = GAIT_NAMES + PHYS_NAMES
N_PARAM = len(PARAM_NAMES)
N_GAIT = len(GAIT_NAMES)
#: Position of each named parameter in the vector.
INDEX: dict[str, int] = {name: i for i, name in enumerate(PARAM_NAMES)}
#: Slices of the gait and the physical parameters.
GAIT = slice(0, N_GAIT)
PHYS = slice(N_GAIT, N_PARAM)


def unpack(p: Any) -> dict[str, Any]:
    """The entries of a parameter vector (CasADi or numpy) by name."""
    return {name: p[i] for i, name in enumerate(PARAM_NAMES)}


def phys_vector(robot: RobotParams, **overrides: float) -> np.ndarray:
    """The physical part of the parameter vector from a robot (SI), some entries replaced."""
    for key in overrides:
        if key not in PHYS_NAMES:
            raise KeyError(f"{key!r} is not a physical model parameter ({', '.join(PHYS_NAMES)})")
    return np.array([float(overrides.get(n, getattr(robot, n))) for n in PHYS_NAMES])


def param_vector(gait: Gait, robot: RobotParams) -> np.ndarray:
    """The parameter vector of one gait on one robot (:data:`PARAM_NAMES`, SI units)."""
    return np.concatenate([[gait.Am, gait.Om, gait.phim, gait.tp], phys_vector(robot)])


def param_columns(gait_columns: np.ndarray, robot: RobotParams,
                  phys_columns: Mapping[str, np.ndarray] | None = None) -> np.ndarray:
    """Parameter vectors of many gaits as the columns of a (N_PARAM, n) array.

    Parameters
    ----------
    gait_columns : ndarray, shape (4, n)
        Am, Om, phim (rad) and tp (s) of each gait.
    robot : RobotParams
        The physical parameters of every column ...
    phys_columns : mapping, optional
        ... except these, given per column (e.g. ``{"F": F, "C": C}``, shape (n,) each).
    """
    gait_columns = np.asarray(gait_columns, dtype=float).reshape(N_GAIT, -1)
    n = gait_columns.shape[1]
    P = np.empty((N_PARAM, n))
    P[GAIT] = gait_columns
    P[PHYS] = phys_vector(robot)[:, None]
    for name, values in (phys_columns or {}).items():
        if name not in PHYS_NAMES:
            raise KeyError(f"{name!r} is not a physical model parameter")
        P[INDEX[name]] = values
    return P
