"""The paper's model figures (Ko et al. 2016, Figs. 3, 4, 5, 8, 9, 10), each from one call.

Every figure has a ``figN_data`` function that runs the simulations and returns the numbers
behind it (a dict of numpy arrays, SI units) and a ``plot_figN`` function that draws them into
a new :class:`matplotlib.figure.Figure`; :func:`make_figure` does both by name and
:func:`write_figure` writes a PNG atomically. Settings follow the spec (model.md section 8).
``quick=True`` (or the environment variable ``GAITOPT_QUICK=1``) shrinks the grids for CI.

Definitions used by the figures:

* *steady velocity*: :attr:`gaitopt.SimResult.velocity`, the foothold displacement after the
  first stride divided by its duration, m/s; the *speed* is its magnitude.
* *lateral swing*: peak-to-peak COM x over the last stride, m (:func:`lateral_swing`).
* *settled*: the last two stride velocities differ by less than ``SETTLED_TOL`` (m/s); points
  that are not settled within the simulated steps are drawn with open markers.
"""

from __future__ import annotations

import argparse
import math
import os
from pathlib import Path
from typing import Any, Callable

import numpy as np
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from .errors import InputError
from .fileio import check_output_path, write_atomic
from .gait import Gait
from .plotting import plot_climb
from .report import signed_pair
from .robot import RobotParams, load_robot
from .simulation import SimResult, simulate

NAMES = ("fig3", "fig4", "fig5", "fig8", "fig9", "fig10")
QUICK_ENV = "GAITOPT_QUICK"
SETTLED_TOL = 0.005  # m/s
#: Fig. 4's (Om deg, tp s) cases and Fig. 5's (Am deg, Om deg) lines: Om - Am >= -5 deg,
#: the robot's minimum sprawl.
FIG4_CASES = ((-5.0, 1.0), (-5.0, 2.0), (5.0, 1.0), (5.0, 2.0))
FIG5_COMBOS = ((0.0, -5.0), (0.0, 5.0), (0.0, 15.0), (10.0, 5.0), (10.0, 15.0), (20.0, 15.0))
FIG5_TPS = (1.0, 1.5, 2.0)
FIG10_TP = 2.0  # s; the spec does not give Fig. 10's period


def quick_mode(quick: bool | None = None) -> bool:
    """``quick`` if given, else True when the environment sets ``GAITOPT_QUICK=1``."""
    return bool(quick) if quick is not None else os.environ.get(QUICK_ENV, "") == "1"


def lateral_swing(res: SimResult) -> float:
    """Peak-to-peak COM x over the last whole stride, m (NaN for a failed or short run)."""
    per_step = len(res.t) // max(res.steps, 1)
    if not res.success or res.steps < 2:
        return math.nan
    return float(np.ptp(res.com[(res.steps - 2) * per_step:, 0]))


def is_settled(res: SimResult, tol: float = SETTLED_TOL) -> bool:
    """True when the last two stride velocities differ by less than ``tol`` m/s."""
    sv = res.stride_velocity
    return bool(res.success and len(sv) >= 2 and np.hypot(*(sv[-1] - sv[-2])) < tol)


def step_velocity(res: SimResult) -> np.ndarray:
    """Foothold displacement of each step divided by tp/2, m/s, shape (steps, 2)."""
    return np.diff(res.footholds, axis=0) / (res.gait.tp / 2)


def _gait(Am: float, Om: float, tp: float) -> Gait:
    return Gait.from_degrees(Am=Am, Om=Om, phim=180.0, tp=tp)


def _check_steps(steps: int, minimum: int, what: str) -> None:
    if isinstance(steps, bool) or not isinstance(steps, (int, np.integer)) or steps < minimum:
        raise InputError(f"steps must be an integer >= {minimum} for {what}, got {steps!r}")


def _robot(robot: RobotParams | None) -> RobotParams:
    return load_robot() if robot is None else robot


# --------------------------------------------------------------------------- Fig. 3
def fig3_data(robot: RobotParams | None = None, scales: np.ndarray | None = None,
              steps: int = 8, quick: bool | None = None) -> dict[str, Any]:
    """Climbing speed and lateral swing versus F and C (Om -5 deg, Am 0, tp 1 s, upright).

    Parameters
    ----------
    robot : RobotParams, optional
        Robot whose fitted F (N) and C (N s/m) are scaled; default the paper's.
    scales : array_like, optional
        Multiples of the fitted values; default 0.25..4 (quick: 0.5, 1, 2, 4).
    steps : int
        Stance phases per simulation (>= 4).
    quick : bool, optional
        Smaller default grid; default from ``GAITOPT_QUICK``.

    Returns
    -------
    dict
        ``scales``; ``F_N`` (N) and ``C_Nsm`` (N s/m), the scaled fitted values; for each mode
        ``"F"`` (F scaled, C fitted), ``"C"`` (C scaled, F fitted) and ``"FC"`` (both scaled) a
        dict with ``speed`` (m/s), ``vy`` (m/s), ``swing`` (m) and ``settled`` (bool) arrays.
    """
    rob = _robot(robot)
    _check_steps(steps, 4, "fig3")
    if scales is None:
        scales = np.array([0.5, 1, 2, 4]) if quick_mode(quick) else np.geomspace(0.25, 4, 17)
    scales = np.asarray(scales, dtype=float)
    gait = _gait(0, -5, 1.0)
    out: dict[str, Any] = {"scales": scales, "F_N": rob.F * scales, "C_Nsm": rob.C * scales,
                           "gait": gait, "steps": steps}
    for mode in ("F", "C", "FC"):
        rows = []
        for s in scales:
            changes = {k: getattr(rob, k) * s for k in ("F", "C") if k in mode}
            res = simulate(gait, rob.replace(**changes), steps=steps)
            rows.append((res.speed, res.velocity[1], lateral_swing(res), is_settled(res)))
        speed, vy, swing, settled = (np.array(c) for c in zip(*rows))
        out[mode] = {"speed": speed, "vy": vy, "swing": swing, "settled": settled.astype(bool)}
    return out


def _plot_series(ax, x: np.ndarray, y: np.ndarray, settled: np.ndarray, **kw: Any) -> None:
    kw.setdefault("ls", "-")
    line, = ax.plot(x, y, **kw)
    c = line.get_color()
    ax.plot(x[settled], y[settled], "o", color=c, ms=5)
    ax.plot(x[~settled], y[~settled], "o", mfc="white", color=c, ms=5)


def _open_marker(steps: int) -> Line2D:
    """Legend entry for the open markers of runs that have not settled."""
    return Line2D([], [], ls="", marker="o", color="0.3", mfc="white",
                  label=f"not settled in {steps} steps")


def _log_ticks(ax, x: np.ndarray) -> None:
    """Log x axis with plain-number ticks at about a factor 2 apart spanning ``x``."""
    ax.set_xscale("log")
    lo, hi = float(np.min(x)), float(np.max(x))
    n = max(2, min(6, round(math.log2(hi / lo)) + 1))
    ticks = np.geomspace(lo, hi, n)
    ax.set_xticks(ticks, [f"{t:.3g}" for t in ticks])
    ax.minorticks_off()


def plot_fig3(data: dict[str, Any]) -> Figure:
    """Draw :func:`fig3_data`: speed (top) and swing (bottom) versus F (left) and C (right)."""
    fig = Figure(figsize=(10, 7), layout="constrained")
    axs = fig.subplots(2, 2, sharey="row")
    fit = np.isclose(data["scales"], 1.0)
    cols = (("F", "F_N", "N", "Coulomb friction F", "C", "C_Nsm", "N s/m"),
            ("C", "C_Nsm", "N s/m", "viscous damping C", "F", "F_N", "N"))
    for col, (mode, key, unit, title, other, okey, ounit) in enumerate(cols):
        x = data[key]
        fixed = f"{other} = {data[okey][fit][0]:g} {ounit}" if fit.any() else f"{other} fitted"
        for row, (q, ylabel) in enumerate((("speed", "steady climbing speed (mm/s)"),
                                           ("swing", "lateral swing (mm)"))):
            ax = axs[row, col]
            _plot_series(ax, x, 1e3 * data[mode][q], data[mode]["settled"], color="tab:blue",
                         label=f"{mode} varied, {fixed}")
            _plot_series(ax, x, 1e3 * data["FC"][q], data["FC"]["settled"], color="tab:orange",
                         label="F & C scaled together")
            if fit.any():
                ax.axvline(x[fit][0], color="0.5", ls=":", lw=1)
            _log_ticks(ax, x)
            ax.set_xlabel(f"{mode} ({unit})" + ("  (dotted: fitted value)" if fit.any() else ""))
            ax.set_ylabel(ylabel)
            ax.grid(True, which="both", lw=0.4, alpha=0.5)
        axs[0, col].set_title(f"versus {title}")
        h, lab = axs[0, col].get_legend_handles_labels()
        axs[0, col].legend(handles=[hh for hh, ll in zip(h, lab) if not ll.startswith("_")]
                           + [_open_marker(data["steps"])], fontsize=8, loc="lower right")
    fig.suptitle("Fig. 3: resistance against speed and lateral swing (peak-to-peak COM x over the "
                 f"last stride)\nAm = 0°, Om = −5°, φm = 180°, tp = 1 s, upright start, "
                 f"{data['steps']} steps", fontsize=11)
    return fig


# --------------------------------------------------------------------------- Fig. 4
def fig4_data(robot: RobotParams | None = None, theta_b0_deg: np.ndarray | None = None,
              cases: tuple[tuple[float, float], ...] = FIG4_CASES, steps: int = 8,
              quick: bool | None = None) -> dict[str, Any]:
    """Step and stride velocities from initial body orientations theta_b(0), Am = 0.

    Parameters
    ----------
    robot : RobotParams, optional
        Robot; default the paper's.
    theta_b0_deg : array_like, optional
        Initial body orientations, deg; default -40..40 every 10 (quick: every 20).
    cases : sequence of (Om deg, tp s)
        Gaits to study.
    steps : int
        Stance phases (>= 6, so that a third stride exists).
    quick : bool, optional
        Smaller default grid; default from ``GAITOPT_QUICK``.

    Returns
    -------
    dict
        ``theta_b0_deg``, ``cases``; ``step_velocity`` and ``stride_velocity``: dicts from a
        case to arrays (n_theta, steps, 2) and (n_theta, steps // 2, 2), m/s.
    """
    rob = _robot(robot)
    _check_steps(steps, 6, "fig4 (three strides)")
    if theta_b0_deg is None:
        theta_b0_deg = np.arange(-40, 41, 20 if quick_mode(quick) else 10)
    th = np.asarray(theta_b0_deg, dtype=float)
    out: dict[str, Any] = {"theta_b0_deg": th, "cases": tuple(cases), "steps": steps,
                           "step_velocity": {}, "stride_velocity": {}}
    for Om, tp in cases:
        runs = [simulate(_gait(0, Om, tp), rob, steps=steps, theta_b0=math.radians(t)) for t in th]
        nan = np.full((steps, 2), np.nan)
        out["step_velocity"][(Om, tp)] = np.array(
            [step_velocity(r) if r.success else nan for r in runs])
        out["stride_velocity"][(Om, tp)] = np.array(
            [r.stride_velocity if r.success else nan[:steps // 2] for r in runs])
    return out


def plot_fig4(data: dict[str, Any]) -> Figure:
    """Draw :func:`fig4_data`: vertical step velocity against step, one line per theta_b(0)."""
    cases = data["cases"]
    ncol = 2 if len(cases) > 1 else 1
    nrow = math.ceil(len(cases) / ncol)
    fig = Figure(figsize=(5.2 * ncol, 3.6 * nrow + 0.8), layout="constrained")
    axs = np.atleast_1d(fig.subplots(nrow, ncol, squeeze=False)).ravel()
    th = data["theta_b0_deg"]
    lim = max(abs(th).max(), 1e-9)
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize
    norm, cmap = Normalize(-lim, lim), colormaps["coolwarm"]
    for ax, case in zip(axs, cases):
        sv = 1e3 * data["step_velocity"][case][:, :, 1]
        steps = np.arange(1, sv.shape[1] + 1)
        for k in range(0, sv.shape[1], 4):  # shade odd strides
            ax.axvspan(k + 0.5, k + 2.5, color="0.93", zorder=0)
        for t, row in zip(th, sv):
            ax.plot(steps, row, "-o", ms=3.5, lw=1.2, color=cmap(norm(t)))
        strides = 1e3 * data["stride_velocity"][case][:, :, 1]
        s1 = np.nanmax(sv[:, 0]) - np.nanmin(sv[:, 0])
        s3 = np.nanmax(strides[:, 2]) - np.nanmin(strides[:, 2])
        ax.text(0.98, 0.03, f"spread over θb(0): step 1 {s1:.1f} mm/s,\nstride 3 {s3:.2g} mm/s",
                transform=ax.transAxes, ha="right", va="bottom", fontsize=8,
                bbox={"fc": "white", "ec": "0.7", "alpha": 0.9})
        ax.set_title(f"Om = {case[0]:g}°, tp = {case[1]:g} s", fontsize=10)
        ax.set_xlabel("step (shaded: strides 1, 3, ...)")
        ax.set_ylabel("step velocity vy (mm/s)")
        ax.set_xticks(steps)
        ax.grid(True, lw=0.4, alpha=0.5)
    for ax in axs[len(cases):]:
        ax.set_visible(False)
    fig.colorbar(ScalarMappable(norm, cmap), ax=list(axs[:len(cases)]),
                 label="initial body orientation θb(0) (deg)")
    fig.suptitle("Fig. 4: convergence from tilted starts (Am = 0, φm = 180°): vertical foothold "
                 "advance per step / (tp/2)", fontsize=11)
    return fig


# --------------------------------------------------------------------------- Fig. 5
def fig5_data(robot: RobotParams | None = None, scales: np.ndarray | None = None,
              tps: tuple[float, ...] = FIG5_TPS,
              combos: tuple[tuple[float, float], ...] = FIG5_COMBOS, steps: int = 8,
              quick: bool | None = None) -> dict[str, Any]:
    """Steady COM velocity over resistant force (F & C scaled together), tp, Am and Om.

    Parameters
    ----------
    robot : RobotParams, optional
        Robot whose fitted F and C are scaled; default the paper's.
    scales : array_like, optional
        Multiples of the fitted (F, C); default 0.5..4 (quick: 0.5, 1, 2, 4).
    tps : sequence of float
        Periods, s.
    combos : sequence of (Am deg, Om deg)
        Sprawl amplitude and offset pairs.
    steps : int
        Stance phases (>= 4).
    quick : bool, optional
        Smaller default grid; default from ``GAITOPT_QUICK``.

    Returns
    -------
    dict
        ``scales``, ``tps``, ``combos``; ``velocity`` (n_tp, n_combo, n_scale, 2), m/s (NaN
        where the simulation failed); ``settled`` (n_tp, n_combo, n_scale) bool.
    """
    rob = _robot(robot)
    _check_steps(steps, 4, "fig5")
    if scales is None:
        scales = np.array([0.5, 1, 2, 4]) if quick_mode(quick) else np.geomspace(0.5, 4, 10)
    scales = np.asarray(scales, dtype=float)
    vel = np.full((len(tps), len(combos), len(scales), 2), np.nan)
    settled = np.zeros(vel.shape[:3], dtype=bool)
    robots = [rob.replace(F=rob.F * s, C=rob.C * s) for s in scales]
    for i, tp in enumerate(tps):
        for j, (Am, Om) in enumerate(combos):
            for k, r in enumerate(robots):
                res = simulate(_gait(Am, Om, tp), r, steps=steps)
                vel[i, j, k], settled[i, j, k] = res.velocity, is_settled(res)
    return {"scales": scales, "tps": tuple(tps), "combos": tuple(combos), "velocity": vel,
            "settled": settled, "steps": steps, "F": rob.F, "C": rob.C}


def plot_fig5(data: dict[str, Any]) -> Figure:
    """Draw :func:`fig5_data`: vx (top) and vy (bottom) versus the scale, one column per tp."""
    tps, combos, x = data["tps"], data["combos"], data["scales"]
    fig = Figure(figsize=(3.6 * len(tps) + 2.2, 6.6), layout="constrained")
    axs = fig.subplots(2, len(tps), sharex=True, sharey="row", squeeze=False)
    colors = {Om: c for Om, c in zip(sorted({c[1] for c in combos}),
                                     ("tab:blue", "tab:orange", "tab:green", "tab:purple"))}
    styles = {Am: s for Am, s in zip(sorted({c[0] for c in combos}), ("-", "--", ":", "-."))}
    for i, tp in enumerate(tps):
        for comp, name in ((0, "vx, across"), (1, "vy, up")):
            ax = axs[comp, i]
            for j, (Am, Om) in enumerate(combos):
                _plot_series(ax, x, 1e3 * data["velocity"][i, j, :, comp],
                             data["settled"][i, j], color=colors[Om], ls=styles[Am],
                             label=f"Am = {Am:g}°, Om = {Om:g}°")
            ax.axhline(0, color="k", lw=0.6)
            ax.axvline(1, color="0.5", ls=":", lw=1)
            _log_ticks(ax, x)
            ax.grid(True, which="both", lw=0.4, alpha=0.5)
            if i == 0:
                ax.set_ylabel(f"steady COM {name} (mm/s)")
        axs[0, i].set_title(f"tp = {tp:g} s", fontsize=10)
        axs[1, i].set_xlabel("resistant force: F & C × fitted")
    h, lab = axs[0, 0].get_legend_handles_labels()
    keep = [(hh, ll) for hh, ll in zip(h, lab) if not ll.startswith("_")]
    keep.append((_open_marker(data["steps"]), f"not settled in {data['steps']} steps"))
    fig.legend(*zip(*keep), loc="outside right center", fontsize=8)
    fig.suptitle(f"Fig. 5: steady COM velocity (φm = 180°, {data['steps']} steps; fitted "
                 f"F = {data['F']:g} N, C = {data['C']:g} N s/m, dotted)", fontsize=11)
    return fig


# --------------------------------------------------------------------------- Figs. 8-10
def trajectory_data(name: str, robot: RobotParams | None = None,
                    steps: int = 8) -> dict[str, Any]:
    """The three 8-step climbs of Fig. 8, 9 or 10.

    Parameters
    ----------
    name : {"fig8", "fig9", "fig10"}
        Fig. 8: tp 2 s, Am 0, Om -5/0/+5 deg; Fig. 9: Om -5 deg, Am 0, tp 2/1.5/1 s;
        Fig. 10: (Om, Am) = (5, 10), (10, 15), (15, 20) deg at tp = 2 s (not given by the spec).
    robot : RobotParams, optional
        Robot; default the paper's.
    steps : int
        Stance phases (>= 4).

    Returns
    -------
    dict
        ``title`` and ``runs``: a list of (panel label, SimResult).
    """
    rob = _robot(robot)
    _check_steps(steps, 4, name)
    if name == "fig8":
        cases = [(f"Om = {Om:g}°", _gait(0, Om, 2.0)) for Om in (-5, 0, 5)]
        title = f"Fig. 8: tp = 2 s, Am = 0, φm = 180°, {steps} steps"
    elif name == "fig9":
        cases = [(f"tp = {tp:g} s", _gait(0, -5, tp)) for tp in (2.0, 1.5, 1.0)]
        title = f"Fig. 9: Om = −5°, Am = 0, φm = 180°, {steps} steps"
    elif name == "fig10":
        cases = [(f"Om = {Om:g}°, Am = {Am:g}°", _gait(Am, Om, FIG10_TP))
                 for Om, Am in ((5, 10), (10, 15), (15, 20))]
        title = (f"Fig. 10: lateral climbing, Om − Am = −5°, φm = 180°, {steps} steps; "
                 f"tp = {FIG10_TP:g} s (assumed: the spec gives no period)")
    else:
        raise InputError(f"trajectory figure name must be fig8, fig9 or fig10, got {name!r}")
    return {"title": title, "runs": [(lab, simulate(g, rob, steps=steps)) for lab, g in cases]}


def plot_trajectories(data: dict[str, Any]) -> Figure:
    """Draw :func:`trajectory_data` with :func:`gaitopt.plotting.plot_climb`, shared limits."""
    runs = data["runs"]
    pts = np.vstack([np.vstack([r.com, r.footholds]) for _, r in runs])
    span = np.ptp(pts, axis=0) + 0.3  # + room for the bodies drawn around the COM
    n = len(runs)
    aspect = span[1] / span[0]  # height / width of each panel's data
    if aspect < 0.5:  # much wider than tall: panels stacked
        shape, panel = (n, 1), min(9.0, 11.0 / (n * aspect))
        size = (panel + 1.0, n * panel * aspect + 1.6)
    else:
        shape, panel = (1, n), min(14.0 / n, 7.0 / aspect)
        size = (n * panel + 1.0, 0.85 * panel * aspect + 2.4)
    fig = Figure(figsize=size, layout="constrained")
    axs = fig.subplots(*shape, squeeze=False).ravel()
    for ax, (label, res) in zip(axs, runs):
        sub = label
        if res.success:
            sub += f"\nv = {signed_pair(res.velocity)} m/s, heading {res.heading_deg:.0f}°"
        else:
            sub += f"\n{res.message}"
        plot_climb(res, ax=ax, bodies=4, title=sub)
        ax.get_legend().remove()
    lo = np.min([ax.dataLim.min for ax in axs], axis=0)
    hi = np.max([ax.dataLim.max for ax in axs], axis=0)
    pad = 0.03 * (hi - lo).max()
    for ax in axs:
        ax.set_aspect("equal", adjustable="box")
        ax.set_xlim(lo[0] - pad, hi[0] + pad)
        ax.set_ylim(lo[1] - pad, hi[1] + pad)
    handles, labels = axs[0].get_legend_handles_labels()
    handles += [Line2D([], [], color="0.3", lw=2.5), Line2D([], [], color="0.3", lw=1.2, ls="--")]
    labels += ["attached arm (body drawn at four instants)", "swinging arm"]
    fig.legend(handles, labels, loc="outside lower center", ncol=5, fontsize=8)
    fig.suptitle(data["title"] + "\nfootholds numbered by step", fontsize=10)
    return fig


# --------------------------------------------------------------------------- by name
def figure_data(name: str, robot: RobotParams | None = None, steps: int = 8,
                quick: bool | None = None) -> dict[str, Any]:
    """The data of figure ``name`` (one of :data:`NAMES`)."""
    if name == "fig3":
        return fig3_data(robot, steps=steps, quick=quick)
    if name == "fig4":
        return fig4_data(robot, steps=steps, quick=quick)
    if name == "fig5":
        return fig5_data(robot, steps=steps, quick=quick)
    if name in ("fig8", "fig9", "fig10"):
        return trajectory_data(name, robot, steps=steps)
    raise InputError(f"figure name must be one of {', '.join(NAMES)}, got {name!r}")


PLOTTERS: dict[str, Callable[[dict[str, Any]], Figure]] = {
    "fig3": plot_fig3, "fig4": plot_fig4, "fig5": plot_fig5,
    "fig8": plot_trajectories, "fig9": plot_trajectories, "fig10": plot_trajectories}


def make_figure(name: str, robot: RobotParams | None = None, steps: int = 8,
                quick: bool | None = None) -> Figure:
    """Simulate and draw figure ``name``; see :func:`figure_data` for the arguments."""
    data = figure_data(name, robot, steps, quick)  # raises InputError for an unknown name
    return PLOTTERS[name](data)


def write_figure(name: str, path: str | Path, robot: RobotParams | None = None,
                 steps: int = 8, quick: bool | None = None, dpi: int = 120) -> Path:
    """Make figure ``name`` and write it as a PNG, atomically; returns the path.

    Raises
    ------
    InputError
        For an unknown name, a path not ending in .png or in a missing folder, or bad steps.
    """
    if name not in NAMES:
        raise InputError(f"figure name must be one of {', '.join(NAMES)}, got {name!r}")
    out = check_output_path(path, "output", (".png",))
    fig = make_figure(name, robot, steps, quick)
    write_atomic(out, lambda tmp: fig.savefig(tmp, dpi=dpi, format="png"))
    return out


def register(subparsers: Any) -> None:
    """Add ``gaitopt figure NAME -o FILE.png`` to the CLI's subparsers."""
    p = subparsers.add_parser(
        "figure", help="reproduce one of the paper's model figures as a PNG",
        description="Reproduce a figure of Ko et al. (2016) from the model: fig3 (speed and "
        "swing vs F and C), fig4 (convergence from tilted starts), fig5 (velocity over "
        "resistance, tp, Am, Om), fig8/fig9/fig10 (COM trajectories).")
    p.add_argument("name", choices=NAMES, help="which figure")
    p.add_argument("-o", "--output", required=True, metavar="FILE.png", help="PNG to write")
    p.add_argument("--robot", metavar="FILE", help="robot description TOML (default: the "
                   "paper's robot)")
    p.add_argument("--steps", type=int, default=8, help="stance phases per simulation "
                   "(default 8; >= 6 for fig4, >= 4 otherwise)")
    p.add_argument("--quick", action="store_true", default=None,
                   help=f"coarse grids (also set by {QUICK_ENV}=1)")
    p.add_argument("--dpi", type=int, default=120, help="resolution, 50..600 (default 120)")
    p.set_defaults(func=_cmd_figure)


def _cmd_figure(args: argparse.Namespace) -> int:
    if not 50 <= args.dpi <= 600:
        raise InputError(f"--dpi = {args.dpi} must be in 50..600")
    out = check_output_path(args.output, "-o", (".png",))
    robot = load_robot(args.robot)
    minimum = 6 if args.name == "fig4" else 4
    if args.steps < minimum:
        raise InputError(f"--steps = {args.steps} must be an integer >= {minimum} for {args.name}")
    write_figure(args.name, out, robot, args.steps, args.quick, args.dpi)
    print(f"wrote {out}")
    return 0
