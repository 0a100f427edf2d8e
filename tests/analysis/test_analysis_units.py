"""Unit tests: task model, tie rules, simulator semantics, caps and edge cases."""

from __future__ import annotations

from fractions import Fraction

import pytest

from metah_py.analysis import (
    EventKind,
    LimitStatus,
    Policy,
    ResponseStatus,
    Task,
    TaskSet,
    default_horizon,
    edf_demand_test,
    fp_breakdown,
    priority_order,
    response_times,
    simulate,
)


def test_task_validation() -> None:
    with pytest.raises(ValueError):
        Task("a", 0, 1, 1)
    with pytest.raises(TypeError):
        Task("a", 10, 10, 1.5)  # type: ignore[arg-type]
    with pytest.raises(ValueError):
        TaskSet((Task("a", 10, 10, 1), Task("a", 20, 20, 1)))
    assert Task("a", 10, 10, 3, 2).cost_ns == 5


def test_priority_tie_rules() -> None:
    ts = (Task("x", 10, 10, 1), Task("y", 10, 8, 1), Task("z", 5, 10, 1),
          Task("w", 10, 8, 1))
    # RM: period, then deadline, then declaration
    assert priority_order(ts, Policy.RATE_MONOTONIC) == (2, 1, 3, 0)
    # DM: deadline, then period, then declaration
    assert priority_order(ts, Policy.DEADLINE_MONOTONIC) == (1, 3, 2, 0)
    # explicit: larger = higher; equal -> declared first
    ex = (Task("a", 10, 10, 1, priority=1), Task("b", 10, 10, 1, priority=5),
          Task("c", 10, 10, 1, priority=5))
    assert priority_order(ex, Policy.FIXED_PRIORITY) == (1, 2, 0)
    with pytest.raises(ValueError):
        priority_order((Task("a", 10, 10, 1),), Policy.FIXED_PRIORITY)


def test_unbounded_level_and_exactly_one() -> None:
    # U = 1 exactly: bounded (a: 5/10, b: 10/20 -> b's response 20)
    ts = TaskSet((Task("a", 10, 10, 5), Task("b", 20, 20, 10)))
    assert response_times(ts).of("b").response_ns == 20
    # U > 1: the lowest level is unbounded
    over = TaskSet((Task("a", 10, 10, 6), Task("b", 20, 40, 10)))
    rb = response_times(over).of("b")
    assert rb.status is ResponseStatus.UNBOUNDED and rb.response_ns is None
    assert not rb.schedulable


def test_iteration_cap_is_pessimistic() -> None:
    ts = TaskSet((Task("a", 7, 7, 3), Task("b", 12, 12, 3), Task("c", 20, 20, 5)))
    r = response_times(ts, max_iterations=2).of("c")
    assert r.status is ResponseStatus.ITERATION_CAP and not r.schedulable


def test_edf_u_equal_one_with_constrained_deadline() -> None:
    # U = 1: a (C 1, D 1, T 2), b (C 2, D 4, T 4): dbf(1)=1, dbf(3)=2, dbf(4)=4 ... feasible
    ts = TaskSet((Task("a", 2, 1, 1), Task("b", 4, 4, 2)), Policy.EDF)
    assert edf_demand_test(ts).feasible
    assert simulate(ts).misses == 0


def test_simulator_offsets_and_default_horizon() -> None:
    ts = TaskSet((Task("a", 10, 10, 2, offset_ns=3), Task("b", 20, 20, 4)))
    assert default_horizon(ts) == 3 + 2 * 20
    sim = simulate(ts)
    first = [e for e in sim.events if e.kind is EventKind.RELEASE][:2]
    assert [(e.task, e.time_ns) for e in first] == [("b", 0), ("a", 3)]
    # b runs 0..3, preempted by a 3..5, resumes 5..6
    assert [(s.task, s.start_ns, s.end_ns) for s in sim.slices[:3]] == [
        ("b", 0, 3), ("a", 3, 5), ("b", 5, 6)]


def test_simulator_edf_tie_rule() -> None:
    # equal absolute deadlines: the task earlier in the DM order (shorter period) runs first
    ts = TaskSet((Task("long", 20, 10, 2), Task("short", 10, 10, 2)), Policy.EDF)
    sim = simulate(ts)
    assert sim.slices[0].task == "short"


def test_simulator_overload_is_bounded_and_reports_misses() -> None:
    ts = TaskSet((Task("a", 4, 4, 3), Task("b", 6, 6, 3)))  # U = 1.25
    sim = simulate(ts)
    assert sim.end_ns <= 2 * default_horizon(ts)
    assert sim.misses > 0
    assert any(j.completion_ns is None for j in sim.jobs) or sim.of("b").misses > 0


def test_simulator_bcet() -> None:
    ts = TaskSet((Task("a", 10, 10, 4, bcet_ns=1),))
    assert simulate(ts, execution="bcet").of("a").max_response_ns == 1
    assert simulate(ts).of("a").mean_response_ns == Fraction(4)


def test_breakdown_infeasible_with_fixed_overhead() -> None:
    # the overhead alone (6 per 5 ns) exceeds the processor: no alpha >= 0 helps
    ts = TaskSet((Task("a", 5, 5, 1, 6),))
    assert fp_breakdown(ts).status is LimitStatus.INFEASIBLE


def test_edf_conservative_fallback_is_feasible_and_flagged() -> None:
    from metah_py.analysis.scaling import edf_limit

    # a (C 1, D 3, T 4) constrained, b (C 2, D 12, T 6), U = 7/12: the exact EDF breakdown
    # is the utilization limit 12/7 (scaled costs 12/7 and 24/7; the busy period at U = 1
    # is the hyperperiod 12 and every dbf(t) <= t there).  Starving the busy-period
    # computation forces the conservative fallback.
    periods, deadlines, wcets = [4, 6], [3, 12], [1, 2]
    exact = edf_limit(wcets, [0, 0], periods, deadlines)
    assert exact.exact and exact.value == Fraction(12, 7)
    cons = edf_limit(wcets, [0, 0], periods, deadlines, saturated_points=50,
                     busy_iterations=1)
    assert cons.status is LimitStatus.BOUNDED and not cons.exact
    assert cons.value is not None and 0 < cons.value < exact.value
    # verified: the scaled set is EDF-feasible (exact time scaling)
    p, q = cons.value.numerator, cons.value.denominator
    ts = TaskSet(tuple(Task(f"t{i}", periods[i] * q, deadlines[i] * q, wcets[i] * p)
                       for i in range(2)), Policy.EDF)
    assert edf_demand_test(ts).feasible
