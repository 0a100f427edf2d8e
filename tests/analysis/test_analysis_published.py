"""Hand-worked and published examples, each checked against the paper's numbers.

Every number below was re-derived by hand (the derivation is in the comment) so the test
documents the arithmetic as well as the citation.
"""

from __future__ import annotations

import itertools
from fractions import Fraction

from metah_py.analysis import (
    EdfStatus,
    LimitStatus,
    Policy,
    Task,
    TaskSet,
    audsley,
    edf_breakdown,
    edf_demand_test,
    explain,
    fp_breakdown,
    fp_schedulable,
    fp_sensitivity,
    response_times,
    simulate,
    utilization_info,
)

MS = 1_000_000
US = 1_000


def figure8() -> TaskSet:
    """The paper's Figure 8: A = 2 ms every 5 ms, B = 3.25 ms every 7 ms."""
    return TaskSet((Task("A", 5 * MS, 5 * MS, 2 * MS), Task("B", 7 * MS, 7 * MS, 3250 * US)),
                   Policy.RATE_MONOTONIC)


def test_figure8_utilization() -> None:
    # U = 2/5 + 3.25/7 = 0.4 + 0.4643 = 121/140 = 86.43 %
    info = utilization_info(figure8())
    assert info.utilization == Fraction(121, 140)
    assert round(float(info.utilization) * 100, 1) == 86.4
    # above the n = 2 Liu & Layland bound 2(sqrt 2 - 1) = 82.84 %: the bound is silent
    assert not info.liu_layland_ok
    # hyperbolic: (1.4)(1 + 13/28) = 1.4 * 41/28 = 2.05 > 2
    assert info.hyperbolic_product == Fraction(41, 20) and not info.hyperbolic_ok


def test_figure8_infeasible_under_rm() -> None:
    # B: w = 3.25 + ceil(w/5) 2: 5.25 -> 7.25 -> 7.25 > 7 ms (misses by 0.25 ms)
    rta = response_times(figure8())
    b = rta.of("B")
    assert rta.of("A").response_ns == 2 * MS
    assert b.response_ns == 7250 * US and not b.schedulable
    assert b.lateness_ns == 250 * US
    assert [(i.task, i.jobs, i.total_ns) for i in b.interference] == [("A", 2, 4 * MS)]
    # the level-B busy period: job 1 completes at 6.5 + 3 * 2 = 12.5 ms <= 14 ms
    assert b.busy_period_ns == 12500 * US and b.jobs_in_busy_period == 2
    sim = simulate(figure8())
    assert sim.of("B").misses == 1 and sim.of("B").max_response_ns == 7250 * US


def test_figure8_infeasible_under_any_fixed_priority_order() -> None:
    ts = figure8()
    # B above A: A: w = 2 + ceil(w/7) 3.25 = 5.25 > 5 ms
    assert not any(fp_schedulable(ts, o) for o in itertools.permutations(range(2)))
    pa = audsley(ts)
    assert not pa.feasible and set(pa.unassignable) == {"A", "B"}


def test_figure8_feasible_under_edf() -> None:
    ts = figure8().with_policy(Policy.EDF)
    res = edf_demand_test(ts)
    assert res.feasible and res.status is EdfStatus.FEASIBLE
    assert simulate(ts).misses == 0


def test_figure8_explanation_and_advice() -> None:
    e = explain(figure8())
    assert not e.schedulable
    assert [m.task for m in e.misses] == ["B"]
    assert e.advice is not None
    # uniform scaling: max over B's points {5, 7} of t / W(t): 5/5.25 = 20/21, 7/7.25 = 28/29
    assert e.advice.scaling.scaling_factor == Fraction(28, 29)
    assert e.advice.scaling.limiting_task == "B"
    # single-task cuts: A <= (7 - 3.25)/2 = 1.875 ms; B <= 7 - 2*2 = 3 ms
    cuts = {c.task: c.cut_ns for c in e.advice.wcet_cuts}
    assert cuts == {"A": 125 * US, "B": 250 * US}
    assert e.advice.audsley is not None and not e.advice.audsley.feasible
    assert e.advice.edf.feasible
    # EDF breakdown: U = 1 at alpha = 140/121
    bd = edf_breakdown(figure8().with_policy(Policy.EDF))
    assert bd.scaling_factor == Fraction(140, 121) and bd.breakdown_utilization == 1


def test_lehoczky_1990_arbitrary_deadline_example() -> None:
    # Lehoczky (1990), RTSS, the D > T example: tau1 = (C 26, T 70), tau2 = (C 62, T 100),
    # U = 0.9914.  The worst response of tau2 is 118, attained by the 5th job (q = 4) of
    # the level-2 busy period, not the first (114).  By hand, w_q = 62(q+1) + 26 ceil(w/70):
    # q=0: 114 (R 114); q=1: 202 (R 102); q=2: 316 (R 116); q=3: 404 (R 104);
    # q=4: 518 (R 118); q=5: 606 (R 106); q=6: 694 <= 700 (R 94): busy period 694, 7 jobs.
    ts = TaskSet((Task("t1", 70, 70, 26), Task("t2", 100, 118, 62)), Policy.RATE_MONOTONIC)
    r = response_times(ts).of("t2")
    assert (r.response_ns, r.critical_job, r.completion_ns) == (118, 4, 518)
    assert (r.busy_period_ns, r.jobs_in_busy_period) == (694, 7)
    assert r.schedulable
    sim = simulate(ts)
    assert sim.of("t2").max_response_ns == 118
    responses = [j.response_ns for j in sim.jobs if j.task == "t2"]
    assert responses == [114, 102, 116, 104, 118, 106, 94]
    # with D = 118 the breakdown factor is exactly 1, bound by job 4 at t = 518
    bd = fp_breakdown(ts)
    assert bd.scaling_factor == 1 and bd.limiting_job == 4 and bd.limiting_point_ns == 518


def test_burns_wellings_response_times() -> None:
    # Burns & Wellings, "Real-Time Systems and Programming Languages", the response-time
    # analysis example: a = (T 7, C 3), b = (T 12, C 3), c = (T 20, C 5).
    # R_c: 5 -> 11 -> 14 -> 17 -> 20 -> 20.  R_b: 3 -> 6 -> 6.
    ts = TaskSet((Task("a", 7, 7, 3), Task("b", 12, 12, 3), Task("c", 20, 20, 5)),
                 Policy.RATE_MONOTONIC)
    rta = response_times(ts)
    assert [r.response_ns for r in rta.responses] == [3, 6, 20]
    assert rta.schedulable
    # c's window [0, 20): a releases 3 jobs (0, 7, 14), b 2 jobs (0, 12)
    assert [(i.task, i.jobs) for i in rta.of("c").interference] == [("a", 3), ("b", 2)]


def test_buttazzo_rm_fails_edf_succeeds() -> None:
    # Buttazzo, "Hard Real-Time Computing Systems", ch. 4 (EDF vs RM): tau1 = (C 2, T 5),
    # tau2 = (C 4, T 7), U = 34/35 = 0.97.  RM: R2 = 4 + ceil(w/5) 2: 6 -> 8 > 7 (miss at 7).
    ts = TaskSet((Task("t1", 5, 5, 2), Task("t2", 7, 7, 4)), Policy.RATE_MONOTONIC)
    assert response_times(ts).of("t2").response_ns == 8
    assert simulate(ts).of("t2").misses >= 1
    edf = ts.with_policy(Policy.EDF)
    assert edf_demand_test(edf).feasible and simulate(edf).misses == 0


def test_liu_layland_bound_is_decided_exactly() -> None:
    # n = 2: 2(sqrt 2 - 1) = 0.828427...; 0.8284 is below, 0.8285 above.
    def two(u_num: int) -> TaskSet:
        return TaskSet((Task("a", 10_000, 10_000, 5_000), Task("b", 10_000, 10_000,
                                                              u_num - 5_000)))
    assert utilization_info(two(8284)).liu_layland_ok
    assert not utilization_info(two(8285)).liu_layland_ok
    info = utilization_info(two(8284))
    assert Fraction(828427, 10**6) < info.liu_layland_bound < Fraction(828428, 10**6)


def test_edf_first_violation_hand_worked() -> None:
    # tau1 = (C 2, D 2, T 5), tau2 = (C 2, D 3, T 5): U = 0.8 < 1 but
    # dbf(2) = 2 <= 2, dbf(3) = 4 > 3: the first violation is at t = 3, excess 1.
    ts = TaskSet((Task("t1", 5, 2, 2), Task("t2", 5, 3, 2)), Policy.EDF)
    res = edf_demand_test(ts)
    assert res.status is EdfStatus.DEMAND_EXCEEDED
    v = res.first_violation
    assert v is not None and (v.t_ns, v.demand_ns, v.excess_ns) == (3, 4, 1)
    assert v.jobs == (("t1", 1), ("t2", 1))
    assert simulate(ts).misses == 1


def test_breakdown_keeps_overhead_fixed() -> None:
    # a = (T 10, wcet 4, overhead 1), b = (T 20, wcet 6, overhead 2), RM.
    # b's scheduling points {10, 20}: t=10: (10 - 3)/10 = 0.7; t=20: (20 - 4)/14 = 8/7.
    # a's: t=10: (10 - 1)/4 = 9/4.  alpha* = min(9/4, 8/7) = 8/7 (utilization 1 exactly:
    # 8/7 * (0.4 + 0.3) + 0.1 + 0.1 = 1).
    ts = TaskSet((Task("a", 10, 10, 4, 1), Task("b", 20, 20, 6, 2)), Policy.RATE_MONOTONIC)
    bd = fp_breakdown(ts)
    assert bd.scaling_factor == Fraction(8, 7) and bd.limiting_task == "b"
    assert bd.breakdown_utilization == 1


def test_sensitivity_accounts_for_lower_priority_tasks() -> None:
    # a = (T 4, C 1), b = (T 6, D 6, C 2), c = (T 12, C 3), RM.  Raising a's wcet hurts b
    # and c.  b: a <= max over {4, 6} of (t - 2)/ceil(t/4): 4 -> 2, 6 -> 2: a <= 2.
    # c: points {4, 6, 8, 12}, (t - 3 - 2 ceil(t/6)) / ceil(t/4): 4: -1, 6: 1/2,
    # 8: 1/2, 12: 5/3 -> a <= 5/3, i.e. 1 ns in integers; own level: a <= 4.
    ts = TaskSet((Task("a", 4, 4, 1), Task("b", 6, 6, 2), Task("c", 12, 12, 3)),
                 Policy.RATE_MONOTONIC)
    s = {x.task: x for x in fp_sensitivity(ts)}
    assert s["a"].max_wcet_ns == 1 and s["a"].limiting_task == "c"
    assert s["a"].status is LimitStatus.BOUNDED
