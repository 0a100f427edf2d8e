"""Release jitter (``jitter => T;``) in the exact analyses, checked against an exhaustive
brute force (:mod:`tests.analysis._jitter_bf`) that explores every first arrival and
every release delay of every job, so the worst case is reached by construction.

* FP: RTA with jitter (Tindell, Burns & Wellings 1994) equals the brute-force worst
  response from arrival, for any deadlines; the verdicts agree (a level with jitter at
  ``U = 1`` is reported "not computed": only the safe direction is checked there).
* EDF: the demand test with jitter (Spuri 1996) says feasible iff no behaviour misses.
"""

from __future__ import annotations

import os
from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, edf_demand_test, response_times, simulate
from metah_py.analysis._kernel import Demand
from metah_py.analysis.audsley import audsley
from metah_py.analysis.breakdown import breakdown
from metah_py.analysis.edf import EdfStatus
from metah_py.analysis.rta import ResponseStatus, fp_schedulable
from metah_py.analysis.scaling import LimitStatus
from metah_py.analysis.sensitivity import sensitivity
from tests.analysis._jitter_bf import BfResult, BfTask, explore

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "60"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def jitter_sets(draw: st.DrawFn, policy: Policy) -> TaskSet:
    n = draw(st.integers(1, 3))
    tasks = []
    for i in range(n):
        t = draw(st.integers(2, 7))
        c = draw(st.integers(1, min(3, t)))
        d = draw(st.integers(1, 2 * t))
        j = draw(st.integers(0, t + 1))
        tasks.append(Task(f"t{i}", t, d, c, jitter_ns=j, priority=draw(st.integers(0, 9))))
    # keep U <= 1 (the brute force's state space stays finite and small)
    while sum(Fraction(x.cost_ns, x.period_ns) for x in tasks) > 1:
        tasks.pop()
    return TaskSet(tuple(tasks), policy)


def _bf(ts: TaskSet, edf: bool) -> tuple[int, BfResult]:
    rank = [0] * len(ts.tasks)
    for r, idx in enumerate(ts.order):
        rank[idx] = r
    cap = max(t.deadline_ns for t in ts.tasks) + 3 * max(t.period_ns + t.jitter_ns
                                                           for t in ts.tasks)
    res = explore([BfTask(t.period_ns, t.deadline_ns, t.cost_ns, t.jitter_ns)
                   for t in ts.tasks], edf, rank, cap)
    return cap, res


@SETTINGS
@given(jitter_sets(Policy.FIXED_PRIORITY) | jitter_sets(Policy.DEADLINE_MONOTONIC))
def test_fp_rta_with_jitter_equals_brute_force(ts: TaskSet) -> None:
    cap, bf = _bf(ts, edf=False)
    rta = response_times(ts)
    pruned = any(bf.over_cap)
    for i, r in enumerate(rta.responses):
        seen = bf.max_response[i]
        if r.response_ns is None:
            continue  # unbounded / not computed: a pessimistic verdict, nothing to check
        # safety: no behaviour exceeds the analysed bound
        assert seen <= r.response_ns, (r.task, seen, r.response_ns)
        if r.response_ns <= cap:
            assert not bf.over_cap[i]
        # exactness: the bound is reached (when no branch was cut at the cap)
        if not pruned:
            assert seen == r.response_ns, (r.task, seen, r.response_ns)
    ok = fp_schedulable(ts)
    assert ok == rta.schedulable
    if ok:
        assert not bf.miss
    elif all(r.status is not ResponseStatus.ITERATION_CAP for r in rta.responses):
        assert bf.miss


@SETTINGS
@given(jitter_sets(Policy.EDF))
def test_edf_demand_with_jitter_equals_brute_force(ts: TaskSet) -> None:
    _, bf = _bf(ts, edf=True)
    res = edf_demand_test(ts)
    if res.feasible:
        assert not bf.miss
    elif res.status is not EdfStatus.ITERATION_CAP:
        assert bf.miss


def test_tindell_style_hand_example() -> None:
    # hp: T=4, C=1, J=2; low: T=10, C=3, J=1, D=10. Level 2 first job:
    # w = 3 + ceil((w + 2) / 4) * 1 -> w=4: 3+2=5; w=5: 3+2=5 -> R = 5 + J_low = 6.
    ts = TaskSet((Task("hi", 4, 4, 1, jitter_ns=2), Task("lo", 10, 10, 3, jitter_ns=1)))
    r = response_times(ts)
    assert r.of("hi").response_ns == 3  # its own C plus its own jitter
    lo = r.of("lo")
    assert lo.response_ns == 6 and lo.completion_ns == 5
    assert [(i.task, i.jobs) for i in lo.interference] == [("hi", 2)]
    # the jitter-free answer is smaller: jitter is never ignored
    ts0 = TaskSet((Task("hi", 4, 4, 1), Task("lo", 10, 10, 3)))
    assert response_times(ts0).of("lo").response_ns == 4


def test_jitter_at_full_utilization_is_not_computed() -> None:
    ts = TaskSet((Task("a", 2, 4, 1, jitter_ns=1), Task("b", 4, 8, 2)))
    r = response_times(ts).of("b")
    assert r.response_ns is None and r.status is ResponseStatus.ITERATION_CAP
    assert not fp_schedulable(ts)


def test_edf_jitter_at_deadline_is_infeasible() -> None:
    ts = TaskSet((Task("a", 10, 3, 1, jitter_ns=3), Task("b", 10, 10, 1)), Policy.EDF)
    res = edf_demand_test(ts)
    assert not res.feasible and res.first_violation is not None
    assert res.first_violation.jobs == (("a", 1),)


def test_breakdown_and_sensitivity_with_jitter() -> None:
    ts = TaskSet((Task("a", 10, 10, 1, jitter_ns=2), Task("b", 20, 20, 3)))
    bd = breakdown(ts)
    assert bd.status is LimitStatus.BOUNDED and bd.scaling_factor is not None
    assert not bd.exact and bd.scaling_factor > 1
    sens = {s.task: s for s in sensitivity(ts)}
    # a alone allows D - J = 8, but b then needs w = 3 + ceil((w + 2) / 10) C_a <= 20:
    # C_a = 8 gives w = 27 (miss), C_a = 7 gives w = 17
    assert sens["a"].status is LimitStatus.BOUNDED and sens["a"].max_wcet_ns == 7
    assert sens["b"].max_wcet_ns is not None and sens["b"].max_wcet_ns > 3
    # Audsley uses the jitter-aware test: a jitter-heavy task must go on top
    ts2 = TaskSet((Task("x", 10, 10, 4), Task("y", 100, 7, 2, jitter_ns=5)),
                  Policy.RATE_MONOTONIC)
    assert not fp_schedulable(ts2)
    pa = audsley(ts2)
    assert pa.feasible and pa.names == ("y", "x")


@settings(SETTINGS, max_examples=max(1, EXAMPLES // 2))
@given(jitter_sets(Policy.DEADLINE_MONOTONIC) | jitter_sets(Policy.EDF))
def test_sensitivity_with_jitter_is_exact_against_brute_force(ts: TaskSet) -> None:
    edf = ts.policy is Policy.EDF
    for s in sensitivity(ts):
        if s.max_wcet_ns is None:
            continue
        k = ts.index(s.task)

        def with_c(c: int, k: int = k) -> TaskSet:
            return ts.with_tasks([t.with_wcet(c) if i == k else t
                                  for i, t in enumerate(ts.tasks)])

        if with_c(s.max_wcet_ns).tasks[k].cost_ns > 0:  # (the brute force needs work)
            _, at = _bf(with_c(s.max_wcet_ns), edf)
            assert not at.miss, s  # the limit is schedulable in every behaviour ...
        over = with_c(s.max_wcet_ns + 1)
        # (above 100 % the brute force's state space explodes; the analysis is exact there
        # for a simple reason: the backlog grows)
        if over.tasks[k].cost_ns <= over.tasks[k].deadline_ns and over.utilization < 1:
            _, past = _bf(over, edf)
            assert past.miss, s  # ... and one more ns of work misses in some behaviour


@pytest.mark.parametrize("n", [5, 40])
def test_demand_kernel_with_jitter_numpy_and_python_agree(n: int) -> None:
    pairs = [(7 + 3 * i, 1 + i % 4) for i in range(n)]
    jit = [i % 5 for i in range(n)]
    d = Demand(pairs, jit)
    for w in (1, 9, 100, 12345):
        expected = sum(-(-(w + j) // t) * c for (t, c), j in zip(pairs, jit, strict=True))
        assert d(w, n) == expected
        assert d.jobs(w, n) == [-(-(w + j) // t) for (t, _), j in zip(pairs, jit, strict=True)]


@SETTINGS
@given(jitter_sets(Policy.DEADLINE_MONOTONIC), st.data())
def test_simulated_jitter_pattern_within_rta(ts: TaskSet, data: st.DataObject) -> None:
    delays = data.draw(st.lists(st.integers(0, 8), min_size=64, max_size=64))
    res = simulate(ts, 4 * ts.hyperperiod_ns,
                   release_delay=lambda i, k: delays[(i * 13 + k) % 64])
    rta = response_times(ts)
    for st_, r in zip(res.stats, rta.responses, strict=True):
        if r.response_ns is not None and st_.max_response_ns is not None:
            assert st_.max_response_ns <= r.response_ns
