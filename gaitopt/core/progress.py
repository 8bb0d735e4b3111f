"""A minimal progress bar: drawn on a terminal, silent when stderr is piped or redirected."""

from __future__ import annotations

import sys
import time


class Progress:
    """Progress bar on stderr, shown only when stderr is a terminal.

    Use as ``with Progress(n, "sweep") as bar: ... bar.update(k)``.

    Parameters
    ----------
    total : int
        Number of units of work.
    label : str
        Text shown beside the bar.
    enabled : bool, optional
        Force the bar on or off; default: on when stderr is a TTY.
    estimate_s : float, optional
        An estimate of the whole work's time, s, shown beside the bar (``est. 3.9 h``) from
        the start, before the measured rate gives an eta.
    """

    def __init__(self, total: int, label: str = "", enabled: bool | None = None,
                 estimate_s: float | None = None) -> None:
        self.total = max(int(total), 1)
        self.label = label
        self.estimate_s = estimate_s
        self.done = 0
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self._t0 = time.perf_counter()
        self._last = 0.0

    def update(self, n: int = 1, label: str | None = None) -> None:
        """Advance by ``n`` units (redraws at most 20 times a second)."""
        self.done = min(self.done + n, self.total)
        if label is not None:
            self.label = label
        now = time.perf_counter()
        if self.enabled and (now - self._last > 0.05 or self.done == self.total):
            self._last = now
            self._draw(now)

    def _draw(self, now: float) -> None:
        width = 28
        frac = self.done / self.total
        elapsed = now - self._t0
        eta = elapsed / frac - elapsed if frac > 0 else float("nan")
        bar = "#" * int(width * frac) + "." * (width - int(width * frac))
        est = f" (est. {duration(self.estimate_s)})" if self.estimate_s is not None else ""
        sys.stderr.write(f"\r[{bar}] {self.done}/{self.total} {self.label:<28.28} "
                         f"{elapsed:5.1f} s, eta {duration(eta) if frac > 0 else '?'}{est}")
        sys.stderr.flush()

    def close(self) -> None:
        """Clear the bar's line."""
        if self.enabled:
            sys.stderr.write("\r" + " " * 110 + "\r")
            sys.stderr.flush()

    def __enter__(self) -> Progress:
        if self.enabled and self.estimate_s is not None:
            self._draw(time.perf_counter())  # the estimate shows before the first update
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def duration(seconds: float) -> str:
    """A duration for people: ``"5.0 s"``, ``"12 min"``, ``"3.9 h"``, ``"2.1 days"``."""
    if not seconds == seconds:  # NaN
        return "?"
    if seconds < 90:
        return f"{seconds:.1f} s"
    if seconds < 5400:
        return f"{seconds / 60:.0f} min"
    if seconds < 2 * 86400:
        return f"{seconds / 3600:.1f} h"
    return f"{seconds / 86400:.1f} days"


def terminal_progress(done: int, total: int, text: str) -> None:
    """Callback form ``progress(done, total, text)`` of a one-line bar on a terminal's stderr."""
    if not sys.stderr.isatty():
        return
    width = 24
    filled = int(width * done / max(total, 1))
    sys.stderr.write(f"\r[{'#' * filled}{'.' * (width - filled)}] {text:<40}")
    if done >= total:
        sys.stderr.write("\r" + " " * (width + 44) + "\r")
    sys.stderr.flush()
