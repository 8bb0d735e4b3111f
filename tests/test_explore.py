"""``gaitopt explore``: the explorer's computations, its command line, and the page itself
driven in headless Chromium (tests/explore_driver.py over the project's CDP client).

The browser tests start ``gaitopt explore --no-browser --port 0`` in a temporary folder, move
the Am slider with the mouse and compare the readout and the drawn footholds with what
``gaitopt simulate`` gives for that gait, type bad values into the fields, ask for the fastest
gait on the heading and for the gait of a clicked velocity, export a table that ``gaitopt
controller`` accepts, and stop the server with Ctrl-C. They are skipped when Chromium or
websocket-client is missing, unless GAITOPT_REQUIRE_EXPLORE_CHECK=1 (as .ci/run sets), which
makes that a failure.
"""

from __future__ import annotations

import hashlib
import json
import logging
import math
import os
import re
import sys
from dataclasses import replace
from pathlib import Path
from typing import Any, NoReturn

import numpy as np
import pytest
from cli_run import exit_status

import gaitopt
from gaitopt.core.errors import InputError
from gaitopt.explore import cloud as cloud_mod
from gaitopt.explore import tasks
from gaitopt.explore.fields import default_settings, fields_for
from gaitopt.explore.gait_view import gait_view
from gaitopt.explore.server import OneLine, check_port, exposure_warning, is_loopback, page_url

ROBOT = gaitopt.load_robot()
FIELDS = fields_for(ROBOT)
BASE = default_settings(FIELDS)
REQUIRED = os.environ.get("GAITOPT_REQUIRE_EXPLORE_CHECK", "") == "1"


def cli(capsys, *argv: str) -> tuple[int, str, str]:
    """``gaitopt ARGV...`` in this process: (exit status, stdout, stderr)."""
    from gaitopt.cli.app import main

    try:
        code = main(list(argv))
    except SystemExit as exc:
        code = exit_status(exc)
    out, err = capsys.readouterr()
    return code, out, err


# ------------------------------------------------------------------------------ the inputs
@pytest.mark.parametrize("name, text, words", [
    ("Om", "abc", "is not a number"), ("Om", "nan", "is not a number"),
    ("Om", "inf", "is not a number"), ("Om", "", "is empty"),
    ("Am", "-1", "out of range"), ("tp", "100", "out of range"),
    ("steps", "2.5", "not an integer"), ("steps", "0", "out of range"),
])
def test_a_bad_typed_value_is_one_line_naming_the_field_and_range(name, text, words):
    f = FIELDS[name]
    with pytest.raises(InputError) as exc:
        f.parse(text)
    msg = str(exc.value)
    assert words in msg and msg.startswith(name) and "\n" not in msg
    assert f"{f.lo:g}..{f.hi:g}" in msg, msg


def test_good_typed_values_and_the_defaults_are_simulates():
    assert FIELDS["Am"].parse(" 7.5 ") == 7.5
    assert FIELDS["steps"].parse("12") == 12.0
    d = BASE.values()
    assert (d["Am"], d["Om"], d["phim"], d["tp"], d["steps"]) == (0, -5, 180, 2, 8)
    assert (d["F"], d["C"]) == (ROBOT.F, ROBOT.C)
    for f in FIELDS.values():  # every default inside its own range
        assert f.lo <= f.default <= f.hi, f


# ------------------------------------------------------------------------------ one gait
def test_the_view_is_gaitopt_simulate_of_the_settings(capsys):
    s = replace(BASE, Am=6.5, Om=3.0, phim=150.0, tp=1.2, steps=10, theta_b0=10.0)
    v = gait_view(s, ROBOT)
    code, out, _ = cli(capsys, "simulate", "--Am", "6.5", "--Om", "3", "--phim", "150",
                       "--tp", "1.2", "--steps", "10", "--theta-b0", "10", "--json")
    ref = json.loads(out)
    assert code == 0 and v.ok
    np.testing.assert_allclose(v.velocity, ref["velocity"], rtol=0, atol=1e-12)
    np.testing.assert_allclose(v.footholds, ref["footholds"], rtol=0, atol=1e-12)
    assert v.heading_deg == pytest.approx(ref["heading_deg"], abs=1e-9)
    assert len(v.bodies) == 4 and all(b["corners"].shape == (4, 2) for b in v.bodies)


def test_floquet_multipliers_and_orbit_agree_with_the_optimiser():
    """The Newton fixed point of the stride map from a forward run is the optimiser's
    periodic orbit, and its multipliers are the optimiser's (an independent route)."""
    sol = gaitopt.GaitOptimizer().solve(gaitopt.Problem(heading_deg=60))
    assert sol.gait is not None
    d = sol.gait.degrees()
    v = gait_view(replace(BASE, Am=d["Am"], Om=d["Om"], phim=d["phim"], tp=d["tp"]), ROBOT)
    np.testing.assert_allclose(np.sort(np.abs(v.floquet)),
                               np.sort(np.abs(sol.floquet_multipliers)), rtol=1e-6)
    assert v.stable == sol.stable
    # the fixed point: the state at t = 0 of the optimiser's left stance
    np.testing.assert_allclose(v.orbit, np.asarray(sol.orbit["XL"])[:, 0], atol=1e-6)


def test_the_readout_flags_what_the_export_refuses():
    """Each readout's violations against the export's own check (setpoints refuses exactly
    the gaits with violations) on gaits that break different limits."""
    from gaitopt import setpoints

    cases = {
        "ok": replace(BASE),                                     # the paper's vertical gait
        "voltage": replace(BASE, tp=0.5),                        # arm motors past 21.6 V
        "claw": replace(BASE, Am=0, Om=5, tp=2.0),               # Fig. 8's Om +5: slips away
        "sprawl": replace(BASE, Am=8),                           # Om - Am below -5 deg
    }
    for name, s in cases.items():
        v = gait_view(s, ROBOT)
        assert v.ok, name
        try:
            setpoints(s.gait(), ROBOT, strides=1)
            refused = False
        except InputError:
            refused = True
        assert refused == bool(v.violations), (name, v.violations)
    assert any(r.startswith("voltage") for r in gait_view(cases["voltage"], ROBOT).violations)
    assert "climb kept with slips" in gait_view(cases["claw"], ROBOT).violations
    slipping = gait_view(replace(BASE, Am=20, Om=15, tp=2.0), ROBOT)  # Fig. 10: slips, climbs
    assert not slipping.violations and any(r.startswith("claw,") for r in slipping.warnings)
    assert "sprawl range" in gait_view(cases["sprawl"], ROBOT).violations


def test_motor_profiles_follow_the_drive():
    """Eq. 15: the arm motors turn 2 pi N per stride; the sprawl motor swings Ns x 2 Am."""
    s = replace(BASE, Am=10.0, Om=10.0, tp=1.0)
    v = gait_view(s, ROBOT)
    p = v.profile
    assert p["t"][0] == 0 and p["t"][-1] == pytest.approx(1.0)
    assert p["phi_L"][-1] - p["phi_L"][0] == pytest.approx(2 * math.pi * ROBOT.N, rel=1e-9)
    swing = p["phi_S"].max() - p["phi_S"].min()
    assert swing == pytest.approx(ROBOT.Ns * 2 * math.radians(10.0), rel=2e-3)
    check_v = {r.name: r.value for r in v.limits}
    assert check_v["voltage L"] == f"{np.abs(p['V_L']).max():.2f} V"


def test_a_gait_that_cannot_be_simulated_is_not_a_crash():
    v = gait_view(replace(BASE, Am=30, Om=40), ROBOT)  # the arm geometry is degenerate
    assert not v.ok and "sprawl range" in v.message and "\n" not in v.message


# ------------------------------------------------------------------------------ the cloud
def test_cloud_is_the_sweep_of_gaits_within_the_bounds_and_is_cached(tmp_path, monkeypatch):
    monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path))
    first = cloud_mod.reachable_cloud(ROBOT)
    assert not first.loaded and first.path.is_file() and len(first) > 1000
    again = cloud_mod.reachable_cloud(ROBOT)
    assert again.loaded and np.array_equal(again.velocity, first.velocity)
    rng = np.random.default_rng(22)
    for i in rng.choice(len(first), 3, replace=False):  # spot checks against simulate
        Am, Om, phim, tp = first.gaits[i]
        res = gaitopt.simulate(gaitopt.Gait.from_degrees(Am, Om, phim, tp), ROBOT, steps=8)
        np.testing.assert_allclose(first.velocity[i], res.velocity, atol=1e-10)
        assert Om - Am >= math.degrees(ROBOT.sprawl_min) - 1e-9
        assert Om + Am <= math.degrees(ROBOT.sprawl_max) + 1e-9
    first.path.write_bytes(b"not an npz")  # damaged: recomputed, not a crash
    third = cloud_mod.reachable_cloud(ROBOT)
    assert not third.loaded and np.array_equal(third.velocity, first.velocity)
    other = cloud_mod.cloud_path(ROBOT.replace(C=2 * ROBOT.C))
    assert other != first.path  # another robot, another file


def test_cloud_image_marks_the_pixels_of_the_gaits():
    from gaitopt.explore.drawing import cloud_image

    v = np.array([[0.0, 0.0], [0.1, 0.3], [-0.1, -0.2]])
    img = cloud_image(v, pixels=50)
    rgba = img["image"][0]
    alpha = rgba >> 24
    for vx, vy in v:
        col = int((vx - img["x"][0]) / img["dw"][0] * rgba.shape[1])
        row = int((vy - img["y"][0]) / img["dh"][0] * rgba.shape[0])
        assert alpha[min(row, rgba.shape[0] - 1), min(col, rgba.shape[1] - 1)] > 0
    assert (alpha == 0).mean() > 0.9  # the rest is transparent


def test_equal_scale_gives_one_scale_on_both_axes():
    from gaitopt.explore.drawing import equal_scale

    (x0, x1), (y0, y1) = equal_scale((0, 1), (0, 4), (400, 540))
    assert (x1 - x0) / 400 == pytest.approx((y1 - y0) / 540)
    assert x0 <= 0 and x1 >= 1 and y0 <= 0 and y1 >= 4


# ------------------------------------------------------------------------------ the export
def test_export_writes_what_gaitopt_export_writes_and_never_overwrites(tmp_path, capsys,
                                                                      monkeypatch):
    monkeypatch.chdir(tmp_path)
    gait = {"Am": 0.0, "Om": -5.0, "phim": 180.0, "tp": 1.0}
    line = tasks.export_gait(ROBOT, gait, "mine.csv")  # relative: the server's folder
    assert "wrote" in line and (tmp_path / "mine.csv").is_file()
    code, _, _ = cli(capsys, "export", "--Am", "0", "--Om", "-5", "--phim", "180", "--tp",
                     "1", "-o", str(tmp_path / "cli.csv"))
    assert code == 0
    assert (tmp_path / "mine.csv").read_bytes() == (tmp_path / "cli.csv").read_bytes()
    before = hashlib.sha256((tmp_path / "mine.csv").read_bytes()).hexdigest()
    with pytest.raises(InputError, match="exists"):
        tasks.export_gait(ROBOT, gait, "mine.csv")
    (tmp_path / "side.json").write_text("{}")
    with pytest.raises(InputError, match="side.json exists"):
        tasks.export_gait(ROBOT, gait, "side.csv")  # its sidecar would be overwritten
    assert hashlib.sha256((tmp_path / "mine.csv").read_bytes()).hexdigest() == before
    with pytest.raises(InputError, match="must end in .csv"):
        tasks.export_gait(ROBOT, gait, "table.txt")
    with pytest.raises(InputError, match="does not exist"):
        tasks.export_gait(ROBOT, gait, "no/such/folder/t.csv")
    with pytest.raises(InputError, match="hardware limits"):
        tasks.export_gait(ROBOT, {**gait, "tp": 0.5}, "fast.csv")
    assert not (tmp_path / "fast.csv").exists()


def test_a_dead_worker_is_replaced():
    from concurrent.futures.process import BrokenProcessPool

    w = tasks.Worker()
    try:
        with pytest.raises(BrokenProcessPool):
            w.submit(os._exit, 3).result(120)  # the worker process dies
        assert w.submit(math.hypot, 3.0, 4.0).result(120) == 5.0
    finally:
        w.close()


# ------------------------------------------------------------------------------ serving
def test_loopback_is_the_default_and_anything_else_warns():
    for host in ("127.0.0.1", "localhost", "::1", "[::1]", "127.0.0.2"):
        assert is_loopback(host) and exposure_warning(host) is None, host
    for host in ("0.0.0.0", "192.168.1.10", "myhost"):
        w = exposure_warning(host)
        assert w is not None and "warning" in w and host in w and "\n" not in w
    assert page_url("0.0.0.0", 8000) == "http://127.0.0.1:8000/"
    assert page_url("::1", 8000) == "http://[::1]:8000/"
    assert check_port(0) == 0
    bad_ports: tuple[Any, ...] = (-1, 65536, 1.5, True)
    for bad in bad_ports:
        with pytest.raises(InputError, match="--port"):
            check_port(bad)


def test_log_lines_have_no_traceback():
    try:
        raise RuntimeError("boom\nsecond line")
    except RuntimeError:
        rec = logging.LogRecord("tornado.application", logging.ERROR, __file__, 1,
                                "Uncaught exception\nin handler", None, sys.exc_info())
    text = OneLine().format(rec)
    assert "\n" not in text and "Traceback" not in text and "Uncaught exception" in text


def test_cli_bad_port_and_robot_are_exit_2(capsys, tmp_path):
    code, _, err = cli(capsys, "explore", "--port", "70000", "--no-browser")
    assert code == 2 and "--port" in err and err.count("\n") == 1
    code, _, err = cli(capsys, "explore", "--robot", str(tmp_path / "none.toml"),
                       "--no-browser", "--port", "0")
    assert code == 2 and "none.toml" in err and err.count("\n") == 1


def test_cli_port_in_use_is_exit_2(capsys):
    import socket

    with socket.socket() as busy:
        busy.bind(("127.0.0.1", 0))
        busy.listen()
        port = busy.getsockname()[1]
        code, out, err = cli(capsys, "explore", "--port", str(port), "--no-browser")
    assert code == 2 and "cannot listen" in err and f"--port {port}" in err, err
    assert err.count("\n") == 1 and "Traceback" not in err and out == ""


def test_sigterm_stops_with_0_and_bokehjs_is_served_locally(tmp_path, monkeypatch):
    """Whatever BOKEH_RESOURCES says, the page's scripts come from the server itself."""
    import signal
    import urllib.request

    pytest.importorskip("bokeh")
    sys.path.insert(0, str(Path(__file__).parent))
    from explore_driver import ExplorerServer

    monkeypatch.setenv("BOKEH_RESOURCES", "cdn")
    server = ExplorerServer(tmp_path)
    try:
        page = urllib.request.urlopen(server.url, timeout=30).read().decode()
        scripts = re.findall(r'<script[^>]+src="([^"]+)"', page)
        styles = re.findall(r'<link[^>]+href="([^"]+)"', page)
        assert scripts and all(u.startswith("/static/") for u in scripts + styles), scripts
        assert "cdn" not in page.lower()
        server.proc.send_signal(signal.SIGTERM)
        assert server.proc.wait(30) == 0
    finally:
        server.stop()
    assert "gaitopt explore: stopped" in server.out_path.read_text()
    assert server.stderr == ""


class _NoWorker:
    """A worker that never finishes (the page logic without the long work)."""

    def submit(self, fn, *args):
        from concurrent.futures import Future

        return Future()


def test_page_logic_keeps_the_last_good_gait_and_reports_a_bug_in_one_line(caplog,
                                                                           monkeypatch):
    """The page without a browser: a Bokeh document and the callbacks the widgets call."""
    from bokeh.document import Document

    from gaitopt.explore import page as page_mod

    stand_in: Any = _NoWorker()  # Worker's submit only
    page = page_mod.ExplorerPage(Document(), ROBOT, stand_in)
    assert page.view is not None and page.view.settings == BASE
    # the optimiser's build and the cloud never finish here: the page is busy, and redraws
    assert "building the optimiser" in page.busy.text and "velocity cloud" in page.busy.text
    assert page.fastest.disabled and page.export_button.disabled
    page._on_text("Am", "abc")
    assert "is not a number" in page.msgs["Am"].text and page.inputs["Am"] == 0
    page._on_text("Am", "6")
    page._redraw_tick()
    assert page.view.settings.Am == 6 and page.msgs["Am"].text == ""
    assert page.sliders["Am"].value == 6  # the slider follows the typed field
    page._on_slider("Om", 40)  # Om + Am = 46 deg: the arms fold
    page._redraw_tick()
    assert "cannot simulate" in page.msgs["Om"].text and page.view.settings.Om == -5
    page._on_slider("Om", 0)
    page._redraw_tick()
    assert page.msgs["Om"].text == "" and page.view.settings.Om == 0
    assert page.jobs  # all of it while the long work runs

    def broken(*args, **kwargs):
        raise RuntimeError("boom\ntwo lines")

    monkeypatch.setattr(page_mod, "gait_view", broken)
    page._on_text("tp", "1.5")
    with caplog.at_level(logging.ERROR, logger="gaitopt.explore"):
        page._redraw_tick()
    assert "internal error: RuntimeError: boom two lines" in page.status.text
    assert page.view.settings.tp == 2  # still the last good gait
    assert [r.getMessage() for r in caplog.records] == [
        "internal error: RuntimeError: boom two lines"]


# ------------------------------------------------------------------------------ the page
def _unavailable(reason: str) -> NoReturn:
    if REQUIRED:
        pytest.fail(f"{reason} (GAITOPT_REQUIRE_EXPLORE_CHECK=1)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def explorer(tmp_path_factory):
    """A running ``gaitopt explore`` and its page in headless Chromium."""
    try:
        import websocket  # noqa: F401
    except ImportError:
        _unavailable("websocket-client is not installed (python3 -m pip install '.[test]')")
    sys.path.insert(0, str(Path(__file__).parent))
    from cdp_browser import Browser, find_chromium
    from explore_driver import ExplorerPage, ExplorerServer

    exe = find_chromium()
    if exe is None:
        _unavailable("chromium is not installed (apt-get install chromium, as root)")
    folder = tmp_path_factory.mktemp("explore")
    server = ExplorerServer(folder)
    try:
        with Browser(exe) as browser:
            page = ExplorerPage(browser, server.url)
            page.wait_idle()
            yield server, page
    finally:
        server.stop()


def _number(text: str) -> float:
    return float(text.replace("−", "-"))


def _simulate_json(capsys, **gait: float) -> dict:
    args = []
    for k, v in gait.items():
        args += [f"--{k.replace('_', '-')}", repr(float(v)) if k != "steps" else str(int(v))]
    code, out, err = cli(capsys, "simulate", *args, "--json")
    assert code == 0, err
    return json.loads(out)


@pytest.mark.slow
def test_page_is_served_from_this_machine_only(explorer):
    server, page = explorer
    host = server.url.rstrip("/")
    urls = [u for u in page.tab.requests() if not u.startswith("data:")]
    assert urls and all(u.startswith(host) or u.startswith(host.replace("http", "ws"))
                        for u in urls), urls
    assert any("/static/js/bokeh" in u for u in urls)
    assert not page.tab.errors()


@pytest.mark.slow
def test_moving_am_redraws_the_climb_and_readout_of_gaitopt_simulate(explorer, capsys,
                                                                     tmp_path):
    server, page = explorer
    before_feet = page.js("__g.source('climb', 'Scatter')[0].x")
    clip = page.js("(() => { const r = __g.view('climb').canvas_view.el"
                   ".getBoundingClientRect(); return {x: r.left, y: r.top, width: r.width,"
                   " height: r.height}; })()")
    shot0 = page.tab.screenshot(tmp_path / "before.png", clip).read_bytes()
    am = page.drag_slider("Am", 8.0)
    assert 6.0 < am < 10.0, am
    page.wait(lambda: f"Am {am:g}°," in page.gait(), 20)
    assert page.value("text_Am") == f"{am:.6g}"  # the typed field follows the slider
    r = page.readout()
    ref = _simulate_json(capsys, Am=am, Om=-5, phim=180, tp=2, steps=8)
    for key, want, digits in (("vx", ref["velocity"][0], 4), ("vy", ref["velocity"][1], 4),
                              ("speed", ref["speed"], 4), ("heading", ref["heading_deg"], 1)):
        assert abs(_number(r[key]) - want) <= 0.5 * 10 ** -digits + 1e-12, (key, r[key], want)
    feet = np.array(ref["footholds"])
    drawn = page.js("__g.source('climb', 'Scatter')[0]")
    np.testing.assert_allclose(drawn["x"], feet[:, 0], atol=1e-12)
    np.testing.assert_allclose(drawn["y"], feet[:, 1], atol=1e-12)
    assert drawn["x"] != before_feet
    shot1 = page.tab.screenshot(tmp_path / "after.png", clip).read_bytes()
    assert shot1 != shot0  # the picture changed, not only the data
    # Om - Am < the robot's minimum sprawl: the row is red, the verdict says so
    assert r["rows"]["sprawl range"] == "violated"
    color = page.js("(() => { const tr = [...__g.find('readout').shadowRoot.querySelectorAll("
                    "'tr[data-ok]')].find(t => t.cells[0].textContent == 'sprawl range');"
                    " return getComputedStyle(tr).color; })()")
    assert color == "rgb(192, 57, 43)"
    assert r["rows"]["voltage L"] == "ok" and "violated" in r["verdict"]


@pytest.mark.slow
def test_bad_typed_input_shows_a_message_and_keeps_the_gait(explorer):
    _, page = explorer
    shown = page.gait()
    readout = page.readout()
    for text, words in (("abc", "is not a number"), ("nan", "is not a number"),
                        ("500", "out of range")):
        page.type_into("text_Om", text)
        page.wait(lambda w=words: w in page.div("msg_Om"), 10)
        assert "-15..45 deg" in page.div("msg_Om")
        assert page.gait() == shown and page.readout() == readout
        assert page.value("slider_Om") == -5
    page.type_into("text_steps", "2.5")
    page.wait(lambda: "not an integer" in page.div("msg_steps"), 10)
    page.type_into("text_Om", "25")
    page.wait(lambda: "Om 25°," in page.gait(), 10)
    assert page.div("msg_Om") == ""
    page.type_into("text_Am", "30")  # allowed, but Om + Am = 55 deg folds the arm geometry
    page.wait(lambda: "cannot simulate" in page.div("msg_Am"), 10)
    assert "Om 25°," in page.gait() and "Am 30°," not in page.gait()  # the last good gait
    page.type_into("text_Om", "-5")
    page.wait(lambda: "Om -5°," in page.gait() and "Am 30°," in page.gait(), 10)
    assert page.div("msg_Am") == ""  # a gait that draws again clears the message
    page.type_into("text_Am", "8")
    page.type_into("text_steps", "8")
    page.wait(lambda: "Am 8°," in page.gait() and "8 steps" in page.gait(), 10)


@pytest.mark.slow
def test_fastest_on_this_heading_moves_the_sliders_to_the_optimisers_gait(explorer, capsys):
    _, page = explorer
    page.click_button("fastest")
    page.wait(lambda: "optimising" in page.div("busy"), 10)
    assert page.value("fastest", "disabled") is True
    page.wait_idle(120)
    status = page.div("status")
    m = re.search(r"fastest on heading (-?[\d.]+) deg: optimised", status)
    assert m, status
    heading = float(m.group(1))
    code, out, err = cli(capsys, "optimize", "--heading", m.group(1), "--json")
    assert code == 0, err
    want = json.loads(out)["gait"]
    for k, tol in (("Am", 1e-3), ("Om", 1e-3), ("phim", 1e-2), ("tp", 1e-5)):
        got = page.value(f"slider_{k}")
        assert got == pytest.approx(want[k], abs=tol), (k, got, want[k])
    page.wait(lambda: f"tp {page.value('slider_tp'):g} s" in page.gait(), 20)
    r = page.readout()  # the 8-step climb from rest: the orbit's heading but for the transient
    assert _number(r["heading"]) == pytest.approx(heading, abs=1.5)
    assert r["verdict"].startswith("within every hardware limit")


@pytest.mark.slow
def test_export_writes_a_table_the_controller_accepts(explorer, capsys):
    server, page = explorer
    page.type_into("export_path", "gait.csv")
    page.click_button("export")
    page.wait(lambda: "wrote" in page.div("export_msg") or "error" in page.div("status"),
              60)
    table = server.folder / "gait.csv"
    assert table.is_file() and table.with_suffix(".json").is_file(), page.div("status")
    code, out, err = cli(capsys, "controller", str(table), "--json")
    assert code == 0, err
    assert json.loads(out)["status"] == "success"
    sha = hashlib.sha256(table.read_bytes()).hexdigest()
    page.click_button("export")
    page.wait(lambda: "exists" in page.div("export_msg"), 60)
    assert hashlib.sha256(table.read_bytes()).hexdigest() == sha


@pytest.mark.slow
def test_clicking_the_cloud_gives_a_gait_of_that_velocity(explorer):
    _, page = explorer
    page.click_plot("cloud", 0.05, 0.2)
    page.wait(lambda: "velocity (" in page.div("status"), 120)
    page.wait_idle(120)
    m = re.search(r"velocity \(([-+][\d.]+), ([-+][\d.]+)\) m/s: optimised", page.div("status"))
    assert m, page.div("status")
    target = (float(m.group(1)), float(m.group(2)))
    assert target == pytest.approx((0.05, 0.2), abs=0.01)  # where the click landed
    page.wait(lambda: f"tp {page.value('slider_tp'):g} s" in page.gait(), 20)
    r = page.readout()  # the 8-step climb from rest reaches the target's velocity
    assert (_number(r["vx"]), _number(r["vy"])) == pytest.approx(target, abs=3e-3)


@pytest.mark.slow
def test_ctrl_c_stops_the_server_cleanly(explorer):
    server, page = explorer
    assert not page.tab.errors()
    code = server.interrupt()
    err = server.stderr
    assert code == 130, err
    assert "Traceback" not in err and err.strip().splitlines()[-1] == "gaitopt: interrupted"
