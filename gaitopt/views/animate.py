"""Animation of a simulated climb: body, arms, claws and the COM trace, as a GIF or MP4.

Frames are taken at ``fps`` frames per simulated second from t = 0 to the end of the last
step (``floor(T fps) + 1`` frames for a climb of T = steps tp / 2 seconds). Each frame shows
the body rectangle, both arms (attached solid, swinging dashed), a claw marker at each hand
(filled: closed on the wall; open: released, the swinging hand), the COM trace so far and
the time. The axis limits are fixed and cover the whole climb; lengths are in metres.
GIFs are written with Pillow (bundled with matplotlib); MP4 needs ``ffmpeg`` on PATH.
"""

from __future__ import annotations

import math
import shutil
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from matplotlib import animation, rc_context
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.lines import Line2D
from matplotlib.patches import Polygon

from gaitopt import model
from gaitopt.core.errors import InputError
from gaitopt.core.fileio import check_output_path, write_atomic
from gaitopt.core.freeform import FreeFormGait
from gaitopt.core.progress import Progress
from gaitopt.sim.results import SimResult
from gaitopt.sim.sinusoid import arm_state
from gaitopt.views.plotting import LEFT_COLOR, RIGHT_COLOR, label_wall
from gaitopt.views.report import signed_pair

SUFFIXES = (".gif", ".mp4")


def require_ffmpeg(path: Path, option: str) -> str | None:
    """Path of ffmpeg when ``path`` ends in .mp4 (None for a GIF).

    Parameters
    ----------
    path : Path
        The output file.
    option : str
        How the output was named, for the message (e.g. ``"-o"``).

    Raises
    ------
    InputError
        When an .mp4 is asked for and ffmpeg is not on PATH.
    """
    if path.suffix.lower() != ".mp4":
        return None
    ffmpeg = shutil.which("ffmpeg")
    if ffmpeg is None:
        raise InputError(f"{option} {str(path)!r}: writing .mp4 needs ffmpeg on PATH; install "
                         "it or use a .gif name")
    return ffmpeg


def frame_times(result: SimResult, fps: float) -> np.ndarray:
    """Frame times 0, 1/fps, ... up to the end of the last simulated step.

    Parameters
    ----------
    result : SimResult
        The simulation (its duration is steps tp / 2, s).
    fps : float
        Frames per simulated second, 1..60.

    Returns
    -------
    ndarray
        ``floor(duration fps) + 1`` times, s.

    Raises
    ------
    InputError
        For fps outside 1..60.
    """
    if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 60):
        raise InputError(f"fps must be a number in 1..60 frames/s, got {fps!r}")
    total = (len(result.footholds) - 1) * result.gait.tp / 2
    n = int(math.floor(total * fps + 1e-9)) + 1
    return np.arange(n) / fps


def frame_states(result: SimResult, times: np.ndarray) -> dict[str, np.ndarray]:
    """COM, body orientation, attached hand and arm state at the frame times.

    Within each step the simulation's samples are interpolated linearly; a time on a switch
    belongs to the step that starts there (the last frame to the last step).

    Returns
    -------
    dict
        ``t`` (s), ``step`` (int), ``attached`` (+1 left, -1 right), ``com`` (n, 2) m,
        ``theta_b`` rad, ``uL``, ``uR`` (m), ``thm`` (rad).
    """
    steps = len(result.footholds) - 1
    half = result.gait.tp / 2
    per = len(result.t) // max(steps, 1)
    step = np.minimum((times / half + 1e-12).astype(int), steps - 1)
    com = np.empty((len(times), 2))
    thb = np.empty(len(times))
    for i, (t, k) in enumerate(zip(times, step)):
        sl = slice(k * per, (k + 1) * per)
        ts = result.t[sl]
        com[i] = [np.interp(t, ts, result.com[sl, 0]), np.interp(t, ts, result.com[sl, 1])]
        thb[i] = np.interp(t, ts, result.theta_b[sl])
    arms = arm_state(result, times)
    attached = np.where(step % 2 == 0, model.LEFT, model.RIGHT)
    return {"t": times, "step": step, "attached": attached, "com": com, "theta_b": thb, **arms}


@dataclass
class Track:
    """A climb sampled at many instants (e.g. a closed-loop run's ticks), for animation.

    Attributes
    ----------
    t : ndarray, shape (n,)
        Times, s (increasing).
    com : ndarray, shape (n, 2)
        COM, m.
    theta_b, thm : ndarray, shape (n,)
        Body orientation and sprawl, rad.
    uL, uR : ndarray, shape (n,)
        Arm lengths, m.
    attached : ndarray of int, shape (n,)
        Attached hand (+1 left, -1 right).
    footholds : ndarray, shape (k, 2)
        Footholds, m.
    robot : RobotParams
        For the body's drawing geometry.
    title : str
        Title above the frames.
    """

    t: np.ndarray
    com: np.ndarray
    theta_b: np.ndarray
    uL: np.ndarray
    uR: np.ndarray
    thm: np.ndarray
    attached: np.ndarray
    footholds: np.ndarray
    robot: Any
    title: str = ""

    def frames(self, fps: float) -> dict[str, np.ndarray]:
        """The states at ``fps`` frames per second from t[0] to t[-1] (linear between
        samples; the attached hand of the sample before)."""
        if not (isinstance(fps, (int, float)) and math.isfinite(fps) and 1 <= fps <= 60):
            raise InputError(f"fps must be a number in 1..60 frames/s, got {fps!r}")
        times = self.t[0] + np.arange(int(math.floor((self.t[-1] - self.t[0]) * fps + 1e-9))
                                      + 1) / fps
        idx = np.clip(np.searchsorted(self.t, times, side="right") - 1, 0, len(self.t) - 1)
        side = self.attached[idx]
        step = np.concatenate([[0], np.cumsum(np.diff(self.attached) != 0)])[idx]
        out = {"t": times, "step": step, "attached": side,
               "com": np.column_stack([np.interp(times, self.t, self.com[:, i]) for i in (0, 1)])}
        for k in ("theta_b", "uL", "uR", "thm"):
            out[k] = np.interp(times, self.t, getattr(self, k))
        return out


def closed_loop_track(res: Any, robot: Any, title: str | None = None) -> Track:
    """The :class:`Track` of a closed-loop run (:class:`gaitopt.sim.closedloop.
    ClosedLoopResult`): its achieved motion at the table's ticks."""
    steer = " (steered)" if res.settings.get("steered") else ""
    return Track(t=res.t, com=res.com, theta_b=res.theta_b, uL=res.u[0], uR=res.u[1],
                 thm=res.theta_m, attached=res.attached, footholds=res.footholds, robot=robot,
                 title=title or f"closed loop{steer}: {len(res.footholds) - 1} steps\n")


class ClimbAnimation:
    """A climb drawn frame by frame on a :class:`matplotlib.figure.Figure` (Agg canvas).

    The frames are written by a :mod:`matplotlib.animation` writer (Pillow for GIF, ffmpeg
    for MP4), one draw per frame.

    Parameters
    ----------
    result : SimResult or Track
        A successful simulation, or a sampled climb (:func:`closed_loop_track`).
    fps : float
        Frames per simulated second, 1..60.
    decorate : callable, optional
        ``decorate(ax)`` draws fixed things under the climb (a plan, a goal, obstacles).
    """

    def __init__(self, result: SimResult | Track, fps: float = 20,
                 decorate: Callable[[Any], None] | None = None) -> None:
        self.fps = fps
        self.decorate = decorate
        if isinstance(result, Track):
            self.result = None
            self.states = result.frames(fps)
            self.times = self.states["t"]
            self.footholds, self.trace_t, self.trace_com = result.footholds, result.t, result.com
            self.title_text = result.title
            rob = result.robot
        else:
            if not result.success:
                raise InputError(f"cannot animate a failed simulation: {result.message}")
            self.result = result
            self.times = frame_times(result, fps)
            self.states = frame_states(result, self.times)
            self.footholds, self.trace_t, self.trace_com = result.footholds, result.t, result.com
            gd = result.gait.degrees()
            what = (result.gait.label() if isinstance(result.gait, FreeFormGait) else
                    f"Am {gd['Am']:g}°, Om {gd['Om']:g}°, φm {gd['phim']:g}°, tp {gd['tp']:g} s")
            self.title_text = (f"{what}, {result.steps} steps\n"
                               f"v = {signed_pair(result.velocity)} m/s, heading "
                               f"{result.heading_deg:.0f}°\n")
            rob = result.robot
        self.poses = [model.body_pose(rob, self.states["com"][i], self.states["theta_b"][i],
                                self.states["uL"][i], self.states["uR"][i],
                                self.states["thm"][i]) for i in range(len(self.times))]
        pts = np.vstack([np.vstack([p["corners"], p["hands"]]) for p in self.poses]
                        + [self.trace_com, self.footholds])
        lo, hi = pts.min(axis=0), pts.max(axis=0)
        pad = 0.04 * (hi - lo).max() + 0.02
        self.limits = np.array([lo - pad, hi + pad])  # rows: (xmin, ymin), (xmax, ymax), m
        span = self.limits[1] - self.limits[0]
        scale = min(6.0 / span[0], 6.5 / span[1])  # inches per metre
        self.dpi = 90
        self.fig = Figure(figsize=(max(span[0] * scale, 4.0) + 1.0, span[1] * scale + 2.0),
                          layout="constrained")
        FigureCanvasAgg(self.fig)
        self.ax = self.fig.add_subplot()
        self._setup()
        self.draw_frame(0)
        self.fig.canvas.draw()  # lay out once (the longest label), then freeze the layout
        self.fig.set_layout_engine("none")

    def _setup(self) -> None:
        ax = self.ax
        ax.set_xlim(*self.limits[:, 0])
        ax.set_ylim(*self.limits[:, 1])
        label_wall(ax, adjustable="box")
        if self.decorate is not None:
            self.decorate(ax)
            ax.set_xlim(*self.limits[:, 0])
            ax.set_ylim(*self.limits[:, 1])
        fh = self.footholds
        ax.plot(fh[:, 0], fh[:, 1], "x", color="0.6", ms=5, zorder=1)
        self.body = Polygon(self.poses[0]["corners"], closed=True, facecolor="0.85",
                            edgecolor="0.3", zorder=2)
        ax.add_patch(self.body)
        self.arms = [ax.plot([], [], color=c, zorder=3)[0] for c in (LEFT_COLOR, RIGHT_COLOR)]
        self.claws = [ax.plot([], [], "o", color=c, ms=9, mew=2, zorder=5)[0]
                      for c in (LEFT_COLOR, RIGHT_COLOR)]
        self.trace, = ax.plot([], [], color="k", lw=1.2, zorder=4)
        self.com_dot, = ax.plot([], [], "+", color="k", ms=10, mew=1.5, zorder=6)
        self.title = self.title_text
        self.label = ax.set_title(self.title, fontsize=10)
        self.fig.legend(handles=[
            Line2D([], [], color="0.3", lw=2.5, marker="o", ms=7,
                   label="attached arm, claw closed"),
            Line2D([], [], color="0.3", lw=1.2, ls="--", marker="o", mfc="white", ms=7,
                   label="swinging arm, claw open"),
            Line2D([], [], color=LEFT_COLOR, lw=2, label="left arm"),
            Line2D([], [], color=RIGHT_COLOR, lw=2, label="right arm"),
            Line2D([], [], color="k", lw=1.2, marker="+", label="COM and its trace"),
            Line2D([], [], color="0.6", ls="", marker="x", label="footholds")],
            loc="outside lower center", ncol=3, fontsize=7)

    def __len__(self) -> int:
        return len(self.times)

    def draw_frame(self, i: int) -> list[Any]:
        """Update the artists to frame ``i``; returns them."""
        st, pose = self.states, self.poses[i]
        attached = int(st["attached"][i])
        self.body.set_xy(pose["corners"])
        for j, side in enumerate((model.LEFT, model.RIGHT)):
            on = side == attached
            seg = np.array([pose["shoulders"][j], pose["hands"][j]])
            self.arms[j].set_data(seg[:, 0], seg[:, 1])
            self.arms[j].set_linestyle("-" if on else "--")
            self.arms[j].set_linewidth(2.5 if on else 1.2)
            self.claws[j].set_data([pose["hands"][j][0]], [pose["hands"][j][1]])
            self.claws[j].set_markerfacecolor(self.arms[j].get_color() if on else "white")
        com = self._trace(i)
        self.trace.set_data(com[:, 0], com[:, 1])
        self.com_dot.set_data([st["com"][i, 0]], [st["com"][i, 1]])
        self.label.set_text(self.title + f"t = {st['t'][i]:.2f} s, step {st['step'][i] + 1}: "
                            f"{'left' if attached == model.LEFT else 'right'} hand attached")
        return [self.body, *self.arms, *self.claws, self.trace, self.com_dot, self.label]

    def _trace(self, i: int) -> np.ndarray:
        """COM samples of the simulation up to frame i's time, ending at the frame's COM."""
        t = self.times[i]
        keep = self.trace_t <= t + 1e-12
        return np.vstack([self.trace_com[keep], self.states["com"][i]])

    def save(self, path: str | Path, progress: Callable[[int, int], None] | None = None) -> Path:
        """Write the animation to ``path`` (.gif with Pillow, .mp4 with ffmpeg), atomically.

        ``progress(done, total)`` is called after each frame.
        """
        out = Path(path)
        ffmpeg = require_ffmpeg(out, "output")
        if ffmpeg is None:
            # fps is a float (frames per simulated second, 1..60): matplotlib's stubs say int,
            # its writers take any rate (Pillow: 1000/fps ms a frame; ffmpeg: -r fps)
            writer: animation.AbstractMovieWriter = animation.PillowWriter(
                fps=self.fps)  # type: ignore[arg-type]
        else:
            writer = animation.FFMpegWriter(fps=self.fps, codec="h264",  # type: ignore[arg-type]
                                            extra_args=["-pix_fmt", "yuv420p"])
        def run(tmp: Path) -> None:
            with writer.saving(self.fig, str(tmp), dpi=self.dpi):
                for i in range(len(self)):
                    self.draw_frame(i)
                    writer.grab_frame()
                    if progress is not None:
                        progress(i + 1, len(self))

        with rc_context({"animation.ffmpeg_path": ffmpeg or "ffmpeg"}):
            # the writer picks the format by the temporary's name (a device's has no suffix)
            write_atomic(out, run, suffix=".gif" if ffmpeg is None else ".mp4")
        return out


def write_animation(result: SimResult | Track, path: str | Path, fps: float = 20,
                    show_progress: bool | None = None,
                    decorate: Callable[[Any], None] | None = None) -> Path:
    """Animate ``result`` and write it to ``path`` (.gif, or .mp4 with ffmpeg), atomically.

    Parameters
    ----------
    result : SimResult or Track
        A successful simulation, or a sampled climb (:func:`closed_loop_track`).
    path : str or Path
        Output file ending in .gif or .mp4; its folder must exist.
    fps : float
        Frames per simulated second, 1..60 (the file plays in real time).
    show_progress : bool, optional
        Progress bar on stderr; default: when stderr is a terminal.
    decorate : callable, optional
        ``decorate(ax)``: fixed things drawn under the climb.

    Returns
    -------
    Path

    Raises
    ------
    InputError
        For a bad suffix, a missing folder, .mp4 without ffmpeg, bad fps or a failed result.
    """
    out = check_output_path(path, "output", SUFFIXES)
    require_ffmpeg(out, "output")
    anim = ClimbAnimation(result, fps, decorate=decorate)
    with Progress(len(anim), "animate", enabled=show_progress) as bar:
        return anim.save(out, progress=lambda i, n: bar.update(1))
