"""Exact worst-case response times under preemptive EDF.

Theory:

* Spuri (1996), "Analysis of deadline scheduled real-time systems", INRIA research report
  RR-2772, section 4 (also George, Rivierre & Spuri 1996, INRIA RR-2966, and Buttazzo,
  *Hard Real-Time Computing Systems*, ch. 4).  For independent periodic or sporadic tasks
  with arbitrary relative deadlines (``D < T``, ``D = T`` and ``D > T``) under preemptive
  EDF, the worst-case response of task ``i`` is found in a busy period that starts at 0
  with every *other* task released synchronously at 0 and then as early as possible,
  while the job of ``i`` under analysis is released at some offset ``a >= 0`` and the
  earlier jobs of ``i`` at ``a - T_i, a - 2 T_i, ... >= 0``.  Its deadline is
  ``a + D_i``; only jobs with deadlines ``<= a + D_i`` delay it, so its completion is the
  least fixed point of

      ``w(a) = W_i(w, a + D_i) + (1 + floor(a / T_i)) C_i``,
      ``W_i(t, d) = sum_{j != i, D_j <= d} min(ceil(t / T_j), 1 + floor((d - D_j) / T_j)) C_j``

  and its response is ``R_i(a) = max(C_i, w(a) - a)``.  ``R_i = max_a R_i(a)`` over
  ``a`` in ``[0, L)``, ``L`` the synchronous busy period, and it suffices to try
  ``a in A = {k T_j + D_j - D_i >= 0 : j any task (i included), k >= 0} cap [0, L)``.

* Which offsets matter (Spuri's argument, sharpened).  Let ``J`` be any job of ``i``
  (release ``r``, deadline ``d = r + D_i``, completion ``f``) in any legal arrival
  sequence and ``t0 <= r`` the last instant before ``r`` with no pending job of deadline
  ``<= d``.  ``[t0, f)`` is busy with jobs of deadline ``<= d`` released in ``[t0, f)``
  (``J`` loses ties); shift ``t0`` to 0 and let ``a = r - t0``.  Sporadic arrivals put at
  most ``min(ceil(t / T_j), 1 + floor((d - D_j) / T_j))`` such jobs of each task ``j``
  (``i`` included) in ``[0, t)``, so the processor stays busy at least until the
  **synchronous level-d busy period** ``B(d)``, the least ``t > 0`` with
  ``sum_{D_j <= d} min(ceil(t / T_j), 1 + floor((d - D_j) / T_j)) C_j <= t``:
  ``B(d) >= f - t0 > a >= floor(a / T_i) T_i``.  Call an offset with
  ``B(a + D_i) > floor(a / T_i) T_i`` *in the window*.  For such an offset every job of
  ``i`` counted by Spuri's formula is released before ``B(d)``, so Spuri's fixed point is
  exactly ``w(a) = B(a + D_i)`` and the response of ``J`` is at most
  ``B(a + D_i) - a = R_i(a)``.  Moreover ``f - t0 <= L`` (no busy period outlasts the
  synchronous one), so ``a < L``.  Between two consecutive points of ``A`` both
  ``B(a + D_i)`` and ``floor(a / T_i)`` are constant, so ``B(a + D_i) - a`` decreases and
  its maximum sits on a point of ``A``.  Hence

      ``R_i = max { B(a + D_i) - a : a in A cap [0, L), a in the window }``

  is a safe bound on every response, and it is Spuri's maximum restricted to a subset of
  his offsets with the same values, so it is not larger than his exact value: the two
  coincide.  (Offsets not in the window are exactly those where Spuri's formula counts
  jobs of ``i`` that the level-``d`` busy period does not reach; they never carry the
  maximum.)  ``R_i >= B(D_i) >= C_i``, so the ``max(C_i, .)`` is implied.

* Pruning.  ``B`` does not depend on ``i``; it is non-decreasing in ``d``, at most ``L``,
  and changes only at the absolute deadline of a job released before the current window
  ``B``: deadlines of jobs released at or after it (in particular of jobs released at or
  after ``L``) are skipped without evaluation.  For own job ``q`` of ``i``
  (``q T_i <= a < (q + 1) T_i``) the offsets in the window form a suffix of the block
  (``B`` being non-decreasing), and on it ``B(a + D_i) - a`` only increases where ``B``
  steps up: the candidates are the first offset of that suffix that is a block start
  ``a = q T_i`` and the evaluated deadlines ``t_k`` inside the block, where the response
  is ``D_i + (B(t_k) - t_k)``.  No pruning loses the maximum.

Implementation: one event-driven sweep over the absolute deadlines computes ``B`` at every
deadline where it can change, each fixed point starting from the previous one (a lower
bound).  Every task waits in exactly one of two heaps: a *deadline* heap (its next
uncounted job is due after the current level ``d``) or a *release* heap (its next
uncounted job is due but released at or after the current window; it enters when the
fixed-point iteration passes that release).  Each job of the synchronous busy period is
counted once: ``O(N log n)`` for the ``N = sum_j ceil(L / T_j)`` jobs in ``[0, L)``.  Per
task ``i`` the blocks then cost one bisection and one slice maximum each,
``O(L / T_i log N)`` plus ``O(N)`` element comparisons.

Conventions:

* ``C = wcet_ns + overhead_ns``; all arithmetic is on Python integers (exact); only the
  utilization is a :class:`fractions.Fraction`.
* **Ties between equal absolute deadlines: the job under analysis loses them** (every
  other job whose absolute deadline equals ``a + D_i`` is counted in its window, the
  ``D_j <= d`` of the formula).  This is Spuri's convention and the pessimistic one, so
  the result is safe whatever tie-break the run-time scheduler uses, and exact for a
  scheduler that breaks ties against the task under analysis.  Jobs of one task run in
  release order.
* Boundedness: with ``U > 1`` the backlog grows without bound and so does every response
  under EDF (status :attr:`EdfResponseStatus.UNBOUNDED`, response ``None``).  With
  ``U <= 1`` the synchronous busy period ``L`` is finite (at most the hyperperiod).
* Caps (``max_points``): at most that many fixed-point steps for ``L``, at most that many
  jobs ``N`` in the synchronous busy period (memory and time are ``O(N)``) and at most
  that many steps (heap events plus fixed-point steps) in the sweep.  Reaching a cap
  yields :attr:`EdfResponseStatus.ITERATION_CAP` with response ``None`` for every task
  (treated as unschedulable), never an optimistic number.

Exact vs conservative: the response is exact (attained by a legal arrival sequence, the
pattern above) for independent sporadic tasks, and for periodic tasks whose offsets are
unknown or free, under a scheduler that breaks deadline ties against the task under
analysis.  It is a safe upper bound (possibly larger than what actually happens) for a
scheduler with another tie-break, for periodic tasks with fixed offsets -- including the
fully synchronous periodic set, whose worst response can be smaller because the critical
pattern releases task ``i`` at ``a mod T_i``; ``Task.offset_ns`` is ignored -- and for
execution times below the WCET.
"""

from __future__ import annotations

import enum
import heapq
from bisect import bisect_left, bisect_right
from dataclasses import dataclass
from fractions import Fraction

from metah_py.analysis._kernel import Demand
from metah_py.analysis.taskset import Task, TaskSet, exact_ratio_sum

__all__ = [
    "DEFAULT_MAX_POINTS",
    "EdfInterference",
    "EdfResponse",
    "EdfResponseResult",
    "EdfResponseStatus",
    "edf_response_times",
]

DEFAULT_MAX_POINTS = 2_000_000
"""Cap on the fixed-point steps for ``L``, on the jobs in ``[0, L)`` and on sweep steps.

Two million jobs take a few seconds and a few hundred MB; 100 tasks with periods from 1 ms
to 1 s at ``U = 0.99`` have about ``10^5``."""


class EdfResponseStatus(enum.Enum):
    """How the response-time computation of one task ended."""

    BOUNDED = "bounded"
    """The exact worst-case response time (Spuri 1996) was computed."""
    UNBOUNDED = "unbounded"
    """``U > 1``: the backlog, hence every response, grows without bound."""
    ITERATION_CAP = "iteration-cap"
    """A cap was reached; treated as unbounded (pessimistic)."""


@dataclass(frozen=True, slots=True)
class EdfInterference:
    """Jobs of one other task inside the critical job's window ``[0, busy_window)``."""

    task: str
    jobs: int
    """``min(ceil(w / T_j), 1 + floor((a + D_i - D_j) / T_j))``: released before the end
    of the window and due no later than the critical job (ties count against it)."""
    cost_ns: int

    @property
    def total_ns(self) -> int:
        """``jobs * cost_ns``."""
        return self.jobs * self.cost_ns


@dataclass(frozen=True, slots=True)
class EdfResponse:
    """Worst-case response time of one task under preemptive EDF, with its explanation."""

    task: str
    index: int
    """Declaration index in the task set."""
    deadline_ns: int
    period_ns: int
    cost_ns: int
    status: EdfResponseStatus
    response_ns: int | None
    """Worst-case response time, ``None`` if unbounded or a cap was reached."""
    critical_offset_ns: int | None
    """Release ``a`` of the critical job, relative to the start of the busy period in
    which every other task is released at 0 (the smallest such ``a``)."""
    busy_window_ns: int | None
    """``w(a)``: length of the deadline-``a + D_i`` busy window that ends with the critical
    job's completion (so ``response = max(cost, busy_window - critical_offset)``)."""
    own_jobs: int | None
    """Jobs of this task in the window: ``1 + floor(a / T_i)`` (the critical job last)."""
    interference: tuple[EdfInterference, ...]
    """The other tasks' jobs in the window (declaration order, only tasks with jobs)."""

    @property
    def schedulable(self) -> bool:
        """Bounded response not exceeding the deadline."""
        return self.response_ns is not None and self.response_ns <= self.deadline_ns

    @property
    def lateness_ns(self) -> int | None:
        """``response - deadline`` (positive = miss), ``None`` if unbounded."""
        return None if self.response_ns is None else self.response_ns - self.deadline_ns


@dataclass(frozen=True, slots=True)
class EdfResponseResult:
    """EDF response times of every task of a set (declaration order)."""

    utilization: Fraction
    busy_period_ns: int | None
    """Synchronous busy period ``L`` (``None`` when unbounded or capped)."""
    deadline_levels: int
    """Absolute deadlines at which the sweep evaluated ``B(d)`` (it changes only there)."""
    responses: tuple[EdfResponse, ...]

    @property
    def schedulable(self) -> bool:
        """All tasks meet their deadlines."""
        return all(r.schedulable for r in self.responses)

    @property
    def misses(self) -> tuple[EdfResponse, ...]:
        """The tasks that may miss their deadlines, in declaration order."""
        return tuple(r for r in self.responses if not r.schedulable)

    def of(self, name: str) -> EdfResponse:
        """The response of the task called ``name``."""
        for r in self.responses:
            if r.task == name:
                return r
        raise KeyError(name)


def _levels(periods: list[int], deadlines: list[int], costs: list[int], busy: int,
            max_points: int) -> tuple[list[int], list[int]] | None:
    """The synchronous level-``d`` busy period ``B(d)`` at every absolute deadline ``d``.

    ``B(d)`` is the least positive fixed point of
    ``t = sum_{D_j <= d} min(ceil(t / T_j), 1 + floor((d - D_j) / T_j)) C_j`` (every task
    released at 0); it is non-decreasing in ``d``, at most ``L`` and changes only at the
    deadlines of jobs released before the current window.  Returns the increasing
    deadlines ``t_k`` at which it was evaluated (every point where it changes is among
    them; ``B`` is constant from one to the next and after the last) and ``B(t_k)``, or
    ``None`` if more than ``max_points`` steps are needed.

    One sweep over ``d``, each fixed point starting from the previous one (a lower bound,
    ``B`` being non-decreasing).  Invariant: ``count[j] = min(ceil(w / T_j),
    1 + floor((d - D_j) / T_j))`` jobs of ``j`` are in the window ``w``; the next job of
    ``j`` waits in ``by_deadline`` (its deadline is ``> d``) or in ``by_release`` (it is due
    but released at or after ``w``); ``total`` is the window's demand.
    """
    n = len(periods)
    count = [0] * n
    by_deadline = [(deadlines[j], j) for j in range(n) if costs[j] > 0]
    heapq.heapify(by_deadline)
    by_release: list[tuple[int, int]] = []
    levels: list[int] = []
    windows: list[int] = []
    total = 0
    w = 1  # <= every positive fixed point (costs are integers); counts the releases at 0
    d = 0
    points = 0
    while by_deadline:
        d = by_deadline[0][0]
        while True:
            # Admit the tasks whose next job is due by d (deadline events) ...
            while by_deadline and by_deadline[0][0] <= d:
                j = heapq.heappop(by_deadline)[1]
                tj, dj = periods[j], deadlines[j]
                k = min(-(-w // tj), (d - dj) // tj + 1)
                total += (k - count[j]) * costs[j]
                count[j] = k
                if k * tj < busy:
                    if k * tj + dj > d:
                        heapq.heappush(by_deadline, (k * tj + dj, j))
                    else:
                        heapq.heappush(by_release, (k * tj, j))
                points += 1
            if total <= w:
                break
            # ... then iterate the fixed point, admitting jobs released before the new w.
            w = total
            while by_release and by_release[0][0] < w:
                j = heapq.heappop(by_release)[1]
                tj, dj = periods[j], deadlines[j]
                k = min(-(-w // tj), (d - dj) // tj + 1)
                total += (k - count[j]) * costs[j]
                count[j] = k
                if k * tj < busy:
                    if k * tj + dj > d:
                        heapq.heappush(by_deadline, (k * tj + dj, j))
                    else:
                        heapq.heappush(by_release, (k * tj, j))
                points += 1
            points += 1
            if points > max_points:
                return None
        levels.append(d)
        windows.append(w)
    return levels, windows


def _worst_offset(period: int, deadline: int, busy: int, levels: list[int],
                  windows: list[int], slack: list[int]) -> tuple[int, int, int]:
    """``(response, offset, window)`` maximising ``B(a + D_i) - a`` over the offsets ``a``
    in ``[0, L)`` at which the job under analysis lies in the window (case A).

    For the offsets of own job ``q`` (``q T_i <= a < (q + 1) T_i``) the valid ones are those
    with ``B(a + D_i) > q T_i``: a suffix of that block, ``B`` being non-decreasing.  On it
    ``B(a + D_i) - a`` decreases except where ``B`` steps up, so the candidates are the
    block's first offset ``a = q T_i`` (if valid) and the swept levels ``t_k`` inside the
    block, where the response is ``D_i + slack_k`` with ``slack_k = B(t_k) - t_k``.  The
    smallest maximising offset is reported.
    """
    best = best_a = best_w = -1
    end = bisect_left(levels, busy + deadline)
    for q in range((busy - 1) // period + 1):
        release = q * period
        first = release + deadline
        k = bisect_right(levels, first) - 1
        b = windows[k] if k >= 0 else 0
        if b > release and b - release > best:
            best, best_a, best_w = b - release, release, b
        lo = max(k + 1, bisect_right(windows, release))
        hi = min(bisect_left(levels, first + period), end)
        if lo < hi:
            m = max(slack[lo:hi])
            if deadline + m > best:
                k = slack.index(m, lo, hi)
                best, best_a, best_w = deadline + m, levels[k] - deadline, windows[k]
    assert best >= 0  # q = 0 always contributes: B(D_i) >= C_i > 0
    return best, best_a, best_w


def _interference(i: int, tasks: tuple[Task, ...], a: int, w: int) -> tuple[EdfInterference,
                                                                           ...]:
    d = a + tasks[i].deadline_ns
    out: list[EdfInterference] = []
    for j, t in enumerate(tasks):
        if j == i or t.deadline_ns > d or t.cost_ns == 0:
            continue
        k = min(-(-w // t.period_ns), (d - t.deadline_ns) // t.period_ns + 1)
        if k > 0:
            out.append(EdfInterference(t.name, k, t.cost_ns))
    return tuple(out)


def edf_response_times(ts: TaskSet, *, max_points: int = DEFAULT_MAX_POINTS
                       ) -> EdfResponseResult:
    """Exact worst-case response time of every task of ``ts`` under preemptive EDF
    (Spuri 1996), in declaration order.

    The policy field of ``ts`` is ignored: this answers "what would EDF give?".  Ties
    between equal absolute deadlines go against the task under analysis (safe).  With
    ``U > 1`` every response is ``None`` (:attr:`EdfResponseStatus.UNBOUNDED`); a reached
    cap gives ``None`` too (:attr:`EdfResponseStatus.ITERATION_CAP`), and so does a set with
    release jitter (not computed; :func:`.edf.edf_demand_test` handles jitter).
    """
    tasks = ts.tasks
    periods = [t.period_ns for t in tasks]
    deadlines = [t.deadline_ns for t in tasks]
    costs = [t.cost_ns for t in tasks]
    u = exact_ratio_sum(list(zip(costs, periods, strict=True)))

    def unbounded(status: EdfResponseStatus) -> EdfResponseResult:
        return EdfResponseResult(u, None, 0, tuple(
            EdfResponse(t.name, j, t.deadline_ns, t.period_ns, t.cost_ns, status, None, None,
                        None, None, ())
            for j, t in enumerate(tasks)))

    if u > 1:
        return unbounded(EdfResponseStatus.UNBOUNDED)
    if ts.has_jitter:
        # Spuri's response-time analysis with release jitter is not implemented: "not
        # computed" (the demand test, which handles jitter, still bounds a feasible
        # set's responses by the deadlines).
        return unbounded(EdfResponseStatus.ITERATION_CAP)
    # Synchronous busy period: least fixed point of L = sum_j ceil(L / T_j) C_j.
    busy = sum(costs)
    levels: list[int] = []
    windows: list[int] = []
    if busy > 0:
        fp = Demand(list(zip(periods, costs, strict=True))).fixed_point(
            busy, 0, len(tasks), None, max_points)
        if fp is None or fp < 0:
            return unbounded(EdfResponseStatus.ITERATION_CAP)
        busy = fp
        jobs = sum(-(-busy // t) for t, c in zip(periods, costs, strict=True) if c > 0)
        swept = _levels(periods, deadlines, costs, busy, max_points) \
            if jobs <= max_points else None
        if swept is None:
            return unbounded(EdfResponseStatus.ITERATION_CAP)
        levels, windows = swept
    slack = [w - d for d, w in zip(levels, windows, strict=True)]
    out: list[EdfResponse] = []
    for i, t in enumerate(tasks):
        if t.cost_ns == 0:
            out.append(EdfResponse(t.name, i, t.deadline_ns, t.period_ns, 0,
                                   EdfResponseStatus.BOUNDED, 0, 0, 0, 1, ()))
            continue
        resp, a, w = _worst_offset(t.period_ns, t.deadline_ns, busy, levels, windows, slack)
        out.append(EdfResponse(
            t.name, i, t.deadline_ns, t.period_ns, t.cost_ns, EdfResponseStatus.BOUNDED,
            resp, a, w, 1 + a // t.period_ns, _interference(i, tasks, a, w)))
    return EdfResponseResult(u, busy, len(levels), tuple(out))
