"""Property tests: the exact analyses against the independent event-driven simulator.

The simulator (``metah_py/analysis/simulate.py``) shares no code with the analyses.  For
synchronous release and ``U <= 1`` the simulated schedule over one hyperperiod is the exact
periodic schedule and contains the critical instant, so:

* FP: simulated worst response == RTA worst response, for any deadlines (Lehoczky 1990),
  and a miss is simulated iff RTA says unschedulable;
* EDF: a miss is simulated iff the processor-demand test says infeasible
  (Baruah, Rosier & Howell 1990);
* breakdown / sensitivity: feasible at the computed limit, infeasible just above it;
* Audsley agrees with brute force over all priority orders.
"""

from __future__ import annotations

import itertools
import os
from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import (
    LimitStatus,
    Policy,
    Task,
    TaskSet,
    audsley,
    edf_breakdown,
    edf_demand_test,
    edf_sensitivity,
    fp_breakdown,
    fp_schedulable,
    fp_sensitivity,
    response_times,
    simulate,
)
from tests.analysis._strategies import scaled, sim_feasible, tasksets, with_wcet

# METAH_HYPOTHESIS_EXAMPLES=2000 for a deep run; the default keeps the suite fast.
EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow])
EPS = Fraction(1, 10**6)


@FAST
@given(tasksets(Policy.RATE_MONOTONIC, deadlines="implicit"))
def test_rta_equals_simulation_implicit(ts: TaskSet) -> None:
    rta = response_times(ts)
    sim = simulate(ts, record=False)
    assert sim.complete
    for r, s in zip(rta.responses, sim.stats, strict=True):
        assert r.response_ns == s.max_response_ns
    assert rta.schedulable == (sim.misses == 0)


@FAST
@given(st.sampled_from(["constrained", "arbitrary"]).flatmap(
    lambda d: tasksets(Policy.DEADLINE_MONOTONIC, deadlines=d, overhead=True)))
def test_rta_equals_simulation_any_deadline(ts: TaskSet) -> None:
    # Lehoczky (1990): the worst case is in the synchronous level-i busy period, which
    # the simulated hyperperiod contains entirely (U <= 1).
    rta = response_times(ts)
    sim = simulate(ts, record=False)
    for r, s in zip(rta.responses, sim.stats, strict=True):
        assert r.response_ns == s.max_response_ns
    assert rta.schedulable == (sim.misses == 0)
    assert fp_schedulable(ts) == rta.schedulable


@FAST
@given(tasksets(Policy.DEADLINE_MONOTONIC, deadlines="arbitrary", offsets=True))
def test_offsets_never_exceed_rta(ts: TaskSet) -> None:
    # With offsets the synchronous critical instant is a safe upper bound.
    rta = response_times(ts)
    sim = simulate(ts, record=False)
    for r, s in zip(rta.responses, sim.stats, strict=True):
        assert r.response_ns is not None
        assert s.max_response_ns is not None and s.max_response_ns <= r.response_ns


@FAST
@given(tasksets(Policy.RATE_MONOTONIC, deadlines="arbitrary", max_u=None))
def test_overloaded_level_is_unbounded(ts: TaskSet) -> None:
    rta = response_times(ts)
    for r in rta.responses:
        hp_u = sum(Fraction(c, p) for p, c in zip(r.hp_periods, r.hp_costs, strict=True))
        if hp_u + Fraction(r.cost_ns, r.period_ns) > 1:
            assert r.response_ns is None and not r.schedulable


@FAST
@given(st.sampled_from(["implicit", "constrained", "arbitrary"]).flatmap(
    lambda d: tasksets(Policy.EDF, deadlines=d, overhead=True)))
def test_edf_demand_test_matches_simulation(ts: TaskSet) -> None:
    res = edf_demand_test(ts)
    sim = simulate(ts, record=False)
    assert res.feasible == (sim.misses == 0)
    if not res.feasible:
        v = res.first_violation
        assert v is not None and v.demand_ns > v.t_ns
        # it is the first: brute force over all instants before it
        for t in range(1, v.t_ns):
            dem = sum(max(0, (t - x.deadline_ns) // x.period_ns + 1) * x.cost_ns
                      for x in ts.tasks)
            assert dem <= t


@FAST
@given(tasksets(Policy.EDF, deadlines="constrained", max_u=None))
def test_edf_utilization_over_one_infeasible(ts: TaskSet) -> None:
    res = edf_demand_test(ts)
    if ts.utilization > 1:
        assert not res.feasible
        assert res.first_violation is not None


@FAST
@given(st.sampled_from([Policy.RATE_MONOTONIC, Policy.DEADLINE_MONOTONIC, Policy.EDF])
       .flatmap(lambda p: st.sampled_from(["implicit", "constrained", "arbitrary"]).flatmap(
           lambda d: tasksets(p, deadlines=d, overhead=True, max_n=4, max_u=None))))
def test_breakdown_is_exact(ts: TaskSet) -> None:
    bd = edf_breakdown(ts) if ts.policy is Policy.EDF else fp_breakdown(ts)
    if bd.status is LimitStatus.BOUNDED:
        alpha = bd.scaling_factor
        assert alpha is not None
        assert sim_feasible(scaled(ts, alpha))
        above = alpha * (1 + EPS) if alpha else EPS
        assert not sim_feasible(scaled(ts, above))
        if bd.exact:
            assert bd.schedulable == sim_feasible(ts)
    elif bd.status is LimitStatus.INFEASIBLE:
        assert not sim_feasible(scaled(ts, Fraction(0)))
    else:
        assert bd.status is LimitStatus.UNBOUNDED


@FAST
@given(st.sampled_from([Policy.RATE_MONOTONIC, Policy.DEADLINE_MONOTONIC, Policy.EDF])
       .flatmap(lambda p: st.sampled_from(["implicit", "constrained", "arbitrary"]).flatmap(
           lambda d: tasksets(p, deadlines=d, overhead=True, max_n=4, max_u=None))))
def test_sensitivity_is_exact(ts: TaskSet) -> None:
    sens = edf_sensitivity(ts) if ts.policy is Policy.EDF else fp_sensitivity(ts)
    assert [s.task for s in sens] == [t.name for t in ts.tasks]
    for k, s in enumerate(sens):
        if s.status is LimitStatus.BOUNDED:
            assert s.max_wcet_ns is not None
            assert sim_feasible(with_wcet(ts, k, s.max_wcet_ns))
            if s.exact:
                assert not sim_feasible(with_wcet(ts, k, s.max_wcet_ns + 1))
        else:
            assert s.status is LimitStatus.INFEASIBLE
            assert not sim_feasible(with_wcet(ts, k, 0))


@FAST
@given(st.sampled_from(["implicit", "constrained", "arbitrary"]).flatmap(
    lambda d: tasksets(Policy.DEADLINE_MONOTONIC, deadlines=d, max_n=5)))
def test_audsley_agrees_with_brute_force(ts: TaskSet) -> None:
    n = len(ts.tasks)
    brute = any(fp_schedulable(ts, order) for order in itertools.permutations(range(n)))
    pa = audsley(ts)
    assert pa.feasible == brute
    if pa.feasible:
        assert pa.order is not None
        assert sim_feasible(ts.with_order(pa.order))
    else:
        assert pa.unassignable


@settings(max_examples=60, deadline=None)
@given(tasksets(Policy.RATE_MONOTONIC, deadlines="arbitrary", overhead=True))
def test_simulator_slices_are_consistent(ts: TaskSet) -> None:
    sim = simulate(ts)
    last_end = 0
    busy: dict[tuple[str, int], int] = {}
    for sl in sim.slices:
        assert sl.start_ns >= last_end and sl.end_ns > sl.start_ns
        last_end = sl.end_ns
        busy[(sl.task, sl.job)] = busy.get((sl.task, sl.job), 0) + sl.end_ns - sl.start_ns
    cost = {t.name: t.cost_ns for t in ts.tasks}
    for job in sim.jobs:
        if job.completion_ns is not None and cost[job.task] > 0:
            assert busy[(job.task, job.job)] == cost[job.task]
    releases = [e for e in sim.events if e.kind.value == "release"]
    assert len(releases) == sim.jobs_simulated


@settings(max_examples=max(20, EXAMPLES // 5), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from(["implicit", "arbitrary"]).flatmap(
    lambda d: tasksets(Policy.RATE_MONOTONIC, min_n=24, max_n=40, deadlines=d,
                       overhead=True)),
       st.sampled_from([1, 1000, 1_000_003]))
def test_large_sets_use_the_vectorised_kernel_exactly(ts: TaskSet, scale: int) -> None:
    # >= 24 tasks switches the request-bound and demand-bound sums to numpy int64; scaling
    # time keeps the schedule's shape, so responses scale exactly.
    big = TaskSet(tuple(Task(t.name, t.period_ns * scale, t.deadline_ns * scale,
                             t.wcet_ns * scale, t.overhead_ns * scale) for t in ts.tasks),
                  ts.policy)
    rta = response_times(big)
    sim = simulate(ts, record=False)
    for r, s in zip(rta.responses, sim.stats, strict=True):
        assert r.response_ns == (None if s.max_response_ns is None
                                 else s.max_response_ns * scale)
    edf = big.with_policy(Policy.EDF)
    assert edf_demand_test(edf).feasible == (simulate(ts.with_policy(Policy.EDF),
                                                      record=False).misses == 0)
