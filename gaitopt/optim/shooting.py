"""Multiple shooting over one stride of the hybrid model.

Decision variables: the gait w = (Am, Om, phim, tp) and the stance state (theta, theta_dot) at
M shooting nodes of each stance phase, XL (left, t = j tp/(2M)) and XR (right, t = tp/2 +
j tp/(2M)), j = 0..M-1. Constraints: continuity inside each phase (the same RK4 as the
simulation), the reset map between the phases (eqs. 9-12) and periodicity across the stride
(the state after the right-to-left switch at t = tp equals XL[0], in the left hand's frame).
Each node interval uses :data:`gaitopt.model.stance.STEPS_PER_PHASE` / M RK4 steps, the
stance integrator's own setting, so the periodic orbit found here is a periodic orbit of the
default simulation.
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import cache

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.model import stance
from gaitopt.optim.layout import join_decision, split_decision


@dataclass(frozen=True)
class Transcription:
    """Symbolic stride of the transcription (CasADi MX expressions).

    Attributes
    ----------
    z : MX
        All decision variables: vertcat(w, vec(XL), vec(XR)); the gait w comes first, in the
        order of :data:`gaitopt.model.GAIT_NAMES`.
    w, XL, XR : MX
        Gait (4), left nodes (2 x M), right nodes (2 x M).
    gait : dict of MX
        The gait entries by name (Am, Om, phim rad; tp s).
    defects : MX
        Continuity, reset and periodicity defects (4M), all zero on a periodic orbit.
    velocity : MX
        Stride velocity (m/s): foothold displacement over the stride divided by tp.
    phys : MX
        Physical parameters (symbolic, :data:`gaitopt.model.PHYS_NAMES`).
    nodes : int
        Shooting nodes per stance phase, M.
    points, point_times, point_sides : MX, MX, DM
        The stance state at every RK4 step of both phases (2 x P; each phase's start, every
        step end, the state just before its switch), their times (1 x P, s) and attached
        hands (1 x P, +1 left): where the orbit's motor effort is sampled.
    switch_states, switch_times, switch_sides : MX, MX, DM
        The old hand's state just before each of the two switches (2 x 2), the switch times
        tp/2 and tp (1 x 2) and the old hands (+1 left then -1 right): the grabs.
    """

    z: ca.MX
    w: ca.MX
    XL: ca.MX
    XR: ca.MX
    gait: dict[str, ca.MX]
    defects: ca.MX
    velocity: ca.MX
    phys: ca.MX
    nodes: int
    points: ca.MX
    point_times: ca.MX
    point_sides: ca.DM
    switch_states: ca.MX
    switch_times: ca.MX
    switch_sides: ca.DM

    @property
    def n_z(self) -> int:
        """Number of decision variables."""
        return self.z.numel()

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A numeric decision vector as (gait (4,), XL (2, M), XR (2, M))."""
        return split_decision(z, self.nodes)

    def join(self, gait: np.ndarray, XL: np.ndarray, XR: np.ndarray) -> np.ndarray:
        """The decision vector of a gait (4,) and node states (2, M) each: inverse of split."""
        return join_decision(gait, XL, XR)


def _substeps(nodes: int) -> int:
    steps = stance.STEPS_PER_PHASE
    if steps % nodes:
        raise ValueError(f"nodes = {nodes} must divide the {steps} RK4 steps per phase")
    return steps // nodes


def stride(nodes: int, w: ca.MX | None = None, tag: str = "") -> Transcription:
    """Build the multiple-shooting transcription of one stride with ``nodes`` per phase.

    ``w`` is the gait symbol to use (shared by several strides in a robust NLP: one orbit
    per model scenario); ``tag`` suffixes the names of the new symbols.
    """
    substeps = _substeps(nodes)
    w = ca.MX.sym("w", model.N_GAIT) if w is None else w
    phys = ca.MX.sym("phys" + tag, len(model.PHYS_NAMES))
    XL, XR = ca.MX.sym("XL" + tag, 2, nodes), ca.MX.sym("XR" + tag, 2, nodes)
    p = ca.vertcat(w, phys)
    gait = {name: v for name, v in model.unpack(p).items() if name in model.GAIT_NAMES}
    tp = gait["tp"]
    h = tp / (2 * nodes)
    core = stance.rk4_core(substeps, 1)  # every RK4 step's end state: the effort samples
    frac = ca.DM(np.arange(substeps) / substeps).T  # the steps' starts in a node interval
    defects, feet, points, times, sides = [], [], [], [], []
    switch_states, switch_times = [], []
    for side, X, t0 in ((model.LEFT, XL, 0), (model.RIGHT, XR, tp / 2)):
        tables = stance.phase_tables(side, substeps, 1)
        nxt = XR if side == model.LEFT else XL
        for j in range(nodes):
            coefs, _ = tables(p, t0 + j * h, h)
            xs = core(X[:, j], coefs, p, h)
            x_end = xs[:, -1]
            points.append(ca.horzcat(X[:, j], xs[:, :-1]))
            times.append(t0 + (j + frac) * h)
            if j < nodes - 1:
                defects.append(X[:, j + 1] - x_end)  # continuity inside the phase
            else:
                x_new, foot = model.reset_map(side)(t0 + tp / 2, x_end, ca.DM.zeros(2), p)
                defects.append(nxt[:, 0] - x_new)  # reset (L->R), periodicity (R->L)
                feet.append(foot)
                points.append(x_end)  # just before the switch
                times.append(t0 + tp / 2)
                switch_states.append(x_end)
                switch_times.append(t0 + tp / 2)
        sides += [side] * (nodes * substeps + 1)
    velocity = (feet[0] + feet[1]) / tp  # two foothold displacements per stride
    z = ca.vertcat(w, ca.vec(XL), ca.vec(XR))
    return Transcription(z=z, w=w, XL=XL, XR=XR, gait=gait, defects=ca.vertcat(*defects),
                  velocity=velocity, phys=phys, nodes=nodes, points=ca.horzcat(*points),
                  point_times=ca.horzcat(*times), point_sides=ca.DM(sides).T,
                  switch_states=ca.horzcat(*switch_states),
                  switch_times=ca.horzcat(*switch_times),
                  switch_sides=ca.DM([model.LEFT, model.RIGHT]).T)


@cache
def stride_map(nodes: int) -> ca.Function:
    """Poincare map of the stride at t = 0 and its Jacobian (Floquet matrix).

    Returns
    -------
    casadi.Function
        ``P(x0[2], w[4], phys) -> (x1[2], J[2x2], v[2])``: the left-stance state one stride
        after x0 (same RK4 discretisation as :func:`stride`), d x1 / d x0 by AD, and the
        stride velocity (m/s).
    """
    substeps = _substeps(nodes)
    x0 = ca.MX.sym("x0", 2)
    w = ca.MX.sym("w", model.N_GAIT)
    phys = ca.MX.sym("phys", len(model.PHYS_NAMES))
    p = ca.vertcat(w, phys)
    half = model.unpack(p)["tp"] / 2
    x, feet = x0, []
    for side, t0 in ((model.LEFT, 0), (model.RIGHT, half)):
        coefs, _ = stance.phase_tables(side, nodes, substeps)(p, t0, half)
        x = stance.rk4_core(nodes, substeps)(x, coefs, p, half)[:, -1]
        x, foot = model.reset_map(side)(t0 + half, x, ca.DM.zeros(2), p)
        feet.append(foot)
    return ca.Function("stride_map", [x0, w, phys],
                       [x, ca.jacobian(x, x0), (feet[0] + feet[1]) / (2 * half)],
                       ["x0", "w", "phys"], ["x1", "J", "v"])
