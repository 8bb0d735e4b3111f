"""Independent physics checks of the hybrid climbing model (shared/spec/model.md).

No expected number here was copied from a run of gaitopt: every expectation comes from
physics (energy, the Lagrangian, geometry, mirror symmetry), from comparing two runs of
the model with each other, or from the paper's qualitative findings (spec section 8).

Tolerances are tied to the integrators: CVODES runs at rtol 1e-10 / atol 1e-12 and the
fixed-step RK4 of these checks at dt = 10 ms; "steady" values are taken over the last
stride of a 12-step run and are checked to be settled against the stride before.
"""

from __future__ import annotations

import math
from functools import cache

import casadi as ca
import numpy as np
import pytest

import gaitopt as g
from gaitopt import model
from gaitopt.model import stance
from gaitopt.model.params import param_vector

LEFT, RIGHT = model.LEFT, model.RIGHT
DEG = math.pi / 180


@cache
def robot() -> g.RobotParams:
    return g.load_robot()


@cache
def sim(Am: float, Om: float, phim: float, tp: float, steps: int = 12, thb0_deg: float = 0.0,
        scale: float = 1.0, eps: float | None = None, method: str = "cvodes") -> g.SimResult:
    """Cached simulation; angles in deg; ``scale`` multiplies F and C together."""
    rb = robot()
    rb = rb.replace(F=rb.F * scale, C=rb.C * scale)
    if eps is not None:
        rb = rb.replace(eps=eps)
    r = g.simulate(g.Gait.from_degrees(Am, Om, phim, tp), rb, steps=steps,
                   theta_b0=thb0_deg * DEG, method=method)
    assert r.success, r.message
    return r


def last_stride_velocity(r: g.SimResult, back: int = 0) -> np.ndarray:
    """Foothold displacement over the last stride (or ``back`` strides earlier) / tp, m/s."""
    f = r.footholds
    end = len(f) - 1 - 2 * back
    return (f[end] - f[end - 2]) / r.gait.tp


def settled_velocity(r: g.SimResult, tol: float) -> np.ndarray:
    """Last-stride velocity, after checking that it agrees with the stride before to tol."""
    v, v_prev = last_stride_velocity(r), last_stride_velocity(r, back=1)
    assert np.abs(v - v_prev).max() < tol, (v, v_prev)
    return v


def lateral_swing(r: g.SimResult, strides: int = 1) -> float:
    """Peak-to-peak COM x (m) over the last ``strides`` strides."""
    per = len(r.t) // r.steps
    x = r.com[-2 * strides * per:, 0]
    return float(x.max() - x.min())


def wrap(a: float | np.ndarray) -> np.ndarray:
    return (np.asarray(a) + np.pi) % (2 * np.pi) - np.pi


def rot(a: float) -> np.ndarray:
    return np.array([[math.cos(a), -math.sin(a)], [math.sin(a), math.cos(a)]])


def random_gait(rng: np.random.Generator) -> g.Gait:
    """A gait whose sprawl stays inside the robot's range [-5, 35] deg."""
    Am = rng.uniform(0, 15)
    Om = rng.uniform(-5 + Am, 35 - Am)
    return g.Gait.from_degrees(Am, Om, rng.uniform(0, 360), rng.uniform(0.8, 3.0))


# --------------------------------------------------------------------------------------
# 0. The equations of motion against an independent derivation from the Lagrangian
# --------------------------------------------------------------------------------------

def _body_geometry(side: int, t, q: dict):
    """Hand in the body frame from section 3/4 directly (not eqs. 1, 4): returns (r, beta)
    with beta the body-frame angle of the vector hand -> COM (so theta = theta_b + beta)."""
    w = 2 * ca.pi / q["tp"]
    thm = q["Am"] * ca.cos(w * t + q["phim"]) + q["Om"]
    c = w * t - (thm - q["Om"]) + (0 if side == LEFT else ca.pi)
    u = q["ln"] + q["l1"] * ca.cos(c) + ca.sqrt(q["l2"] ** 2 - q["l1"] ** 2 * ca.sin(c) ** 2)
    sx = -side * q["a"] * ca.cos(q["alpha"]) - side * u * ca.sin(thm)
    sy = q["a"] * ca.sin(q["alpha"]) + u * ca.cos(thm)
    return ca.sqrt(sx**2 + sy**2), ca.atan2(-sy, -sx)


@cache
def lagrangian_acceleration(side: int) -> ca.Function:
    """theta_dd from Euler-Lagrange on T - V with theta_b = theta - beta(t), by AD."""
    th, thd, t = ca.SX.sym("th"), ca.SX.sym("thd"), ca.SX.sym("t")
    p = ca.SX.sym("p", model.N_PARAM)
    q = {n: p[i] for i, n in enumerate(model.PARAM_NAMES)}
    r, beta = _body_geometry(side, t, q)
    rd = ca.jacobian(r, t)
    betad = ca.jacobian(beta, t)
    T = 0.5 * q["m"] * (rd**2 + r**2 * thd**2) + 0.5 * q["m"] * q["Rg"] ** 2 * (thd - betad) ** 2
    V = q["m"] * q["g"] * r * ca.sin(th)
    L = T - V
    dL_dthd = ca.gradient(L, thd)
    Q = -q["F"] * r**2 * thd / ca.sqrt(rd**2 + r**2 * thd**2 + q["eps"] ** 2) - q["C"] * r**2 * thd
    # d/dt dL/dthd = M thdd + d(dL/dthd)/dth thd + d(dL/dthd)/dt = dL/dth + Q
    M = ca.jacobian(dL_dthd, thd)
    rest = ca.jacobian(dL_dthd, th) * thd + ca.jacobian(dL_dthd, t)
    thdd = (ca.gradient(L, th) + Q - rest) / M
    return ca.Function("lag", [t, ca.vertcat(th, thd), p], [thdd, r, beta])


@cache
def model_acceleration(side: int) -> ca.Function:
    t, x, p = ca.SX.sym("t"), ca.SX.sym("x", 2), ca.SX.sym("p", model.N_PARAM)
    return ca.Function("acc", [t, x, p], [model.stance_acceleration(side, t, x, p)])


@pytest.mark.parametrize("side", [LEFT, RIGHT])
def test_eom_matches_lagrangian(side):
    rng = np.random.default_rng(1 + side)
    kin = model.kinematics()
    for _ in range(200):
        gait = random_gait(rng)
        rb = robot().replace(F=rng.uniform(0, 5), C=rng.uniform(0, 40))
        p = param_vector(gait, rb)
        t = rng.uniform(0, 2 * gait.tp)
        x = [rng.uniform(-2.5, -0.6), rng.uniform(-4, 4)]
        thdd_ref, r_ref, beta_ref = (float(v) for v in lagrangian_acceleration(side)(t, x, p))
        thdd = float(model_acceleration(side)(t, x, p))
        assert thdd == pytest.approx(thdd_ref, rel=1e-9, abs=1e-9)
        # eq. (1) and the theta_b relation of section 3 against the body-frame geometry
        k = kin(t=t, p=p)
        s = "L" if side == LEFT else "R"
        assert float(k["r" + s]) == pytest.approx(r_ref, rel=1e-12)
        thb = float(model.pose()(side, t, x, [0, 0], p)[1])
        assert wrap(thb - (x[0] - beta_ref)) == pytest.approx(0, abs=1e-10)


# --------------------------------------------------------------------------------------
# 1. Energy of a stance phase with the arms frozen
# --------------------------------------------------------------------------------------

FROZEN = g.Gait(0.0, 5 * DEG, math.pi, 1e9)  # Am = 0 and omega t ~ 2e-8 rad over 3 s
H = 3.0  # s, about three pendulum periods


def _frozen_run(side: int, method: str, F: float, C: float, samples: int = 300):
    rb = robot().replace(F=F, C=C)
    p = param_vector(FROZEN, rb)
    x0 = np.array([-math.pi / 2 + 0.8 * side, 0.5])  # 46 deg off the hanging equilibrium
    integ = stance.phase_integrator(side, samples, 1, method)  # RK4: dt = 10 ms
    X = np.hstack([x0[:, None], np.array(integ(x0, np.concatenate([p, [0.0, H]])))])
    k = model.kinematics()(t=0.0, p=p)
    r = float(k["rL"] if side == LEFT else k["rR"])
    m, Rg, grav = rb.m, rb.Rg, rb.g
    E = 0.5 * m * (r**2 + Rg**2) * X[1] ** 2 + m * grav * r * np.sin(X[0])
    scale = E[0] + m * grav * r  # energy above the hanging rest state
    return X, E, scale, r, rb


@pytest.mark.parametrize("side", [LEFT, RIGHT])
@pytest.mark.parametrize("method,tol", [("cvodes", 1e-7), ("rk4", 1e-6)])
def test_energy_conserved_without_resistance(side, method, tol):
    X, E, scale, _, _ = _frozen_run(side, method, 0.0, 0.0)
    # it really swings: several sign changes of theta_dot over the interval
    assert np.count_nonzero(np.diff(np.sign(X[1]))) >= 4
    assert np.abs(E - E[0]).max() / scale < tol


@pytest.mark.parametrize("side", [LEFT, RIGHT])
@pytest.mark.parametrize("F,C", [(0.0, 17.5), (2.5, 0.0), (2.5, 17.5)])
def test_energy_dissipation(side, F, C):
    X, E, scale, r, rb = _frozen_run(side, "cvodes", F, C, samples=3000)
    assert np.all(np.diff(E) <= 1e-9 * scale)  # monotonic decrease
    assert E[-1] < E[0] - 0.05 * scale
    # dE/dt = Q theta_dot: the loss equals the work of the resistance (trapezoid, 1 ms)
    thd = X[1]
    power = F * r**2 * thd**2 / np.sqrt(r**2 * thd**2 + rb.eps**2) + C * r**2 * thd**2
    dt = H / (X.shape[1] - 1)
    work = float(np.sum(0.5 * (power[1:] + power[:-1])) * dt)
    assert E[0] - E[-1] == pytest.approx(work, rel=2e-3)


# --------------------------------------------------------------------------------------
# 2. The reset map: continuity of COM, body orientation and perpendicular velocity
# --------------------------------------------------------------------------------------

def _hand_in_world(side: int, com: np.ndarray, thb: float, u: float, thm: float, rb) -> np.ndarray:
    shoulder = np.array([-side * rb.a * math.cos(rb.alpha), rb.a * math.sin(rb.alpha)])
    arm = np.array([-side * math.sin(thm), math.cos(thm)])
    return com + rot(thb) @ (shoulder + u * arm)


@pytest.mark.parametrize("side", [LEFT, RIGHT])
def test_reset_map_continuity(side):
    rng = np.random.default_rng(7 + side)
    kin, pose = model.kinematics(), model.pose()
    reset = model.reset_map(side)
    s, o = ("L", "R") if side == LEFT else ("R", "L")
    for _ in range(200):
        gait = random_gait(rng)
        rb = robot()
        p = param_vector(gait, rb)
        ts = rng.uniform(0, 2 * gait.tp)
        x = np.array([rng.uniform(-2.5, -0.6), rng.uniform(-4, 4)])
        hand = rng.uniform(-1, 1, 2)
        com0, thb0 = (np.array(v).ravel() for v in pose(side, ts, x, hand, p))
        x_new, hand_new = (np.array(v).ravel() for v in reset(ts, x, hand, p))
        com1, thb1 = (np.array(v).ravel() for v in pose(-side, ts, x_new, hand_new, p))
        np.testing.assert_allclose(com1, com0, rtol=0, atol=1e-12)
        assert abs(wrap(thb1 - thb0)[0]) < 1e-12
        # both hands are where the rigid body's arms put them (section 3 geometry)
        k = {n: float(v) for n, v in kin(t=ts, p=p).items()}
        np.testing.assert_allclose(_hand_in_world(side, com0, thb0[0], k["u" + s], k["thm"], rb),
                                   hand, atol=1e-12)
        np.testing.assert_allclose(_hand_in_world(-side, com0, thb0[0], k["u" + o], k["thm"], rb),
                                   hand_new, atol=1e-12)
        # eq. (11): COM velocity perpendicular to the new hand-COM line is continuous
        def com_velocity(r, rd, th, thd):
            return rd * np.array([math.cos(th), math.sin(th)]) + r * thd * np.array(
                [-math.sin(th), math.cos(th)])
        v_old = com_velocity(k["r" + s], k["rd" + s], x[0], x[1])
        v_new = com_velocity(k["r" + o], k["rd" + o], x_new[0], x_new[1])
        e_perp = np.array([-math.sin(x_new[0]), math.cos(x_new[0])])
        assert v_new @ e_perp == pytest.approx(v_old @ e_perp, abs=1e-12)


@pytest.mark.parametrize("args", [(0, -5, 180, 1.0), (10, 5, 180, 1.5), (20, 15, 180, 2.0)])
@pytest.mark.parametrize("method", ["rk4", "cvodes"])
def test_simulation_switch_samples_continuous(args, method):
    r = sim(*args, steps=8, method=method)
    per = len(r.t) // r.steps
    end = np.arange(per - 1, len(r.t) - 1, per)  # last sample of steps 0..steps-2
    start = end + 1  # first sample of the next step, same time
    # the same instant, the end of one step and the start of the next: to 1e-12 s, which is
    # all the physics needs (today both are (k + 1) tp/2 bit for bit; the test need not
    # depend on how the sample times are summed)
    np.testing.assert_allclose(r.t[end], r.t[start], rtol=0, atol=1e-12)
    assert np.all(r.hand[end] == -r.hand[start])
    np.testing.assert_allclose(r.com[start], r.com[end], rtol=0, atol=1e-12)
    assert np.abs(wrap(r.theta_b[start] - r.theta_b[end])).max() < 1e-12
    # each step starts on the foothold it lists
    k = np.arange(r.steps)
    rr = np.hypot(*(r.com[k * per] - r.footholds[k]).T)
    rb = robot()
    u_min, u_max = rb.ln + rb.l2 - rb.l1, rb.ln + rb.l1 + rb.l2
    assert np.all((rr > u_min - rb.a) & (rr < u_max + rb.a))


# --------------------------------------------------------------------------------------
# 3. Mirror symmetry
# --------------------------------------------------------------------------------------

@pytest.mark.parametrize("Om", [-5, 0, 5])
@pytest.mark.parametrize("tp", [1.0, 1.5, 2.0])
def test_zero_swing_amplitude_climbs_straight(Om, tp):
    r = sim(0, Om, 180, tp, steps=16)
    v = settled_velocity(r, tol=5e-4)
    assert abs(v[0]) < 1e-3 * abs(v[1])
    # on the (mirror-symmetric) orbit a left step is the mirror image of a right step
    d = np.diff(r.footholds, axis=0)[-2:]
    assert d[0, 0] == pytest.approx(-d[1, 0], abs=1e-3 * abs(d[0, 0]))
    assert d[0, 1] == pytest.approx(d[1, 1], abs=1e-3 * abs(d[0, 0]))


@pytest.mark.parametrize("args", [(10, 5, 1.5), (15, 10, 1.0), (20, 15, 2.0)])
def test_phase_shift_by_pi_mirrors_steady_velocity(args):
    Am, Om, tp = args
    # steady state settled: 12 and 16 steps give the same last-stride velocity
    va = settled_velocity(sim(Am, Om, 180, tp), tol=2e-4)
    vb = settled_velocity(sim(Am, Om, 0, tp), tol=2e-4)
    np.testing.assert_allclose(last_stride_velocity(sim(Am, Om, 180, tp, steps=16)), va, atol=2e-4)
    assert abs(va[0]) > 0.01  # the gait does move sideways
    assert vb[0] == pytest.approx(-va[0], abs=2e-4)
    assert vb[1] == pytest.approx(va[1], abs=2e-4)


@pytest.mark.parametrize("args", [(10, 5, 180, 1.5), (0, -5, 180, 1.0), (20, 15, 130, 2.0)])
def test_exact_mirror_of_whole_motion(args):
    """phim -> phim + pi is the original gait half a period later with the arms swapped.

    Starting gait B (left hand, t = 0) in the mirror image of gait A's state at its first
    switch (right hand, t = tp/2) must reproduce A's motion mirrored in x, step by step, to
    integration accuracy; this exercises the opposite sign of the Rg^2 term of eqs. (5)/(6).
    """
    Am, Om, phim, tp = args
    rb = robot()
    pa = param_vector(g.Gait.from_degrees(Am, Om, phim, tp), rb)
    pb = param_vector(g.Gait.from_degrees(Am, Om, phim + 180, tp), rb)
    integ = {s: stance.phase_integrator(s, 20, 1, "cvodes") for s in (LEFT, RIGHT)}
    pose = model.pose().map(21)

    def step(side, x, hand, p, ta):
        X = ca.horzcat(x, integ[side](x, ca.vertcat(p, ta, tp / 2)))
        times = ta + tp / 2 * ca.DM(np.linspace(0, 1, 21)).T
        com, thb = pose(side, times, X, ca.repmat(ca.DM(hand), 1, 21), p)
        x_next, hand_next = model.reset_map(side)(ta + tp / 2, X[:, -1], hand, p)
        return X, com, thb, x_next, hand_next

    steps = {s: (lambda *a, s=s: step(s, *a)) for s in (LEFT, RIGHT)}
    xa = ca.vertcat(model.initial_stance_angle()(0, 0.0, pa), 0)
    _, _, _, xa, ha = steps[LEFT](xa, [0, 0], pa, 0)  # A now in right stance at tp/2
    xb = ca.vertcat(np.pi - xa[0], -xa[1])
    hb = ca.DM([0, 0])
    ha0 = np.array(ha).ravel()
    side = RIGHT
    for k in range(6):
        Xa, com_a, thb_a, xa, ha = steps[side](xa, ha, pa, (k + 1) * tp / 2)
        Xb, com_b, thb_b, xb, hb = steps[-side](xb, hb, pb, k * tp / 2)
        mir = np.diag([-1.0, 1.0])
        np.testing.assert_allclose(np.array(com_b), mir @ (np.array(com_a) - ha0[:, None]),
                                   atol=1e-8)
        np.testing.assert_allclose(np.array(hb).ravel(), mir @ (np.array(ha).ravel() - ha0),
                                   atol=1e-8)
        np.testing.assert_allclose(wrap(np.array(thb_b) + np.array(thb_a)), 0, atol=1e-8)
        side = -side


# --------------------------------------------------------------------------------------
# 4. The paper's findings (spec section 8), on steady last-stride values after 12 steps
# --------------------------------------------------------------------------------------

def test_finding_i_resistance_reduces_swing_and_speeds_up():
    runs = [sim(0, -5, 180, 1.0, scale=s) for s in (1, 2, 4)]
    swing = [lateral_swing(r) for r in runs]
    vy = [settled_velocity(r, tol=5e-4)[1] for r in runs]
    # settled swing: the last two strides agree
    for r in runs:
        per = len(r.t) // r.steps
        prev = r.com[-4 * per:-2 * per, 0]
        assert np.ptp(prev) == pytest.approx(lateral_swing(r), rel=0.02)
    assert swing[0] > 1.3 * swing[1] > 1.3**2 * swing[2]
    assert vy[0] + 0.01 < vy[1] < vy[2] - 0.005


def test_finding_ii_amplitude_increases_lateral_motion():
    # Fig. 10 settings, Om - Am = -5 deg
    cases = [(0, -5), (10, 5), (15, 10), (20, 15)]
    for tp in (1.0, 1.5, 2.0):
        v = np.array([settled_velocity(sim(Am, Om, 180, tp), tol=5e-4) for Am, Om in cases])
        vx = np.abs(v[:, 0])
        off_vertical = np.abs(np.degrees(np.arctan2(v[:, 1], v[:, 0])) - 90)
        assert vx[0] < 1e-3 * abs(v[0, 1])
        assert np.all(np.diff(vx) > 1e-3), (tp, vx)
        assert np.all(np.diff(off_vertical) > 1.0), (tp, off_vertical)
    # at tp = 2 s also the fraction |vx|/speed grows (Am = 0, 10, 20)
    v = np.array([settled_velocity(sim(Am, Om, 180, 2.0), tol=5e-4)
                  for Am, Om in [(0, -5), (10, 5), (20, 15)]])
    frac = np.abs(v[:, 0]) / np.hypot(v[:, 0], v[:, 1])
    assert np.all(np.diff(frac) > 0.02), frac


def test_finding_iii_offset_slows_climbing_more_at_short_period():
    drop = {}
    for tp in (2.0, 1.0):
        vy = [settled_velocity(sim(0, Om, 180, tp), tol=5e-4)[1] for Om in (-5, 0, 5)]
        assert vy[0] > vy[1] + 0.005 and vy[1] > vy[2] + 0.005, (tp, vy)
        drop[tp] = vy[0] - vy[2]
    assert drop[1.0] > 2 * drop[2.0]
    # "some settings even climb down"
    assert settled_velocity(sim(0, 5, 180, 1.5), tol=5e-4)[1] < 0


def test_finding_iv_shorter_period_climbs_faster():
    vy = [settled_velocity(sim(0, -5, 180, tp), tol=5e-4)[1] for tp in (2.0, 1.5, 1.0)]
    assert vy[0] + 0.003 < vy[1] < vy[2] - 0.01, vy


@pytest.mark.parametrize("Om,tp,tol", [(-5, 2.0, 1e-4), (5, 2.0, 1e-4), (0, 1.5, 2e-3),
                                       (-5, 1.0, 8e-3)])
def test_finding_v_convergence_from_initial_orientation(Om, tp, tol):
    runs = [sim(0, Om, 180, tp, steps=8, thb0_deg=a) for a in (-40, -20, 0, 20, 40)]
    sv = np.array([r.stride_velocity for r in runs])  # (runs, strides, 2)
    spread = np.abs(np.ptp(sv, axis=0)).max(axis=1)  # per stride, m/s
    first_step = np.array([r.footholds[1] for r in runs])
    assert np.abs(np.ptp(first_step, axis=0)).max() > 5e-3  # first step differs widely
    assert spread[0] > 10 * spread[2]
    assert spread[2] < tol
    step3 = np.array([r.footholds[6] - r.footholds[5] for r in runs])  # third stride's 2nd step
    assert np.abs(np.ptp(step3, axis=0)).max() < tol * tp


# --------------------------------------------------------------------------------------
# 5. Integration and regularisation do not change the results
# --------------------------------------------------------------------------------------

PAPER_GAITS = [(0, -5, 180, 2.0), (0, 0, 180, 2.0), (0, 5, 180, 2.0), (0, -5, 180, 1.5),
               (0, -5, 180, 1.0), (0, 5, 180, 1.0), (10, 5, 180, 1.0), (15, 10, 180, 1.0),
               (20, 15, 180, 1.0)]


@pytest.mark.parametrize("args", PAPER_GAITS)
def test_coulomb_regularisation_does_not_matter(args):
    a = sim(*args, steps=8, eps=1e-3)
    b = sim(*args, steps=8, eps=1e-4)
    assert np.abs(a.footholds - b.footholds).max() < 1e-4  # 0.1 mm


@pytest.mark.parametrize("args", PAPER_GAITS)
def test_rk4_agrees_with_cvodes(args):
    a = sim(*args, steps=8, method="rk4")
    b = sim(*args, steps=8, method="cvodes")
    assert np.abs(a.footholds - b.footholds).max() < 1e-4


@pytest.mark.parametrize("steps", [5, 7, 9])
def test_odd_step_count_measures_whole_strides(steps):
    """Odd steps: the velocity leaves the last step out, so Am = 0 shows no sideways drift.

    The two hands hold on at different x (about 0.13 m apart); footholds[2] and the last
    foothold of an odd run are different hands, and their offset over the run would read as
    a drift of ~0.13 m / ((steps - 2) tp / 2).
    """
    gait = g.Gait.from_degrees(0, -5, 180, 2)
    odd = g.simulate(gait, steps=steps)
    even = g.simulate(gait, steps=steps - 1)
    assert abs(odd.velocity[0]) < 1e-3
    np.testing.assert_allclose(odd.velocity, even.velocity, atol=1e-12)
    fh = odd.footholds
    assert abs(fh[-1, 0] - fh[2, 0]) > 0.05, "the premise: the hands hold on at different x"
