"""A small headless-Chromium driver over the Chrome DevTools Protocol (CDP), for the docs check.

It starts Debian's ``chromium`` with a fresh profile and a DevTools port chosen by the browser
(read back from the profile's ``DevToolsActivePort`` file), talks to it over a WebSocket on
the loopback address, and opens pages in it. :meth:`Browser.check_page` loads a page and reports
what a reader would see go wrong: images that did not load (``naturalWidth == 0``), console
errors, uncaught exceptions and failed resource loads; it also saves a screenshot.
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
