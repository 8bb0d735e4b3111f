"""A gait NLP loaded from the disk cache instead of being built: its graph, compiled functions
and layout.

Building the multiple-shooting NLP (:mod:`gaitopt.optim.shooting`, :mod:`gaitopt.optim.terms`)
as a CasADi graph, deriving IPOPT's functions from it and generating their C source costs a new
process more than a whole solve. What a solve needs of it is kept on disk instead, keyed by
its recipe (robot values, node count, solver options, gaitopt's source, CasADi's version, the
compiler, flags and CPU; :func:`gaitopt.model.codegen.recipe_library`):

* the per-iteration functions (objective, constraints, their derivatives) and the extra
  functions of the report, compiled into one library (:mod:`gaitopt.optim.compiled_nlp`);
* the oracle ``(x, p) -> (f, g)`` as a serialised CasADi Function (``Function.save``), which
  ``nlpsol`` takes in place of the expressions (the same NLP, built in a few ms);
* the layout as JSON: the decision vector's size and where each constraint block's rows sit.

A process that finds all three loads them in tens of milliseconds; otherwise the NLP is built
(:class:`Built`), compiled once per machine and recipe, and written for the next one. Writes
are atomic; a damaged or missing file means a rebuild, never a crash.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import tempfile
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from gaitopt.model.codegen import (
    build_identity,
    cache_dir,
    find_compiler,
    recipe_library,
    source_identity,
)
from gaitopt.optim.compiled_nlp import NLP_FUNCTIONS
from gaitopt.optim.layout import join_decision, split_decision
from gaitopt.optim.terms import Rows

#: Format of the layout files (bumped when their content changes).
FORMAT = "gaitopt nlp 1"


@dataclass
class Built:
    """An NLP as its builder makes it.

    Attributes
    ----------
    nlp : dict
        ``{"x", "f", "g", "p"}`` as MX expressions.
    extra : list of casadi.Function
        Functions compiled with the NLP (e.g. the report of a solution).
    layout : dict
        JSON-serialisable description the solver needs besides the graph (sizes, rows).
    """

    nlp: dict
    extra: list[ca.Function]
    layout: dict


@dataclass
class Loaded:
    """A compiled NLP ready for ``nlpsol``: :func:`load_or_build`'s result.

    Attributes
    ----------
    oracle : casadi.Function
        ``(x, p) -> (f, g)``: give it to ``casadi.nlpsol`` in place of the expressions.
    cache : dict of casadi.Function
        The compiled per-iteration functions (nlpsol's ``cache`` option), by name.
    extra : list of casadi.Function
        The compiled extra functions, in the builder's order.
    layout : dict
        The builder's layout.
    built : Built or None
        The NLP as built in this process; None when everything came from the disk cache.
    """

    oracle: ca.Function
    cache: dict[str, ca.Function]
    extra: list[ca.Function]
    layout: dict
    built: Built | None


def oracle_of(nlp: dict) -> ca.Function:
    """The NLP's ``(x, p) -> (f, g)`` Function, named as nlpsol names its oracle's ports."""
    return ca.Function("nlp", [nlp["x"], nlp["p"]], [nlp["f"], nlp["g"]], ["x", "p"],
                       ["f", "g"])


def _key(name: str, recipe: Any) -> str:
    cc = find_compiler() or ""
    text = json.dumps({"format": FORMAT, "name": name, "recipe": recipe,
                       "code": source_identity(), "casadi": getattr(ca, "__version__", ""),
                       "build": build_identity(cc) if cc else ""}, sort_keys=True, default=str)
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _write_atomic(path: Path, writer: Callable[[str], object]) -> None:
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".tmp", suffix=path.suffix)
    os.close(fd)
    try:
        writer(tmp)
        os.replace(tmp, path)
    finally:
        if os.path.exists(tmp):
            os.unlink(tmp)


def _read(base: Path) -> tuple[ca.Function, dict] | None:
    """The saved oracle and layout, or None when missing or damaged."""
    try:
        meta = json.loads(base.with_suffix(".json").read_text(encoding="utf-8"))
        if meta.get("format") != FORMAT:
            return None
        oracle = ca.Function.load(str(base.with_suffix(".casadi")))
        if oracle.name_in() != ["x", "p"] or oracle.name_out() != ["f", "g"]:
            return None
        return oracle, meta["layout"]
    except (OSError, ValueError, KeyError, TypeError, RuntimeError):
        return None


def load_or_build(name: str, recipe: Any, build: Callable[[], Built],
                  extra_names: Sequence[str], options: dict,
                  on_compile: Callable[[], None] | None = None) -> Loaded | None:
    """The compiled NLP ``name`` of ``recipe``: from the disk cache, else built and saved.

    Parameters
    ----------
    name : str
        Name of the NLP (its library and cache files).
    recipe : JSON-serialisable
        Everything besides gaitopt's code that ``build``'s NLP depends on (robot values,
        sizes, options).
    build : callable
        Makes the NLP (:class:`Built`); called only when something is not in the cache.
    extra_names : sequence of str
        Names of ``build``'s extra Functions, in order.
    options : dict
        The nlpsol options the solvers will use (``expand`` is ignored).
    on_compile : callable, optional
        Called before a one-off compile.

    Returns
    -------
    Loaded or None
        None when the functions cannot be compiled (no compiler, an unwritable cache,
        ``GAITOPT_NO_COMPILE=1``): the caller builds its evaluator NLP.
    """
    if os.environ.get("GAITOPT_NO_COMPILE") == "1" or find_compiler() is None:
        return None
    base = cache_dir() / "nlp" / f"{name}_{_key(name, recipe)}"
    saved = _read(base)
    built: Built | None = None

    def make() -> Built:
        nonlocal built
        if built is None:
            built = build()
        return built

    def functions() -> list[ca.Function]:
        b = make()
        graph = ca.nlpsol(name, "ipopt", b.nlp, dict(options, expand=False))
        return [graph.get_function(n) for n in NLP_FUNCTIONS] + list(b.extra)

    names = list(NLP_FUNCTIONS) + list(extra_names)
    funs = recipe_library(name, {"nlp": recipe, "options": options}, names, functions,
                          on_compile)
    if not all(f.is_a("External") for f in funs):
        return None
    if saved is None:
        b = make()
        oracle, layout = oracle_of(b.nlp), b.layout
        try:
            _write_atomic(base.with_suffix(".casadi"), oracle.save)
            _write_atomic(base.with_suffix(".json"), lambda p: Path(p).write_text(
                json.dumps({"format": FORMAT, "name": name, "layout": layout}),
                encoding="utf-8"))
        except OSError:
            pass  # an unwritable cache only costs the build next time
    else:
        oracle, layout = saved
    k = len(NLP_FUNCTIONS)
    return Loaded(oracle=oracle, cache=dict(zip(NLP_FUNCTIONS, funs[:k])), extra=funs[k:],
                  layout=layout, built=built)


@dataclass(frozen=True)
class StrideLayout:
    """The numeric side of a :class:`gaitopt.optim.shooting.Transcription` (no graph): the
    node count, the decision vector's size and its split into gait and node states."""

    nodes: int
    n_z: int

    def split(self, z: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """A numeric decision vector as (gait (4,), XL (2, M), XR (2, M)), as
        :meth:`gaitopt.optim.shooting.Transcription.split`."""
        return split_decision(z, self.nodes)

    def join(self, gait: np.ndarray, XL: np.ndarray, XR: np.ndarray) -> np.ndarray:
        """The decision vector of a gait (4,) and node states (2, M) each: inverse of split."""
        return join_decision(gait, XL, XR)


def robot_values(robot: Any) -> dict[str, Any]:
    """Every value of a robot that an NLP may depend on (not its name or file)."""
    return {f.name: getattr(robot, f.name) for f in dataclasses.fields(robot)
            if f.name not in ("source", "sha256", "name")}


def rows_layout(rows: Rows) -> dict[str, list[int]]:
    """A :class:`gaitopt.optim.terms.Rows` as JSON: each block's [start, stop)."""
    return {k: [s.start, s.stop] for k, s in rows.slices.items()}


def rows_of(layout: dict[str, list[int]]) -> Rows:
    """The :class:`gaitopt.optim.terms.Rows` of :func:`rows_layout`."""
    return Rows({k: slice(int(a), int(b)) for k, (a, b) in layout.items()})
