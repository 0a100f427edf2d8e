"""Exact EDF feasibility: the processor-demand test.

Theory (see ``docs/analysis-core.md``):

* Baruah, Rosier & Howell (1990), "Algorithms and complexity concerning the preemptive
  scheduling of periodic, real-time tasks on one processor", Real-Time Systems 2: a
  synchronous periodic (or sporadic) task set is EDF-feasible iff ``U <= 1`` and
  ``dbf(t) <= t`` for every absolute deadline ``t``, where
  ``dbf(t) = sum_j max(0, floor((t - D_j) / T_j) + 1) C_j``.
* Test horizon.  With ``U < 1``: ``dbf_j(t) <= U_j t`` for ``D_j >= T_j`` and
  ``dbf_j(t) <= U_j t + (T_j - D_j) U_j`` otherwise, so ``dbf(t) <= t`` for all
  ``t >= L_a = sum_{D_j < T_j} (T_j - D_j) U_j / (1 - U)`` (Baruah et al. 1990, with the sum
  restricted to constrained tasks).  With ``U <= 1`` a violation, if any, happens within the
  synchronous busy period ``L_b`` (Ripoll, Crespo & Mok 1996; Spuri 1996).  We test up to
  ``min(L_a, L_b)``.  If no task has ``D_j < T_j``, ``U <= 1`` alone is exact.
* Zhang & Burns (2009), "Schedulability analysis for real-time systems with EDF
  scheduling", IEEE ToC 58(9): Quick Processor-demand Analysis (QPA) walks the deadlines
  backwards from the horizon and visits few of them.  When QPA proves infeasibility, a
  forward scan finds the *first* deadline with ``dbf(t) > t`` for the explanation.

* Release jitter (Spuri 1996, "Analysis of deadline scheduled real-time systems", INRIA
  RR-2772; Zhang & Burns 2009 §6): a job arriving at ``a`` is released in ``[a, a + J]``
  with its deadline at ``a + D``.  The jobs of task ``j`` released at or after ``t1`` with
  deadlines at or before ``t2`` arrive in ``[t1 - J_j, t2 - D_j]``, at most
  ``floor((t2 - t1 - (D_j - J_j)) / T_j) + 1`` of them, and that many are legal: the demand
  bound is the one above with ``D_j`` replaced by ``D_j - J_j``, and the test stays exact
  (feasible iff ``U <= 1`` and ``dbf(t) <= t``).  ``D_j <= J_j`` with ``C_j > 0`` is
  infeasible at once (a job can be released at its deadline).  The synchronous busy period
  that bounds the horizon is the one with jitter (``w = sum ceil((w + J_j) / T_j) C_j``).

``C = wcet_ns + overhead_ns``; all arithmetic is on integers.  Offsets are ignored (the
synchronous pattern is the worst case), so the test is exact for synchronous or sporadic
release and sufficient with offsets.
"""

from __future__ import annotations

import enum
import heapq
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

from metah_py.analysis._kernel import Demand
from metah_py.analysis.taskset import TaskSet, exact_ratio_sum

_np: Any
try:  # numpy is a dependency; the pure-Python path is the fallback.
    import numpy

    _np = numpy
except ImportError:  # pragma: no cover - exercised only without numpy
    _np = None

__all__ = [
    "DemandBound",
    "DemandViolation",
    "EdfResult",
    "EdfStatus",
    "edf_demand_test",
    "edf_feasible",
]

_LIMIT = 1 << 62
DEFAULT_MAX_POINTS = 2_000_000
"""Cap on the number of test points / iterations of one EDF test."""


class DemandBound:
    """``dbf(t) = sum_j max(0, floor((t - D_j) / T_j) + 1) C_j`` (exact integers)."""

    __slots__ = ("_c_max", "_np_c", "_np_d", "_np_t", "_t_min", "costs", "deadlines",
                 "periods")

    def __init__(self, periods: Sequence[int], deadlines: Sequence[int],
                 costs: Sequence[int]) -> None:
        self.periods = list(periods)
        self.deadlines = list(deadlines)
        self.costs = list(costs)
        self._t_min = min(self.periods, default=1)
        self._c_max = max(self.costs, default=0)
        self._np_t: Any = None
        self._np_d: Any = None
        self._np_c: Any = None
        if (_np is not None and len(self.periods) >= 24 and max(self.periods) < _LIMIT
                and max(self.deadlines) < _LIMIT and self._c_max < _LIMIT):
            self._np_t = _np.array(self.periods, dtype=_np.int64)
            self._np_d = _np.array(self.deadlines, dtype=_np.int64)
            self._np_c = _np.array(self.costs, dtype=_np.int64)

    def __call__(self, t: int) -> int:
        """``dbf(t)``."""
        n = len(self.periods)
        if self._np_t is not None and 0 <= t < _LIMIT and \
                n * (t // self._t_min + 1) * self._c_max < _LIMIT:
            k = (t - self._np_d) // self._np_t + 1
            return int(_np.dot(_np.maximum(k, 0), self._np_c))
        total = 0
        for p, d, c in zip(self.periods, self.deadlines, self.costs, strict=True):
            if t >= d:
                total += ((t - d) // p + 1) * c
        return total

    def jobs(self, t: int) -> list[int]:
        """Per task, the number of jobs with release and deadline in ``[0, t]``."""
        return [max(0, (t - d) // p + 1) for p, d in zip(self.periods, self.deadlines,
                                                          strict=True)]

    def last_deadline_before(self, t: int) -> int | None:
        """``max {k T_j + D_j < t}`` or ``None`` if no deadline precedes ``t``."""
        best: int | None = None
        for p, d in zip(self.periods, self.deadlines, strict=True):
            if d < t:
                cand = (t - 1 - d) // p * p + d
                if best is None or cand > best:
                    best = cand
        return best


class EdfStatus(enum.Enum):
    """Outcome of the processor-demand test."""

    FEASIBLE = "feasible"
    UTILIZATION_EXCEEDED = "utilization-exceeded"
    DEMAND_EXCEEDED = "demand-exceeded"
    ITERATION_CAP = "iteration-cap"
    """A cap was reached; reported infeasible (pessimistic)."""


@dataclass(frozen=True, slots=True)
class DemandViolation:
    """The first absolute deadline ``t`` at which the demand exceeds the supply ``t``."""

    t_ns: int
    demand_ns: int
    jobs: tuple[tuple[str, int], ...]
    """Per task with work due by ``t``: (name, number of jobs due in ``[0, t]``)."""

    @property
    def excess_ns(self) -> int:
        """``demand - t`` (> 0)."""
        return self.demand_ns - self.t_ns


@dataclass(frozen=True, slots=True)
class EdfResult:
    """Verdict and explanation of the EDF processor-demand test."""

    status: EdfStatus
    utilization: Fraction
    horizon_ns: int | None
    """Last instant that had to be tested (``None`` when ``U <= 1`` alone decides)."""
    busy_period_ns: int | None
    """Synchronous busy period when it was computed."""
    points_tested: int
    first_violation: DemandViolation | None

    @property
    def feasible(self) -> bool:
        """True iff the set is EDF-feasible (exact for synchronous/sporadic release)."""
        return self.status is EdfStatus.FEASIBLE


def _busy_period(demand: Demand, n: int, limit: int | None, max_iterations: int) -> int | None:
    w = demand.cost_sum(n)
    if w == 0:
        return 0
    r = demand.fixed_point(w, 0, n, limit, max_iterations)
    if r is None or r < 0:
        return None
    return r


def _first_violation(dbf: DemandBound, names: Sequence[str], upto: int | None,
                     max_points: int) -> tuple[DemandViolation | None, int]:
    """Scan absolute deadlines in increasing order (heap) until ``dbf(t) > t``."""
    heap = [(d, j) for j, d in enumerate(dbf.deadlines)]
    heapq.heapify(heap)
    demand = 0
    points = 0
    while heap and points < max_points:
        t = heap[0][0]
        if upto is not None and t > upto:
            break
        while heap and heap[0][0] == t:
            _, j = heapq.heappop(heap)
            demand += dbf.costs[j]
            heapq.heappush(heap, (t + dbf.periods[j], j))
        points += 1
        if demand > t:
            jobs = tuple((names[j], k) for j, k in enumerate(dbf.jobs(t)) if k > 0)
            return DemandViolation(t, demand, jobs), points
    return None, points


def edf_demand_test(ts: TaskSet, *, max_points: int = DEFAULT_MAX_POINTS) -> EdfResult:
    """Exact EDF feasibility of ``ts`` (Baruah, Rosier & Howell 1990; QPA, Zhang & Burns 2009).

    The policy field of ``ts`` is ignored: this answers "would EDF schedule this set?".
    """
    tasks = ts.tasks
    names = [t.name for t in tasks]
    periods = [t.period_ns for t in tasks]
    jitters = [t.jitter_ns for t in tasks]
    # with jitter, a job's deadline is D - J after its latest release (Spuri 1996)
    costs = [t.cost_ns for t in tasks]
    # (a job without work has no demand: its deadline only needs to be positive here)
    deadlines = [t.deadline_ns - t.jitter_ns if t.cost_ns else max(1, t.deadline_ns - t.jitter_ns)
                 for t in tasks]
    u = exact_ratio_sum(list(zip(costs, periods, strict=True)))
    late = [j for j in range(len(tasks)) if deadlines[j] <= 0]
    if late:
        # a job can be released at (or after) its deadline: it misses whatever runs
        at_once = DemandViolation(0, sum(costs[j] for j in late),
                                  tuple((names[j], 1) for j in late))
        return EdfResult(EdfStatus.DEMAND_EXCEEDED, u, 0, None, 1, at_once)
    dbf = DemandBound(periods, deadlines, costs)
    if u > 1:
        # Find the first violating deadline for the explanation: dbf(t) >= U t - sum D_j U_j,
        # so a violation exists at or before sum(D_j U_j) / (U - 1) + max T.
        bound = sum(Fraction(d * c, p) for p, d, c in zip(periods, deadlines, costs,
                                                           strict=True)) / (u - 1)
        upto = int(bound) + max(periods) + max(deadlines)
        viol, pts = _first_violation(dbf, names, upto, max_points)
        return EdfResult(EdfStatus.UTILIZATION_EXCEEDED, u, None, None, pts, viol)
    constrained = [j for j in range(len(tasks)) if deadlines[j] < periods[j] and costs[j] > 0]
    if not constrained:
        return EdfResult(EdfStatus.FEASIBLE, u, None, None, 0, None)
    la: int | None = None
    if u < 1:
        num = sum(Fraction((periods[j] - deadlines[j]) * costs[j], periods[j])
                  for j in constrained)
        la = int(num / (1 - u)) + 1
    demand = Demand(list(zip(periods, costs, strict=True)), jitters)
    lb = _busy_period(demand, len(tasks), la, 100_000)
    if lb is None and la is None:
        return EdfResult(EdfStatus.ITERATION_CAP, u, None, None, 0, None)
    horizon = lb if la is None else (la if lb is None else min(la, lb))
    assert horizon is not None
    # QPA (Zhang & Burns 2009, Theorem 6).
    d_min = min(deadlines)
    t_opt = dbf.last_deadline_before(horizon + 1)
    points = 0
    feasible = True
    if t_opt is not None:
        t = t_opt
        while points < max_points:
            points += 1
            h = dbf(t)
            if h > t:
                feasible = False
                break
            if h <= d_min:
                break
            if h < t:
                t = h
            else:
                nxt = dbf.last_deadline_before(t)
                if nxt is None:
                    break
                t = nxt
        else:
            return EdfResult(EdfStatus.ITERATION_CAP, u, horizon, lb, points, None)
    if feasible:
        return EdfResult(EdfStatus.FEASIBLE, u, horizon, lb, points, None)
    viol, pts = _first_violation(dbf, names, horizon, max_points)
    return EdfResult(EdfStatus.DEMAND_EXCEEDED, u, horizon, lb, points + pts, viol)


def edf_feasible(ts: TaskSet) -> bool:
    """``edf_demand_test(ts).feasible``."""
    return edf_demand_test(ts).feasible
