"""Serving the explorer: a Bokeh server on a local port, BokehJS served by itself.

:func:`serve` binds the port (0: a free one), prints the page's address, opens it in the
browser unless asked not to and runs until Ctrl-C. It listens on the loopback address by
default; another address (``--host``) makes the page, and with it the optimiser and the
export button that writes files on this machine, reachable by whoever can reach that
address, so it warns. BokehJS and its styles are served by the server itself from the
installed bokeh package (Bokeh's ``server`` resources, forced here whatever
``BOKEH_RESOURCES`` says), so the page needs no network. Bokeh's and Tornado's log messages
are one line each on stderr, never a traceback.
"""

from __future__ import annotations

import ipaddress
import logging
import signal
import sys
import webbrowser
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any, TextIO

from gaitopt.core.errors import InputError
from gaitopt.core.robot import RobotParams

#: Bokeh's usual port.
DEFAULT_PORT = 5006
DEFAULT_HOST = "127.0.0.1"


def is_loopback(host: str) -> bool:
    """Whether ``host`` is a loopback address or ``localhost`` (this machine only)."""
    if host.lower() in ("localhost", "localhost."):
        return True
    try:
        return ipaddress.ip_address(host.strip("[]")).is_loopback
    except ValueError:
        return False


def exposure_warning(host: str) -> str | None:
    """The warning for serving on ``host``, or None for a loopback address."""
    if is_loopback(host):
        return None
    return (f"gaitopt explore: warning: serving on {host}, not the loopback address: anyone "
            "who can reach it can use the page, run the optimiser and write files on this "
            "machine through its export button (the default --host 127.0.0.1 is this "
            "machine only)")


def check_port(port: int) -> int:
    """``port`` if it is a TCP port number (0: a free one), else InputError."""
    if isinstance(port, bool) or not isinstance(port, int) or not 0 <= port <= 65535:
        raise InputError(f"--port = {port!r} must be an integer in 0..65535 (0: a free port)")
    return port


class OneLine(logging.Formatter):
    """A log record as one line, without its traceback."""

    def format(self, record: logging.LogRecord) -> str:  # noqa: D102
        text = " ".join(record.getMessage().split())
        return f"gaitopt explore: {record.name}: {record.levelname.lower()}: {text[:400]}"

    def formatException(self, ei: Any) -> str:  # noqa: N802, D102 - logging's name
        return ""


def quiet_logs(stream: TextIO | None = None) -> None:
    """Bokeh's, Tornado's and the explorer's log messages: warnings and errors, one line each."""
    handler = logging.StreamHandler(stream or sys.stderr)
    handler.setFormatter(OneLine())
    for name in ("bokeh", "tornado", "gaitopt.explore", "asyncio"):
        lg = logging.getLogger(name)
        lg.handlers[:] = [handler]
        lg.setLevel(logging.WARNING)
        lg.propagate = False


def page_url(host: str, port: int) -> str:
    """The address to open: the loopback address for a loopback or wildcard host."""
    shown = host
    if host in ("", "0.0.0.0", "::"):
        shown = DEFAULT_HOST
    elif ":" in host and not host.startswith("["):
        shown = f"[{host}]"
    return f"http://{shown}:{port}/"


@dataclass
class Running:
    """A started explorer server (see :func:`start`)."""

    url: str
    port: int
    server: Any
    worker: Any

    def stop(self) -> None:
        """Stop listening and end the worker process."""
        try:
            self.server.stop()
        finally:
            self.worker.close()


def start(robot: RobotParams, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
          io_loop: Any = None) -> Running:
    """Bind the port and set up the server (not yet running its loop).

    Raises
    ------
    InputError
        For a bad port, or an address and port that cannot be listened on (in use, no such
        address), naming ``--host``/``--port``.
    """
    from bokeh.application import Application
    from bokeh.application.handlers.function import FunctionHandler
    from bokeh.server.server import BaseServer
    from bokeh.server.tornado import BokehTornado
    from bokeh.server.util import bind_sockets
    from bokeh.settings import settings
    from tornado.httpserver import HTTPServer
    from tornado.ioloop import IOLoop

    from gaitopt.explore.fields import default_settings, fields_for
    from gaitopt.explore.gait_view import gait_view
    from gaitopt.explore.page import make_document
    from gaitopt.explore.tasks import Worker

    check_port(port)
    settings.resources.set_value("server")  # BokehJS from this server, never a CDN
    try:
        sockets, bound = bind_sockets(host, port)
    except OSError as exc:
        raise InputError(f"--host {host} --port {port}: cannot listen there: "
                         f"{exc.strerror or exc}") from None
    # The first gait before any browser connects: builds and loads the compiled model
    # functions in this (the server's) thread.
    gait_view(default_settings(fields_for(robot)), robot)
    origins = [f"{DEFAULT_HOST}:{bound}", f"localhost:{bound}", f"[::1]:{bound}"]
    if not is_loopback(host):
        origins.append(f"{host}:{bound}" if host not in ("", "0.0.0.0", "::") else f"*:{bound}")
    worker = Worker()
    try:
        app = Application(FunctionHandler(make_document(robot, worker)))
        tornado_app = BokehTornado({"/": app}, extra_websocket_origins=origins,
                                   absolute_url=page_url(host, bound).rstrip("/"))
        http = HTTPServer(tornado_app)
        http.add_sockets(sockets)
        loop = io_loop or IOLoop.current()
        server = BaseServer(loop, tornado_app, http)
        server.start()
    except BaseException:
        worker.close()
        for s in sockets:
            s.close()
        raise
    return Running(page_url(host, bound), bound, server, worker)


def serve(robot: RobotParams, host: str = DEFAULT_HOST, port: int = DEFAULT_PORT,
          open_browser: bool = True, out: Callable[[str], None] | None = None) -> int:
    """Serve the explorer until Ctrl-C (KeyboardInterrupt, after stopping) or SIGTERM (0).

    Parameters
    ----------
    robot : RobotParams
        The robot explored.
    host : str
        Address to listen on (default the loopback address; another one warns).
    port : int
        TCP port, 0 for a free one (the address printed says which).
    open_browser : bool
        Open the page in the default browser.
    out : callable, optional
        Where the address line goes (default: print to stdout, flushed).

    Returns
    -------
    int
        0 after SIGTERM; Ctrl-C raises KeyboardInterrupt once the server has stopped.
    """
    from tornado.ioloop import IOLoop

    say = out or (lambda text: print(text, flush=True))
    quiet_logs()
    warning = exposure_warning(host)
    if warning:
        print(warning, file=sys.stderr, flush=True)
    loop = IOLoop.current()
    running = start(robot, host, port, loop)
    try:
        say(f"gaitopt explore: serving {running.url} (robot {robot.name}; Ctrl-C stops it)")

        loop.asyncio_loop.add_signal_handler(signal.SIGTERM, loop.stop)  # type: ignore[attr-defined]
        if open_browser:
            loop.add_callback(lambda: _open(running.url))
        loop.start()
    finally:
        running.stop()
    say("gaitopt explore: stopped")
    return 0


def _open(url: str) -> None:
    try:
        opened = webbrowser.open(url)
    except Exception:  # noqa: BLE001 - no browser here: the address is printed anyway
        opened = False
    if not opened:
        print(f"gaitopt explore: no browser could be opened; open {url} yourself",
              file=sys.stderr, flush=True)


__all__ = ["DEFAULT_HOST", "DEFAULT_PORT", "Running", "check_port", "exposure_warning",
           "is_loopback", "page_url", "quiet_logs", "serve", "start"]
