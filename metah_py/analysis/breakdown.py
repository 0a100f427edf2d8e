"""Exact breakdown scaling factor and breakdown utilization.

Lehoczky, Sha & Ding (1989), "The rate monotonic scheduling algorithm: exact
characterization and average case behavior", RTSS: the *critical scaling factor* is the
largest ``alpha`` such that the set with every execution time multiplied by ``alpha`` is
still schedulable; for constrained deadlines
``alpha* = min_i max_{t in S_i} (t - O_i(t)) / W_i(t)`` over the scheduling points
``S_i = {k T_j <= D_i : j in hp(i) + i} + {D_i}``.  Here only ``wcet_ns`` scales; the
per-job ``overhead_ns`` is fixed (``O_i(t)`` is its demand, ``W_i(t)`` the wcet demand).
For arbitrary deadlines the characterization is applied per job of the level-i busy
period, whose length depends on ``alpha`` (see :mod:`metah_py.analysis.scaling` for why the
walk over jobs is exact).  For EDF, ``alpha*`` is the largest value keeping ``U <= 1`` and
the processor demand ``dbf(t) <= t`` (Baruah, Rosier & Howell 1990).

The **breakdown utilization** is the utilization of the scaled set,
``alpha* U_wcet + U_overhead`` (``= alpha* U`` without overheads).

Fixed-priority pruning: the lowest-priority task is swept first; every other task is
first tested (exact integer RTA) at a dyadic ``alpha'' >= alpha_best``; only tasks that fail
that test are swept.  The answer does not depend on the pruning.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from metah_py.analysis._kernel import Demand
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.rta import fp_schedulable, level_schedulable
from metah_py.analysis.scaling import LimitStatus, ParamLimit, edf_limit, fp_level_limit
from metah_py.analysis.taskset import Policy, TaskSet, exact_ratio_sum

__all__ = ["Breakdown", "breakdown", "edf_breakdown", "fp_breakdown"]

_DYADIC = 1 << 20


@dataclass(frozen=True, slots=True)
class Breakdown:
    """Largest uniform wcet scaling factor keeping the set schedulable."""

    policy: Policy
    status: LimitStatus
    """BOUNDED (``scaling_factor`` set), UNBOUNDED (no wcet matters), INFEASIBLE (not
    schedulable even with all wcets 0) or CAP (gave up; treat as unschedulable)."""
    scaling_factor: Fraction | None
    """``alpha*``: wcets may be multiplied by any ``alpha <= alpha*`` (exact unless
    :attr:`exact` is False, in which case it is a verified lower bound)."""
    breakdown_utilization: Fraction | None
    """``alpha* U_wcet + U_overhead``."""
    utilization: Fraction
    """Utilization of the unscaled set."""
    limiting_task: str | None
    """The task whose deadline (or level utilization) binds at ``alpha*``."""
    limiting_point_ns: int | None
    """The instant (from the critical instant) where the binding condition holds with
    equality, ``None`` when the utilization bound binds."""
    limiting_job: int | None
    exact: bool = True

    @property
    def schedulable(self) -> bool:
        """The unscaled set is schedulable iff ``alpha* >= 1`` (or unbounded)."""
        if self.status is LimitStatus.UNBOUNDED:
            return True
        return self.scaling_factor is not None and self.scaling_factor >= 1


def _finish(ts: TaskSet, policy: Policy, res: ParamLimit, task: str | None) -> Breakdown:
    uw = exact_ratio_sum([(t.wcet_ns, t.period_ns) for t in ts.tasks])
    uo = exact_ratio_sum([(t.overhead_ns, t.period_ns) for t in ts.tasks])
    bu = None if res.value is None else res.value * uw + uo
    return Breakdown(policy, res.status, res.value, bu, uw + uo,
                     task if res.status is not LimitStatus.UNBOUNDED else None,
                     res.point_ns, res.job, res.exact)


def fp_breakdown(ts: TaskSet, order: Sequence[int] | None = None) -> Breakdown:
    """Exact critical scaling factor under fixed priorities (Lehoczky, Sha & Ding 1989)."""
    order = ts.order if order is None else tuple(order)
    policy = ts.policy if ts.policy.is_fixed_priority else Policy.FIXED_PRIORITY
    tasks = [ts.tasks[i] for i in order]
    n = len(tasks)
    a = [t.wcet_ns for t in tasks]
    b = [t.overhead_ns for t in tasks]
    periods = [t.period_ns for t in tasks]
    if n == 0 or not any(a):
        ok = fp_schedulable(ts, order)
        st = LimitStatus.UNBOUNDED if ok else LimitStatus.INFEASIBLE
        return _finish(ts, policy, ParamLimit(st, None, None, None), None)
    res = fp_level_limit(a, b, periods, tasks[-1].deadline_ns, n - 1)
    if res.status in (LimitStatus.INFEASIBLE, LimitStatus.CAP):
        return _finish(ts, policy, res, tasks[-1].name)
    best, best_task = res, tasks[-1].name
    demand: Demand | None = None
    scale_num = 0
    prev_w0 = 0
    for r in range(n - 1):
        t = tasks[r]
        if best.value is not None:
            m = -(-best.value.numerator * _DYADIC // best.value.denominator)  # ceil
            if demand is None or m != scale_num:
                scale_num = m
                demand = Demand([(p * _DYADIC, ai * m + bi * _DYADIC)
                                 for p, ai, bi in zip(periods, a, b, strict=True)])
                prev_w0 = 0
            cost = a[r] * m + b[r] * _DYADIC
            d_scaled = t.deadline_ns * _DYADIC
            if t.deadline_ns <= periods[r] and cost + demand(d_scaled, r) <= d_scaled:
                # one job (constrained deadline) done by its deadline: the level holds at
                # the running limit (prev_w0 stays a lower bound for the levels below)
                continue
            ok, w0 = level_schedulable(cost, periods[r] * _DYADIC, d_scaled,
                                       demand, r, prev_w0 + cost)
            if ok:
                prev_w0 = w0
                continue
            prev_w0 = 0
        res = fp_level_limit(a, b, periods, t.deadline_ns, r, cap=best.value)
        if res.status in (LimitStatus.INFEASIBLE, LimitStatus.CAP):
            return _finish(ts, policy, res, t.name)
        if res.status is LimitStatus.BOUNDED and res.value is not None and (
                best.value is None or res.value < best.value):
            best, best_task = res, t.name
    return _finish(ts, policy, best, best_task)


def edf_breakdown(ts: TaskSet) -> Breakdown:
    """Exact critical scaling factor under EDF (processor demand, Baruah et al. 1990)."""
    tasks = ts.tasks
    a = [t.wcet_ns for t in tasks]
    b = [t.overhead_ns for t in tasks]
    if not any(a):
        ok = edf_demand_test(ts).feasible
        st = LimitStatus.UNBOUNDED if ok else LimitStatus.INFEASIBLE
        return _finish(ts, Policy.EDF, ParamLimit(st, None, None, None), None)
    res = edf_limit(a, b, [t.period_ns for t in tasks], [t.deadline_ns for t in tasks])
    return _finish(ts, Policy.EDF, res, None)


def breakdown(ts: TaskSet) -> Breakdown:
    """The exact critical scaling factor of ``ts`` under its policy (the policy's
    :class:`~metah_py.analysis.schedulers.Scheduler`: :func:`fp_breakdown` or
    :func:`edf_breakdown`).

    With release jitter or blocking on shared resources: a verified lower bound found
    by bisection on the exact verdict (:func:`.jitter_search.jitter_breakdown`; the
    critical sections scale with the wcets)."""
    if ts.has_jitter or ts.has_blocking:
        from metah_py.analysis.jitter_search import jitter_breakdown

        return jitter_breakdown(ts)
    from metah_py.analysis.schedulers import SCHEDULERS  # the table imports this module

    return SCHEDULERS[ts.policy].breakdown(ts)
