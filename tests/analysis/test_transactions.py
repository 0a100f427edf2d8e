"""Offset transactions (``metah_py.analysis.transactions``): never below what a
brute-force simulation sees (exact offset pattern; random release jitter), never above the
synchronous analysis, a hand-worked example, and the choice of method in
``offset_responses`` (which, and why)."""

from __future__ import annotations

import os
import random
from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, response_times
from metah_py.analysis import offsets as offsets_mod
from metah_py.analysis.offsets import OffsetMethod, offset_responses
from metah_py.analysis.transactions import (
    TransactionBound,
    transaction_responses,
    transactions_of,
)
from tests.analysis._lock_sim import LockTask, lock_simulate
from tests.analysis._strategies import tasksets

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 3)
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


def _sync(ts: TaskSet) -> list[int | None]:
    return [r.response_ns for r in response_times(ts).responses]


@FAST
@given(tasksets(min_n=2, max_n=5, deadlines="arbitrary", offsets=True),
       st.sampled_from([Policy.RATE_MONOTONIC, Policy.DEADLINE_MONOTONIC]),
       st.sampled_from(["best", "period", "merged"]))
def test_transactions_lie_between_the_exact_pattern_and_synchronous_release(
        ts: TaskSet, policy: Policy, grouping: str) -> None:
    """For every process: exact offset pattern (an independent tick simulator over
    ``O_max + 4H``) <= offset transactions (each grouping) <= synchronous analysis."""
    ts = ts.with_policy(policy)
    rank = {idx: r for r, idx in enumerate(ts.order)}
    tasks = [LockTask(t.period_ns, t.deadline_ns, ((t.cost_ns, None),), t.offset_ns, rank[i])
             for i, t in enumerate(ts.tasks)]
    o_max = max(t.offset_ns for t in ts.tasks)
    brute = lock_simulate(tasks, o_max + 4 * ts.hyperperiod_ns, "icpp").worst
    bounds = transaction_responses(ts, grouping)
    for b, seen, sync in zip(bounds, brute, _sync(ts), strict=True):
        assert b.response_ns is not None
        assert b.response_ns >= seen, (b, seen)
        if grouping != "merged":  # merged alone may exceed it (its own other jobs)
            assert sync is None or b.response_ns <= sync, (b, sync)


def _jitter_sim(ts: TaskSet, releases: list[list[tuple[int, int]]], stop: int) -> list[int]:
    """Brute force, one tick at a time: preemptive fixed priority in ``ts.order``; job
    ``k`` of task ``i`` arrives at ``releases[i][k][0]`` and is ready from
    ``releases[i][k][1]``; jobs of a task run in arrival order. The worst response
    (completion - arrival) per task of the jobs completed by ``stop`` (-1: none)."""
    n = len(ts.tasks)
    rank = {idx: r for r, idx in enumerate(ts.order)}
    left = [[ts.tasks[i].cost_ns for _ in releases[i]] for i in range(n)]
    nxt = [0] * n  # first unfinished job per task
    worst = [-1] * n
    for now in range(stop):
        best = None
        for i in range(n):
            k = nxt[i]
            while k < len(releases[i]) and left[i][k] == 0 and releases[i][k][1] <= now:
                worst[i] = max(worst[i], now - releases[i][k][0])  # zero-cost job
                k += 1
            nxt[i] = k
            if k < len(releases[i]) and releases[i][k][1] <= now and (
                    best is None or rank[i] < rank[best]):
                best = i
        if best is None:
            continue
        k = nxt[best]
        left[best][k] -= 1
        if left[best][k] == 0:
            worst[best] = max(worst[best], now + 1 - releases[best][k][0])
            nxt[best] = k + 1
    return worst


@st.composite
def jittered(draw: st.DrawFn) -> TaskSet:
    base = draw(tasksets(min_n=2, max_n=4, deadlines="arbitrary", offsets=True,
                         max_u=Fraction(9, 10)))
    tasks = []
    for t in base.tasks:
        j = draw(st.sampled_from([0, 0, 1, t.period_ns // 2, t.period_ns, 2 * t.period_ns]))
        tasks.append(Task(t.name, t.period_ns, t.deadline_ns, t.wcet_ns, t.overhead_ns, None,
                          t.offset_ns, None, j))
    return TaskSet(tuple(tasks), base.policy)


@FAST
@given(jittered(), st.randoms(use_true_random=False),
       st.sampled_from(["best", "period", "merged"]))
def test_transactions_bound_every_jittered_release(ts: TaskSet, rnd: random.Random,
                                                   grouping: str) -> None:
    """With release jitter: no response seen under random releases inside the jitter
    (extremes favoured) exceeds the bound (each grouping), and no bound exceeds the
    synchronous one."""
    bounds = transaction_responses(ts, grouping)
    for b, sync in zip(bounds, _sync(ts), strict=True):
        assert b.response_ns is not None
        if grouping != "merged":
            assert sync is None or b.response_ns <= sync, (b, sync)
    h = ts.hyperperiod_ns
    span = max(t.offset_ns + t.jitter_ns for t in ts.tasks) + 3 * h
    stop = span + 2 * h + sum(t.jitter_ns for t in ts.tasks)
    for _ in range(3):
        releases = []
        for t in ts.tasks:
            rel, prev = [], 0
            k = 0
            while t.offset_ns + k * t.period_ns < span:
                a = t.offset_ns + k * t.period_ns
                d = rnd.choice([0, t.jitter_ns, t.jitter_ns, rnd.randint(0, t.jitter_ns)])
                prev = max(prev, a + d)  # in arrival order
                rel.append((a, prev))
                k += 1
            releases.append(rel)
        seen = _jitter_sim(ts, releases, stop)
        for b, s in zip(bounds, seen, strict=True):
            assert b.response_ns is not None and s <= b.response_ns, (b, s)


MS = 1_000_000


def _hand() -> TaskSet:
    return TaskSet((Task("a", 10 * MS, 10 * MS, 3 * MS),
                    Task("b", 10 * MS, 10 * MS, 3 * MS, offset_ns=5 * MS),
                    Task("c", 40 * MS, 40 * MS, 2 * MS)), Policy.RATE_MONOTONIC)


def test_hand_worked_transactions() -> None:
    """a and b (10 ms, 3 ms, offsets 0 and 5 ms) form one transaction, c (40 ms, 2 ms)
    another. b with the critical instant at its own release: a's next arrival is
    ``phi = 10 - (5 - 0) mod 10 = 5 ms`` away, so ``w = 3 + 3 ceil((w - 5)/10) = 3``
    and R_b = 3 ms (synchronous: 3 + 3 = 6 ms). c: the upper bound over the initiators
    a and b of ``W(t) = 3 (1 + ceil((t - 10)/10)) + 3 ceil((t - 5)/10)`` gives
    ``w = 2 + 3 = 5`` (at 5 ms b's job has not arrived): R_c = 5 ms (synchronous: 8 ms);
    the offset pattern attains all three (c's every job meets a's, never b's)."""
    ts = _hand()
    got = {b.task: (b.response_ns, b.initiator) for b in transaction_responses(ts)}
    assert got == {"a": (3 * MS, "a"), "b": (3 * MS, "b"), "c": (5 * MS, "c")}
    assert _sync(ts) == [3 * MS, 6 * MS, 8 * MS]
    exact = offset_responses(ts)
    assert exact.method is OffsetMethod.EXACT_SIMULATION
    assert [r for _, r, _ in exact.responses] == [3 * MS, 3 * MS, 5 * MS]
    assert [(g.period_ns, g.tasks) for g in transactions_of(ts, merged=False)] == [
        (10 * MS, ("a", "b")), (40 * MS, ("c",))]
    # merged: 40 ms holds a and b four times each and c once (9 members <= 64)
    assert [(g.period_ns, g.tasks) for g in transactions_of(ts)] == [
        (40 * MS, ("a", "b", "c"))]


def test_hand_worked_jitter() -> None:
    """b released up to 2 ms late. For b, initiator b (its job arriving at -2 ms,
    released at 0): a's next arrival is ``phi = 10 - (5 + 2) mod 10 = 3 ms`` away, so
    ``w = 3 + 3 ceil((w - 3)/10) = 3`` and R_b = 3 + 2 = 5 ms; initiator a leaves b's
    first arrival 5 ms after a busy period of 3 ms (no job). For c the initiators of
    {a, b} give ``W_a(5) = 3``, ``W_b(5) = 3 + 3`` (b released at 0, a at 3):
    ``w = 2 + max(W_a, W_b)(w) = 8``: 8 ms by period, where c (40 ms) is another
    transaction whose phasing against {a, b} is taken as the worst. Merged into one
    40 ms transaction (a and b four members each, offsets 0/10/20/30 and 5/15/25/35 ms),
    c's arrival always meets an arrival of a, and b's next release is at least 5 ms
    after it: w = 2 + 3 = 5 ms, the exact figure; the smaller (5 ms) is kept."""
    a, _, c = _hand().tasks
    ts = TaskSet((a, Task("b", 10 * MS, 10 * MS, 3 * MS, offset_ns=5 * MS, jitter_ns=2 * MS),
                  c), Policy.RATE_MONOTONIC)
    got = {x.task: x.response_ns for x in transaction_responses(ts)}
    assert got == {"a": 3 * MS, "b": 5 * MS, "c": 5 * MS}
    assert _sync(ts) == [3 * MS, 8 * MS, 8 * MS]
    res = offset_responses(ts)
    assert res.method is OffsetMethod.OFFSET_TRANSACTIONS
    assert "jitter" in (res.reason or "")
    assert [r for _, r, _ in res.responses] == [3 * MS, 5 * MS, 5 * MS]


def test_too_long_a_pattern_uses_transactions() -> None:
    res = offset_responses(_hand(), max_jobs=3)
    assert res.method is OffsetMethod.OFFSET_TRANSACTIONS
    assert res.reason is not None and "more than 3" in res.reason
    assert [r for _, r, _ in res.responses] == [3 * MS, 3 * MS, 5 * MS]
    assert dict(res.initiators)["b"] == "b"


def test_falls_back_when_not_tighter(monkeypatch: pytest.MonkeyPatch) -> None:
    """Should a transaction bound ever exceed the synchronous one, the synchronous bound
    stands and the reason names the process."""
    def worse(ts: TaskSet) -> tuple[TransactionBound, ...]:
        return tuple(TransactionBound(t.name, 9 * MS if t.name == "c" else 3 * MS)
                     for t in ts.tasks)

    monkeypatch.setattr(offsets_mod, "transaction_responses", worse)
    res = offset_responses(_hand(), max_jobs=3)
    assert res.method is OffsetMethod.SYNCHRONOUS_BOUND
    assert res.reason is not None and "not tighter for c" in res.reason
