"""Limited-preemptive scheduling with fixed preemption points (FP and EDF).

A task's code is a sequence of non-preemptive *chunks* (for the runtime: the nodes of a
process, run one after the other by one interpreter that can only switch jobs between
nodes). A higher-priority job released while a chunk runs waits until the chunk ends.
This module answers what :mod:`.rta` and :mod:`.edf` answer for fully preemptive
scheduling, for that model. Issue 13's ``preemptible => false`` reuses it (a
non-preemptive process is one chunk).

Fixed priority (Bril, Lukkien & Verhaegh 2009, "Worst-case response time analysis of
real-time tasks under fixed-priority scheduling with deferred preemption", Real-Time
Systems 42; Yao, Buttazzo & Bertogna 2011, "Feasibility analysis under fixed priority
scheduling with limited preemptions", Real-Time Systems 47). With ``C_i`` the cost of a
job of task ``i``, ``F_i`` its last chunk and ``Q_j`` the longest non-preemptive region of
a lower-priority task ``j``:

* blocking ``B_i = max_{j in lp(i)} Q_j`` (or a longer critical section on a shared
  resource, :func:`.blocking.fp_blocking`: one of the two blocks a job, not both);
* the level-i active period ``L_i`` is the least fixed point of
  ``L = B_i + sum_{j in hep(i)} ceil(L / T_j) C_j``; it holds ``K_i = ceil(L_i / T_i)`` jobs;
* job ``k = 0 .. K_i - 1`` starts its last chunk at the least fixed point of
  ``s_k = B_i + k C_i + (C_i - F_i) + sum_{j in hp(i)} (floor(s_k / T_j) + 1) C_j`` and
  completes at ``f_k = s_k + F_i``;
* the worst-case response is ``R_i = max_k (f_k - k T_i)``.

Every job of the active period must be examined even when ``D_i <= T_i``: the last,
non-preemptive chunk of one job can push higher-priority work into the next job of the
same task, which can then respond later than the first (the "self-pushing" phenomenon).
The first-job-only version taught in textbooks (and used for CAN until Davis, Burns,
Bril & Lukkien 2007, "Controller Area Network (CAN) schedulability analysis: refuted,
revisited and revised", Real-Time Systems 35) is optimistic; :func:`first_job_response`
computes it only to show that (``tests/analysis/test_limited.py`` has the example).

EDF (Baruah 2005, "The limited-preemption uniprocessor scheduling of sporadic task
systems", ECRTS; Bertogna & Baruah 2010, "Limited preemption EDF scheduling of sporadic
task systems", IEEE TII 6): feasible iff the fully preemptive processor-demand test holds
(:func:`.edf.edf_demand_test`) and, at every absolute deadline ``t < D_max``,
``dbf(t) + B(t) <= t`` with ``B(t) = max {Q_j : D_j > t}`` (a job with a later deadline
that started a chunk just before can delay every job due by ``t``). Under a feasible
verdict every job meets its deadline, so the deadline is the response bound reported.

Regions. ``Q_j = max(chunks_j) + overhead_j``: the per-job overhead (dispatch, input and
output copies, context switches) runs at a chunk boundary and is charged to the region
next to it; ``F_i`` is the last chunk without overhead. Both choices can only lengthen
the computed response (a larger region blocks longer; a shorter last chunk exposes more
interference), so the bound stays safe. Continuous time: a chunk that started an instant
before the critical instant blocks for its whole length, so ``Q`` (not ``Q - 1``) is used.

Caps: every fixed point is bounded; an unbounded active period (level utilization above
one, or equal to one with blocking) or a reached cap yields ``response_ns = None``
(unschedulable, pessimistic), never a number.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from fractions import Fraction

from metah_py.analysis.blocking import EdfBlocker, edf_blocking_at, fp_blocking, srp_blockers
from metah_py.analysis.breakdown import Breakdown
from metah_py.analysis.edf import DemandBound, EdfResult, edf_demand_test
from metah_py.analysis.rta import ResponseStatus
from metah_py.analysis.scaling import LimitStatus
from metah_py.analysis.taskset import Resource, Task, TaskSet, exact_ratio_sum

__all__ = [
    "BlockingViolation",
    "LimitedEdfResult",
    "LimitedFpResult",
    "LimitedResponse",
    "LimitedStatus",
    "Regions",
    "edf_blocking_test",
    "first_job_response",
    "limited_breakdown",
    "limited_edf_test",
    "limited_fp_response_times",
    "limited_schedulable",
    "regions",
]

DEFAULT_MAX_ITERATIONS = 1_000_000
DEFAULT_MAX_JOBS = 100_000
DEFAULT_MAX_POINTS = 2_000_000


LimitedStatus = ResponseStatus
"""How a limited-preemptive response computation ended (the statuses of :mod:`.rta`;
``UNBOUNDED``: the level-i active period is unbounded, i.e. level utilization above 1, or
equal to 1 with blocking)."""


@dataclass(frozen=True, slots=True)
class LimitedResponse:
    """Worst-case response of one task under limited-preemptive fixed priorities."""

    task: str
    index: int
    rank: int
    deadline_ns: int
    period_ns: int
    cost_ns: int
    last_chunk_ns: int
    blocking_ns: int
    blocker: str | None
    """The lower-priority task with the longest non-preemptive region."""
    status: LimitedStatus
    response_ns: int | None
    critical_job: int | None
    """0-based job of the active period that attains the worst response."""
    active_period_ns: int | None
    jobs_in_active_period: int | None
    first_job_response_ns: int | None
    """Response of the first job only (the optimistic textbook figure)."""
    blocking_resource: str | None = None
    """When a critical section on shared data blocks longest: its resource."""

    @property
    def schedulable(self) -> bool:
        return self.response_ns is not None and self.response_ns <= self.deadline_ns


@dataclass(frozen=True, slots=True)
class LimitedFpResult:
    order: tuple[int, ...]
    responses: tuple[LimitedResponse, ...]
    """Declaration order."""

    @property
    def schedulable(self) -> bool:
        return all(r.schedulable for r in self.responses)

    def of(self, name: str) -> LimitedResponse:
        for r in self.responses:
            if r.task == name:
                return r
        raise KeyError(name)


@dataclass(frozen=True, slots=True)
class BlockingViolation:
    """An absolute deadline ``t`` where ``dbf(t) + B(t) > t``."""

    t_ns: int
    demand_ns: int
    blocking_ns: int
    blocker: str
    resource: str | None = None
    """The shared resource of the blocking critical section (``None``: a non-preemptive
    region of :attr:`blocker`)."""


@dataclass(frozen=True, slots=True)
class LimitedEdfResult:
    feasible: bool
    preemptive: EdfResult
    """The fully preemptive processor-demand test of the same set (must hold too)."""
    violation: BlockingViolation | None
    capped: bool
    """A cap on test points was reached (reported infeasible)."""
    blocking_ns: tuple[int, ...]
    """Per task (declaration order), the longest region of a task with a later relative
    deadline (the blocking its jobs can suffer at ``t = D_i``)."""


@dataclass(frozen=True, slots=True)
class Regions:
    """Non-preemptive regions inside otherwise preemptible jobs (``preemptible =>
    false`` on a process or on some of its nodes, full preemption elsewhere), per task
    in declaration order: ``longest[i]`` the longest non-preemptive stretch of its own
    code (0: none), ``last[i]`` the final stretch when the job ends non-preemptively (0:
    it ends preemptibly).

    As regions: ``Q = longest + overhead`` (0 without a non-preemptive stretch), and
    ``F = last``, or ``F = 1`` for a job that ends preemptibly: in integer time the
    last-chunk formula with a 1 ns chunk is exactly the fully preemptive one
    (``floor((w - 1) / T) + 1 = ceil(w / T)``)."""

    longest: tuple[int, ...]
    last: tuple[int, ...]

    def scaled(self, alpha: Fraction) -> Regions:
        """Every stretch times ``alpha``, rounded up."""
        def up(x: int) -> int:
            return _ceil(x * alpha.numerator, alpha.denominator)
        return Regions(tuple(up(x) for x in self.longest), tuple(up(x) for x in self.last))


Chunks = Sequence[Sequence[int]] | Regions
"""Either every chunk of every job (preemption between chunks only) or :class:`Regions`."""


def regions(ts: TaskSet, chunks: Chunks) -> tuple[list[int], list[int]]:
    """``(Q, F)`` per task: longest non-preemptive region (chunk + overhead) and last
    chunk (see the module docstring). ``chunks[i]`` must sum to ``ts.tasks[i].wcet_ns``;
    for :class:`Regions` see there."""
    if isinstance(chunks, Regions):
        if len(chunks.longest) != len(ts.tasks) or len(chunks.last) != len(ts.tasks):
            raise ValueError("one region entry per task")
        qs: list[int] = []
        fs: list[int] = []
        for t, longest, last in zip(ts.tasks, chunks.longest, chunks.last, strict=True):
            if not 0 <= last <= longest <= t.wcet_ns:
                raise ValueError(f"{t.name}: regions must satisfy 0 <= last <= longest "
                                 f"<= wcet_ns")
            qs.append(longest + t.overhead_ns if longest and t.cost_ns else 0)
            fs.append(last if last else min(1, t.cost_ns))
        return qs, fs
    if len(chunks) != len(ts.tasks):
        raise ValueError("one chunk list per task")
    q: list[int] = []
    f: list[int] = []
    for t, ch in zip(ts.tasks, chunks, strict=True):
        if any(c < 0 for c in ch) or sum(ch) != t.wcet_ns:
            raise ValueError(f"{t.name}: chunks must be >= 0 and sum to wcet_ns")
        q.append((max(ch) if ch else 0) + t.overhead_ns if t.cost_ns else 0)
        f.append(ch[-1] if ch else 0)
    return q, f


def _ceil(a: int, b: int) -> int:
    return -(-a // b)


def _active_period(base: int, hep: list[Task], cap: int) -> int | None:
    """Least ``L > 0`` with ``L = base + sum ceil(L / T) C`` over ``hep`` (``None``: cap)."""
    w = base + sum(t.cost_ns for t in hep)
    if w == 0:
        return 0
    for _ in range(cap):
        nxt = base + sum(_ceil(w, t.period_ns) * t.cost_ns for t in hep)
        if nxt == w:
            return w
        w = nxt
    return None


def _last_chunk_start(base: int, hp: list[Task], limit: int, cap: int) -> int | None:
    """Least ``s >= base`` with ``s = base + sum (floor(s / T) + 1) C`` over ``hp``, or
    ``None`` if it exceeds ``limit`` or the cap."""
    s = base + sum(t.cost_ns for t in hp)
    for _ in range(cap):
        if s > limit:
            return None
        nxt = base + sum((s // t.period_ns + 1) * t.cost_ns for t in hp)
        if nxt == s:
            return s
        s = nxt
    return None


def limited_fp_response_times(ts: TaskSet, chunks: Chunks,
                              order: Sequence[int] | None = None, *,
                              max_iterations: int = DEFAULT_MAX_ITERATIONS,
                              max_jobs: int = DEFAULT_MAX_JOBS) -> LimitedFpResult:
    """Exact worst-case responses under fixed priorities with preemption only between
    chunks (Bril, Lukkien & Verhaegh 2009; see the module docstring).

    ``order`` (highest first) overrides ``ts.order``; an EDF set needs one."""
    if order is None:
        if not ts.policy.is_fixed_priority:
            raise ValueError("limited_fp_response_times needs a fixed-priority order")
        order = ts.order
    order = tuple(order)
    q, f = regions(ts, chunks)
    out: list[LimitedResponse | None] = [None] * len(ts.tasks)
    by_rank = [ts.tasks[i] for i in order]
    locks = fp_blocking(ts, order)
    resource_of: dict[int, str | None] = {}
    for rank, idx in enumerate(order):
        t = ts.tasks[idx]
        lower = [order[k] for k in range(rank + 1, len(order))]
        blocker = max(lower, key=lambda j: (q[j], -order.index(j)), default=None)
        b = q[blocker] if blocker is not None else 0
        blocker_name = ts.tasks[blocker].name if blocker is not None and b > 0 else None
        shared = locks[rank]
        if shared.blocking_ns > b:  # a critical section blocks longer than any region
            b, blocker_name = shared.blocking_ns, shared.blocker
            resource_of[idx] = shared.resource
        hp = by_rank[:rank]
        hep = by_rank[: rank + 1]

        def unbounded(status: LimitedStatus, t: Task = t, idx: int = idx, rank: int = rank,
                      b: int = b, blocker_name: str | None = blocker_name,
                      first: int | None = None) -> LimitedResponse:
            return LimitedResponse(t.name, idx, rank, t.deadline_ns, t.period_ns, t.cost_ns,
                                   f[idx], b, blocker_name, status, None, None, None, None,
                                   first)

        if ts.has_jitter:
            # release jitter is not analysed with preemption between chunks: not computed
            out[idx] = unbounded(LimitedStatus.ITERATION_CAP)
            continue
        if t.cost_ns == 0:
            out[idx] = LimitedResponse(t.name, idx, rank, t.deadline_ns, t.period_ns, 0, 0,
                                       b, blocker_name, LimitedStatus.BOUNDED, 0, 0, 0, 1, 0)
            continue
        u = exact_ratio_sum([(x.cost_ns, x.period_ns) for x in hep])
        first = _last_chunk_start(b + t.cost_ns - f[idx], hp, 1 << 80, max_iterations)
        first_resp = None if first is None else first + f[idx]
        if u > 1 or (u == 1 and b > 0):
            out[idx] = unbounded(LimitedStatus.UNBOUNDED, first=first_resp)
            continue
        length = _active_period(b, hep, max_iterations)
        if length is None:
            out[idx] = unbounded(LimitedStatus.ITERATION_CAP, first=first_resp)
            continue
        jobs = max(1, _ceil(length, t.period_ns))
        if jobs > max_jobs:
            out[idx] = unbounded(LimitedStatus.ITERATION_CAP, first=first_resp)
            continue
        worst, worst_k = -1, 0
        capped = False
        for k in range(jobs):
            s = _last_chunk_start(b + k * t.cost_ns + t.cost_ns - f[idx], hp, length,
                                  max_iterations)
            if s is None:
                capped = True
                break
            resp = s + f[idx] - k * t.period_ns
            if resp > worst:
                worst, worst_k = resp, k
        if capped:
            out[idx] = unbounded(LimitedStatus.ITERATION_CAP, first=first_resp)
            continue
        out[idx] = LimitedResponse(t.name, idx, rank, t.deadline_ns, t.period_ns, t.cost_ns,
                                   f[idx], b, blocker_name, LimitedStatus.BOUNDED, worst,
                                   worst_k, length, jobs, first_resp)
    for idx, name in resource_of.items():
        r = out[idx]
        if r is not None:
            out[idx] = replace(r, blocking_resource=name)
    return LimitedFpResult(order, tuple(r for r in out if r is not None))


def first_job_response(ts: TaskSet, chunks: Chunks, task: str) -> int | None:
    """The textbook first-job-only response of ``task`` (optimistic; for comparison)."""
    return limited_fp_response_times(ts, chunks).of(task).first_job_response_ns


def limited_edf_test(ts: TaskSet, chunks: Chunks, *,
                     max_points: int = DEFAULT_MAX_POINTS) -> LimitedEdfResult:
    """EDF with preemption only between chunks (Bertogna & Baruah 2010; module
    docstring). Shared resources of ``ts`` (SRP, :mod:`.blocking`) block as well."""
    q, _ = regions(ts, chunks)
    tasks = ts.tasks
    blockers = [EdfBlocker(t.deadline_ns, 0, q[j], t.name, None)
                for j, t in enumerate(tasks) if q[j] > 0]
    return edf_blocking_test(ts, blockers + srp_blockers(ts), max_points=max_points)


def edf_blocking_test(ts: TaskSet, blockers: Sequence[EdfBlocker], *,
                      max_points: int = DEFAULT_MAX_POINTS) -> LimitedEdfResult:
    """EDF feasibility with blocking: the fully preemptive processor-demand test and
    ``dbf(t) + B(t) <= t`` at every absolute deadline ``t < D_max`` (Baker 1991 for
    shared resources under SRP; Baruah 2005 for non-preemptive regions), ``B(t)`` the
    longest blocker with ``reach <= t < D_j`` (:func:`.blocking.edf_blocking_at`)."""
    tasks = ts.tasks
    pre = edf_demand_test(ts)
    per_task = tuple(edf_blocking_at(blockers, t.deadline_ns).blocking_ns for t in tasks)
    if not pre.feasible:
        return LimitedEdfResult(False, pre, None, False, per_task)
    if ts.has_jitter:  # not analysed with jitter: not computed (pessimistic)
        return LimitedEdfResult(False, pre, None, True, per_task)
    d_max = max((t.deadline_ns for t in tasks), default=0)
    later = sorted(blockers, key=lambda b: (b.deadline_ns, b.length_ns, b.blocker),
                   reverse=True)
    dbf = DemandBound([t.period_ns for t in tasks], [t.deadline_ns for t in tasks],
                      [t.cost_ns for t in tasks])
    # Absolute deadlines below D_max, in increasing order.
    points: set[int] = set()
    for t in tasks:
        k = 0
        while True:
            d = t.deadline_ns + k * t.period_ns
            if d >= d_max:
                break
            points.add(d)
            k += 1
            if len(points) > max_points:
                return LimitedEdfResult(False, pre, None, True, per_task)
    for point in sorted(points):
        blocking, who, res = 0, "", None
        for b in later:
            if b.deadline_ns <= point:
                break
            if b.length_ns > blocking and b.reach_ns <= point:
                blocking, who, res = b.length_ns, b.blocker, b.resource
        if blocking == 0:
            continue
        demand = dbf(point)
        if demand + blocking > point:
            return LimitedEdfResult(False, pre,
                                    BlockingViolation(point, demand, blocking, who, res),
                                    False, per_task)
    return LimitedEdfResult(True, pre, None, False, per_task)


def limited_schedulable(ts: TaskSet, chunks: Chunks) -> bool:
    """Verdict of ``ts`` under its policy with preemption only between chunks (the
    policy's :class:`~metah_py.analysis.schedulers.Scheduler`)."""
    from metah_py.analysis.schedulers import SCHEDULERS  # the table imports this module

    return SCHEDULERS[ts.policy].limited(ts, chunks).feasible


_BREAKDOWN_BITS = 16


def limited_breakdown(ts: TaskSet, chunks: Chunks) -> Breakdown:
    """Largest uniform wcet scaling factor (to ``2**-16``) keeping the set schedulable
    with preemption only between chunks: a *verified lower bound* (``exact=False``),
    found by bisection on dyadic factors, each one checked by :func:`limited_schedulable`.

    Chunks (regions, critical sections) scale with the wcet (rounded up, so the scaled
    set is never lighter than the factor says); overheads stay fixed, as in
    :func:`.breakdown.breakdown`."""
    uw = exact_ratio_sum([(t.wcet_ns, t.period_ns) for t in ts.tasks])
    uo = exact_ratio_sum([(t.overhead_ns, t.period_ns) for t in ts.tasks])

    def up(x: int, alpha: Fraction) -> int:
        return _ceil(x * alpha.numerator, alpha.denominator)

    def scaled(alpha: Fraction) -> bool:
        res = tuple(Resource(r.name, tuple((n, up(c, alpha)) for n, c in r.accesses))
                    for r in ts.resources)
        if isinstance(chunks, Regions):
            tasks = [t.with_wcet(up(t.wcet_ns, alpha)) for t in ts.tasks]
            return limited_schedulable(ts.with_tasks(tasks).with_resources(res),
                                       chunks.scaled(alpha))
        tasks, chs = [], []
        for t, ch in zip(ts.tasks, chunks, strict=True):
            new = [up(c, alpha) for c in ch]
            tasks.append(t.with_wcet(sum(new)))
            chs.append(new)
        return limited_schedulable(ts.with_tasks(tasks).with_resources(res), chs)

    def result(status: LimitStatus, value: Fraction | None) -> Breakdown:
        bu = None if value is None else value * uw + uo
        return Breakdown(ts.policy, status, value, bu, uw + uo, None, None, None, exact=False)

    if not any(t.wcet_ns for t in ts.tasks):
        ok = limited_schedulable(ts, chunks)
        return result(LimitStatus.UNBOUNDED if ok else LimitStatus.INFEASIBLE, None)
    if not scaled(Fraction(0)):
        return result(LimitStatus.INFEASIBLE, None)
    # No factor can push the utilization above 1: search below that.
    top = (1 - uo) / uw
    lo, hi = Fraction(0), min(Fraction(1), top)
    while scaled(hi):
        if hi >= top:
            return result(LimitStatus.BOUNDED, hi)
        lo, hi = hi, min(hi * 2, top)
    step = Fraction(1, 1 << _BREAKDOWN_BITS)
    while hi - lo > step * max(Fraction(1), lo):
        mid = (lo + hi) / 2
        if scaled(mid):
            lo = mid
        else:
            hi = mid
    return result(LimitStatus.BOUNDED, lo)
