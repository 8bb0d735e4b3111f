"""Text summary of a calibration (:class:`gaitopt.fit.FitResult`)."""

from __future__ import annotations

import math

from gaitopt.fit.result import FitResult


def fit_summary(result: FitResult) -> str:
    """A short human-readable summary: status, fitted values, uncertainty, each run's fit."""
    lines = [f"status: {result.status}: {result.message}" if not result.success
             else f"status: {result.status} ({result.method} least squares, {len(result.runs)} "
                  f"run(s), {result.starts} start(s), {result.iterations} iterations, "
                  f"{result.solve_time_s:.2f} s)"]
    if result.params:
        lines.append(f"{'parameter':>10} {'value':>12} {'std. error':>12} {'rel.':>7}  unit")
        rel = result.relative_stderr
        for k, v in result.params.items():
            se, r = result.stderr[k], rel[k]
            rtxt = f"{100 * r:6.1f}%" if math.isfinite(r) else "    n/a"
            setxt = f"{se:12.4g}" if math.isfinite(se) else f"{'inf' if se > 0 else 'n/a':>12}"
            lines.append(f"{k:>10} {v:12.5g} {setxt} {rtxt}  {result.units[k]}")
        for a, b, c in result.correlation_pairs():
            lines.append(f"correlation {a}-{b}: " + (f"{c:+.3f}" if math.isfinite(c) else "n/a"))
    if math.isfinite(result.rms_residual_m):
        lines.append(f"RMS residual: {1000 * result.rms_residual_m:.3f} mm "
                     f"({'x only' if result.method == 'lateral' else 'x and y'}); "
                     f"identifiable: {'yes' if result.identifiable else 'NO'}")
    for run in result.runs:
        rse = run.stderr
        off = f"{run.time_offset_s:.4f} s" + (f" +- {1000 * rse['time_offset_s']:.1f} ms"
                                              if math.isfinite(rse.get("time_offset_s", math.nan))
                                              else "")
        rot = f", rotation {run.rotation_deg:+.2f} deg" if "rotation_deg" in rse else ""
        used = (f" (fitted as {run.samples_used})" if run.samples_used
                and run.samples_used != run.samples else "")
        lines.append(f"run {run.file}: {run.samples} samples{used}, gait starts at {off}, "
                     f"origin ({run.origin_m[0]:.4f}, {run.origin_m[1]:.4f}) m{rot}, RMS "
                     f"residual {1000 * run.rms_residual_m:.3f} mm")
    for w in result.warnings:
        lines.append(f"WARNING: {w}")
    return "\n".join(lines)
