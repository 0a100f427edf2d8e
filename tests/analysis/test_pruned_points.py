"""The reduced scheduling-point set (Bini & Buttazzo 2004) against the full sweep of the
scheduling points, for breakdown-style and sensitivity-style affine costs: never above
it, equal under the theorem's premise, and the production path always equal to it."""

from __future__ import annotations

import os
from fractions import Fraction

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.breakdown import fp_breakdown
from metah_py.analysis.scaling import (
    LimitStatus,
    _fp_level_limit,
    fp_level_limit,
    fp_level_limit_pruned,
)
from metah_py.analysis.taskset import Policy, Task, TaskSet

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "400"))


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


def _first_job_by(costs: list[Fraction], periods: list[int], bound: int, r: int) -> bool:
    """Exact (fixed-point) test: level ``r``'s first job after the critical instant
    completes by ``bound`` (Joseph & Pandya 1986), in exact fractions."""
    w = sum(costs[: r + 1], Fraction(0))
    while w <= bound:
        if w == 0:
            return True
        nxt = costs[r] + sum((-(-w // periods[j]) * costs[j] for j in range(r)), Fraction(0))
        if nxt == w:
            return True
        w = nxt
    return False


@settings(max_examples=EXAMPLES, deadline=None)
@given(levels(), st.sampled_from([None, Fraction(1, 2), Fraction(3)]),
       st.sampled_from([Fraction(0), Fraction(1, 3)]))
def test_pruned_is_never_optimistic_and_exact_under_its_premise(
        level: tuple[list[int], list[int], list[int], int, int],
        cap: Fraction | None, lower: Fraction) -> None:
    """The reduced set is a subset of the scheduling points: its limit never exceeds the
    sweep's. Bini & Buttazzo's premise (every higher-priority level completes its first
    job within its period at the limit) makes it exact."""
    a, b, periods, deadline, r = level
    pruned = fp_level_limit_pruned(a, b, periods, deadline, r, cap=cap, lower=lower)
    sweep = _fp_level_limit(a, b, periods, deadline, r, cap, lower, 10**7, 10**5)
    assert pruned is not None
    if sweep.status is LimitStatus.INFEASIBLE:
        assert pruned.status is LimitStatus.INFEASIBLE
        return
    assert sweep.status is LimitStatus.BOUNDED and sweep.value is not None
    assert pruned.status is LimitStatus.INFEASIBLE or (
        pruned.value is not None and pruned.value <= sweep.value)
    costs = [ai * sweep.value + bi for ai, bi in zip(a, b, strict=True)]
    if all(_first_job_by(costs, periods, periods[j], j) for j in range(r)):
        assert (pruned.status, pruned.value) == (sweep.status, sweep.value)


@settings(max_examples=EXAMPLES, deadline=None)
@given(levels(), st.sampled_from([None, Fraction(1, 2), Fraction(3)]),
       st.sampled_from([Fraction(0), Fraction(1, 3)]))
def test_production_limit_equals_sweep(level: tuple[list[int], list[int], list[int], int, int],
                                       cap: Fraction | None, lower: Fraction) -> None:
    """What breakdown uses (reduced points forced on every level here) is the sweep's
    answer: the reduced answer is taken only when its premise is verified."""
    a, b, periods, deadline, r = level
    prod = fp_level_limit(a, b, periods, deadline, r, cap=cap, lower=lower, prune_above=0)
    sweep = fp_level_limit(a, b, periods, deadline, r, cap=cap, lower=lower,
                           prune_above=10**9)
    assert (prod.status, prod.value) == (sweep.status, sweep.value)


def test_seed_4_level_the_sweep_is_right() -> None:
    """The level ``pytest --hypothesis-seed=4`` found: C = (0, lam, 1, lam), T = (2, 2, 3,
    51), D = 51. At lam = 32/25 the exact response of the last task is 48 <= 51 (48 is a
    multiple of 2 and 3 but not in the reduced set {50, 51}), so the sweep's 32/25 is
    right and the reduced set's 33/26 pessimistic: level 2 (T = 3) cannot finish its
    first job by 3 at that lam, which breaks Bini & Buttazzo's premise."""
    a, b, periods, deadline, r = [0, 1, 0, 1], [0, 0, 1, 0], [2, 2, 3, 51], 51, 3
    pruned = fp_level_limit_pruned(a, b, periods, deadline, r)
    assert pruned is not None and pruned.value == Fraction(33, 26)
    lam = Fraction(32, 25)
    costs = [x * lam + y for x, y in zip(a, b, strict=True)]
    assert _first_job_by(costs, periods, deadline, r)
    assert not _first_job_by(costs, periods, periods[2], 2)
    assert not _first_job_by([x * (lam + Fraction(1, 10**6)) + y for x, y in zip(a, b,
                                                                                strict=True)],
                             periods, deadline, r)
    res = fp_level_limit(a, b, periods, deadline, r, prune_above=0)
    assert (res.status, res.value) == (LimitStatus.BOUNDED, lam)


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
