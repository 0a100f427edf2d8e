"""Offsets: exact worst-case responses by simulating the offset pattern
(``metah_py.analysis.offsets``), against the independent tick simulator and the
synchronous analysis, and the fallbacks (which analysis was used, and why)."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, given, settings

from metah_py.analysis import Policy, Task, TaskSet, response_times
from metah_py.analysis.offsets import OffsetMethod, offset_responses
from tests.analysis._lock_sim import LockTask, lock_simulate
from tests.analysis._strategies import tasksets

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 3)
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@FAST
@given(tasksets(min_n=2, max_n=4, deadlines="arbitrary", offsets=True))
def test_exact_offset_responses_match_a_longer_brute_force_run(ts: TaskSet) -> None:
    """The claimed worst responses are attained, and never exceeded, by an independent
    simulation twice as long; they never exceed the synchronous analysis."""
    res = offset_responses(ts)
    if res.method is not OffsetMethod.EXACT_SIMULATION:
        return
    rank = {idx: r for r, idx in enumerate(ts.order)}
    tasks = [LockTask(t.period_ns, t.deadline_ns, ((t.cost_ns, None),), t.offset_ns, rank[i])
             for i, t in enumerate(ts.tasks)]
    o_max = max(t.offset_ns for t in ts.tasks)
    brute = lock_simulate(tasks, o_max + 4 * ts.hyperperiod_ns, "icpp").worst
    sync = response_times(ts)
    for (name, exact, _), b, s in zip(res.responses, brute, sync.responses, strict=True):
        assert exact == max(b, 0), (name, exact, b)
        assert s.response_ns is not None and exact <= s.response_ns


def test_staggered_processes_never_meet() -> None:
    """Two 4 ms processes every 10 ms, the second (higher priority: shorter deadline)
    offset by 5 ms: they never overlap, so each responds in 4 ms; the synchronous
    analysis (a safe bound) says 8 ms for ``a``, past its 7 ms deadline."""
    ms = 1_000_000
    ts = TaskSet((Task("a", 10 * ms, 7 * ms, 4 * ms),
                  Task("b", 10 * ms, 6 * ms, 4 * ms, offset_ns=5 * ms)),
                 Policy.RATE_MONOTONIC)
    assert response_times(ts).of("a").response_ns == 8 * ms
    res = offset_responses(ts)
    assert res.method is OffsetMethod.EXACT_SIMULATION
    assert [(n, r) for n, r, _ in res.responses] == [("a", 4 * ms), ("b", 4 * ms)]
    assert res.horizon_ns == 25 * ms and res.jobs == 5


def test_fallbacks_say_why() -> None:
    ts = TaskSet((Task("a", 10, 10, 4), Task("b", 10, 10, 4, offset_ns=5)),
                 Policy.RATE_MONOTONIC)
    assert offset_responses(ts.with_tasks([Task("a", 10, 10, 4), Task("b", 10, 10, 4)])
                            ).method is OffsetMethod.SYNCHRONOUS
    edf = offset_responses(ts.with_policy(Policy.EDF))
    assert edf.method is OffsetMethod.SYNCHRONOUS_BOUND and "EDF" in (edf.reason or "")
    big = offset_responses(ts, max_jobs=3)
    # too long a pattern: the offset transactions (a and b share the period)
    assert big.method is OffsetMethod.OFFSET_TRANSACTIONS and big.jobs == 5
    assert "5 jobs" in (big.reason or "")
    assert [r for _, r, _ in big.responses] == [4, 4]
