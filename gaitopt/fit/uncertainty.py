"""Uncertainty of a least-squares fit: covariance, correlations, identifiability.

At the optimum the covariance of the unknowns is sigma^2 (J^T J)^-1 with sigma^2 =
norm(r)^2 / (m - n) (m residuals, n unknowns), computed in the variables scaled by J's column
norms. Directions the data do not determine at all (a zero eigenvalue of the scaled J^T J,
as for m fitted together with F and C, which enter only as F/m and C/m) get an infinite
variance. A parameter whose relative standard error exceeds
:data:`gaitopt.fit.result.MAX_RELATIVE_STDERR` (25 %) is not identifiable.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gaitopt.fit.parameters import FitParam
from gaitopt.fit.result import MAX_RELATIVE_STDERR

#: Eigenvalues of the scaled J^T J below this fraction of the largest count as zero.
SINGULAR = 1e-12


def covariance(J: np.ndarray, r: np.ndarray, cost: float) -> np.ndarray:
    """sigma^2 (J^T J)^-1 of all unknowns (inf on the directions the data do not determine).

    Parameters
    ----------
    J : ndarray, shape (m, n)
        Jacobian of the residuals at the optimum.
    r : ndarray, shape (m,)
        Residuals at the optimum.
    cost : float
        1/2 norm(r)^2.
    """
    n = J.shape[1]
    dof = max(len(r) - n, 1)
    sigma2 = 2 * cost / dof
    D = np.maximum(np.linalg.norm(J, axis=0), 1e-300)
    A = (J / D).T @ (J / D)
    w, V = np.linalg.eigh(A)
    null = w <= SINGULAR * max(w.max(), 1e-300)
    wi = np.where(null, 0.0, 1.0 / np.where(null, 1.0, w))
    cov = (V * wi) @ V.T * sigma2 / np.outer(D, D)
    # symmetric by construction: the product's two triangles may round differently (BLAS)
    cov = 0.5 * (cov + cov.T)
    if null.any():
        bad = (np.abs(V[:, null]) > 1e-6).any(axis=1)
        cov[bad, :] = np.inf
        cov[:, bad] = np.inf
    return cov


def correlation(cov: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Standard errors (the square roots of the diagonal) and the correlation matrix
    (NaN where a variance is infinite; 1 on the diagonal)."""
    sd = np.sqrt(np.abs(np.diag(cov)))
    with np.errstate(invalid="ignore", divide="ignore"):
        corr = cov / np.outer(sd, sd)
    corr[~np.isfinite(corr)] = np.nan
    np.fill_diagonal(corr, 1.0)
    return sd, corr


def identifiability(specs: Sequence[FitParam], params: dict[str, float],
                    stderr: dict[str, float]) -> tuple[list[str], list[str]]:
    """The parameters the data do not determine, and the warnings to give.

    A parameter is not determined when its relative standard error exceeds 25 % (or its
    value is 0 with a nonzero error); a parameter on one of its physical bounds gets a
    warning that its standard error is not meaningful.

    Returns
    -------
    poor : list of str
        Names of the parameters not determined.
    warnings : list of str
        One-line warnings.
    """
    names = [s.key for s in specs]
    rel = {n: (stderr[n] / abs(v) if v != 0 else math.inf) for n, v in params.items()}
    poor = [n for n in names if not rel[n] <= MAX_RELATIVE_STDERR]
    warnings = []
    if poor:
        pct = ", ".join(f"{n} {100 * rel[n]:.0f} %" if math.isfinite(rel[n]) else f"{n} inf"
                        for n in poor)
        if len(names) > 1:
            singular = any(not math.isfinite(stderr[n]) for n in poor)
            warnings.append(
                f"{' and '.join(names)} are not separately determined by these runs "
                f"(relative standard error {pct}"
                + ("; the Jacobian is singular: the model cannot tell them apart" if singular
                   else "") + "): add a run at another tp, or fit fewer parameters")
        else:
            warnings.append(f"{poor[0]} is not determined by these runs (relative standard "
                            f"error {pct}): add runs or longer recordings")
    for s in specs:
        v = params[s.key]
        if v <= s.lower or v >= s.upper:
            warnings.append(f"{s.key} = {v:g} {s.unit} is on its bound [{s.lower:g}, "
                            f"{s.upper:g}] {s.unit}: its standard error is not meaningful")
    return poor, warnings
