"""Exact EDF response times (Spuri 1996) against an independent brute-force EDF simulator.

The simulator below shares no code with the analysis: it plays one concrete release pattern
event by event in integer time and reports the largest response of one task.  For task
``i`` it tries every pattern "all other tasks released at 0 and then periodically, task
``i`` released at ``phase`` and then periodically" for ``phase`` in ``[0, H)``.  Every such
(truncated) pattern is a legal sporadic arrival sequence, so its responses are lower bounds
of the true worst case; the pattern of Spuri's proof (the other tasks synchronous, the job
under analysis at ``a``, the earlier jobs of ``i`` at ``a - T_i, a - 2 T_i, ...``, i.e.
``phase = a mod T_i``) is among them and its critical job completes inside the synchronous
busy period ``L <= H``.  Hence ``analysis == max over the phases`` is the exactness claim.

Ties between equal absolute deadlines: the analysis lets the job under analysis lose them,
so the simulator breaks ties against task ``i`` (then by task index, then release).
"""

from __future__ import annotations

import dataclasses
import heapq
import random
from fractions import Fraction
from math import lcm

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.edf_response import (
    EdfResponseStatus,
    edf_response_times,
)
from metah_py.analysis.taskset import Policy, Task, TaskSet


def _simulate(tasks: list[tuple[int, int, int]], i: int, phase: int, horizon: int, *,
              i_loses_ties: bool = True, offsets: list[int] | None = None) -> int:
    """Largest response of a job of task ``i`` under preemptive EDF, integer time.

    ``tasks`` are ``(T, D, C)``.  Task ``i`` is released at ``phase + k T_i``, every other
    task at ``k T_j`` (or at ``offsets[j] + k T_j``); only releases ``< horizon`` happen,
    and the simulation runs until all released work is done.  Event-driven: the running
    job is the pending job with the smallest key until it finishes or the next release
    arrives.
    """
    first = [phase if j == i else (offsets[j] if offsets else 0) for j in range(len(tasks))]
    releases = sorted((r, j) for j, (t, _, _) in enumerate(tasks)
                      for r in range(first[j], horizon, t))
    ready: list[tuple[int, int, int, int, int]] = []
    left: dict[int, int] = {}
    now = nxt = worst = seq = 0
    while nxt < len(releases) or ready:
        if not ready and now < releases[nxt][0]:
            now = releases[nxt][0]
        while nxt < len(releases) and releases[nxt][0] <= now:
            r, j = releases[nxt]
            nxt += 1
            _, d, c = tasks[j]
            if c == 0:
                continue  # needs no processor: completes at its release (response 0)
            tie = (1 if i_loses_ties else -1) if j == i else 0
            heapq.heappush(ready, (r + d, tie, j, r, seq))
            left[seq] = c
            seq += 1
        if not ready:
            continue
        _, _, j, r, s = ready[0]
        run = left[s] if nxt == len(releases) else min(left[s], releases[nxt][0] - now)
        now += run
        left[s] -= run
        if left[s] == 0:
            heapq.heappop(ready)
            if j == i:
                worst = max(worst, now - r)
    return worst


def _brute_worst(tasks: list[tuple[int, int, int]], i: int) -> int:
    h = lcm(*(t for t, _, _ in tasks))
    return max(_simulate(tasks, i, phase, phase + h) for phase in range(h))


def _taskset(tasks: list[tuple[int, int, int]]) -> TaskSet:
    return TaskSet(tuple(Task(f"t{k}", t, d, c) for k, (t, d, c) in enumerate(tasks)),
                   Policy.EDF)


# Periods divide 120, so the hyperperiod (and the phase range) stays <= 120.
_PERIODS = (1, 2, 3, 4, 5, 6, 8, 10, 12, 15, 20)


@st.composite
def _small_sets(draw: st.DrawFn) -> list[tuple[int, int, int]]:
    """1-4 tasks, U <= 1 (often exactly 1), deadlines below, at and beyond the period."""
    n = draw(st.integers(1, 4))
    budget = Fraction(1)
    out = []
    for _ in range(n):
        t = draw(st.sampled_from(_PERIODS))
        d = draw(st.integers(1, 2 * t + 4))
        c = draw(st.integers(0, int(budget * t)))
        budget -= Fraction(c, t)
        out.append((t, d, c))
    return draw(st.permutations(out))


# ---------------------------------------------------------------------------------------
# Hand-computed examples


def test_sporadic_worst_case_is_not_the_synchronous_release() -> None:
    # a = (T 4, D 1, C 1), b = (T 4, D 2, C 3); U = 1/4 + 3/4 = 1.
    # L: w = 4 -> ceil(4/4) 1 + ceil(4/4) 3 = 4, so L = 4.
    # Task a, D_a = 1: A = {4k} u {4k + 2 - 1} cap [0, 4) = {0, 1}.
    #   a=0: d = 1, b excluded (D_b = 2 > 1): w = 1, R = 1 (the synchronous release).
    #   a=1: d = 2, b included: w = 1 + min(ceil(w/4), 1 + 0) 3 -> 1, 4, 4; R = 4 - 1 = 3.
    #   (b released at 0 runs [0, 3), a released at 1 with the same deadline 2 loses the
    #   tie and runs [3, 4).)  R_a = 3 at a = 1, window 4.
    # Task b, D_b = 2: A = {4k} u {4k + 1 - 2} cap [0, 4) = {0, 3}.
    #   a=0: d = 2: w = 3 + min(ceil(w/4), 1) 1 -> 3, 4, 4; R = 4.
    #   a=3: d = 5: w = 3 + min(ceil(w/4), 2) 1 -> 3, 4, 4; R = max(3, 4 - 3) = 3.
    #   R_b = 4 at a = 0.
    res = edf_response_times(_taskset([(4, 1, 1), (4, 2, 3)]))
    a, b = res.responses
    assert res.busy_period_ns == 4
    assert (a.response_ns, a.critical_offset_ns, a.busy_window_ns, a.own_jobs) == (3, 1, 4, 1)
    assert [(x.task, x.jobs, x.total_ns) for x in a.interference] == [("t1", 1, 3)]
    assert (b.response_ns, b.critical_offset_ns, b.busy_window_ns) == (4, 0, 4)
    assert not a.schedulable and a.lateness_ns == 2
    assert not b.schedulable and b.lateness_ns == 2
    assert res.misses == (a, b)
    tasks = [(4, 1, 1), (4, 2, 3)]
    assert _simulate(tasks, 0, 0, 8) == 1  # the synchronous release is not the worst case
    assert _brute_worst(tasks, 0) == 3
    assert _brute_worst(tasks, 1) == 4
    assert not edf_demand_test(_taskset(tasks)).feasible


def test_ties_go_against_the_task_under_analysis() -> None:
    # Two identical tasks (T = D = 2, C = 1), U = 1: the job that loses the tie at the common
    # deadline 2 completes at 2.  The analysis assumes it loses (safe): R = 2 = D for both.
    tasks = [(2, 2, 1), (2, 2, 1)]
    res = edf_response_times(_taskset(tasks))
    assert [r.response_ns for r in res.responses] == [2, 2]
    assert res.schedulable
    assert _brute_worst(tasks, 0) == 2
    # A scheduler that favoured task 0 would give it 1 (<= the analysis, as claimed).
    assert _simulate(tasks, 0, 0, 2, i_loses_ties=False) == 1


def test_deadline_beyond_period_later_job_is_worst() -> None:
    # x = (T 3, D 6, C 2), y = (T 6, D 6, C 2); U = 2/3 + 1/3 = 1, L = 6.
    # Task x, D_x = 6: A = {0, 3} (own releases; y gives 6k + 6 - 6 = 0).
    #   a=0: d = 6: W = min(ceil(w/6), 1) 2; w = 2 + W -> 2, 4, 4; R = 4.
    #   a=3: d = 9: W = min(ceil(w/6), 1 + floor(3/6)) 2; w = 2*2 + W -> 4, 6, 6; R = 3.
    # Task y, D_y = 6: A = {0} u {3k + 6 - 6} = {0, 3}.
    #   a=0: d = 6: x jobs min(ceil(w/3), 1 + floor(0/3) = 1) 2; w = 2 + 2 = 4; R = 4.
    #   a=3: d = 9: x jobs min(ceil(w/3), 2) 2; w = 2 + x -> 2, 4, 6, 6; R = 6 - 3 = 3.
    tasks = [(3, 6, 2), (6, 6, 2)]
    res = edf_response_times(_taskset(tasks))
    x, y = res.responses
    assert (x.response_ns, x.critical_offset_ns, x.busy_window_ns) == (4, 0, 4)
    assert (y.response_ns, y.critical_offset_ns, y.busy_window_ns) == (4, 0, 4)
    assert [_brute_worst(tasks, i) for i in range(2)] == [4, 4]


def test_overload_is_unbounded() -> None:
    res = edf_response_times(_taskset([(4, 4, 3), (4, 8, 2)]))
    assert res.busy_period_ns is None
    assert all(r.status is EdfResponseStatus.UNBOUNDED and r.response_ns is None
               for r in res.responses)
    assert not res.schedulable


def test_cap_is_pessimistic() -> None:
    tasks = [(7, 7, 3), (11, 20, 4), (13, 5, 2)]
    assert edf_response_times(_taskset(tasks)).schedulable
    capped = edf_response_times(_taskset(tasks), max_points=2)
    assert all(r.status is EdfResponseStatus.ITERATION_CAP and r.response_ns is None
               for r in capped.responses)
    assert not capped.schedulable


def test_zero_cost_and_empty() -> None:
    res = edf_response_times(_taskset([(5, 3, 0), (4, 4, 4)]))
    z, f = res.responses
    assert z.response_ns == 0 and z.schedulable
    assert f.response_ns == 4 and f.interference == ()
    assert edf_response_times(_taskset([(5, 3, 0)])).responses[0].response_ns == 0
    assert edf_response_times(_taskset([])).responses == ()


def test_overhead_counts_and_results_are_frozen() -> None:
    ts = TaskSet((Task("a", 10, 10, 2, overhead_ns=1), Task("b", 20, 15, 5)), Policy.EDF)
    res = edf_response_times(ts)
    assert res.of("a").cost_ns == 3
    assert res.utilization == Fraction(3, 10) + Fraction(5, 20)
    assert all(isinstance(r.response_ns, int) for r in res.responses)
    with pytest.raises(dataclasses.FrozenInstanceError):
        res.of("a").response_ns = 0  # type: ignore[misc]
    with pytest.raises(KeyError):
        res.of("nope")


# ---------------------------------------------------------------------------------------
# Property tests against the simulator


@settings(max_examples=150, deadline=None)
@given(_small_sets())
def test_analysis_equals_brute_force(tasks: list[tuple[int, int, int]]) -> None:
    res = edf_response_times(_taskset(tasks))
    for i, r in enumerate(res.responses):
        assert r.status is EdfResponseStatus.BOUNDED
        assert r.response_ns == _brute_worst(tasks, i), (tasks, i)
        assert r.response_ns >= _simulate(tasks, i, 0, lcm(*(t for t, _, _ in tasks)))
        if r.cost_ns:
            assert r.busy_window_ns is not None and r.critical_offset_ns is not None
            assert r.response_ns == max(r.cost_ns, r.busy_window_ns - r.critical_offset_ns)
            assert r.busy_window_ns <= (res.busy_period_ns or 0)
            own = r.own_jobs or 0
            assert r.busy_window_ns == own * r.cost_ns + sum(x.total_ns for x in
                                                             r.interference)
    assert res.schedulable == edf_demand_test(_taskset(tasks)).feasible


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 300), st.integers(1, 900), st.integers(0, 60)),
                min_size=1, max_size=12))
def test_schedulable_iff_processor_demand(raw: list[tuple[int, int, int]]) -> None:
    tasks = [(t, d, min(c, t)) for t, d, c in raw]
    while sum(Fraction(c, t) for t, _, c in tasks) > 1:
        k = max(range(len(tasks)), key=lambda j: tasks[j][2])
        t, d, c = tasks[k]
        tasks[k] = (t, d, c // 2)
    ts = _taskset(tasks)
    res = edf_response_times(ts)
    assert res.schedulable == edf_demand_test(ts).feasible
    for r in res.responses:
        assert r.response_ns is not None and r.response_ns >= r.cost_ns
        assert r.response_ns <= (res.busy_period_ns or 0)
        # Not better than one synchronous release of every task (a legal pattern).
        assert r.response_ns >= _simulate(tasks, r.index, 0, 1)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 40), st.integers(1, 100), st.integers(0, 12),
                          st.integers(0, 60)), min_size=1, max_size=7))
def test_upper_bound_under_arbitrary_offsets(raw: list[tuple[int, int, int, int]]) -> None:
    # Safety beyond Spuri's patterns: every task released at its own offset.
    tasks = [(t, d, min(c, t)) for t, d, c, _ in raw]
    while sum(Fraction(c, t) for t, _, c in tasks) > 1:
        k = max(range(len(tasks)), key=lambda j: tasks[j][2])
        t, d, c = tasks[k]
        tasks[k] = (t, d, c - 1)
    offsets = [o for *_, o in raw]
    res = edf_response_times(_taskset(tasks))
    for i, r in enumerate(res.responses):
        sim = _simulate(tasks, i, offsets[i], 300, offsets=offsets)
        assert r.response_ns is not None and sim <= r.response_ns, (tasks, offsets, i)


def test_hundred_tasks() -> None:
    # Large periods (1 ms .. 1 s in ns), U close to 1: the busy period holds ~10^5 jobs.
    rng = random.Random(7)
    weights = [rng.random() for _ in range(100)]
    tasks = []
    for k, wgt in enumerate(weights):
        t = int(10 ** rng.uniform(6, 9))
        c = int(0.97 * wgt / sum(weights) * t)
        tasks.append(Task(f"t{k}", t, max(1, int(t * rng.uniform(0.3, 2.0))), c))
    ts = TaskSet(tuple(tasks), Policy.EDF)
    res = edf_response_times(ts)
    assert all(r.status is EdfResponseStatus.BOUNDED for r in res.responses)
    assert res.schedulable == edf_demand_test(ts).feasible
    assert all(r.cost_ns <= (r.response_ns or 0) <= (res.busy_period_ns or 0)
               for r in res.responses)
