"""Benchmark: the fit's time against the recording's length, and against a plain
least-squares loop (issue 21).

Run:  python3 bench/bench_fit_length.py [--reps 5] [--strides 4,8,32]

The data: one synthetic recording per length, made by the independent scipy model
(tests/fit_data.py: F = 3.5 N, C = 22 N s/m, 30 Hz, 3 mm noise, 1.2345 s of rest before the
gait, a shifted origin) of the vertical gait (0, -5, 180 deg, tp 2 s), 4, 8 and 32 strides.
Unknowns: F, C, the time offset and the origin (x, y).

Measured side by side in one process, interleaved round by round, after a warm-up:

1. ``gaitopt.fit.fit(runs)``: the whole user-facing fit (offset scan, nuisance refinement,
   4 Levenberg-Marquardt starts, uncertainty, per-run results);
2. the baseline: ``scipy.optimize.least_squares`` (trust-region reflective, 2-point
   finite-difference Jacobian) over gaitopt's own ``simulate`` (compiled RK4, 40 steps per
   stance phase as the fit's prediction, the COM sampled at every RK4 step and linearly
   interpolated at the recording's times), from one start near the answer: the robot file's
   F and C, the true offset + 40 ms, the origin from the first samples. No scan, no
   multistart. The ratio is against this, the fastest loop; the same loop with a cubic spline
   through the samples (closer to the fit's Hermite interpolant: the same F and C as the fit
   to 1e-3) is slower and shown beside it.

Prints a Markdown table: medians with the interquartile range, the ratio fit / baseline
per length and the ratio of the fit's time at the longest to the shortest recording.
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from pathlib import Path

import numpy as np
from machine import cpu_name  # bench/machine.py (the script's own folder)
from scipy.interpolate import CubicSpline
from scipy.optimize import least_squares

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent / "tests"))
import fit_data as fd  # noqa: E402

import gaitopt  # noqa: E402
from gaitopt.core.gait import Gait  # noqa: E402
from gaitopt.core.robot import load_robot  # noqa: E402
from gaitopt.fit import Recording, Run, fit  # noqa: E402

GAIT = (0.0, -5.0, 180.0, 2.0)




def make_run(strides: int, seed: int = 0) -> Run:
    t, xy = fd.recording(GAIT, 2 * strides, seed=seed)
    rec = Recording(path=Path(f"run{strides}.csv"), t=t, xy=xy, sha256="",
                    rows=np.arange(len(t)) + 2)
    return Run(rec, Gait.from_degrees(*GAIT))


def baseline(run: Run, cubic: bool = False) -> tuple[np.ndarray, int]:
    """scipy least_squares over gaitopt.simulate from near the answer: (z, evaluations).

    The COM at the recording's times: linear interpolation between the simulation's samples
    (the fastest), or a cubic spline through them (``cubic``: slower, and closer to the
    fit's Hermite interpolant)."""
    rob = load_robot()
    g, rec = run.gait, run.recording
    steps = int(np.ceil((rec.t[-1] - fd.OFFSET + 0.2) / (g.tp / 2))) + 1
    sim0 = gaitopt.simulate(g, rob, steps=steps, samples=40, substeps=1)

    def com_at(z: np.ndarray) -> np.ndarray | None:
        res = gaitopt.simulate(g, rob.replace(F=float(z[0]), C=float(z[1])), steps=steps,
                               samples=40, substeps=1)
        if not res.success:
            return None
        tau = rec.t - z[2]
        if cubic:
            t, first = np.unique(res.t, return_index=True)  # a switch repeats its instant
            com = CubicSpline(t, res.com[first])(np.clip(tau, 0.0, t[-1]))
            com[tau < 0] = res.com[0]  # at rest before the gait
            return com
        return np.column_stack([np.interp(tau, res.t, res.com[:, 0]),
                                np.interp(tau, res.t, res.com[:, 1])])

    def residual(z: np.ndarray) -> np.ndarray:
        com = com_at(z)
        if com is None:
            return np.full(2 * len(rec.t), 1e3)
        return (z[3:5] + com - rec.xy).ravel()

    origin0 = rec.xy[:5].mean(axis=0) - sim0.com[0]
    z0 = np.array([rob.F, rob.C, fd.OFFSET + 0.04, *origin0])
    out = least_squares(residual, z0, method="trf", jac="2-point",
                        bounds=([0.0, 0.0, -np.inf, -np.inf, -np.inf], np.inf))
    return out.x, out.nfev


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--reps", type=int, default=5)
    ap.add_argument("--strides", default="4,8,32")
    args = ap.parse_args()
    lengths = [int(s) for s in args.strides.split(",")]
    runs = {n: make_run(n) for n in lengths}
    for n in lengths:  # warm-up: compiled functions loaded, caches filled
        fit([runs[n]])
        baseline(runs[n])
        baseline(runs[n], cubic=True)
    times: dict[tuple[int, str], list[float]] = {}
    answers: dict[tuple[int, str], tuple] = {}
    for _ in range(args.reps):
        for n in lengths:
            t0 = time.perf_counter()
            res = fit([runs[n]])
            t1 = time.perf_counter()
            z, nfev = baseline(runs[n])
            t2 = time.perf_counter()
            zc, _ = baseline(runs[n], cubic=True)
            t3 = time.perf_counter()
            times.setdefault((n, "fit"), []).append(t1 - t0)
            times.setdefault((n, "base"), []).append(t2 - t1)
            times.setdefault((n, "cubic"), []).append(t3 - t2)
            answers[(n, "cubic")] = (zc[0], zc[1])
            answers[(n, "fit")] = (res.params["F"], res.params["C"], res.stderr["F"],
                                   res.stderr["C"], res.runs[0].time_offset_s)
            answers[(n, "base")] = (z[0], z[1], nfev, z[2])

    def q(v: list[float]) -> tuple[float, float, float]:
        a = np.percentile(v, [25, 50, 75])
        return float(a[1]), float(a[0]), float(a[2])

    print(f"{cpu_name()}, {len(__import__('os').sched_getaffinity(0))} CPUs; python "
          f"{platform.python_version()}, numpy {np.__version__}; {args.reps} interleaved "
          "rounds, medians (IQR)\n")
    print("| strides (frames) | `fit` (s) | baseline: least_squares over `simulate`, linear "
          "(s) | fit / baseline | the same, cubic spline (s) | F, C fit (N, N s/m) | F, C "
          "baseline linear; cubic | baseline evaluations |")
    print("|---:|---:|---:|---:|---:|---|---|---:|")
    for n in lengths:
        f, b, c = q(times[(n, "fit")]), q(times[(n, "base")]), q(times[(n, "cubic")])
        ratios = np.array(times[(n, "fit")]) / np.array(times[(n, "base")])
        fa, ba, ca = answers[(n, "fit")], answers[(n, "base")], answers[(n, "cubic")]
        print(f"| {n} ({len(runs[n].recording.t)}) | {f[0]:.3f} ({f[1]:.3f}-{f[2]:.3f}) | "
              f"{b[0]:.3f} ({b[1]:.3f}-{b[2]:.3f}) | {np.median(ratios):.2f} "
              f"({np.percentile(ratios, 25):.2f}-{np.percentile(ratios, 75):.2f}) | "
              f"{c[0]:.3f} ({c[1]:.3f}-{c[2]:.3f}) | "
              f"{fa[0]:.4f} ± {fa[2]:.3f}, {fa[1]:.3f} ± {fa[3]:.3f} | {ba[0]:.4f}, "
              f"{ba[1]:.3f}; {ca[0]:.4f}, {ca[1]:.3f} | {ba[2]} |")
    lo, hi = lengths[0], lengths[-1]
    growth = np.array(times[(hi, "fit")]) / np.array(times[(lo, "fit")])
    print(f"\nfit time {hi} strides / {lo} strides: median {np.median(growth):.2f} "
          f"(IQR {np.percentile(growth, 25):.2f}-{np.percentile(growth, 75):.2f}; "
          f"{hi / lo:g}x the frames)")


if __name__ == "__main__":
    main()
