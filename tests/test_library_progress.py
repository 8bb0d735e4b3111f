"""The gait library's progress bar is sized to the whole build (issue 21): every solve is a
unit, the cold ones, both passes of neighbour re-solves and the slower fractions."""

from __future__ import annotations

import pytest

from gaitopt.plan.library import REFINE_PASSES, GaitLibrary


@pytest.mark.slow
def test_the_bar_counts_every_solve_and_moves_forward():
    calls: list[tuple[int, int, str]] = []
    headings, fractions = (-180.0, -90.0, 0.0, 90.0), (1.0, 0.6)
    lib = GaitLibrary(headings_deg=headings, fractions=fractions, cache=False, compiled=False,
                      progress=lambda d, t, s: calls.append((d, t, s)))
    H, F = len(headings), len(fractions)
    total = H + REFINE_PASSES * 2 * H + H * (F - 1)
    bar = [c for c in calls if c[1] == total]
    assert bar and len(bar) == total + 1, "one call per solve, then done"
    done = [d for d, _, _ in bar]
    assert done == sorted(done) and done[0] == 0 and done[-1] == total
    assert sum("neighbours" in s for _, _, s in bar) == REFINE_PASSES * 2 * H
    assert all(e.ok for e in lib.entries.values())
