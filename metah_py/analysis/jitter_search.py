"""Breakdown utilization and wcet sensitivity of task sets with release jitter or blocking
on shared resources, by search on the exact verdict (``docs/analysis.md``, "Release
jitter", "Shared data and blocking").

The affine-cost engine of :mod:`.scaling` walks the scheduling points of jitter-free
sets; with jitter the interference term is ``ceil((t + J_j) / T_j)``, so instead:

* **sensitivity** of task ``k``: the largest integer wcet with the set still schedulable,
  found by bisection on ``[0, D_k - overhead_k]`` with the exact verdict
  (:func:`.rta.fp_schedulable` with jitter, Tindell, Burns & Wellings 1994; or the EDF
  demand test with jitter, Spuri 1996). Schedulability is monotone in one task's wcet
  (more work never helps), so the result is **exact**.
* **breakdown**: the largest uniform factor ``alpha`` (to ``2^-16``) such that every wcet
  scaled by ``alpha`` (rounded up) keeps the set schedulable, by bisection on dyadic
  factors: a **verified lower bound** (``exact=False``).

Both are bounded by a deterministic count of verdicts (past it: "not computed").
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from fractions import Fraction

from metah_py.analysis.breakdown import Breakdown
from metah_py.analysis.scaling import LimitStatus
from metah_py.analysis.sensitivity import Sensitivity
from metah_py.analysis.taskset import TaskSet, exact_ratio_sum

__all__ = ["MAX_VERDICTS", "jitter_breakdown", "jitter_sensitivity", "verdict"]

MAX_VERDICTS = 1_500
"""Exact verdicts one search may spend (deterministic work cap)."""
_BITS = 16


def verdict(ts: TaskSet) -> bool:
    """The exact verdict of ``ts`` under its policy (jitter and blocking included: the
    policy's :class:`~metah_py.analysis.schedulers.Scheduler`)."""
    from metah_py.analysis.schedulers import SCHEDULERS  # the table imports this module

    return SCHEDULERS[ts.policy].feasible(ts)


class _Counter:
    def __init__(self, limit: int) -> None:
        self.left = limit

    def __call__(self, ok: Callable[[int], bool], x: int) -> bool | None:
        if self.left <= 0:
            return None
        self.left -= 1
        return ok(x)


def jitter_sensitivity(ts: TaskSet, tasks: Sequence[str] | None = None,
                       max_verdicts: int = MAX_VERDICTS, *,
                       judge: Callable[[TaskSet], bool] = verdict
                       ) -> tuple[Sensitivity, ...]:
    """Exact largest wcet of each task (all others unchanged), by bisection on ``judge``
    (default: the exact verdict of the policy; it must be monotone in every wcet)."""
    spend = _Counter(max_verdicts)
    out: list[Sensitivity] = []
    for k, tk in enumerate(ts.tasks):
        if tasks is not None and tk.name not in tasks:
            continue

        def ok(x: int, k: int = k) -> bool:
            return judge(ts.with_tasks([t.with_wcet(x) if i == k else t
                                          for i, t in enumerate(ts.tasks)]))

        hi = tk.deadline_ns - tk.overhead_ns - tk.jitter_ns
        zero = spend(ok, 0)
        if zero is None:
            out.append(Sensitivity(tk.name, tk.wcet_ns, LimitStatus.CAP, None, None, None))
            continue
        if not zero or hi < 0:
            out.append(Sensitivity(tk.name, tk.wcet_ns, LimitStatus.INFEASIBLE, None, None,
                                   None))
            continue
        lo, capped = 0, False  # ok(lo) holds; ok(hi + 1) fails (cost above the deadline)
        top = hi + 1
        while top - lo > 1:
            mid = (lo + top) // 2
            got = spend(ok, mid)
            if got is None:
                capped = True
                break
            lo, top = (mid, top) if got else (lo, mid)
        if capped:
            out.append(Sensitivity(tk.name, tk.wcet_ns, LimitStatus.CAP, None, None, None))
        else:
            out.append(Sensitivity(tk.name, tk.wcet_ns, LimitStatus.BOUNDED, lo, tk.name,
                                   None))
    return tuple(out)


def jitter_breakdown(ts: TaskSet, max_verdicts: int = MAX_VERDICTS, *,
                     judge: Callable[[TaskSet], bool] = verdict) -> Breakdown:
    """A verified lower bound of the critical scaling factor (bisection, ``2^-16``, on
    ``judge``: default the exact verdict of the policy)."""
    uw = exact_ratio_sum([(t.wcet_ns, t.period_ns) for t in ts.tasks])
    uo = exact_ratio_sum([(t.overhead_ns, t.period_ns) for t in ts.tasks])
    spend = _Counter(max_verdicts)

    def at(num: int) -> bool:  # alpha = num / 2^_BITS; critical sections scale too
        return judge(TaskSet(tuple(t.with_wcet(-(-t.wcet_ns * num >> _BITS))
                                     for t in ts.tasks), ts.policy, ts.order,
                               tuple(r.scaled(num, _BITS) for r in ts.resources)))

    def scaled(alpha: Fraction) -> bool | None:
        num = alpha * (1 << _BITS)
        assert num.denominator == 1
        return spend(at, int(num))

    def result(status: LimitStatus, value: Fraction | None) -> Breakdown:
        bu = None if value is None else value * uw + uo
        return Breakdown(ts.policy, status, value, bu, uw + uo, None, None, None,
                         exact=False)

    if not any(t.wcet_ns for t in ts.tasks):
        first = spend(lambda _: judge(ts), 0)
        return result(LimitStatus.UNBOUNDED if first else LimitStatus.INFEASIBLE, None)
    base = scaled(Fraction(0))
    if base is None:
        return result(LimitStatus.CAP, None)
    if not base:
        return result(LimitStatus.INFEASIBLE, None)
    # no factor can push the utilization above 1 (kept on the dyadic grid)
    top = Fraction(int((1 - uo) / uw * (1 << _BITS)), 1 << _BITS)
    lo, hi = Fraction(0), min(Fraction(1), top)
    while True:
        got = scaled(hi)
        if got is None:
            return result(LimitStatus.CAP, None)
        if not got:
            break
        if hi >= top:
            return result(LimitStatus.BOUNDED, hi)
        lo, hi = hi, min(hi * 2, top)
    step = Fraction(1, 1 << _BITS)
    while hi - lo > step:
        mid = Fraction(((lo + hi) / 2 * (1 << _BITS)).__floor__(), 1 << _BITS)
        if mid <= lo:
            break
        got = scaled(mid)
        if got is None:
            return result(LimitStatus.BOUNDED, lo) if lo > 0 else result(LimitStatus.CAP,
                                                                          None)
        lo, hi = (mid, hi) if got else (lo, mid)
    return result(LimitStatus.BOUNDED, lo)
