"""The model's COM as a smooth, differentiable function of time, for fitting recordings.

A recording samples the COM at instants that fall anywhere in the steps, and the time at
which the gait starts (the run's time offset) is itself an unknown. So the prediction is
the COM as a continuous function of gait time tau:

* the compiled unit is one step (:func:`step_function`, one per side, compiled to C once
  and cached on disk; its cost does not grow with the steps): the stance RK4 of the EOM
  (eqs. 2-8, through :func:`gaitopt.model.acceleration_from_coefficients` with the
  time-only coefficients of :func:`gaitopt.model.stance_coefficients`) over ``nodes`` equal
  steps, then the reset map (eqs. 9-12, :func:`gaitopt.model.reset_map`). Each RK4 step
  carries the forward sensitivities of the state to the fitted parameters along (the
  variational equations of the discrete scheme, by CasADi's AD), so they are exact for the
  computed trajectory. At every node it gives the COM (m, COM = hand + r (cos theta,
  sin theta)) and the COM velocity (m/s, r_dot e_r + r theta_dot e_theta, r_dot by AD of
  eq. 1) with their sensitivities. :class:`Predictor` chains the steps from rest
  (section 7 of ``shared/spec/model.md``: :func:`gaitopt.model.initial_stance_angle`);
* between nodes the COM is the cubic Hermite interpolant of those positions and velocities
  (:class:`Prediction`), C1 within a step, so the derivative of a predicted sample with
  respect to the time offset, -d(COM)/d(tau), is exact for the interpolant and continuous;
  at a hand switch the COM is continuous (eq. 9) and its velocity jumps (eq. 11), and each
  step keeps its own velocities. Against the scipy reference the prediction is within
  0.3 mm on the paper's gaits (worst at tp = 2 s with a large C, where the regularised
  Coulomb term is stiff for fixed-step RK4; more ``nodes`` refine it);
* before tau = 0 the robot hangs at rest at the initial pose (left hand at the first
  foothold, the model's origin; body orientation theta_b0): the COM of node 0.
"""
from __future__ import annotations

from dataclasses import dataclass, field
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model
from gaitopt.core.freeform import K_MAX, FreeFormGait
from gaitopt.model import freeform, stance
from gaitopt.model.codegen import BufferedCaller, NumpyCaller, compiled_library
from gaitopt.model.params import param_vector
from gaitopt.sim.core import Piece, run_strides
from gaitopt.sim.freeform import freeform_params

#: RK4 steps (interpolation nodes) per step in the fit's prediction (as many as the
#: simulation's default, 20 samples x 2 substeps).
DEFAULT_NODES = 40


def gait_inputs(gait: Any, robot: Any) -> tuple[np.ndarray, np.ndarray | None, int]:
    """(p, shape, harmonics) of a gait of either family for a :class:`Predictor`: the
    parameter vector, and for a free-form gait its shape vector zero-padded to
    :data:`gaitopt.core.freeform.K_MAX` harmonics (one compiled predictor serves every K);
    (p, None, 0) for a sinusoid."""
    if isinstance(gait, FreeFormGait):
        p, h = freeform_params(gait, robot)
        return p, h, K_MAX
    return param_vector(gait, robot), None, 0


def _shape_in(harmonics: int) -> list[ca.SX]:
    """The free-form shape vector's symbol (none for the sinusoid, harmonics = 0)."""
    return [ca.SX.sym("h", 4 * harmonics)] if harmonics else []


def _tag(harmonics: int) -> str:
    return f"_ff{harmonics}" if harmonics else ""


def _selection(names: tuple[str, ...]) -> ca.DM:
    """(N_PARAM x k) matrix that puts a direction of the named parameters into p."""
    sel = np.zeros((model.N_PARAM, len(names)))
    for j, name in enumerate(names):
        sel[model.INDEX[name], j] = 1.0
    return ca.DM(sel)


@cache
def _coefficients(side: int, names: tuple[str, ...], harmonics: int = 0) -> ca.Function:
    """``c(t, p[, h]) -> (coef[3], dcoef[3k])``: the EOM's time-only coefficients (r, r_dot,
    drive; :func:`gaitopt.model.stance_coefficients`, or the free-form motion's of
    ``harmonics`` harmonics with its shape vector h) and their sensitivities (vec of 3 x k)."""
    k = len(names)
    t, p, v = ca.SX.sym("t"), ca.SX.sym("p", model.N_PARAM), ca.SX.sym("v", k)
    h = _shape_in(harmonics)
    pe = p + ca.mtimes(_selection(names), v)
    c = (freeform.stance_coefficients(side, t, pe, h[0], harmonics) if harmonics
         else model.stance_coefficients(side, t, pe))
    dc = ca.substitute(ca.jacobian(c, v), v, ca.DM.zeros(k))
    c = ca.substitute(c, v, ca.DM.zeros(k))
    tag = ("L" if side == model.LEFT else "R") + "_" + ("_".join(names) or "none") + _tag(
        harmonics)
    return ca.Function(f"coef_sens_{tag}", [t, p, *h], [ca.cse(c), ca.cse(ca.vec(dc))])


@cache
def _rk4_sens_step(names: tuple[str, ...]) -> ca.Function:
    """One RK4 step of the stance ODE with its forward sensitivities (k directions).

    ``step(xs[2 + 2k], c0, cm, c1 [3 each], d0, dm, d1 [3k each], p, dt) -> xs_next``:
    xs = (theta, theta_dot, vec(S)) with S = d(theta, theta_dot) / d(named), 2 x k; c the
    coefficients at the step's start, midpoint and end, d their sensitivities.
    """
    k = len(names)
    xs, p, dt, v = ca.SX.sym("xs", 2 + 2 * k), ca.SX.sym("p", model.N_PARAM), ca.SX.sym("dt"), \
        ca.SX.sym("v", k)
    cs = [ca.SX.sym(f"c{i}", 3) for i in range(3)]
    ds = [ca.SX.sym(f"d{i}", 3 * k) for i in range(3)]
    pe = p + ca.mtimes(_selection(names), v)
    x = xs[:2] + ca.mtimes(ca.reshape(xs[2:], 2, k), v)
    ce = [c + ca.mtimes(ca.reshape(d, 3, k), v) for c, d in zip(cs, ds)]

    xn = stance.rk4_step(stance.stance_rhs, x, ce[0], ce[1], ce[2], pe, dt)  # (5)/(6)
    zero = ca.DM.zeros(k)
    out = ca.vertcat(ca.substitute(xn, v, zero), ca.vec(ca.substitute(ca.jacobian(xn, v), v, zero)))
    return ca.Function(f"rk4_sens_{'_'.join(names) or 'none'}", [xs, *cs, *ds, p, dt],
                       [ca.cse(out)])


@cache
def _node_outputs(k: int) -> ca.Function:
    """COM and COM velocity at one node, with sensitivities.

    ``node(xs[2 + 2k], r, rd, dr[k], drd[k], hand[2], Sh[2k]) -> (y[4], dy[4k])``:
    COM = hand + r e_r, velocity = r_dot e_r + r theta_dot e_theta, e_r = (cos theta,
    sin theta), e_theta = (-sin theta, cos theta); dy is vec of the 4 x k sensitivities.
    """
    xs, r, rd = ca.SX.sym("xs", 2 + 2 * k), ca.SX.sym("r"), ca.SX.sym("rd")
    dr, drd, hand, Sh = ca.SX.sym("dr", k), ca.SX.sym("drd", k), ca.SX.sym("hand", 2), \
        ca.SX.sym("Sh", 2 * k)
    v = ca.SX.sym("v", k)
    S = ca.reshape(xs[2:], 2, k)
    th, thd = xs[0] + ca.dot(S[0, :].T, v), xs[1] + ca.dot(S[1, :].T, v)
    re, rde = r + ca.dot(dr, v), rd + ca.dot(drd, v)
    er, et = ca.vertcat(ca.cos(th), ca.sin(th)), ca.vertcat(-ca.sin(th), ca.cos(th))
    y = ca.vertcat(hand + ca.mtimes(ca.reshape(Sh, 2, k), v) + re * er,
                   rde * er + re * thd * et)
    zero = ca.DM.zeros(k)
    dy = ca.substitute(ca.jacobian(y, v), v, zero)
    return ca.Function(f"node_out_{k}", [xs, r, rd, dr, drd, hand, Sh],
                       [ca.cse(ca.substitute(y, v, zero)), ca.cse(ca.vec(dy))])


@cache
def _reset_sens(side: int, names: tuple[str, ...], harmonics: int = 0) -> ca.Function:
    """The hand switch (eqs. 9-12) with sensitivities.

    ``reset(ts, xs[2 + 2k], hand[2], Sh[2k], p[, h]) -> (xs_next, hand_next, Sh_next)``.
    """
    k = len(names)
    ts, xs, hand, Sh = ca.SX.sym("ts"), ca.SX.sym("xs", 2 + 2 * k), ca.SX.sym("hand", 2), \
        ca.SX.sym("Sh", 2 * k)
    p, v = ca.SX.sym("p", model.N_PARAM), ca.SX.sym("v", k)
    shape = _shape_in(harmonics)
    x = xs[:2] + ca.mtimes(ca.reshape(xs[2:], 2, k), v)
    h = hand + ca.mtimes(ca.reshape(Sh, 2, k), v)
    pe = p + ca.mtimes(_selection(names), v)
    if harmonics:
        xn, hn = freeform.reset_map(side, harmonics)(ts, x, h, pe, shape[0])  # (9)-(12)
    else:
        xn, hn = model.reset_map(side)(ts, x, h, pe)  # (9)-(12)
    zero = ca.DM.zeros(k)

    def at0(e: ca.SX) -> ca.SX:
        return ca.substitute(e, v, zero)

    tag = ("L" if side == model.LEFT else "R") + "_" + ("_".join(names) or "none") + _tag(
        harmonics)
    return ca.Function(f"reset_sens_{tag}", [ts, xs, hand, Sh, p, *shape],
                       [ca.cse(ca.vertcat(at0(xn), ca.vec(at0(ca.jacobian(xn, v))))),
                        ca.cse(at0(hn)), ca.cse(ca.vec(at0(ca.jacobian(hn, v))))])


@cache
def step_function(side: int, nodes: int, names: tuple[str, ...],
                  harmonics: int = 0) -> ca.Function:
    """CasADi Function of one step: its COM and COM velocity at the RK4 nodes, and the reset.

    Parameters
    ----------
    side : int
        The attached hand, :data:`gaitopt.model.LEFT` (+1, the steps starting at tau = 0,
        tp, 2 tp, ...) or :data:`gaitopt.model.RIGHT` (-1, starting at tp/2, 3 tp/2, ...).
        The prescribed motion has period tp, so one Function serves every step of a side.
    nodes : int
        RK4 steps in the stance phase; nodes at (start + j / nodes) tp / 2, j = 0..nodes.
    names : tuple of str
        Entries of the parameter vector (:data:`gaitopt.model.PARAM_NAMES`) whose
        sensitivities are propagated, in this order (k = len(names)).

    Returns
    -------
    casadi.Function
        ``f(xs, hand, Sh, p) -> (Y, dY, xs_next, hand_next, Sh_next)``: xs = (theta rad,
        theta_dot rad/s, vec S) at the step's start with S (2 x k) their sensitivities to the
        named parameters, hand the foothold (m) and Sh (vec of 2 x k) its sensitivities;
        Y (4 x nodes+1) holds COM x, y (m) and COM velocity x, y (m/s) at the nodes, dY
        (4k x nodes+1) the vec of their 4 x k sensitivities at each node; xs_next, hand_next
        and Sh_next are the state and foothold after the hand switch at the step's end
        (eqs. 9-12). The sensitivities are forward-mode AD, propagated through every RK4 step
        (the variational equations of the discrete scheme: exact for the computed values).
        With ``harmonics`` K > 0 the motion is a free-form gait's and the Function takes its
        shape vector h (4K) as a last input.
    """
    k = len(names)
    xs0, hand, Sh = ca.MX.sym("xs", 2 + 2 * k), ca.MX.sym("hand", 2), ca.MX.sym("Sh", 2 * k)
    p = ca.MX.sym("p", model.N_PARAM)
    shape = [ca.MX.sym("h", 4 * harmonics)] if harmonics else []
    C, dC = coefficient_tables(side, nodes, names, harmonics)(p, *shape)
    tag = ("L" if side == model.LEFT else "R") + f"{nodes}_" + ("_".join(names) or "none") \
        + _tag(harmonics)
    outs = list(step_core(side, nodes, names, harmonics)(xs0, hand, Sh, p, C, dC, *shape))
    return ca.Function(f"fit_step_{tag}", [xs0, hand, Sh, p, *shape], outs,
                       ["xs", "hand", "Sh", "p", *(["h"] if harmonics else [])],
                       ["Y", "dY", "xs_next", "hand_next", "Sh_next"])


@cache
def coefficient_tables(side: int, nodes: int, names: tuple[str, ...],
                       harmonics: int = 0) -> ca.Function:
    """The time-only coefficients of one side's step at its RK4 nodes and midpoints.

    ``f(p) -> (C[3 x 2n+1], dC[3k x 2n+1])``: the EOM's coefficients (r, r_dot, drive;
    :func:`_coefficients`) at (j / 2n) tp / 2 from the step's start, j = 0..2n, and their
    sensitivities to the named parameters. The prescribed motion has period tp, so every
    step of a side has the same tables: a run computes them once. A free-form gait's
    (``harmonics`` > 0) take its shape vector h as a second input.
    """
    n = nodes
    p = ca.MX.sym("p", model.N_PARAM)
    shape = [ca.MX.sym("h", 4 * harmonics)] if harmonics else []
    half = p[model.INDEX["tp"]] / 2
    ta = 0 if side == model.LEFT else half
    C, dC = _coefficients(side, names, harmonics).map(2 * n + 1)(
        ta + half * ca.DM(np.linspace(0.0, 1.0, 2 * n + 1)).T, p, *shape)  # ends, midpoints
    tag = ("L" if side == model.LEFT else "R") + f"{nodes}_" + ("_".join(names) or "none") \
        + _tag(harmonics)
    return ca.Function(f"fit_tables_{tag}", [p, *shape], [C, ca.densify(dC)],
                       ["p", *(["h"] if harmonics else [])], ["C", "dC"])


@cache
def step_core(side: int, nodes: int, names: tuple[str, ...], harmonics: int = 0) -> ca.Function:
    """:func:`step_function` with the step's :func:`coefficient_tables` as inputs:
    ``f(xs, hand, Sh, p, C, dC[, h]) -> (Y, dY, xs_next, hand_next, Sh_next)``."""
    k, n = len(names), nodes
    xs0, hand, Sh = ca.MX.sym("xs", 2 + 2 * k), ca.MX.sym("hand", 2), ca.MX.sym("Sh", 2 * k)
    p = ca.MX.sym("p", model.N_PARAM)
    shape = [ca.MX.sym("h", 4 * harmonics)] if harmonics else []
    C, dC = ca.MX.sym("C", 3, 2 * n + 1), ca.MX.sym("dC", 3 * k, 2 * n + 1)
    half = p[model.INDEX["tp"]] / 2
    ta = 0 if side == model.LEFT else half
    step = _rk4_sens_step(names).mapaccum(n)
    XS = step(xs0, C[:, 0:2 * n:2], C[:, 1:2 * n:2], C[:, 2:2 * n + 1:2],
              dC[:, 0:2 * n:2], dC[:, 1:2 * n:2], dC[:, 2:2 * n + 1:2], p, half / n)
    XS = ca.horzcat(xs0, XS)
    Cn, dCn = C[:, 0::2], dC[:, 0::2]  # at the nodes; rows of dC: vec(3 x k), r first
    Y, dY = _node_outputs(k).map(n + 1)(XS, Cn[0, :], Cn[1, :], dCn[0::3, :], dCn[1::3, :],
                                        hand, Sh)
    xs_next, hand_next, Sh_next = _reset_sens(side, names, harmonics)(
        ta + half, XS[:, -1], hand, Sh, p, *shape)
    tag = ("L" if side == model.LEFT else "R") + f"{nodes}_" + ("_".join(names) or "none") \
        + _tag(harmonics)
    return ca.Function(f"fit_step_core_{tag}", [xs0, hand, Sh, p, C, dC, *shape],
                       [Y, dY, xs_next, hand_next, Sh_next],
                       ["xs", "hand", "Sh", "p", "C", "dC", *(["h"] if harmonics else [])],
                       ["Y", "dY", "xs_next", "hand_next", "Sh_next"])


def stride_function(nodes: int, names: tuple[str, ...], harmonics: int = 0) -> ca.Function:
    """The left step then the right one (:func:`step_core`) as one Function: a stride.

    ``f(xs, hand, Sh, p, CL, dCL, CR, dCR) -> (Y_L, dY_L, hand_L, Sh_L, Y_R, dY_R, xs_next,
    hand_next, Sh_next)``: with both sides' :func:`coefficient_tables`, each step's nodes and
    sensitivities, the foothold grabbed after the left step (with its sensitivities) and the
    state and foothold after the stride (a free-form gait's, ``harmonics`` > 0, with its
    shape vector h as a last input).
    """
    left, right = (step_core(side, nodes, names, harmonics)
                   for side in (model.LEFT, model.RIGHT))
    k = len(names)
    xs, hand, Sh = ca.MX.sym("xs", 2 + 2 * k), ca.MX.sym("hand", 2), ca.MX.sym("Sh", 2 * k)
    p = ca.MX.sym("p", model.N_PARAM)
    shape = [ca.MX.sym("h", 4 * harmonics)] if harmonics else []
    tabs = [ca.MX.sym(nm, 3 * r, 2 * nodes + 1) for nm, r in (("CL", 1), ("dCL", k),
                                                               ("CR", 1), ("dCR", k))]
    YL, dYL, xs1, h1, Sh1 = left(xs, hand, Sh, p, tabs[0], tabs[1], *shape)
    YR, dYR, xs2, h2, Sh2 = right(xs1, h1, Sh1, p, tabs[2], tabs[3], *shape)
    tag = f"{nodes}_" + ("_".join(names) or "none") + _tag(harmonics)
    return ca.Function(f"fit_stride_{tag}", [xs, hand, Sh, p, *tabs, *shape],
                       [YL, dYL, h1, Sh1, YR, dYR, xs2, h2, Sh2],
                       ["xs", "hand", "Sh", "p", "CL", "dCL", "CR", "dCR",
                        *(["h"] if harmonics else [])],
                       ["Y_L", "dY_L", "hand_L", "Sh_L", "Y_R", "dY_R", "xs_next", "hand_next",
                        "Sh_next"])


@cache
def step_units(nodes: int, names: tuple[str, ...], use_compiled: bool = True,
               harmonics: int = 0) -> dict[int | str, ca.Function]:
    """Both sides' :func:`step_function`, the :func:`stride_function` and both sides'
    :func:`coefficient_tables`, compiled to C as one library (cached on disk): by side, the
    stride under ``"stride"``, the tables under ``"tables_L"`` and ``"tables_R"``."""
    # (every Function in the graph has a side- and parameter-specific name: functions of one
    # library must not share a name)
    funs = [step_function(side, nodes, names, harmonics) for side in (model.LEFT, model.RIGHT)]
    funs.append(stride_function(nodes, names, harmonics))
    funs += [coefficient_tables(side, nodes, names, harmonics)
             for side in (model.LEFT, model.RIGHT)]
    if use_compiled:
        tag = ("_".join(names) or "none") + _tag(harmonics)
        funs = compiled_library(f"fit_steps_{nodes}_{tag}", funs)
    return {model.LEFT: funs[0], model.RIGHT: funs[1], "stride": funs[2], "tables_L": funs[3],
            "tables_R": funs[4]}


def step_callers(nodes: int, names: tuple[str, ...], use_compiled: bool = True,
                 harmonics: int = 0) -> dict[int, NumpyCaller]:
    """:func:`step_units` with numpy calling interfaces, by side."""
    units = step_units(nodes, names, use_compiled, harmonics)
    return {side: NumpyCaller(units[side]) for side in (model.LEFT, model.RIGHT)}


@cache
def initial_state(names: tuple[str, ...], harmonics: int = 0) -> ca.Function:
    """``f(thb0, p[, h]) -> (theta_L0, d theta_L0 / d named)``: the start from rest (section 7).

    theta_L0 (rad) gives the body orientation thb0 at t = 0
    (:func:`gaitopt.model.initial_stance_angle`); its sensitivity (1 x k) to the named
    entries of the parameter vector.
    """
    thb0, p = ca.SX.sym("thb0"), ca.SX.sym("p", model.N_PARAM)
    shape = _shape_in(harmonics)
    if harmonics:
        th = freeform.initial_stance_angle(harmonics)(0, thb0, p, shape[0])
    else:
        th = model.initial_stance_angle()(0, thb0, p)
    cols = [model.INDEX[n] for n in names]
    return ca.Function(f"fit_initial{_tag(harmonics)}", [thb0, p, *shape],
                       [th, ca.densify(ca.jacobian(th, p)[:, cols])])


def hermite(u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Cubic Hermite basis (h00, h10, h01, h11) at u in [0, 1] and its derivative in u.

    Returns two arrays of shape (4,) + u.shape.
    """
    u2, u3 = u * u, u * u * u
    b = np.stack([2 * u3 - 3 * u2 + 1, u3 - 2 * u2 + u, -2 * u3 + 3 * u2, u3 - u2])
    db = np.stack([6 * u2 - 6 * u, 3 * u2 - 4 * u + 1, -6 * u2 + 6 * u, 3 * u2 - 2 * u])
    return b, db


@dataclass
class Prediction:
    """The model's prediction of a run from rest: the COM at the RK4 nodes of every step,
    interpolated in time (cubic Hermite), with its parameter sensitivities.

    Attributes
    ----------
    Y : ndarray, shape (steps, 4, nodes + 1)
        COM x, y (m) and COM velocity x, y (m/s) at the nodes of each step.
    dY : ndarray, shape (steps, 4, nodes + 1, k)
        Their sensitivities to the k fitted parameters (SI units).
    footholds : ndarray, shape (steps + 1, 2)
        Footholds, m (the first is the origin).
    half : float
        Step duration tp / 2, s.
    dfootholds : ndarray, shape (steps + 1, 2, k)
        Sensitivities of the footholds to the k fitted parameters.
    """

    Y: np.ndarray
    dY: np.ndarray
    footholds: np.ndarray
    half: float
    dfootholds: np.ndarray | None = None
    _Y_rows: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)
    _dY_rows: np.ndarray | None = field(default=None, init=False, repr=False, compare=False)

    @property
    def steps(self) -> int:
        """Stance phases simulated."""
        return self.Y.shape[0]

    @property
    def end(self) -> float:
        """Gait time of the last node, s."""
        return self.steps * self.half

    def at(self, tau: np.ndarray, sensitivities: bool = True
           ) -> tuple[np.ndarray, np.ndarray, np.ndarray | None]:
        """The COM at gait times tau (s), its rate and its parameter sensitivities.

        Before tau = 0 the robot hangs at rest in the initial pose (node 0, zero rate);
        from tau = 0 the cubic Hermite interpolant of each step's nodes. Times after
        :attr:`end` are clamped to it.

        Returns
        -------
        com : ndarray, shape tau.shape + (2,)
            COM, m.
        rate : ndarray, shape tau.shape + (2,)
            d COM / d tau, m/s (the interpolant's exact derivative).
        dpar : ndarray, shape tau.shape + (2, k), or None
            d COM / d parameters.
        """
        tau = np.asarray(tau, dtype=float)
        n = self.Y.shape[2] - 1
        h = self.half / n
        tc = np.clip(tau, 0.0, self.end)
        s = tc / h
        node = np.minimum(np.floor(s).astype(int), self.steps * n - 1)
        u = s - node
        step, j = np.divmod(node, n)
        b, db = hermite(u)
        rest = tau < 0
        db = np.where(rest, 0.0, db)  # at rest: the initial pose, standing still
        b = np.where(rest, np.array([1.0, 0.0, 0.0, 0.0]).reshape((4,) + (1,) * tau.ndim), b)
        row = step * (n + 1) + j  # node j of its step, in the nodes of all steps
        Y = self._rows()
        y0, y1 = Y[row], Y[row + 1]  # (..., 4): COM x, y, then its velocity, at both ends
        p0, v0, p1, v1 = y0[..., :2], y0[..., 2:], y1[..., :2], y1[..., 2:]
        com = (b[0][..., None] * p0 + (b[1] * h)[..., None] * v0 + b[2][..., None] * p1
               + (b[3] * h)[..., None] * v1)
        rate = (db[0][..., None] * p0 + (db[1] * h)[..., None] * v0 + db[2][..., None] * p1
                + (db[3] * h)[..., None] * v1) / h
        if not sensitivities:
            return com, rate, None
        D = self._sensitivity_rows()
        d0, d1 = D[row], D[row + 1]  # (..., 4, k)
        dpar = (b[0][..., None, None] * d0[..., :2, :]
                + (b[1] * h)[..., None, None] * d0[..., 2:, :]
                + b[2][..., None, None] * d1[..., :2, :]
                + (b[3] * h)[..., None, None] * d1[..., 2:, :])
        return com, rate, dpar

    def _rows(self) -> np.ndarray:
        """Y as one row per node of every step, (steps (nodes + 1), 4) (made once)."""
        if self._Y_rows is None:
            self._Y_rows = np.ascontiguousarray(self.Y.transpose(0, 2, 1)).reshape(-1, 4)
        return self._Y_rows

    def _sensitivity_rows(self) -> np.ndarray:
        """dY as one (4, k) block per node of every step (made once)."""
        if self._dY_rows is None:
            steps, _, n1, k = self.dY.shape  # explicit sizes: k may be 0 (no physical params)
            self._dY_rows = np.ascontiguousarray(
                self.dY.transpose(0, 2, 1, 3)).reshape(steps * n1, 4, k)
        return self._dY_rows


class SensitivityProfile:
    """The fit's steps as an actuation profile of one climb for the stride core
    (:class:`gaitopt.sim.core.StrideProfile`): the sinusoidal gait's stride as two compiled
    steps (:func:`step_function`), each carrying the forward sensitivities along.

    The state it carries is xs = (theta, theta_dot, vec S), the foothold (hand, vec Sh)
    with their sensitivities; per step it gives ``Y`` (4 x nodes+1: COM and COM velocity at
    the nodes), ``dY`` (their sensitivities, 4 x nodes+1 x k) and ``dfeet`` (the
    sensitivities of the foothold grabbed at the step's end, 2 x k). Both step Functions
    are bound once to fixed buffers (:class:`gaitopt.model.codegen.BufferedCaller`), so a
    stride is one compiled call, and its outputs are fixed arrays overwritten by the next
    stride (the stride core copies what it records); set the parameter vector with
    :meth:`begin`. Not thread-safe: one profile per thread.
    """

    n = 1
    hint = ""

    def __init__(self, units: dict[int | str, ca.Function], k: int, nodes: int) -> None:
        self._left = BufferedCaller(units[model.LEFT])  # a run that ends after a left step
        self._stride = BufferedCaller(units["stride"])
        self._tables = [BufferedCaller(units[t]) for t in ("tables_L", "tables_R")]
        self.k, self.n1 = k, nodes + 1
        self._dur = np.zeros((1, 2))
        n1 = nodes + 1  # the outputs of a stride: overwritten by the next (the core copies)
        self._Y, self._dY = np.empty((1, 2, 4, n1)), np.empty((1, 2, 4, n1, k))
        self._feet, self._dfeet = np.empty((1, 2, 2)), np.empty((1, 2, 2, k))
        self._steps = {"Y": self._Y, "dY": self._dY, "dfeet": self._dfeet}

    def begin(self, p: np.ndarray, shape: np.ndarray | None = None) -> None:
        """Set the parameter vector p (SI) of the run (and a free-form gait's shape vector,
        rad)."""
        for caller in (self._left, self._stride, *self._tables):
            caller.arg["p"][:] = p
            if "h" in caller.arg:
                if shape is None:
                    raise ValueError("a free-form profile needs the gait's shape vector")
                caller.arg["h"][:] = shape
        for tab, (c, dc) in zip(self._tables, (("CL", "dCL"), ("CR", "dCR"))):
            tab()  # each side's time-only coefficients, once per run
            self._stride.arg[c][:], self._stride.arg[dc][:] = tab.res["C"], tab.res["dC"]
        self._dur[:] = float(p[model.INDEX["tp"]]) / 2

    def durations(self, j: int) -> np.ndarray:
        """Both steps last tp / 2, s."""
        return self._dur

    def stride(self, j: int, x: np.ndarray, hand: np.ndarray, steps: int = 2) -> Piece:
        """Stride j (the left step, then the right one unless ``steps`` is 1)."""
        k, n1 = self.k, self.n1
        Y, dY, feet, dfeet = self._Y, self._dY, self._feet, self._dfeet
        c = self._stride if steps == 2 else self._left
        c.arg["xs"][:], c.arg["hand"][:], c.arg["Sh"][:] = x[0], hand[0, :2], hand[0, 2:]
        c()
        res = c.res  # CasADi's buffers are column-major: Y (4, n1), dY vec(4 x k) x n1
        outs: tuple[tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray], ...]
        if steps == 2:
            outs = ((res["Y_L"], res["dY_L"], res["hand_L"], res["Sh_L"]),
                    (res["Y_R"], res["dY_R"], res["hand_next"], res["Sh_next"]))
            xs = res["xs_next"]
        else:
            outs = ((res["Y"], res["dY"], res["hand_next"], res["Sh_next"]),)
            xs = res["xs_next"]
            Y[0, 1], dY[0, 1], feet[0, 1], dfeet[0, 1] = np.nan, np.nan, np.nan, np.nan
        for i, (y, dy, h, Sh) in enumerate(outs):
            Y[0, i] = y.reshape(n1, 4).T
            dY[0, i] = dy.reshape(n1, k, 4).transpose(2, 0, 1)
            feet[0, i] = h
            dfeet[0, i] = Sh.reshape(k, 2).T  # vec(2 x k) is column-major
        return Piece(x=xs[None, :].copy(), hand=np.concatenate([h, Sh])[None, :], feet=feet,
                     steps=self._steps)


class Predictor:
    """The model's COM for one gait time span: ``steps`` steps from rest, with sensitivities.

    A driver of the stride core (:func:`gaitopt.sim.core.run_strides`) with a
    :class:`SensitivityProfile`.

    Parameters
    ----------
    steps : int
        Stance phases to simulate.
    names : tuple of str
        Entries of the parameter vector whose sensitivities are computed.
    nodes : int
        RK4 steps (interpolation nodes) per step.
    use_compiled : bool
        Evaluate the step Functions as compiled C (cached on disk).
    harmonics : int
        0: the sinusoidal gait; K > 0: a free-form gait of K harmonics (its shape vector is
        given to :meth:`simulate`).
    """

    def __init__(self, steps: int, names: tuple[str, ...], nodes: int = DEFAULT_NODES,
                 use_compiled: bool = True, harmonics: int = 0) -> None:
        self.steps, self.names, self.nodes = int(steps), tuple(names), int(nodes)
        self.harmonics = int(harmonics)
        self._profile = SensitivityProfile(
            step_units(self.nodes, self.names, use_compiled, self.harmonics),
            len(self.names), self.nodes)
        self._init = initial_state(self.names, self.harmonics)

    def simulate(self, p: np.ndarray, theta_b0: float, steps: int | None = None,
                 shape: np.ndarray | None = None) -> Prediction | None:
        """Simulate from rest with parameter vector p (SI) and body orientation theta_b0 (rad).

        ``steps`` (default: the predictor's) stance phases; ``shape`` the free-form gait's
        shape vector (4K, rad) for a free-form predictor; returns None when the motion
        diverges (a non-finite state).
        """
        k = len(self.names)
        steps = self.steps if steps is None else max(1, min(int(steps), self.steps))
        if self.harmonics and (shape is None or len(shape) != 4 * self.harmonics):
            raise ValueError(f"a free-form predictor needs the shape vector of "
                             f"{self.harmonics} harmonics")
        extra = (np.asarray(shape, float),) if self.harmonics else ()
        th0, dth0 = self._init(theta_b0, p, *extra)
        S0 = np.vstack([np.asarray(dth0).reshape(1, k), np.zeros((1, k))])
        xs = np.concatenate([[float(th0), 0.0], S0.ravel(order="F")])
        prof = self._profile
        prof.begin(p, extra[0] if extra else None)
        run = run_strides(prof, xs[None, :], np.zeros((1, 2 + 2 * k)), steps,
                          ("Y", "dY", "dfeet"))
        if run.errors[0]:
            return None
        dfeet = np.concatenate([np.zeros((1, 2, k)), run.steps["dfeet"][0]])
        half = float(p[model.INDEX["tp"]]) / 2
        return Prediction(Y=run.steps["Y"][0], dY=run.steps["dY"][0],
                          footholds=run.footholds[:, 0], half=half, dfootholds=dfeet)
