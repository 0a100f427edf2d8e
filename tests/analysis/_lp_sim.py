"""A brute-force limited-preemptive schedule simulator, written independently of
``metah_py.analysis.limited`` (it shares nothing but plain integers) to check it.

Integer time. Task ``i`` releases job ``k`` at ``offset_i + k T_i``; a job is a list of
non-preemptive chunks run in order. At every decision instant (the processor is idle, or
a chunk just ended) the scheduler takes the ready job with the highest priority (FP:
``rank`` 0 = highest) or the earliest absolute deadline (EDF; ties by rank, then
release); a job released while a chunk runs waits for the chunk to end. Jobs of one task
run in release order. Returns, per task, the worst response over the jobs released in
``[0, horizon)``, or ``None`` if one of them did not finish before the drain limit.
"""

from __future__ import annotations

import heapq
from collections.abc import Sequence
from dataclasses import dataclass


@dataclass(frozen=True)
class SimTask:
    period: int
    deadline: int
    chunks: tuple[int, ...]
    offset: int = 0
    rank: int = 0


def lp_simulate(tasks: Sequence[SimTask], horizon: int, edf: bool = False,
                drain: int | None = None) -> list[int | None]:
    stop = horizon + (drain if drain is not None else 4 * horizon)
    worst: list[int | None] = [0] * len(tasks)
    pending_measured = [0] * len(tasks)
    releases = [(t.offset, i, 0) for i, t in enumerate(tasks)]
    heapq.heapify(releases)
    # ready entries: (key..., task, job, release, next chunk index)
    ready: list[tuple[tuple[int, ...], int, int, int, int]] = []
    now = 0
    while True:
        while releases and releases[0][0] <= now:
            r, i, k = heapq.heappop(releases)
            t = tasks[i]
            key = (r + t.deadline, t.rank, r) if edf else (t.rank, r)
            heapq.heappush(ready, (key, i, k, r, 0))
            if r < horizon:
                pending_measured[i] += 1
            nxt = r + t.period
            if nxt < stop:
                heapq.heappush(releases, (nxt, i, k + 1))
        if not ready:
            if not releases or (sum(pending_measured) == 0 and releases[0][0] >= horizon):
                break
            now = releases[0][0]
            continue
        if now >= stop:
            break
        key, i, k, r, c = heapq.heappop(ready)
        # FIFO per task: the ready job of task i with the earliest release is chosen by
        # the key (rank, release) / (deadline, rank, release) since deadlines grow with k.
        now += tasks[i].chunks[c]
        if c + 1 < len(tasks[i].chunks):
            heapq.heappush(ready, (key, i, k, r, c + 1))
        elif r < horizon:
            pending_measured[i] -= 1
            resp = now - r
            w = worst[i]
            if w is not None and resp > w:
                worst[i] = resp
    for i, n in enumerate(pending_measured):
        if n:
            worst[i] = None
    return worst
