"""Calibration to recorded climbs: recovery from synthetic climbs, uncertainty, identifiability, and
an independent route (scipy least squares over the scipy model).

The synthetic recordings come from ``tests/scipy_model.py`` (``fit_data.recording``), not
from gaitopt's integrator, at a resistance that differs from the robot file's, with a
rest segment before the gait, a time offset that is not a multiple of the sample period,
a shifted origin and Gaussian noise.
"""

from __future__ import annotations

import math

import fit_data as fd
import numpy as np
import pytest
import scipy_model as sm
from scipy.optimize import least_squares

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.gait import Gait
from gaitopt.core.robot import load_robot
from gaitopt.fit import FIT_PARAMS, Run, fit, read_recording, synthetic_recording
from gaitopt.fit.lm import levenberg_marquardt
from gaitopt.fit.predict import Predictor
from gaitopt.model.params import param_vector
from gaitopt.sim.sinusoid import simulate

VERTICAL = (0.0, -5.0, 180.0, 2.0)  # Figs. 8/9: Am, Om, phim deg, tp s
FAST = (0.0, -5.0, 180.0, 1.0)


def make_run(tmp_path, gait_deg, steps, name="climb.csv", **kw) -> Run:
    t, xy = fd.recording(gait_deg, steps, **kw)
    path = fd.write_csv(tmp_path / name, t, xy)
    return Run(read_recording(path), Gait.from_degrees(*gait_deg))


@pytest.fixture(scope="module")
def vertical_run(tmp_path_factory):
    return make_run(tmp_path_factory.mktemp("fit"), VERTICAL, 8)


@pytest.fixture(scope="module")
def vertical_fit(vertical_run):
    return fit([vertical_run], load_robot())


# ------------------------------------------------------------------ the prediction
def test_prediction_matches_the_scipy_model_between_nodes():
    """The interpolated COM at off-node times (and at rest before t = 0) vs scipy."""
    rob = load_robot()
    gait = Gait.from_degrees(10, 5, 180, 1.5)  # a Fig. 10-like lateral gait
    tau = np.arange(-0.4, 5.6, 1 / 37.0)
    tr = Predictor(9, ("F",)).simulate(param_vector(gait, rob), 0.1)
    assert tr is not None
    ref = sm.com_at(gait.Am, gait.Om, gait.phim, gait.tp, rob, tau, theta_b0=0.1)
    assert np.abs(tr.at(tau)[0] - ref).max() < 2e-4  # m; noise in the tests is 3 mm
    sim = simulate(gait, rob, steps=2, theta_b0=0.1)
    assert np.allclose(tr.at(np.array([-1.0, 0.0]))[0], sim.com[0], atol=1e-12)


def test_sensitivities_are_exact():
    """d COM / d(F, C, m, alpha) and d COM / d tau against central differences."""
    rob = load_robot()
    gait = Gait.from_degrees(0, -5, 180, 2.0)
    names = ("F", "C", "m", "alpha")
    pred = Predictor(5, names)
    p = param_vector(gait, rob)
    tau = np.array([-0.2, 0.137, 0.83, 1.41, 2.2, 3.77])  # rest, inside steps
    def run(q: np.ndarray):
        tr = pred.simulate(q, 0.0)
        assert tr is not None
        return tr

    com, rate, dpar = run(p).at(tau)
    assert dpar is not None
    for j, name in enumerate(names):
        h = 1e-6 * max(abs(p[model.INDEX[name]]), 1.0)
        q1, q2 = p.copy(), p.copy()
        q1[model.INDEX[name]] += h
        q2[model.INDEX[name]] -= h
        fdiff = (run(q1).at(tau)[0] - run(q2).at(tau)[0]) / (2 * h)
        assert np.allclose(dpar[..., j], fdiff, rtol=1e-5, atol=1e-9), name
    e = 1e-6
    tr = run(p)
    fdt = (tr.at(tau + e)[0] - tr.at(tau - e)[0]) / (2 * e)
    assert np.allclose(rate[1:], fdt[1:], rtol=1e-5, atol=1e-8)
    assert np.all(rate[0] == 0)  # at rest


# ------------------------------------------------------------------ the solver
def test_levenberg_marquardt_on_a_known_problem():
    """An exponential decay fit: the solution of scipy's least_squares; a bound holds."""
    t = np.linspace(0, 4, 30)
    y = 2.0 * np.exp(-1.3 * t) + 0.1 + 0.01 * np.sin(7 * t)

    def fun(z):
        e = np.exp(-z[1] * t)
        return z[0] * e + z[2] - y, np.column_stack([e, -z[0] * t * e, np.ones_like(t)])

    ref = least_squares(lambda z: fun(z)[0], [1, 1, 0], jac=lambda z: fun(z)[1],
                        xtol=1e-14, ftol=1e-14, gtol=1e-14)
    res = levenberg_marquardt(fun, np.array([1.0, 1.0, 0.0]), np.full(3, -np.inf),
                              np.full(3, np.inf))
    assert res is not None and res.converged
    assert np.allclose(res.z, ref.x, rtol=1e-7)
    lo = np.array([-np.inf, 1.5, -np.inf])
    res_b = levenberg_marquardt(fun, np.array([1.0, 2.0, 0.0]), lo, np.full(3, np.inf))
    ref_b = least_squares(lambda z: fun(z)[0], [1, 2, 0], jac=lambda z: fun(z)[1],
                          bounds=(lo, np.inf), xtol=1e-14, ftol=1e-14, gtol=1e-14)
    assert res_b is not None and res_b.converged
    assert res_b.z[1] == 1.5  # exactly on the bound: the step is clipped to it
    assert np.allclose(res_b.z, ref_b.x, rtol=1e-6)


# ------------------------------------------------------------------ recovery
def test_recovers_resistance_offset_and_origin(vertical_fit):
    res = vertical_fit
    assert res.success, res.message
    for name, true in (("F", fd.TRUE_F), ("C", fd.TRUE_C)):
        err = abs(res.params[name] - true)
        assert err < 0.10 * true, (name, res.params[name])
        assert err < 3 * res.stderr[name], (name, res.params[name], res.stderr[name])
    run = res.runs[0]
    assert abs(run.time_offset_s - fd.OFFSET) < 1 / fd.RATE
    assert math.dist(run.origin_m, fd.ORIGIN) < 0.005
    assert 0.9 * fd.NOISE < res.rms_residual_m < 1.1 * fd.NOISE
    assert res.identifiable and not res.warnings
    assert res.robot.F == res.params["F"] and res.robot.C == res.params["C"]
    assert res.robot.m == load_robot().m  # everything not fitted is the robot file's


def test_lateral_gait_with_camera_rotation(tmp_path):
    """A lateral (Fig. 10-like) gait filmed by a camera rotated 2 deg; --fit-rotation."""
    run = make_run(tmp_path, (10.0, 5.0, 180.0, 1.5), 8, rotation_deg=2.0, seed=3)
    plain = fit([run], load_robot())
    rot = fit([run], load_robot(), fit_rotation=True)
    assert rot.success, rot.message
    assert abs(rot.runs[0].rotation_deg - 2.0) < 3 * rot.runs[0].stderr["rotation_deg"]
    assert abs(rot.runs[0].rotation_deg - 2.0) < 0.2
    for name, true in (("F", fd.TRUE_F), ("C", fd.TRUE_C)):
        assert abs(rot.params[name] - true) < min(0.1 * true, 3 * rot.stderr[name])
    assert rot.rms_residual_m < 1.1 * fd.NOISE < plain.rms_residual_m
    assert "rotation_deg" in rot.to_dict()["runs"][0]
    assert "rotation_deg" not in plain.to_dict()["runs"][0]


def test_known_offset_and_origin_are_kept(vertical_run):
    known = Run(vertical_run.recording, vertical_run.gait, time_offset=fd.OFFSET,
                origin=fd.ORIGIN)
    res = fit([known], load_robot())
    assert res.success
    assert res.runs[0].time_offset_s == fd.OFFSET and res.runs[0].origin_m == fd.ORIGIN
    assert "time_offset_s" not in res.runs[0].stderr
    for name, true in (("F", fd.TRUE_F), ("C", fd.TRUE_C)):
        assert abs(res.params[name] - true) < 3 * res.stderr[name]


def test_only_the_offset_and_origin_with_no_physical_parameter(vertical_run):
    """params=() fits the nuisances alone (the calibration notebook's "paper's F, C" fit):
    with the robot at the data's true F, C it finds the true offset and origin."""
    res = fit([vertical_run], load_robot().replace(F=fd.TRUE_F, C=fd.TRUE_C), params=())
    assert res.success, res.message
    assert res.params == {} and res.stderr == {}
    assert abs(res.runs[0].time_offset_s - fd.OFFSET) < 1 / fd.RATE
    assert math.dist(res.runs[0].origin_m, fd.ORIGIN) < 0.005
    assert 0.9 * fd.NOISE < res.rms_residual_m < 1.1 * fd.NOISE


def test_lateral_method_fits_x_only(vertical_run, vertical_fit):
    res = fit([vertical_run], load_robot(), method="lateral")
    assert res.success
    for name, true in (("F", fd.TRUE_F), ("C", fd.TRUE_C)):
        assert abs(res.params[name] - true) < 3 * res.stderr[name]
    # x only: fewer residuals, so larger standard errors than with x and y
    assert res.stderr["F"] > vertical_fit.stderr["F"]
    resid = res.runs[0].residual
    assert math.isclose(res.rms_residual_m, float(np.sqrt(np.mean(resid[:, 0] ** 2))),
                        rel_tol=1e-9)
    assert abs(res.runs[0].origin_m[1] - fd.ORIGIN[1]) < 0.005  # y origin estimated after


def test_two_runs_at_different_tp_shrink_the_standard_errors(tmp_path, vertical_run,
                                                              vertical_fit):
    fast = make_run(tmp_path, FAST, 8, name="fast.csv", seed=1, offset=0.8123)
    alone = fit([fast], load_robot())
    both = fit([vertical_run, fast], load_robot())
    assert both.success and both.identifiable
    for name in ("F", "C"):
        assert both.stderr[name] < min(alone.stderr[name], vertical_fit.stderr[name])
        assert abs(both.params[name] - getattr(fd, f"TRUE_{name}")) < 3 * both.stderr[name]
    assert [r.file for r in both.runs] == [vertical_run.file, fast.file]
    assert abs(both.runs[1].time_offset_s - 0.8123) < 1 / fd.RATE


def test_standard_errors_match_the_scatter_over_noise_draws():
    """sigma^2 (J^T J)^-1 against the spread of the estimates over 16 noise draws."""
    rob, truth = load_robot(), load_robot().replace(F=fd.TRUE_F, C=fd.TRUE_C)
    gait = Gait.from_degrees(*VERTICAL)
    est, ses = [], []
    for seed in range(16):
        t, xy = synthetic_recording(gait, truth, 7.0, 30.0, 1.0, (0.2, 0.5), 0.004, seed=seed)
        from gaitopt.fit.data import Recording
        rec = Recording(path=__import__("pathlib").Path(f"mc{seed}.csv"), t=t, xy=xy,
                        sha256="", rows=np.arange(len(t)) + 2)
        res = fit([Run(rec, gait)], rob, starts=2)
        est.append([res.params["F"], res.params["C"]])
        ses.append([res.stderr["F"], res.stderr["C"]])
    ratio = np.std(est, axis=0, ddof=1) / np.mean(ses, axis=0)
    assert np.all((ratio > 0.6) & (ratio < 1.5)), ratio
    assert np.all(np.abs(np.mean(est, axis=0) - [fd.TRUE_F, fd.TRUE_C])
                  < 3 * np.mean(ses, axis=0) / 4)  # unbiased within 3 standard errors of the mean


# ------------------------------------------------------------------ identifiability
def test_short_lateral_run_does_not_separate_F_and_C(tmp_path):
    """The paper's method on a short, coarsely digitised video: two strides at tp = 1 s,
    x only, 10 mm noise.

    F and C move the lateral swing in nearly the same way (correlation about -0.99), so
    their relative standard errors exceed 25 % (F's 68 % here; over 8 noise draws every one
    had F or C above 25 %): the warning, identifiable false. A second run at another tp (as
    the warning advises) shrinks the standard errors.
    """
    short = make_run(tmp_path, FAST, 4.2, name="short.csv", noise=0.01, seed=1, offset=0.6)
    res = fit([short], load_robot(), method="lateral")
    assert res.success
    assert not res.identifiable
    assert res.relative_stderr["F"] > 0.4
    assert res.correlation[0, 1] < -0.95
    assert any("not separately determined" in w and "another tp" in w for w in res.warnings)
    assert "WARNING" in res.message
    other = make_run(tmp_path, VERTICAL, 8, name="slow.csv", noise=0.01, seed=6)
    both = fit([short, other], load_robot(), method="lateral")
    assert both.stderr["F"] < 0.5 * res.stderr["F"] and both.stderr["C"] < 0.5 * res.stderr["C"]


def test_mass_with_the_resistance_is_not_identifiable(vertical_run):
    """The equations depend on F, C and m only through F/m and C/m: J^T J is singular."""
    res = fit([vertical_run], load_robot(), params="F,C,m")
    assert res.success
    assert not res.identifiable
    assert all(math.isinf(res.stderr[k]) for k in ("F", "C", "m"))
    assert any("singular" in w for w in res.warnings)
    assert math.isclose(res.params["F"] / res.params["m"], fd.TRUE_F / 5.0, rel_tol=0.1)
    assert math.isclose(res.params["C"] / res.params["m"], fd.TRUE_C / 5.0, rel_tol=0.1)


def test_fitting_another_parameter_alone(tmp_path):
    """Rg (a geometry-free inertia term) from a climb of a robot with a larger Rg."""
    run = make_run(tmp_path, VERTICAL, 8, Rg=0.13, F=2.5, C=17.5)
    res = fit([run], load_robot(), params="Rg")
    assert res.success and res.identifiable
    assert abs(res.params["Rg"] - 0.13) < min(0.013, 3 * res.stderr["Rg"])


# ------------------------------------------------------------------ independent route
def test_scipy_least_squares_over_the_scipy_model_agrees(vertical_run, vertical_fit):
    """scipy.optimize.least_squares (finite-difference Jacobian) over tests/scipy_model.py,
    from the robot file's values, finds the same optimum and standard errors."""
    rec, g = vertical_run.recording, vertical_run.gait
    base = fd.phys()

    def residual(z):
        F, C, off, ox, oy = z
        com = sm.com_at(g.Am, g.Om, g.phim, g.tp, dict(base, F=F, C=C), rec.t - off)
        return (np.array([ox, oy]) + com - rec.xy).ravel()

    com0 = sm.com_at(g.Am, g.Om, g.phim, g.tp, base, np.array([-1.0]))[0]
    z0 = [2.5, 17.5, fd.OFFSET + 0.04, *(rec.xy[:5].mean(axis=0) - com0)]
    ref = least_squares(residual, z0, x_scale="jac", diff_step=1e-7, xtol=1e-10, ftol=1e-10)
    assert ref.success
    ours = vertical_fit
    J = ref.jac
    cov = np.linalg.inv(J.T @ J) * 2 * ref.cost / (len(ref.fun) - 5)
    se = np.sqrt(np.diag(cov))
    for i, name in enumerate(("F", "C")):
        assert abs(ref.x[i] - ours.params[name]) < 0.1 * ours.stderr[name]
        assert math.isclose(se[i], ours.stderr[name], rel_tol=0.05)
    assert abs(ref.x[2] - ours.runs[0].time_offset_s) < 1e-3
    assert math.dist(ref.x[3:], ours.runs[0].origin_m) < 2e-4


# ------------------------------------------------------------------ library input checks
def test_unknown_parameter_lists_the_valid_ones(vertical_run):
    with pytest.raises(InputError, match="unknown parameter 'Q'.*F, C"):
        fit([vertical_run], load_robot(), params="F,Q")
    assert set(FIT_PARAMS) == {"m", "Rg", "a", "alpha_deg", "ln", "l1", "l2", "g", "F", "C",
                               "eps"}


def test_bad_arguments(vertical_run):
    with pytest.raises(InputError, match="method"):
        fit([vertical_run], method="y")
    with pytest.raises(InputError, match="at least one run"):
        fit([])
    with pytest.raises(InputError, match="starts"):
        fit([vertical_run], starts=0)


def test_non_convergence_is_a_failed_status(vertical_run):
    res = fit([vertical_run], load_robot(), max_iter=1, starts=1)
    assert res.status == "failed" and not res.success
    assert "maximum number of iterations (1)" in res.message
    assert res.robot is None and not res.identifiable
    d = res.to_dict()
    assert d["status"] == "failed" and d["message"] == res.message


# ------------------------------------------------------------------ landscape, predictions
def test_cost_grid_is_lowest_at_the_fit(vertical_run):
    from gaitopt.fit import Calibration, cost_grid

    cal = Calibration([vertical_run], load_robot())
    res = cal.solve()
    F0, C0 = res.params["F"], res.params["C"]
    J = cost_grid(cal, res, F=[F0 - 0.3, F0, F0 + 0.3], C=[C0 - 0.8, C0, C0 + 0.8])
    n_res = 2 * vertical_run.recording.t.size
    assert J[1, 1] == pytest.approx(0.5 * n_res * res.rms_residual_m ** 2, rel=1e-9)
    assert np.nanargmin(J) == 4  # the centre
    # along the valley (F up, C down: the negative correlation) the cost rises least
    assert J[2, 0] - J[1, 1] < J[2, 2] - J[1, 1]
    with pytest.raises(InputError, match="not a fitted parameter"):
        cost_grid(cal, res, m=[5.0])


def test_predicted_velocity_and_its_uncertainty(vertical_fit):
    from gaitopt.fit import predicted_velocity

    gait = Gait.from_degrees(10, 5, 180, 2.0)
    pred = predicted_velocity(vertical_fit, gait)
    rob = vertical_fit.robot
    assert np.allclose(pred.velocity, simulate(gait, rob).velocity, atol=1e-6)
    # the covariance is J Sigma J^T with J from AD: check J by central differences of simulate
    se = np.array([vertical_fit.stderr["F"], vertical_fit.stderr["C"]])
    Sigma = vertical_fit.correlation * np.outer(se, se)
    cols = []
    for name in ("F", "C"):
        h = 1e-4
        vp = simulate(gait, rob.replace(**{name: getattr(rob, name) + h})).velocity
        vm = simulate(gait, rob.replace(**{name: getattr(rob, name) - h})).velocity
        cols.append((vp - vm) / (2 * h))
    Jfd = np.column_stack(cols)
    assert np.allclose(pred.covariance, Jfd @ Sigma @ Jfd.T, rtol=1e-3, atol=1e-14)
    assert 0 < pred.speed_se < 0.01 and 0 < pred.heading_se_deg < 1
