"""Blocking on shared resources (``metah_py.analysis.blocking``): the priority ceiling and
immediate ceiling protocols under fixed priorities, the stack resource policy under EDF,
against the independent tick-by-tick simulator ``tests/analysis/_lock_sim.py``, and
hand-worked and published cases."""

from __future__ import annotations

import os
from fractions import Fraction

from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet, response_times
from metah_py.analysis.blocking import fp_blocking, srp_blocking
from metah_py.analysis.breakdown import breakdown
from metah_py.analysis.rta import ResponseStatus, fp_schedulable
from metah_py.analysis.schedulers import SCHEDULERS
from metah_py.analysis.sensitivity import sensitivity
from metah_py.analysis.taskset import Resource
from tests.analysis._lock_sim import LockTask, lock_simulate

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 3)
PERIODS = (4, 5, 6, 8, 10, 12, 15, 20)  # lcm 120
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

Case = tuple[TaskSet, list[list[tuple[int, int | None]]], list[int]]


@st.composite
def lock_sets(draw: st.DrawFn, policy: Policy = Policy.RATE_MONOTONIC,
              deadlines: str = "constrained", max_n: int = 4) -> Case:
    """A task set with 1-2 shared resources, each job's segments (critical sections at
    drawn places) and drawn offsets; utilization <= 1."""
    n = draw(st.integers(2, max_n))
    n_res = draw(st.integers(1, 2))
    tasks: list[Task] = []
    segments: list[list[tuple[int, int | None]]] = []
    offsets: list[int] = []
    access: dict[int, list[tuple[str, int]]] = {r: [] for r in range(n_res)}
    u = Fraction(0)
    for i in range(n):
        period = draw(st.sampled_from(PERIODS))
        wcet = draw(st.integers(1, max(1, period // 2)))
        if u + Fraction(wcet, period) > 1:
            continue
        u += Fraction(wcet, period)
        d = period if deadlines == "implicit" else draw(
            st.integers(wcet, period if deadlines == "constrained" else 2 * period))
        left = wcet
        segs: list[tuple[int, int | None]] = []
        for r in range(n_res):
            if left == 0 or not draw(st.booleans()):
                continue
            cs = draw(st.integers(1, left))
            gap = draw(st.integers(0, left - cs))
            segs += [(gap, None), (cs, r)]
            left -= gap + cs
            access[r].append((f"t{i}", cs))
        segs.append((left, None))
        tasks.append(Task(f"t{i}", period, d, wcet, priority=draw(st.integers(0, 9))))
        segments.append(segs)
        offsets.append(draw(st.integers(0, period - 1)))
    if len(tasks) < 2:
        tasks.append(Task("pad", 20, 20, 1))
        segments.append([(1, None)])
        offsets.append(0)
    resources = tuple(Resource(f"r{r}", tuple(a)) for r, a in access.items() if a)
    return TaskSet(tuple(tasks), policy, (), resources), segments, offsets


def _sim(ts: TaskSet, segments: list[list[tuple[int, int | None]]], offsets: list[int],
         protocol: str, periods: int = 3) -> tuple[list[int], bool]:
    rank = {idx: r for r, idx in enumerate(ts.order)}
    tasks = [LockTask(t.period_ns, t.deadline_ns, tuple(segs), off, rank[i])
             for i, (t, segs, off) in enumerate(zip(ts.tasks, segments, offsets,
                                                    strict=True))]
    res = lock_simulate(tasks, max(offsets) + periods * ts.hyperperiod_ns, protocol)
    return res.worst, res.missed


@FAST
@given(lock_sets(deadlines="arbitrary"), st.sampled_from(["pcp", "icpp"]))
def test_fp_response_with_blocking_is_safe(case: Case, protocol: str) -> None:
    """Every simulated response (any phasing, any placement of the critical sections)
    is at most the analysed one, under both ceiling protocols."""
    ts, segments, offsets = case
    rta = response_times(ts)
    worst, _ = _sim(ts, segments, offsets, protocol)
    for r, w in zip(rta.responses, worst, strict=True):
        if r.status is ResponseStatus.BOUNDED:
            assert r.response_ns is not None and w <= r.response_ns, (r.task, w, r)


@FAST
@given(lock_sets(deadlines="constrained"), st.sampled_from(["pcp", "icpp"]))
def test_fp_blocking_is_attained(case: Case, protocol: str) -> None:
    """The critical instant of the analysis, in integer time: the blocker takes its lock
    at 0 (its section first), everybody else is released at 1. The simulated worst
    response of the blocked task is at most the analysis with ``B`` (safe), and usually at
    least the analysis with ``B - 1`` (what integer time leaves of the section after 0):
    that second part is counted as a Hypothesis event, since rare draws do not attain it."""
    ts, segments, _ = case
    blocks = fp_blocking(ts)
    for rank, idx in enumerate(ts.order):
        b = blocks[rank]
        if b.blocking_ns < 2 or b.blocker is None:
            continue
        j = ts.index(b.blocker)
        assert b.resource is not None
        res = int(b.resource[1:])  # the simulator's id of resource "r<id>"
        segs = [list(s) for s in segments]
        cs = dict(next(r for r in ts.resources if r.name == b.resource).accesses)[b.blocker]
        rest = ts.tasks[j].wcet_ns - cs
        segs[j] = [(cs, res), (rest, None)]
        offsets = [1] * len(ts.tasks)
        offsets[j] = 0
        # every section clipped to B - 1: the blocking term of this task becomes B - 1
        shorter = ts.with_resources([
            Resource(r.name, tuple((n, min(c, b.blocking_ns - 1)) for n, c in r.accesses))
            for r in ts.resources])
        assert fp_blocking(shorter)[rank].blocking_ns == b.blocking_ns - 1
        low = response_times(shorter).responses[idx]
        high = response_times(ts).responses[idx]
        if high.status is not ResponseStatus.BOUNDED or \
                low.status is not ResponseStatus.BOUNDED:
            continue
        assert low.response_ns is not None and high.response_ns is not None
        if high.response_ns > ts.tasks[idx].deadline_ns:
            # past its deadline the worst job may still run when the tick simulator stops
            # (it reports completed jobs only): no tightness claim (safety: tests above)
            continue
        worst, _ = _sim(ts, [[(a, b_) for a, b_ in s] for s in segs], offsets, protocol)
        assert worst[idx] <= high.response_ns, (ts.tasks[idx].name,)
        # Attainment (worst >= the analysis with B - 1) holds on most draws but not all:
        # e.g. t0 (T 8, D 7, C 3) under t2 (T 4, C 1), blocked by t1's 2-tick section,
        # analysed 6 with B - 1, observed 5 in this scenario. Counted, not asserted.
        event("blocking attained" if low.response_ns <= worst[idx] else
              "blocking not attained in the constructed scenario")


@FAST
@given(lock_sets(policy=Policy.EDF, deadlines="constrained"))
def test_srp_verdict_is_safe(case: Case) -> None:
    """EDF + SRP: a feasible verdict means no simulated job misses, for any phasing and
    placement of the critical sections."""
    ts, segments, offsets = case
    if not SCHEDULERS[Policy.EDF].feasible(ts):
        return
    _, missed = _sim(ts, segments, offsets, "srp")
    assert not missed


def test_hand_worked_priority_ceiling() -> None:
    """Three rate-monotonic tasks; ``s`` is shared by the highest and the lowest, ``m``
    by the middle and the lowest. PCP/ICPP: the high task can be blocked by the low
    task's section on ``s`` (2); the middle one by the longer of the low task's two
    sections, since ``m``'s ceiling is the middle priority and ``s``'s is above it (3);
    the lowest is never blocked.

    ``hi``: 1 + 2 = 3. ``mid``: w = 3 + 2 + ceil(w/5) 1 -> 7 (two ``hi`` jobs). ``lo``:
    w = 5 + ceil(w/5) 1 + ceil(w/10) 2 -> 9."""
    ts = TaskSet((Task("hi", 5, 5, 1), Task("mid", 10, 10, 2), Task("lo", 20, 20, 5)),
                 Policy.RATE_MONOTONIC, (),
                 (Resource("s", (("hi", 1), ("lo", 2))), Resource("m", (("mid", 1),
                                                                       ("lo", 3)))))
    rta = response_times(ts)
    assert [(r.blocking_ns, r.blocking_resource, r.blocker) for r in rta.responses] == [
        (2, "s", "lo"), (3, "m", "lo"), (0, None, None)]
    assert [r.response_ns for r in rta.responses] == [3, 7, 9]
    # lo locks s at 0, hi arrives at 1 and waits for it (priority inheritance): the
    # simulator reaches the bound minus the 1 ns that integer time loses, never more
    seg = [[(1, 0)], [(1, 1), (1, None)], [(2, 0), (3, 1)]]
    for protocol in ("pcp", "icpp"):
        worst, _ = _sim(ts, seg, [1, 1, 0], protocol)
        assert worst[0] == 2


def test_sha_rajkumar_lehoczky_bound_implies_the_exact_verdict() -> None:
    """Sha, Rajkumar & Lehoczky 1990, Theorem 16: n periodic tasks under the priority
    ceiling protocol (rate monotonic) meet their deadlines if for every i,
    ``C_1/T_1 + ... + C_i/T_i + B_i/T_i <= i (2^(1/i) - 1)``. Here the sufficient test
    passes, so the exact analysis must too; being exact, it admits a longer critical
    section than the bound does (70 against 54, found by hand below)."""
    tasks = (Task("t1", 100, 100, 20), Task("t2", 150, 150, 40), Task("t3", 350, 350, 100))

    def with_cs(cs: int) -> TaskSet:
        return TaskSet(tasks, Policy.RATE_MONOTONIC, (),
                       (Resource("S", (("t1", 5), ("t3", cs))),))

    ts = with_cs(10)
    blocks = [b.blocking_ns for b in fp_blocking(ts)]
    assert blocks == [10, 10, 0]  # t2 suffers ceiling blocking too
    for i in range(3):
        u = sum(Fraction(t.cost_ns, t.period_ns) for t in tasks[: i + 1]) + \
            Fraction(blocks[i], tasks[i].period_ns)
        n = i + 1
        assert (u / n + 1) ** n <= 2  # u <= n (2^(1/n) - 1), exactly
    assert fp_schedulable(ts)
    # t2: w = B + 40 + 20 ceil(w/100) <= 150 holds up to B = 70 (w = 150), not 71
    assert fp_schedulable(with_cs(70))
    assert not fp_schedulable(with_cs(71))
    # the sufficient bound at i = 2 stops at B <= 54
    assert Fraction(20, 100) + Fraction(40, 150) + Fraction(55, 150) > Fraction(8284, 10000)


def test_plain_locks_invert_priorities_without_bound() -> None:
    """Why ``protocol => none`` is an error: with plain locks the high task waits while
    the middle task (which uses no lock) runs; its response grows with the middle task's
    execution time, past the ceiling-protocol bound."""
    for mid in (3, 6, 9):
        ts = TaskSet((Task("hi", 40, 40, 1), Task("mid", 40, 40, mid),
                      Task("lo", 40, 40, 3)), Policy.RATE_MONOTONIC, (),
                     (Resource("s", (("hi", 1), ("lo", 3))),))
        bound = response_times(ts).responses[0].response_ns
        assert bound == 4
        seg = [[(1, 0)], [(mid, None)], [(3, 0)]]
        plain, _ = _sim(ts, seg, [1, 1, 0], "none", periods=1)
        ceiling, _ = _sim(ts, seg, [1, 1, 0], "pcp", periods=1)
        assert ceiling[0] <= bound
        assert plain[0] == 1 + 2 + mid  # waits for lo's section and all of mid


def test_baker_srp_blocking_function() -> None:
    """EDF with the stack resource policy (Baker 1991): preemption levels by relative
    deadline. ``a`` (D 4) and ``c`` (D 12) share ``r``, whose ceiling is ``a``'s level;
    while ``c`` holds ``r`` neither ``a`` nor ``b`` (D 6, no resource, level below the
    ceiling) may start: B(t) = 4 for 4 <= t < 12. The demand alone is feasible; with
    blocking, at t = 4 the jobs due need 1 and ``c``'s section adds 4: infeasible,
    explained by the resource and the blocker."""
    ts = TaskSet((Task("a", 10, 4, 1), Task("b", 10, 6, 3), Task("c", 20, 12, 4)),
                 Policy.EDF, (), (Resource("r", (("a", 1), ("c", 4))),))
    sched = SCHEDULERS[Policy.EDF]
    assert [b.blocking_ns for b in srp_blocking(ts)] == [4, 4, 0]
    why = sched.explain(ts, advice=False)
    assert why.edf is not None and why.edf.feasible
    assert not why.schedulable
    assert why.srp is not None and why.srp.violation is not None
    v = why.srp.violation
    assert (v.t_ns, v.demand_ns, v.blocking_ns, v.blocker, v.resource) == (4, 1, 4, "c", "r")
    # a section of 1 fits: 1 + 1 <= 4 and 4 + 1 <= 6
    assert sched.feasible(ts.with_resources([Resource("r", (("a", 1), ("c", 1)))]))
    # c locks r at 0, a and b arrive at 1: b completes at 8 > 7
    seg = [[(1, 0)], [(3, None)], [(4, 0)]]
    _, missed = _sim(ts, seg, [1, 1, 0], "srp", periods=1)
    assert missed


def test_sensitivity_and_breakdown_go_through_the_exact_verdict() -> None:
    """With blocking, sensitivity is the exact largest wcet (bisection on the verdict
    that includes blocking) and the breakdown factor a verified lower bound whose
    scaled set (critical sections scaled too) is feasible."""
    ts = TaskSet((Task("hi", 5, 5, 1), Task("mid", 10, 10, 2), Task("lo", 20, 20, 4)),
                 Policy.RATE_MONOTONIC, (),
                 (Resource("s", (("hi", 1), ("lo", 2))),))
    for s in sensitivity(ts):
        assert s.max_wcet_ns is not None
        k = ts.index(s.task)

        def at(x: int, k: int = k) -> bool:
            return fp_schedulable(ts.with_tasks([t.with_wcet(x) if i == k else t
                                                 for i, t in enumerate(ts.tasks)]))
        assert at(s.max_wcet_ns) and not at(s.max_wcet_ns + 1)
    bd = breakdown(ts)
    assert bd.scaling_factor is not None and not bd.exact
    a = bd.scaling_factor
    num = int(a * (1 << 16))
    scaled = TaskSet(tuple(t.with_wcet(-(-t.wcet_ns * num >> 16)) for t in ts.tasks),
                     ts.policy, (), tuple(r.scaled(num, 16) for r in ts.resources))
    assert fp_schedulable(scaled)
    # without blocking the set scales further
    assert breakdown(ts.with_resources([])).scaling_factor > a


@FAST
@given(lock_sets(deadlines="arbitrary"))
def test_product_simulator_locks_as_the_brute_force_one(case: Case) -> None:
    """``metah simulate``'s event-driven engine (immediate ceiling under fixed priority,
    SRP under EDF, critical sections at the start of the job in resource order) gives
    exactly the responses of the independent tick-by-tick simulator on the same layout."""

    for edf in (False, True):
        _same_as_brute_force(case[0].with_policy(Policy.EDF) if edf else case[0], case[2],
                             edf)


def _same_as_brute_force(ts: TaskSet, offsets: list[int], edf: bool) -> None:
    from metah_py.analysis.simulate import simulate

    ids = {r.name: int(r.name[1:]) for r in ts.resources}
    segments: list[list[tuple[int, int | None]]] = []
    for t in ts.tasks:
        segs: list[tuple[int, int | None]] = []
        used = 0
        for r in ts.resources:
            cs = dict(r.accesses).get(t.name)
            if cs:
                segs.append((cs, ids[r.name]))
                used += cs
        segs.append((t.wcet_ns - used, None))
        segments.append(segs)
    shifted = ts.with_tasks([Task(t.name, t.period_ns, t.deadline_ns, t.wcet_ns,
                                  offset_ns=o, priority=t.priority)
                             for t, o in zip(ts.tasks, offsets, strict=True)])
    horizon = max(offsets) + 3 * ts.hyperperiod_ns
    product = simulate(shifted, horizon, drain_ns=0, record=False)
    worst, _ = _sim(ts, segments, offsets, "srp" if edf else "icpp")
    # the brute-force run stops at the same instant; compare jobs completed by then
    for st_, w in zip(product.stats, worst, strict=True):
        if st_.max_response_ns is not None or w >= 0:
            assert (st_.max_response_ns if st_.max_response_ns is not None else -1) == w \
                or st_.completed < st_.jobs, (st_.task, st_.max_response_ns, w)
