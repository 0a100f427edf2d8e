"""Per-task wcet sensitivity: the largest wcet one task may have, the others unchanged.

For task ``k`` the cost becomes ``C_k(x) = x + overhead_k`` and every other cost is fixed,
an affine family handled exactly by :mod:`metah_py.analysis.scaling`:

* fixed priority: the limit is the minimum over task ``k`` and **every lower-priority
  task** ``i`` (which ``k`` preempts) of the exact per-task limit (the scheduling-point
  characterization of Lehoczky, Sha & Ding 1989 applied per job of the busy period,
  Lehoczky 1990); higher-priority tasks are unaffected.  This is the exact form of the
  sensitivity analysis of Bini, Di Natale & Buttazzo (2008), "Sensitivity analysis for
  fixed-priority real-time systems", Real-Time Systems 39.
* EDF: the largest ``x`` keeping ``U <= 1`` and ``dbf(t) <= t`` (Baruah et al. 1990).

The answer is an integer number of nanoseconds ``floor(lam*)`` (feasibility is monotone in
``x``), so ``max_wcet_ns`` is feasible and ``max_wcet_ns + 1`` is not.

Pruning for fixed priority (does not change the answer): a lower-priority task is
swept only if it fails a sufficient check at the current candidate -- first
``demand_i(D_i) + (x - wcet_k) ceil(D_i / T_k) <= D_i``, then the exact integer RTA.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from metah_py.analysis._kernel import Demand
from metah_py.analysis.rta import level_schedulable
from metah_py.analysis.scaling import LimitStatus, ParamLimit, edf_limit, fp_level_limit
from metah_py.analysis.taskset import Policy, TaskSet

__all__ = ["Sensitivity", "edf_sensitivity", "fp_sensitivity", "sensitivity"]


@dataclass(frozen=True, slots=True)
class Sensitivity:
    """How far one task's wcet may move with the set still schedulable."""

    task: str
    wcet_ns: int
    status: LimitStatus
    """BOUNDED, INFEASIBLE (not schedulable even with this wcet at 0) or CAP."""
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
                   tasks: Sequence[str] | None = None) -> tuple[Sensitivity, ...]:
    """Exact wcet sensitivity of every task (or of ``tasks``) under fixed priorities."""
    order = ts.order if order is None else tuple(order)
    by_prio = [ts.tasks[i] for i in order]
    n = len(by_prio)
    periods = [t.period_ns for t in by_prio]
    costs = [t.cost_ns for t in by_prio]
    base = Demand(list(zip(periods, costs, strict=True)))
    # demand of level i at its own deadline (for the sufficient check)
    dem_at_d = [base(t.deadline_ns, r) + t.cost_ns for r, t in enumerate(by_prio)]
    wanted = None if tasks is None else set(tasks)
    # First unschedulable rank of the unchanged set: no wcet of a lower-priority task can
    # repair it, so every task below it gets INFEASIBLE.
    first_bad = n
    for r, t in enumerate(by_prio):
        if not level_schedulable(t.cost_ns, t.period_ns, t.deadline_ns, base, r)[0]:
            first_bad = r
            break
    out: dict[str, Sensitivity] = {}
    for rk, tk in enumerate(by_prio):
        if wanted is not None and tk.name not in wanted:
            continue
        if first_bad < rk:
            out[tk.name] = Sensitivity(tk.name, tk.wcet_ns, LimitStatus.INFEASIBLE, None,
                                       by_prio[first_bad].name, None)
            continue
        a = [0] * n
        a[rk] = 1
        b = list(costs)
        b[rk] = tk.overhead_ns
        res = fp_level_limit(a, b, periods, tk.deadline_ns, rk)
        if res.status is not LimitStatus.BOUNDED or res.value is None or res.value < 0:
            out[tk.name] = _make(tk.name, tk.wcet_ns, res, tk.name)
            continue
        best, best_name = res, tk.name
        x = _floor(res.value)
        demand: Demand | None = None
        demand_x = -1
        for r in range(rk + 1, n):
            ti = by_prio[r]
            delta = x - tk.wcet_ns
            if ti.deadline_ns <= ti.period_ns and \
                    dem_at_d[r] + delta * -(-ti.deadline_ns // tk.period_ns) <= ti.deadline_ns:
                continue
            if demand is None or demand_x != x:
                cs = list(costs)
                cs[rk] = x + tk.overhead_ns
                demand = Demand(list(zip(periods, cs, strict=True)))
                demand_x = x
            ok, _ = level_schedulable(ti.cost_ns, ti.period_ns, ti.deadline_ns, demand, r)
            if ok:
                continue
            res = fp_level_limit(a, b, periods, ti.deadline_ns, r, cap=best.value)
            if res.status is not LimitStatus.BOUNDED or res.value is None or res.value < 0:
                best, best_name = res, ti.name
                break
            if best.value is None or res.value < best.value:
                best, best_name = res, ti.name
                x = _floor(res.value)
        out[tk.name] = _make(tk.name, tk.wcet_ns, best, best_name)
    return tuple(out[t.name] for t in ts.tasks if t.name in out)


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


def sensitivity(ts: TaskSet, tasks: Sequence[str] | None = None) -> tuple[Sensitivity, ...]:
    """:func:`edf_sensitivity` or :func:`fp_sensitivity` according to ``ts.policy``."""
    if ts.policy is Policy.EDF:
        return edf_sensitivity(ts, tasks)
    return fp_sensitivity(ts, tasks=tasks)
