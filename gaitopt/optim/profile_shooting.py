"""Multiple shooting over one stride of a free-form gait (the motors' profiles as variables).

The transcription of :mod:`gaitopt.optim.shooting` with the free-form motion
(:mod:`gaitopt.model.freeform`): the decision variables are the profile vector w = (tp, Om,
a_1..a_K, b_1..b_K, c_1..c_K, d_1..d_K) (s, rad; :meth:`FreeFormGait.from_vector`), the
stance state at M nodes of each phase and, last, the epigraph variable of the peak wall
force (dimensionless: the squared peak over :data:`F_REF` squared). Continuity by the
simulation's own RK4 (the same steps per phase, so the orbit is one of the simulation's),
the reset map between the phases and periodicity across the stride.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.model import freeform as ff
from gaitopt.model import stance
from gaitopt.optim.shooting import Transcription

#: Force scale of the peak wall force (N): the epigraph variable is (peak / F_REF)^2.
F_REF = 50.0


def profile_parameters(w: ca.MX, phys: ca.MX) -> tuple[ca.MX, ca.MX]:
    """(p, h) of a profile vector w: the model's parameter vector (Am = 0, phim = pi unused;
    Om and tp from w) and the shape vector."""
    p = ca.vertcat(0.0, w[1], np.pi, w[0], phys)
    return p, w[2:]


@dataclass(frozen=True)
class ProfileTranscription(Transcription):
    """:class:`gaitopt.optim.shooting.Transcription` of a free-form stride.

    Extra attributes: ``harmonics`` K, ``shape`` the shape vector h (MX) and ``peak`` the
    epigraph variable of the peak wall force (MX, last entry of z). ``w`` has 2 + 4K
    entries; ``gait`` holds Am = 0, Om, phim = pi (unused) and tp.
    """

    harmonics: int = 1
    shape: ca.MX | None = None
    peak: ca.MX | None = None

    @property
    def n_w(self) -> int:
        """Profile variables, 2 + 4K."""
        return 2 + 4 * self.harmonics

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A decision vector as (w (2 + 4K,), XL (2, M), XR (2, M)); the peak is z[-1]."""
        m, nw = self.nodes, self.n_w
        z = np.asarray(z, dtype=float).ravel()
        return (z[:nw], z[nw:nw + 2 * m].reshape(2, m, order="F"),
                z[nw + 2 * m:nw + 4 * m].reshape(2, m, order="F"))

    def join(self, w: np.ndarray, XL: np.ndarray, XR: np.ndarray,
             peak: float = 1.0) -> np.ndarray:
        """The decision vector of a profile, node states and epigraph value (:meth:`split`)."""
        return np.concatenate([np.asarray(w, float).ravel(), np.ravel(XL, order="F"),
                               np.ravel(XR, order="F"), [peak]])


def _substeps(nodes: int) -> int:
    steps = stance.STEPS_PER_PHASE
    if steps % nodes:
        raise ValueError(f"nodes = {nodes} must divide the {steps} RK4 steps per phase")
    return steps // nodes


def profile_stride(nodes: int, harmonics: int) -> ProfileTranscription:
    """The multiple-shooting transcription of one free-form stride (module docstring)."""
    substeps = _substeps(nodes)
    k = harmonics
    w = ca.MX.sym("w", 2 + 4 * k)
    phys = ca.MX.sym("phys", len(model.PHYS_NAMES))
    XL, XR = ca.MX.sym("XL", 2, nodes), ca.MX.sym("XR", 2, nodes)
    peak = ca.MX.sym("peak")
    p, h = profile_parameters(w, phys)
    tp = w[0]
    dt = tp / (2 * nodes)
    core = stance.rk4_core(substeps, 1)
    frac = ca.DM(np.arange(substeps) / substeps).T
    defects, feet, points, times, sides = [], [], [], [], []
    switch_states, switch_times = [], []
    for side, X, t0 in ((model.LEFT, XL, 0), (model.RIGHT, XR, tp / 2)):
        tables = ff.phase_tables(side, substeps, 1, k)
        nxt = XR if side == model.LEFT else XL
        for j in range(nodes):
            coefs, _ = tables(p, h, t0 + j * dt, dt)
            xs = core(X[:, j], coefs, p, dt)
            x_end = xs[:, -1]
            points.append(ca.horzcat(X[:, j], xs[:, :-1]))
            times.append(t0 + (j + frac) * dt)
            if j < nodes - 1:
                defects.append(X[:, j + 1] - x_end)
            else:
                x_new, foot = ff.reset_map(side, k)(t0 + tp / 2, x_end, ca.DM.zeros(2), p, h)
                defects.append(nxt[:, 0] - x_new)
                feet.append(foot)
                points.append(x_end)
                times.append(t0 + tp / 2)
                switch_states.append(x_end)
                switch_times.append(t0 + tp / 2)
        sides += [side] * (nodes * substeps + 1)
    z = ca.vertcat(w, ca.vec(XL), ca.vec(XR), peak)
    gait = {"Am": ca.MX(0.0), "Om": w[1], "phim": ca.MX(np.pi), "tp": tp}
    return ProfileTranscription(
        z=z, w=w, XL=XL, XR=XR, gait=gait, defects=ca.vertcat(*defects),
        velocity=(feet[0] + feet[1]) / tp, phys=phys, nodes=nodes,
        points=ca.horzcat(*points), point_times=ca.horzcat(*times),
        point_sides=ca.DM(sides).T, switch_states=ca.horzcat(*switch_states),
        switch_times=ca.horzcat(*switch_times),
        switch_sides=ca.DM([model.LEFT, model.RIGHT]).T, harmonics=k, shape=h, peak=peak)


@cache
def profile_stride_map(nodes: int, harmonics: int) -> ca.Function:
    """Poincare map of the free-form stride and its Jacobian (Floquet matrix):
    ``P(x0[2], w, phys) -> (x1[2], J[2x2], v[2])`` (cf. :func:`shooting.stride_map`)."""
    substeps = _substeps(nodes)
    x0, w = ca.MX.sym("x0", 2), ca.MX.sym("w", 2 + 4 * harmonics)
    phys = ca.MX.sym("phys", len(model.PHYS_NAMES))
    p, h = profile_parameters(w, phys)
    half = w[0] / 2
    x, feet = x0, []
    for side, t0 in ((model.LEFT, 0), (model.RIGHT, half)):
        coefs, _ = ff.phase_tables(side, nodes, substeps, harmonics)(p, h, t0, half)
        x = stance.rk4_core(nodes, substeps)(x, coefs, p, half)[:, -1]
        x, foot = ff.reset_map(side, harmonics)(t0 + half, x, ca.DM.zeros(2), p, h)
        feet.append(foot)
    return ca.Function("profile_stride_map", [x0, w, phys],
                       [x, ca.jacobian(x, x0), (feet[0] + feet[1]) / (2 * half)],
                       ["x0", "w", "phys"], ["x1", "J", "v"])


@cache
def profile_rates(harmonics: int) -> ca.Function:
    """``rates(sigma, w) -> (theta_m rad, d theta_m / d sigma rad, d rho_L / d sigma rad)``
    of a profile vector w at phase sigma (AD in sigma): the rows of the profile limits."""
    sigma, w = ca.SX.sym("sigma"), ca.SX.sym("w", 2 + 4 * harmonics)
    thm, rho_l, _ = ff.profiles(sigma, {"Om": w[1]}, w[2:], harmonics)
    return ca.Function(f"profile_rates_{harmonics}", [sigma, w],
                       [thm, ca.jacobian(thm, sigma), ca.jacobian(rho_l, sigma)],
                       ["sigma", "w"], ["thm", "dthm", "drho"])


__all__ = ["F_REF", "ProfileTranscription", "profile_parameters", "profile_rates",
           "profile_stride", "profile_stride_map"]
