"""A brute-force simulator of event-triggered chains over several processors.

Independent of the analyses: tick-by-tick simulation (time unit 1) of fully preemptive
fixed-priority processors. A *periodic* task's job ``k`` arrives and is released at
``offset + k T``; an *event-triggered* task's job ``k`` arrives with job ``k`` of its
chain's head and is released when job ``k`` of its trigger completes (plus a constant
``delay``, the network). Jobs of one task run in release order. A job's response is its
completion minus its arrival. :func:`worst` runs every combination of the heads' offsets
(every integer in ``[0, T)``; the first head at 0: only relative phases matter), once
with every job at its worst execution time and ``draws`` times with per-job execution
times drawn (seeded) in ``[best, worst]`` -- a lower bound of the
true worst case, which no safe analysis may undercut.
"""

from __future__ import annotations

import itertools
import random
from dataclasses import dataclass
from math import lcm

__all__ = ["HTask", "simulate", "worst"]


@dataclass(frozen=True)
class HTask:
    name: str
    cpu: int
    period: int
    best: int
    worst: int
    priority: int  # larger = higher, distinct per cpu
    trigger: str | None = None  # producer task (event-triggered), None: periodic
    delay: int = 0  # from the trigger's completion to the release


def _head(tasks: dict[str, HTask], name: str) -> str:
    while tasks[name].trigger is not None:
        name = tasks[name].trigger  # type: ignore[assignment]
    return name


def simulate(tasks: list[HTask], offsets: dict[str, int], horizon: int,
             cost: dict[str, list[int]]) -> dict[str, int]:
    """Max response per task over the jobs that arrive before ``horizon`` and complete
    (run until every such job completes or ``4 horizon``; an unfinished one -> huge)."""
    by = {t.name: t for t in tasks}
    head = {t.name: _head(by, t.name) for t in tasks}
    n_jobs = {t.name: max(0, -(-(horizon - offsets[head[t.name]]) // t.period))
              for t in tasks}
    arrival = {t.name: [offsets[head[t.name]] + k * t.period for k in range(n_jobs[t.name])]
               for t in tasks}
    release: dict[str, list[int | None]] = {
        t.name: (list(arrival[t.name]) if t.trigger is None else [None] * n_jobs[t.name])
        for t in tasks}
    left = {t.name: [cost[t.name][k] for k in range(n_jobs[t.name])] for t in tasks}
    done: dict[str, list[int | None]] = {t.name: [None] * n_jobs[t.name] for t in tasks}
    nxt = dict.fromkeys(by, 0)  # oldest unfinished job per task
    succ = {t.name: [u.name for u in tasks if u.trigger == t.name] for t in tasks}
    cpus = sorted({t.cpu for t in tasks})
    on_cpu = {c: sorted((t for t in tasks if t.cpu == c), key=lambda x: -x.priority)
              for c in cpus}
    assert all(min(cost[t.name][:n_jobs[t.name]], default=1) >= 1 for t in tasks)
    remaining = sum(n_jobs.values())
    now = 0
    limit = 4 * horizon + 100
    while remaining and now < limit:
        for cpu in cpus:
            t = next((u for u in on_cpu[cpu] if nxt[u.name] < n_jobs[u.name]
                      and (r := release[u.name][nxt[u.name]]) is not None and r <= now),
                     None)
            if t is None:
                continue
            k = nxt[t.name]
            left[t.name][k] -= 1
            if left[t.name][k] == 0:
                _complete(t.name, k, now + 1, done, nxt, release, succ, by, n_jobs)
                remaining -= 1
        now += 1
    out = {}
    for t in tasks:
        rs = [(d if d is not None else 10 ** 9) - a
              for a, d in zip(arrival[t.name], done[t.name], strict=True)]
        out[t.name] = max(rs, default=-1)
    return out


def _complete(name: str, k: int, at: int, done: dict[str, list[int | None]],
              nxt: dict[str, int], release: dict[str, list[int | None]],
              succ: dict[str, list[str]], by: dict[str, HTask],
              n_jobs: dict[str, int]) -> None:
    done[name][k] = at
    nxt[name] = k + 1
    for s in succ[name]:
        if k < n_jobs[s]:
            release[s][k] = at + by[s].delay


def worst(tasks: list[HTask], draws: int = 2, seed: int = 0) -> dict[str, int]:
    """Largest response per task over every combination of head offsets, with worst-case
    and ``draws`` seeded random execution times."""
    heads = [t for t in tasks if t.trigger is None]
    hyper = lcm(*(t.period for t in tasks))
    horizon = 2 * hyper + max(t.period for t in tasks)
    rng = random.Random(seed)
    best: dict[str, int] = {t.name: -1 for t in tasks}
    # only relative phases matter: the first head starts at 0
    for offs in itertools.product(*(range(h.period if i else 1) for i, h in enumerate(heads))):
        offsets = {h.name: o for h, o in zip(heads, offs, strict=True)}
        n = {t.name: horizon // t.period + 2 for t in tasks}
        plans = [{t.name: [t.worst] * n[t.name] for t in tasks}]
        plans += [{t.name: [rng.randint(t.best, t.worst) for _ in range(n[t.name])]
                   for t in tasks} for _ in range(draws)]
        for cost in plans:
            r = simulate(tasks, offsets, horizon, cost)
            for k, v in r.items():
                best[k] = max(best[k], v)
    return best
