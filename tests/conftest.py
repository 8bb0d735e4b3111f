"""Test-session setup: every file the tests write goes to a temporary directory.

The compiled-model cache and matplotlib's config/cache are pointed at a fresh temporary
folder before anything is imported or compiled, and removed at the end.
"""

from __future__ import annotations

import os
import shutil
import tempfile

import pytest

_TMP = tempfile.mkdtemp(prefix="gaitopt-tests-")
os.environ["GAITOPT_CACHE_DIR"] = os.path.join(_TMP, "cache")
os.environ["MPLCONFIGDIR"] = os.path.join(_TMP, "mpl")
os.environ.setdefault("MPLBACKEND", "Agg")


def pytest_unconfigure(config):
    """Remove the session's temporary folder."""
    shutil.rmtree(_TMP, ignore_errors=True)


@pytest.fixture(scope="session")
def gait_library():
    """A coarse gait library (every 30 deg) of the paper's robot, built once per session
    into the session's temporary compile cache."""
    from gaitopt.plan.library import GaitLibrary

    return GaitLibrary(headings_deg=tuple(float(h) for h in range(-180, 180, 30)))
