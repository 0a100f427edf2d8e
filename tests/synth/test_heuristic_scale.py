"""The heuristic at scale: its incremental analysis equals the full one, and 100 free
periods get a verified assignment within a small counted budget.

The incremental analysis (:mod:`metah_py.synth.levels`) recomputes only the priority
levels a move can change; here it is compared, move by move, with a fresh
:func:`~metah_py.analysis.rta.response_times` / EDF demand test of the whole task set.
"""

from __future__ import annotations

import random
from dataclasses import replace

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, edf_feasible
from metah_py.analysis.rta import response_times
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.model import System
from metah_py.synth.budget import Budget
from metah_py.synth.encode import Encoding
from metah_py.synth.heuristic import descend
from metah_py.synth.levels import TaskLevels
from metah_py.synth.oracle import Oracle
from metah_py.synth.problem import Problem
from metah_py.synth.synthesize import synthesize
from tests.synth.brute import feasible

POLICIES = [Policy.RATE_MONOTONIC, Policy.DEADLINE_MONOTONIC, Policy.FIXED_PRIORITY,
            Policy.EDF]


@st.composite
def task_sets(draw: st.DrawFn) -> tuple[TaskSet, list[tuple[int, int]]]:
    n = draw(st.integers(2, 7))
    policy = draw(st.sampled_from(POLICIES))
    prios = draw(st.permutations(list(range(n))))
    tasks = []
    for i in range(n):
        period = draw(st.integers(4, 40))
        implicit = draw(st.booleans())
        deadline = period if implicit else draw(st.integers(2, 50))
        tasks.append(Task(f"t{i}", period, deadline, draw(st.integers(0, 12)),
                          priority=prios[i] if policy is Policy.FIXED_PRIORITY else None,
                          jitter_ns=draw(st.sampled_from([0, 0, 0, 1, 3]))))
    moves = draw(st.lists(st.tuples(st.integers(0, n - 1), st.integers(4, 40)),
                          min_size=1, max_size=6))
    return TaskSet(tuple(tasks), policy), moves


def _agrees(tl: TaskLevels, ts: TaskSet) -> None:
    if ts.policy is Policy.EDF:
        assert tl.schedulable() == edf_feasible(ts)
        return
    full = response_times(ts)
    assert tl.order == ts.order
    by_rank = {r.rank: r for r in full.responses}
    for k, (_, worst, _) in enumerate(tl.levels):
        assert worst == by_rank[k].response_ns, (k, worst, by_rank[k])
    assert tl.schedulable() == full.schedulable


@settings(max_examples=60, deadline=None)
@given(task_sets())
def test_incremental_levels_equal_the_full_analysis(case: tuple[TaskSet, list[tuple[int, int]]]
                                                    ) -> None:
    ts, moves = case
    budget = Budget()
    tl = TaskLevels.build("m", "cpu", ts, budget)
    _agrees(tl, ts)
    tasks = list(ts.tasks)
    for i, period in moves:
        t = tasks[i]
        new = replace(t, period_ns=period,
                      deadline_ns=period if t.deadline_ns == t.period_ns else t.deadline_ns)
        cand, order, levels = tl.trial(t.name, new, budget, stop_at_miss=True)
        tasks[i] = new
        full = TaskSet(tuple(tasks), ts.policy)
        # the early-exit trial gives the full verdict
        assert tl.schedulable(levels, order, cand) == (
            edf_feasible(full) if ts.policy is Policy.EDF else response_times(full).schedulable)
        tl.apply(*tl.trial(t.name, new, budget, stop_at_miss=False))
        _agrees(tl, full)


POOL = [10, 12, 15, 18, 20, 25, 30, 35, 40, 50, 60, 75, 90, 100, 120, 150, 200]


def _random_model(n: int, seed: int, cpus: int) -> System:
    """``bench/bench_synthesis.py``'s models: 4 non-harmonic periods per process, loads
    60-160 % per processor at the shortest periods."""
    rnd = random.Random(seed)
    lines = []
    for k in range(cpus):
        lines += [f"processor cpu{k} is", "  scheduling => rate_monotonic;", f"end cpu{k};"]
    names = [f"p{i}" for i in range(n)]
    for name in names:
        vals = sorted(rnd.sample(POOL, 4))
        cost_us = max(10, round(rnd.uniform(0.6, 1.6) / (n // cpus) * vals[0] * 1000))
        lines += [f"process {name} is", "attributes",
                  f"  period => one of ({', '.join(f'{v} ms' for v in vals)});",
                  f"  execution_time => {cost_us} us;", f"end {name};"]
    lines += ["application app is", f"  processes {', '.join(names)};"]
    lines += [f"  on cpu{k} ({', '.join(names[k::cpus])});" for k in range(cpus)]
    lines.append("end app;")
    diags = Diagnostics()
    system = load_text("\n".join(lines) + "\n", "<random>", diags)
    assert system is not None and not diags.has_errors, diags.items
    return system


def test_hundred_free_periods_get_a_verified_assignment_within_little_work() -> None:
    system = _random_model(100, 0, 2)
    prob = Problem.build(system, "app")
    oracle = Oracle(prob, Encoding(prob))
    # a quarter of a 60-million-unit synthesis (the heuristic's share); it needs ~1.3 M
    budget = Budget(15_000_000, None)
    oracle.use(budget)
    chk = descend(prob, oracle, {}, budget)
    assert chk is not None and chk.ok
    assert budget.used < 5_000_000 and budget.stopped_by is None
    assert feasible(system, "app", chk.assignment)
    # not the longest periods: the descent shortened most of them
    longest = sum(d.maximum for d in prob.free_period.values())
    assert sum(chk.assignment.periods.values()) < longest * 3 // 4


def test_a_budget_too_small_for_the_heuristic_still_gives_a_verified_answer() -> None:
    system = _random_model(40, 1, 2)
    # the heuristic's quarter (50 000 units) runs out in its constructive start: the
    # longest periods are judged once more, verified, and returned
    r = synthesize(system, timeout_s=None, work=200_000, explain=False)
    assert r.status == "feasible" and r.stopped_by == "work" and r.assignment is not None
    assert r.search.heuristic
    assert feasible(system, "app", r.assignment)
    prob = Problem.build(system, "app")
    assert r.assignment.periods == {p: d.maximum for p, d in prob.free_period.items()}
