"""The one hot loop of the fixed-priority analyses: the request-bound function.

``demand(w, k) = sum_{j < k} ceil((w + J_j) / T_j) C_j`` over the first ``k`` tasks in
priority order, ``J_j`` the release jitter (0 unless given; Tindell, Burns & Wellings 1994:
a task with jitter ``J`` can release ``ceil((w + J) / T)`` jobs in a window of length
``w``).  It is evaluated with numpy ``int64`` when numpy is importable *and* the result
provably fits (``k * ((w + J_max) // T_min + 1) * C_max < 2^62``), otherwise with Python integers.
Both paths are exact integer arithmetic; numpy only makes long priority levels fast.
"""

from __future__ import annotations

from bisect import bisect_left
from collections.abc import Sequence
from math import gcd
from typing import Any

_np: Any
try:  # numpy is a dependency; the pure-Python path is the fallback.
    import numpy

    _np = numpy
except ImportError:  # pragma: no cover - exercised only without numpy
    _np = None

__all__ = ["Budget", "BudgetExhausted", "Demand"]

_LIMIT = 1 << 62
_SHIFT = 96  # fixed-point bits of the utilization filter
_NUMPY_MIN = 24  # below this many terms a Python loop is as fast
_RUNS = 8  # job counts summed run by run over sorted periods (the rest is divided)


class BudgetExhausted(Exception):
    """Raised by :meth:`Budget.spend` when the allowance is used up (caught by the
    analysis that set the budget, which then reports "not computed")."""


def _sorted_prefix(periods: Sequence[int]) -> int:
    """Length of the longest prefix of ``periods`` in non-decreasing order."""
    for i in range(1, len(periods)):
        if periods[i] < periods[i - 1]:
            return i
    return len(periods)


class Budget:
    """A deterministic allowance of demand evaluations for one advisory computation.

    Counting evaluations instead of seconds keeps the output the same on every machine.
    """

    __slots__ = ("left", "limit")

    def __init__(self, limit: int) -> None:
        self.limit = limit
        self.left = limit

    def spend(self, n: int) -> None:
        self.left -= n
        if self.left < 0:
            raise BudgetExhausted


class Demand:
    """Request-bound function of a priority-ordered list of ``(period, cost)`` pairs."""

    __slots__ = ("_c_max", "_costs", "_delta", "_j_max", "_jit", "_np_c", "_np_j", "_np_t",
                 "_pairs", "_periods", "_prefix", "_sorted", "_t_min", "_u_hi", "_u_lo")

    def __init__(self, pairs: Sequence[tuple[int, int]],
                 jitters: Sequence[int] | None = None) -> None:
        """``pairs``: ``(period, cost)`` in priority order; ``jitters``: the release jitter
        of each entry (``None`` or all zero: none)."""
        self._pairs = list(pairs)
        self._jit: list[int] | None = (list(jitters) if jitters is not None and any(jitters)
                                       else None)
        self._j_max = max(self._jit) if self._jit else 0
        self._np_j: Any = None
        self._periods = [t for t, _ in self._pairs]
        self._costs = [c for _, c in self._pairs]
        self._t_min = min(self._periods, default=1)
        self._c_max = max(self._costs, default=0)
        self._np_t: Any = None
        self._np_c: Any = None
        self._u_lo: list[int] | None = None
        self._u_hi: list[int] | None = None
        self._prefix: list[int] | None = None
        self._delta: tuple[int, int] | None = None  # (k, change of C_k) against _prefix
        self._sorted = _sorted_prefix(self._periods)
        if _np is not None and len(self._pairs) >= _NUMPY_MIN and \
                self._t_min > 0 and max(self._periods) < _LIMIT and self._c_max < _LIMIT:
            self._np_t = _np.array(self._periods, dtype=_np.int64)
            self._np_c = _np.array(self._costs, dtype=_np.int64)
            if self._jit is not None:
                if self._j_max < _LIMIT:
                    self._np_j = _np.array(self._jit, dtype=_np.int64)
                else:
                    self._np_t = self._np_c = None

    @property
    def has_jitter(self) -> bool:
        return self._jit is not None

    def with_cost(self, k: int, cost: int) -> Demand:
        """A copy in which entry ``k`` has cost ``cost`` (cheap: no re-validation)."""
        new = Demand.__new__(Demand)
        new._pairs = list(self._pairs)
        new._pairs[k] = (self._periods[k], cost)
        new._periods = self._periods
        new._sorted = self._sorted
        new._costs = list(self._costs)
        new._costs[k] = cost
        new._t_min = self._t_min
        new._u_lo = new._u_hi = None
        # share this demand's prefix sums, corrected by the one changed cost (a copy per
        # task of a sensitivity analysis: rebuilding them was O(n) each)
        if self._delta is None:
            if self._prefix is None:
                self.cost_sum(0)
            new._prefix = self._prefix
            new._delta = (k, cost - self._costs[k])
        else:
            new._prefix = None
            new._delta = None
        new._c_max = max(self._c_max, cost)
        new._jit = self._jit
        new._j_max = self._j_max
        new._np_j = self._np_j
        new._np_t = self._np_t
        new._np_c = None
        if self._np_t is not None and new._c_max < _LIMIT:
            new._np_c = self._np_c.copy()
            new._np_c[k] = cost
        else:
            new._np_t = None
        return new

    def level_jitter(self, k: int) -> bool:
        """Some of the first ``k`` entries has a release jitter."""
        return self._jit is not None and any(self._jit[:k])

    def level_utilization_le_one(self, k: int, cost: int, period: int,
                                 strict: bool = False) -> bool:
        """Exactly: ``cost/period + sum_{j<k} C_j/T_j <= 1`` (``< 1`` when ``strict``).

        Decided with integer fixed-point bounds (``floor`` and ``ceil`` of
        ``C_j 2^S / T_j``, prefix sums cached) and, only when those cannot decide, with
        exact rational arithmetic.  No floating point.
        """
        if self._u_lo is None or self._u_hi is None:
            lo, hi = [0], [0]
            for t, c in self._pairs:
                q, r = divmod(c << _SHIFT, t)
                lo.append(lo[-1] + q)
                hi.append(hi[-1] + q + (1 if r else 0))
            self._u_lo, self._u_hi = lo, hi
        q, r = divmod(cost << _SHIFT, period)
        one = 1 << _SHIFT
        up = self._u_hi[k] + q + (1 if r else 0)
        down = self._u_lo[k] + q
        if up < one or (up == one and not strict):
            return True
        if down > one or (down == one and strict):
            return False
        den = period
        for t, _ in self._pairs[:k]:
            den = den * t // gcd(den, t)
        num = cost * (den // period) + sum(c * (den // t) for t, c in self._pairs[:k])
        return num < den if strict else num <= den

    def __len__(self) -> int:
        return len(self._pairs)

    def pairs(self, k: int) -> list[tuple[int, int]]:
        """The first ``k`` ``(period, cost)`` pairs."""
        return self._pairs[:k]

    def cost_sum(self, k: int) -> int:
        """``sum_{j<k} C_j`` (prefix sums built on first use: every priority level asks)."""
        if self._prefix is None:
            acc = [0]
            for c in self._costs:
                acc.append(acc[-1] + c)
            self._prefix = acc
        n = len(self._costs)
        m = min(k if k >= 0 else max(n + k, 0), n)  # as costs[:k]
        if self._delta is not None and m > self._delta[0]:
            return self._prefix[m] + self._delta[1]
        return self._prefix[m]

    def _fits(self, w: int, k: int) -> bool:
        return k * ((w + self._j_max) // self._t_min + 1) * self._c_max < _LIMIT

    def __call__(self, w: int, k: int) -> int:
        """``sum_{j<k} ceil((w + J_j) / T_j) C_j`` (exact).

        Without jitter, over a prefix whose periods are non-decreasing (rate monotonic,
        deadline monotonic with implicit deadlines): the entries with ``T_j >= w > 0``
        release exactly one job in the window, so they add ``sum C_j`` (prefix sums,
        found by bisection), those with ``ceil(w / T_j) = m`` for ``m <= 8`` likewise run
        by run, and only the entries with shorter periods are divided."""
        if self._jit is None and w > 0 and k <= self._sorted and k >= _NUMPY_MIN:
            # ceil(w / T_j) <= m  <=>  T_j >= ceil(w / m): over sorted periods the entries
            # releasing exactly m jobs are one run, summed from the prefix sums
            if self._prefix is None:
                self.cost_sum(0)
            pre = self._prefix
            assert pre is not None
            dk, dv = self._delta if self._delta is not None else (k, 0)  # see cost_sum
            periods = self._periods
            tail = 0
            hi = k
            p_hi = pre[hi] + (dv if hi > dk else 0)
            for m in range(1, _RUNS + 1):
                lo = bisect_left(periods, -(-w // m), 0, hi)
                if lo < hi:
                    p_lo = pre[lo] + (dv if lo > dk else 0)
                    tail += m * (p_hi - p_lo)
                    hi, p_hi = lo, p_lo
                    if hi == 0:
                        return tail
            if hi < k:
                return tail + self._divided(w, hi)
        return self._divided(w, k)

    def _divided(self, w: int, k: int) -> int:
        """:meth:`__call__` term by term (numpy ``int64`` when the sum provably fits)."""
        if self._np_t is not None and k >= _NUMPY_MIN and 0 <= w < _LIMIT - self._j_max \
                and self._fits(w, k):
            t = self._np_t[:k]
            if self._np_j is None:
                return int(_np.dot(-((-w) // t), self._np_c[:k]))
            return int(_np.dot(-((-(w + self._np_j[:k])) // t), self._np_c[:k]))
        d = 0
        if self._jit is None:
            for t, c in self._pairs[:k]:
                d += -(-w // t) * c
            return d
        for (t, c), j in zip(self._pairs[:k], self._jit, strict=False):
            d += -(-(w + j) // t) * c
        return d

    def next_point(self, w: int, k: int) -> int | None:
        """The first multiple of one of the first ``k`` periods at or after ``w > 0``: the
        end of the window ``(w - eps, t]`` over which :meth:`__call__` stays constant
        (a scheduling point of Lehoczky, Sha & Ding 1989). ``None`` when ``k == 0`` (no
        release ever changes the demand). Without jitter only."""
        if self._jit is not None:
            raise ValueError("next_point: entries with release jitter")
        if k == 0:
            return None
        if self._np_t is not None and k >= _NUMPY_MIN and 0 < w < _LIMIT // 2:
            t = self._np_t[:k]
            return int((-((-w) // t) * t).min())
        return min(-(-w // t) * t for t in self._periods[:k])

    def jobs(self, w: int, k: int) -> list[int]:
        """``[ceil((w + J_j) / T_j) for j < k]``: the jobs each entry can release in a
        window of length ``w`` (``w > 0``)."""
        if self._jit is not None:
            return [-(-(w + j) // t) for t, j in zip(self._periods[:k], self._jit,
                                                     strict=False)]
        if self._np_t is not None and k >= _NUMPY_MIN and 0 <= w < _LIMIT:
            out: list[int] = (-((-w) // self._np_t[:k])).tolist()
            return out
        return [-(-w // t) for t in self._periods[:k]]

    def fixed_point(self, w: int, base: int, k: int, limit: int | None,
                    max_iterations: int, budget: Budget | None = None) -> int | None:
        """Least fixed point ``>= w`` of ``x = base + demand(x, k)``.

        ``w`` must not exceed the least fixed point (the iteration then climbs to it).
        Returns ``None`` if an iterate exceeds ``limit`` (proof that the fixed point does)
        and ``-1`` when ``max_iterations`` is reached (callers treat that pessimistically).
        Every evaluation is charged to ``budget`` (:class:`BudgetExhausted` when it runs
        out).
        """
        steps = 0
        try:
            for steps in range(1, max_iterations + 1):  # noqa: B007 - counted for the budget
                d = base + self(w, k)
                if d == w:
                    return w
                w = d
                if limit is not None and w > limit:
                    return None
            return -1
        finally:
            if budget is not None:
                budget.spend(steps)
