"""Every analysis notebook (notebooks/*.ipynb) runs top to bottom without an error.

Each notebook is executed with nbclient in a kernel started from *this* interpreter
(``sys.executable -m ipykernel_launcher``), so it sees the same environment as the tests and
no installed kernelspec is needed. The kernel's working directory is a temporary directory,
and Jupyter's, IPython's and matplotlib's config/data/runtime directories point into it, so
nothing is written in the repository or the home directory. (The compiled-model cache is the
session's temporary one, set up in conftest.py.)
"""

from __future__ import annotations

import os
import sys
from pathlib import Path

import pytest

nbformat = pytest.importorskip("nbformat")
nbclient = pytest.importorskip("nbclient")
pytest.importorskip("ipykernel")

# after the importorskips: the module is skipped, not an error, without the notebook extras
from jupyter_client.kernelspec import KernelSpec, KernelSpecManager  # noqa: E402
from jupyter_client.manager import KernelManager  # noqa: E402

NOTEBOOK_DIR = Path(__file__).resolve().parent.parent / "notebooks"
NOTEBOOKS = sorted(NOTEBOOK_DIR.glob("*.ipynb"))
pytestmark = pytest.mark.slow  # tens of seconds each: behind the marker, run by .ci/run
CELL_TIMEOUT = 300  # s per cell
KERNEL_NAME = "python3"


class ThisPythonKernelSpecManager(KernelSpecManager):
    """Resolve the kernel name to an IPython kernel run by the interpreter running the tests."""

    def get_kernel_spec(self, kernel_name: str) -> KernelSpec:
        """This interpreter's IPython kernel, whatever the name."""
        return KernelSpec(argv=[sys.executable, "-m", "ipykernel_launcher", "-f",
                                "{connection_file}"],
                          display_name=f"Python 3 ({sys.executable})", language="python",
                          name=kernel_name)


@pytest.fixture
def isolated_env(tmp_path, monkeypatch):
    """Working directory and Jupyter/IPython/matplotlib directories inside tmp_path.

    Set in the test process too: the kernel manager writes the connection file to the
    runtime directory, and the kernel inherits the environment.
    """
    for var, sub in (("IPYTHONDIR", "ipython"), ("JUPYTER_RUNTIME_DIR", "jupyter-runtime"),
                     ("JUPYTER_DATA_DIR", "jupyter-data"), ("JUPYTER_CONFIG_DIR", "jupyter-config"),
                     ("MPLCONFIGDIR", "mpl"), ("XDG_CACHE_HOME", "xdg-cache")):
        path = tmp_path / sub
        path.mkdir()
        monkeypatch.setenv(var, str(path))
    if not os.environ.get("GAITOPT_CACHE_DIR"):  # conftest normally sets a session-wide one
        monkeypatch.setenv("GAITOPT_CACHE_DIR", str(tmp_path / "gaitopt-cache"))
    monkeypatch.setenv("MPLBACKEND", "Agg")
    monkeypatch.setenv("PYDEVD_DISABLE_FILE_VALIDATION", "1")  # quiet debugpy warning
    workdir = tmp_path / "work"
    workdir.mkdir()
    return workdir


def run_notebook(nb, workdir: Path):
    """Execute a notebook in place; raise if a cell raises or any output is an error."""
    km = KernelManager(kernel_name=KERNEL_NAME, kernel_spec_manager=ThisPythonKernelSpecManager())
    client = nbclient.NotebookClient(nb, km=km, kernel_name=KERNEL_NAME, timeout=CELL_TIMEOUT,
                                     resources={"metadata": {"path": str(workdir)}})
    client.execute()
    # An exception raised while rendering a figure (matplotlib's inline backend, after the
    # cell's code has finished) is recorded as an error output without failing the cell.
    for i, cell in enumerate(nb.cells):
        for out in cell.get("outputs", []):
            if out.get("output_type") == "error":
                raise AssertionError(f"cell {i} has an error output: {out.get('ename')}: "
                                     f"{out.get('evalue')}")
    return nb


def test_kernel_is_this_python(isolated_env):
    """The notebooks run in the interpreter and environment of the tests."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell(
        "import os, sys, gaitopt\nprint(sys.executable)\nprint(sys.prefix)\nprint(os.getcwd())")])
    run_notebook(nb, isolated_env)
    lines = nb.cells[0].outputs[0]["text"].split()
    assert lines == [sys.executable, sys.prefix, str(isolated_env)]


def test_a_failing_cell_fails(isolated_env):
    """The runner reports an exception in a cell."""
    nb = nbformat.v4.new_notebook(cells=[nbformat.v4.new_code_cell("x = 1"),
                                         nbformat.v4.new_code_cell("raise ValueError('boom')")])
    with pytest.raises(nbclient.exceptions.CellExecutionError, match="boom"):
        run_notebook(nb, isolated_env)


@pytest.mark.parametrize("path", NOTEBOOKS, ids=[p.name for p in NOTEBOOKS])
def test_notebook_runs(path, isolated_env):
    """The notebook executes top to bottom with no cell raising."""
    nb = nbformat.read(path, as_version=4)
    run_notebook(nb, isolated_env)
