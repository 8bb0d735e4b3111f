"""The built documentation site, opened in a real browser (headless Chromium over CDP).

The site is built by ``bash docs/build.sh`` into docs/_build/html; CI builds it after the test
suite and then runs this file. On a fresh clone without a build the page checks are skipped
(the reason says how to build). Each page is opened from the file system as a reader opens
the built site; the check fails on an image that did not load (naturalWidth 0), on any console
error, uncaught exception or failed resource load, and, on the model page, on formulas that
MathJax (served from the site itself) did not typeset. A screenshot of each page is saved in
docs/_build/screenshots/ (the build's own folder, not the source tree).

Set GAITOPT_REQUIRE_DOCS_CHECK=1 (as .ci/run does) to make a missing build, browser or
websocket-client a failure instead of a skip.
"""

from __future__ import annotations

import importlib.util
import os
import re
from html import unescape
from html.parser import HTMLParser
from pathlib import Path
from typing import NoReturn
from urllib.parse import unquote, urlsplit

import pytest

ROOT = Path(__file__).resolve().parent.parent
SITE = ROOT / "docs" / "_build" / "html"
SHOTS = ROOT / "docs" / "_build" / "screenshots"
REQUIRED = os.environ.get("GAITOPT_REQUIRE_DOCS_CHECK", "") == "1"

#: Pages opened, with the least number of images and formulas each must show.
PAGES = {
    "index.html": {"images": 1, "formulas": 1},
    "notebooks/01_model_and_simulation.html": {"images": 3, "formulas": 1},
    "figures.html": {"images": 6, "formulas": 1},
    "model.html": {"images": 0, "formulas": 20},
    "explore.html": {"images": 1, "formulas": 0},
}


def _unavailable(reason: str) -> NoReturn:
    if REQUIRED:
        pytest.fail(f"{reason} (GAITOPT_REQUIRE_DOCS_CHECK=1)")
    pytest.skip(reason)


@pytest.fixture(scope="module")
def browser():
    """One headless Chromium for the module."""
    if importlib.util.find_spec("websocket") is None:
        _unavailable("websocket-client is not installed (python3 -m pip install '.[docs]')")
    from cdp_browser import Browser, find_chromium

    exe = find_chromium()
    if exe is None:
        _unavailable("chromium is not installed (bash docs/build.sh installs Debian's)")
    with Browser(exe) as b:
        yield b


@pytest.fixture
def site() -> Path:
    """The built site's folder."""
    if not (SITE / "index.html").is_file():
        _unavailable("the documentation site is not built: run `bash docs/build.sh`")
    return SITE


@pytest.mark.parametrize("page", PAGES)
def test_page_renders_in_chromium(page, site, browser):
    """Every image loads, the console shows no error, the formulas are typeset."""
    path = site / page
    assert path.is_file(), f"{page} is missing from the built site"
    shot = SHOTS / (page.replace("/", "_").removesuffix(".html") + ".png")
    report = browser.check_page(path.as_uri(), screenshot=shot)
    assert not report.console_errors, f"{page}: {report.console_errors}"
    assert not report.broken_images, f"{page}: images that did not load: {report.broken_images}"
    assert len(report.images) >= PAGES[page]["images"], \
        f"{page}: {len(report.images)} images, expected at least {PAGES[page]['images']}"
    assert report.formulas >= PAGES[page]["formulas"], \
        f"{page}: {report.formulas} typeset formulas, expected at least {PAGES[page]['formulas']}"
    assert not report.mathjax_errors, f"{page}: MathJax errors {report.mathjax_errors}"
    assert shot.stat().st_size > 10_000, f"{page}: screenshot {shot} looks empty"


def test_checker_sees_a_broken_image_and_a_console_error(tmp_path, browser):
    """The check itself can fail: a page with a missing image and a console error."""
    (tmp_path / "ok.svg").write_text('<svg xmlns="http://www.w3.org/2000/svg" width="40" '
                                     'height="20"><rect width="40" height="20"/></svg>')
    page = tmp_path / "broken.html"
    page.write_text('<!doctype html><title>broken</title><img src="ok.svg">'
                    '<img src="missing.png"><script>console.error("boom")</script>')
    report = browser.check_page(page.as_uri())
    assert report.broken_images == [(tmp_path / "missing.png").as_uri()]
    assert [i["naturalWidth"] for i in report.images] == [40, 0]
    assert any("boom" in e for e in report.console_errors), report.console_errors


#: Attributes that name another file of the site: a link, an image, a script, a stylesheet.
LINK_ATTRS = {"href", "src", "srcset", "data", "poster"}


class _Links(HTMLParser):
    """The href/src/... values of one HTML page."""

    def __init__(self) -> None:
        super().__init__()
        self.refs: list[str] = []

    def handle_starttag(self, tag: str, attrs: list[tuple[str, str | None]]) -> None:
        for name, value in attrs:
            if name in LINK_ATTRS and value:
                if name == "srcset":  # "a.png 1x, b.png 2x"
                    self.refs += [c.split()[0] for c in value.split(",") if c.strip()]
                else:
                    self.refs.append(value)


def broken_local_links(site: Path) -> list[tuple[str, str]]:
    """(page, reference) of every link or image in the site's HTML pages that names a local
    file which does not exist. External URLs (with a scheme or //host), mailto:, data: and
    same-page #anchors are not local files."""
    broken = []
    for page in sorted(site.rglob("*.html")):
        parser = _Links()
        parser.feed(page.read_text(encoding="utf-8", errors="replace"))
        for ref in parser.refs:
            parts = urlsplit(ref)
            if parts.scheme or parts.netloc or not parts.path:
                continue  # http(s):, mailto:, data:, javascript:, //host, #anchor, ?query
            target = (page.parent / unquote(parts.path)).resolve()
            if parts.path.endswith("/"):
                target = target / "index.html"
            if not target.exists():
                broken.append((str(page.relative_to(site)), ref))
    return broken


def test_no_broken_local_link_or_image(site):
    """Every link, image, script and stylesheet of every page names a file of the site."""
    broken = broken_local_links(site)
    assert not broken, f"{len(broken)} broken local links: {broken[:20]}"


def test_link_check_sees_broken_links_and_images(tmp_path):
    """The check itself can fail: a missing page, a missing image, a folder without index."""
    (tmp_path / "sub").mkdir()
    (tmp_path / "ok.png").write_bytes(b"\x89PNG")
    (tmp_path / "sub" / "page.html").write_text(
        '<a href="../index.html#top">up</a><img src="../ok.png"><img src="../gone.png">'
        '<a href="https://example.org/x.html">ext</a><a href="#here">anchor</a>'
        '<a href="missing.html?x=1#y">m</a><a href="nofolder/">f</a>'
        '<img srcset="../ok.png 1x, ../gone2x.png 2x"><a href="mailto:a@b">mail</a>')
    (tmp_path / "index.html").write_text('<link rel="stylesheet" href="_static/s.css">')
    assert sorted(broken_local_links(tmp_path)) == [
        ("index.html", "_static/s.css"), ("sub/page.html", "../gone.png"),
        ("sub/page.html", "../gone2x.png"), ("sub/page.html", "missing.html?x=1#y"),
        ("sub/page.html", "nofolder/")]


SMART_QUOTES = str.maketrans({"\u2018": "'", "\u2019": "'", "\u201c": '"', "\u201d": '"',
                              "\u2013": "--", "\u2014": "---"})


def _text(html: str) -> str:
    """The visible text of an HTML fragment, whitespace collapsed, Sphinx's smart quotes plain."""
    text = unescape(re.sub(r"<[^>]+>", " ", html)).translate(SMART_QUOTES)
    return " ".join(text.split())


def _sections(html: str) -> dict[str, str]:
    """The text of each <section id=...> of a page (an outer section includes its inner ones)."""
    return {k: _text(v) for k, v in _section_html(html).items()}


def _section_html(html: str) -> dict[str, str]:
    """The HTML of each <section id=...> of a page."""
    out = {}
    for m in re.finditer(r'<section id="([^"]+)">', html):
        depth, pos = 1, m.end()
        for tag in re.finditer(r"<(/?)section\b", html[m.end():]):
            depth += -1 if tag.group(1) else 1
            if depth == 0:
                pos = m.end() + tag.start()
                break
        out[m.group(1)] = html[m.end():pos]
    return out


def test_cli_reference_lists_every_command_option_and_exit_status(site):
    """The CLI page has, per command, every option with its help and default, and the statuses."""
    import argparse

    from gaitopt.cli import build_parser
    from gaitopt.cli.options import EXIT_CODES

    html = (site / "cli.html").read_text(encoding="utf-8")
    sections = _sections(html)
    codes = sections["exit-status"]
    for code, meaning in EXIT_CODES.items():
        assert f"{code} {meaning}" in codes, f"exit status {code} missing from the CLI page"
    rows = {}  # command -> first word of the option cell -> the row's cells
    for ident, chunk in _section_html(html).items():
        cells = [[_text(c) for c in re.findall(r"<td\b.*?</td>", tr, re.S)]
                 for tr in re.findall(r"<tr\b.*?</tr>", chunk, re.S)]
        rows[ident.removeprefix("gaitopt-")] = {c[0].split(",")[0].split()[0]: c
                                                for c in cells if len(c) == 3 and c[0]}
    sub = next(a for a in build_parser()._actions if isinstance(a, argparse._SubParsersAction))
    assert len(sub.choices) >= 7
    for name, parser in sub.choices.items():
        text = sections.get(f"gaitopt-{name}")
        assert text is not None, f"no section for `gaitopt {name}` on the CLI page"
        for action in parser._actions:
            for opt in action.option_strings or [action.metavar or action.dest]:
                assert opt in text, f"gaitopt {name}: {opt} missing from the CLI page"
            if action.help:
                assert " ".join(action.help.split())[:60] in text, \
                    f"gaitopt {name} {action.option_strings}: help text missing"
            default = action.default
            if isinstance(default, (int, float, str)) and not isinstance(default, bool) \
                    and default != argparse.SUPPRESS:
                shown = f"{default:g}" if isinstance(default, float) else str(default)
                row = rows[name].get(action.option_strings[0] if action.option_strings else opt)
                assert row is not None and row[-1] == shown, \
                    f"gaitopt {name} {opt}: default {shown} not in its row {row}"


def test_every_notebook_is_rendered_with_outputs(site):
    """Each notebooks/*.ipynb has a page on the site, showing the outputs of its executed cells."""
    notebooks = sorted((ROOT / "notebooks").glob("*.ipynb"))
    assert notebooks
    for nb in notebooks:
        page = site / "notebooks" / f"{nb.stem}.html"
        assert page.is_file(), f"{nb.name} has no page on the site"
        html = page.read_text(encoding="utf-8")
        assert html.count('class="cell_output') >= 3, f"{nb.name}: rendered without outputs"
        assert "<img" in html, f"{nb.name}: no figure in the rendered notebook"
