"""The fit's time-offset scan on a shared time grid (gaitopt.fit.offset_scan) against the
direct evaluation it replaces, and the fit's answers with and without abandoning starts."""

from __future__ import annotations

import math
from pathlib import Path

import fit_data as fd
import numpy as np
import pytest

from gaitopt.core.gait import Gait
from gaitopt.fit import Recording, Run
from gaitopt.fit.offset_scan import correlate, offset_costs, scan_grid
from gaitopt.fit.solve import Calibration


def test_correlate_is_the_direct_sum():
    rng = np.random.default_rng(0)
    x, y = rng.normal(size=(37, 2)), rng.normal(size=(37 + 50, 2))
    count = 51
    want = np.array([sum(x[k] @ y[k + count - 1 - m] for k in range(len(x)))
                     for m in range(count)])
    np.testing.assert_allclose(correlate(x, y, count), want, rtol=1e-12, atol=1e-12)
    want1 = [x[:, 0] @ y[count - 1 - m:count - 1 - m + len(x), 0] for m in range(count)]
    np.testing.assert_allclose(correlate(x[:, 0], y[:, 0], count), want1, rtol=1e-12,
                               atol=1e-12)


def _run(steps: int = 8, jitter: float = 0.0, seed: int = 0) -> Run:
    gd = (0.0, -5.0, 180.0, 2.0)
    t, xy = fd.recording(gd, steps, seed=seed)
    if jitter:
        t = t + np.random.default_rng(seed + 1).uniform(-jitter, jitter, t.shape)
    rec = Recording(path=Path("r.csv"), t=t, xy=xy, sha256="", rows=np.arange(len(t)) + 2)
    return Run(rec, Gait.from_degrees(*gd))


def _direct(tr, rec, grid, axes, origin):
    com = tr.at(rec.t[None, :] - grid[:, None], sensitivities=False)[0]
    d = rec.xy[None, :, :axes] - com[..., :axes]
    d = d - (d.mean(axis=1, keepdims=True) if origin is None else np.asarray(origin)[:axes])
    return np.sum(d * d, axis=(1, 2))


@pytest.mark.parametrize("axes,origin", [(2, None), (1, None), (2, (0.412, 1.735))])
@pytest.mark.parametrize("jitter", [0.0, 0.002])
def test_scan_costs_equal_the_direct_evaluation(axes, origin, jitter):
    cal = Calibration([_run(jitter=jitter)])
    s = cal.setups[0]
    trs = cal.trajectories(cal.z_start, full=True)
    assert trs is not None, "the model runs at the robot file's values"
    tr = trs[0]
    rec, (lo, hi) = s.run.recording, s.off_bounds
    delta, n = scan_grid(lo, hi, rec.sample_period, min(rec.sample_period / 2, 2.0 / 100))
    assert delta == pytest.approx(rec.sample_period / 2) and lo + (n - 1) * delta <= hi
    grid = lo + delta * np.arange(n)
    want = _direct(tr, rec, grid, axes, origin)
    got = offset_costs(rec.t, rec.xy[:, :axes], lo, delta, n,
                       lambda tau: tr.at(tau, sensitivities=False)[0],
                       None if origin is None else np.asarray(origin))
    if jitter == 0:  # a fixed sample rate: the same costs, to rounding
        np.testing.assert_allclose(got, want, rtol=1e-9, atol=1e-10)
        assert np.argmin(got) == np.argmin(want)
    else:  # jittered times: the model interpolated between grid points (sub-mm)
        np.testing.assert_allclose(got, want, rtol=0.05, atol=2e-3)
        assert abs(grid[np.argmin(got)] - grid[np.argmin(want)]) <= delta


def test_the_scan_grid_puts_every_offset_on_the_samples_grid():
    delta, n = scan_grid(-4.0, 10.0, 1 / 30, 2.0 / 100)
    assert delta == pytest.approx(1 / 60) and n == math.floor(14 / delta + 1e-9) + 1
    delta, n = scan_grid(0.0, 1.0, 0.1, 0.01)  # 100 Hz grid for 10 Hz data
    assert delta == pytest.approx(0.01) and n == 101


def _fits(runs):
    a = Calibration(runs).solve()
    b = Calibration(runs).solve(abandon_ratio=None)
    return a, b


@pytest.mark.slow
@pytest.mark.parametrize("case", ["one run", "three runs", "a late start"])
def test_abandoning_starts_keeps_the_answer(case):
    if case == "one run":
        runs = [_run(16)]
    elif case == "three runs":
        runs = []
        for i, tp in enumerate((2.0, 1.5, 1.0)):
            t, xy = fd.recording((0.0, -5.0, 180.0, tp), 8, seed=i)
            runs.append(Run(Recording(path=Path(f"r{i}.csv"), t=t, xy=xy, sha256="",
                                      rows=np.arange(len(t)) + 2),
                            Gait.from_degrees(0.0, -5.0, 180.0, tp)))
    else:  # the best start is not the first one tried
        gd = (10.0, 5.0, 90.0, 1.5)
        t, xy = fd.recording(gd, 12, seed=0)
        runs = [Run(Recording(path=Path("r.csv"), t=t, xy=xy, sha256="",
                              rows=np.arange(len(t)) + 2), Gait.from_degrees(*gd))]
    a, b = _fits(runs)
    assert a.status == b.status == "success"
    for k in ("F", "C"):
        assert a.params[k] == pytest.approx(b.params[k], rel=1e-9, abs=1e-9)
        assert a.stderr[k] == pytest.approx(b.stderr[k], rel=1e-6)
    for ra, rb in zip(a.runs, b.runs):
        assert ra.time_offset_s == pytest.approx(rb.time_offset_s, abs=1e-9)
    assert a.starts == b.starts
