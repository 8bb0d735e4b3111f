"""Driving ``gaitopt explore`` in headless Chromium, as a user does: for the tests, the
benchmark (bench/bench_explore.py) and the documentation's screenshot.

:class:`ExplorerServer` runs ``gaitopt explore --no-browser --port 0`` as a subprocess and
reads the address it prints; :class:`ExplorerPage` opens it in a :class:`cdp_browser.Tab`
and finds the page's elements by their Bokeh names (``slider_Am``, ``text_Am``, ``readout``,
...: see :mod:`gaitopt.explore.page`). Bokeh draws its widgets inside shadow roots, so the
helpers look inside them; the input is real mouse and keyboard events at the elements'
positions on the screen.
"""

from __future__ import annotations

import os
import re
import signal
import subprocess
import sys
import time
from pathlib import Path
from typing import Any

from cdp_browser import Browser, Tab

#: Installed in the page: find a Bokeh view by its model's name, look inside its shadow root.
HELPERS = r"""
window.__g = {
  views() {
    const out = [];
    const walk = v => { out.push(v); for (const c of (v.child_views || [])) walk(c); };
    for (const r of Object.values(Bokeh.index.roots)) walk(r);
    return out;
  },
  view(name) {
    const v = this.views().find(v => v.model.name === name);
    if (!v) throw new Error("no view named " + name);
    return v;
  },
  model(name) { return Bokeh.documents[0].get_model_by_name(name); },
  find(name, selector) {
    const el = this.view(name).el;
    const root = el.shadowRoot || el;
    return selector ? root.querySelector(selector) : el;
  },
  rect(name, selector) {
    const r = this.find(name, selector).getBoundingClientRect();
    return {x: r.left, y: r.top, w: r.width, h: r.height};
  },
  text(name) {
    const el = this.find(name, ".bk-clearfix");
    return el ? el.textContent : "";
  },
  html(name) { return this.model(name).text; },
  source(name, glyph) {
    const plot = this.model(name);
    const r = plot.renderers.filter(r => r.glyph && r.glyph.type === glyph);
    return r.map(x => { const d = x.data_source.data; const o = {};
                        for (const k of Object.keys(d)) o[k] = Array.from(d[k]); return o; });
  },
  screen(name, x, y) {
    const v = this.view(name);
    const c = v.canvas_view.el.getBoundingClientRect();
    return {x: c.left + v.frame.x_scale.compute(x), y: c.top + v.frame.y_scale.compute(y)};
  },
};
true
"""


class ExplorerServer:
    """``gaitopt explore --no-browser --port 0`` in a subprocess (cwd ``folder``)."""

    def __init__(self, folder: Path, *extra: str, timeout: float = 120.0) -> None:
        self.folder = folder
        self.out_path, self.err_path = folder / "explore.out", folder / "explore.err"
        self._out, self._err = open(self.out_path, "w"), open(self.err_path, "w")
        self.proc = subprocess.Popen(
            [sys.executable, "-m", "gaitopt.cli", "explore", "--no-browser", "--port", "0",
             *extra], cwd=folder, stdout=self._out, stderr=self._err,
            stdin=subprocess.DEVNULL, env=dict(os.environ))
        self.url = self._wait_url(timeout)

    def _wait_url(self, timeout: float) -> str:
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            m = re.search(r"serving (http://\S+)", self.out_path.read_text())
            if m:
                return m.group(1)
            if self.proc.poll() is not None:
                raise RuntimeError(f"gaitopt explore exited with {self.proc.returncode}: "
                                   + self.err_path.read_text()[-2000:])
            time.sleep(0.1)
        self.stop()
        raise RuntimeError(f"gaitopt explore printed no address within {timeout} s")

    def interrupt(self, timeout: float = 30.0) -> int:
        """Ctrl-C (SIGINT) and the exit status."""
        if self.proc.poll() is None:
            self.proc.send_signal(signal.SIGINT)
            try:
                self.proc.wait(timeout)
            except subprocess.TimeoutExpired:
                self.proc.kill()
                self.proc.wait()
        self._out.close()
        self._err.close()
        return self.proc.returncode

    def stop(self) -> None:
        """End the server however it is."""
        if self.proc.poll() is None:
            self.interrupt()
        for f in (self._out, self._err):
            if not f.closed:
                f.close()

    @property
    def stderr(self) -> str:
        """What the server wrote on stderr so far."""
        if not self._err.closed:
            self._err.flush()
        return self.err_path.read_text()


class ExplorerPage:
    """The explorer's page in a browser tab."""

    def __init__(self, browser: Browser, url: str, width: int = 1500,
                 height: int = 1100) -> None:
        self.tab: Tab = browser.open_tab(url, width, height)
        self.tab.wait_for("window.Bokeh && Bokeh.documents.length > 0 && "
                          "Bokeh.documents[0].get_model_by_name('readout') !== null", 60)
        self.tab.evaluate(HELPERS)
        self.wait(lambda: "vx" in self.readout_text(), 60)

    # --- reading --------------------------------------------------------------------------
    def js(self, expression: str, await_promise: bool = False) -> Any:
        """Evaluate JavaScript in the page (``__g`` is the helper object)."""
        return self.tab.evaluate(expression, await_promise)

    def value(self, name: str, prop: str = "value") -> Any:
        """A property of the named Bokeh model, as the browser has it."""
        return self.js(f"__g.model({name!r}).{prop}")

    def gait(self) -> str:
        """The readout's first line: the gait drawn (``Am 8°, Om -5°, ...``)."""
        return self.js("(() => { const e = __g.find('readout').shadowRoot.querySelector('#gait');"
                       " return e ? e.textContent : ''; })()") or ""

    def readout_text(self) -> str:
        """The readout as shown (text)."""
        return self.js("__g.find('readout', 'div').textContent") or ""

    def readout(self) -> dict[str, str]:
        """The readout's numbers as shown: vx, vy, speed, heading, floquet, and the state
        (ok, warning, violated) of each hardware row by its name."""
        return self.js("""(() => {
          const root = __g.find('readout').shadowRoot;
          const get = id => {
            const e = root.querySelector('#' + id); return e ? e.textContent : null; };
          const rows = {};
          for (const tr of root.querySelectorAll('tr[data-ok]'))
            rows[tr.cells[0].textContent] = tr.getAttribute('data-ok');
          return {vx: get('vx'), vy: get('vy'), speed: get('speed'), heading: get('heading'),
                  floquet: get('floquet'), rows, verdict: get('verdict')};
        })()""")

    def div(self, name: str) -> str:
        """The text shown by a named Div."""
        return self.js(f"__g.text({name!r})") or ""

    def wait(self, condition: Any, timeout: float = 30.0, interval: float = 0.05) -> Any:
        """Poll a Python condition until it is truthy; its value."""
        deadline = time.monotonic() + timeout
        while True:
            v = condition()
            if v:
                return v
            if time.monotonic() > deadline:
                raise TimeoutError(f"condition not met within {timeout} s")
            time.sleep(interval)

    def wait_idle(self, timeout: float = 120.0) -> None:
        """Wait until the page shows no work in progress."""
        self.wait(lambda: not self.div("busy").strip(), timeout)

    # --- input ----------------------------------------------------------------------------
    def drag_slider(self, name: str, value: float) -> float:
        """Drag the slider of field ``name`` to about ``value`` with the mouse; the value the
        slider then has (snapped to its step)."""
        m = f"slider_{name}"
        start, end = self.value(m, "start"), self.value(m, "end")
        handle = self.js(f"__g.rect({m!r}, '.noUi-handle')")
        track = self.js(f"__g.rect({m!r}, '.noUi-base')")
        x0, y0 = handle["x"] + handle["w"] / 2, handle["y"] + handle["h"] / 2
        x1 = track["x"] + track["w"] * (value - start) / (end - start)
        self.tab.drag(x0, y0, x1, y0, moves=10)
        return float(self.value(m))

    def type_into(self, name: str, text: str) -> None:
        """Click the named text input, replace its text and press Enter."""
        r = self.js(f"__g.rect({name!r}, 'input')")
        self.tab.click(r["x"] + r["w"] / 2, r["y"] + r["h"] / 2)
        self.js(f"__g.find({name!r}, 'input').select()")
        self.tab.key("Backspace")
        self.tab.type_text(text)
        self.tab.key("Enter")

    def click_button(self, name: str) -> None:
        """Click the named button."""
        r = self.js(f"__g.rect({name!r}, 'button')")
        self.tab.click(r["x"] + r["w"] / 2, r["y"] + r["h"] / 2)

    def click_plot(self, name: str, x: float, y: float) -> None:
        """Click a plot at data coordinates (x, y)."""
        p = self.js(f"__g.screen({name!r}, {x!r}, {y!r})")
        self.tab.click(p["x"], p["y"])

    def shot(self, path: Path) -> Path:
        """A screenshot of the page."""
        return self.tab.screenshot(path)
