"""Sphinx configuration of the gaitopt documentation (built by docs/build.sh)."""

from __future__ import annotations

import os
import sys
from pathlib import Path

DOCS = Path(__file__).resolve().parent
ROOT = DOCS.parent
sys.path.insert(0, str(ROOT))           # document the source tree (as the tests test it)
sys.path.insert(0, str(DOCS / "_ext"))  # the local extension gaitopt_docs

from gaitopt import __version__  # noqa: E402

project = "gaitopt"
author = "the gaitopt developers"
copyright = "2026, the gaitopt developers"
version = release = __version__

extensions = [
    "myst_nb",                  # Markdown pages and notebooks (executed at build time)
    "sphinx.ext.autodoc",
    "sphinx.ext.autosummary",
    "sphinx.ext.napoleon",      # the numpydoc docstrings
    "sphinx.ext.mathjax",
    "sphinx-mathjax-offline",   # MathJax copied into the site: no CDN needed to read it
    "sphinx.ext.viewcode",
    "gaitopt_docs",             # CLI reference from the parsers, notebooks, paper figures
]

source_suffix = {".rst": "restructuredtext", ".md": "myst-nb", ".ipynb": "myst-nb"}
exclude_patterns = ["_build", "README.md", "_generated/figures", "**.ipynb_checkpoints"]
templates_path = ["_templates"]

# --- MyST ----------------------------------------------------------------------------------
myst_enable_extensions = ["dollarmath", "amsmath", "deflist", "colon_fence"]
myst_heading_anchors = 3
myst_dmath_double_inline = True

# --- notebooks (myst-nb) -------------------------------------------------------------------
nb_execution_mode = "force"          # stored without outputs: always run them
nb_execution_timeout = 600           # s per cell
nb_execution_raise_on_error = True   # a failing cell fails the build
nb_execution_show_tb = True
nb_execution_in_temp = True          # files a notebook writes go to a temporary directory
nb_merge_streams = True

# --- API reference -------------------------------------------------------------------------
autosummary_generate = True
autosummary_ignore_module_all = True
autodoc_default_options = {"members": True, "show-inheritance": True,
                           "ignore-module-all": True}
autodoc_member_order = "bysource"
autodoc_typehints = "signature"
autodoc_preserve_defaults = True
napoleon_google_docstring = False
napoleon_numpy_docstring = True
napoleon_use_ivar = True             # Attributes sections as fields: no duplicate entries
napoleon_use_rtype = False

# --- HTML ----------------------------------------------------------------------------------
html_theme = "furo"
html_title = f"gaitopt {release}"
html_static_path = ["_static"]
html_css_files = ["gaitopt.css"]
html_show_sourcelink = False

# The paper's figures are made with coarse grids when GAITOPT_QUICK=1 (as the CLI's --quick).
gaitopt_figures_quick = os.environ.get("GAITOPT_QUICK", "") == "1"


def _robot_values() -> dict[str, str]:
    """The paper's robot's parameters, for the model page (read from robot/ko2016.toml)."""
    import math

    from gaitopt.core.robot import load_robot

    r = load_robot()
    values = {k: f"{getattr(r, k):g}" for k in ("m", "Rg", "a", "ln", "l1", "l2", "F", "C",
                                                "eps", "g", "N", "Ns")}
    values["alpha_deg"] = f"{math.degrees(r.alpha):.2f}"
    return values


myst_enable_extensions.append("substitution")
myst_substitutions = _robot_values()

# ``python -m gaitopt.cli`` runs the command when imported: autosummary walks the package by
# importing every module, so it gets a stand-in (and is left out of the API pages).
autosummary_mock_imports = ["gaitopt.cli.__main__"]
smartquotes = False  # the CLI reference and code are copied as typed: no curly quotes
