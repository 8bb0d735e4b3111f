"""Human summaries, JSON objects and CSV tables of simulation results."""

from __future__ import annotations

import io
import json
import math
from collections.abc import Callable
from typing import Any

import numpy as np

from gaitopt.core.freeform import FreeFormGait, gait_dict
from gaitopt.core.results import Trajectory
from gaitopt.core.robot import HANDS, MOTORS, RobotParams
from gaitopt.sim.feasibility import effort_text, grab_table
from gaitopt.sim.results import SimResult
from gaitopt.sim.sinusoid import arm_state


def gait_text(gait: Any, digits: int | None = None) -> str:
    """The gait in words: ``Am 0 deg, Om -5 deg, phim 180 deg, tp 2 s`` (``digits``
    decimals, else ``:g``), or the free-form gait's label."""
    if isinstance(gait, FreeFormGait):
        return gait.label()
    gd = gait.degrees()
    if digits is None:
        return (f"Am {gd['Am']:g} deg, Om {gd['Om']:g} deg, phim {gd['phim']:g} deg, "
                f"tp {gd['tp']:g} s")
    return (f"Am {gd['Am']:.{digits}f} deg, Om {gd['Om']:.{digits}f} deg, phim "
            f"{gd['phim']:.{max(digits - 1, 0)}f} deg, tp {gd['tp']:.{digits + 1}f} s")


def signed_pair(v, digits: int = 3, width: int = 0) -> str:
    """``"(+0.000, +0.035)"``: two signed numbers rounded to ``digits``, never ``-0.000``.

    Parameters
    ----------
    v : sequence of two floats
        E.g. a velocity (vx, vy) in m/s; the unit is the caller's to add.
    digits : int
        Decimals shown.
    width : int
        Minimum width of each number (padded on the left), for aligned columns.
    """
    a, b = (round(float(x), digits) + 0.0 for x in v)  # + 0.0 turns -0.0 into 0.0
    return f"({a:+{width}.{digits}f}, {b:+{width}.{digits}f})"


def _clean(obj: Any) -> Any:
    """JSON-safe copy: numpy to Python, non-finite floats to None."""
    if isinstance(obj, dict):
        return {k: _clean(v) for k, v in obj.items()}
    if isinstance(obj, (list, tuple, np.ndarray)):
        return [_clean(v) for v in obj]
    if isinstance(obj, (float, np.floating)):
        return float(obj) if math.isfinite(obj) else None
    if isinstance(obj, np.integer):
        return int(obj)
    return obj


def dumps(obj: dict[str, Any]) -> str:
    """One JSON object on one line (NaN and inf become null)."""
    return json.dumps(_clean(obj), allow_nan=False)


def result_robot(result: Any) -> RobotParams:
    """The robot a simulation or schedule result was computed for.

    Raises
    ------
    ValueError
        The result carries none (``simulate`` and ``simulate_schedule`` always set it).
    """
    rob = result.robot
    if not isinstance(rob, RobotParams):
        raise ValueError(f"this {type(result).__name__} carries no robot")
    return rob


def energetics_dict(fig: Any) -> dict[str, Any]:
    """The three figures every answer reports (``energy_per_m_J``, ``cost_of_transport``,
    ``peak_wall_force_N``; null when unknown) and ``energetics``, all of
    :class:`gaitopt.sim.energetics.Energetics`."""
    if fig is None:
        return {"energy_per_m_J": None, "cost_of_transport": None, "peak_wall_force_N": None,
                "energetics": None}
    d = fig.to_dict()
    return {"energy_per_m_J": d["energy_per_m_J"], "cost_of_transport": d["cost_of_transport"],
            "peak_wall_force_N": d["peak_wall_force_N"], "energetics": d}


def energetics_text(fig: Any) -> str:
    """One line: energy per metre (J/m), cost of transport, peak wall force (N)."""
    if fig is None:
        return "energy: unknown (the steady-stride simulation failed)"
    per_m = "n/a (no headway)" if fig.energy_per_m_J is None else f"{fig.energy_per_m_J:.4g} J/m"
    cot = ("n/a (gains no height)" if fig.cost_of_transport is None
           else f"{fig.cost_of_transport:.3g}")
    return (f"energy (electrical, steady stride{', regen' if fig.regen else ''}): {per_m} along "
            f"heading {fig.heading_deg:.1f} deg, mean power {fig.mean_power_W:.3g} W, cost of "
            f"transport {cot}; peak wall force on the attached hand {fig.peak_wall_force_N:.4g} N")


def sim_dict(result: SimResult, clean: SimResult | None = None, energetics: Any = None,
             gait_file: dict[str, Any] | None = None) -> dict[str, Any]:
    """The simulation as a plain dict (the CLI's ``--json`` object). Units: m, m/s, deg, s.

    ``energetics`` (:func:`gaitopt.sim.energetics.gait_energetics` of the gait) adds the
    energy and wall-force figures; ``gait_file`` the gait file's name and SHA-256.

    A run with slipping grabs (``result.slips``) adds ``claw_slip`` true, ``slips`` (per grab:
    ``step``, ``hand``, ``t_s``, ``slip_m``, ``hook_speed``), ``slip_total_m`` and, with
    ``clean`` (the same run with clean grabs), ``clean_velocity`` and ``headway_kept`` (the
    share of the clean climb along its heading that the slipping one keeps).
    """
    rob = result_robot(result)
    d = {
        "status": result.status,
        "message": result.message,
        "gait": gait_dict(result.gait),
        "gait_file": gait_file,
        "steps": result.steps,
        "theta_b0_deg": math.degrees(result.theta_b0),
        "robot": {"name": rob.name, "file": rob.source, "F": rob.F, "C": rob.C},
        "footholds": result.footholds.tolist(),
        "stride_velocity": result.stride_velocity.tolist(),
        "velocity": result.velocity.tolist(),
        "speed": result.speed,
        "heading_deg": result.heading_deg,
        "transient_included": result.transient_included,
        "grabs": grab_table(result) if result.success else [],
        "extrapolated": bool(result.gait.outside_validated(rob)),
        "outside_validated": result.gait.outside_validated(rob),
        "units": {"footholds": "m", "velocity": "m/s", "speed": "m/s", "heading_deg": "deg",
                  "gait": "Am, Om, phim in deg; tp in s",
                  "grabs": "t_s in s; hook_speed (claw engagement: the grabbing hand's "
                           "velocity along its arm, away from the body), rise_speed, speed, "
                           "velocity in m/s; slip_m (the claw model's slide) in m"},
        "claw_slip": result.slips is not None,
        **energetics_dict(energetics),
    }
    d["units"]["energy_per_m_J"] = ("J per m climbed (electrical: sum over the motors of "
                                    "max(V i, 0) on the steady stride)")
    d["units"]["peak_wall_force_N"] = "N"
    if result.slips is not None:
        d["slips"] = slip_list(result)
        d["slip_total_m"] = float(result.slips[:, 0].sum())
        if clean is not None and clean.success:
            v = clean.velocity
            d["clean_velocity"] = v.tolist()
            d["headway_kept"] = (float(np.dot(result.velocity, v) / np.dot(v, v))
                                 if np.dot(v, v) > 0 else None)
    return d


def slip_list(result: SimResult) -> list[dict[str, Any]]:
    """The grabs of a run with slipping grabs: ``step`` (1-based step that ends), ``hand``
    that grabs, ``t_s`` (s), ``slip_m`` (the slide, m) and ``hook_speed`` (m/s)."""
    if result.slips is None:
        return []
    half = result.gait.tp / 2
    return [{"step": k + 1, "hand": "R" if k % 2 == 0 else "L", "t_s": (k + 1) * half,
             "slip_m": float(s), "hook_speed": float(h)}
            for k, (s, h) in enumerate(result.slips)]


def sim_summary(result: SimResult, clean: SimResult | None = None,
                energetics: Any = None) -> str:
    """A short human-readable summary with a per-stride table (and, with slipping grabs,
    the climb they cost against ``clean``; with ``energetics`` the energy line)."""
    rob = result_robot(result)
    lines = [f"gait: {gait_text(result.gait)}; {result.steps} steps from theta_b0 "
             f"{math.degrees(result.theta_b0):g} deg; robot {rob.name} "
             f"(F {rob.F:g} N, C {rob.C:g} N s/m)"]
    outside = result.gait.outside_validated(rob)
    if outside:
        lines.append("extrapolated: " + "; ".join(outside) + " (robot file [validated])")
    if not result.success:
        lines.append(f"FAILED: {result.message}")
        return "\n".join(lines)
    vx, vy = (round(float(v), 4) + 0.0 for v in result.velocity)  # no "-0.0000"
    span = ("all steps" if result.transient_included
            else f"steps 3-{result.steps - result.steps % 2}")
    lines.append(f"steady velocity: vx {vx:+.4f} m/s, vy {vy:+.4f} m/s; speed {result.speed:.4f}"
                 f" m/s, heading {result.heading_deg:.1f} deg (over {span})")
    if result.transient_included:
        lines.append("note: fewer than 4 steps, so the velocity includes the first-stride "
                     "transient")
    if len(result.stride_velocity):
        lines.append(f"{'stride':>6} {'vx (m/s)':>10} {'vy (m/s)':>10} {'speed (m/s)':>12}"
                     f" {'heading (deg)':>14}")
        for i, (sx, sy) in enumerate(result.stride_velocity, start=1):
            lines.append(f"{i:>6} {sx:>+10.4f} {sy:>+10.4f} {math.hypot(sx, sy):>12.4f}"
                         f" {math.degrees(math.atan2(sy, sx)):>14.1f}")
    if result.slips is not None and clean is not None and clean.success:
        v = clean.velocity
        kept = float(np.dot(result.velocity, v) / np.dot(v, v)) if np.dot(v, v) > 0 else 1.0
        lines.append(f"slipping grabs: {1e3 * result.slips[:, 0].sum():.1f} mm of slides in "
                     f"{len(result.slips)} grabs; the climb keeps {100 * kept:.1f} % of the clean "
                     f"grabs' (vx {v[0]:+.4f}, vy {v[1]:+.4f} m/s) along its heading")
    if energetics is not None:
        lines.append(energetics_text(energetics))
    grabs = grab_table(result)
    if grabs:
        lim = rob.claw_catch_speed
        lines.append(f"claw engagement per grab (hook speed: the grabbing hand's velocity along "
                     f"its arm, away from the body; the hooks catch up to {lim:g} m/s, "
                     "claw.catch_speed)")
        lines.append(f"{'':>8} {'hand':>5} {'t (s)':>8} {'hook (m/s)':>11} {'slide (mm)':>11} "
                     f"{'rise (m/s)':>11}")
        for gr in grabs:
            flag = "  slides before the hooks hold" if gr["slip_m"] > 0 else ""
            lines.append(f"{'grab ' + str(gr['step']):>8} {gr['hand']:>5} {gr['t_s']:>8.3f} "
                         f"{gr['hook_speed']:>+11.4f} {1e3 * gr['slip_m']:>11.1f} "
                         f"{gr['rise_speed']:>+11.4f}{flag}")
        if result.slips is None and any(g["slip_m"] > 0 for g in grabs):
            lines.append("(clean grabs simulated; --claw-slip applies the slides)")
    return "\n".join(lines)


#: The columns every trajectory CSV ends with (SI units), after its own leading ones.
TRAJECTORY_COLUMNS = ("hand,theta_rad,theta_dot_rad_s,com_x_m,com_y_m,theta_b_rad,u_L_m,u_R_m,"
                      "theta_m_rad,foothold_x_m,foothold_y_m")


def trajectory_csv(result: Trajectory, arms: dict, step: np.ndarray, lead_header: str,
                   lead: Callable[[int], str]) -> str:
    """CSV text of a sampled climb, one row per sample: ``lead(i)`` (the columns named in
    ``lead_header``), then :data:`TRAJECTORY_COLUMNS` with the foothold of step ``step[i]``
    (0-based) of ``result`` (a simulation or a schedule's result)."""
    buf = io.StringIO()
    buf.write(f"{lead_header},{TRAJECTORY_COLUMNS}\n")
    for i in range(len(result.t)):
        fx, fy = result.footholds[step[i]]
        buf.write(f"{lead(i)},{'L' if result.hand[i] > 0 else 'R'},"
                  f"{result.theta[i]:.9f},{result.theta_dot[i]:.9f},{result.com[i, 0]:.9f},"
                  f"{result.com[i, 1]:.9f},{result.theta_b[i]:.9f},{arms['uL'][i]:.9f},"
                  f"{arms['uR'][i]:.9f},{arms['thm'][i]:.9f},{fx:.9f},{fy:.9f}\n")
    return buf.getvalue()


def sim_csv(result: SimResult) -> str:
    """The sampled trajectory as CSV text, one row per sample (SI units in the header)."""
    arms = (arm_state(result, result.t) if len(result.t)
            else {"uL": np.empty(0), "uR": np.empty(0), "thm": np.empty(0)})
    n_steps = len(result.footholds) - 1
    step = np.repeat(np.arange(n_steps), len(result.t) // max(1, n_steps))
    return trajectory_csv(result, arms, step, "t_s,step",
                          lambda i: f"{result.t[i]:.6f},{step[i] + 1}")


def opt_summary(sol) -> str:
    """A short human-readable summary of a :class:`gaitopt.optim.optimizer.GaitSolution`."""
    pr = sol.problem
    lines = [f"target: {pr.target_text} (problem {pr.name})",
             f"status: {sol.status}: {sol.message}"]
    if sol.gait is None:
        lines.append(f"IPOPT: {sol.starts_converged}/{sol.starts_tried} starts converged; "
                     f"solve time {sol.solve_time_s:.2f} s")
        return "\n".join(lines)
    vv = sol.verified_velocity
    mult = ", ".join(f"{abs(m):.3f}" for m in sol.floquet_multipliers)
    rob_lim = sol.peak_motor_speed_rpm
    lines += [
        f"gait: {gait_text(sol.gait, 3)}",
        f"periodic orbit: v = {signed_pair(sol.velocity, 4)} m/s, speed "
        f"{sol.speed:.4f} m/s, heading {sol.heading_deg:.2f} deg; periodicity residual "
        f"{sol.periodicity_residual:.1e}",
        f"verified by simulation ({sol.verified_steps} steps from upright): v = "
        f"{signed_pair(vv, 4)} m/s, differs by {math.hypot(*(vv - sol.velocity)):.1e} m/s",
        f"stability: Floquet multipliers |lambda| = {mult} -> "
        f"{'stable' if sol.stable else 'NOT stable'}",
        f"peak motor speeds: arm {rob_lim.get('arm', float('nan')):.0f} rpm, sprawl "
        f"{rob_lim.get('sprawl', float('nan')):.0f} rpm",
        *effort_text(sol, sol.robot),
        energetics_text(sol.figures()) if hasattr(sol, "figures") else "",
        sol.limited_by(),
    ]
    lines = [ln for ln in lines if ln]
    base = getattr(sol, "baseline", None)
    if base:
        per_m = base.get("energy_per_m_J")
        lines.append(f"against the sinusoid it started from: {base['speed']:.4f} m/s, "
                     + (f"{per_m:.4g} J/m, " if per_m is not None else "")
                     + f"peak wall force {base['peak_wall_force_N']:.4g} N")
    if sol.outside_validated:
        lines.append("extrapolated: " + "; ".join(sol.outside_validated)
                     + " (robot file [validated])")
    lines.append(f"IPOPT: {sol.starts_converged}/{sol.starts_tried} starts converged (iterations "
                 f"{', '.join(map(str, sol.iterations))}); solve time {sol.solve_time_s:.2f} s")
    return "\n".join(lines)


def controller_summary(d: dict[str, Any], status: str, message: str,
                       replan_ms: float | None = None) -> str:
    """The human summary of a closed-loop run (``gaitopt controller``) from its JSON dict
    ``d``: velocities (m/s), tracking errors, effort, the final foothold (m) and, for a plan's
    table, the miss from its goal; ``replan_ms`` the steering's median re-plan time."""
    lines = []
    if d["extrapolated"]:
        lines.append("extrapolated: " + "; ".join(d["outside_validated"])
                     + " (robot file [validated])")
    vi, va = d["velocity_ideal"], d["velocity_achieved"]
    lines.append(f"status: {status}: {message}")
    lines.append(f"velocity ideal {signed_pair(vi, 4)} m/s, achieved "
                 f"{signed_pair(va, 4)} m/s ({100 * d['velocity_ratio']:.1f} % of ideal)")
    tr = d["tracking"]
    for m in MOTORS:
        e = tr[f"motor_{m}"]
        lines.append(f"motor {m}: tracking error rms {e['rms_rad']:.4f} rad, peak "
                     f"{e['peak_rad']:.4f} rad")
    for a in HANDS:
        e = tr[f"arm_{a}"]
        lines.append(f"arm {a}: length error rms {e['rms_mm']:.3f} mm, peak "
                     f"{e['peak_mm']:.3f} mm")
    lines.append(f"sprawl: error rms {tr['sprawl']['rms_deg']:.3f} deg, peak "
                 f"{tr['sprawl']['peak_deg']:.3f} deg")
    lines.append(f"peak voltage {d['peak_voltage_V']:.2f} V, peak current "
                 f"{d['peak_current_A']:.2f} A; {d['switches']} hand switches; wall time "
                 f"{d['wall_time_s']:.2f} s")
    g = d.get("grabs") or {}
    for ev in g.get("events", []):
        what = (f"re-grabbed at t = {ev['regrab_t_s']:.3f} s ({ev['time_lost_s']:.2f} s and "
                f"{1e3 * ev['height_lost_m']:.0f} mm of COM height lost)" if ev["recovered"]
                else "not recovered")
        lines.append(f"grab {ev['attempt']} ({ev['hand']} hand, t = {ev['t_s']:.3f} s) failed: "
                     f"{what}")
    line = f"final foothold {signed_pair(d['final_foothold_m'], 3)} m"
    if "goal_m" in d:
        line += (f", {d['goal_miss_m']:.3f} m from the plan's goal "
                 f"{signed_pair(d['goal_m'], 3)} m")
    if replan_ms is not None:
        line += f"; steered: {d['replans']} re-plans, median {replan_ms:.1f} ms each"
    lines.append(line)
    return "\n".join(lines)
