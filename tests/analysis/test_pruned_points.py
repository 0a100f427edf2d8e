"""The reduced scheduling-point set (Bini & Buttazzo 2004) gives exactly the limit of the
full sweep, for breakdown-style and sensitivity-style affine costs."""

from __future__ import annotations

from fractions import Fraction

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.breakdown import fp_breakdown
from metah_py.analysis.scaling import _fp_level_limit, fp_level_limit_pruned
from metah_py.analysis.taskset import Policy, Task, TaskSet


@st.composite
def levels(draw: st.DrawFn) -> tuple[list[int], list[int], list[int], int, int]:
    n = draw(st.integers(1, 6))
    periods = sorted(draw(st.lists(st.integers(2, 400), min_size=n, max_size=n)))
    a = [draw(st.integers(0, max(1, p // 3))) for p in periods]
    b = [draw(st.integers(0, 5)) for _ in periods]
    r = n - 1
    a[r] = max(1, a[r])
    deadline = draw(st.integers(1, periods[r]))
    return a, b, periods, deadline, r


@settings(max_examples=400, deadline=None)
@given(levels(), st.sampled_from([None, Fraction(1, 2), Fraction(3)]),
       st.sampled_from([Fraction(0), Fraction(1, 3)]))
def test_pruned_equals_sweep(level: tuple[list[int], list[int], list[int], int, int],
                             cap: Fraction | None, lower: Fraction) -> None:
    a, b, periods, deadline, r = level
    pruned = fp_level_limit_pruned(a, b, periods, deadline, r, cap=cap, lower=lower)
    sweep = _fp_level_limit(a, b, periods, deadline, r, cap, lower, 10**7, 10**5)
    assert pruned is not None
    assert (pruned.status, pruned.value) == (sweep.status, sweep.value)


def test_disharmonic_breakdown_is_fast_and_exact() -> None:
    """1 us next to ~10 s: the plain sweep would visit 10^7 points."""
    ts = TaskSet((Task("fast", 1_000, 1_000, 100), Task("slow", 9_999_991_000,
                                                         9_999_991_000, 10**9)),
                 Policy.RATE_MONOTONIC)
    bd = fp_breakdown(ts)
    # the slow task's best point is its deadline: alpha * (1e9 + 9999991 * 100) <= D,
    # the fast task's is alpha * 100 <= 1000; the smaller one binds.
    assert bd.scaling_factor == min(Fraction(9_999_991_000, 10**9 + 9_999_991 * 100),
                                    Fraction(1000, 100))
