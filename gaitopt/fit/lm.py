"""A bounded Levenberg-Marquardt solver for small nonlinear least-squares problems.

Minimises 1/2 norm(r(z))^2 over a box lo <= z <= hi with the exact Jacobian J(z) supplied by
the caller (here: CasADi's forward sensitivities through the simulation). Each iteration
solves the damped Gauss-Newton system (J^T J + lambda D^2) dz = -J^T r in the variables
scaled by D = the running maximum of J's column norms (Moré's scaling), with the variables
that sit on a bound and are pushed outwards held there, and projects the step onto the
box. Steps that do not reduce the cost, or at which the model cannot be evaluated, are
rejected and the damping raised.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

import numpy as np

#: Residual function: z -> (r, J), or None where the model cannot be evaluated.
ResidualFn = Callable[[np.ndarray], "tuple[np.ndarray, np.ndarray] | None"]


@dataclass
class LMResult:
    """Outcome of :func:`levenberg_marquardt`.

    Attributes
    ----------
    z : ndarray
        The solution (or the last accepted point).
    r, J : ndarray
        Residuals and Jacobian at z.
    cost : float
        1/2 norm(r)^2.
    converged : bool
        A convergence test was met.
    message : str
        Which test was met, or why the solver stopped.
    iterations : int
        Iterations made (accepted and rejected steps).
    evaluations : int
        Residual and Jacobian evaluations.
    """

    z: np.ndarray
    r: np.ndarray
    J: np.ndarray
    cost: float
    converged: bool
    message: str
    iterations: int
    evaluations: int


def levenberg_marquardt(fun: ResidualFn, z0: np.ndarray, lo: np.ndarray, hi: np.ndarray,
                        max_iter: int = 100, ftol: float = 1e-10, xtol: float = 1e-10,
                        gtol: float = 1e-8,
                        stop: Callable[[int, float, float], str] | None = None
                        ) -> LMResult | None:
    """Minimise 1/2 norm(fun(z)[0])^2 on [lo, hi] from z0.

    Parameters
    ----------
    fun : callable
        ``z -> (r, J)`` (residuals, shape (m,); Jacobian, shape (m, n)), or None where the
        model cannot be evaluated.
    z0, lo, hi : ndarray, shape (n,)
        Start and bounds (z0 is clipped into them; +-inf for none).
    max_iter : int
        Most iterations.
    ftol, xtol, gtol : float
        Convergence: relative reduction of the cost (actual and predicted) below ftol;
        relative scaled step below xtol; largest scaled, projected gradient component
        (cosine between r and J's columns) below gtol; or, when no step reduces the cost any
        more, a Gauss-Newton step that would reduce it by less than ftol (the cost is then
        at its rounding level).

    Returns
    -------
    LMResult or None
        None when the model cannot be evaluated at z0.
    """
    z = np.clip(np.asarray(z0, dtype=float), lo, hi)
    out = fun(z)
    if out is None:
        return None
    r, J = out
    cost = 0.5 * float(r @ r)
    D = np.maximum(np.linalg.norm(J, axis=0), 1e-12)
    lam, nev, it = 1e-3, 1, 0
    message, converged = f"maximum number of iterations ({max_iter}) reached", False
    while it < max_iter:
        it += 1
        D = np.maximum(D, np.linalg.norm(J, axis=0))
        g = J.T @ r
        at_lo, at_hi = (z <= lo) & (g > 0), (z >= hi) & (g < 0)
        free = ~(at_lo | at_hi)  # variables not held on a bound
        rn = np.sqrt(2 * cost)
        gs = np.abs(g[free] / D[free]) / max(rn, 1e-300)
        if rn == 0 or gs.size == 0 or gs.max() <= gtol:
            message, converged = "gradient at the tolerance (a stationary point)", True
            break
        Js = J[:, free] / D[free]
        A = Js.T @ Js
        b = -(Js.T @ r)
        try:  # what the undamped Gauss-Newton step promises (for the rounding-level test)
            gn_red = 0.5 * float(b @ np.linalg.lstsq(A, b, rcond=None)[0])
        except np.linalg.LinAlgError:
            gn_red = np.inf
        if stop is not None:
            why = stop(it, cost, cost - gn_red)
            if why:
                message = why
                break
        while True:
            try:
                ds = np.linalg.solve(A + lam * np.eye(len(b)), b)
            except np.linalg.LinAlgError:
                lam *= 10
                continue
            dz = np.zeros_like(z)
            dz[free] = ds / D[free]
            z_new = np.clip(z + dz, lo, hi)
            step = z_new - z
            pred_red = -(g @ step) - 0.5 * float(np.sum((J @ step) ** 2))
            trial = fun(z_new)
            nev += 1
            if trial is not None:
                r_new, J_new = trial
                cost_new = 0.5 * float(r_new @ r_new)
            else:
                cost_new = np.inf
            if cost_new < cost:
                break
            lam *= 4
            if lam > 1e16:
                if gn_red <= ftol * cost:
                    return LMResult(z, r, J, cost, True, "no step reduces the sum of squares "
                                    "below its rounding level (a stationary point)", it, nev)
                return LMResult(z, r, J, cost, False, "no step reduces the residual (the "
                                "damping reached 1e16)", it, nev)
            it += 1
            if it >= max_iter:
                return LMResult(z, r, J, cost, False,
                                f"maximum number of iterations ({max_iter}) reached", it, nev)
        act_red = cost - cost_new
        rho = act_red / pred_red if pred_red > 0 else 0.0
        lam = lam / 3 if rho > 0.75 else (lam * 2 if rho < 0.25 else lam)
        lam = max(lam, 1e-12)
        zs_norm = np.linalg.norm(z * D)
        step_s = np.linalg.norm(step * D)
        z, r, J, cost = z_new, r_new, J_new, cost_new
        if act_red <= ftol * cost and pred_red <= ftol * cost and rho <= 2:
            message, converged = "relative reduction of the sum of squares below ftol", True
            break
        if step_s <= xtol * (zs_norm + xtol):
            message, converged = "relative step below xtol", True
            break
    return LMResult(z, r, J, cost, converged, message, it, nev)
