"""An exact event-driven uniprocessor schedule simulator (preemptive FP and EDF).

Written independently of the analyses (it shares only the task model) so that property
tests can check one against the other.  Time jumps from event to event -- releases and
completions -- with integer nanoseconds; there is no time stepping.

Semantics
---------
* Task ``j``'s job ``k = 0, 1, ...`` arrives at ``offset_j + k T_j`` and is released at
  the arrival (or, with ``release_delay``, that much later, never before the task's
  previous job: release jitter) with absolute deadline ``arrival + D_j``; responses are
  measured from the arrival; the job needs ``wcet + overhead`` (or ``bcet + overhead`` with
  ``execution="bcet"``; ``bcet`` defaults to ``wcet``) of processor time.
* Fixed priority: the ready job of the highest-priority task runs (order =
  ``TaskSet.order``); jobs of one task run in release order.  EDF: the ready job with the
  earliest absolute deadline runs; equal deadlines -> the task earlier in
  ``TaskSet.order`` (deadline-monotonic for an EDF set), then the earlier job.  A job
  released at the instant another completes is considered together with the other ready
  jobs (no spurious one-instant slices).  Scheduling decisions cost nothing (the
  per-job overhead models them).
* A job that misses its deadline keeps running to completion; the miss is recorded.
* Horizon: jobs released in ``[0, horizon)`` are *measured*.  Default horizon: the
  hyperperiod ``H`` for synchronous release, ``O_max + 2H`` with offsets (Leung &
  Whitehead 1982: the schedule is periodic from ``O_max + H`` on, so that window contains
  every steady-state job pattern).  Releases continue past the horizon (they interfere)
  until every measured job has completed, or until ``horizon + drain_ns`` (default: one
  more horizon) -- whichever is first.  With synchronous release and ``U <= 1`` no work is
  pending at ``H`` (the work released in ``[t0, H)`` after the last idle instant ``t0`` is at
  most ``U (H - t0)``), so the drain is empty and the result is the exact periodic schedule.
  Measured jobs still unfinished at the end are reported with ``completion_ns=None``.
"""

from __future__ import annotations

import enum
import heapq
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from fractions import Fraction
from itertools import pairwise
from typing import Literal, NamedTuple

from metah_py.analysis.taskset import Policy, TaskSet, hyperperiod

__all__ = [
    "EventKind",
    "JobRecord",
    "SimEvent",
    "SimulationResult",
    "Slice",
    "TaskStats",
    "default_horizon",
    "simulate",
]


class EventKind(enum.Enum):
    """Kinds of instantaneous events."""

    RELEASE = "release"
    MISS = "miss"
    """At the absolute deadline of a job that had not completed by then."""


class Slice(NamedTuple):
    """A maximal interval during which one job ran without interruption.

    (Slices, events and job records are immutable ``NamedTuple`` s rather than frozen
    dataclasses: a simulation creates hundreds of thousands and tuples are twice as cheap.)
    """

    task: str
    job: int
    start_ns: int
    end_ns: int


class SimEvent(NamedTuple):
    """A release or a deadline miss."""

    kind: EventKind
    task: str
    job: int
    time_ns: int


class JobRecord(NamedTuple):
    """One measured job."""

    task: str
    job: int
    release_ns: int
    deadline_ns: int
    """Absolute deadline."""
    completion_ns: int | None
    """``None`` if still unfinished when the simulation stopped."""
    arrival_ns: int | None = None
    """Arrival on the period grid when the release was delayed (``None``: the release)."""

    @property
    def response_ns(self) -> int | None:
        """``completion - arrival`` (the arrival is the release without jitter)."""
        start = self.release_ns if self.arrival_ns is None else self.arrival_ns
        return None if self.completion_ns is None else self.completion_ns - start

    @property
    def missed(self) -> bool:
        """Completed after its deadline, or unfinished past it."""
        return self.completion_ns is None or self.completion_ns > self.deadline_ns


@dataclass(frozen=True, slots=True)
class TaskStats:
    """Per-task summary over the measured jobs."""

    task: str
    jobs: int
    completed: int
    misses: int
    """Measured jobs that completed late or are unfinished."""
    max_response_ns: int | None
    mean_response_ns: Fraction | None
    """Exact mean over completed jobs."""


@dataclass(frozen=True, slots=True)
class SimulationResult:
    """Everything the simulator observed; slices/events/jobs empty unless recorded."""

    policy: Policy
    horizon_ns: int
    end_ns: int
    """Time the simulation stopped (>= horizon when draining)."""
    complete: bool
    """All measured jobs completed."""
    stats: tuple[TaskStats, ...]
    """Declaration order."""
    jobs_simulated: int
    """All jobs released (measured or not)."""
    slices: tuple[Slice, ...]
    """In time order."""
    release_events: tuple[SimEvent, ...]
    """All releases, by time (then priority)."""
    miss_events: tuple[SimEvent, ...]
    """Deadline misses of measured jobs, by time (the event is at the absolute deadline)."""
    jobs: tuple[JobRecord, ...]
    """Measured jobs in completion order, then the unfinished ones."""

    @property
    def events(self) -> tuple[SimEvent, ...]:
        """Releases and misses merged by time (a miss before a release at the same time)."""
        return tuple(heapq.merge(self.miss_events, self.release_events,
                                 key=lambda e: e.time_ns))

    @property
    def misses(self) -> int:
        """Total measured jobs that missed."""
        return sum(s.misses for s in self.stats)

    def of(self, name: str) -> TaskStats:
        """Stats of the task called ``name``."""
        for s in self.stats:
            if s.task == name:
                return s
        raise KeyError(name)


def default_horizon(ts: TaskSet) -> int:
    """``H`` for synchronous release, ``O_max + 2H`` with offsets (see module docstring)."""
    h = hyperperiod(ts.tasks)
    o = max((t.offset_ns for t in ts.tasks), default=0)
    return h if o == 0 else o + 2 * h


def _layout(ts: TaskSet, nodes: Sequence[Sequence[tuple[int, bool]]] | None
            ) -> tuple[list[list[tuple[int, int, bool, int]]], list[int], list[int]] | None:
    """Per task the segments of one job ``(start, end, non-preemptive, resource)`` over
    ``[0, cost)`` (resource ``-1``: none), the resource ceilings (FP: best rank of the
    users; EDF: shortest relative deadline), or ``None`` when every job is plain
    preemptive code. Layout: the overhead first (preemptible), then the nodes in order
    (``nodes[i]``: ``(length, non-preemptive)``, default one preemptible stretch); the
    critical sections at the start of the task's own code, one after the other, in the
    order of ``ts.resources``."""
    tasks = ts.tasks
    has_np = nodes is not None and any(np for ns in nodes for _, np in ns)
    if not has_np and not ts.has_blocking:
        return None
    index = {t.name: i for i, t in enumerate(tasks)}
    rank = [0] * len(tasks)
    for r, idx in enumerate(ts.order):
        rank[idx] = r
    sections: list[list[tuple[int, int]]] = [[] for _ in tasks]  # (resource, length)
    ceil_rank: list[int] = []
    ceil_dl: list[int] = []
    for k, res in enumerate(ts.resources):
        users = [index[n] for n, cs in res.accesses]
        ceil_rank.append(min(rank[u] for u in users))
        ceil_dl.append(min(tasks[u].deadline_ns for u in users))
        for n, cs in res.accesses:
            sections[index[n]].append((k, cs))
    out = []
    for i, t in enumerate(tasks):
        ovh = t.overhead_ns
        cuts = {0, ovh, t.cost_ns}
        np_spans = []
        pos = ovh
        for length, np in (nodes[i] if nodes is not None else [(t.wcet_ns, False)]):
            if np and length:
                np_spans.append((pos, pos + length))
            cuts.add(pos)
            pos += length
            cuts.add(min(pos, t.cost_ns))
        cs_spans = []
        pos = ovh
        for k, cs in sections[i]:
            end = min(pos + cs, t.cost_ns)
            if end > pos:
                cs_spans.append((pos, end, k))
                cuts.update((pos, end))
            pos = end
        bounds = sorted(c for c in cuts if 0 <= c <= t.cost_ns)
        segs = []
        for a, b in pairwise(bounds):
            np = any(x <= a and b <= y for x, y in np_spans)
            res_k = next((k for x, y, k in cs_spans if x <= a and b <= y), -1)
            segs.append((a, b, np, res_k))
        out.append(segs)
    return out, ceil_rank, ceil_dl


def simulate(ts: TaskSet, horizon_ns: int | None = None, *, drain_ns: int | None = None,
             record: bool = True, execution: Literal["wcet", "bcet"] = "wcet",
             job_cost: Callable[[int, int], int] | None = None,
             release_delay: Callable[[int, int], int] | None = None,
             inter_arrival: Callable[[int, int], int] | None = None,
             nodes: Sequence[Sequence[tuple[int, bool]]] | None = None
             ) -> SimulationResult:
    """Simulate ``ts`` under its policy (see the module docstring for the exact rules).

    ``record=False`` skips slices, events and job records (statistics only; fastest).
    ``job_cost(task_index, job)``, when given, is the processor time job ``job`` of task
    ``ts.tasks[task_index]`` needs (overhead included), overriding ``execution``: property
    tests draw execution times per job with it.  ``release_delay(task_index, job)`` is how
    long after its arrival job ``job`` is released (clipped to ``[0, jitter_ns]``, and never
    before the previous job of the task): release jitter.  ``inter_arrival(task_index,
    job)`` is the time from job ``job``'s arrival to the next one's, clipped to at least
    the period: sporadic releases with minimum inter-arrival time ``T`` (default: exactly
    ``T``, strictly periodic).

    ``nodes[i]`` (``(length, non-preemptive)`` per node, summing to the task's wcet) and
    the shared resources of ``ts`` make parts of jobs non-preemptive or critical
    sections (:func:`_layout`). A running non-preemptive segment is never preempted;
    shared resources follow the immediate ceiling protocol under fixed priority (a job
    runs at the highest ceiling of what it holds; the holder keeps the processor on
    equal priority: the worst-case blocking of the priority ceiling protocol too) and
    Baker's stack resource policy under EDF (a job starts only when its relative
    deadline is shorter than the ceiling of every locked resource).
    """
    tasks = ts.tasks
    n = len(tasks)
    horizon = default_horizon(ts) if horizon_ns is None else horizon_ns
    stop = horizon + (horizon if drain_ns is None else drain_ns)
    rank = [0] * n
    for r, idx in enumerate(ts.order):
        rank[idx] = r
    # The dispatch rule is the policy's (the scheduler table); the rest is independent.
    from metah_py.analysis.schedulers import SCHEDULERS, Dispatch  # table imports analyses

    edf = SCHEDULERS[ts.policy].dispatch is Dispatch.DEADLINE
    periods = [t.period_ns for t in tasks]
    rel_dl = [t.deadline_ns for t in tasks]
    if execution == "bcet":
        costs = [(t.wcet_ns if t.bcet_ns is None else t.bcet_ns) + t.overhead_ns
                 for t in tasks]
    else:
        costs = [t.cost_ns for t in tasks]
    names = [t.name for t in tasks]

    n_jobs = [0] * n
    n_done = [0] * n
    n_miss = [0] * n
    max_resp = [-1] * n
    sum_resp = [0] * n
    pending = 0  # measured jobs not yet complete
    released = 0
    slices: list[Slice] = []
    events: list[SimEvent] = []  # releases, already in time order
    missed: list[SimEvent] = []
    records: list[JobRecord] = []
    # release heap: (time, rank, task)
    rel: list[tuple[int, int, int]] = [(t.offset_ns, rank[i], i) for i, t in enumerate(tasks)]
    heapq.heapify(rel)
    job_idx = [0] * n
    # ready heap entries: [key0, key1, key2, task, release, deadline, remaining, measured,
    # job, arrival, executed]; FP key (rank, job, 0), EDF key (deadline, rank, job) --
    # unique per job.
    ready: list[list[int]] = []
    cur_task, cur_job, cur_start = -1, -1, 0
    now = 0
    inf = stop + 1

    jit = [t.jitter_ns for t in tasks]
    lay = _layout(ts, nodes)
    segs_of: list[list[tuple[int, int, bool, int]]] = lay[0] if lay is not None else []
    ceil_rank: list[int] = lay[1] if lay is not None else []
    ceil_dl: list[int] = lay[2] if lay is not None else []
    running: list[int] | None = None  # the entry that ran last (blocking mode)

    def segment(entry: list[int]) -> tuple[int, int, bool, int]:
        """The segment of the job's next instant of work (clipped to its cost)."""
        done_ = entry[10]
        for seg in segs_of[entry[3]]:
            if seg[0] <= done_ < seg[1]:
                return seg
        return (done_, done_ + entry[6], False, -1)

    def inside(entry: list[int]) -> tuple[bool, int]:
        """(inside a non-preemptive segment, resource held or -1): strictly after the
        segment's start."""
        if entry[10] == 0:
            return False, -1
        a, _, np, k = segment(entry)
        if a < entry[10]:
            return np, k
        return False, -1

    def choose() -> list[int]:
        """The job that runs now (blocking mode)."""
        if running is not None and running[6] > 0 and inside(running)[0]:
            return running
        held = [(e, inside(e)[1]) for e in ready]
        if edf:
            locked = [ceil_dl[k] for _, k in held if k >= 0]
            system = min(locked) if locked else None
            eligible = [e for e, _ in held if e[10] > 0 or system is None
                        or rel_dl[e[3]] < system]
            return min(eligible or ready, key=lambda e: (e[5], rank[e[3]], e[8]))
        return min((e for e, _ in held), key=lambda e: (
            min(rank[e[3]], ceil_rank[inside(e)[1]]) if inside(e)[1] >= 0 else rank[e[3]],
            0 if inside(e)[1] >= 0 else 1, rank[e[3]], e[8]))

    def delayed(i: int, k: int, arrival: int, prev: int) -> int:
        if release_delay is None:
            return max(arrival, prev)
        return max(arrival + min(max(release_delay(i, k), 0), jit[i]), prev)

    # arrival of each task's next job (the release heap holds release times)
    arrival = [t.offset_ns for t in tasks]
    if release_delay is not None:
        rel = [(delayed(i, 0, t.offset_ns, 0), rank[i], i) for i, t in enumerate(tasks)]
        heapq.heapify(rel)

    def done(entry: list[int], at: int) -> None:
        i = entry[3]
        resp = at - entry[9]
        n_done[i] += 1
        sum_resp[i] += resp
        if resp > max_resp[i]:
            max_resp[i] = resp
        late = at > entry[5]
        if late:
            n_miss[i] += 1
        if record:
            records.append(JobRecord(names[i], entry[8], entry[4], entry[5], at,
                                     None if entry[9] == entry[4] else entry[9]))
            if late:
                missed.append(SimEvent(EventKind.MISS, names[i], entry[8], entry[5]))

    while True:
        # release everything due now
        while rel and rel[0][0] <= now:
            rt, _, i = heapq.heappop(rel)
            k = job_idx[i]
            job_idx[i] = k + 1
            at = arrival[i]
            d = at + rel_dl[i]
            released += 1
            measured = at < horizon
            if record:
                events.append(SimEvent(EventKind.RELEASE, names[i], k, rt))
            entry = [d, rank[i], k] if edf else [rank[i], k, 0]
            cost = costs[i] if job_cost is None else job_cost(i, k)
            entry += (i, rt, d, cost, 1 if measured else 0, k, at, 0)
            if measured:
                n_jobs[i] += 1
                if cost == 0:
                    done(entry, rt)
                else:
                    pending += 1
            if cost != 0:
                heapq.heappush(ready, entry)
            gap = periods[i] if inter_arrival is None else max(periods[i],
                                                               inter_arrival(i, k))
            arrival[i] = nxt_at = at + gap
            nxt = delayed(i, k + 1, nxt_at, rt)
            if nxt < stop:
                heapq.heappush(rel, (nxt, rank[i], i))
        if pending == 0 and now >= horizon:
            break
        next_rel = rel[0][0] if rel else inf
        if not ready:
            if next_rel >= inf:
                break
            if record and cur_task >= 0:
                slices.append(Slice(names[cur_task], cur_job, cur_start, now))
            cur_task = -1
            now = next_rel
            continue
        top = ready[0] if lay is None else choose()
        i = top[3]
        if record and (i != cur_task or top[8] != cur_job):
            if cur_task >= 0 and now > cur_start:
                slices.append(Slice(names[cur_task], cur_job, cur_start, now))
            cur_task, cur_job, cur_start = i, top[8], now
        finish = now + top[6]
        limit = next_rel if next_rel < stop else stop
        if lay is not None:
            running = top
            seg_end = now + segment(top)[1] - top[10]
            if seg_end < finish and seg_end < limit:
                top[6] -= seg_end - now
                top[10] += seg_end - now
                now = seg_end
                continue
        if finish > limit:
            top[6] -= limit - now
            top[10] += limit - now
            now = limit
            if limit >= stop:
                break
            continue
        now = finish
        if lay is None:
            heapq.heappop(ready)
        else:
            ready.remove(top)
            heapq.heapify(ready)
            running = None
        top[6] = 0
        if top[7]:
            done(top, now)
            pending -= 1
    if record and cur_task >= 0 and now > cur_start:
        slices.append(Slice(names[cur_task], cur_job, cur_start, now))
    for e in ready:
        if e[7]:
            n_miss[e[3]] += 1
            if record:
                records.append(JobRecord(names[e[3]], e[8], e[4], e[5], None,
                                         None if e[9] == e[4] else e[9]))
                if e[5] < now:
                    missed.append(SimEvent(EventKind.MISS, names[e[3]], e[8], e[5]))
    stats = tuple(
        TaskStats(names[i], n_jobs[i], n_done[i], n_miss[i],
                  max_resp[i] if max_resp[i] >= 0 else None,
                  Fraction(sum_resp[i], n_done[i]) if n_done[i] else None)
        for i in range(n)
    )
    if record:
        pos = {name: i for i, name in enumerate(names)}
        missed.sort(key=lambda e: (e.time_ns, rank[pos[e.task]]))
    return SimulationResult(ts.policy, horizon, now, pending == 0, stats, released,
                            tuple(slices), tuple(events), tuple(missed), tuple(records))
