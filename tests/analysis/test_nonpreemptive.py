"""``preemptible => false`` on processes and nodes with full preemption elsewhere
(``metah_py.analysis.limited.Regions``), against the independent limited-preemptive
simulator ``tests/analysis/_lp_sim.py``: a preemptible stretch of ``c`` ns is ``c``
chunks of 1 ns there, a non-preemptive node one chunk."""

from __future__ import annotations

import os
from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, response_times
from metah_py.analysis.limited import Regions, limited_edf_test, limited_fp_response_times
from tests.analysis._lp_sim import SimTask, lp_simulate

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 3)
PERIODS = (4, 5, 6, 8, 10, 12, 15, 20)
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

Case = tuple[TaskSet, list[list[tuple[int, bool]]], list[int]]


@st.composite
def np_sets(draw: st.DrawFn, deadlines: str = "constrained") -> Case:
    """Tasks made of 1-3 nodes, each preemptible or not; utilization <= 1."""
    n = draw(st.integers(2, 4))
    tasks, nodes, offsets = [], [], []
    u = Fraction(0)
    for i in range(n):
        period = draw(st.sampled_from(PERIODS))
        ns = [(draw(st.integers(1, max(1, period // 4))), draw(st.booleans()))
              for _ in range(draw(st.integers(1, 3)))]
        wcet = sum(c for c, _ in ns)
        if u + Fraction(wcet, period) > 1:
            continue
        u += Fraction(wcet, period)
        d = draw(st.integers(wcet, period if deadlines == "constrained" else 2 * period))
        tasks.append(Task(f"t{i}", period, d, wcet))
        nodes.append(ns)
        offsets.append(draw(st.integers(0, period - 1)))
    if len(tasks) < 2:
        tasks.append(Task("pad", 20, 20, 1))
        nodes.append([(1, False)])
        offsets.append(0)
    return TaskSet(tuple(tasks), Policy.RATE_MONOTONIC), nodes, offsets


def _regions(nodes: list[list[tuple[int, bool]]]) -> Regions:
    return Regions(tuple(max((c for c, np in ns if np), default=0) for ns in nodes),
                   tuple(ns[-1][0] if ns[-1][1] else 0 for ns in nodes))


def _sim(ts: TaskSet, nodes: list[list[tuple[int, bool]]], offsets: list[int],
         edf: bool = False) -> list[int | None]:
    rank = {idx: r for r, idx in enumerate(ts.order)}
    tasks = []
    for i, (t, ns, off) in enumerate(zip(ts.tasks, nodes, offsets, strict=True)):
        chunks: list[int] = []
        for c, np in ns:
            chunks += [c] if np else [1] * c
        tasks.append(SimTask(t.period_ns, t.deadline_ns, tuple(chunks), off, rank[i]))
    return lp_simulate(tasks, max(offsets) + 3 * ts.hyperperiod_ns, edf=edf)


@FAST
@given(np_sets(deadlines="arbitrary"))
def test_bound_is_safe_for_any_offsets(case: Case) -> None:
    ts, nodes, offsets = case
    res = limited_fp_response_times(ts, _regions(nodes))
    for r, obs in zip(res.responses, _sim(ts, nodes, offsets), strict=True):
        if r.response_ns is not None:
            assert obs is not None and obs <= r.response_ns, (r.task, obs, r.response_ns)


@FAST
@given(np_sets(deadlines="arbitrary"))
def test_lowest_priority_bound_is_attained(case: Case) -> None:
    """The lowest-priority task suffers no blocking: the synchronous release is its
    critical instant and the simulated worst response equals the bound."""
    ts, nodes, _ = case
    low = ts.order[-1]
    r = limited_fp_response_times(ts, _regions(nodes)).responses[low]
    if r.response_ns is not None:
        assert _sim(ts, nodes, [0] * len(ts.tasks))[low] == r.response_ns


@FAST
@given(np_sets(deadlines="arbitrary"))
def test_fully_preemptive_regions_are_the_exact_rta(case: Case) -> None:
    """Without non-preemptive nodes the region analysis is exactly the preemptive RTA
    (the 1 ns last chunk: ``floor((w - 1) / T) + 1 = ceil(w / T)``)."""
    ts, _, _ = case
    zero = Regions((0,) * len(ts.tasks), (0,) * len(ts.tasks))
    lim = limited_fp_response_times(ts, zero)
    full = response_times(ts)
    assert [r.response_ns for r in lim.responses] == [r.response_ns for r in full.responses]


@FAST
@given(np_sets(deadlines="constrained"))
def test_edf_verdict_is_safe(case: Case) -> None:
    ts, nodes, offsets = case
    ts = ts.with_policy(Policy.EDF)
    if not limited_edf_test(ts, _regions(nodes)).feasible:
        return
    for t, obs in zip(ts.tasks, _sim(ts, nodes, offsets, edf=True), strict=True):
        assert obs is not None and obs <= t.deadline_ns, (t.name, obs)


@FAST
@given(np_sets(deadlines="arbitrary"))
def test_product_simulator_runs_nodes_as_the_brute_force_one(case: Case) -> None:
    """``metah simulate``'s engine with non-preemptive nodes gives exactly the responses
    of the independent chunk simulator (FP and EDF)."""
    from metah_py.analysis.simulate import simulate

    ts, nodes, offsets = case
    for policy in (Policy.RATE_MONOTONIC, Policy.EDF):
        pts = ts.with_policy(policy)
        shifted = pts.with_tasks([Task(t.name, t.period_ns, t.deadline_ns, t.wcet_ns,
                                       offset_ns=o)
                                  for t, o in zip(pts.tasks, offsets, strict=True)])
        horizon = max(offsets) + 3 * ts.hyperperiod_ns
        product = simulate(shifted, horizon, record=False, nodes=nodes)
        brute = _sim(pts, nodes, offsets, edf=policy is Policy.EDF)
        assert [s.max_response_ns for s in product.stats] == brute, policy
