"""A small headless-Chromium driver over the Chrome DevTools Protocol (CDP), for the docs check.

It starts Debian's ``chromium`` with a fresh profile and a DevTools port chosen by the browser
(read back from the profile's ``DevToolsActivePort`` file), talks to it over a WebSocket on
the loopback address, and opens pages in it. :meth:`Browser.check_page` loads a page and reports
what a reader would see go wrong: images that did not load (``naturalWidth == 0``), console
errors, uncaught exceptions and failed resource loads; it also saves a screenshot.
:meth:`Browser.open_tab` opens a page to interact with (:class:`Tab`: evaluate JavaScript,
mouse and keyboard input as a user gives it, screenshots, the requests the page made).
"""

from __future__ import annotations

import base64
import json
import shutil
import subprocess
import tempfile
import time
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import websocket

#: Flags that work for a root user in a container without a display or a network.
CHROMIUM_FLAGS = ("--headless", "--no-sandbox", "--disable-gpu", "--disable-quic",
                  "--no-first-run", "--disable-background-networking",
                  "--disable-component-update", "--disable-sync", "--hide-scrollbars",
                  "--remote-debugging-port=0", "--remote-debugging-address=127.0.0.1")

#: JavaScript run in the page after its load event: make lazy images load, wait for every
#: image to finish (loaded or failed, at most 20 s) and for MathJax's typesetting, then
#: describe the images and the typeset formulas.
_INSPECT = """
(async () => {
  const imgs = [...document.images];
  imgs.forEach(img => { img.loading = "eager"; });
  const settle = img => img.complete ? Promise.resolve() : new Promise(done => {
      img.addEventListener("load", done); img.addEventListener("error", done); });
  const timeout = new Promise(done => setTimeout(done, 20000));
  await Promise.race([Promise.all(imgs.map(settle)), timeout]);
  if (window.MathJax && MathJax.startup && MathJax.startup.promise) {
    await Promise.race([MathJax.startup.promise, timeout]);
  }
  return {
    images: imgs.map(img => ({src: img.currentSrc || img.src, complete: img.complete,
                              naturalWidth: img.naturalWidth})),
    formulas: document.querySelectorAll("mjx-container").length,
    mathjaxErrors: [...document.querySelectorAll("mjx-merror")].map(
        e => e.getAttribute("data-mjx-error") || e.textContent),
    title: document.title,
  };
})()
"""


def find_chromium() -> str | None:
    """Path of the Chromium executable (Debian's ``chromium``), or None."""
    for name in ("chromium", "chromium-browser"):
        path = shutil.which(name)
        if path:
            return path
    return None


@dataclass
class PageReport:
    """What loading one page showed."""

    url: str
    title: str = ""
    images: list[dict[str, Any]] = field(default_factory=list)
    formulas: int = 0
    mathjax_errors: list[str] = field(default_factory=list)
    console_errors: list[str] = field(default_factory=list)
    screenshot: Path | None = None

    @property
    def broken_images(self) -> list[str]:
        """Sources of the images that did not load (naturalWidth 0 or never completed)."""
        return [i["src"] for i in self.images if not (i["complete"] and i["naturalWidth"] > 0)]


class Browser:
    """One headless Chromium process and a CDP connection to it; use as a context manager."""

    def __init__(self, executable: str, timeout: float = 60.0) -> None:
        self.timeout = timeout
        self._profile = Path(tempfile.mkdtemp(prefix="gaitopt-chromium-"))
        self._proc = subprocess.Popen(
            [executable, *CHROMIUM_FLAGS, f"--user-data-dir={self._profile}", "about:blank"],
            stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        self._next_id = 0
        self._events: list[dict[str, Any]] = []
        try:
            self._ws = websocket.create_connection(self._browser_url(), timeout=timeout,
                                                   suppress_origin=True)
        except BaseException:
            self.close()
            raise

    @property
    def pid(self) -> int:
        """The browser's process id."""
        return self._proc.pid

    def _browser_url(self) -> str:
        port_file = self._profile / "DevToolsActivePort"
        deadline = time.monotonic() + self.timeout
        while time.monotonic() < deadline:
            if self._proc.poll() is not None:
                raise RuntimeError(f"chromium exited with status {self._proc.returncode}")
            lines = port_file.read_text().split("\n") if port_file.exists() else []
            if len(lines) >= 2 and lines[1]:
                return f"ws://127.0.0.1:{lines[0]}{lines[1]}"
            time.sleep(0.1)
        raise RuntimeError(f"chromium wrote no DevToolsActivePort within {self.timeout} s")

    def close(self) -> None:
        """Stop the browser and remove its profile."""
        ws = getattr(self, "_ws", None)
        if ws is not None:
            ws.close()
        if self._proc.poll() is None:
            self._proc.terminate()
            try:
                self._proc.wait(10)
            except subprocess.TimeoutExpired:
                self._proc.kill()
                self._proc.wait()
        shutil.rmtree(self._profile, ignore_errors=True)

    def __enter__(self) -> Browser:
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()

    # --- the protocol ----------------------------------------------------------------------
    def send(self, method: str, params: dict[str, Any] | None = None,
             session: str | None = None) -> dict[str, Any]:
        """Send one CDP command and return its result; events that arrive meanwhile are kept."""
        self._next_id += 1
        msg: dict[str, Any] = {"id": self._next_id, "method": method, "params": params or {}}
        if session:
            msg["sessionId"] = session
        self._ws.send(json.dumps(msg))
        while True:
            reply = json.loads(self._ws.recv())
            if reply.get("id") == self._next_id:
                if "error" in reply:
                    raise RuntimeError(f"CDP {method}: {reply['error']}")
                return reply.get("result", {})
            self._events.append(reply)

    def wait_event(self, method: str, session: str, timeout: float) -> dict[str, Any]:
        """Wait for the event ``method`` of ``session`` (kept events first)."""
        deadline = time.monotonic() + timeout
        while True:
            for ev in self._events:
                if ev.get("method") == method and ev.get("sessionId") == session:
                    return ev
            left = deadline - time.monotonic()
            if left <= 0:
                raise TimeoutError(f"no {method} within {timeout} s")
            self._ws.settimeout(left)
            try:
                self._events.append(json.loads(self._ws.recv()))
            finally:
                self._ws.settimeout(self.timeout)

    def _errors(self, session: str) -> list[str]:
        """Console errors, uncaught exceptions and failed loads recorded for ``session``."""
        out = []
        for ev in self._events:
            if ev.get("sessionId") != session:
                continue
            method, p = ev.get("method"), ev.get("params", {})
            if method == "Runtime.consoleAPICalled" and p.get("type") in ("error", "assert"):
                out.append("console.error: " + " ".join(
                    str(a.get("value", a.get("description", ""))) for a in p.get("args", [])))
            elif method == "Runtime.exceptionThrown":
                d = p.get("exceptionDetails", {})
                what = d.get("exception", {}).get("description", d.get("text", ""))
                out.append("exception: " + what)
            elif method == "Log.entryAdded" and p.get("entry", {}).get("level") == "error":
                e = p["entry"]
                out.append(f"log ({e.get('source')}): {e.get('text')} {e.get('url', '')}".strip())
        return out

    # --- a page ----------------------------------------------------------------------------
    def check_page(self, url: str, screenshot: Path | None = None, width: int = 1280,
                   height: int = 900) -> PageReport:
        """Open ``url`` in a new tab, wait for it to load and settle, and report on it."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget",
                            {"targetId": target, "flatten": True})["sessionId"]
        try:
            for domain in ("Page", "Runtime", "Log"):
                self.send(f"{domain}.enable", session=session)
            self.send("Emulation.setDeviceMetricsOverride", {"width": width, "height": height,
                      "deviceScaleFactor": 1, "mobile": False}, session=session)
            self.send("Page.navigate", {"url": url}, session=session)
            self.wait_event("Page.loadEventFired", session, self.timeout)
            found = self.send("Runtime.evaluate", {"expression": _INSPECT, "awaitPromise": True,
                                                   "returnByValue": True}, session=session)
            if "exceptionDetails" in found:
                raise RuntimeError(f"page inspection failed: {found['exceptionDetails']}")
            value = found["result"]["value"]
            report = PageReport(url=url, title=value["title"], images=value["images"],
                                formulas=value["formulas"],
                                mathjax_errors=value["mathjaxErrors"])
            if screenshot is not None:
                shot = self.send("Page.captureScreenshot", {"format": "png"}, session=session)
                screenshot.parent.mkdir(parents=True, exist_ok=True)
                screenshot.write_bytes(base64.b64decode(shot["data"]))
                report.screenshot = screenshot
            self.send("Runtime.evaluate", {"expression": "1"}, session=session)  # flush events
            report.console_errors = self._errors(session)
            return report
        finally:
            self.send("Target.closeTarget", {"targetId": target})

    # --- a page to interact with -----------------------------------------------------------
    def open_tab(self, url: str, width: int = 1280, height: int = 900) -> Tab:
        """Open ``url`` in a new page of ``width`` x ``height`` px, wait for its load event."""
        target = self.send("Target.createTarget", {"url": "about:blank"})["targetId"]
        session = self.send("Target.attachToTarget", {"targetId": target,
                                                      "flatten": True})["sessionId"]
        for domain in ("Page", "Runtime", "Log", "Network"):
            self.send(f"{domain}.enable", session=session)
        self.send("Emulation.setDeviceMetricsOverride", {"width": width, "height": height,
                  "deviceScaleFactor": 1, "mobile": False}, session=session)
        self.send("Page.navigate", {"url": url}, session=session)
        self.wait_event("Page.loadEventFired", session, self.timeout)
        return Tab(self, target, session)

    def events_of(self, session: str) -> list[dict[str, Any]]:
        """The events kept for one page session."""
        return [ev for ev in self._events if ev.get("sessionId") == session]

    def errors_of(self, session: str) -> list[str]:
        """Console errors, uncaught exceptions and failed loads of one page session."""
        return self._errors(session)


class Tab:
    """One open page of a :class:`Browser`, driven as a user drives it (see
    :meth:`Browser.open_tab`): real mouse and keyboard events through CDP's ``Input`` domain,
    JavaScript evaluated in the page, screenshots; every request the page makes is kept."""

    def __init__(self, browser: Browser, target: str, session: str) -> None:
        self.browser, self.target, self.session = browser, target, session

    def send(self, method: str, params: dict[str, Any] | None = None) -> dict[str, Any]:
        """One CDP command in this page's session."""
        return self.browser.send(method, params, session=self.session)

    def evaluate(self, expression: str, await_promise: bool = False) -> Any:
        """The value of a JavaScript expression in the page (JSON-like)."""
        found = self.send("Runtime.evaluate", {"expression": expression, "returnByValue": True,
                                               "awaitPromise": await_promise})
        if "exceptionDetails" in found:
            d = found["exceptionDetails"]
            raise RuntimeError("page JavaScript failed: "
                               + d.get("exception", {}).get("description", d.get("text", "")))
        return found["result"].get("value")

    def wait_for(self, expression: str, timeout: float = 30.0, interval: float = 0.05) -> Any:
        """Poll a JavaScript expression until it is truthy; its value (TimeoutError if never)."""
        deadline = time.monotonic() + timeout
        while True:
            value = self.evaluate(expression)
            if value:
                return value
            if time.monotonic() > deadline:
                raise TimeoutError(f"{expression[:120]!r} not true within {timeout} s")
            time.sleep(interval)

    def mouse(self, kind: str, x: float, y: float, buttons: int = 1) -> None:
        """One mouse event (``mousePressed``, ``mouseMoved``, ``mouseReleased``) at (x, y) px."""
        self.send("Input.dispatchMouseEvent", {"type": kind, "x": x, "y": y, "button": "left",
                                               "buttons": buttons, "clickCount": 1})

    def click(self, x: float, y: float) -> None:
        """A left click at (x, y) px of the viewport."""
        self.mouse("mouseMoved", x, y, buttons=0)
        self.mouse("mousePressed", x, y)
        self.mouse("mouseReleased", x, y, buttons=0)

    def drag(self, x0: float, y0: float, x1: float, y1: float, moves: int = 8) -> None:
        """Press at (x0, y0), move in ``moves`` steps to (x1, y1), release (px)."""
        self.mouse("mouseMoved", x0, y0, buttons=0)
        self.mouse("mousePressed", x0, y0)
        for k in range(1, moves + 1):
            self.mouse("mouseMoved", x0 + (x1 - x0) * k / moves, y0 + (y1 - y0) * k / moves)
        self.mouse("mouseReleased", x1, y1, buttons=0)

    def type_text(self, text: str) -> None:
        """Type text into the focused element."""
        self.send("Input.insertText", {"text": text})

    def key(self, key: str) -> None:
        """Press and release one named key (``"Enter"``, ``"Tab"``, ``"Backspace"``...)."""
        codes = {"Enter": 13, "Tab": 9, "Backspace": 8, "Escape": 27, "ArrowLeft": 37,
                 "ArrowRight": 39}
        params: dict[str, Any] = {"key": key, "code": key,
                                  "windowsVirtualKeyCode": codes.get(key, 0)}
        if key == "Enter":
            params["text"] = "\r"
        self.send("Input.dispatchKeyEvent", {"type": "keyDown", **params})
        self.send("Input.dispatchKeyEvent", {"type": "keyUp", **params})

    def screenshot(self, path: Path, clip: dict[str, float] | None = None) -> Path:
        """Save a PNG of the viewport, or of ``clip`` (``x``, ``y``, ``width``, ``height`` px)."""
        params: dict[str, Any] = {"format": "png"}
        if clip is not None:
            params["clip"] = {**clip, "scale": 1}
        shot = self.send("Page.captureScreenshot", params)
        path.parent.mkdir(parents=True, exist_ok=True)
        path.write_bytes(base64.b64decode(shot["data"]))
        return path

    def requests(self) -> list[str]:
        """URLs of every request the page has made (documents, scripts, styles, WebSockets)."""
        self.evaluate("1")  # collect the events that arrived meanwhile
        out = []
        for ev in self.browser.events_of(self.session):
            p = ev.get("params", {})
            if ev.get("method") == "Network.requestWillBeSent":
                out.append(p.get("request", {}).get("url", ""))
            elif ev.get("method") == "Network.webSocketCreated":
                out.append(p.get("url", ""))
        return out

    def errors(self) -> list[str]:
        """Console errors, uncaught exceptions and failed loads so far."""
        self.evaluate("1")
        return self.browser.errors_of(self.session)

    def close(self) -> None:
        """Close the page."""
        self.browser.send("Target.closeTarget", {"targetId": self.target})
