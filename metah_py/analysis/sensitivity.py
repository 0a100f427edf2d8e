"""Per-task wcet sensitivity: the largest wcet one task may have, the others unchanged.

For task ``k`` the cost becomes ``C_k(x) = x + overhead_k`` and every other cost is fixed,
an affine family handled exactly by :mod:`metah_py.analysis.scaling`:

* fixed priority: the limit is the minimum over task ``k`` and **every lower-priority
  task** ``i`` (which ``k`` preempts) of the largest wcet keeping that task schedulable;
  higher-priority tasks are unaffected.  Each is found by binary search over integer ns
  against the exact busy-period test (Lehoczky 1990), which is exact because the test is
  monotone in every cost.  (Bini, Di Natale & Buttazzo 2008, "Sensitivity analysis for
  fixed-priority real-time systems", Real-Time Systems 39, give the closed form; the
  integer search gives the same integer.)
* EDF: the largest ``x`` keeping ``U <= 1`` and ``dbf(t) <= t`` (Baruah et al. 1990).

The answer is an integer number of nanoseconds ``floor(lam*)`` (feasibility is monotone in
``x``), so ``max_wcet_ns`` is feasible and ``max_wcet_ns + 1`` is not.

Pruning for fixed priority (does not change the answer): lower-priority tasks are
visited lowest first, and one is searched only if it fails at the current candidate --
first the sufficient checks ``f_i(t) + (x - wcet_k) ceil(t / T_k) <= t`` at ``t = D_i``
and at the last release of ``k`` before ``D_i`` (constrained deadlines), then the exact
test.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from functools import partial

from metah_py.analysis._kernel import Budget, BudgetExhausted, Demand
from metah_py.analysis.rta import level_schedulable
from metah_py.analysis.scaling import LimitStatus, ParamLimit, edf_limit
from metah_py.analysis.taskset import Task, TaskSet, exact_ratio_sum

__all__ = ["MAX_EVALUATIONS", "Sensitivity", "edf_sensitivity", "fp_sensitivity",
           "sensitivity"]

MAX_EVALUATIONS = 2_000_000
"""Demand evaluations one fixed-priority sensitivity analysis (one processor) may spend:
a few seconds. The 1000-task benchmark needs about 500,000."""


@dataclass(frozen=True, slots=True)
class Sensitivity:
    """How far one task's wcet may move with the set still schedulable."""

    task: str
    wcet_ns: int
    status: LimitStatus
    """BOUNDED, INFEASIBLE (not schedulable even with this wcet at 0) or CAP (not
    computed: a work cap was reached)."""
    max_wcet_ns: int | None
    """Largest feasible wcet (exact integer ns); ``None`` unless BOUNDED."""
    limiting_task: str | None
    """The task whose deadline binds (``k`` itself or a lower-priority task)."""
    limiting_point_ns: int | None
    exact: bool = True
    """False: :attr:`max_wcet_ns` is a verified conservative (smaller) value (EDF with a
    saturated processor and a very long test horizon; see :mod:`.scaling`)."""

    @property
    def slack_ns(self) -> int | None:
        """``max_wcet_ns - wcet_ns`` (negative: the wcet must be cut by that much)."""
        return None if self.max_wcet_ns is None else self.max_wcet_ns - self.wcet_ns


def _floor(v: Fraction) -> int:
    return v.numerator // v.denominator


def _make(name: str, wcet: int, res: ParamLimit, limiting: str | None) -> Sensitivity:
    if res.status is LimitStatus.BOUNDED and res.value is not None and res.value >= 0:
        return Sensitivity(name, wcet, res.status, _floor(res.value), limiting, res.point_ns,
                           res.exact)
    status = LimitStatus.INFEASIBLE if res.status is LimitStatus.BOUNDED else res.status
    return Sensitivity(name, wcet, status, None, limiting, res.point_ns)


def fp_sensitivity(ts: TaskSet, order: Sequence[int] | None = None,
                   tasks: Sequence[str] | None = None,
                   max_evaluations: int | None = MAX_EVALUATIONS) -> tuple[Sensitivity, ...]:
    """Exact wcet sensitivity of every task (or of ``tasks``) under fixed priorities.

    Binary search over integer ns against the exact per-level test (feasibility is monotone
    in the wcet), own level first, then every lower-priority level that fails at the
    current candidate.  Upper bound: ``wcet_k + overhead_k <= D_k`` and total ``U <= 1``.

    The searches of one call share ``max_evaluations`` demand evaluations (``None``: no
    limit). Deadlines beyond the periods near full utilization make every test walk a
    long busy period; once the allowance is spent, the remaining tasks get status CAP
    (not computed) instead of the run taking minutes.
    """
    budget = Budget(max_evaluations) if max_evaluations is not None else None
    order = ts.order if order is None else tuple(order)
    by_prio = [ts.tasks[i] for i in order]
    n = len(by_prio)
    periods = [t.period_ns for t in by_prio]
    costs = [t.cost_ns for t in by_prio]
    base = Demand(list(zip(periods, costs, strict=True)))
    # demand of level i at its own deadline (for the sufficient check) and the first-job
    # completion of the unchanged set (a lower bound once a wcet grows)
    dem_at_d = [base(t.deadline_ns, r) + t.cost_ns for r, t in enumerate(by_prio)]
    base_w0 = [0] * n
    first_bad = n
    prev = 0
    for r, t in enumerate(by_prio):
        ok, w0 = level_schedulable(t.cost_ns, t.period_ns, t.deadline_ns, base, r,
                                   prev + t.cost_ns)
        if not ok:
            first_bad = r
            break
        base_w0[r] = prev = w0
    u_total = exact_ratio_sum(list(zip(costs, periods, strict=True)))
    wanted = None if tasks is None else set(tasks)
    out: dict[str, Sensitivity] = {}
    for rk, tk in enumerate(by_prio):
        if wanted is not None and tk.name not in wanted:
            continue
        if first_bad < rk:
            # no wcet of a lower-priority task can repair a higher-priority miss
            out[tk.name] = Sensitivity(tk.name, tk.wcet_ns, LimitStatus.INFEASIBLE, None,
                                       by_prio[first_bad].name, None)
            continue
        # necessary: own job fits its deadline; total utilization <= 1 (a condition of
        # the lowest-priority level)
        u_rest = u_total - Fraction(tk.cost_ns, tk.period_ns)
        hi_u = _floor((1 - u_rest) * tk.period_ns) - tk.overhead_ns
        hi_d = tk.deadline_ns - tk.overhead_ns
        hi = min(hi_u, hi_d)
        limiting = by_prio[-1].name if hi_u < hi_d else tk.name
        # cheap per-level bounds when the unchanged set is schedulable down to level r and
        # r has a constrained deadline (one job): with delta = x - wcet_k,
        #   sufficient  delta <= (D_r - f(D_r)) / ceil(D_r / T_k)
        #   necessary   delta <= (D_r - w_r) / ceil(w_r / T_k)   (w_r: unchanged completion)
        suff: dict[int, int] = {}
        for r in range(rk + 1, n):
            ti = by_prio[r]
            if ti.cost_ns == 0:
                suff[r] = 1 << 62  # no work: always done at release
                continue
            if r >= first_bad or ti.deadline_ns > ti.period_ns:
                continue
            suff[r] = (ti.deadline_ns - dem_at_d[r]) // -(-ti.deadline_ns // tk.period_ns)
            nec = (ti.deadline_ns - base_w0[r]) // -(-base_w0[r] // tk.period_ns)
            if tk.wcet_ns + nec < hi:
                hi = tk.wcet_ns + nec
                limiting = ti.name
        cache: dict[int, Demand] = {}

        def demand_for(x: int, rk: int = rk, tk: Task = tk,
                       cache: dict[int, Demand] = cache) -> Demand:
            d = cache.get(x)
            if d is None:
                d = base.with_cost(rk, x + tk.overhead_ns)
                cache.clear()
                cache[x] = d
            return d

        hints: dict[int, tuple[int, int]] = {}

        def level_ok(r: int, x: int, rk: int = rk, tk: Task = tk,
                     hints: dict[int, tuple[int, int]] = hints) -> bool:
            # The first-job completion is monotone in x: the completion at a smaller
            # feasible x is a valid starting point (fewer iterations).
            t = by_prio[r]
            cost = x + tk.overhead_ns if r == rk else t.cost_ns
            start = base_w0[r] if x >= tk.wcet_ns and r < first_bad else 0
            hint = hints.get(r)
            if hint is not None and hint[0] <= x:
                start = max(start, hint[1])
            ok, w0 = level_schedulable(cost, t.period_ns, t.deadline_ns, demand_for(x), r,
                                       start, budget=budget)
            if ok and (hint is None or hint[0] < x):
                hints[r] = (x, w0)
            return ok

        try:
            x = hi
            floor_ok = tk.wcet_ns if first_bad == n else 0  # known feasible (unchanged set)
            if x >= 0 and not level_ok(rk, x):
                x = _search(partial(level_ok, rk), min(floor_ok, x - 1), x)
                limiting = tk.name
            # lowest priority first: the lowest levels usually bind, after which most
            # higher levels pass the sufficient checks without a search
            for r in range(n - 1, rk, -1):
                if x < 0:
                    break
                ti = by_prio[r]
                s_r = suff.get(r)
                if s_r is not None:
                    if x - tk.wcet_ns <= s_r:
                        continue
                    # second sufficient point: the last release of k before D_r (one job of k
                    # fewer than at D_r); f(t) <= t there proves w <= t <= D_r.
                    t_star = ti.deadline_ns // tk.period_ns * tk.period_ns
                    if t_star >= base_w0[r] > 0 and base(t_star, r) + ti.cost_ns + (
                            x - tk.wcet_ns) * (t_star // tk.period_ns) <= t_star:
                        continue
                if not level_ok(r, x):
                    lo = floor_ok if s_r is None else max(floor_ok, tk.wcet_ns + s_r)
                    x = _search(partial(level_ok, r), min(lo, x - 1), x)
                    limiting = ti.name
        except BudgetExhausted:
            out[tk.name] = Sensitivity(tk.name, tk.wcet_ns, LimitStatus.CAP, None, None, None,
                                       exact=False)
            continue
        if x < 0:
            out[tk.name] = Sensitivity(tk.name, tk.wcet_ns, LimitStatus.INFEASIBLE, None,
                                       limiting, None)
        else:
            out[tk.name] = Sensitivity(tk.name, tk.wcet_ns, LimitStatus.BOUNDED, x, limiting,
                                       None)
    return tuple(out[t.name] for t in ts.tasks if t.name in out)


def _search(ok: Callable[[int], bool], good: int, bad: int) -> int:
    """Largest ``x`` in ``[0, bad)`` with ``ok(x)`` (monotone), ``-1`` if none.

    ``good`` is a hint believed feasible; it is verified (and the search widened to 0
    otherwise)."""
    lo = max(good, 0)
    if not ok(lo):
        if lo == 0 or not ok(0):
            return -1
        bad, lo = lo, 0
    hi = bad  # ok(lo), not ok(hi)
    while hi - lo > 1:
        mid = (lo + hi) // 2
        if ok(mid):
            lo = mid
        else:
            hi = mid
    return lo


def edf_sensitivity(ts: TaskSet, tasks: Sequence[str] | None = None
                    ) -> tuple[Sensitivity, ...]:
    """Exact wcet sensitivity of every task (or of ``tasks``) under EDF."""
    periods = [t.period_ns for t in ts.tasks]
    deadlines = [t.deadline_ns for t in ts.tasks]
    costs = [t.cost_ns for t in ts.tasks]
    n = len(ts.tasks)
    out: list[Sensitivity] = []
    for k, tk in enumerate(ts.tasks):
        if tasks is not None and tk.name not in tasks:
            continue
        a = [0] * n
        a[k] = 1
        b = list(costs)
        b[k] = tk.overhead_ns
        res = edf_limit(a, b, periods, deadlines)
        out.append(_make(tk.name, tk.wcet_ns, res, None))
    return tuple(out)


def sensitivity(ts: TaskSet, tasks: Sequence[str] | None = None, *,
                max_evaluations: int | None = MAX_EVALUATIONS) -> tuple[Sensitivity, ...]:
    """The wcet sensitivity of ``ts`` under its policy (the policy's
    :class:`~metah_py.analysis.schedulers.Scheduler`: :func:`fp_sensitivity` or
    :func:`edf_sensitivity`).

    With release jitter or blocking on shared resources: exact, by bisection on the
    exact verdict (:func:`.jitter_search.jitter_sensitivity`; critical sections stay as
    declared, clipped to the wcet tried)."""
    if ts.has_jitter or ts.has_blocking:
        from metah_py.analysis.jitter_search import jitter_sensitivity

        return jitter_sensitivity(ts, tasks)
    from metah_py.analysis.schedulers import SCHEDULERS  # the table imports this module

    return SCHEDULERS[ts.policy].sensitivity(ts, tasks, max_evaluations=max_evaluations)
