"""The breakdown's vectorised level limit (issue 15: ``analyze`` of 1,000 processes spent
most of its analysis sweeping one level's ~150,000 scheduling points a heap step at a
time) against the sweep it replaces for big constrained levels: the same
:class:`ParamLimit` (value, binding point, job, status) on random levels, caps and lower
bounds. The sweep itself is held to the simulator by ``test_analysis_properties``."""

from __future__ import annotations

import importlib
import os
import sys
from fractions import Fraction

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

pytest.importorskip("numpy")
importlib.import_module("metah_py.analysis.scaling")
scaling = sys.modules["metah_py.analysis.scaling"]

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "300"))


@st.composite
def levels(draw: st.DrawFn) -> tuple[list[int], list[int], list[int], int, int]:
    n = draw(st.integers(2, 8))
    periods = [draw(st.integers(1, 200)) for _ in range(n)]
    a = [draw(st.integers(0, 30)) for _ in range(n)]
    b = [draw(st.integers(0, 3)) for _ in range(n)]
    r = n - 1
    a[r] = draw(st.integers(1, 30))
    deadline = draw(st.integers(1, periods[r]))
    return a, b, periods, deadline, r


@settings(max_examples=EXAMPLES, deadline=None)
@given(levels(), st.one_of(st.none(), st.fractions(Fraction(0), Fraction(4),
                                                   max_denominator=50)),
       st.sampled_from([Fraction(0), Fraction(0), Fraction(1, 3), Fraction(1)]))
def test_vectorised_level_equals_sweep(level: tuple[list[int], list[int], list[int], int, int],
                                       cap: Fraction | None, lower: Fraction) -> None:
    a, b, periods, deadline, r = level
    hp = [j for j in range(r) if a[j] or b[j]]
    fast = scaling._fp_level_limit_points(a, b, periods, deadline, r, hp, cap, lower)
    sweep = scaling._fp_level_limit(a, b, periods, deadline, r, cap, lower,
                                    scaling.DEFAULT_MAX_POINTS, scaling.DEFAULT_MAX_JOBS)
    if fast is None:
        assert not hp  # no interferer: nothing to build (a_r > 0 bounds lam, sums fit)
        return
    assert fast == sweep
