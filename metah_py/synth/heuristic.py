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
from collections.abc import Callable
from fractions import Fraction

from metah_py.synth.budget import Budget
from metah_py.synth.determine import Assignment
from metah_py.synth.levels import Levels
from metah_py.synth.oracle import Check, Oracle
from metah_py.synth.problem import Problem

__all__ = ["descend"]


def _ok(oracle: Oracle, a: Assignment) -> Check | None:
    chk = oracle.check(None, a)
    return chk if chk.ok else None


def descend(prob: Problem, oracle: Oracle, weights: dict[str, Fraction], budget: Budget,
            tick: Callable[[], None] | None = None) -> Check | None:
    """The best verified assignment the heuristic reaches within ``budget``: the
    constructive start (from the shortest periods up) when it works, else the longest
    periods, then the descent. ``tick`` is called at every step (progress)."""
    tick = tick or _nothing
    start = _construct(prob, oracle, weights, budget, tick) or _start(prob, oracle, budget)
    if start is None:
        return None
    fast = _descend_fast(prob, oracle, weights, budget, start, tick)
    if fast is not None:
        return fast
    return _descend_checked(prob, oracle, weights, budget, start)


def _nothing() -> None:
    pass


def _order(prob: Problem, free: list[str], periods: dict[str, int],
           weights: dict[str, Fraction]) -> list[str]:
    """Largest possible weighted gain first."""
    return sorted(free, key=lambda p: -(weights.get(p, Fraction(1))
                                        * (periods[p] - prob.free_period[p].minimum)))


def _processors_only(oracle: Oracle) -> bool:
    """Whether the oracle's verdict is the processors' schedulability alone (no flow,
    queue, constraint or parameter): then the incremental analysis decides each step and
    the oracle judges only the result."""
    return not oracle.full and not oracle.inner.active


def _descend_fast(prob: Problem, oracle: Oracle, weights: dict[str, Fraction],
                  budget: Budget, start: Check, tick: Callable[[], None]) -> Check | None:
    """The descent on the incremental analysis (:mod:`metah_py.synth.levels`): a move is
    re-analysed only on the processors and priority levels it can change. ``None`` when
    that analysis disagrees with the oracle (then :func:`_descend_checked` runs)."""
    options = dict(start.assignment.options)
    periods = dict(start.assignment.periods)
    lv = Levels(prob, {**{p: d.maximum for p, d in prob.free_period.items()}, **periods},
                options, budget)
    if not lv.schedulable():
        return None
    alone = _processors_only(oracle)
    best = start
    free = [p for p in prob.free_period if p in periods]
    improved = True
    while improved and not budget.expired():
        improved = False
        for p in _order(prob, free, periods, weights):
            if budget.expired():
                break
            tick()
            dom = prob.free_period[p]
            cur = periods[p]
            held: dict[int, Check] = {}

            def test(v: int, p: str = p, held: dict[int, Check] = held) -> bool:
                if not lv.feasible_with(p, v):
                    return False
                if alone:
                    return True
                chk = _ok(oracle, _assignment(prob, {**periods, p: v}, options))
                if chk is not None:
                    held[v] = chk
                return chk is not None

            cands = [v for v in dom.enumerate() if v < cur] if dom.finite else None
            found = _lowest_value(test, dom.minimum, cur, cands, budget)
            if found is not None:
                periods[p] = found
                lv.move(p, found)
                if not alone:
                    best = held[found]
                improved = True
    if alone and periods != start.assignment.periods:
        chk = _ok(oracle, _assignment(prob, periods, options))
        if chk is None:
            return None  # the incremental analysis disagreed with the oracle
        best = chk
    return best


def _lowest_value(test: Callable[[int], bool], minimum: int, cur: int,
                  cands: list[int] | None, budget: Budget) -> int | None:
    """The shortest value below ``cur`` that passes ``test`` (binary search: the
    feasible values are assumed to be the longer ones; the caller verifies)."""
    best: int | None = None
    if cands is not None:
        lo, hi = 0, len(cands)  # find the first index whose value is feasible
        while lo < hi and not budget.expired():
            mid = (lo + hi) // 2
            if test(cands[mid]):
                best, hi = cands[mid], mid
            else:
                lo = mid + 1
        return best
    lo_v, hi_v = minimum, cur - 1
    while lo_v <= hi_v and not budget.expired():
        mid = (lo_v + hi_v) // 2
        if test(mid):
            best, hi_v = mid, mid - 1
        else:
            lo_v = mid + 1
    return best


def _descend_checked(prob: Problem, oracle: Oracle, weights: dict[str, Fraction],
                     budget: Budget, start: Check) -> Check:
    """The descent with a full judgement by the oracle at every step (the fallback)."""
    best = start
    periods = dict(best.assignment.periods)
    options = dict(best.assignment.options)
    free = [p for p in prob.free_period if p in periods]
    improved = True
    while improved and not budget.expired():
        improved = False
        for p in _order(prob, free, periods, weights):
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
               budget: Budget, tick: Callable[[], None] = _nothing) -> Check | None:
    """From every free period at its shortest, lengthen periods until the exact analysis
    accepts. At each step the processor (and mode) with the largest total lateness is
    relieved: its lowest-priority process that misses is the *victim*, and the move is
    the one-step lengthening, of the victim's period or of one above it (nothing else
    interferes with it), that cuts the victim's lateness most per unit of the objective.
    A move is judged incrementally (:mod:`metah_py.synth.levels`): the victim's level
    alone for each candidate, then the levels the chosen move can change. Only for
    finite domains and fixed priorities, one option per choice (the best quality)."""
    if prob.free_priority_cpus or any(not d.finite for d in prob.free_period.values()):
        return None
    options = {c.name: max(c.options, key=lambda o: o.quality).name for c in prob.app.choices}
    doms = {p: d.enumerate() for p, d in prob.free_period.items()}
    idx = {p: 0 for p in doms}
    lv = Levels(prob, {p: doms[p][0] for p in doms}, options, budget)
    if any(tl.edf for tl in lv.sets):
        return None  # not guided for EDF: the longest periods start instead
    steps = 0
    while not budget.expired() and steps < 50 * max(1, len(doms)):
        steps += 1
        tick()
        late = [(lv.set_badness(tl), k) for k, tl in enumerate(lv.sets) if tl.misses()]
        if not late:
            return _ok(oracle, _assignment(prob, lv.periods, options))
        tl = lv.sets[max(late, key=lambda x: (x[0], -x[1]))[1]]
        rank = tl.misses()[-1]
        victim = tl.tasks[tl.order[rank]].name
        before = tl.badness(rank)

        def step_up(p: str) -> int | None:
            return doms[p][idx[p] + 1] if p in doms and idx[p] + 1 < len(doms[p]) else None

        def score(p: str, v: int, gain: Fraction) -> Fraction:
            return gain / (weights.get(p, Fraction(1)) * (v - lv.periods[p]))

        best_move: tuple[Fraction, str] | None = None
        for k in range(rank + 1):
            p = tl.tasks[tl.order[k]].name
            v = step_up(p)
            if v is None:
                continue
            gain = before - lv.victim_badness(tl, victim, p, v)
            if gain > 0 and (best_move is None or score(p, v, gain) > best_move[0]):
                best_move = (score(p, v, gain), p)
        if best_move is None:
            # no single lengthening relieves the victim: the set's total lateness decides
            total = lv.set_badness(tl)
            for t in list(tl.tasks):
                v = step_up(t.name)
                if v is None:
                    continue
                gain = total - lv.set_badness(tl, t.name, v)
                if gain > 0 and (best_move is None or score(t.name, v, gain) > best_move[0]):
                    best_move = (score(t.name, v, gain), t.name)
        if best_move is None:
            return None
        p = best_move[1]
        idx[p] += 1
        lv.move(p, doms[p][idx[p]])
    return None


def _assignment(prob: Problem, periods: dict[str, int], options: dict[str, str]
                ) -> Assignment:
    return Assignment({p: v for p, v in periods.items() if prob.is_present(p, options)},
                      {}, {}, options)


def _start(prob: Problem, oracle: Oracle, budget: Budget) -> Check | None:
    """Every free period at its longest, the options by quality: the first combination
    the oracle accepts. The first is judged even when the budget has run out (the
    constructive start used it up): one judgement beyond the heuristic's share, so that
    a slow start still leaves a verified answer."""
    choices = prob.app.choices
    ranked = [sorted(c.options, key=lambda o: -o.quality) for c in choices]
    for k, combo in enumerate(itertools.islice(itertools.product(*ranked), 64)):
        if k > 0 and budget.expired():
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
