"""A brute-force, tick-by-tick uniprocessor simulator with locks, written independently of
``metah_py.analysis.blocking`` (it shares nothing but plain integers) to check it.

Integer time, one tick at a time. Task ``i`` releases job ``k`` at ``offset_i + k T_i``;
a job is a sequence of segments ``(length, resource or None)``: plain code or a critical
section on one resource (sections are not nested). Protocols:

* ``"icpp"`` (fixed priority, immediate ceiling): a job holding resources runs at the
  highest ceiling among them; on equal active priority the holder keeps the processor.
* ``"pcp"`` (fixed priority, Sha-Rajkumar-Lehoczky priority ceiling): a job may lock only
  if its active priority is strictly higher than the ceilings of every resource locked by
  other jobs; otherwise it blocks, and the holder of the resource with the highest such
  ceiling inherits its priority (recomputed every tick, so inheritance is transitive).
* ``"srp"`` (EDF, Baker's stack resource policy): preemption levels by relative deadline;
  a job that has not started may start only if its relative deadline is shorter than
  every ceiling (the shortest deadline of a resource's users) of the locked resources;
  among the eligible jobs the earliest absolute deadline runs (ties: rank, then
  release, as ``metah_py.analysis.simulate``).
* ``"none"`` (fixed priority, plain locks): a job that finds its resource locked waits;
  no inheritance.

Rank 0 is the highest priority. Jobs of one task run in release order. Returns per task
the worst response of the jobs that completed, and whether some job missed its deadline
(a job unfinished at ``stop`` with its deadline before ``stop`` counts as a miss).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field


@dataclass(frozen=True)
class LockTask:
    period: int
    deadline: int
    segments: tuple[tuple[int, int | None], ...]
    offset: int = 0
    rank: int = 0


@dataclass
class _Job:
    task: int
    release: int
    deadline: int
    segs: list[list[int]]  # [remaining, resource or -1]
    started: bool = False
    held: set[int] = field(default_factory=set)


@dataclass
class SimResult:
    worst: list[int]
    """Per task, the worst response of a completed job (-1: none completed)."""
    missed: bool


def lock_simulate(tasks: Sequence[LockTask], stop: int, protocol: str) -> SimResult:
    n = len(tasks)
    users: dict[int, list[int]] = {}
    for i, t in enumerate(tasks):
        for _, r in t.segments:
            if r is not None:
                users.setdefault(r, []).append(i)
    ceil_rank = {r: min(tasks[i].rank for i in us) for r, us in users.items()}
    ceil_dl = {r: min(tasks[i].deadline for i in us) for r, us in users.items()}
    holder: dict[int, _Job] = {}
    jobs: list[_Job] = []
    worst = [-1] * n
    missed = False
    next_release = [t.offset for t in tasks]
    for now in range(stop):
        for i, t in enumerate(tasks):
            if next_release[i] == now:
                segs = [[length, -1 if r is None else r] for length, r in t.segments
                        if length > 0]
                jobs.append(_Job(i, now, now + t.deadline, segs))
                next_release[i] += t.period
        # FIFO per task: only each task's oldest unfinished job is ready
        ready: dict[int, _Job] = {}
        for j in jobs:
            if j.task not in ready:
                ready[j.task] = j
        done: list[_Job] = [j for j in ready.values() if not j.segs]
        for j in done:
            missed |= _finish(j, now, worst, jobs)
            ready.pop(j.task)
        if not ready:
            continue
        run = _choose(list(ready.values()), tasks, protocol, holder, ceil_rank, ceil_dl)
        if run is None:
            continue
        seg = run.segs[0]
        r = seg[1]
        if r >= 0 and r not in run.held:
            assert r not in holder, "protocol let two jobs hold one resource"
            holder[r] = run
            run.held.add(r)
        run.started = True
        seg[0] -= 1
        if seg[0] == 0:
            run.segs.pop(0)
            if r >= 0:
                run.held.discard(r)
                del holder[r]
        if not run.segs:
            missed |= _finish(run, now + 1, worst, jobs)
    for j in jobs:
        if j.deadline < stop:
            missed = True
    return SimResult(worst, missed)


def _finish(j: _Job, at: int, worst: list[int], jobs: list[_Job]) -> bool:
    """Record a completion at ``at``; True if it is late."""
    jobs.remove(j)
    resp = at - j.release
    if resp > worst[j.task]:
        worst[j.task] = resp
    return at > j.deadline


def _choose(ready: list[_Job], tasks: Sequence[LockTask], protocol: str,
            holder: dict[int, _Job], ceil_rank: dict[int, int],
            ceil_dl: dict[int, int]) -> _Job | None:
    def wants(j: _Job) -> int:
        r = j.segs[0][1]
        return r if r >= 0 and r not in j.held else -1

    if protocol == "srp":
        locked = [ceil_dl[r] for r in holder]
        system = min(locked) if locked else None
        eligible = [j for j in ready if j.started or system is None
                    or tasks[j.task].deadline < system]
        if not eligible:
            return None
        return min(eligible, key=lambda j: (j.deadline, tasks[j.task].rank, j.release))
    if protocol == "icpp":
        def key(j: _Job) -> tuple[int, int, int, int]:
            act = min([tasks[j.task].rank] + [ceil_rank[r] for r in j.held])
            return (act, 0 if j.held else 1, tasks[j.task].rank, j.release)
        return min(ready, key=key)
    if protocol == "none":
        cands = [j for j in ready if wants(j) < 0 or wants(j) not in holder]
        if not cands:
            return None
        return min(cands, key=lambda j: (tasks[j.task].rank, j.release))
    assert protocol == "pcp"
    active = {id(j): tasks[j.task].rank for j in ready}
    blocked: set[int] = set()
    while True:
        cands = [j for j in ready if id(j) not in blocked]
        if not cands:
            return None
        j = min(cands, key=lambda x: (active[id(x)], 0 if x.held else 1,
                                      tasks[x.task].rank, x.release))
        r = wants(j)
        if r < 0:
            return j
        others = [(ceil_rank[q], q) for q, h in holder.items() if h is not j]
        if not others or active[id(j)] < min(others)[0]:
            return j
        blocked.add(id(j))
        h = holder[min(others)[1]]
        if id(h) in active:
            active[id(h)] = min(active[id(h)], active[id(j)])
