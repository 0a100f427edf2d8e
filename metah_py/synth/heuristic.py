"""A fast heuristic for ``max-rate``: sensitivity-guided descent, every step verified.

Start from every free period at its longest (the least load; for each choice the option
of highest quality that works there), then repeatedly shorten one period as far as the
exact analysis still accepts (binary search over its domain, the others fixed: the
period's *sensitivity*), taking the process with the largest weighted gain first, until
no period can be shortened. Every assignment it keeps was judged feasible by the same
oracle as the search (the exact analysis, constraints and parameters included), so its
result is a *verified* assignment; it is not proved optimal.

It serves twice (:mod:`metah_py.synth.search`): as an early incumbent, the bound Z3 must
beat (when Z3 then proves that nothing is better, the incumbent is optimal), and as the
answer when Z3 does not finish in time (status ``feasible``).
"""

from __future__ import annotations

import itertools
from fractions import Fraction

from metah_py.synth.budget import ORACLE_UNITS, Budget
from metah_py.synth.determine import Assignment
from metah_py.synth.oracle import Check, Oracle
from metah_py.synth.problem import Problem

__all__ = ["descend"]


def _ok(oracle: Oracle, a: Assignment) -> Check | None:
    chk = oracle.check(None, a)
    return chk if chk.ok else None


def descend(prob: Problem, oracle: Oracle, weights: dict[str, Fraction], budget: Budget
            ) -> Check | None:
    """The best verified assignment the heuristic reaches within ``budget``: the
    constructive start (from the shortest periods up) when it works, else the longest
    periods, then the descent."""
    start = _construct(prob, oracle, weights, budget) or _start(prob, oracle, budget)
    if start is None:
        return None
    best = start
    periods = dict(best.assignment.periods)
    options = dict(best.assignment.options)
    free = [p for p in prob.free_period if p in periods]
    improved = True
    while improved and not budget.expired():
        improved = False
        # largest possible weighted gain first
        order = sorted(free, key=lambda p: -(weights.get(p, Fraction(1))
                                             * (periods[p] - prob.free_period[p].minimum)))
        for p in order:
            if budget.expired():
                break
            dom = prob.free_period[p]
            cur = periods[p]
            cands = [v for v in dom.enumerate() if v < cur] if dom.finite else None
            found = _lowest(oracle, prob, periods, options, p, cur, cands, budget)
            if found is not None:
                periods[p] = found[0]
                best = found[1]
                improved = True
    return best


def _construct(prob: Problem, oracle: Oracle, weights: dict[str, Fraction],
               budget: Budget) -> Check | None:
    """From every free period at its shortest, lengthen periods until the exact analysis
    accepts: at each step the lowest-priority process that misses is relieved by
    lengthening the period, its own or one above it, that cuts its lateness most per
    unit of the objective. Only for finite domains, one option per choice (the first)."""
    from metah_py.analysis.rta import response_times
    from metah_py.analysis.system import mode_tasksets
    from metah_py.analysis.taskset import Policy
    from metah_py.synth.determine import determine

    if prob.free_priority_cpus or any(not d.finite for d in prob.free_period.values()):
        return None
    options = {c.name: max(c.options, key=lambda o: o.quality).name for c in prob.app.choices}
    doms = {p: d.enumerate() for p, d in prob.free_period.items()}
    idx = {p: 0 for p in doms}
    periods = {p: doms[p][0] for p in doms}

    def lateness(per: dict[str, int]) -> tuple[int, list[tuple[str, str, int]]]:
        """Total lateness and the misses (mode, process, lateness) under ``per``."""
        budget.charge(ORACLE_UNITS * max(1, len(prob.members)))
        sysd = determine(prob.system, prob.app.name, _assignment(prob, per, options))
        app = next(a for a in sysd.applications if a.name == prob.app.name)
        total, misses = 0, []
        for mode in prob.modes:
            for ts, _ in mode_tasksets(sysd, app, mode).values():
                if ts.policy is Policy.EDF:
                    return -1, []  # not guided for EDF: use the other start
                for r in response_times(ts).responses:
                    if not r.schedulable:
                        late = (r.lateness_ns if r.lateness_ns is not None
                                else 10 * r.deadline_ns)
                        total += late
                        misses.append((mode.name, r.task, late))
        return total, misses

    steps = 0
    while not budget.expired() and steps < 50 * max(1, len(doms)):
        steps += 1
        total, misses = lateness(periods)
        if total < 0:
            return None
        if not misses:
            return _ok(oracle, _assignment(prob, periods, options))
        best_move: tuple[Fraction, str] | None = None
        for p in doms:
            if idx[p] + 1 >= len(doms[p]):
                continue
            trial = {**periods, p: doms[p][idx[p] + 1]}
            t2, _ = lateness(trial)
            gain = total - t2
            if gain <= 0:
                continue
            cost = weights.get(p, Fraction(1)) * (doms[p][idx[p] + 1] - periods[p])
            score = Fraction(gain) / cost
            if best_move is None or score > best_move[0]:
                best_move = (score, p)
        if best_move is None:
            return None
        p = best_move[1]
        idx[p] += 1
        periods[p] = doms[p][idx[p]]
    return None


def _assignment(prob: Problem, periods: dict[str, int], options: dict[str, str]
                ) -> Assignment:
    return Assignment({p: v for p, v in periods.items() if prob.is_present(p, options)},
                      {}, {}, options)


def _start(prob: Problem, oracle: Oracle, budget: Budget) -> Check | None:
    choices = prob.app.choices
    ranked = [sorted(c.options, key=lambda o: -o.quality) for c in choices]
    for combo in itertools.islice(itertools.product(*ranked), 64):
        if budget.expired():
            return None
        options = {c.name: o.name for c, o in zip(choices, combo, strict=True)}
        periods = {p: d.maximum for p, d in prob.free_period.items()}
        if prob.free_priority_cpus:
            return None  # the order is Z3's to choose
        chk = _ok(oracle, _assignment(prob, periods, options))
        if chk is not None:
            return chk
    return None


def _lowest(oracle: Oracle, prob: Problem, periods: dict[str, int], options: dict[str, str],
            p: str, cur: int, cands: list[int] | None, budget: Budget
            ) -> tuple[int, Check] | None:
    """The shortest period of ``p`` below ``cur`` that is still feasible (binary search:
    the feasible values are assumed to be the longer ones; each answer is verified)."""
    best: tuple[int, Check] | None = None

    def test(v: int) -> Check | None:
        return _ok(oracle, _assignment(prob, {**periods, p: v}, options))

    if cands is not None:
        lo, hi = 0, len(cands)  # find the first index whose value is feasible
        while lo < hi and not budget.expired():
            mid = (lo + hi) // 2
            chk = test(cands[mid])
            if chk is not None:
                best, hi = (cands[mid], chk), mid
            else:
                lo = mid + 1
        return best
    dom = prob.free_period[p]
    lo_v, hi_v = dom.minimum, cur - 1
    while lo_v <= hi_v and not budget.expired():
        mid = (lo_v + hi_v) // 2
        chk = test(mid)
        if chk is not None:
            best, hi_v = (mid, chk), mid - 1
        else:
            lo_v = mid + 1
    return best
