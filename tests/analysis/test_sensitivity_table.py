"""The fixed-priority sensitivity's fast paths (issue 15: sensitivity of 1,000
processes within a few times the analysis) against independent answers.

* ``_SlackTable`` (one level's running maximum of slack, which answers every task above
  the level at once) against a unit-step schedule of the level's first job, written here
  and sharing nothing with the analysis: the limit it gives fits, one more ns misses.
* ``fp_sensitivity`` (tables, vectorised bounds, jumping bisection) against its earlier
  engine ``method="bisect"`` (binary search against the exact level test): the same
  results, field for field, on random sets of up to 12 tasks.
"""

from __future__ import annotations

import importlib
import os
import sys
from fractions import Fraction

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, fp_sensitivity
from tests.analysis._strategies import tasksets

importlib.import_module("metah_py.analysis.sensitivity")
sens_module = sys.modules["metah_py.analysis.sensitivity"]
_SlackTable = sens_module._SlackTable

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])

pytest.importorskip("numpy")


def _first_job_done(costs: list[int], periods: list[int], r: int, horizon: int) -> int | None:
    """Completion of level ``r``'s first job under preemptive fixed priority (index =
    priority), every task released at 0 and then periodically, stepping one time unit at
    a time; ``None`` if not done by ``horizon``."""
    left = [0] * (r + 1)
    first_left = costs[r]
    for now in range(horizon):
        for j in range(r):
            if now % periods[j] == 0:
                left[j] += costs[j]
        run = next((j for j in range(r) if left[j] > 0), None)
        if run is not None:
            left[run] -= 1
        elif first_left > 0:
            first_left -= 1
            if first_left == 0:
                return now + 1
        else:
            return now
    return None if first_left > 0 else horizon


def _by_priority(ts: TaskSet) -> tuple[list[int], list[int], list[Task]]:
    by = [ts.tasks[i] for i in ts.order]
    return [t.cost_ns for t in by], [t.period_ns for t in by], by


@FAST
@given(tasksets(Policy.DEADLINE_MONOTONIC, min_n=2, max_n=6, deadlines="constrained",
                overhead=True), st.data())
def test_table_limit_fits_and_one_more_misses(ts: TaskSet, data: st.DataObject) -> None:
    costs, periods, by = _by_priority(ts)
    r = data.draw(st.integers(1, len(by) - 1))
    d_r = by[r].deadline_ns
    if costs[r] == 0:
        return  # a level without work is never searched (it completes at release)
    done = _first_job_done(costs, periods, r, d_r)
    if done is None or done > d_r:
        return  # the table is built for levels schedulable as given only
    table = _SlackTable.build(periods, costs, r, d_r)
    assert table is not None
    for k in range(r):
        delta = table.delta(periods[k])
        assert delta >= 0
        grown = list(costs)
        grown[k] = costs[k] + delta
        fit = _first_job_done(grown, periods, r, d_r)
        assert fit is not None and fit <= d_r, (k, delta)
        grown[k] += 1
        assert _first_job_done(grown, periods, r, d_r) is None, (k, delta)


@FAST
@given(st.sampled_from(["implicit", "constrained", "arbitrary"]).flatmap(
    lambda d: tasksets(Policy.DEADLINE_MONOTONIC, min_n=2, max_n=12, deadlines=d,
                       overhead=True, max_u=None)))
def test_fast_sensitivity_equals_bisection(ts: TaskSet) -> None:
    if ts.utilization > Fraction(3, 2):
        return
    fast = fp_sensitivity(ts, max_evaluations=None)
    assert fast == fp_sensitivity(ts, max_evaluations=None, method="bisect")


def test_a_binding_level_is_tabulated_and_agrees(monkeypatch: pytest.MonkeyPatch) -> None:
    # forty tasks, the lowest level binds for most of them: its table answers them
    periods = [40 + 7 * i for i in range(40)]
    tasks = tuple(Task(f"t{i}", p, p, max(1, p // 60)) for i, p in enumerate(periods))
    ts = TaskSet(tasks, Policy.RATE_MONOTONIC)
    built: list[int] = []
    real = _SlackTable.build.__func__

    def spy(cls: type, periods: list[int], costs: list[int], r: int, deadline: int) -> object:
        table = real(cls, periods, costs, r, deadline)
        if table is not None:
            built.append(r)
        return table

    monkeypatch.setattr(_SlackTable, "build", classmethod(spy))
    fast = fp_sensitivity(ts)
    assert built, "no level was tabulated"
    assert fast == fp_sensitivity(ts, method="bisect")
