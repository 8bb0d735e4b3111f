"""Stance-phase integrators and the compiled unit of a simulation (one stride).

Two integrators are offered for each side's stance ODE (:func:`gaitopt.model.dynamics.stance_ode`):

* ``"rk4"`` (default): classical 4th-order Runge-Kutta with fixed steps, written as a CasADi
  graph (``mapaccum`` of one step). Unlike ``integrator('rk')`` it can be C-code generated and
  compiled (see :mod:`gaitopt.model.codegen`), and it evaluates the state-independent part of the
  EOM once per stage time instead of once per stage.
* ``"cvodes"``: CasADi's SUNDIALS CVODES interface with tight tolerances, the reference.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from typing import Any

import casadi as ca
import numpy as np

from gaitopt import model

#: Samples (output intervals) per stance phase in the default simulation.
DEFAULT_SAMPLES = 20
#: RK4 steps per output interval in the default simulation (40 steps per phase).
DEFAULT_SUBSTEPS = 2
#: RK4 steps per stance phase in the default simulation (the optimiser's shooting intervals
#: divide them, so its periodic orbit is one of the simulation's).
STEPS_PER_PHASE = DEFAULT_SAMPLES * DEFAULT_SUBSTEPS
#: CVODES tolerances of the reference integrator.
CVODES_OPTS = {"abstol": 1e-12, "reltol": 1e-10}


@cache
def phase_integrator(side: int, samples: int = DEFAULT_SAMPLES,
                     substeps: int = DEFAULT_SUBSTEPS, method: str = "rk4") -> ca.Function:
    """Integrator of one stance phase over normalised time tau in [0, 1].

    Parameters
    ----------
    side : int
        :data:`gaitopt.model.LEFT` (+1) or :data:`gaitopt.model.RIGHT` (-1).
    samples : int
        Number of equal output intervals; the state is returned at tau = k / samples,
        k = 1..samples.
    substeps : int
        RK4 steps per output interval (``"rk4"`` only).
    method : {"rk4", "cvodes"}
        Integration scheme.

    Returns
    -------
    casadi.Function
        ``I(x0[2], pp[N_PARAM + 2]) -> xf[2 x samples]``; pp = (p, ta, h) with ta the start
        time (s) and h the duration (s) of the interval; x = (theta rad, theta_dot rad/s).
    """
    dae = model.stance_ode(side)
    if method == "cvodes":
        grid = list(np.linspace(0.0, 1.0, samples + 1)[1:])
        tag = "L" if side == model.LEFT else "R"
        integ = ca.integrator(f"stance_{tag}", "cvodes", dae, 0.0, grid, CVODES_OPTS)
        x0 = ca.MX.sym("x0", 2)
        pp = ca.MX.sym("pp", model.N_PARAM + 2)
        return ca.Function(f"phase_{tag}_cvodes", [x0, pp],
                           [integ(x0=x0, p=pp)["xf"]], ["x0", "pp"], ["xf"])
    if method != "rk4":
        raise ValueError(f"method must be 'rk4' or 'cvodes', got {method!r}")
    tables = phase_tables(side, samples, substeps)
    core = rk4_core(samples, substeps)
    x0 = ca.MX.sym("x0", 2)
    pp = ca.MX.sym("pp", model.N_PARAM + 2)
    p, ta, h = pp[:model.N_PARAM], pp[model.N_PARAM], pp[model.N_PARAM + 1]
    coefs, _ = tables(p, ta, h)
    name = f"phase_{'L' if side == model.LEFT else 'R'}_rk4"
    return ca.Function(name, [x0, pp], [core(x0, coefs, p, h)], ["x0", "pp"], ["xf"])


@cache
def phase_tables(side: int, samples: int = DEFAULT_SAMPLES,
                 substeps: int = DEFAULT_SUBSTEPS) -> ca.Function:
    """The state-independent quantities of one stance interval, tabulated.

    The prescribed motion depends on time only, and periodically (period tp), so these tables
    are the same for every step of the same hand and are computed once per side.

    Returns
    -------
    casadi.Function
        ``tables(p, ta, h) -> (coefs[3 x 2n+1], kin[3 x S+1])``: the EOM coefficients
        (r, r_dot, drive; :func:`gaitopt.model.stance_coefficients`) at the RK4 step ends and
        midpoints (n = samples x substeps steps), and (r m, psi rad, theta_m rad) of the
        attached arm at the S + 1 sample times of [ta, ta + h].
    """
    n = samples * substeps
    t = ca.SX.sym("t")
    p_sx = ca.SX.sym("p", model.N_PARAM)
    # ca.cse merges the repeated subexpressions that AD leaves (about a third fewer operations)
    coef = ca.Function("coef", [t, p_sx], [ca.cse(model.stance_coefficients(side, t, p_sx))])
    k = model.kinematics()(t=t, p=p_sx)
    s = "L" if side == model.LEFT else "R"
    kin = ca.Function("kin", [t, p_sx], [ca.cse(ca.vertcat(k["r" + s], k["psi" + s], k["thm"]))])
    p = ca.MX.sym("p", model.N_PARAM)
    ta, h = ca.MX.sym("ta"), ca.MX.sym("h")
    coefs = coef.map(2 * n + 1)(ta + h * ca.DM(np.linspace(0.0, 1.0, 2 * n + 1)).T, p)
    kins = kin.map(samples + 1)(ta + h * ca.DM(np.linspace(0.0, 1.0, samples + 1)).T, p)
    return ca.Function(f"tables_{s}_{samples}x{substeps}", [p, ta, h], [coefs, kins],
                       ["p", "ta", "h"], ["coefs", "kin"])


def stance_rhs(x: Any, c: Any, p: Any) -> Any:
    """The stance ODE, eqs. (5), (6): d/dt (theta, theta_dot) from the coefficients c =
    (r, r_dot, drive) (:func:`gaitopt.model.dynamics.stance_coefficients`)."""
    return ca.vertcat(x[1], model.acceleration_from_coefficients(x, c, p))


def rk4_step(rhs: Callable[[Any, Any, Any], Any], x: Any, c0: Any, cm: Any, c1: Any, p: Any,
             dt: Any) -> Any:
    """One classical RK4 step of ``dx = rhs(x, c, p)`` with the coefficients at the step's
    start ``c0``, middle ``cm`` and end ``c1`` (symbolic)."""
    k1 = rhs(x, c0, p)
    k2 = rhs(x + dt / 2 * k1, cm, p)
    k3 = rhs(x + dt / 2 * k2, cm, p)
    k4 = rhs(x + dt * k3, c1, p)
    return x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)


def rk4_tabulated(name: str, rhs: Callable[[ca.SX, ca.SX, ca.SX], ca.SX], rows: int,
                  samples: int, substeps: int) -> ca.Function:
    """Classical fixed-step RK4 of ``dx = rhs(x, c, p)`` with tabulated coefficients.

    The one RK4 of the package: the stance phases (:func:`rk4_core`, in time) and the
    transition strides (:mod:`gaitopt.model.transition`, in the stride phase) differ only by
    ``rhs`` and the rows of their coefficient tables.

    Returns
    -------
    casadi.Function
        ``name(x0[2], coefs[rows x 2n+1], p, h) -> xf[2 x samples]``: n = samples x substeps
        steps of size h / n; the coefficients at the step ends and midpoints (columns 0, 2,
        .., 2n the ends, odd columns the midpoints), so each distinct stage time is
        evaluated once; the state after every ``substeps`` steps.
    """
    n = samples * substeps
    p_sx = ca.SX.sym("p", model.N_PARAM)
    x, dt = ca.SX.sym("x", 2), ca.SX.sym("dt")
    c0, cm, c1 = ca.SX.sym("c0", rows), ca.SX.sym("cm", rows), ca.SX.sym("c1", rows)
    step = ca.Function(f"{name}_step", [x, c0, cm, c1, p_sx, dt],
                       [ca.cse(rk4_step(rhs, x, c0, cm, c1, p_sx, dt))])
    x0, coefs = ca.MX.sym("x0", 2), ca.MX.sym("coefs", rows, 2 * n + 1)
    p, h = ca.MX.sym("p", model.N_PARAM), ca.MX.sym("h")
    xs = step.mapaccum(n)(x0, coefs[:, 0:2 * n:2], coefs[:, 1:2 * n:2], coefs[:, 2:2 * n + 1:2],
                          p, h / n)
    return ca.Function(name, [x0, coefs, p, h], [xs[:, substeps - 1::substeps]],
                       ["x0", "coefs", "p", "h"], ["xf"])


@cache
def rk4_core(samples: int = DEFAULT_SAMPLES, substeps: int = DEFAULT_SUBSTEPS) -> ca.Function:
    """Classical fixed-step RK4 of the stance ODE with tabulated coefficients.

    Returns
    -------
    casadi.Function
        ``rk4(x0[2], coefs[3 x 2n+1], p, h) -> xf[2 x samples]``: n = samples x substeps steps
        of size h / n; coefs from :func:`phase_tables` (step ends and midpoints, so each
        distinct stage time is evaluated once); the state after every ``substeps`` steps.
    """
    return rk4_tabulated(f"rk4_{samples}x{substeps}", stance_rhs, 3, samples, substeps)


@cache
def stride_functions(samples: int = DEFAULT_SAMPLES, substeps: int = DEFAULT_SUBSTEPS,
                     method: str = "rk4", slip: bool = False) -> tuple[ca.Function, ca.Function]:
    """The compiled unit of a simulation: its start and one stride (two steps).

    A run of any number of steps is the start followed by a run-time loop over strides, so
    the unit's size (and its compile time) does not depend on the step count. Step k covers
    [k tp/2, (k + 1) tp/2] on alternating hands, left first (section 7); the prescribed motion
    has period tp, so every stride is the same function of its initial state and foothold.

    Returns
    -------
    start : casadi.Function
        ``start(p, thb0) -> (x0[2], cL, kL, cR, kR)``: the initial left-stance state (theta
        for body orientation thb0 rad, theta_dot 0) and each side's time-only tables
        (:func:`phase_tables`: EOM coefficients at the RK4 stage times, and r, psi,
        theta_m at the samples), computed once per run.
    stride : casadi.Function
        ``stride(x[2], hand[2], p, cL, kL, cR, kR) -> (X[2 x 2(S+1)], com[2 x 2(S+1)],
        thb[1 x 2(S+1)], x2[2], feet[2 x 2])`` with S = samples: the stance state (theta rad,
        theta_dot rad/s), COM (m) and body orientation (rad) on both steps' sample grids
        (each step's start included), the left-stance state after the stride, and the
        footholds grabbed at the two switches (m). Each step is its side's integrator
        followed by the reset map (eqs. 9-12).

        With ``slip`` the stride takes one more input, ``claw`` = (catch speed m/s, slip
        time s), and gives one more output, ``slip`` (2 x 2: per switch the slide s in m
        and the hook speed in m/s): after each reset map the new foothold slides by
        -s e_arm (:mod:`gaitopt.model.claw`: the grab's slip event).
    """
    if method not in ("rk4", "cvodes"):
        raise ValueError(f"method must be 'rk4' or 'cvodes', got {method!r}")
    p = ca.MX.sym("p", model.N_PARAM)
    thb0 = ca.MX.sym("thb0")
    half = model.unpack(p)["tp"] / 2
    ta = {model.LEFT: 0, model.RIGHT: half}
    tabs = [phase_tables(side, samples, substeps)(p, ta[side], half)
            for side in (model.LEFT, model.RIGHT)]
    x0 = ca.vertcat(model.initial_stance_angle()(0, thb0, p), 0)
    tag = f"{method}_{samples}x{substeps}"
    if slip:
        tag = "slip_" + tag
    start = ca.Function(f"sim_start_{tag}", [p, thb0], [x0, *tabs[0], *tabs[1]],
                        ["p", "thb0"], ["x0", "cL", "kL", "cR", "kR"])

    x_in, hand_in = ca.MX.sym("x", 2), ca.MX.sym("hand", 2)
    n = samples * substeps
    coefs = {model.LEFT: ca.MX.sym("cL", 3, 2 * n + 1), model.RIGHT: ca.MX.sym("cR", 3, 2 * n + 1)}
    kins = {model.LEFT: ca.MX.sym("kL", 3, samples + 1),
            model.RIGHT: ca.MX.sym("kR", 3, samples + 1)}
    if method == "rk4":
        core = rk4_core(samples, substeps)

        def integrate(side: int, xx: ca.MX) -> ca.MX:
            return core(xx, coefs[side], p, half)
    else:
        integ = {side: phase_integrator(side, samples, substeps, method)
                 for side in (model.LEFT, model.RIGHT)}

        def integrate(side: int, xx: ca.MX) -> ca.MX:
            return integ[side](xx, ca.vertcat(p, ta[side], half))
    claw = ca.MX.sym("claw", 2)  # catch speed m/s, slip time s (with slip)
    x, hand = x_in, hand_in
    xs, coms, thbs, feet, slips = [], [], [], [], []
    for side in (model.LEFT, model.RIGHT):
        X = ca.horzcat(x, integrate(side, x))
        r, psi, thm = (kins[side][i, :] for i in range(3))  # the attached arm at the samples
        coms.append(ca.repmat(hand, 1, samples + 1)
                    + ca.repmat(r, 2, 1) * ca.vertcat(ca.cos(X[0, :]), ca.sin(X[0, :])))
        thbs.append(model.body_angle(side, X[0, :], psi, thm))  # section 3
        ts = ta[side] + half
        x, hand = model.reset_map(side)(ts, X[:, -1], hand, p)  # (9)-(12)
        if slip:  # the grab's slip event: the new foothold slides back along its arm
            g = model.grab_velocity()(x=X[:, -1], side=side, t=ts, p=p)
            s = model.claw_slip(g["hook"], claw[0], claw[1])
            hand = hand - s * g["e_arm"]
            slips.append(ca.vertcat(s, g["hook"]))
        xs.append(X)
        feet.append(hand)
    ins = [x_in, hand_in, p, coefs[model.LEFT], kins[model.LEFT], coefs[model.RIGHT],
           kins[model.RIGHT]]
    names_in = ["x", "hand", "p", "cL", "kL", "cR", "kR"]
    outs = [ca.horzcat(*xs), ca.horzcat(*coms), ca.horzcat(*thbs), x, ca.horzcat(*feet)]
    names_out = ["X", "com", "thb", "x2", "feet"]
    if slip:
        ins, names_in = ins + [claw], names_in + ["claw"]
        outs, names_out = outs + [ca.horzcat(*slips)], names_out + ["slip"]
    stride = ca.Function(f"sim_stride_{tag}", ins, outs, names_in, names_out)
    return start, stride
