"""The gait NLP with its derivative functions compiled to C (the gait library's re-solves).

IPOPT calls four functions of the NLP at every iteration: the objective, its gradient, the
constraints and their Jacobian (the Hessian is approximated by L-BFGS). Expanded to scalar
operations (``expand``) and run in CasADi's evaluator, the Jacobian of the 355 constraint
rows (the orbit's defects and motor voltage and current at every RK4 step) costs about
1.1 ms a call, over a third of a warm re-solve. Here the four functions are taken from the
NLP as CasADi builds it from the MX graph (one call per shooting interval and per sample
block, so the C source stays about 1.7 MB instead of the 26 MB of the expanded graph),
compiled once per machine and robot into the compile cache
(:func:`gaitopt.model.codegen.compiled_library`) and handed to IPOPT through nlpsol's
``cache`` option: the same NLP, the same iterations, about 0.4 ms per Jacobian.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence

import casadi as ca

from gaitopt.model.codegen import compiled_library

#: The NLP's functions that IPOPT evaluates per iteration (names as nlpsol creates them).
NLP_FUNCTIONS = ("nlp_f", "nlp_g", "nlp_grad_f", "nlp_jac_g")


def compiled_nlp(name: str, nlp: dict, options: dict, extra: Sequence[ca.Function] = (),
                 on_compile: Callable[[], None] | None = None
                 ) -> tuple[dict[str, ca.Function], list[ca.Function]] | None:
    """The per-iteration functions of ``nlp`` (and ``extra``) as compiled C.

    Parameters
    ----------
    name : str
        Name of the library in the compile cache.
    nlp : dict
        ``{"x", "f", "g", "p"}`` as MX expressions (as for ``casadi.nlpsol``).
    options : dict
        The nlpsol options the solvers will be built with (``expand`` is ignored).
    extra : sequence of casadi.Function
        Further Functions to compile into the same library (e.g. the report of a solution).
    on_compile : callable, optional
        Called before a compile (once per machine and NLP; about 10 s here).

    Returns
    -------
    (dict, list of casadi.Function) or None
        nlpsol's ``cache`` option (:data:`NLP_FUNCTIONS` by name) and the compiled ``extra``;
        build a solver with ``casadi.nlpsol(name, "ipopt", nlp, {**options, "expand": False,
        "cache": cache})`` (:func:`solver`). None when the functions could not be compiled
        (no compiler, an unwritable cache, ``GAITOPT_NO_COMPILE=1``): the caller then builds
        its evaluator solver.
    """
    graph = ca.nlpsol(name, "ipopt", nlp, dict(options, expand=False))
    funs = [graph.get_function(n) for n in NLP_FUNCTIONS] + list(extra)
    ext = compiled_library(name, funs, on_compile)
    if not all(f.is_a("External") for f in ext):
        return None
    k = len(NLP_FUNCTIONS)
    return dict(zip(NLP_FUNCTIONS, ext[:k])), ext[k:]


def solver(name: str, nlp: dict | ca.Function, options: dict,
           cache: dict[str, ca.Function] | None) -> ca.Function:
    """IPOPT on ``nlp``: with the compiled functions of :func:`compiled_nlp` when ``cache`` is
    given (a build of a few ms), else expanded for CasADi's evaluator (``options`` as given)."""
    if cache is None:
        return ca.nlpsol(name, "ipopt", nlp, options)
    return ca.nlpsol(name, "ipopt", nlp, dict(options, expand=False, cache=cache))
