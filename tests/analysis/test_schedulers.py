"""The scheduler table: one row per policy, each row checked against the exact simulator.

Every :class:`~metah_py.model.policy.Policy` has a :class:`Scheduler`; the policy-level
entry points (``breakdown``, ``sensitivity``, ``explain``, ``limited_schedulable``) and the
system analysis reach the analyses only through it. The simulator takes only the dispatch
rule from the row (the definition of the policy); its engine shares no code with the
analyses, so it stays the independent oracle.
"""

from __future__ import annotations

import os
from dataclasses import replace
from itertools import pairwise

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import (
    Policy,
    Task,
    TaskSet,
    breakdown,
    explain,
    sensitivity,
    simulate,
)
from metah_py.analysis.limited import limited_schedulable
from metah_py.analysis.report import ResponseKind
from metah_py.analysis.schedulers import SCHEDULERS, Dispatch, Scheduler, scheduler
from metah_py.model import Scheduling
from tests.analysis._strategies import sim_feasible, tasksets

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "100"))
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


def test_one_row_per_policy() -> None:
    assert set(SCHEDULERS) == set(Policy)
    for policy, row in SCHEDULERS.items():
        assert isinstance(row, Scheduler)
        assert row.policy is policy
        assert scheduler(policy) is row
        want = Dispatch.PRIORITY if policy.is_fixed_priority else Dispatch.DEADLINE
        assert row.dispatch is want


def test_model_and_analysis_share_one_enum() -> None:
    # the model's former name is an alias: one concept, one type
    assert Scheduling is Policy
    assert Policy("rate_monotonic") is Policy.RATE_MONOTONIC
    assert [p.short for p in Policy] == ["rm", "dm", "fp", "edf"]


@st.composite
def any_policy_set(draw: st.DrawFn) -> TaskSet:
    policy = draw(st.sampled_from(list(Policy)))
    deadlines = draw(st.sampled_from(["implicit", "constrained", "arbitrary"]))
    ts = draw(tasksets(Policy.DEADLINE_MONOTONIC, deadlines=deadlines, overhead=True))
    if policy is Policy.FIXED_PRIORITY:
        prios = draw(st.permutations(range(len(ts.tasks))))
        return TaskSet(tuple(replace(t, priority=p) for t, p in zip(ts.tasks, prios,
                                                                    strict=True)), policy)
    return ts.with_policy(policy)


@FAST
@given(any_policy_set())
def test_every_row_agrees_with_the_simulator(ts: TaskSet) -> None:
    row = SCHEDULERS[ts.policy]
    why = row.explain(ts)
    oracle = sim_feasible(ts)
    assert row.feasible(ts) == why.schedulable == oracle
    # the policy-level entry points are the table's
    assert explain(ts) == why
    assert breakdown(ts) == row.breakdown(ts)
    assert sensitivity(ts) == row.sensitivity(ts)
    sim = simulate(ts, record=False)
    responses = row.responses(ts, why)
    assert list(responses) == [t.name for t in ts.tasks]
    for t, s in zip(ts.tasks, sim.stats, strict=True):
        r = responses[t.name]
        assert (r.rank is not None) == ts.policy.is_fixed_priority
        if r.response_ns is None:
            assert r.kind is not ResponseKind.COMPUTED
            continue
        # never optimistic: the bound covers every simulated job (exact for FP, U <= 1)
        assert s.max_response_ns is not None and s.max_response_ns <= r.response_ns
        if ts.policy.is_fixed_priority:
            assert r.response_ns == s.max_response_ns


@FAST
@given(any_policy_set(), st.data())
def test_limited_rows_are_consistent(ts: TaskSet, data: st.DataObject) -> None:
    # each job split into random non-preemptive chunks summing to its wcet
    chunks = []
    for t in ts.tasks:
        cuts = sorted(data.draw(st.lists(st.integers(0, t.wcet_ns), max_size=3)))
        points = [0, *cuts, t.wcet_ns]
        chunks.append([b - a for a, b in pairwise(points)])
    row = SCHEDULERS[ts.policy]
    lim = row.limited(ts, chunks)
    assert limited_schedulable(ts, chunks) == lim.feasible
    assert set(lim.responses) == set(lim.blocking_ns) == {t.name for t in ts.tasks}
    if lim.feasible:
        for t in ts.tasks:
            bound, _ = lim.responses[t.name]
            assert bound is not None and bound <= t.deadline_ns
        if not ts.policy.is_fixed_priority:
            # limited-preemptive EDF needs the fully preemptive demand test to hold
            # (Baruah 2005); FP with deferred preemption can schedule more, no check there
            assert row.feasible(ts)


def test_edf_responses_have_no_rank() -> None:
    ts = TaskSet((Task("a", 4, 4, 1), Task("b", 6, 6, 2)), Policy.EDF)
    row = SCHEDULERS[Policy.EDF]
    responses = row.responses(ts, row.explain(ts))
    assert {r.kind for r in responses.values()} == {ResponseKind.COMPUTED}
    assert all(r.rank is None for r in responses.values())
