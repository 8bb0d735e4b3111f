"""Benchmark: ``gaitopt explore``, the time from a slider move to the redrawn page.

Run:  python3 bench/bench_explore.py [--moves 80] [--warmup 5]

Needs Debian's chromium and the test extra (bokeh, websocket-client). It starts
``gaitopt explore --no-browser --port 0`` (tests/explore_driver.py), opens the page in
headless Chromium (tests/cdp_browser.py, the project's CDP client; 1500 x 1100 px, software
rendering as --disable-gpu gives), waits until the page is idle (the optimiser built, the
velocity cloud loaded), then moves the Am slider ``--moves`` times between values of
2..12 deg (a new gait each time, so nothing is cached) the way the slider widget does when it
is dragged: the browser sets the slider model's ``value``, which BokehJS sends to the server.
For each move it records, with the page's clock (performance.now):

* **applied**: the new gait's frame has reached the browser and been put into the plots'
  sources and the readout (set last; its first line shows the new Am): the server has
  simulated the gait, run the hardware check, the Floquet multipliers and the motor
  profiles, and sent them;
* **painted**: the second animation frame after that has started, so the frame that drew
  the new picture has been painted (an upper bound: it includes up to one frame interval of
  waiting, 16.7 ms at 60 Hz).

The target (issue 22) is a redraw within 150 ms. The machine is shared, and other work on
its two cores stretches these wall-clock times, so the run also counts the CPU time the
redraws cost, which the load does not change much: the server process's (user + system,
from /proc) and the page's main thread's (CDP ``Performance.getMetrics``: ``TaskDuration``
and its script, layout and style parts), per move. Their sum plus the waiting for a frame is
what a move takes on an otherwise idle machine. In the same run it times, in this process,
:func:`gaitopt.explore.gait_view.gait_view` alone (the server's computation) for the same
gaits. Medians and percentiles are printed, with the load average before and after. Never
used as a test assertion.
"""

from __future__ import annotations

import argparse
import os
import platform
import random
import statistics
import sys
import tempfile
import time
from dataclasses import replace
from pathlib import Path

from machine import cpu_name  # bench/machine.py (the script's own folder)

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from cdp_browser import Browser, find_chromium  # noqa: E402
from explore_driver import ExplorerPage, ExplorerServer  # noqa: E402

#: One move: set the slider, wait for the frame (the readout shows the gait), then two frames.
MOVE = """(async (v, want) => {
  const s = __g.model('slider_Am'), readout = __g.model('readout');
  const frame = () => new Promise(r => requestAnimationFrame(r));
  await frame();
  const t0 = performance.now();
  let applied = null;
  await new Promise(done => {
    readout.property('text').change.connect(() => {
      if (applied === null && readout.text.includes(want)) { applied = performance.now(); done(); }
    });
    s.value = v;
  });
  await frame(); await frame();
  return [applied - t0, performance.now() - t0];
})"""




def cpu_seconds(pid: int) -> float:
    """User + system CPU time of a process so far, s (from /proc/PID/stat)."""
    fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    return (int(fields[11]) + int(fields[12])) / os.sysconf("SC_CLK_TCK")


def tree_cpu_seconds(root: int) -> float:
    """CPU time of a process and all its descendants so far, s (the browser's renderer, GPU
    and utility processes with it)."""
    children: dict[int, list[int]] = {}
    for stat in Path("/proc").glob("[0-9]*/stat"):
        try:
            fields = stat.read_text().rsplit(")", 1)[1].split()
        except OSError:
            continue
        children.setdefault(int(fields[1]), []).append(int(stat.parent.name))
    total, todo = 0.0, [root]
    while todo:
        pid = todo.pop()
        try:
            total += cpu_seconds(pid)
        except OSError:
            continue
        todo += children.get(pid, [])
    return total


def page_metrics(tab) -> dict[str, float]:
    """The page's main-thread times so far, s (CDP Performance.getMetrics)."""
    got = tab.send("Performance.getMetrics")["metrics"]
    return {m["name"]: m["value"] for m in got}


def pct(values: list[float], q: float) -> float:
    """The q-th percentile (0..100), nearest rank."""
    s = sorted(values)
    return s[min(len(s) - 1, max(0, round(q / 100 * (len(s) - 1))))]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--moves", type=int, default=80, help="slider moves measured")
    ap.add_argument("--warmup", type=int, default=5, help="moves before measuring")
    args = ap.parse_args()
    exe = find_chromium()
    if exe is None:
        print("bench_explore: chromium is not installed (apt-get install chromium)",
              file=sys.stderr)
        return 2
    values = [round(2 + 0.1 * k, 1) for k in range(101)]  # 2..12 deg, step 0.1
    random.Random(22).shuffle(values)
    load0 = os.getloadavg()
    with tempfile.TemporaryDirectory(prefix="bench-explore-") as tmp:
        server = ExplorerServer(Path(tmp))
        try:
            with Browser(exe) as browser:
                page = ExplorerPage(browser, server.url)
                page.wait_idle()
                page.tab.send("Performance.enable")
                applied, painted = [], []
                last = None
                for i in range(args.warmup + args.moves):
                    v = values[i % len(values)]
                    if v == last:
                        v = round(v + 0.1, 1)
                    last = v
                    if i == args.warmup:
                        cpu0, m0 = cpu_seconds(server.proc.pid), page_metrics(page.tab)
                        b0 = tree_cpu_seconds(browser.pid)
                    a, p = page.js(f"{MOVE}({v!r}, 'Am {v:g}°,')", True)
                    if i >= args.warmup:
                        applied.append(a)
                        painted.append(p)
                cpu1, m1 = cpu_seconds(server.proc.pid), page_metrics(page.tab)
                b1 = tree_cpu_seconds(browser.pid)
                errors = page.tab.errors()
        finally:
            code = server.interrupt()
        stderr = server.stderr
    load1 = os.getloadavg()

    from gaitopt.core.robot import load_robot
    from gaitopt.explore.fields import default_settings, fields_for
    from gaitopt.explore.gait_view import gait_view

    robot = load_robot()
    base = default_settings(fields_for(robot))
    gait_view(base, robot)
    server_ms = []
    for v in values[:40]:
        t0 = time.perf_counter()
        gait_view(replace(base, Am=v), robot)
        server_ms.append(1e3 * (time.perf_counter() - t0))

    print(f"CPU: {cpu_name()}, {os.cpu_count()} cores; Python {platform.python_version()}; "
          f"load average {load0[0]:.2f} before, {load1[0]:.2f} after")
    print(f"{args.moves} moves of the Am slider (2..12 deg), after {args.warmup} warm-up moves")
    for name, xs in (("applied (frame in the plots)", applied),
                     ("painted (second frame after)", painted),
                     ("gait_view alone, this process", server_ms)):
        print(f"  {name:32s} median {statistics.median(xs):6.1f} ms, p10 {pct(xs, 10):6.1f}, "
              f"p90 {pct(xs, 90):6.1f}, max {max(xs):6.1f}")
    within = sum(p <= 150 for p in painted)
    print(f"  painted within 150 ms: {within} of {len(painted)}")
    n = len(painted)
    per = {k: 1e3 * (m1[k] - m0[k]) / n for k in ("TaskDuration", "ScriptDuration",
                                                 "LayoutDuration", "RecalcStyleDuration")}
    print(f"  CPU per move: server process {1e3 * (cpu1 - cpu0) / n:.1f} ms, Chromium (all its "
          f"processes) {1e3 * (b1 - b0) / n:.1f} ms; the page's main-thread tasks took "
          f"{per['TaskDuration']:.1f} ms (script {per['ScriptDuration']:.1f}, layout "
          f"{per['LayoutDuration']:.1f}, style {per['RecalcStyleDuration']:.1f}; wall time)")
    print(f"server exit status after Ctrl-C: {code}; console errors: {len(errors)}; "
          f"server stderr: {stderr.strip()[:300] or '(empty)'}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
