"""The fixed-priority level limit is computed by two engines, on purpose: sensitivity
searches integer wcets against the exact level test (with cheap sufficient bounds that
skip most levels), breakdown sweeps the scheduling points with affine costs
(:func:`metah_py.analysis.scaling.fp_level_limit`). They answer the same question for
``a_k = 1``: the largest wcet of task ``k`` that keeps every level schedulable. This
test holds them to the same exact answer on random sets, constrained and arbitrary
deadlines alike.

Why two: the sweep visits every scheduling point of every level below ``k``; for 100
rate-monotonic tasks (periods 1 ms .. 1 s, U = 0.7) the sweep-only sensitivity took 40 s
where the search took 0.42 s, with identical results (measured 2026-12-16)."""

from __future__ import annotations

import math
import os
from fractions import Fraction

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet
from metah_py.analysis.rta import response_times
from metah_py.analysis.scaling import LimitStatus, fp_level_limit
from metah_py.analysis.sensitivity import fp_sensitivity


def _sweep_sensitivity(ts: TaskSet) -> dict[str, int]:
    """Largest wcet per task by the affine sweep (-1: infeasible even at 0)."""
    by = [ts.tasks[i] for i in ts.order]
    n = len(by)
    periods = [t.period_ns for t in by]
    rta = response_times(ts)
    ok = {r.task: r.schedulable for r in rta.responses}
    out: dict[str, int] = {}
    for rk, tk in enumerate(by):
        if not all(ok[t.name] for t in by[:rk]):
            out[tk.name] = -1  # a higher level misses whatever k does
            continue
        a = [0] * n
        a[rk] = 1
        b = [t.cost_ns for t in by]
        b[rk] = tk.overhead_ns
        x: int | None = None
        for r in range(rk, n):
            lim = fp_level_limit(a, b, periods, by[r].deadline_ns, r,
                                 max_points=10**7, max_jobs=10**6)
            assert lim.status is not LimitStatus.CAP
            if lim.status is LimitStatus.INFEASIBLE:
                x = -1
                break
            if lim.status is LimitStatus.BOUNDED:
                assert lim.value is not None
                v = math.floor(lim.value)
                x = v if x is None else min(x, v)
        assert x is not None
        out[tk.name] = x
    return out


@st.composite
def task_sets(draw: st.DrawFn) -> TaskSet:
    n = draw(st.integers(1, 6))
    tasks = []
    for i in range(n):
        period = draw(st.integers(2, 60))
        deadline = draw(st.one_of(st.just(period), st.integers(1, 2 * period)))
        wcet = draw(st.integers(0, max(1, period // 2)))
        overhead = draw(st.sampled_from([0, 0, 1]))
        tasks.append(Task(f"t{i}", period, deadline, wcet, overhead))
    policy = draw(st.sampled_from([Policy.RATE_MONOTONIC, Policy.DEADLINE_MONOTONIC]))
    return TaskSet(tuple(tasks), policy)


@settings(max_examples=int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "300")), deadline=None)
@given(task_sets())
def test_search_and_sweep_give_the_same_limit(ts: TaskSet) -> None:
    if sum(Fraction(t.cost_ns, t.period_ns) for t in ts.tasks) > 1:
        return  # unbounded busy periods: both say infeasible, nothing to compare
    sweep = _sweep_sensitivity(ts)
    for s in fp_sensitivity(ts, max_evaluations=None):
        assert s.status is not LimitStatus.CAP
        got = s.max_wcet_ns if s.status is LimitStatus.BOUNDED else -1
        assert got == sweep[s.task], (s, sweep, ts)
