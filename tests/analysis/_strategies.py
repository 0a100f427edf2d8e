"""Hypothesis strategies and oracles shared by the analysis tests.

Periods come from a small grid whose lcm is 120, so every hyperperiod is at most 120 and
the simulator (the independent oracle) stays fast.
"""

from __future__ import annotations

from fractions import Fraction

from hypothesis import strategies as st

from metah_py.analysis import Policy, Task, TaskSet

PERIODS = (2, 3, 4, 5, 6, 8, 10, 12, 15, 20, 24, 30, 40, 60, 120)


@st.composite
def tasks_(draw: st.DrawFn, deadlines: str = "implicit", overhead: bool = False,
           offsets: bool = False, name: str = "t") -> Task:
    period = draw(st.sampled_from(PERIODS))
    wcet = draw(st.integers(0, period))
    ovh = draw(st.integers(0, 1)) if overhead else 0
    if wcet + ovh == 0:
        wcet = 1
    if deadlines == "implicit":
        d = period
    elif deadlines == "constrained":
        d = draw(st.integers(1, period))
    else:
        d = draw(st.integers(1, 3 * period))
    off = draw(st.integers(0, period)) if offsets else 0
    return Task(name, period, d, wcet, ovh, None, off)


@st.composite
def tasksets(draw: st.DrawFn, policy: Policy = Policy.RATE_MONOTONIC, min_n: int = 1,
             max_n: int = 5, deadlines: str = "implicit", overhead: bool = False,
             offsets: bool = False, max_u: Fraction | None = Fraction(1)) -> TaskSet:
    n = draw(st.integers(min_n, max_n))
    ts = [draw(tasks_(deadlines, overhead, offsets, f"t{i}")) for i in range(n)]
    if max_u is not None:
        # shrink costs until the set's utilization is at most max_u (keeps sim exact)
        while sum(Fraction(t.cost_ns, t.period_ns) for t in ts) > max_u:
            j = max(range(n), key=lambda k: Fraction(ts[k].cost_ns, ts[k].period_ns))
            t = ts[j]
            if t.wcet_ns > 0:
                ts[j] = t.with_wcet(t.wcet_ns - 1)
            else:
                ts[j] = Task(t.name, t.period_ns, t.deadline_ns, 0, 0, None, t.offset_ns)
    return TaskSet(tuple(ts), policy)


def scaled(ts: TaskSet, alpha: Fraction) -> TaskSet:
    """The set with every wcet times ``alpha``, exactly: time is multiplied by
    ``alpha.denominator`` (periods, deadlines, overheads, offsets) so wcets stay integers;
    job counts per hyperperiod are unchanged."""
    p, q = alpha.numerator, alpha.denominator
    return TaskSet(tuple(Task(t.name, t.period_ns * q, t.deadline_ns * q, t.wcet_ns * p,
                              t.overhead_ns * q, None, t.offset_ns * q, t.priority)
                         for t in ts.tasks), ts.policy, ts.order)


def with_wcet(ts: TaskSet, k: int, wcet: int) -> TaskSet:
    tasks = list(ts.tasks)
    tasks[k] = tasks[k].with_wcet(wcet)
    return TaskSet(tuple(tasks), ts.policy, ts.order)


def sim_feasible(ts: TaskSet) -> bool:
    """The independent oracle: ``U <= 1`` and no miss in the simulated schedule (exact
    for synchronous release: the schedule is periodic from 0 with period H)."""
    from metah_py.analysis import simulate

    if ts.utilization > 1:
        return False
    return simulate(ts, record=False).misses == 0
