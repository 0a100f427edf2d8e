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


def _every_instant(a: list[int], b: list[int], periods: list[int], deadline: int, r: int,
                   cap: Fraction | None) -> Fraction:
    """Independent of the scheduling points: Lehoczky's condition at every integer
    instant ``t`` of ``(0, D]`` (the first job meets its deadline iff some ``t`` has
    ``C_r(lam) + sum_j ceil(t/T_j) C_j(lam) <= t``), so the limit is the largest
    ``(t - B(t)) / A(t)``, capped by the level utilization and by ``cap``."""
    best = None
    for t in range(1, deadline + 1):
        big_a = a[r] + sum(-(-t // periods[j]) * a[j] for j in range(r))
        big_b = b[r] + sum(-(-t // periods[j]) * b[j] for j in range(r))
        g = Fraction(t - big_b, big_a)
        best = g if best is None or g > best else best
    assert best is not None
    ua = sum(Fraction(a[j], periods[j]) for j in range(r + 1))
    ub = sum(Fraction(b[j], periods[j]) for j in range(r + 1))
    out = min(best, (1 - ub) / ua)
    return out if cap is None else min(out, cap)


@st.composite
def wide_levels(draw: st.DrawFn) -> tuple[list[int], list[int], list[int], int, int]:
    """Levels with short periods next to a long one (many releases per interferer), as a
    period ratio of 10^6 gives, at a size an exhaustive oracle can follow."""
    n = draw(st.integers(2, 7))
    periods = sorted(draw(st.integers(1, 60)) for _ in range(n - 1))
    periods.append(draw(st.integers(max(periods), 400)))
    a = [draw(st.integers(0, 8)) for _ in range(n)]
    b = [draw(st.integers(0, 2)) for _ in range(n)]
    r = n - 1
    a[r] = draw(st.integers(1, 30))
    return a, b, periods, draw(st.integers(1, periods[r])), r


@settings(max_examples=EXAMPLES, deadline=None)
@given(wide_levels(), st.integers(1, 64),
       st.one_of(st.none(), st.fractions(Fraction(0), Fraction(2), max_denominator=40)),
       st.sampled_from([Fraction(0), Fraction(0), Fraction(1, 4)]))
def test_windows_of_releases_equal_sweep_and_every_instant(
        level: tuple[list[int], list[int], list[int], int, int], chunk: int,
        cap: Fraction | None, lower: Fraction) -> None:
    """Windows of ``chunk`` releases (many windows, skipped ones, the early stop at the
    bound) give the sweep's ParamLimit, and its value is the exhaustive one."""
    a, b, periods, deadline, r = level
    hp = [j for j in range(r) if a[j] or b[j]]
    fast = scaling._fp_level_limit_points(a, b, periods, deadline, r, hp, cap, lower, chunk)
    sweep = scaling._fp_level_limit(a, b, periods, deadline, r, cap, lower,
                                    scaling.DEFAULT_MAX_POINTS, scaling.DEFAULT_MAX_JOBS)
    if fast is None:
        assert not hp
        return
    assert fast == sweep
    exact = _every_instant(a, b, periods, deadline, r, cap)
    if fast.status is scaling.LimitStatus.BOUNDED:
        assert fast.value == exact
    else:
        assert fast.status is scaling.LimitStatus.INFEASIBLE and exact < lower


@settings(max_examples=max(EXAMPLES // 3, 20), deadline=None)
@given(wide_levels(), st.integers(1, 64))
def test_level_past_the_reduced_set_is_answered_in_windows(
        level: tuple[list[int], list[int], list[int], int, int], chunk: int) -> None:
    """The route of a 10^6 period ratio, with the thresholds made small: more releases
    than ``prune_above``, a reduced set that gives up (past its points: ``None``), and
    the windows answer what the sweep answers."""
    a, b, periods, deadline, r = level
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(scaling, "fp_level_limit_pruned", lambda *args, **kw: None)
        got = scaling.fp_level_limit(a, b, periods, deadline, r, prune_above=0,
                                     vector_above=0, vector_chunk=chunk)
    sweep = scaling.fp_level_limit(a, b, periods, deadline, r, prune_above=10**12,
                                   vector_above=10**12)
    assert got == sweep


def test_too_many_releases_leave_it_to_the_sweep() -> None:
    a, b, periods = [2, 1], [0, 0], [3, 1000]  # 334 releases before D, U bound not binding
    assert scaling._fp_level_limit_points(a, b, periods, 1000, 1, [0], None, Fraction(0),
                                          10, max_points=333) is None
    got = scaling._fp_level_limit_points(a, b, periods, 1000, 1, [0], None, Fraction(0),
                                         10, max_points=334)
    assert got == scaling._fp_level_limit(a, b, periods, 1000, 1, None, Fraction(0),
                                          scaling.DEFAULT_MAX_POINTS,
                                          scaling.DEFAULT_MAX_JOBS)
    assert got is not None and got.value == Fraction(999, 667) and got.point_ns == 999
