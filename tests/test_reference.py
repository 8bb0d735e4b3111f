"""gaitopt's CasADi simulation against the independent numpy/scipy model (tests/scipy_model.py).

The scipy model derives the time derivatives of the prescribed motion by hand and integrates
with DOP853 at rtol 1e-11; gaitopt uses CasADi's AD with CVODES (reference) or compiled RK4
(default). Agreement checks the equations, the signs of model.md, the reset map and AD.
"""

from __future__ import annotations

import math
from functools import cache

import numpy as np
import pytest
import scipy_model as sm

import gaitopt as g

# (Am, Om, phim, tp) in deg, deg, deg, s
CVODES_GAITS = [(0, -5, 180, 2), (0, -5, 180, 1), (10, 5, 180, 1), (20, 15, 180, 2),
                (0, 5, 180, 1.5)]
# The paper's gaits: Fig. 8 (tp 2 s, Om -5/0/+5), Fig. 9 (Om -5, tp 2/1.5/1 s),
# Fig. 10 (lateral, (Om, Am) = (5, 10), (10, 15), (15, 20); shown here at tp 2 s and 1 s).
PAPER_GAITS = sorted({(0, -5, 180, 2), (0, 0, 180, 2), (0, 5, 180, 2),
                      (0, -5, 180, 1.5), (0, -5, 180, 1),
                      (10, 5, 180, 2), (15, 10, 180, 2), (20, 15, 180, 2),
                      (10, 5, 180, 1), (15, 10, 180, 1), (20, 15, 180, 1)})
STEPS = 8


@cache
def robot():
    return g.load_robot()


@cache
def reference(gait_deg, F=None):
    rb = robot() if F is None else robot().replace(F=F)
    return sm.simulate(*sm.gait_from_degrees(*gait_deg), rb, steps=STEPS)


def ids(gaits):
    return ["Am{}_Om{}_phim{}_tp{}".format(*gd) for gd in gaits]


@pytest.mark.parametrize("gait_deg", CVODES_GAITS, ids=ids(CVODES_GAITS))
def test_cvodes_matches_scipy_model(gait_deg):
    res = g.simulate(g.Gait.from_degrees(*gait_deg), robot(), steps=STEPS, method="cvodes")
    ref = reference(gait_deg)
    assert res.success, res.message
    assert res.footholds.shape == ref.footholds.shape == (STEPS + 1, 2)
    err = np.abs(res.footholds - ref.footholds).max()
    assert err < 1e-6, f"footholds differ by {err:.3e} m"
    # stance state at the end of every phase (each step's grid ends at the switch time)
    per = len(res.t) // STEPS
    ends = np.arange(1, STEPS + 1) * per - 1
    assert np.allclose(res.theta[ends], ref.x_end[:, 0], rtol=0, atol=1e-6)
    assert np.allclose(res.theta_dot[ends], ref.x_end[:, 1], rtol=0, atol=1e-5)
    starts = np.arange(STEPS) * per
    assert np.allclose(res.theta[starts], ref.x_start[:, 0], rtol=0, atol=1e-6)
    assert np.allclose(res.theta_dot[starts], ref.x_start[:, 1], rtol=0, atol=1e-5)


@pytest.mark.parametrize("gait_deg", PAPER_GAITS, ids=ids(PAPER_GAITS))
def test_default_rk4_matches_scipy_model(gait_deg):
    res = g.simulate(g.Gait.from_degrees(*gait_deg), robot(), steps=STEPS)
    ref = reference(gait_deg)
    assert res.success, res.message
    err = np.abs(res.footholds - ref.footholds).max()
    assert err < 1e-4, f"RK4 footholds differ by {err:.3e} m after {STEPS} steps"


def test_comparison_is_discriminating():
    """A 1 % change of the Coulomb friction moves the footholds far beyond the 1e-6 m
    tolerance, so the tolerance above is not vacuous."""
    gd = CVODES_GAITS[0]
    diff = np.abs(reference(gd, F=robot().F * 1.01).footholds - reference(gd).footholds).max()
    assert diff > 1e-4


def test_scipy_model_lateral_gait_moves_sideways():
    """Sanity of the reference itself: the lateral gait of Fig. 10 climbs to the right."""
    fh = reference((20, 15, 180, 2)).footholds
    assert fh[-1, 0] > 0.3


# --- the hand derivation of the scipy model against finite differences of itself -------

FD_GAITS = [(0, -5, 180, 2), (10, 5, 180, 1), (20, 15, 180, 1.5), (15, 10, 90, 1)]


def _fd_check(analytic, fd, what):
    scale = np.max(np.abs(analytic))
    assert scale > 0
    err = np.max(np.abs(analytic - fd)) / scale
    assert err < 1e-6, f"{what}: relative error {err:.2e}"


@pytest.mark.parametrize("gait_deg", FD_GAITS, ids=ids(FD_GAITS))
@pytest.mark.parametrize("side", [sm.LEFT, sm.RIGHT], ids=["left", "right"])
def test_analytic_derivatives_match_finite_differences(gait_deg, side):
    md = sm.Model.make(*sm.gait_from_degrees(*gait_deg), robot())
    t = np.linspace(0.0, md.tp, 401)
    h = 1e-5 * md.tp

    def kin(tt):
        return sm.hand_kinematics(md, side, tt)

    k, kp, km = kin(t), kin(t + h), kin(t - h)

    def d1(name):  # central first difference
        return (kp[name] - km[name]) / (2 * h)

    _fd_check(k["r_d"], d1("r"), "r_dot")
    _fd_check(k["r_dd"], d1("r_d"), "r_ddot")
    _fd_check(k["psi_d"], d1("psi"), "psi_dot")
    _fd_check(k["psi_dd"], d1("psi_d"), "psi_ddot")
    _fd_check(k["u_d"], d1("u"), "u_dot")
    if gait_deg[0] != 0:
        _fd_check(k["thm_d"], d1("thm"), "theta_m_dot")
        _fd_check(k["thm_dd"], d1("thm_d"), "theta_m_ddot")
    else:
        assert np.all(k["thm_dd"] == 0)
    # psi'' straight from psi(t) (second central difference; larger step against round-off)
    H = 1e-3 * md.tp
    psi_dd_fd = (kin(t + H)["psi"] - 2 * k["psi"] + kin(t - H)["psi"]) / H**2
    err = np.max(np.abs(k["psi_dd"] - psi_dd_fd)) / np.max(np.abs(k["psi_dd"]))
    assert err < 1e-4, f"psi_ddot vs second difference of psi: relative error {err:.2e}"


def test_geometry_matches_equations_1_and_4_directly():
    """r and psi against the triangle hand-shoulder-COM built from section 3's vectors."""
    md = sm.Model.make(*sm.gait_from_degrees(10, 5, 180, 1), robot())
    for side in (sm.LEFT, sm.RIGHT):
        for t in np.linspace(0, md.tp, 7):
            k = sm.hand_kinematics(md, side, t)
            thm, u = k["thm"], k["u"]
            shoulder = np.array([-side * md.a * math.cos(md.alpha), md.a * math.sin(md.alpha)])
            hand = shoulder + u * np.array([-side * math.sin(thm), math.cos(thm)])
            assert np.isclose(np.linalg.norm(hand), k["r"], rtol=1e-12)
            to_com, to_sh = -hand, shoulder - hand
            cos_psi = to_com @ to_sh / (np.linalg.norm(to_com) * np.linalg.norm(to_sh))
            assert np.isclose(math.acos(cos_psi), k["psi"], rtol=1e-10)
