"""At utilization exactly 1 the level-i busy period is the hyperperiod: the response-time
analysis counts its jobs up front instead of walking a million of them to the job cap,
and answers exactly what the walk answers."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import metah_py.analysis.rta as rta
from metah_py.analysis._kernel import Demand
from metah_py.analysis.audsley import audsley
from metah_py.analysis.rta import _saturated_jobs, level_schedulable, response_times
from metah_py.analysis.taskset import Policy, Task, TaskSet


@st.composite
def saturated(draw: st.DrawFn) -> TaskSet:
    """Periods D*k_j and costs k_j*a_j with sum a_j = D: utilization exactly 1."""
    n = draw(st.integers(2, 6))
    d = draw(st.integers(n, 40))
    cuts = sorted(draw(st.lists(st.integers(1, d - 1), min_size=n - 1, max_size=n - 1,
                                unique=True)))
    a = [y - x for x, y in zip([0, *cuts], [*cuts, d], strict=True)]
    ks = draw(st.lists(st.integers(1, 60), min_size=n, max_size=n))
    tasks = tuple(Task(f"t{i}", d * k, d * k, k * ai) for i, (k, ai) in enumerate(
        zip(ks, a, strict=True)))
    return TaskSet(tasks, Policy.RATE_MONOTONIC)


@settings(max_examples=60, deadline=None)
@given(saturated(), st.integers(1025, 2500))
def test_counting_the_saturated_busy_period_changes_no_answer(
        ts: TaskSet, max_jobs: int) -> None:
    fast = response_times(ts, max_jobs=max_jobs)
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rta, "_SATURATION_PROBE", 10**12)  # walk to the cap, as before
        walked = response_times(ts, max_jobs=max_jobs)
    assert fast == walked


def test_saturated_jobs_is_the_hyperperiod_over_the_period() -> None:
    demand = Demand([(2, 1), (3, 1)])  # U = 1/2 + 1/3, then 6 at 1/6: U = 1
    assert _saturated_jobs(demand, 2, 1, 6) == 1
    assert _saturated_jobs(demand, 2, 1, 7) == 0  # U < 1
    assert _saturated_jobs(Demand([(4, 1), (6, 3)]), 2, 1, 12) == 0  # 1/4 + 1/2 + 1/12 < 1


@st.composite
def saturated_late(draw: st.DrawFn) -> TaskSet:
    """Saturated sets whose deadlines reach past the periods (``D = m T``): the verdict
    walk does not stop at the first jobs, and may run into the job cap."""
    ts = draw(saturated())
    ms = draw(st.lists(st.integers(1, 4), min_size=len(ts.tasks), max_size=len(ts.tasks)))
    return TaskSet(tuple(Task(t.name, t.period_ns, t.period_ns * m, t.wcet_ns)
                         for t, m in zip(ts.tasks, ms, strict=True)), Policy.DEADLINE_MONOTONIC)


@settings(max_examples=60, deadline=None)
@given(saturated_late(), st.integers(1025, 2500))
def test_the_verdict_alone_stops_at_the_probe_with_the_same_answer(
        ts: TaskSet, max_jobs: int) -> None:
    """``level_schedulable`` without a budget (Audsley's search, ``fp_schedulable``, the
    breakdown's pruning): "no" at the probe is what the walk answers at the cap (or at a
    miss before it)."""
    demand = Demand([(ts.tasks[i].period_ns, ts.tasks[i].cost_ns) for i in ts.order])

    def verdicts() -> list[tuple[bool, int]]:
        return [level_schedulable(ts.tasks[i].cost_ns, ts.tasks[i].period_ns,
                                  ts.tasks[i].deadline_ns, demand, k, max_jobs=max_jobs)
                for k, i in enumerate(ts.order)]

    fast = verdicts()
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(rta, "_SATURATION_PROBE", 10**12)
        walked = verdicts()
    assert fast == walked


def test_audsley_at_utilization_one_no_longer_walks_a_million_jobs() -> None:
    """Ten processes at U = 1 exactly, the lowest with a deadline of three periods: the
    priority search's verdict walks reached the million-job cap for each candidate
    (1.2 million fixed points, minutes); the probe answers the same in a few thousand."""
    periods = [1, 3, 5, 7, 11, 13, 17, 19, 23, 29]
    tasks = tuple(Task(f"p{i}", p * 1_000_000, p * (3 if p == 29 else 1) * 1_000_000,
                       p * 100_000) for i, p in enumerate(periods))
    ts = TaskSet(tasks, Policy.RATE_MONOTONIC)
    calls = [0]
    real = Demand.fixed_point

    def counted(self: Demand, *args: object, **kw: object) -> int | None:
        calls[0] += 1
        return real(self, *args, **kw)  # type: ignore[arg-type]

    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(Demand, "fixed_point", counted)
        result = audsley(ts)
    assert calls[0] < 50_000
    assert not result.feasible
