"""C code generation of CasADi Functions, compiled once and cached on disk.

Functions are generated to C (several into one library when they belong together), hashed
with everything the build depends on (the source, the compiler's identity, the flags, the
CasADi version and, when the flags tune for the build machine, the CPU), compiled with the
system compiler into ``<cache>/<name>_<hash>.so`` and loaded with ``casadi.external``. The
hash keys the cache, so a changed model is recompiled and an unchanged one is loaded from
disk by every later process. The cache lives in ``$GAITOPT_CACHE_DIR``, else
``$XDG_CACHE_HOME/gaitopt``, else ``~/.cache/gaitopt``.

The compiler flags (:func:`cflags`) are :data:`NATIVE_CFLAGS` by default (``-O3
-march=native``: the fastest code for this CPU, whose last bits may differ from another
CPU's); ``GAITOPT_PORTABLE_BUILD=1`` selects :data:`PORTABLE_CFLAGS` (no CPU-specific
instructions and no fused multiply-add contraction in the generated code: only libm's own
CPU dispatch can still change a last bit between CPUs of the architecture), and
``GAITOPT_CFLAGS="..."`` replaces either with the flags given. The flags
used are part of the hash, so builds with different flags never share a library.

A library is trusted only with its checksum: after a successful compile its SHA-256 is
written beside it (``.so.sha256``); a library whose checksum is missing or differs (a
damaged, truncated or foreign file) is rebuilt before it is loaded. Temporary build folders
that a killed process left behind are removed when they are more than a day old.

When no C compiler is found, the cache cannot be written, or compiling fails, the Functions
are evaluated by CasADi's own virtual machine instead (same results, slower), with one
warning per process.
"""

from __future__ import annotations

import hashlib
import json
import os
import platform
import shlex
import shutil
import subprocess
import tempfile
import time
import warnings
from collections.abc import Callable, Sequence
from functools import cache
from pathlib import Path
from typing import Any

import casadi as ca
import numpy as np

from gaitopt.core.errors import InputError

#: Default optimisation flags: the fastest code for the CPU that compiles it.
NATIVE_CFLAGS = ("-O3", "-march=native")
#: Flags of ``GAITOPT_PORTABLE_BUILD=1``: the architecture's baseline instruction set and no
#: fused multiply-add contraction (libm may still dispatch on the CPU).
PORTABLE_CFLAGS = ("-O3", "-ffp-contract=off")
#: Always added: the output is a loadable shared library.
LINK_FLAGS = ("-fPIC", "-shared")
#: Age (s) after which a leftover temporary build folder in the cache is removed.
STALE_TMP_S = 24 * 3600
_loaded: dict[str, list[ca.Function]] = {}
_by_recipe: dict[str, list[ca.Function]] = {}
_warned = False
_swept: set[Path] = set()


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


def cflags() -> tuple[str, ...]:
    """The compiler flags of this process's builds (optimisation and link flags).

    ``$GAITOPT_CFLAGS`` (split like a shell command line) when set and not blank, else
    :data:`PORTABLE_CFLAGS` when ``$GAITOPT_PORTABLE_BUILD`` is ``1``, else
    :data:`NATIVE_CFLAGS`; :data:`LINK_FLAGS` are always appended.

    Raises
    ------
    InputError
        ``GAITOPT_CFLAGS`` cannot be split (an unbalanced quote), or
        ``GAITOPT_PORTABLE_BUILD`` is neither ``0``, ``1`` nor empty.
    """
    custom = os.environ.get("GAITOPT_CFLAGS", "")
    portable = os.environ.get("GAITOPT_PORTABLE_BUILD", "")
    if portable not in ("", "0", "1"):
        raise InputError(f"GAITOPT_PORTABLE_BUILD must be 0 or 1, not {portable!r}")
    if custom.strip():
        try:
            opt = tuple(shlex.split(custom))
        except ValueError as exc:
            raise InputError(f"GAITOPT_CFLAGS cannot be split into flags ({exc}): "
                             f"{custom!r}") from None
    else:
        opt = PORTABLE_CFLAGS if portable == "1" else NATIVE_CFLAGS
    return opt + LINK_FLAGS


def _tunes_for_this_cpu(flags: tuple[str, ...]) -> bool:
    return any(f.endswith("=native") for f in flags)


@cache
def build_identity(cc: str, flags: tuple[str, ...] | None = None) -> str:
    """What a compiled library depends on besides its source: compiler, flags, CPU, CasADi.

    The compiler is identified by its ``--version`` text (not only its path); the flags are
    the given ones (default: :func:`cflags`); with flags that tune for the build machine
    (``-march=native``, ``-mcpu=native``, ...) the CPU model and feature flags are part of
    it too.
    """
    flags = cflags() if flags is None else flags
    try:
        version = subprocess.run([cc, "--version"], capture_output=True, text=True,
                                 timeout=30).stdout
    except (OSError, subprocess.SubprocessError):
        version = ""
    cpu = platform.machine()
    if _tunes_for_this_cpu(flags):
        try:
            info = Path("/proc/cpuinfo").read_text(errors="replace").splitlines()
        except OSError:
            info = []
        keep = ("model name", "flags", "cpu family", "model\t", "Features", "CPU part")
        cpu += "\n" + "\n".join(sorted({ln for ln in info if ln.startswith(keep)}))
    return "\n".join([cc, version, " ".join(flags), ca.CasadiMeta.version(), cpu])


def _fallback(funs: list[ca.Function], reason: str) -> list[ca.Function]:
    global _warned
    if not _warned:
        warnings.warn(f"gaitopt: {reason}; using CasADi's evaluator (slower, same results)",
                      RuntimeWarning, stacklevel=3)
        _warned = True
    return funs


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


def _verified(lib: Path) -> bool:
    """True when ``lib`` and its checksum file exist and agree."""
    try:
        return Path(f"{lib}.sha256").read_text().strip() == _sha256(lib)
    except OSError:
        return False


def _sweep_stale(folder: Path) -> None:
    """Remove temporary build folders and files older than :data:`STALE_TMP_S` (once a process)."""
    if folder in _swept:
        return
    _swept.add(folder)
    now = time.time()
    try:
        entries = list(folder.iterdir())
    except OSError:
        return
    for e in entries:
        if not e.name.startswith(("tmp", ".tmp")):
            continue
        try:
            if now - e.lstat().st_mtime > STALE_TMP_S:
                shutil.rmtree(e) if e.is_dir() else e.unlink()
        except OSError:
            pass


def _build(cc: str, flags: tuple[str, ...], source: bytes, lib: Path) -> str | None:
    """Compile ``source`` into ``lib`` with its checksum, atomically; the error text or None."""
    try:
        lib.parent.mkdir(parents=True, exist_ok=True)
        _sweep_stale(lib.parent)
        with tempfile.TemporaryDirectory(dir=lib.parent) as tmp:
            src = Path(tmp, "unit.c")
            src.write_bytes(source)
            out = Path(tmp, lib.name)
            proc = subprocess.run([cc, *flags, str(src), "-o", str(out), "-lm"],
                                  capture_output=True, text=True)
            if proc.returncode != 0:
                first = (proc.stderr.strip().splitlines() or ["no message"])[0]
                return f"compiling {lib.name} failed ({first[:200]})"
            digest = Path(tmp, "sum")
            digest.write_text(_sha256(out) + "\n")
            os.replace(out, lib)  # atomic: concurrent processes never see a partial library
            os.replace(digest, f"{lib}.sha256")  # last: a library without it is not trusted
    except OSError as exc:
        why = ("it is not a folder" if lib.parent.exists() and not lib.parent.is_dir()
               else exc.strerror or str(exc))
        return f"cannot write the compile cache {str(lib.parent)!r} ({why})"
    return None


def compiled_library(name: str, funs: list[ca.Function],
                     on_compile: Callable[[], None] | None = None) -> list[ca.Function]:
    """Compile several CasADi Functions into one cached library and load them.

    Parameters
    ----------
    name : str
        Name of the library (its file is ``<name>_<hash>.so``).
    funs : list of casadi.Function
        Code-generatable Functions; each is loaded back by its own name.
    on_compile : callable, optional
        Called just before the compiler runs (not when the library is in the cache): lets a
        caller say that a one-off compile is under way.

    Returns
    -------
    list of casadi.Function
        External Functions with the same inputs and outputs, in the order given, or the
        Functions themselves when no compiler is available, the cache cannot be written or
        compiling fails (a warning says so once), or ``GAITOPT_NO_COMPILE=1`` is set.
    """
    return _compile(name, funs, on_compile)[0]


def _compile(name: str, funs: list[ca.Function], on_compile: Callable[[], None] | None
             ) -> tuple[list[ca.Function], Path | None]:
    """:func:`compiled_library` and the library's path (None when not compiled)."""
    funs = list(funs)
    if os.environ.get("GAITOPT_NO_COMPILE") == "1":
        return funs, None
    cc = find_compiler()
    if cc is None:
        return _fallback(funs, "no C compiler found"), None
    with tempfile.TemporaryDirectory() as tmp:
        cfile = f"{name}.c"
        gen = ca.CodeGenerator(cfile, {"with_header": False})
        for f in funs:
            gen.add(f)
        gen.generate(tmp + os.sep)
        source = Path(tmp, cfile).read_bytes()
    flags = cflags()
    key = hashlib.sha256(source + build_identity(cc, flags).encode()).hexdigest()[:16]
    lib = cache_dir() / f"{name}_{key}.so"
    if key in _loaded:
        return _loaded[key], lib
    if not _verified(lib):  # missing, damaged or never finished: (re)build it
        if on_compile is not None:
            on_compile()
        error = _build(cc, flags, source, lib)
        if error is not None:
            return _fallback(funs, error), None
    try:
        ext = [ca.external(f.name(), str(lib)) for f in funs]
    except RuntimeError as exc:  # verified but unloadable (e.g. another architecture)
        return _fallback(funs, f"loading {lib.name} failed "
                         f"({str(exc).splitlines()[0][:200]})"), None
    _loaded[key] = ext
    return ext, lib


@cache
def source_identity() -> str:
    """SHA-256 of gaitopt's own source files (every module of the package).

    A CasADi graph built by gaitopt is a function of this code, its inputs and the CasADi
    version: :func:`recipe_library` keys its index by it, so an edited module makes the
    graph be built (and its source hashed) again.
    """
    root = Path(__file__).resolve().parents[1]
    h = hashlib.sha256()
    for f in sorted(root.rglob("*.py")):
        h.update(str(f.relative_to(root)).encode() + b"\0" + f.read_bytes())
    return h.hexdigest()


def recipe_library(name: str, recipe: Any, names: Sequence[str],
                   build: Callable[[], list[ca.Function]],
                   on_compile: Callable[[], None] | None = None) -> list[ca.Function]:
    """:func:`compiled_library` found by what the Functions are made from, without making them.

    Building a large graph and generating its C source only to hash it (the key of
    :func:`compiled_library`) costs a new process more than the work it then does. Here an
    index entry ``<cache>/index/<name>_<recipe key>.json`` names the library; the recipe key
    hashes ``recipe`` (the inputs of the graph: robot values, sizes, options), gaitopt's
    source (:func:`source_identity`), the CasADi version and the build identity (compiler,
    flags, CPU). When the entry is there and its library verified, the Functions are loaded
    from the library by name and ``build`` is not called; otherwise ``build()`` makes them,
    :func:`compiled_library` compiles (or finds) their library, keyed by the generated
    source as always, and the entry is written.

    Parameters
    ----------
    name : str
        Name of the library and of its index entries.
    recipe : JSON-serialisable
        Everything besides gaitopt's code that the Functions depend on.
    names : sequence of str
        The Functions' names, in the order ``build`` returns them.
    build : callable
        Makes the Functions (only on an index miss).
    on_compile : callable, optional
        As for :func:`compiled_library`.

    Returns
    -------
    list of casadi.Function
        As :func:`compiled_library` returns them (the built Functions themselves when they
        cannot be compiled).
    """
    names = list(names)
    if os.environ.get("GAITOPT_NO_COMPILE") == "1":
        return build()
    cc = find_compiler()
    if cc is None:
        return _fallback(build(), "no C compiler found")
    text = json.dumps({"name": name, "names": names, "recipe": recipe,
                       "code": source_identity(), "build": build_identity(cc)},
                      sort_keys=True, default=str)
    rkey = hashlib.sha256(text.encode()).hexdigest()[:16]
    entry = cache_dir() / "index" / f"{name}_{rkey}.json"
    if str(entry) in _by_recipe:
        return _by_recipe[str(entry)]
    try:
        lib = cache_dir() / json.loads(entry.read_text(encoding="utf-8"))["library"]
        if lib.parent == cache_dir() and _verified(lib):
            ext = [ca.external(n, str(lib)) for n in names]
            _by_recipe[str(entry)] = ext
            return ext
    except (OSError, ValueError, KeyError, TypeError, RuntimeError):
        pass  # no entry, a damaged one, or a library gone: build and index again
    funs = build()
    if [f.name() for f in funs] != names:
        raise ValueError(f"recipe_library {name}: built {[f.name() for f in funs]}, "
                         f"expected {names}")
    ext, lib = _compile(name, funs, on_compile)
    if lib is not None:
        try:
            entry.parent.mkdir(parents=True, exist_ok=True)
            with tempfile.NamedTemporaryFile("w", dir=entry.parent, prefix=".tmp",
                                             suffix=".json", delete=False) as fh:
                json.dump({"library": lib.name, "names": names}, fh)
            os.replace(fh.name, entry)
        except OSError:
            pass  # an unwritable index only costs the graph and the source next time
        _by_recipe[str(entry)] = ext
    return ext


def compiled(fun: ca.Function) -> ca.Function:
    """Return a compiled, disk-cached equivalent of one code-generatable CasADi Function.

    See :func:`compiled_library` (the library is named after the Function).
    """
    return compiled_library(fun.name(), [fun])[0]


def bind_buffer(buf: Any, kind: str, i: int, arr: np.ndarray) -> None:
    """Point input (``kind="arg"``) or output (``"res"``) ``i`` of a CasADi FunctionBuffer
    at the memory of the contiguous array ``arr``.

    ``buf`` is typed Any: CasADi's stubs give ``set_arg``/``set_res`` a third ``size``
    argument that its Python binding does not take (it reads the size from the buffer).
    """
    (buf.set_arg if kind == "arg" else buf.set_res)(i, arr.data)  # a memoryview of arr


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
            bind_buffer(self._buf, "arg", i, arr)
        outs = [np.empty((c, r)) for r, c in self._shapes]  # CasADi is column-major
        for i, o in enumerate(outs):
            bind_buffer(self._buf, "res", i, o)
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
                raise ValueError(f"output {i} of {fun.name()} is sparse; "
                                 "BufferedCaller needs dense")
        for i, a in enumerate(self.arg.values()):
            bind_buffer(self._buf, "arg", i, a)
        for i, r in enumerate(self.res.values()):
            bind_buffer(self._buf, "res", i, r)

    def __call__(self) -> None:
        """Evaluate with the current contents of :attr:`arg`; results in :attr:`res`."""
        self._eval()
