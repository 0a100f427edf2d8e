"""At utilization exactly 1 the level-i busy period is the hyperperiod: the response-time
analysis counts its jobs up front instead of walking a million of them to the job cap,
and answers exactly what the walk answers."""

from __future__ import annotations

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import metah_py.analysis.rta as rta
from metah_py.analysis.rta import _saturated_jobs, response_times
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
    from metah_py.analysis._kernel import Demand

    demand = Demand([(2, 1), (3, 1)])  # U = 1/2 + 1/3, then 6 at 1/6: U = 1
    assert _saturated_jobs(demand, 2, 1, 6) == 1
    assert _saturated_jobs(demand, 2, 1, 7) == 0  # U < 1
    assert _saturated_jobs(Demand([(4, 1), (6, 3)]), 2, 1, 12) == 0  # 1/4 + 1/2 + 1/12 < 1
