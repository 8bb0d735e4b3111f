"""C code generation of CasADi Functions, compiled once and cached on disk.

A Function is generated to C, hashed (source, compiler, flags, CasADi version), compiled with
the system compiler into ``<cache>/<name>_<hash>.so`` and loaded with ``casadi.external``.
The hash keys the cache, so a changed model is recompiled and an unchanged one is loaded from
disk by every later process. The cache lives in ``$GAITOPT_CACHE_DIR``, else
``$XDG_CACHE_HOME/gaitopt``, else ``~/.cache/gaitopt``.

When no C compiler is found (or compiling fails) the Function is evaluated by CasADi's own
virtual machine instead, with one warning per process.
"""

from __future__ import annotations

import hashlib
import os
import shutil
import subprocess
import tempfile
import warnings
from pathlib import Path

import casadi as ca
import numpy as np

CFLAGS = ("-O3", "-march=native", "-fPIC", "-shared")
_loaded: dict[str, ca.Function] = {}
_warned = False


def cache_dir() -> Path:
    """Directory of compiled model libraries (created on demand)."""
    env = os.environ.get("GAITOPT_CACHE_DIR")
    if env:
        return Path(env)
    base = os.environ.get("XDG_CACHE_HOME") or Path.home() / ".cache"
    return Path(base) / "gaitopt"


def find_compiler() -> str | None:
    """Path of the C compiler to use (``$CC``, else cc, gcc or clang), or None."""
    for cand in (os.environ.get("CC"), "cc", "gcc", "clang"):
        if cand and shutil.which(cand):
            return shutil.which(cand)
    return None


def _fallback(fun: ca.Function, reason: str) -> ca.Function:
    global _warned
    if not _warned:
        warnings.warn(f"gaitopt: {reason}; using CasADi's evaluator (slower, same results)",
                      RuntimeWarning, stacklevel=3)
        _warned = True
    return fun


def compiled(fun: ca.Function) -> ca.Function:
    """Return a compiled, disk-cached equivalent of a code-generatable CasADi Function.

    Parameters
    ----------
    fun : casadi.Function
        Function to compile; its name names the library.

    Returns
    -------
    casadi.Function
        An external Function with the same inputs and outputs, or ``fun`` itself when no
        compiler is available (a warning says so once) or ``GAITOPT_NO_COMPILE=1`` is set.
    """
    if os.environ.get("GAITOPT_NO_COMPILE") == "1":
        return fun
    cc = find_compiler()
    if cc is None:
        return _fallback(fun, "no C compiler found")
    name = fun.name()
    with tempfile.TemporaryDirectory() as tmp:
        cfile = f"{name}.c"
        gen = ca.CodeGenerator(cfile, {"with_header": False})
        gen.add(fun)
        gen.generate(tmp + os.sep)
        source = Path(tmp, cfile).read_bytes()
    key = hashlib.sha256(source + repr((cc, CFLAGS, ca.__version__)).encode()).hexdigest()[:16]
    if key in _loaded:
        return _loaded[key]
    lib = cache_dir() / f"{name}_{key}.so"
    if not lib.exists():
        lib.parent.mkdir(parents=True, exist_ok=True)
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            src = Path(tmp, f"{name}.c")
            src.write_bytes(source)
            out = Path(tmp, lib.name)
            proc = subprocess.run([cc, *CFLAGS, str(src), "-o", str(out), "-lm"],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                return _fallback(fun, f"compiling {name} failed ({proc.stderr.strip()[:200]})")
            os.replace(out, lib)  # atomic: concurrent processes never see a partial library
    ext = ca.external(name, str(lib))
    _loaded[key] = ext
    return ext


class NumpyCaller:
    """Low-overhead numpy evaluation of a CasADi Function through its buffer interface.

    ``NumpyCaller(f)(*args)`` returns the outputs as fresh numpy arrays of shape
    ``f.size_out(i)``. It skips CasADi's DM conversions, which otherwise cost as much as a
    whole compiled simulation. Not thread-safe: use one instance per thread.
    """

    def __init__(self, fun: ca.Function) -> None:
        self.fun = fun
        self._buf, self._eval = fun.buffer()
        self._shapes = [fun.size_out(i) for i in range(fun.n_out())]
        self._sizes = [fun.nnz_in(i) for i in range(fun.n_in())]
        for i in range(fun.n_out()):
            if fun.nnz_out(i) != self._shapes[i][0] * self._shapes[i][1]:
                raise ValueError(f"output {i} of {fun.name()} is sparse; NumpyCaller needs dense")

    def __call__(self, *args: object) -> list[np.ndarray]:
        """Evaluate with dense numeric inputs; returns one array per output."""
        ins = []
        for i, a in enumerate(args):
            arr = np.ascontiguousarray(a, dtype=float).ravel(order="F")
            if arr.size != self._sizes[i]:
                raise ValueError(f"input {i} of {self.fun.name()} needs {self._sizes[i]} values")
            ins.append(arr)
            self._buf.set_arg(i, memoryview(arr))
        outs = [np.empty((c, r)) for r, c in self._shapes]  # CasADi is column-major
        for i, o in enumerate(outs):
            self._buf.set_res(i, memoryview(o))
        self._eval()
        return [o.T for o in outs]


class BufferedCaller:
    """Evaluation of a CasADi Function into fixed numpy buffers, for tight loops.

    The input and output arrays are allocated once and bound to the Function's buffer, so
    a call is one C evaluation: the caller writes inputs in place (``c.arg["x"][:] = ...``;
    constants once) and reads the outputs from ``c.res`` (overwritten by the next call:
    copy what must be kept). Column-major flat arrays of each input's and output's nonzeros.
    Not thread-safe: use one instance per thread.

    Parameters
    ----------
    fun : casadi.Function
        Function with dense outputs.
    """

    def __init__(self, fun: ca.Function) -> None:
        self.fun = fun
        self._buf, self._eval = fun.buffer()
        self.arg = {fun.name_in(i): np.zeros(fun.nnz_in(i)) for i in range(fun.n_in())}
        self.res = {fun.name_out(i): np.zeros(fun.nnz_out(i)) for i in range(fun.n_out())}
        for i in range(fun.n_out()):
            if fun.nnz_out(i) != fun.numel_out(i):
                raise ValueError(f"output {i} of {fun.name()} is sparse; BufferedCaller needs dense")
        for i, a in enumerate(self.arg.values()):
            self._buf.set_arg(i, memoryview(a))
        for i, r in enumerate(self.res.values()):
            self._buf.set_res(i, memoryview(r))

    def __call__(self) -> None:
        """Evaluate with the current contents of :attr:`arg`; results in :attr:`res`."""
        self._eval()
