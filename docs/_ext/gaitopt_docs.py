"""Sphinx extension of the gaitopt documentation: what is generated from the code at build time.

* ``.. gaitopt-cli::`` renders the command-line reference by walking the argparse parser of
  the ``gaitopt`` command (:func:`gaitopt.cli.build_parser`): every command, every option with
  its help text, its default and its choices, and the exit codes
  (:data:`gaitopt.cli.options.EXIT_CODES`). Nothing is copied by hand, so the page cannot drift
  from the parsers.
* At ``config-inited`` the notebooks of ``notebooks/`` are copied into ``docs/notebooks/``
  (myst-nb executes them there, in a temporary working directory, and renders their
  outputs), so a new notebook appears on the site without any change here.
* At ``builder-inited`` the paper's figures are made by the real command line
  (``python -m gaitopt.cli figure NAME -o docs/_generated/figures/NAME.png``) for the
  figures page.
* numpydoc's ``a, b : type`` entries of an Attributes section are split into one entry per
  name before napoleon reads them (napoleon splits them only in Parameters).
* viewcode's source pages: an object whose ``__module__`` has no Python source (a type
  alias such as ``Scenario = tuple[...]`` reports ``builtins``) is shown in the module that
  documents it, so the module index links no page that viewcode cannot write.
"""

from __future__ import annotations

import argparse
import importlib
import os
import re
import shutil
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from itertools import dropwhile
from pathlib import Path
from typing import Any

from docutils import nodes
from docutils.parsers.rst import Directive
from sphinx.application import Sphinx
from sphinx.util import logging

LOG = logging.getLogger(__name__)

#: The default column's entry for an option without a default value (its help says what
#: an unset option means, e.g. the robot file's value).
UNSET = "\u2014"

#: The repository root (docs/ is its child).
ROOT = Path(__file__).resolve().parents[2]


# --- the CLI reference ---------------------------------------------------------------------

def _subparsers(parser: argparse.ArgumentParser) -> list[tuple[str, str, argparse.ArgumentParser]]:
    """The (name, one-line help, parser) of each subcommand of ``parser``, in order."""
    out = []
    for action in parser._actions:  # argparse has no public walk; _actions is stable API
        if isinstance(action, argparse._SubParsersAction):
            helps = {a.dest: a.help or "" for a in action._choices_actions}
            for name, sub in action.choices.items():
                out.append((name, helps.get(name, ""), sub))
    return out


def _expand_help(action: argparse.Action, prog: str) -> str:
    """An action's help text with argparse's ``%(default)s``-style fields filled in."""
    text = action.help or ""
    if "%" in text:
        params = {k: v for k, v in vars(action).items() if v is not argparse.SUPPRESS}
        params["prog"] = prog
        if params.get("choices") is not None:
            params["choices"] = ", ".join(map(str, params["choices"]))
        text = text % params
    return text


def _invocation(action: argparse.Action) -> str:
    """How the option is written: ``-o FILE.csv, --output FILE.csv`` or ``FILE.csv``."""
    if not action.option_strings:
        return action.metavar or action.dest
    if action.nargs == 0:
        return ", ".join(action.option_strings)
    metavar = action.metavar
    if metavar is None:
        metavar = ("{" + ",".join(map(str, action.choices)) + "}" if action.choices
                   else action.dest.upper())
    if isinstance(metavar, tuple):
        metavar = " ".join(metavar)
    elif isinstance(action.nargs, int) and action.nargs > 1:
        metavar = " ".join([metavar] * action.nargs)
    return ", ".join(f"{s} {metavar}" for s in action.option_strings)


def _default(action: argparse.Action) -> str:
    """The default as a reader needs it: the parser's value, or what an unset option means."""
    if action.required:
        return "required"
    if isinstance(action, (argparse._StoreTrueAction, argparse._StoreFalseAction)):
        return "off" if isinstance(action, argparse._StoreTrueAction) else "on"
    if action.default is argparse.SUPPRESS:  # --help, --version
        return ""
    if action.default is None:
        return UNSET if action.option_strings else ""
    if isinstance(action.default, float) and action.default.is_integer():
        return f"{action.default:g}"
    return str(action.default)


def _entry(*children: nodes.Node | str) -> nodes.entry:
    entry = nodes.entry()
    para = nodes.paragraph()
    for c in children:
        para += nodes.Text(c) if isinstance(c, str) else c
    entry += para
    return entry


def _table(header: list[str], rows: list[list[nodes.entry]], widths: list[int]) -> nodes.table:
    """A docutils table with a header row."""
    table = nodes.table(classes=["gaitopt-cli-table"])
    group = nodes.tgroup(cols=len(header))
    table += group
    for w in widths:
        group += nodes.colspec(colwidth=w)
    head = nodes.thead()
    group += head
    row = nodes.row()
    for h in header:
        row += _entry(h)
    head += row
    body = nodes.tbody()
    group += body
    for cells in rows:
        row = nodes.row()
        for cell in cells:
            row += cell
        body += row
    return table


def _section(document: nodes.document, title: str, ident: str) -> nodes.section:
    section = nodes.section(ids=[ident], names=[nodes.fully_normalize_name(title)])
    section += nodes.title(title, title)
    document.note_implicit_target(section, section)
    return section


def _options_tables(parser: argparse.ArgumentParser) -> list[nodes.Node]:
    """One titled table per argument group (positional arguments, options, gait, robot...)."""
    out: list[nodes.Node] = []
    for group in parser._action_groups:
        actions = [a for a in group._group_actions
                   if a.help is not argparse.SUPPRESS
                   and not isinstance(a, argparse._SubParsersAction)]
        if not actions:
            continue
        rows = []
        for a in actions:
            help_text = _expand_help(a, parser.prog)
            if a.choices is not None and not isinstance(a, argparse._SubParsersAction):
                help_text += f" (one of: {', '.join(map(str, a.choices))})"
            rows.append([_entry(nodes.literal(text=_invocation(a))), _entry(help_text),
                         _entry(nodes.literal(text=_default(a)) if _default(a) else "")])
        out.append(nodes.rubric(text=group.title or "arguments"))
        if group.description:
            out.append(nodes.paragraph(text=group.description))
        out.append(_table(["option", "meaning", "default"], rows, [28, 56, 16]))
    return out


def _usage(parser: argparse.ArgumentParser) -> nodes.literal_block:
    text = parser.format_usage().strip()
    block = nodes.literal_block(text, text)
    block["language"] = "text"
    return block


def exit_codes_table() -> nodes.table:
    """The exit statuses of the ``gaitopt`` command, from :data:`gaitopt.cli.options.EXIT_CODES`."""
    from gaitopt.cli.options import EXIT_CODES

    rows = [[_entry(nodes.literal(text=str(code))), _entry(meaning)]
            for code, meaning in EXIT_CODES.items()]
    return _table(["exit status", "meaning"], rows, [15, 85])


class GaitoptCli(Directive):
    """``.. gaitopt-cli::`` the full reference of the ``gaitopt`` command, from its parsers."""

    has_content = False

    def run(self) -> list[nodes.Node]:
        from gaitopt.cli import build_parser

        document = self.state.document
        parser = build_parser()
        out: list[nodes.Node] = [_usage(parser)]
        if parser.description:
            out.append(nodes.paragraph(text=parser.description))
        out.extend(_options_tables(parser))
        commands = [[_entry(nodes.reference("", "", nodes.literal(text=f"{parser.prog} {name}"),
                                            refid=nodes.make_id(f"{parser.prog} {name}"))),
                     _entry(summary)] for name, summary, _ in _subparsers(parser)]
        out.append(nodes.rubric(text="commands"))
        out.append(_table(["command", "what it does"], commands, [25, 75]))

        codes = _section(document, "Exit status", "exit-status")
        codes += nodes.paragraph(text="Every command exits with one of these statuses:")
        codes += exit_codes_table()
        out.append(codes)

        def walk(p: argparse.ArgumentParser, prefix: str) -> list[nodes.Node]:
            sections = []
            for name, summary, sub in _subparsers(p):
                full = f"{prefix} {name}"
                sec = _section(document, full, nodes.make_id(full))
                if summary:
                    sec += nodes.paragraph(text=summary[0].upper() + summary[1:] + ".")
                sec += _usage(sub)
                if sub.description:
                    sec += nodes.paragraph(text=sub.description)
                for node in _options_tables(sub):
                    sec += node
                if sub.epilog:
                    sec += nodes.paragraph(text=sub.epilog)
                for child in walk(sub, full):
                    sec += child
                sections.append(sec)
            return sections

        out.extend(walk(parser, parser.prog))
        return out


# --- docstrings -----------------------------------------------------------------------------

_HEADER_RULE = re.compile(r"\s*-{3,}\s*")
_COMBINED = re.compile(r"^(\s*)([A-Za-z_]\w*(?:\s*,\s*[A-Za-z_]\w*)+)\s*:\s*(.*)$")


def split_combined_attributes(app: Sphinx, what: str, name: str, obj: Any, options: Any,
                              lines: list[str]) -> None:
    """Write numpydoc's ``a, b : type`` entries of an Attributes section as one entry each.

    numpydoc allows several names on one line; napoleon splits them in Parameters but not in
    Attributes (``:ivar a, b:`` would read "a," as a type). Runs before napoleon.
    """
    out: list[str] = []
    i, in_attributes = 0, False
    while i < len(lines):
        line = lines[i]
        if i + 1 < len(lines) and line.strip() and _HEADER_RULE.fullmatch(lines[i + 1]):
            in_attributes = line.strip() == "Attributes"
            out += [line, lines[i + 1]]
            i += 2
            continue
        match = _COMBINED.match(line) if in_attributes else None
        if not match:
            out.append(line)
            i += 1
            continue
        indent, names, kind = match.group(1), match.group(2), match.group(3)
        j = i + 1
        while j < len(lines) and (not lines[j].strip()
                                  or len(lines[j]) - len(lines[j].lstrip()) > len(indent)):
            j += 1
        body = lines[i + 1:j]
        trailing = len(body) - len(list(dropwhile(lambda x: not x.strip(), reversed(body))))
        body, blank = body[:len(body) - trailing], body[len(body) - trailing:]
        for n in (x.strip() for x in names.split(",")):
            out.append(f"{indent}{n} : {kind}" if kind else f"{indent}{n}")
            out += body
        out += blank
        i = j
    lines[:] = out


# --- notebooks and figures -----------------------------------------------------------------

def copy_notebooks(app: Sphinx, config: Any) -> None:
    """Copy notebooks/*.ipynb (and the images they show) into docs/notebooks/ for myst-nb."""
    src, dst = ROOT / "notebooks", Path(app.srcdir) / "notebooks"
    if dst.exists():
        shutil.rmtree(dst)
    dst.mkdir()
    for nb in sorted(src.glob("*.ipynb")):
        shutil.copy2(nb, dst / nb.name)  # copy2 keeps the mtime: unchanged ones stay cached
    if (src / "figures").is_dir():
        shutil.copytree(src / "figures", dst / "figures")


def make_figures(app: Sphinx) -> None:
    """Make the paper's figures with ``gaitopt figure`` (two at a time) for the figures page."""
    from gaitopt.views.figures_data import NAMES

    out = Path(app.srcdir) / "_generated" / "figures"
    out.mkdir(parents=True, exist_ok=True)
    quick = app.config.gaitopt_figures_quick

    def one(name: str) -> None:
        cmd = [sys.executable, "-m", "gaitopt.cli", "figure", name, "-o", str(out / f"{name}.png"),
               "--dpi", "100"] + (["--quick"] if quick else [])
        done = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT,
                              env={**os.environ, "MPLBACKEND": "Agg"})
        if done.returncode != 0:
            raise RuntimeError(f"{' '.join(cmd)} exited {done.returncode}: {done.stderr.strip()}")
        LOG.info("gaitopt figure %s: %s", name, done.stdout.strip())

    with ThreadPoolExecutor(max_workers=2) as pool:
        list(pool.map(one, NAMES))


def viewcode_module(app: Sphinx, modname: str | None, fullname: str) -> str | None:
    """The module whose source page shows ``modname.fullname`` (viewcode-follow-imported).

    As viewcode's default, the object's ``__module__`` (an imported name is shown where it
    is defined), except when that module has no Python source (``builtins`` for a type alias
    like ``tuple[...]``, an extension module): then the documenting module itself. Without
    this, viewcode lists such a module in ``_modules/index.html`` with a link to a page it
    never writes.
    """
    from sphinx.errors import PycodeError
    from sphinx.pycode import ModuleAnalyzer

    if modname is None:
        return None
    try:
        value: Any = importlib.import_module(modname)
        for attr in fullname.split("."):
            value = getattr(value, attr)
    except Exception:  # noqa: BLE001 - anything an import can raise: viewcode's own default
        return None
    found = getattr(value, "__module__", None)
    if not isinstance(found, str):
        return None
    try:
        ModuleAnalyzer.for_module(found)
    except PycodeError:
        return modname
    return found


def setup(app: Sphinx) -> dict[str, Any]:
    """Register the directive and the build-time generation steps."""
    app.add_config_value("gaitopt_figures_quick", False, "env")
    app.add_directive("gaitopt-cli", GaitoptCli)
    app.connect("config-inited", copy_notebooks)
    app.connect("builder-inited", make_figures)
    app.connect("autodoc-process-docstring", split_combined_attributes, priority=400)
    app.connect("viewcode-follow-imported", viewcode_module)
    return {"version": "1", "parallel_read_safe": True, "parallel_write_safe": True}
