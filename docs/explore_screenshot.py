"""Make the explorer's screenshot for the documentation (docs/images/explore.png).

Run from the repository root (needs Debian's chromium and the test extra):

    python3 docs/explore_screenshot.py [--out docs/images/explore.png]

It starts ``gaitopt explore --no-browser --port 0`` in a temporary folder, opens the page in
headless Chromium at 1500 x 1100 px (tests/explore_driver.py, the project's CDP client),
clicks the velocity (+0.10, +0.25) m/s on the cloud, waits for the optimiser's gait to be
drawn and saves the page. The PNG is kept in git (the site build does not start a server).
"""

from __future__ import annotations

import argparse
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parent.parent
sys.path.insert(0, str(ROOT / "tests"))

from cdp_browser import Browser, find_chromium  # noqa: E402
from explore_driver import ExplorerPage, ExplorerServer  # noqa: E402


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", default=str(ROOT / "docs" / "images" / "explore.png"))
    args = ap.parse_args()
    exe = find_chromium()
    if exe is None:
        print("explore_screenshot: chromium is not installed", file=sys.stderr)
        return 2
    with tempfile.TemporaryDirectory(prefix="explore-shot-") as tmp:
        server = ExplorerServer(Path(tmp))
        try:
            with Browser(exe) as browser:
                page = ExplorerPage(browser, server.url, 1500, 1100)
                page.wait_idle()
                page.click_plot("cloud", 0.10, 0.25)
                page.wait(lambda: "velocity (" in page.div("status"), 120)
                page.wait_idle()
                page.wait(lambda: f"tp {page.value('slider_tp'):g} s" in page.gait(), 30)
                page.tab.click(5, 1090)  # move the focus off the cloud (no focus outline)
                out = page.shot(Path(args.out))
        finally:
            server.interrupt()
    print(f"wrote {out}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
