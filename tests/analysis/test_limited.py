"""Limited-preemptive analysis (``metah_py.analysis.limited``) against the independent
brute-force simulator in ``tests/analysis/_lp_sim.py``, and the published counterexample
to the first-job-only analysis."""

from __future__ import annotations

import itertools
import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, response_times
from metah_py.analysis.limited import (
    LimitedStatus,
    limited_breakdown,
    limited_edf_test,
    limited_fp_response_times,
    limited_schedulable,
)
from tests.analysis._lp_sim import SimTask, lp_simulate

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))
PERIODS = (4, 5, 6, 8, 10, 12, 15, 20)


@st.composite
def lp_sets(draw: st.DrawFn, deadlines: str = "constrained", max_n: int = 4
            ) -> tuple[TaskSet, list[list[int]], list[int]]:
    """A task set, its chunks and random offsets (utilization <= 1)."""
    n = draw(st.integers(2, max_n))
    tasks, chunks, offsets = [], [], []
    budget = 1.0
    for i in range(n):
        period = draw(st.sampled_from(PERIODS))
        k = draw(st.integers(1, 3))
        ch = [draw(st.integers(1, max(1, period // 3))) for _ in range(k)]
        while sum(ch) / period > budget and len(ch) > 1:
            ch.pop()
        if sum(ch) / period > budget:
            continue
        budget -= sum(ch) / period
        d = period if deadlines == "implicit" else draw(
            st.integers(sum(ch), period if deadlines == "constrained" else 2 * period))
        tasks.append(Task(f"t{i}", period, d, sum(ch)))
        chunks.append(ch)
        offsets.append(draw(st.integers(0, period - 1)))
    if len(tasks) < 2:
        tasks.append(Task("pad", 20, 20, 1))
        chunks.append([1])
        offsets.append(0)
    return TaskSet(tuple(tasks), Policy.RATE_MONOTONIC), chunks, offsets


def _sim(ts: TaskSet, chunks: list[list[int]], offsets: list[int], edf: bool = False,
         horizon: int | None = None) -> list[int | None]:
    rank = {idx: r for r, idx in enumerate(ts.order)}
    tasks = [SimTask(t.period_ns, t.deadline_ns, tuple(ch), off, rank[i])
             for i, (t, ch, off) in enumerate(zip(ts.tasks, chunks, offsets, strict=True))]
    h = ts.hyperperiod_ns
    return lp_simulate(tasks, horizon or (max(offsets) + 3 * h), edf=edf)


FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])


@FAST
@given(lp_sets(deadlines="arbitrary"))
def test_fp_bound_is_safe_for_any_offsets(case: tuple[TaskSet, list[list[int]], list[int]]
                                          ) -> None:
    ts, chunks, offsets = case
    res = limited_fp_response_times(ts, chunks)
    observed = _sim(ts, chunks, offsets)
    for r, obs in zip(res.responses, observed, strict=True):
        if r.response_ns is None:
            continue
        assert obs is not None and obs <= r.response_ns, (r.task, obs, r.response_ns)


@FAST
@given(lp_sets(deadlines="arbitrary"))
def test_fp_bound_is_attained_by_the_lowest_priority_task(
        case: tuple[TaskSet, list[list[int]], list[int]]) -> None:
    """The lowest-priority task suffers no blocking, so the synchronous release is its
    critical instant: the simulated worst response equals the analysed one exactly."""
    ts, chunks, _ = case
    res = limited_fp_response_times(ts, chunks)
    low = ts.order[-1]
    r = res.responses[low]
    if r.response_ns is None:
        return
    observed = _sim(ts, chunks, [0] * len(ts.tasks))
    assert observed[low] == r.response_ns


@settings(max_examples=max(10, EXAMPLES // 10), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(lp_sets(deadlines="constrained", max_n=3))
def test_fp_bound_is_never_below_the_worst_phasing(
        case: tuple[TaskSet, list[list[int]], list[int]]) -> None:
    """Every phasing of periodic releases (all offsets, exhaustively): the analysis is
    never below the worst observed response. (Not claimed: a bound within 1 ns of it. The
    analysis charges a whole blocking region after the critical instant, which in
    integer time began at least 1 ns before; that 1 ns can admit one more higher-priority
    job, so the gap can be larger -- see the test below.)"""
    ts, chunks, _ = case
    res = limited_fp_response_times(ts, chunks)
    if not res.schedulable:
        return
    worst = [0] * len(ts.tasks)
    for offs in itertools.product(*(range(t.period_ns) for t in ts.tasks)):
        obs = _sim(ts, chunks, list(offs))
        worst = [max(w, o or 0) for w, o in zip(worst, obs, strict=True)]
    for r, w in zip(res.responses, worst, strict=True):
        assert r.response_ns is not None
        assert w <= r.response_ns, (r.task, w, r.response_ns)


def test_continuous_blocking_can_exceed_the_integer_worst_by_more_than_one_ns() -> None:
    """The draw that refuted the old "within 1 ns" claim: t1's 3 ns region blocks t2; the
    analysis lets it start at the critical instant, so t0's second job (at 4) interferes
    too (6); in integer time the region began 1 ns earlier and t2 completes by 4."""
    ts = TaskSet((Task("t0", 4, 4, 1), Task("t1", 10, 5, 3), Task("t2", 6, 6, 1)),
                 Policy.RATE_MONOTONIC)
    chunks = [[1], [3], [1]]
    worst = 0
    for offs in itertools.product(*(range(t.period_ns) for t in ts.tasks)):
        worst = max(worst, _sim(ts, chunks, list(offs))[2] or 0)
    assert (worst, limited_fp_response_times(ts, chunks).of("t2").response_ns) == (4, 6)


@FAST
@given(lp_sets(deadlines="constrained"))
def test_edf_verdict_is_safe_for_any_offsets(case: tuple[TaskSet, list[list[int]], list[int]]
                                             ) -> None:
    ts, chunks, offsets = case
    ts = ts.with_policy(Policy.EDF)
    if not limited_edf_test(ts, chunks).feasible:
        return
    observed = _sim(ts, chunks, offsets, edf=True)
    for t, obs in zip(ts.tasks, observed, strict=True):
        assert obs is not None and obs <= t.deadline_ns, (t.name, obs)


@FAST
@given(lp_sets(deadlines="constrained"))
def test_single_unit_chunks_are_no_better_than_full_preemption(
        case: tuple[TaskSet, list[list[int]], list[int]]) -> None:
    """With every chunk 1 ns long the bound is at least the fully preemptive response
    (Joseph & Pandya): the last chunk starts once all higher-priority work released up
    to its start is done. (Not at most "+1": a 1 ns blocking can push a job past the next
    higher-priority release and cost a whole extra job of interference.)"""
    ts, _, _ = case
    unit = [[1] * t.wcet_ns for t in ts.tasks]
    lim = limited_fp_response_times(ts, unit)
    full = response_times(ts)
    for a, b in zip(lim.responses, full.responses, strict=True):
        if a.response_ns is None or b.response_ns is None:
            continue
        assert b.response_ns <= a.response_ns


def test_first_job_only_analysis_is_optimistic() -> None:
    """Davis, Burns, Bril & Lukkien (2007), the CAN example (messages A, B, C; periods
    2.5, 3.5, 3.5 ms; transmission time 1 ms; here in units of 0.1 ms) -- non-preemptive
    scheduling is limited preemption with one chunk per job. The first job of C responds
    in 3 ms, the second in 3.5 ms: with C's deadline at 3.4 ms the textbook first-job
    analysis says "schedulable" and the schedule misses."""
    ts = TaskSet((Task("A", 25, 25, 10), Task("B", 35, 35, 10), Task("C", 35, 34, 10)),
                 Policy.FIXED_PRIORITY, (0, 1, 2))
    chunks = [[10], [10], [10]]
    res = limited_fp_response_times(ts, chunks)
    c = res.of("C")
    assert c.first_job_response_ns == 30 <= c.deadline_ns  # optimistic
    assert c.response_ns == 35 and c.critical_job == 1 and not c.schedulable
    assert c.jobs_in_active_period == 2 and c.active_period_ns == 70
    assert _sim(ts, chunks, [0, 0, 0])[2] == 35  # the schedule shows it


def test_blocking_from_the_longest_lower_priority_region() -> None:
    # H (hi) 1 ms every 5 ms; L (lo) nodes 3 ms + 1 ms, overhead 0.5 ms per job.
    ts = TaskSet((Task("H", 5_000, 5_000, 1_000), Task("L", 20_000, 20_000, 4_000, 500)),
                 Policy.RATE_MONOTONIC)
    res = limited_fp_response_times(ts, [[1_000], [3_000, 1_000]])
    h = res.of("H")
    assert h.blocking_ns == 3_500 and h.blocker == "L" and h.response_ns == 4_500
    assert res.of("L").blocking_ns == 0


def test_unbounded_when_level_utilization_is_one_with_blocking() -> None:
    ts = TaskSet((Task("H", 4, 4, 2), Task("M", 4, 4, 2), Task("L", 100, 200, 1)),
                 Policy.RATE_MONOTONIC)
    res = limited_fp_response_times(ts, [[2], [2], [1]])
    assert res.of("M").status is LimitedStatus.UNBOUNDED and not res.schedulable


def test_figure8_edf_is_infeasible_without_preemption() -> None:
    """The paper's Figure 8 pair (A 2 ms / 5 ms, B 3.25 ms / 7 ms) is EDF-feasible when
    preemptive, but a non-preemptive B can delay A past its deadline: at t = 5 ms the
    demand 2 ms plus B's region 3.25 ms exceeds 5 ms."""
    ts = TaskSet((Task("A", 5_000, 5_000, 2_000), Task("B", 7_000, 7_000, 3_250)),
                 Policy.EDF)
    res = limited_edf_test(ts, [[2_000], [3_250]])
    assert res.preemptive.feasible and not res.feasible
    assert res.violation is not None and res.violation.t_ns == 5_000
    assert res.violation.blocker == "B"
    # ... and some phasing shows it: B starts 1 us before A is released.
    assert _sim(ts, [[2_000], [3_250]], [1, 0], edf=True)[0] == 5_249
    # split B into two nodes and it fits again
    assert limited_schedulable(ts, [[2_000], [1_750, 1_500]])


def test_breakdown_is_a_verified_lower_bound() -> None:
    ts = TaskSet((Task("H", 10, 10, 3), Task("L", 20, 20, 6)), Policy.RATE_MONOTONIC)
    chunks = [[3], [3, 3]]
    bd = limited_breakdown(ts, chunks)
    assert bd.scaling_factor is not None and not bd.exact
    assert limited_schedulable(ts, chunks)
    a = bd.scaling_factor
    assert 1 <= a < 2
