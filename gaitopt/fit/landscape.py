"""The least-squares cost of a calibration over a grid of its parameters (the paper's search).

Ko et al. (2016) chose F and C by simulating a grid of them and keeping the pair with the
least lateral error; :func:`cost_grid` evaluates that cost around a fit, for a contour map.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from gaitopt.core.errors import InputError
from gaitopt.fit.result import FitResult
from gaitopt.fit.solve import Calibration, rotation


def unknowns_of(cal: Calibration, result: FitResult) -> np.ndarray:
    """The unknown vector (SI) of ``cal`` at a fit's parameters and each run's offsets."""
    z = cal.z_start.copy()
    for j, (s, name) in enumerate(zip(cal.specs, cal.names)):
        z[j] = s.to_si(result.params[name])
    for st, r in zip(cal.setups, result.runs):
        c = st.cols
        for key, v in (("offset", r.time_offset_s), ("ox", r.origin_m[0]),
                       ("oy", r.origin_m[1]), ("rot", math.radians(r.rotation_deg))):
            if key in c:
                z[c[key]] = v
    return z


def cost_grid(cal: Calibration, result: FitResult, **axes: Sequence[float]) -> np.ndarray:
    """The least-squares cost 1/2 sum r^2 (m^2) over a grid of the fitted parameters.

    Parameters
    ----------
    cal : Calibration
        The problem that was solved.
    result : FitResult
        Its fit: parameters not on the grid stay at the fit's values, and so do the time
        offsets and rotations; each run's origin is re-solved in closed form (its
        least-squares value) at every point, as a grid search over F and C would.
    **axes : sequence of float
        A fitted parameter (robot-file key and unit) and the values to evaluate, e.g.
        ``F=[2, 3, 4], C=[15, 20, 25]``.

    Returns
    -------
    ndarray
        Shape (len(values) for each axis, in the order given); NaN where the model cannot
        be simulated.
    """
    for name in axes:
        if name not in cal.names:
            raise InputError(f"cost_grid: {name!r} is not a fitted parameter "
                             f"({', '.join(cal.names)})")
    z0 = unknowns_of(cal, result)
    grids = np.meshgrid(*[np.asarray(v, dtype=float) for v in axes.values()], indexing="ij")
    out = np.full(grids[0].shape if grids else (), np.nan)
    keep = slice(0, 1) if cal.method == "lateral" else slice(0, 2)
    for idx in np.ndindex(out.shape):
        z = z0.copy()
        for name, g in zip(axes, grids):
            j = cal.names.index(name)
            z[j] = cal.specs[j].to_si(g[idx])
        trs = cal.trajectories(z)
        if trs is None:
            continue
        total = 0.0
        for s, tr in zip(cal.setups, trs):
            off, origin, phi = cal.nuisance(s, z)
            com = tr.at(s.run.recording.t - off, sensitivities=False)[0] @ rotation(phi)[0].T
            d = s.run.recording.xy - com
            d = d - (d.mean(axis=0) if s.run.origin is None else origin)
            total += 0.5 * float(np.sum(d[:, keep] ** 2))
        out[idx] = total
    return out
