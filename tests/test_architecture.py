"""The package's shape: layers that import only downwards, no import circles, no `robot`.

Every module of gaitopt is parsed with ``ast`` (imports inside functions included) and each
``gaitopt.*`` import is checked against :data:`LAYERS`: a module may import its own layer's
modules and the layers of a lower rank, never a higher one (so library code never imports
the CLI), and the module graph has no cycle. The robot side (``gaitopt.controller``) may
import only the core, as a real embedded target knows nothing of the model.
"""

from __future__ import annotations

import ast
import json
import os
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

import gaitopt

PACKAGE = Path(gaitopt.__file__).resolve().parent

#: Layer of each top-level part of gaitopt, lowest first. Same rank: independent peers.
LAYERS = {
    "core": 0,
    "model": 1, "controller": 1,
    "sim": 2,
    "sweep": 3, "export": 3,
    "optim": 4, "fit": 4,
    "plan": 5,
    "views": 6,
    "explore": 7,
    "cli": 8,
}


def module_name(path: Path) -> str:
    rel = path.relative_to(PACKAGE.parent).with_suffix("")
    parts = list(rel.parts)
    if parts[-1] == "__init__":
        parts = parts[:-1]
    return ".".join(parts)


def modules() -> dict[str, Path]:
    return {module_name(p): p for p in sorted(PACKAGE.rglob("*.py"))}


MODULES = modules()
#: The public face's names and the modules that define them (``gaitopt/__init__.py``).
FACE: dict[str, str] = dict(gaitopt._LAZY)


def imports_of(name: str, path: Path) -> set[str]:
    """The gaitopt modules (or packages) that module ``name`` imports, anywhere in it."""
    tree = ast.parse(path.read_text(encoding="utf-8"))
    is_pkg = path.name == "__init__.py"
    out: set[str] = set()
    for node in ast.walk(tree):
        if isinstance(node, ast.Import):
            out |= {a.name for a in node.names if a.name.split(".")[0] == "gaitopt"}
        elif isinstance(node, ast.ImportFrom):
            if node.level:
                base = name.split(".") if is_pkg else name.split(".")[:-1]
                base = base[:len(base) - (node.level - 1)]
                mod = ".".join(base + ([node.module] if node.module else []))
            else:
                mod = node.module or ""
            if mod.split(".")[0] != "gaitopt":
                continue
            for a in node.names:  # `from pkg import module` imports the module
                sub = f"{mod}.{a.name}"
                if sub not in MODULES and mod == "gaitopt" and a.name in FACE:
                    sub = FACE[a.name]  # the face's name: the module that defines it
                out.add(sub if sub in MODULES else mod)
    out.discard(name)
    return out


def layer(name: str) -> str | None:
    parts = name.split(".")
    return parts[1] if len(parts) > 1 else None


def test_every_part_has_a_layer():
    parts = {p for p in (layer(m) for m in MODULES) if p is not None}
    assert parts <= set(LAYERS), f"give these a layer in LAYERS: {sorted(parts - set(LAYERS))}"
    packages = {p.parent.name for p in PACKAGE.glob("*/__init__.py")}
    assert len(packages) >= 3


@pytest.mark.parametrize("name", sorted(MODULES))
def test_imports_go_only_downwards(name):
    if name == "gaitopt":
        return  # the public face re-exports from every layer
    own = layer(name)
    for imp in sorted(imports_of(name, MODULES[name])):
        if imp == "gaitopt":
            pytest.fail(f"{name} imports the top-level package gaitopt (its face): import "
                        "from the module that defines the name")
        theirs = layer(imp)
        assert own is not None and theirs is not None  # gaitopt.<part>...: a part's layer
        if theirs == own:
            continue
        assert LAYERS[theirs] < LAYERS[own], (
            f"{name} (layer {own}, rank {LAYERS[own]}) imports {imp} (layer {theirs}, rank "
            f"{LAYERS[theirs]}): a layer may import only lower ones")


def test_every_import_names_a_module_that_exists():
    """No import goes through :data:`gaitopt.MOVED` (an old name resolved by the shim)."""
    for name, path in MODULES.items():
        for imp in imports_of(name, path):
            assert imp in MODULES, f"{name} imports {imp}, which is not a module of gaitopt"


def test_a_name_of_the_face_counts_as_its_module(tmp_path):
    """`from gaitopt import simulate` in a low layer is an upward import of the simulation."""
    bad = tmp_path / "bad.py"
    bad.write_text("from gaitopt import simulate, model\n")
    found = imports_of("gaitopt.core.bad", bad)
    assert FACE["simulate"] in found and "gaitopt.model" in found, found
    part = layer(FACE["simulate"])
    assert part is not None and LAYERS[part] > LAYERS["core"]


def test_no_import_cycles():
    graph = {m: {i for i in imports_of(m, p) if i in MODULES and i != "gaitopt"}
             for m, p in MODULES.items() if m != "gaitopt"}
    # a package's __init__ and its own modules: `pkg` -> `pkg.x` is a re-export, not a cycle
    for m in graph:
        graph[m] = {i for i in graph[m] if not m.startswith(i + ".")}
    state: dict[str, int] = {}
    stack: list[str] = []

    def visit(m: str) -> None:
        state[m] = 1
        stack.append(m)
        for n in sorted(graph.get(m, ())):
            if state.get(n) == 1:
                cycle = stack[stack.index(n):] + [n]
                pytest.fail("import cycle: " + " -> ".join(cycle))
            if n not in state:
                visit(n)
        stack.pop()
        state[m] = 2

    for m in sorted(graph):
        if m not in state:
            visit(m)


def test_the_robot_side_imports_only_the_core():
    for name, path in MODULES.items():
        if layer(name) != "controller":
            continue
        for imp in imports_of(name, path):
            assert layer(imp) in ("core", "controller"), (
                f"{name} imports {imp}: the controller reads only the table, its sidecar and "
                "the robot file")
        text = path.read_text()
        assert "import casadi" not in text, f"{name} imports CasADi"


def test_private_names_stay_in_their_module():
    for name, path in MODULES.items():
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.ImportFrom) and (node.level or (node.module or "")
                                                     .startswith("gaitopt")):
                for a in node.names:
                    assert not (a.name.startswith("_") and not a.name.startswith("__")), (
                        f"{name} imports the private name {a.name} from {node.module}")


def test_nothing_importable_as_robot(tmp_path):
    """Installed gaitopt brings no top-level `robot` package (Robot Framework's name)."""
    env = {k: v for k, v in os.environ.items() if k != "PYTHONPATH"}
    code = ("import gaitopt, importlib.util, sys; "
            "sys.exit(0 if importlib.util.find_spec('robot') is None else 1)")
    proc = subprocess.run([sys.executable, "-c", code], cwd=tmp_path, env=env,
                          capture_output=True, text=True, timeout=120)
    assert proc.returncode == 0, "a top-level `robot` is importable: " + proc.stderr


def test_pyproject_lists_every_subpackage():
    import tomllib

    data = tomllib.loads((PACKAGE.parent / "pyproject.toml").read_text())
    listed = set(data["tool"]["setuptools"]["packages"])
    found = {".".join(p.parent.relative_to(PACKAGE.parent).parts)
             for p in PACKAGE.rglob("__init__.py")}
    assert found <= listed, f"add to pyproject's packages: {sorted(found - listed)}"


def test_one_module_defines_the_stride_loop():
    """Only the stride core advances a profile stride by stride (``profile.stride(...)``);
    the simulation, the schedule and the fit's sensitivities are drivers of it."""
    callers = set()
    for name, path in MODULES.items():
        for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
            if (isinstance(node, ast.Call) and isinstance(node.func, ast.Attribute)
                    and node.func.attr == "stride"):
                callers.add(name)
    assert callers == {"gaitopt.sim.core"}, f"stride loops outside the core: {sorted(callers)}"
    for driver in ("gaitopt.sim.sinusoid", "gaitopt.sim.schedule", "gaitopt.fit.predict"):
        assert "gaitopt.sim.core" in imports_of(driver, MODULES[driver]), driver


def test_old_module_names_warn_and_give_the_new_module():
    """Every name of :data:`gaitopt.MOVED` imports (in a fresh process, so nothing is
    cached) with a DeprecationWarning and is the module at its new place."""
    code = textwrap.dedent("""
        import importlib, json, warnings
        import gaitopt
        out = {}
        for old, new in gaitopt.MOVED.items():
            with warnings.catch_warnings(record=True) as w:
                warnings.simplefilter("always")
                m = importlib.import_module(old)
            out[old] = [m.__name__, any(issubclass(x.category, DeprecationWarning)
                                        and new in str(x.message) for x in w)]
        print(json.dumps(out))
    """)
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True,
                          timeout=300)
    assert proc.returncode == 0, proc.stderr[-500:]
    got = json.loads(proc.stdout)
    for old, new in gaitopt.MOVED.items():
        assert got[old] == [new, True], (old, got[old])
