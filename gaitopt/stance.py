"""Stance-phase integrators and the step map (one stance phase plus its hand switch).

Two integrators are offered for each side's stance ODE (:func:`gaitopt.model.stance_ode`):

* ``"rk4"`` (default): classical 4th-order Runge-Kutta with fixed steps, written as a CasADi
  graph (``mapaccum`` of one step). Unlike ``integrator('rk')`` it can be C-code generated and
  compiled (see :mod:`gaitopt.codegen`), and it evaluates the state-independent part of the
  EOM once per stage time instead of once per stage.
* ``"cvodes"``: CasADi's SUNDIALS CVODES interface with tight tolerances, the reference.
"""

from __future__ import annotations

from functools import lru_cache

import casadi as ca
import numpy as np

from . import model

#: Samples (output intervals) per stance phase in the default simulation.
DEFAULT_SAMPLES = 20
#: RK4 steps per output interval in the default simulation (40 steps per phase).
DEFAULT_SUBSTEPS = 2
#: CVODES tolerances of the reference integrator.
CVODES_OPTS = {"abstol": 1e-12, "reltol": 1e-10}


@lru_cache(maxsize=None)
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
    return _rk4_phase(side, samples, substeps)


def _rk4_phase(side: int, samples: int, substeps: int) -> ca.Function:
    """Classical RK4 with fixed steps; the state-independent coefficients of the EOM
    (:func:`gaitopt.model.stance_coefficients`) are evaluated once per distinct stage time
    (step start, midpoint, end), which halves the cost of the transcendental functions."""
    n = samples * substeps
    t = ca.SX.sym("t")
    p_sx = ca.SX.sym("p", model.N_PARAM)
    coef = ca.Function("coef", [t, p_sx], [model.stance_coefficients(side, t, p_sx)])
    x, dt = ca.SX.sym("x", 2), ca.SX.sym("dt")
    c0, cm, c1 = ca.SX.sym("c0", 3), ca.SX.sym("cm", 3), ca.SX.sym("c1", 3)

    def f(xx: ca.SX, c: ca.SX) -> ca.SX:
        return ca.vertcat(xx[1], model.acceleration_from_coefficients(xx, c, p_sx))

    k1 = f(x, c0)
    k2 = f(x + dt / 2 * k1, cm)
    k3 = f(x + dt / 2 * k2, cm)
    k4 = f(x + dt * k3, c1)
    rk4 = ca.Function("rk4_step", [x, c0, cm, c1, p_sx, dt],
                      [x + dt / 6 * (k1 + 2 * k2 + 2 * k3 + k4)])
    x0 = ca.MX.sym("x0", 2)
    pp = ca.MX.sym("pp", model.N_PARAM + 2)
    p, ta, h = pp[:model.N_PARAM], pp[model.N_PARAM], pp[model.N_PARAM + 1]
    times = ta + h * ca.DM(np.linspace(0.0, 1.0, 2 * n + 1)).T  # step ends and midpoints
    cs = coef.map(2 * n + 1)(times, p)
    xs = rk4.mapaccum(n)(x0, cs[:, 0:2 * n:2], cs[:, 1:2 * n:2], cs[:, 2:2 * n + 1:2], p, h / n)
    name = f"phase_{'L' if side == model.LEFT else 'R'}_rk4"
    return ca.Function(name, [x0, pp], [xs[:, substeps - 1::substeps]], ["x0", "pp"], ["xf"])


@lru_cache(maxsize=None)
def step_map(side: int, samples: int = DEFAULT_SAMPLES, substeps: int = DEFAULT_SUBSTEPS,
             method: str = "rk4") -> ca.Function:
    """One step: a stance phase of ``side`` from ta to ta + tp/2, then the hand switch.

    Returns
    -------
    casadi.Function
        ``step(x0[2], hand[2], p, ta) -> (X[2 x S+1], com[2 x S+1], thb[1 x S+1], x_next[2],
        hand_next[2])`` with S = samples: the stance state, COM position (m) and body
        orientation (rad) on the phase's sample grid (start included), the state of the new
        stance after the reset map (eqs. 9-12), and the new foothold (m).
    """
    x0 = ca.MX.sym("x0", 2)
    hand = ca.MX.sym("hand", 2)
    p = ca.MX.sym("p", model.N_PARAM)
    ta = ca.MX.sym("ta")
    half = p[model.PARAM_NAMES.index("tp")] / 2
    xs = ca.horzcat(x0, phase_integrator(side, samples, substeps, method)(x0, ca.vertcat(p, ta, half)))
    times = ta + half * ca.DM(np.linspace(0.0, 1.0, samples + 1)).T
    pose = model.pose().map(samples + 1)
    com, thb = pose(side, times, xs, ca.repmat(hand, 1, samples + 1), p)
    x_next, hand_next = model.reset_map(side)(ta + half, xs[:, -1], hand, p)
    name = f"step_{'L' if side == model.LEFT else 'R'}_{method}_{samples}x{substeps}"
    return ca.Function(name, [x0, hand, p, ta], [xs, com, thb, x_next, hand_next],
                       ["x0", "hand", "p", "ta"], ["X", "com", "thb", "x_next", "hand_next"])


@lru_cache(maxsize=None)
def chain_map(steps: int, samples: int = DEFAULT_SAMPLES, substeps: int = DEFAULT_SUBSTEPS,
              method: str = "rk4") -> ca.Function:
    """The whole hybrid run: ``steps`` stance phases from rest, chained by the reset map.

    Starts at t = 0 with the left hand attached at the origin, theta_dot = 0 and the body
    orientation thb0 (section 7); step k covers [k tp/2, (k + 1) tp/2] on alternating hands.

    Returns
    -------
    casadi.Function
        ``sim(p, thb0) -> (X[2 x steps(S+1)], com[2 x steps(S+1)], thb[1 x steps(S+1)],
        footholds[2 x steps+1])`` with S = samples; units as in :func:`step_map`.
    """
    p = ca.MX.sym("p", model.N_PARAM)
    thb0 = ca.MX.sym("thb0")
    half = p[model.PARAM_NAMES.index("tp")] / 2
    x = ca.vertcat(model.initial_stance_angle()(0, thb0, p), 0)
    hand = ca.DM.zeros(2)
    steps_fn = {side: step_map(side, samples, substeps, method) for side in (model.LEFT, model.RIGHT)}
    xs, coms, thbs, footholds = [], [], [], [hand]
    side = model.LEFT
    for k in range(steps):
        X, com, thb, x, hand = steps_fn[side](x, hand, p, k * half)
        xs.append(X), coms.append(com), thbs.append(thb), footholds.append(hand)
        side = -side
    name = f"sim_{method}_{steps}steps_{samples}x{substeps}"
    return ca.Function(name, [p, thb0], [ca.horzcat(*xs), ca.horzcat(*coms), ca.horzcat(*thbs),
                                         ca.horzcat(*footholds)],
                       ["p", "thb0"], ["X", "com", "thb", "footholds"])
