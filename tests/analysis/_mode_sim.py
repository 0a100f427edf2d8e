"""A brute-force, tick-by-tick simulator of one processor through a mode change, written
independently of ``metah_py.analysis.transient`` (plain integers only) to check it.

Fixed-priority preemptive, integer time, one tick at a time. A task is ``(role, cost,
period, deadline, rank, phase)``; rank 0 is the highest priority, equal ranks (the two
versions of a changed process) are served in release order (earlier first), then old
before new. Protocol (asynchronous, with periodicity): ``unchanged`` tasks release at
``phase + k T`` throughout, ``old`` tasks at ``phase + k T`` only before the request
``Y``, ``new`` tasks at ``Y + delta + k T``. Jobs run for ``cost`` ticks (or a given
shorter ``exec_of(task, job)``). Returns per task the worst response of its jobs released
before ``stop`` (a job not finished by the end of the run counts as unbounded) and the
latency ``max(delta, last completion of an old job - Y)``.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class SimTask:
    role: str  # "old" | "unchanged" | "new"
    cost: int
    period: int
    deadline: int
    rank: int
    phase: int = 0


@dataclass
class SimResult:
    worst: list[int | None]
    """Per task: worst response (``None``: a job never finished in the run)."""
    missed: list[bool]
    latency: int | None


def run(tasks: Sequence[SimTask], request: int, delta: int, stop: int,
        exec_of: Callable[[int, int], int] | None = None, drain: int | None = None,
        edf: bool = False) -> SimResult:
    """``edf``: the ready job with the earliest absolute deadline runs (ties: rank, then
    release), instead of the highest priority."""
    releases: list[tuple[int, int, int]] = []  # (time, task, job)
    for i, t in enumerate(tasks):
        if t.role == "new":
            k, r = 0, request + delta
        else:
            k, r = 0, t.phase
        while r < stop:
            if t.role == "old" and r >= request:
                break
            releases.append((r, i, k))
            k += 1
            r += t.period
    releases.sort()
    end = stop + (drain if drain is not None else 4 * max(t.period for t in tasks)
                  + sum(t.cost for t in tasks))
    pending: list[list[int]] = []  # [rank, release, old_first, task, remaining, job]
    worst: list[int | None] = [0] * len(tasks)
    missed = [False] * len(tasks)
    last_old = request + delta
    idx = 0
    now = 0
    while now < end:
        while idx < len(releases) and releases[idx][0] == now:
            _, i, k = releases[idx]
            cost = tasks[i].cost if exec_of is None else exec_of(i, k)
            pending.append([tasks[i].rank, now, 0 if tasks[i].role != "new" else 1, i,
                            cost, k])
            idx += 1
        if not pending and idx >= len(releases):
            break
        if pending:
            if edf:
                pending.sort(key=lambda j: (j[1] + tasks[j[3]].deadline, j[0], j[1], j[2]))
            else:
                pending.sort()
            job = pending[0]
            job[4] -= 1
            if job[4] <= 0:
                pending.pop(0)
                i = job[3]
                resp = now + 1 - job[1]
                w = worst[i]
                worst[i] = resp if w is None else max(w, resp)
                if resp > tasks[i].deadline:
                    missed[i] = True
                if tasks[i].role == "old":
                    last_old = max(last_old, now + 1)
        now += 1
        if pending and idx >= len(releases) and now >= end:
            break
    for job in pending:
        worst[job[3]] = None
        missed[job[3]] = True
    latency = None if any(j[2] == 0 and tasks[j[3]].role == "old" for j in pending) \
        else last_old - request
    return SimResult(worst, missed, latency)
