"""Exact worst-case response times for preemptive fixed-priority scheduling.

Theory (see ``docs/analysis-core.md``):

* Joseph & Pandya (1986); Audsley, Burns, Richardson, Tindell & Wellings (1993): the
  response of the first job after a critical instant is the least fixed point of
  ``w = C_i + sum_{j in hp(i)} ceil(w / T_j) C_j``.
* Lehoczky (1990), "Fixed priority scheduling of periodic task sets with arbitrary
  deadlines", RTSS; Tindell, Burns & Wellings (1994): when a response may exceed the period
  the worst case need not be the first job.  Job ``q = 0, 1, ...`` of the level-i busy
  period that starts at the synchronous release completes at the least fixed point of
  ``w_q = (q + 1) C_i + sum_{j in hp(i)} ceil(w_q / T_j) C_j``, its response is
  ``w_q - q T_i`` and the busy period ends with the first job for which
  ``w_q <= (q + 1) T_i``.  The worst-case response is the maximum over those jobs.

* Release jitter (Tindell, Burns & Wellings 1994, "An extendible approach for analysing
  fixed priority hard real-time tasks", Real-Time Systems 6(2)): a job *arrives* on its
  period grid and is *released* up to ``J`` later.  A higher-priority task releases at
  most ``ceil((w + J_j) / T_j)`` jobs in a window of length ``w`` (its first job delayed by
  ``J_j``, the next ones released at once), so job ``q`` of the busy period completes at the
  least fixed point of ``w_q = (q + 1) C_i + sum_{j in hp(i)} ceil((w_q + J_j) / T_j) C_j``,
  its response from its *arrival* is ``w_q - q T_i + J_i`` (the first job arrived ``J_i``
  before the busy period began) and the busy period ends with the first job for which
  ``w_q <= (q + 1) T_i - J_i``.  That scenario is legal, so the bound is exact for
  periodic or sporadic arrivals with free phasing.  With jitter in the level the busy
  period is bounded only for ``U_i < 1``: at ``U_i = 1`` the result is "not computed"
  (:attr:`ResponseStatus.ITERATION_CAP`, pessimistic).

* Shared data (Sha, Rajkumar & Lehoczky 1990, "Priority inheritance protocols: an
  approach to real-time synchronization", IEEE ToC 39(9)): under the priority ceiling or
  the immediate ceiling protocol a job is blocked at most once per busy period, by one
  critical section of a lower-priority task whose resource has a ceiling at least its
  priority; the blocking term ``B_i`` (:mod:`.blocking`) is added once to every
  ``w_q``: ``w_q = B_i + (q + 1) C_i + sum ...``. With blocking in the level the busy
  period is bounded only for ``U_i < 1`` (at ``U_i = 1``: "not computed").

Here ``C = wcet_ns + overhead_ns``.  The synchronous release is the critical instant for
independent periodic or sporadic tasks without release jitter, so the results are exact
for those; with non-zero offsets they are safe upper bounds.  Jobs of one task run in
release (FIFO) order.  A job of cost 0 needs no processor time and completes at its
release (response 0), as in the simulator.

Boundedness: the level-i busy period is finite iff the level utilization
``U_i = sum_{j in hp(i) + i} C_j / T_j <= 1`` (with ``U_i = 1`` it is at most the level's
hyperperiod).  It is checked exactly, lazily (only when the busy period outlives the first
job).  Every fixed-point iteration is capped; reaching a cap yields the pessimistic
verdict :attr:`ResponseStatus.ITERATION_CAP` (response ``None``, unschedulable), never an
optimistic number.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from math import gcd

from metah_py.analysis._kernel import Budget, Demand
from metah_py.analysis.blocking import fp_blocking, fp_blocking_ns
from metah_py.analysis.taskset import Policy, TaskSet

__all__ = [
    "DEFAULT_MAX_ITERATIONS",
    "DEFAULT_MAX_JOBS",
    "Interference",
    "ResponseStatus",
    "ResponseTime",
    "RtaResult",
    "fp_schedulable",
    "level_response",
    "level_schedulable",
    "response_times",
]

DEFAULT_MAX_ITERATIONS = 1_000_000
"""Cap on fixed-point steps per job (each step increases ``w`` by at least 1 ns)."""
DEFAULT_MAX_JOBS = 1_000_000
"""Cap on the number of jobs examined in one level-i busy period."""


class ResponseStatus(enum.Enum):
    """How a response-time computation ended."""

    BOUNDED = "bounded"
    """The exact worst-case response time was computed."""
    UNBOUNDED = "unbounded"
    """The level utilization exceeds 1: the busy period, hence the response, is unbounded."""
    ITERATION_CAP = "iteration-cap"
    """An iteration cap was reached; treated as unbounded (pessimistic)."""


@dataclass(frozen=True, slots=True)
class Interference:
    """Interference of one higher-priority task on the critical job's window."""

    task: str
    jobs: int
    """Number of its jobs released in the window ``[0, w)`` (each one can preempt)."""
    cost_ns: int
    """Its per-job cost (``wcet + overhead``)."""

    @property
    def total_ns(self) -> int:
        """``jobs * cost_ns``."""
        return self.jobs * self.cost_ns


@dataclass(frozen=True, slots=True, eq=False, repr=False)
class ResponseTime:
    """Worst-case response time of one task under fixed priorities, with its explanation."""

    task: str
    index: int
    """Declaration index in the task set."""
    rank: int
    """Priority rank, 0 = highest."""
    deadline_ns: int
    period_ns: int
    cost_ns: int
    status: ResponseStatus
    response_ns: int | None
    """Worst-case response time, ``None`` if unbounded."""
    critical_job: int | None
    """0-based index, within the busy period, of the job attaining :attr:`response_ns`."""
    completion_ns: int | None
    """Completion time ``w_q`` of the critical job (its window is ``[0, w_q)``)."""
    busy_period_ns: int | None
    """Length of the level-i busy period starting at the synchronous release."""
    jobs_in_busy_period: int | None
    level_names: tuple[str, ...]
    """Names of the task set's tasks in priority order, highest first: the first
    :attr:`rank` are the higher-priority tasks (:attr:`hp_tasks`). One tuple shared by
    every response of a :class:`RtaResult`, so a set of ``n`` tasks holds ``O(n)``
    explanation data instead of ``O(n^2)`` copies of its prefixes."""
    level_periods: tuple[int, ...]
    level_costs: tuple[int, ...]
    jitter_ns: int = 0
    """The task's own release jitter (included in :attr:`response_ns`)."""
    level_jitters: tuple[int, ...] = ()
    """Release jitters in priority order (empty: none), shared like :attr:`level_names`."""
    blocking_ns: int = 0
    """Blocking term ``B_i``: the longest critical section of a lower-priority task on
    shared data whose ceiling is at least this task's priority (:mod:`.blocking`)."""
    blocking_resource: str | None = None
    """The shared data of that critical section (``None``: no blocking)."""
    blocker: str | None = None
    """The lower-priority task holding it."""

    @property
    def hp_tasks(self) -> tuple[str, ...]:
        """Higher-priority task names, highest first."""
        return self.level_names[:self.rank]

    @property
    def hp_periods(self) -> tuple[int, ...]:
        return self.level_periods[:self.rank]

    @property
    def hp_costs(self) -> tuple[int, ...]:
        return self.level_costs[:self.rank]

    @property
    def hp_jitters(self) -> tuple[int, ...]:
        """Release jitters of the higher-priority tasks (empty: none)."""
        return self.level_jitters[:self.rank]

    def _key(self) -> tuple[object, ...]:
        return (self.task, self.index, self.rank, self.deadline_ns, self.period_ns,
                self.cost_ns, self.status, self.response_ns, self.critical_job,
                self.completion_ns, self.busy_period_ns, self.jobs_in_busy_period,
                self.hp_tasks, self.hp_periods, self.hp_costs, self.jitter_ns,
                self.hp_jitters, self.blocking_ns, self.blocking_resource, self.blocker)

    def __eq__(self, other: object) -> bool:
        """Equal when every figure and the higher-priority tasks are (the lower-priority
        tail of the shared level tuples is not part of this response)."""
        if not isinstance(other, ResponseTime):
            return NotImplemented
        return self._key() == other._key()

    def __hash__(self) -> int:
        return hash(self._key())

    def __repr__(self) -> str:
        return "ResponseTime(" + ", ".join(
            f"{n}={v!r}" for n, v in zip(_REPR_FIELDS, self._key(), strict=True)) + ")"

    @property
    def interference(self) -> tuple[Interference, ...]:
        """Per higher-priority task, in priority order, over the critical job's window
        ``[0, completion)``: ``ceil((completion + J_j) / T_j)`` jobs of cost ``C_j`` each.
        Empty when the response is unbounded."""
        w = self.completion_ns
        if w is None:
            return ()
        k = self.rank
        jit = self.level_jitters[:k] or (0,) * k
        return tuple(Interference(n, -(-(w + j) // t), c)
                     for n, t, c, j in zip(self.level_names[:k], self.level_periods[:k],
                                           self.level_costs[:k], jit, strict=True))

    @property
    def schedulable(self) -> bool:
        """Bounded response not exceeding the deadline."""
        return self.response_ns is not None and self.response_ns <= self.deadline_ns

    @property
    def lateness_ns(self) -> int | None:
        """``response - deadline`` (positive = miss), ``None`` if unbounded."""
        return None if self.response_ns is None else self.response_ns - self.deadline_ns


_REPR_FIELDS = ("task", "index", "rank", "deadline_ns", "period_ns", "cost_ns", "status",
                "response_ns", "critical_job", "completion_ns", "busy_period_ns",
                "jobs_in_busy_period", "hp_tasks", "hp_periods", "hp_costs", "jitter_ns",
                "hp_jitters", "blocking_ns", "blocking_resource", "blocker")


@dataclass(frozen=True, slots=True)
class RtaResult:
    """Response times of every task (declaration order) under one fixed-priority order."""

    policy: Policy
    order: tuple[int, ...]
    responses: tuple[ResponseTime, ...]

    @property
    def schedulable(self) -> bool:
        """All tasks meet their deadlines."""
        return all(r.schedulable for r in self.responses)

    @property
    def misses(self) -> tuple[ResponseTime, ...]:
        """The tasks that may miss, in priority order."""
        return tuple(sorted((r for r in self.responses if not r.schedulable),
                            key=lambda r: r.rank))

    def of(self, name: str) -> ResponseTime:
        """The response of the task called ``name``."""
        for r in self.responses:
            if r.task == name:
                return r
        raise KeyError(name)


def _busy_window(cost: int, period: int, demand: Demand, k: int, start: int,
                 max_iterations: int, max_jobs: int, jitter: int, blocking: int,
                 deadline: int | None, budget: Budget | None
                 ) -> tuple[ResponseStatus, int, int, int, int, int, int]:
    """The one walk over the jobs of the level-i busy period (Lehoczky 1990; Tindell et
    al. 1994), for both the exact responses and the verdict-only test.

    Job ``q`` completes at the least fixed point of
    ``w = B + (q + 1) C + demand(w, k)``; the busy period ends with the first job whose
    completion is at most ``(q + 1) T - J``. With ``deadline`` given (verdict only) the
    walk stops at the first job whose completion exceeds its absolute deadline (the
    climb is monotone from below, so an iterate past it proves the miss: status
    ``UNBOUNDED`` then means "misses"). Returns (status, worst response, critical job,
    its completion, busy period, jobs, first job's completion ``w0``).
    """
    if cost == 0:  # a job without work completes at its release
        if deadline is not None and jitter > deadline:
            return ResponseStatus.UNBOUNDED, 0, 0, 0, 0, 0, 0
        return ResponseStatus.BOUNDED, jitter, 0, 0, 0, 1, 0
    verdict = deadline is not None
    strict = jitter > 0 or blocking > 0 or demand.level_jitter(k)
    w = max(start, blocking + cost + demand.cost_sum(k))
    q = 0
    worst, worst_q, worst_w, w0 = -1, 0, 0, 0
    checked = False
    while True:
        end = (q + 1) * period - jitter
        limit = None if deadline is None else q * period + deadline - jitter
        base = blocking + (q + 1) * cost
        if not checked and (limit is None or limit > end):
            # Climb only up to the end of this job's period first: past it the busy period
            # continues, and the level utilization must be checked before iterating on
            # (with U > 1 the iteration would diverge).
            r = demand.fixed_point(w, base, k, end, max_iterations, budget)
            if r is None:
                why = _level_bounded(demand, k, cost, period, strict)
                if why is not None:
                    return why, 0, 0, 0, 0, 0, 0
                checked = True
                r = demand.fixed_point(w, base, k, limit, max_iterations, budget)
        else:
            r = demand.fixed_point(w, base, k, limit, max_iterations, budget)
        if r is None:  # past the deadline (verdict only)
            return ResponseStatus.UNBOUNDED, 0, 0, 0, 0, 0, 0
        if r < 0:
            return ResponseStatus.ITERATION_CAP, 0, 0, 0, 0, 0, 0
        if limit is not None and r > limit:
            return ResponseStatus.UNBOUNDED, 0, 0, 0, 0, 0, 0
        if q == 0:
            w0 = r
        resp = r - q * period + jitter
        if resp > worst:
            worst, worst_q, worst_w = resp, q, r
        if r <= end:
            return ResponseStatus.BOUNDED, worst, worst_q, worst_w, r, q + 1, w0
        q += 1
        if not checked:
            why = _level_bounded(demand, k, cost, period, strict)
            if why is not None:
                return why, 0, 0, 0, 0, 0, 0
            checked = True
        if q >= max_jobs:
            return ResponseStatus.ITERATION_CAP, 0, 0, 0, 0, 0, 0
        if q == _SATURATION_PROBE and (not verdict or budget is None) and \
                _saturated_jobs(demand, k, cost, period) > max_jobs:
            # The walk would reach the job cap: answer now what it would answer then.
            # For the verdict alone that is "no" either way (a miss before the cap says
            # no too); with a budget the walk could instead end early on a miss or run
            # the budget out, two different answers, so it goes on then.
            return ResponseStatus.ITERATION_CAP, 0, 0, 0, 0, 0, 0
        w = r + cost


def level_schedulable(cost: int, period: int, deadline: int, demand: Demand, k: int,
                      start: int = 0, *, max_iterations: int = DEFAULT_MAX_ITERATIONS,
                      max_jobs: int = DEFAULT_MAX_JOBS,
                      budget: Budget | None = None, jitter: int = 0,
                      blocking: int = 0) -> tuple[bool, int]:
    """Verdict-only exact test of one task whose higher-priority tasks are the first ``k``
    entries of ``demand``.

    Stops as soon as one job's completion exceeds its absolute deadline (the fixed point is
    reached from below, so an iterate past the deadline proves the miss).  Returns
    ``(schedulable, w0)`` where ``w0`` is the first job's completion when schedulable
    (a valid start for the next priority level), else 0.  ``start`` must be a lower bound
    of ``w0``.  Caps yield ``False`` (pessimistic); every demand evaluation is charged
    to ``budget`` (which raises :class:`~._kernel.BudgetExhausted` when used up).
    ``jitter`` is the task's own release jitter (the higher-priority jitters are in
    ``demand``); the deadline is measured from the arrival. ``blocking`` is the task's
    blocking term ``B_i`` (:mod:`.blocking`), added once to the busy window.
    """
    status, _, _, _, _, _, w0 = _busy_window(cost, period, demand, k, start, max_iterations,
                                             max_jobs, jitter, blocking, deadline, budget)
    if status is ResponseStatus.BOUNDED:
        return True, w0
    return False, 0


def fp_schedulable(ts: TaskSet, order: Sequence[int] | None = None) -> bool:
    """Exact fixed-priority verdict for ``ts`` (under ``order`` if given), early exit.
    Blocking on shared data (``ts.resources``) is included (:mod:`.blocking`)."""
    order = ts.order if order is None else tuple(order)
    demand = Demand([(ts.tasks[i].period_ns, ts.tasks[i].cost_ns) for i in order],
                    [ts.tasks[i].jitter_ns for i in order])
    blocks = fp_blocking_ns(ts, order)
    prev_w0 = 0
    prev_b = 0
    for k, idx in enumerate(order):
        t = ts.tasks[idx]
        b = blocks[k]
        ok, w0 = level_schedulable(t.cost_ns, t.period_ns, t.deadline_ns, demand, k,
                                   prev_w0 + t.cost_ns if b >= prev_b else 0,
                                   jitter=t.jitter_ns, blocking=b)
        if not ok:
            return False
        prev_w0, prev_b = w0, b
    return True


def _level_bounded(demand: Demand, k: int, cost: int, period: int, strict: bool
                   ) -> ResponseStatus | None:
    """``None`` if the level-i busy period is bounded, else why not: ``U_i > 1`` is
    unbounded; ``U_i = 1`` with jitter or blocking in the level (``strict``) is not
    computed (pessimistic)."""
    if not demand.level_utilization_le_one(k, cost, period):
        return ResponseStatus.UNBOUNDED
    if strict and not demand.level_utilization_le_one(k, cost, period, strict=True):
        return ResponseStatus.ITERATION_CAP
    return None


def level_response(cost: int, period: int, demand: Demand, k: int, start: int = 0, *,
                   jitter: int = 0, blocking: int = 0
                   ) -> tuple[ResponseStatus, int | None, int]:
    """One priority level of :func:`response_times`: ``(status, worst response, w0)`` of
    a task whose higher-priority tasks are the first ``k`` entries of ``demand`` (``w0``,
    the first job's completion, is a valid ``start - C`` for the next level; ``start``
    must be a lower bound of this level's ``w0``). For callers that recompute only the
    levels a change can affect (the synthesis heuristic), with the same caps."""
    status, worst, _, _, _, _, w0 = _busy_window(
        cost, period, demand, k, start, DEFAULT_MAX_ITERATIONS, DEFAULT_MAX_JOBS, jitter,
        blocking, None, None)
    if status is not ResponseStatus.BOUNDED:
        return status, None, 0
    return status, worst, w0


_SATURATION_PROBE = 1024
"""Jobs walked in one level-i busy period before :func:`_saturated_jobs` is asked."""


def _saturated_jobs(demand: Demand, k: int, cost: int, period: int) -> int:
    """The jobs of level ``k``'s synchronous busy period when its utilization is exactly
    1, else 0. At ``U = 1`` the request bound ``W(t) = sum ceil(t/T_j) C_j`` exceeds
    ``t`` at every ``t`` that is not a common multiple of the periods of the tasks with
    work, and equals it at their least common multiple ``H``: the busy period is ``H``
    and holds ``H / T_k`` jobs of level ``k``. Knowing that count up front spares a walk
    of up to a million jobs that could only end at the job cap."""
    pairs = [(t, c) for t, c in demand._pairs[:k] if c > 0] + [(period, cost)]
    h = 1
    for t, _ in pairs:
        h = h * t // gcd(h, t)
    if sum(c * (h // t) for t, c in pairs) != h:
        return 0
    return h // period


def response_times(ts: TaskSet, order: Sequence[int] | None = None, *,
                   max_iterations: int = DEFAULT_MAX_ITERATIONS,
                   max_jobs: int = DEFAULT_MAX_JOBS) -> RtaResult:
    """Exact worst-case response time of every task (Lehoczky 1990; Tindell et al. 1994).

    ``order`` (task indices, highest priority first) overrides the task set's order; an
    EDF task set needs an explicit ``order`` (otherwise :class:`ValueError`: EDF has no
    fixed priorities, use :func:`metah_py.analysis.edf.edf_demand_test`).

    The true worst-case response is computed whenever the busy period is bounded, even
    if it exceeds the deadline (so lateness is reported exactly).  The first job's
    completion of level ``i - 1`` plus ``C_i`` starts the iteration of level ``i`` (a valid
    lower bound of the fixed point: ``w0_i >= w0_{i-1} + C_i``), which keeps large sets
    fast.
    """
    if order is None:
        if not ts.policy.is_fixed_priority:
            raise ValueError("response_times needs a fixed-priority policy or an explicit order")
        order = ts.order
    order = tuple(order)
    tasks = [ts.tasks[i] for i in order]
    names = tuple(t.name for t in tasks)
    periods = tuple(t.period_ns for t in tasks)
    costs = tuple(t.cost_ns for t in tasks)
    jitters = tuple(t.jitter_ns for t in tasks)
    demand = Demand(list(zip(periods, costs, strict=True)), jitters)
    has_jitter = any(jitters)
    blocks = fp_blocking(ts, order)
    out: list[ResponseTime | None] = [None] * len(ts.tasks)
    prev_w0 = 0
    prev_b = 0
    prev_ok = True
    for rank, (idx, t) in enumerate(zip(order, tasks, strict=True)):
        bl = blocks[rank]
        b = bl.blocking_ns
        start = prev_w0 + t.cost_ns if prev_ok and b >= prev_b else 0
        status, worst, q, w, busy, jobs, w0 = _busy_window(
            t.cost_ns, t.period_ns, demand, rank, start, max_iterations, max_jobs,
            t.jitter_ns, b, None, None)
        hp = (names, periods, costs)  # shared; each response reads its first `rank`
        jit = (t.jitter_ns, jitters if has_jitter else ())
        if status is ResponseStatus.BOUNDED:
            out[idx] = ResponseTime(t.name, idx, rank, t.deadline_ns, t.period_ns, t.cost_ns,
                                    status, worst, q, w, busy, jobs, *hp, *jit,
                                    blocking_ns=b, blocking_resource=bl.resource,
                                    blocker=bl.blocker)
            prev_w0, prev_b, prev_ok = w0, b, True
        else:
            out[idx] = ResponseTime(t.name, idx, rank, t.deadline_ns, t.period_ns, t.cost_ns,
                                    status, None, None, None, None, None, *hp, *jit,
                                    blocking_ns=b, blocking_resource=bl.resource,
                                    blocker=bl.blocker)
            prev_ok = False
    responses = tuple(r for r in out if r is not None)
    return RtaResult(ts.policy, order, responses)
