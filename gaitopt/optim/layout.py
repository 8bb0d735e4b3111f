"""The gait NLP's decision vector: the gait (Am, Om, phim rad, tp s) then the multiple-
shooting node states of the left and the right stance, (theta rad, theta_dot rad/s) at each
of M nodes, column-major. Shared by the transcription (:mod:`gaitopt.optim.shooting`) and
the compiled NLP loaded from the cache (:mod:`gaitopt.optim.nlp_cache`)."""

from __future__ import annotations

import numpy as np

from gaitopt import model

__all__ = ["join_decision", "split_decision"]


def split_decision(z: np.ndarray, nodes: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """A numeric decision vector as (gait (4,), XL (2, M), XR (2, M)), M = ``nodes``."""
    m, ng = nodes, model.N_GAIT
    z = np.asarray(z, dtype=float).ravel()
    return (z[:ng], z[ng:ng + 2 * m].reshape(2, m, order="F"),
            z[ng + 2 * m:].reshape(2, m, order="F"))


def join_decision(gait: np.ndarray, XL: np.ndarray, XR: np.ndarray) -> np.ndarray:
    """The decision vector of a gait (4,) and node states (2, M) each: inverse of
    :func:`split_decision`."""
    return np.concatenate([np.asarray(gait, float).ravel(), np.ravel(XL, order="F"),
                           np.ravel(XR, order="F")])
