"""The explorer's page: Bokeh widgets and plots, and what each input does.

One :class:`ExplorerPage` per browser session (a Bokeh ``Document``). Its inputs are a slider
and a typed field per :class:`~gaitopt.explore.fields.Field`; every change redraws the climb,
the readout and the motor profiles from :func:`~gaitopt.explore.gait_view.gait_view` (a few
milliseconds, in the server's event loop). A typed value that is not allowed, or a gait that
cannot be simulated, shows a message beside the field and leaves the last good gait drawn.
The long work (the optimiser, the velocity cloud, the export) goes to the worker process
(:class:`~gaitopt.explore.tasks.Worker`); while it runs the page shows what it is doing and
stays responsive, and the result comes back through ``Document.add_next_tick_callback``
(the one Document method that is safe to call from another thread).

The elements the browser test and the benchmark find have Bokeh ``name`` s: ``slider_<field>``,
``text_<field>``, ``msg_<field>``, ``readout``, ``climb``, ``cloud``, ``fastest``, ``busy``,
``status``, ``export_path``, ``export``, ``export_msg``, ``profile_angle``,
``profile_voltage``, ``profile_current``.
"""

from __future__ import annotations

import html
import logging
import math
from collections.abc import Callable
from concurrent.futures import Future
from functools import wraps
from typing import Any

import numpy as np
from bokeh.core.properties import Any as AnyProperty
from bokeh.core.properties import Dict, String
from bokeh.events import Tap
from bokeh.layouts import column, row
from bokeh.model import DataModel
from bokeh.models import CDSView, ColumnDataSource, CustomJS, GroupFilter, IndexFilter, Range1d
from bokeh.models.annotations import Span
from bokeh.models.widgets import Button, Div, Slider, TextInput
from bokeh.plotting import figure as _bokeh_figure
from jinja2 import Template

from gaitopt.core.errors import InputError
from gaitopt.core.robot import RobotParams
from gaitopt.explore import tasks
from gaitopt.explore.drawing import (
    AMBER,
    CLIMB_FRAME,
    CLIMB_KEY,
    CLOUD_FRAME,
    CLOUD_KEY,
    FRAME_SOURCES,
    GREEN,
    LEFT_COLOR,
    MOTOR_KEY,
    PROFILE_FRAME,
    PURPLE,
    RED,
    RIGHT_COLOR,
    SPRAWL_COLOR,
    cloud_image,
    equal_scale,
    frame_ranges,
    frame_sources,
    readout_html,
    span,
)
from gaitopt.explore.fields import Field, Settings, default_settings, fields_for
from gaitopt.explore.gait_view import GaitView, gait_view


def figure(**options: Any) -> Any:
    """A Bokeh figure. Bokeh's stubs list its figure's model properties but not the plotting
    options it takes too (tools, x_axis_label, ...), so the options go through untyped."""
    return _bokeh_figure(**options)

log = logging.getLogger("gaitopt.explore")


class GaitFrame(DataModel):
    """Everything one redraw changes, sent to the browser as one message: ``frame`` holds
    ``sources`` (the new data of each plot's sources, by key) and ``readout`` (HTML, the gait
    drawn first). :data:`UNPACK` spreads it in the browser. One message instead of one per
    source and text: each message costs the server and the browser a few milliseconds of
    their own."""

    frame = Dict(String, AnyProperty)


#: In the browser, on every new frame: put it into the sources and the readout (last)
#: without sending these changes back (``sync: false``: the server has them already).
UNPACK = """
const f = cb_obj.frame;
for (const [key, [start, end]] of Object.entries(f.ranges)) {
  ranges[key].setv({start: start, end: end, reset_start: start, reset_end: end}, {sync: false});
}
for (const [key, data] of Object.entries(f.sources)) {
  sources[key].setv({data: data}, {sync: false, check_eq: false});
}
// The readout (a root of its own, of fixed size): its new HTML straight into its element,
// without the re-render and the two layout passes a changed Div costs (a tenth of a redraw).
const views = (window.Bokeh && Bokeh.index) ? Object.values(Bokeh.index.roots) : [];
const view = views.find(v => v.model === readout);
const direct = view != null && view.markup_el != null;
readout.setv({text: f.readout}, {sync: false, no_change: direct});
if (direct) { view.markup_el.innerHTML = f.readout; }
"""

#: The page: the roots side by side (controls | climb and motor profiles | readout and cloud).
PAGE = Template("""{% extends base %}
{% block contents %}
<div style="display: flex; flex-wrap: wrap; align-items: flex-start; gap: 4px">
  <div>{{ embed(roots[root_names.controls]) }}</div>
  <div>{{ embed(roots[root_names.plots]) }}</div>
  <div>{{ embed(roots[root_names.readout]) }}{{ embed(roots[root_names.cloud_plot]) }}</div>
</div>
{% endblock %}""")


#: The inputs the optimiser's answer sets.
GAIT_FIELDS = ("Am", "Om", "phim", "tp")


def one_line(exc: BaseException) -> str:
    """An exception as one line (no traceback): its message, or its type for a bug."""
    text = " ".join(str(exc).split())
    if isinstance(exc, InputError):
        return text
    return f"internal error: {type(exc).__name__}: {text[:300]}"


def guarded(method: Callable[..., None]) -> Callable[..., None]:
    """A page callback that shows an unexpected exception in the status line, one line, and
    logs it without a traceback, instead of letting Bokeh print one."""

    @wraps(method)
    def run(self: ExplorerPage, *args: Any, **kwargs: Any) -> None:
        try:
            method(self, *args, **kwargs)
        except Exception as exc:  # noqa: BLE001 - shown in the page, never a traceback
            log.error("%s", one_line(exc))
            self.set_status(one_line(exc), error=True)

    return run


class ExplorerPage:
    """The explorer in one Bokeh document.

    Parameters
    ----------
    doc : bokeh.document.Document
        The session's document; the page adds its roots to it.
    robot : RobotParams
        The robot (its F and C are the sliders' defaults).
    worker : Worker
        Where the long work runs (shared by the sessions of one server).
    """

    def __init__(self, doc: Any, robot: RobotParams, worker: tasks.Worker) -> None:
        self.doc = doc
        self.robot = robot
        self.worker = worker
        self.fields: dict[str, Field] = fields_for(robot)
        self.inputs: dict[str, float] = default_settings(self.fields).values()
        self.view: GaitView | None = None  # the last good gait, drawn
        self.jobs: dict[int, str] = {}  # running work: id -> what it is
        self._next_job = 0
        self._syncing = False
        self._redraw_pending = False
        self._changed: str | None = None
        self._status_error = False
        self._first_draw = True
        self._gait_problems: set[str] = set()  # fields showing why the gait cannot be drawn
        self._cloud_key: tuple[float, float] | None = None
        self._cloud_running: tuple[float, float] | None = None
        self._build()
        self.redraw()
        self.request_cloud()
        self.run_job("building the optimiser", tasks.prepare, (self.robot,), self._prepared)

    # ------------------------------------------------------------------ layout
    def _build(self) -> None:
        self.sliders: dict[str, Slider] = {}
        self.texts: dict[str, TextInput] = {}
        self.msgs: dict[str, Div] = {}
        rows = []
        for name, f in self.fields.items():
            s = Slider(start=f.lo, end=f.hi, step=f.step, value=self.inputs[name],
                       title=f.label, name=f"slider_{name}", width=220,
                       format="0" if f.integer else "0[.]00")
            t = TextInput(value=f.show(self.inputs[name]), name=f"text_{name}", width=80)
            m = Text(text="", name=f"msg_{name}", width=200,
                    styles={"color": RED, "font-size": "11px"})
            s.on_change("value", self._slider_cb(name))
            t.on_change("value", self._text_cb(name))
            self.sliders[name], self.texts[name], self.msgs[name] = s, t, m
            rows.append(row(s, t, m))
        src = html.escape(str(self.robot.source))
        title = Text(text=f"<h2 style='margin:0'>gaitopt explore</h2><div>robot "
                    f"<b>{html.escape(self.robot.name)}</b> ({src})</div>", width=500)
        self.fastest = Button(label="fastest on this heading", name="fastest",
                              button_type="primary", width=200)
        self.fastest.on_click(self._fastest)
        self.busy = Text(text="", name="busy", width=500, styles={"color": AMBER})
        self.status = Text(text="", name="status", width=500)
        self.export_path = TextInput(value="", name="export_path", width=300,
                                     title="export setpoint table (FILE.csv, + FILE.json)",
                                     placeholder="gait.csv")
        self.export_button = Button(label="export", name="export", width=90)
        self.export_button.on_click(self._export)
        self.export_msg = Text(text="", name="export_msg", width=500)
        controls = column(title, *rows, row(self.fastest), self.busy, self.status,
                          row(self.export_path, column(Text(text="&nbsp;", height=14),
                                                       self.export_button)),
                          self.export_msg)

        # Few sources, plain lists: each source's change is one message to the browser, and
        # lists travel inside it (a numpy array would be a frame of its own).
        empty: dict[str, dict[str, list]] = {
            "com": {"x": [], "y": []},
            "feet": {"x": [], "y": [], "label": [], "hand": []},
            "body": {"xs": [], "ys": []},
            "arms": {"xs": [], "ys": [], "color": [], "dash": [], "width": []},
            "cloud": {"image": [], "x": [], "y": [], "dw": [], "dh": []},
            "here": {"vx": [], "vy": []},  # the origin, this gait's velocity, far on its ray
            "target": {"vx": [], "vy": []},
            "profile": {"t": []},
        }
        self.src = {k: ColumnDataSource(data=d) for k, d in empty.items()}
        self.ranges = {k: Range1d(start=0, end=1)
                       for k in ("climb_x", "climb_y", "profile_t", "angle")}
        p = figure(frame_width=CLIMB_FRAME[0], frame_height=CLIMB_FRAME[1], name="climb",
                   x_range=self.ranges["climb_x"], y_range=self.ranges["climb_y"],
                   title="the climb: COM path, footholds, the body at four instants",
                   tools="pan,wheel_zoom,box_zoom,reset,save",
                   x_axis_label="x, across the wall (m)", y_axis_label="y, up the wall (m)")
        p.patches("xs", "ys", source=self.src["body"], fill_color="#d9d9d9",
                  line_color="#4d4d4d", fill_alpha=0.55, line_alpha=0.55)
        p.multi_line("xs", "ys", source=self.src["arms"], line_color="color",
                     line_width="width", line_dash="dash", line_alpha=0.55)
        p.line("x", "y", source=self.src["com"], color="black", line_width=1.2)
        for hand, marker, color in (("left", "circle", LEFT_COLOR),
                                    ("right", "square", RIGHT_COLOR)):
            view = CDSView(filter=GroupFilter(column_name="hand", group=hand))
            p.scatter("x", "y", source=self.src["feet"], view=view, marker=marker, size=9,
                      color=color)
        p.text("x", "y", text="label", source=self.src["feet"], x_offset=6, y_offset=-4,
               text_font_size="7pt", text_color="#4d4d4d")
        style(p, title={"text_font_size": "10pt"})
        p.toolbar.autohide = True
        self.climb = p

        c = figure(frame_width=CLOUD_FRAME[0], frame_height=CLOUD_FRAME[1], name="cloud",
                   x_range=Range1d(start=-0.5, end=0.5),
                   y_range=Range1d(start=-0.5, end=0.5),
                   tools="pan,wheel_zoom,reset", x_axis_label="vx (m/s)",
                   y_axis_label="vy (m/s)",
                   title="reachable velocities: click one to get its gait")
        # the cloud as one image (made by cloud_image), not thousands of circles: the plot is
        # repainted whenever this gait's marker moves
        c.image_rgba(image="image", x="x", y="y", dw="dw", dh="dh", source=self.src["cloud"])
        c.line("vx", "vy", source=self.src["here"], color="#555555", line_dash="dotted")
        c.scatter("vx", "vy", source=self.src["target"], marker="x", size=14,
                  color=PURPLE, line_width=2)
        c.scatter("vx", "vy", source=self.src["here"], marker="star", size=16, color=RED,
                  view=CDSView(filter=IndexFilter(indices=[1])))
        style(c, title={"text_font_size": "10pt"})
        c.toolbar.autohide = True
        c.on_event(Tap, self._tapped)
        self.cloud = c

        # a fixed size: a new readout is redrawn in place, without laying out the page again
        self.readout = Text(text="", name="readout", width=440, height=400,
                           styles={"overflow": "hidden"})
        self.profiles = self._profile_figures()
        # Separate roots, placed side by side by PAGE: a widget that changes (a new readout, a
        # slider's value) then lays out its own root again, not the plots of the others.
        # The keys are HTML, drawn once: a canvas legend is repainted with its plot, at about
        # a fifth of a redraw's cost for the five of them.
        roots = {"controls": controls,
                 "plots": column(self.climb, Text(text=CLIMB_KEY, width=480),
                                 Text(text=MOTOR_KEY, width=480), *self.profiles),
                 "readout": self.readout,
                 "cloud_plot": column(self.cloud, Text(text=CLOUD_KEY, width=440))}
        self.frame = GaitFrame(frame={})
        self.frame.js_on_change("frame", CustomJS(
            args={"sources": {k: self.src[k] for k in FRAME_SOURCES}, "ranges": self.ranges,
                  "readout": self.readout}, code=UNPACK))
        for name, root in roots.items():
            root.name = root.name or name
            self.doc.add_root(root)
        self.readout.tags = [self.frame]  # in the document through the readout: not a root
        self.doc.template = PAGE
        self.doc.template_variables["root_names"] = {k: r.name for k, r in roots.items()}
        self.doc.title = "gaitopt explore"

    def _profile_figures(self) -> list[Any]:
        """Motor angles, voltage and current over the steady stride (L, R arms, S sprawl)."""
        out: list[Any] = []
        for key, label, name in (("phi", "angle (rad)", "profile_angle"),
                                 ("V", "voltage (V)", "profile_voltage"),
                                 ("i", "current (A)", "profile_current")):
            f = figure(frame_width=PROFILE_FRAME[0], frame_height=PROFILE_FRAME[1], name=name,
                       x_range=self.ranges["profile_t"],
                       y_range=(self.ranges["angle"] if key == "phi"
                                else Range1d(start=-1, end=1)),
                       tools="", toolbar_location=None, y_axis_label=label,
                       x_axis_label="time in the steady stride (s)" if key == "i" else None)
            if not out:
                style(f, title={"text": "motors over the steady stride (dotted: the limits)",
                                "text_font_size": "9pt"})
            for m, color, dash in (("L", LEFT_COLOR, "solid"), ("R", RIGHT_COLOR, "dashed"),
                                   ("S", SPRAWL_COLOR, "solid")):
                self.src["profile"].data[f"{key}_{m}"] = []
                f.line("t", f"{key}_{m}", source=self.src["profile"], color=color,
                       line_dash=dash, line_width=1.4)
            f.yaxis.axis_label_text_font_size = "8pt"
            if key in ("V", "i"):
                lim = (self.robot.voltage_margin * self.robot.voltage_max if key == "V"
                       else self.robot.current_peak_max)
                for sign in (1, -1):
                    f.add_layout(Span(location=sign * lim, dimension="width",
                                      line_color="#333333", line_dash="dotted", line_width=1))
                f.y_range = Range1d(start=-1.2 * lim, end=1.2 * lim)
            out.append(f)
        self.src["profile"].data = dict(self.src["profile"].data)
        return out

    # ------------------------------------------------------------------ inputs
    def _slider_cb(self, name: str) -> Callable[[str, Any, Any], None]:
        def cb(attr: str, old: Any, new: Any) -> None:
            self._on_slider(name, new)
        return cb

    def _text_cb(self, name: str) -> Callable[[str, Any, Any], None]:
        def cb(attr: str, old: Any, new: Any) -> None:
            self._on_text(name, new)
        return cb

    @guarded
    def _on_slider(self, name: str, value: Any) -> None:
        if self._syncing:
            return
        f = self.fields[name]
        try:
            v = f.check(float(value))
        except (InputError, TypeError, ValueError) as exc:
            self.msgs[name].text = html.escape(one_line(exc))
            return
        self._set_input(name, v, slider=False)

    @guarded
    def _on_text(self, name: str, text: Any) -> None:
        if self._syncing:
            return
        try:
            v = self.fields[name].parse(str(text))
        except InputError as exc:
            self.msgs[name].text = html.escape(one_line(exc)) + " (the last good gait is shown)"
            return
        self._set_input(name, v, text=False)

    def _set_input(self, name: str, value: float, slider: bool = True,
                   text: bool = True) -> None:
        """Take a new value of one input, show it in its other widget, redraw."""
        self.inputs[name] = value
        self.msgs[name].text = ""
        self._sync(name, slider=slider, text=text)
        self._changed = name
        self.request_redraw()

    def _sync(self, name: str, slider: bool = True, text: bool = True) -> None:
        """Show ``inputs[name]`` in the slider and/or the typed field, without callbacks."""
        self._syncing = True
        try:
            if slider:
                self.sliders[name].value = self.inputs[name]
            if text:
                self.texts[name].value = self.fields[name].show(self.inputs[name])
        finally:
            self._syncing = False

    def set_gait(self, gait_deg: dict[str, float]) -> None:
        """Move the gait's sliders and fields to a gait (deg, s) and redraw it."""
        for name in GAIT_FIELDS:
            f = self.fields[name]
            v = float(gait_deg[name])
            if name == "phim":
                v = v % 360.0
            self.inputs[name] = min(max(v, f.lo), f.hi)
            self.msgs[name].text = ""
            self._sync(name)
        self._changed = None
        self.request_redraw()

    # ------------------------------------------------------------------ redraw
    def request_redraw(self) -> None:
        """Redraw on the next tick (several changes in one tick make one redraw)."""
        if not self._redraw_pending:
            self._redraw_pending = True
            self.doc.add_next_tick_callback(self._redraw_tick)

    @guarded
    def _redraw_tick(self) -> None:
        self._redraw_pending = False
        self.redraw()

    def redraw(self) -> None:
        """Simulate the current inputs and draw them; on failure keep the last good gait."""
        try:
            settings = Settings.of(self.inputs, self.fields)
        except InputError as exc:
            self._show_problem(one_line(exc))
            return
        view = gait_view(settings, self.robot)
        if not view.ok:
            self._show_problem(f"cannot simulate this gait: {view.message}")
            return
        self.view = view
        for name in self._gait_problems:  # the gait is good again: their messages are stale
            self.msgs[name].text = ""
        self._gait_problems.clear()
        self.draw(view)
        if self._cloud_key != (settings.F, settings.C):
            self.request_cloud()

    def _show_problem(self, text: str) -> None:
        where = self._changed
        shown = html.escape(text) + " (the last good gait is shown)"
        if where is not None:
            self.msgs[where].text = shown
            self._gait_problems.add(where)
        self.set_status(text, error=True)

    def draw(self, v: GaitView) -> None:
        """Put a gait's climb, readout, cloud marker and motor profiles on the page, as one
        :class:`GaitFrame` message (the first gait, before the page is in a browser, into
        the sources and texts themselves)."""
        frame: dict[str, Any] = {"sources": frame_sources(v), "ranges": frame_ranges(v),
                                 "readout": readout_html(v, self.robot)}
        if self._first_draw:
            self._first_draw = False
            for key, data in frame["sources"].items():
                self.src[key].data = data
            for key, (start, end) in frame["ranges"].items():
                self.ranges[key].update(start=start, end=end, reset_start=start, reset_end=end)
            self.readout.text = frame["readout"]
        else:
            self.frame.update(frame=frame)
        if self._status_error:
            self.set_status("")


    # ------------------------------------------------------------------ long work
    def run_job(self, what: str, fn: Callable[..., Any], args: tuple,
                done: Callable[[Any], None],
                failed: Callable[[], None] | None = None) -> None:
        """Run ``fn(*args)`` in the worker, show it as busy, call ``done(result)`` (in the
        document's loop) when it is back; an error goes to the status line (and ``failed()``
        is called)."""
        self._next_job += 1
        job = self._next_job
        self.jobs[job] = what
        self._show_busy()

        def finished(fut: Future) -> None:  # in the pool's thread
            try:
                self.doc.add_next_tick_callback(lambda: self._job_done(job, fut, done, failed))
            except Exception:  # noqa: BLE001 - the session is gone
                pass

        try:
            self.worker.submit(fn, *args).add_done_callback(finished)
        except Exception as exc:  # noqa: BLE001 - a broken worker: say so in the page
            self.jobs.pop(job, None)
            self._show_busy()
            self.set_status(f"{what}: {one_line(exc)}", error=True)
            if failed is not None:
                failed()

    @guarded
    def _job_done(self, job: int, fut: Future, done: Callable[[Any], None],
                  failed: Callable[[], None] | None) -> None:
        what = self.jobs.pop(job, "work")
        self._show_busy()
        try:
            result = fut.result()
        except Exception as exc:  # noqa: BLE001 - InputError or a failure in the worker
            self.set_status(f"{what}: {one_line(exc)}", error=True)
            if what.startswith("export"):
                self.export_msg.text = span(one_line(exc), RED)
            if failed is not None:
                failed()
            return
        done(result)

    def _show_busy(self) -> None:
        busy = bool(self.jobs)
        self.busy.text = ("<b>working…</b> " + html.escape("; ".join(self.jobs.values()))
                          if busy else "")
        self.fastest.disabled = busy
        self.export_button.disabled = busy

    def set_status(self, text: str, error: bool = False) -> None:
        """The status line (red for an error)."""
        self._status_error = error
        self.status.text = (span(text, RED, "error") if error else html.escape(text))

    def _prepared(self, message: str) -> None:
        self.set_status(message)

    def request_cloud(self) -> None:
        """Compute (or load) the velocity cloud of the current F and C, one at a time."""
        key = (self.inputs["F"], self.inputs["C"])
        if self._cloud_running is not None or key == self._cloud_key:
            return
        robot = Settings.of(self.inputs, self.fields).robot(self.robot)
        self._cloud_running = key
        own = robot is self.robot  # the robot file's own F and C: kept on disk
        self.run_job(f"velocity cloud for F {key[0]:g} N, C {key[1]:g} N s/m", tasks.cloud,
                     (robot, own), lambda res: self._cloud_done(key, res),
                     failed=self._cloud_failed)

    def _cloud_failed(self) -> None:
        self._cloud_running = None

    def _cloud_done(self, key: tuple[float, float], res: dict[str, Any]) -> None:
        self._cloud_running = None
        self._cloud_key = key
        v = np.asarray(res["velocity"])
        image = cloud_image(v)
        self.src["cloud"].data = image
        if image["x"]:
            (x0, x1), (y0, y1) = equal_scale(
                (image["x"][0], image["x"][0] + image["dw"][0]),
                (image["y"][0], image["y"][0] + image["dh"][0]), CLOUD_FRAME, pad=0.04)
            self.cloud.x_range.update(start=x0, end=x1, reset_start=x0, reset_end=x1)
            self.cloud.y_range.update(start=y0, end=y1, reset_start=y0, reset_end=y1)
        how = "cached" if res["loaded"] else "computed"
        style(self.cloud, title={
            "text": f"reachable velocities ({len(v)} gaits, {how}): click for a gait"})
        if (self.inputs["F"], self.inputs["C"]) != key:
            self.request_cloud()

    def _current_robot(self) -> RobotParams:
        """The robot of the gait drawn (its F and C)."""
        if self.view is None:
            return self.robot
        return self.view.settings.robot(self.robot)

    @guarded
    def _fastest(self) -> None:
        if self.view is None or not math.isfinite(self.view.heading_deg) or self.view.speed == 0:
            self.set_status("fastest on this heading: the current gait has no heading (it does "
                            "not move)", error=True)
            return
        h = self.view.heading_deg
        self.run_job(f"optimising: fastest on heading {h:.4f} deg", tasks.fastest_on_heading,
                     (self._current_robot(), h), self._solved)

    @guarded
    def _tapped(self, event: Any) -> None:
        if self.view is None or event.x is None or event.y is None:
            return
        if any(w.startswith("optimising") for w in self.jobs.values()):
            self.set_status("the optimiser is busy: click again when it is done", error=True)
            return
        vx, vy = float(event.x), float(event.y)
        self.src["target"].data = {"vx": [vx], "vy": [vy]}
        self.run_job(f"optimising: the gait of velocity ({vx:+.4f}, {vy:+.4f}) m/s",
                     tasks.gait_for_velocity, (self._current_robot(), vx, vy), self._solved)

    def _solved(self, sol: dict[str, Any]) -> None:
        gait = sol["gait"]
        if gait is None or sol["status"] == "failed":
            self.set_status(f"{sol['target']}: {sol['status']}: {sol['message']}", error=True)
            return
        word = "optimised" if sol["status"] == "success" else \
            f"{sol['status']}, the closest reachable gait"
        self.set_status(f"{sol['target']}: {word}: Am {gait['Am']:.4g}°, Om {gait['Om']:.4g}°, "
                        f"φm {gait['phim']:.4g}°, tp {gait['tp']:.4g} s; orbit "
                        f"({sol['velocity'][0]:+.4f}, {sol['velocity'][1]:+.4f}) m/s, "
                        f"{sol['speed']:.4f} m/s; solved in {sol['solve_time_s']:.2f} s")
        self.set_gait(gait)

    @guarded
    def _export(self) -> None:
        if self.view is None:
            return
        path = self.export_path.value_input or self.export_path.value
        self.export_msg.text = ""
        s = self.view.settings
        gait = {"Am": s.Am, "Om": s.Om, "phim": s.phim, "tp": s.tp}
        self.run_job(f"export to {path}", tasks.export_gait,
                     (self._current_robot(), gait, path), self._exported)

    def _exported(self, line: str) -> None:
        self.export_msg.text = span(line, GREEN)
        self.set_status(line)


def style(fig: Any, title: dict[str, Any] | None = None) -> None:
    """Set attributes of a figure's title."""
    for key, value in (title or {}).items():
        setattr(fig.title, key, value)


def Text(**kwargs: Any) -> Div:  # noqa: N802 - a Div factory
    """A Div of plain HTML: no TeX scan (BokehJS would look for formulas in every new text,
    the larger part of the time a new readout takes to show)."""
    return Div(disable_math=True, **kwargs)


def make_document(robot: RobotParams, worker: tasks.Worker) -> Callable[[Any], None]:
    """The Bokeh application function: a new :class:`ExplorerPage` per session."""

    def modify(doc: Any) -> None:
        ExplorerPage(doc, robot, worker)  # its widgets' callbacks keep it alive

    return modify


__all__ = ["ExplorerPage", "make_document", "one_line", "readout_html"]
