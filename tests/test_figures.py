"""The paper's figures (gaitopt.figures), the animation (gaitopt.animate) and their CLI.

The figure data are checked against computations made here from plain simulations and
against the paper's findings (spec section 8); the PNGs only for being complete images.
"""

from __future__ import annotations

import math
import shutil

import numpy as np
import pytest
from cli_run import exit_status
from PIL import GifImagePlugin, Image

import gaitopt
from gaitopt import cli
from gaitopt.core.errors import InputError
from gaitopt.model import body_pose
from gaitopt.views import figures
from gaitopt.views.animate import ClimbAnimation, frame_states, frame_times, write_animation

pytestmark = pytest.mark.slow  # the paper's figures and animation: behind the marker

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


@pytest.fixture(scope="module")
def robot():
    return gaitopt.load_robot()


@pytest.fixture(scope="module")
def fig3(robot):
    return figures.fig3_data(robot, quick=True)


@pytest.fixture(scope="module")
def fig4(robot):
    return figures.fig4_data(robot, quick=True)


@pytest.fixture(scope="module")
def fig5(robot):
    return figures.fig5_data(robot, quick=True)


def run(capsys, monkeypatch, *argv: str) -> tuple[int, str, str]:
    """The CLI in-process."""
    try:
        code = cli.main(list(argv))
    except SystemExit as exc:
        code = exit_status(exc)
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------ the PNG files
@pytest.mark.parametrize("name", figures.NAMES)
def test_every_figure_is_a_complete_png(name, tmp_path):
    path = figures.write_figure(name, tmp_path / f"{name}.png", quick=True)
    data = path.read_bytes()
    assert data[:8] == PNG_MAGIC and len(data) > 30_000, "a real, non-trivial image"
    with Image.open(path) as im:
        im.load()  # a truncated file fails here
        assert im.width >= 700 and im.height >= 450
    assert [p.name for p in tmp_path.iterdir()] == [f"{name}.png"], "no temporary file left"


def test_quick_mode_from_environment(monkeypatch):
    monkeypatch.setenv(figures.QUICK_ENV, "1")
    assert figures.quick_mode() and not figures.quick_mode(False)
    monkeypatch.setenv(figures.QUICK_ENV, "0")
    assert not figures.quick_mode() and figures.quick_mode(True)
    assert len(figures.fig3_data(scales=None, quick=False)["scales"]) > 4


# ------------------------------------------------------------------ Fig. 3
def test_fig3_swing_and_speed_match_direct_simulation(fig3, robot):
    """Swing = peak-to-peak COM x over the last stride, from a simulation made here."""
    gait = gaitopt.Gait.from_degrees(Am=0, Om=-5, phim=180, tp=1.0)
    for k in (0, len(fig3["scales"]) - 1):
        s = fig3["scales"][k]
        res = gaitopt.simulate(gait, robot.replace(F=2.5 * s, C=17.5 * s), steps=8)
        last = res.t >= (8 - 2) * 1.0 / 2 - 1e-12  # the last stride, by time
        assert fig3["FC"]["swing"][k] == pytest.approx(np.ptp(res.com[last, 0]), rel=1e-12)
        fh = res.footholds
        v = (fh[8] - fh[2]) / (6 * 0.5)
        assert fig3["FC"]["speed"][k] == pytest.approx(math.hypot(*v), rel=1e-12)
    assert np.allclose(fig3["F_N"], 2.5 * fig3["scales"])
    assert np.allclose(fig3["C_Nsm"], 17.5 * fig3["scales"])


def test_fig3_more_resistance_faster_and_less_swing(fig3):
    """Finding (i), from the fitted values upward; all three ways of adding resistance."""
    up = fig3["scales"] >= 1
    assert up.sum() >= 3
    for mode in ("F", "C", "FC"):
        assert np.all(np.diff(fig3[mode]["speed"][up]) > 1e-3), mode
        assert np.all(np.diff(fig3[mode]["swing"][up]) < -1e-3), mode
    one = np.flatnonzero(np.isclose(fig3["scales"], 1))[0]
    # at scale 1 the three modes are the same robot: equal to rounding (separate batches)
    assert fig3["F"]["speed"][one] == pytest.approx(fig3["C"]["speed"][one], rel=1e-12)
    assert fig3["F"]["speed"][one] == pytest.approx(fig3["FC"]["speed"][one], rel=1e-12)
    # Am = 0 is left-right symmetric: the climb goes straight up
    assert np.allclose(fig3["FC"]["speed"][up], fig3["FC"]["vy"][up], rtol=1e-3)


# ------------------------------------------------------------------ Fig. 4
def test_fig4_converges_by_the_third_stride(fig4):
    """Finding (v): the first step differs widely across theta_b(0), the third stride not."""
    assert fig4["theta_b0_deg"].min() == -40 and fig4["theta_b0_deg"].max() == 40
    for case in fig4["cases"]:
        first = fig4["step_velocity"][case][:, 0, 1]
        third = fig4["stride_velocity"][case][:, 2, 1]
        assert np.ptp(first) > 0.005, f"{case}: the start matters in the first step"
        assert np.ptp(third) < 0.05 * np.ptp(first), case


def test_fig4_step_and_stride_velocities_are_consistent(fig4, robot):
    """A stride is two steps: its velocity is the mean of their velocities; and a direct run."""
    for case in fig4["cases"]:
        st, sd = fig4["step_velocity"][case], fig4["stride_velocity"][case]
        assert np.allclose(sd, 0.5 * (st[:, 0::2] + st[:, 1::2]), atol=1e-12)
    Om, tp = fig4["cases"][0]
    res = gaitopt.simulate(gaitopt.Gait.from_degrees(0, Om, 180, tp), robot, steps=8,
                           theta_b0=math.radians(fig4["theta_b0_deg"][0]))
    expect = (res.footholds[1:] - res.footholds[:-1]) / (tp / 2)
    assert np.allclose(fig4["step_velocity"][(Om, tp)][0], expect, atol=1e-12)


# ------------------------------------------------------------------ Fig. 5
def test_fig5_findings(fig5):
    """Findings (ii)-(iv) and the symmetry of Am = 0, at the fitted resistance and above."""
    tps, combos, v = fig5["tps"], fig5["combos"], fig5["velocity"]
    up = fig5["scales"] >= 1
    c = {ao: j for j, ao in enumerate(combos)}
    for i, _tp in enumerate(tps):
        for (Am, _Om), j in c.items():
            if Am == 0:  # symmetric gait: no lateral drift
                assert np.all(np.abs(v[i, j, up, 0]) < 2e-3)
        vy = [v[i, c[(0, Om)], up, 1] for Om in (-5, 5, 15)]
        assert np.all(vy[0] > vy[1]) and np.all(vy[1] > vy[2]), "(iii) larger Om, slower"
        vx = [v[i, c[(Am, 15)], up, 0] for Am in (0, 10, 20)]
        assert np.all(vx[1] > vx[0] + 0.02) and np.all(vx[2] > vx[1] + 0.02), "(ii)"
    assert (v[..., 1] < 0).any(), "(iii) some settings climb down"
    one = np.flatnonzero(np.isclose(fig5["scales"], 1))[0]
    vy_tp = [v[tps.index(tp), c[(0, -5)], one, 1] for tp in (1.0, 1.5, 2.0)]
    assert vy_tp[0] > vy_tp[1] > vy_tp[2] > 0, "(iv) shorter period, faster"


# ------------------------------------------------------------------ Figs. 8-10
def test_trajectory_figures_settings_and_findings():
    runs = {n: figures.trajectory_data(n)["runs"] for n in ("fig8", "fig9", "fig10")}
    gaits = {n: [(round(r.gait.degrees()["Am"], 9), round(r.gait.degrees()["Om"], 9),
                  r.gait.tp) for _, r in rs] for n, rs in runs.items()}
    assert gaits["fig8"] == [(0, -5, 2.0), (0, 0, 2.0), (0, 5, 2.0)]
    assert gaits["fig9"] == [(0, -5, 2.0), (0, -5, 1.5), (0, -5, 1.0)]
    assert gaits["fig10"] == [(10, 5, 2.0), (15, 10, 2.0), (20, 15, 2.0)]
    assert all(r.steps == 8 and r.success for rs in runs.values() for _, r in rs)
    vy8 = [r.velocity[1] for _, r in runs["fig8"]]
    vy9 = [r.velocity[1] for _, r in runs["fig9"]]
    assert vy8[0] > vy8[1] > vy8[2] > 0 and vy9[0] < vy9[1] < vy9[2]
    assert all(abs(r.heading_deg - 90) < 1 for _, r in runs["fig8"] + runs["fig9"])
    heading10 = [r.heading_deg for _, r in runs["fig10"]]
    assert all(r.velocity[0] > 0.05 for _, r in runs["fig10"])
    assert heading10[0] > heading10[1] > heading10[2], "(ii) larger Am, more lateral"


def test_trajectory_panels_share_limits_with_equal_aspect():
    fig = figures.plot_trajectories(figures.trajectory_data("fig9"))
    axs = [ax for ax in fig.axes if ax.get_visible()]
    assert len(axs) == 3
    assert len({ax.get_xlim() for ax in axs}) == 1 and len({ax.get_ylim() for ax in axs}) == 1
    assert all(ax.get_aspect() == 1.0 for ax in axs)
    com = np.vstack([r.com for _, r in figures.trajectory_data("fig9")["runs"]])
    (x0, x1), (y0, y1) = axs[0].get_xlim(), axs[0].get_ylim()
    assert x0 < com[:, 0].min() and com[:, 0].max() < x1
    assert y0 < com[:, 1].min() and com[:, 1].max() < y1


# ------------------------------------------------------------------ animation
def test_animation_frames_and_gif(tmp_path):
    res = gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 1.0), steps=2)
    path = write_animation(res, tmp_path / "climb.gif", fps=5, show_progress=False)
    n_expected = math.floor(2 * 1.0 / 2 * 5) + 1  # frames at 0, 0.2, ..., 1.0 s
    with Image.open(path) as im:
        assert isinstance(im, GifImagePlugin.GifImageFile)
        assert im.format == "GIF" and im.n_frames == n_expected
        assert im.info["duration"] == 200  # ms per frame: plays in real time
        assert im.width >= 300 and im.height >= 300
    assert [p.name for p in tmp_path.iterdir()] == ["climb.gif"]


def test_animation_hands_reach_the_footholds():
    """The drawn geometry (spec section 3) puts the attached hand on the reset map's foothold."""
    tp, steps = 1.0, 4
    res = gaitopt.simulate(gaitopt.Gait.from_degrees(10, 5, 180, tp), steps=steps)
    fps = 40  # frames fall on the simulation's samples (20 per step of tp/2 = 0.5 s)
    times = frame_times(res, fps)
    assert len(times) == steps * tp / 2 * fps + 1
    st = frame_states(res, times)
    for i, t in enumerate(times):
        pose = body_pose(res.robot, st["com"][i], st["theta_b"][i], st["uL"][i], st["uR"][i],
                         st["thm"][i])
        k = st["step"][i]
        attached = 0 if k % 2 == 0 else 1
        assert np.allclose(pose["hands"][attached], res.footholds[k], atol=1e-9), t
        if 0 < k and abs(t - k * tp / 2) < 1e-9:  # at a switch: the old hand lets go
            assert np.allclose(pose["hands"][1 - attached], res.footholds[k - 1], atol=1e-9)
    assert times[-1] == steps * tp / 2  # the last frame: the swinging hand grabs
    assert np.allclose(pose["hands"][1 - attached], res.footholds[steps], atol=1e-9)


def test_animation_failure_leaves_no_file(tmp_path, monkeypatch):
    res = gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 1.0), steps=2)
    calls = []

    def broken(self, i):
        calls.append(i)
        if len(calls) > 3:
            raise RuntimeError("boom")
        return []

    monkeypatch.setattr(ClimbAnimation, "draw_frame", broken)
    with pytest.raises(RuntimeError, match="boom"):
        write_animation(res, tmp_path / "climb.gif", fps=5, show_progress=False)
    assert list(tmp_path.iterdir()) == []


# ------------------------------------------------------------------ CLI
def test_cli_writes_figure_and_animation(tmp_path, capsys, monkeypatch):
    code, out, err = run(capsys, monkeypatch, "figure", "fig8", "-o", str(tmp_path / "f8.png"),
                         "--quick")
    assert code == 0, err
    assert (tmp_path / "f8.png").read_bytes()[:8] == PNG_MAGIC
    code, out, err = run(capsys, monkeypatch, "animate", "--tp", "1", "--steps", "1",
                         "--fps", "4", "-o", str(tmp_path / "a.gif"))
    assert code == 0, err
    with Image.open(tmp_path / "a.gif") as im:
        assert isinstance(im, GifImagePlugin.GifImageFile)
        assert im.n_frames == 3  # 0, 0.25, 0.5 s
    assert "3 frames" in out


@pytest.mark.parametrize("argv", [
    ["figure", "fig7", "-o", "{d}/x.png"],
    ["figure", "fig3", "-o", "{d}/x.jpg"],
    ["figure", "fig3", "-o", "{d}/missing/x.png"],
    ["figure", "fig4", "--steps", "4", "-o", "{d}/x.png"],
    ["figure", "fig3", "--robot", "{d}/none.toml", "-o", "{d}/x.png"],
    ["animate", "-o", "{d}/x.png"],
    ["animate", "-o", "{d}/missing/x.gif"],
    ["animate", "--fps", "0", "-o", "{d}/x.gif"],
    ["animate", "--Am", "-5", "-o", "{d}/x.gif"],
    ["animate", "--steps", "0", "-o", "{d}/x.gif"],
    ["animate", "-o", "{d}/x.mp4"],  # ffmpeg hidden below
], ids=["unknown-figure", "png-suffix", "missing-folder", "fig4-steps", "missing-robot",
        "anim-suffix", "anim-folder", "fps", "Am", "steps", "mp4-no-ffmpeg"])
def test_cli_bad_input_exit_2_one_line_nothing_written(argv, tmp_path, capsys, monkeypatch):
    real_which = shutil.which
    monkeypatch.setattr(shutil, "which",
                        lambda cmd, *a, **k: None if cmd == "ffmpeg" else real_which(cmd, *a, **k))
    code, out, err = run(capsys, monkeypatch, *[a.format(d=tmp_path) for a in argv])
    assert code == 2
    assert len(err.strip().splitlines()) == 1 and "error" in err, err
    assert list(tmp_path.iterdir()) == []


def test_library_bad_input_raises_input_error(tmp_path):
    with pytest.raises(InputError, match="fig3, fig4"):
        figures.write_figure("fig6", tmp_path / "x.png")
    with pytest.raises(InputError, match="steps"):
        figures.fig4_data(steps=4)
    res = gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 1.0), steps=2)
    with pytest.raises(InputError, match="fps"):
        frame_times(res, 0)
    assert list(tmp_path.iterdir()) == []


@pytest.mark.skipif(shutil.which("ffmpeg") is None, reason="ffmpeg not on PATH")
def test_mp4_with_ffmpeg(tmp_path):
    res = gaitopt.simulate(gaitopt.Gait.from_degrees(0, -5, 180, 1.0), steps=1)
    path = write_animation(res, tmp_path / "climb.mp4", fps=4, show_progress=False)
    assert path.stat().st_size > 1000
