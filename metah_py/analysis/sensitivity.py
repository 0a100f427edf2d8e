"""Per-task wcet sensitivity: the largest wcet one task may have, the others unchanged.

For task ``k`` the cost becomes ``C_k(x) = x + overhead_k`` and every other cost is fixed,
an affine family handled exactly by :mod:`metah_py.analysis.scaling`:

* fixed priority: the limit is the minimum over task ``k`` and **every lower-priority
  task** ``i`` (which ``k`` preempts) of the largest wcet keeping that task schedulable;
  higher-priority tasks are unaffected.  A level that the cheap bounds below do not
  settle for a second task is tabulated once (:class:`_SlackTable`: its slack at every
  scheduling point, whose running maximum answers every task above it in
  ``O(D_r / T_k)``); the others are found by a bisection over integer ns against the
  exact busy-period test (Lehoczky 1990), which is exact because the test is monotone in
  every cost, and whose passing probes jump to the end of their window (:func:`_climb`).
  (Bini, Di Natale & Buttazzo 2008, "Sensitivity analysis for fixed-priority real-time
  systems", Real-Time Systems 39, give the closed form; the integer search gives the same
  integer.) ``method="bisect"`` is the plain binary search, kept as the reference the
  property tests compare against (``tests/analysis/test_sensitivity_table.py``). 1,000
  rate-monotonic tasks (periods 1 ms - 1 s, U = 0.7): 27.4 s -> 4.5 s CPU, identical
  results (``bench/bench_sensitivity.py``).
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
from typing import Any, Literal

from metah_py.analysis._kernel import _LIMIT, Budget, BudgetExhausted, Demand, _np
from metah_py.analysis.rta import DEFAULT_MAX_ITERATIONS, level_schedulable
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
                   max_evaluations: int | None = MAX_EVALUATIONS,
                   method: Literal["climb", "bisect"] = "climb",
                   on_task: Callable[[int, int], None] | None = None
                   ) -> tuple[Sensitivity, ...]:
    """Exact wcet sensitivity of every task (or of ``tasks``) under fixed priorities.

    Own level first, then every lower-priority level that fails at the current candidate
    (feasibility is monotone in the wcet): a level's exact limit comes from its slack
    table once it has one, else from a search against the exact level test (``method``:
    ``"climb"``, the bisection whose passing probes jump, or ``"bisect"``, the plain one;
    both exact, the same result). Upper bound: ``wcet_k + overhead_k <= D_k`` and total
    ``U <= 1``.

    ``on_task(done, total)`` is called as each task's limit is settled (progress lines
    only; it never changes a result).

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
    # per level: deadline, demand at it, unchanged completion, "the cheap bounds apply"
    # (work, schedulable as given, constrained deadline), "no work"
    vec: tuple[Any, ...] | None = None
    if _np is not None and n > 1 and max(max(dem_at_d), max(t.deadline_ns
                                                            for t in by_prio)) < _LIMIT:
        vec = (_np.array([t.deadline_ns for t in by_prio], dtype=_np.int64),
               _np.array(dem_at_d, dtype=_np.int64),
               _np.array(base_w0, dtype=_np.int64),
               _np.array([t.cost_ns > 0 and r < first_bad and t.deadline_ns <= t.period_ns
                          for r, t in enumerate(by_prio)], dtype=bool),
               _np.array([t.cost_ns == 0 for t in by_prio], dtype=bool))
    wanted = None if tasks is None else set(tasks)
    out: dict[str, Sensitivity] = {}
    tables: dict[int, _SlackTable | None] = {}
    checked: dict[int, int] = {}
    total = n if wanted is None else sum(1 for t in by_prio if t.name in wanted)
    for rk, tk in enumerate(by_prio):
        if wanted is not None and tk.name not in wanted:
            continue
        if on_task is not None:
            on_task(len(out), total)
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
        suff_v: Any = None
        if vec is not None and rk + 1 < n:
            # the same bounds for every lower level at once (numpy int64: every operand
            # was checked to fit)
            dl, dem, w0s, elig, idle = (a[rk + 1:] for a in vec)
            suff_v = (dl - dem) // -(-dl // tk.period_ns)
            nec_v = _np.where(elig, (dl - w0s) // _np.maximum(-(-w0s // tk.period_ns), 1),
                              _np.int64(_LIMIT))
            at = int(nec_v.argmin())
            if elig[at] and tk.wcet_ns + int(nec_v[at]) < hi:
                hi = tk.wcet_ns + int(nec_v[at])
                limiting = by_prio[rk + 1 + at].name
        else:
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

        def fixed(r: int, x: int, rk: int = rk, tk: Task = tk,
                  hints: dict[int, tuple[int, int]] = hints) -> int | None:
            # Least fixed point of level r's first job with task k's wcet at x, or None
            # past D_r (constrained deadline: the first job decides the level).
            t = by_prio[r]
            if r == rk:
                own, extra = x + tk.overhead_ns, 0
            else:
                own, extra = t.cost_ns, x - tk.wcet_ns
            w = base_w0[r] if x >= tk.wcet_ns and r < first_bad else 0
            hint = hints.get(r)
            if hint is not None and hint[0] <= x:
                w = max(w, hint[1])
            tkp, limit = tk.period_ns, t.deadline_ns
            steps = 0
            try:
                while True:
                    steps += 1
                    if steps > DEFAULT_MAX_ITERATIONS:
                        raise BudgetExhausted
                    d = own + base(w, r)
                    if extra:
                        d += -(-w // tkp) * extra
                    if d == w:
                        break
                    if d > limit:
                        return None
                    w = d
            finally:
                if budget is not None:
                    budget.spend(steps)
            if hint is None or hint[0] < x:
                hints[r] = (x, w)
            return w

        def best_at(r: int, x: int, w: int, rk: int = rk, tk: Task = tk) -> int:
            # w is level r's fixed point at wcet x; its demand stays constant up to the
            # next scheduling point t' (or D_r), where the job also fits with the largest
            # wcet floor((t' - F) / c): F the demand without k's wcet, c its job count.
            t = by_prio[r]
            nxt = base.next_point(w, r) if w > 0 else None
            end = t.deadline_ns if nxt is None else min(nxt, t.deadline_ns)
            if w == 0:
                return x
            if r == rk:
                return end - tk.overhead_ns - base(w, r)
            jobs = -(-w // tk.period_ns)
            return tk.wcet_ns + (end - t.cost_ns - base(w, r)) // jobs

        def search(r: int, good: int, bad: int) -> int:
            t = by_prio[r]
            if method == "bisect" or t.deadline_ns > t.period_ns:
                return _search(partial(level_ok, r), good, bad)
            return _climb(partial(fixed, r), partial(best_at, r), good, bad)

        try:
            x = hi
            floor_ok = tk.wcet_ns if first_bad == n else 0  # known feasible (unchanged set)
            if x >= 0 and not level_ok(rk, x):
                x = search(rk, min(floor_ok, x - 1), x)
                limiting = tk.name
            # lowest priority first: the lowest levels usually bind, after which most
            # higher levels pass the sufficient checks without a search
            levels: Sequence[int] = range(n - 1, rk, -1)
            if suff_v is not None and vec is not None and x >= 0:
                # a level passing the sufficient check now passes it for every smaller x
                dl, dem, w0s, elig, idle = (a[rk + 1:] for a in vec)
                keep = ~idle & ~(elig & (suff_v >= x - tk.wcet_ns))
                levels = (_np.flatnonzero(keep)[::-1] + (rk + 1)).tolist()
                suff = {r: int(suff_v[r - rk - 1]) for r in levels if elig[r - rk - 1]}
            for r in levels:
                if x < 0:
                    break
                ti = by_prio[r]
                s_r = suff.get(r)
                if s_r is not None:
                    if x - tk.wcet_ns <= s_r:
                        continue
                    # second sufficient point: the last release of k before D_r (one job of k
                    # fewer than at D_r); f(t) <= t there proves w <= t <= D_r.
                    # Bracketed first without a demand evaluation: for w0 <= t* <= D_r,
                    # w0 = C_r + base(w0) <= C_r + base(t*) <= C_r + base(D_r).
                    t_star = ti.deadline_ns // tk.period_ns * tk.period_ns
                    if t_star >= base_w0[r] > 0:
                        extra = (x - tk.wcet_ns) * (t_star // tk.period_ns)
                        if base_w0[r] + extra > t_star:
                            pass  # fails at t*: the exact level test below decides
                        elif dem_at_d[r] + extra <= t_star or \
                                base(t_star, r) + ti.cost_ns + extra <= t_star:
                            continue
                table = tables.get(r)
                if table is None and r not in tables:
                    checked[r] = checked.get(r, 0) + 1
                    if checked[r] == 2 and r < first_bad and \
                            ti.deadline_ns <= ti.period_ns and method == "climb":
                        # a level the cheap bounds do not settle for several tasks:
                        # tabulate it once (exact for every task above it)
                        table = tables[r] = _SlackTable.build(periods, costs, r,
                                                              ti.deadline_ns)
                if table is not None:
                    x_r = tk.wcet_ns + table.delta(tk.period_ns)
                    if x_r < x:
                        x, limiting = x_r, ti.name
                    continue
                if not level_ok(r, x):
                    lo = floor_ok if s_r is None else max(floor_ok, tk.wcet_ns + s_r)
                    x = search(r, min(lo, x - 1), x)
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


TABLE_MAX_POINTS = 2_000_000
"""Releases one level's slack table (:class:`_SlackTable`) may hold (about 50 MB while
it is built); a level with more is searched per task instead."""


class _SlackTable:
    """Slack of one fixed-priority level ``r`` (constrained deadline, schedulable as
    given) at every scheduling point, for the wcet limits of all tasks above it at once.

    With ``W(t) = C_r + sum_{j<r} ceil(t/T_j) C_j`` and ``s(t) = t - W(t)``, level ``r``
    stays schedulable when task ``k < r`` grows by ``delta`` iff some ``t <= D_r`` has
    ``s(t) >= delta ceil(t/T_k)`` (Lehoczky, Sha & Ding 1989: only the scheduling points,
    the multiples of the ``T_j`` and ``D_r``, need testing). On
    ``((m-1) T_k, m T_k]`` the job count of ``k`` is ``m``, and a point of an earlier
    window with a non-negative slack is at least as good with its smaller count, so
    ``delta_max = max_m floor(P(min(m T_k, D_r)) / m)`` where ``P`` is the running
    maximum of ``s`` over the points (Bini, Di Natale & Buttazzo 2008 state the limit as
    the maximum over points; the running maximum lets one table answer every ``k``).
    Negative slacks cannot win: the level is schedulable as given, so some
    ``s(t) >= 0``. Built with numpy ``int64`` only when every sum provably fits."""

    __slots__ = ("_deadline", "_points", "_prefix")

    def __init__(self, points: Any, prefix: Any, deadline: int) -> None:
        self._points = points
        self._prefix = prefix
        self._deadline = deadline

    @classmethod
    def build(cls, periods: Sequence[int], costs: Sequence[int], r: int,
              deadline: int) -> _SlackTable | None:
        """The table of level ``r`` (priority order), or ``None`` (no numpy, too many
        releases, or sums that might not fit ``int64``)."""
        if _np is None or r == 0:
            return None
        counts = [-(-deadline // periods[j]) for j in range(r)]
        total = sum(counts)
        bound = costs[r] + sum(c * costs[j] for j, c in enumerate(counts))
        if total > TABLE_MAX_POINTS or max(bound, deadline) >= _LIMIT // 2:
            return None
        times = _np.concatenate([_np.arange(c, dtype=_np.int64) * periods[j]
                                 for j, c in enumerate(counts)])
        work = _np.repeat(_np.array(costs[:r], dtype=_np.int64),
                          _np.array(counts, dtype=_np.int64))
        order = _np.argsort(times, kind="stable")
        times, work = times[order], work[order]
        done = _np.concatenate((_np.zeros(1, dtype=_np.int64), _np.cumsum(work)))
        points = _np.append(times[times > 0], _np.int64(deadline))  # sorted: times < D
        points = points[_np.concatenate((points[1:] != points[:-1], [True]))]
        # W(t): the releases strictly before t (a release at t starts after the window)
        demand = costs[r] + done[_np.searchsorted(times, points, side="left")]
        prefix = _np.maximum.accumulate(points - demand)
        return cls(points, prefix, deadline)

    def delta(self, period: int) -> int:
        """Largest growth of the cost of a higher-priority task of period ``period``
        that keeps the level schedulable (may be negative: the level is lost)."""
        jobs = _np.arange(1, -(-self._deadline // period) + 1, dtype=_np.int64)
        ends = _np.minimum(jobs * period, self._deadline)
        best = self._prefix[_np.searchsorted(self._points, ends, side="right") - 1]
        return int((best // jobs).max())


def _climb(fixed: Callable[[int], int | None], best_at: Callable[[int, int], int],
           good: int, bad: int) -> int:
    """Largest ``x`` in ``[0, bad)`` whose level test passes (``bad`` fails), ``-1`` if
    none, for a level with a constrained deadline: a bisection whose feasible probes jump.

    ``fixed(x)`` is the first job's least fixed point at wcet ``x`` (``None``: past the
    deadline); ``best_at(x, w)`` the largest wcet that the window ending at the
    scheduling point after ``w`` admits (``>= x``, and feasible: that point is a
    witness). A passing probe therefore raises the feasible end to ``best_at`` instead of
    the probe itself; the test is exact and monotone in ``x``, so the result is the
    bisection's. ``good`` (a hint believed feasible) is verified first."""
    lo = max(good, 0)
    w = fixed(lo)
    if w is None:
        if lo == 0:
            return -1
        bad, lo = lo, 0
        w = fixed(0)
        if w is None:
            return -1
    lo = min(best_at(lo, w), bad - 1)
    hi = bad
    while hi - lo > 1:
        mid = (lo + hi) // 2
        w = fixed(mid)
        if w is None:
            hi = mid
        else:
            lo = min(best_at(mid, w), hi - 1)
    return lo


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


def edf_sensitivity(ts: TaskSet, tasks: Sequence[str] | None = None,
                    on_task: Callable[[int, int], None] | None = None
                    ) -> tuple[Sensitivity, ...]:
    """Exact wcet sensitivity of every task (or of ``tasks``) under EDF (``on_task`` as
    in :func:`fp_sensitivity`)."""
    periods = [t.period_ns for t in ts.tasks]
    deadlines = [t.deadline_ns for t in ts.tasks]
    costs = [t.cost_ns for t in ts.tasks]
    n = len(ts.tasks)
    out: list[Sensitivity] = []
    for k, tk in enumerate(ts.tasks):
        if tasks is not None and tk.name not in tasks:
            continue
        if on_task is not None:
            on_task(len(out), n if tasks is None else len(set(tasks)))
        a = [0] * n
        a[k] = 1
        b = list(costs)
        b[k] = tk.overhead_ns
        res = edf_limit(a, b, periods, deadlines)
        out.append(_make(tk.name, tk.wcet_ns, res, None))
    return tuple(out)


def sensitivity(ts: TaskSet, tasks: Sequence[str] | None = None, *,
                max_evaluations: int | None = MAX_EVALUATIONS,
                on_task: Callable[[int, int], None] | None = None
                ) -> tuple[Sensitivity, ...]:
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

    return SCHEDULERS[ts.policy].sensitivity(ts, tasks, max_evaluations=max_evaluations,
                                             on_task=on_task)
