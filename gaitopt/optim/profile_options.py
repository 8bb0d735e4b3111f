"""The options of the free-form and energy/wall-force optimisation, checked by name.

Light on purpose (no CasADi): the command line reads the choices and defaults from here
before any NLP is built.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.core.freeform import K_MAX
from gaitopt.core.problem import Problem

#: The objectives (``--objective``).
OBJECTIVES = ("speed", "energy", "wall-force")
#: Default least crank rate, as a multiple of its mean 2 pi / tp (``--min-crank-rate``).
DEFAULT_CRANK_RATE_MIN = 0.25
#: Default number of harmonics of a free-form profile (``--harmonics``).
DEFAULT_HARMONICS = 4


def check_objective(objective: str, problem: Problem) -> None:
    """Raise InputError unless the objective is known and, for energy and wall force, the
    problem has a target speed."""
    if objective not in OBJECTIVES:
        raise InputError(f"--objective must be one of {', '.join(OBJECTIVES)}, got "
                         f"{objective!r}")
    if objective != "speed" and problem.speed is None:
        raise InputError(f"--objective {objective} needs a target speed (--speed M_S): the "
                         f"least {'energy' if objective == 'energy' else 'peak wall force'} "
                         "at that speed along the heading")


def check_harmonics(harmonics: Any) -> int:
    """K as an int in 1..K_MAX (InputError naming ``--harmonics``)."""
    if isinstance(harmonics, bool) or not isinstance(harmonics, (int, np.integer)) \
            or not 1 <= harmonics <= K_MAX:
        raise InputError(f"--harmonics K = {harmonics!r} must be an integer in 1..{K_MAX} "
                         "(the bound of a free-form profile)")
    return int(harmonics)


def check_crank_rate(rate: Any) -> float:
    """The least crank rate as a float in [0, 1) (InputError naming ``--min-crank-rate``)."""
    if isinstance(rate, bool) or not isinstance(rate, (int, float)) or not 0 <= rate < 1:
        raise InputError(f"--min-crank-rate = {rate!r} must be a number in [0, 1) (the "
                         "crank's slowest rate as a multiple of its mean)")
    return float(rate)


__all__ = ["DEFAULT_CRANK_RATE_MIN", "DEFAULT_HARMONICS", "OBJECTIVES", "check_crank_rate",
           "check_harmonics", "check_objective"]
