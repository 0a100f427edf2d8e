"""An exhaustive brute-force oracle for tasks with release jitter (FP and EDF).

Independent of the analyses: it explores, tick by tick, *every* legal behaviour of a
small integer task set -- every first-arrival time of every task (then periodic
arrivals), every release delay of every job within ``[0, J]`` (jobs of one task released
in arrival order), the scheduler deciding deterministically -- with a set of visited
states, so the worst case is found by construction, not sampled.  Time unit: 1.

A job arrives at ``a``, may be released at ``a .. a + J``, has its deadline at ``a + D``
and its response is ``completion - a``.  A job whose age passes ``cap`` is recorded as
"over the cap" (a miss when ``cap >= D``) and its branch is not explored further.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass

__all__ = ["BfResult", "BfTask", "explore"]


@dataclass(frozen=True)
class BfTask:
    period: int
    deadline: int
    cost: int
    jitter: int


@dataclass(frozen=True)
class BfResult:
    max_response: tuple[int, ...]
    """Per task, the largest response seen (-1: none completed)."""
    over_cap: tuple[bool, ...]
    miss: bool
    """Some job completed after its deadline or passed the cap."""
    states: int


def explore(tasks: list[BfTask], edf: bool, rank: list[int], cap: int,
            max_states: int = 2_000_000, policy: str | None = None) -> BfResult:
    """Explore every behaviour; ``rank[i]``: priority rank of task ``i`` (0 = highest;
    the FP priority, and the EDF tie-break). ``policy``: ``"fp"`` / ``"edf"`` (preemptive,
    the default from ``edf``), ``"npfp"`` (non-preemptive fixed priority: a started job
    runs to its end, as a frame on a CAN bus) or ``"fifo"`` (non-preemptive, earliest
    release first; ties: every order is explored)."""
    mode = policy or ("edf" if edf else "fp")
    n = len(tasks)
    jmax = max(t.jitter for t in tasks)
    window = [max(t.period, jmax + 1) for t in tasks]
    # task state: (phase, jobs); phase < 0: not started, waited -phase - 1 ticks;
    # phase >= 1: ticks until the next arrival. jobs: ((age, released, remaining), ...)
    start = tuple((-1, ()) for _ in range(n))
    seen = {start}
    frontier = [start]
    max_resp = [-1] * n
    over = [False] * n
    miss = False
    while frontier:
        nxt: list[tuple[tuple[int, tuple[tuple[int, int, int], ...]], ...]] = []
        for state in frontier:
            options = [_task_options(tasks[i], window[i], state[i]) for i in range(n)]
            for combo in itertools.product(*options):
                # schedule one tick: the chosen job runs for one unit
                picks = _picks(tasks, combo, mode, rank)
                for pick in picks:
                    st = _step(tasks, combo, pick, cap, max_resp, over)
                    if st is None:
                        miss = True
                        continue
                    if st[1]:
                        miss = True
                    if st[0] not in seen:
                        seen.add(st[0])
                        nxt.append(st[0])
                        if len(seen) > max_states:
                            raise RuntimeError("brute force: too many states")
        frontier = nxt
    return BfResult(tuple(max_resp), tuple(over), miss, len(seen))


def _step(tasks: list[BfTask], combo: tuple[tuple[int, tuple[tuple[int, int, int], ...]], ...],
          pick: tuple[int, int] | None, cap: int, max_resp: list[int], over: list[bool]
          ) -> tuple[tuple[tuple[int, tuple[tuple[int, int, int], ...]], ...], bool] | None:
    """Run ``pick`` for one tick; the next state and whether a job missed (``None``: a job
    passed the cap)."""
    n = len(tasks)
    miss = False
    new: list[tuple[int, tuple[tuple[int, int, int], ...]]] = []
    for i, (phase, jobs) in enumerate(combo):
        js = list(jobs)
        if pick is not None and pick[0] == i:
            age, rel, rem = js[pick[1]]
            if rem == 1:
                resp = age + 1
                max_resp[i] = max(max_resp[i], resp)
                if resp > tasks[i].deadline:
                    miss = True
                del js[pick[1]]
            else:
                js[pick[1]] = (age, rel, rem - 1)
        aged = tuple((a + 1, r, m) for a, r, m in js)
        if any(a > cap for a, _, _ in aged):
            over[i] = True
            miss = True
            break
        new.append((phase - 1, aged))
    if len(new) < n:
        return None  # a job passed the cap: branch abandoned
    return tuple(new), miss


def _picks(tasks: list[BfTask],
           combo: tuple[tuple[int, tuple[tuple[int, int, int], ...]], ...], mode: str,
           rank: list[int]) -> list[tuple[int, int] | None]:
    """The jobs (task, job index) the scheduler may run now (``[None]``: none ready).
    Deterministic except FIFO ties between equal release instants (all explored)."""
    if mode in ("npfp", "fifo"):
        for i, (_, jobs) in enumerate(combo):
            for k, (_age, rel, rem) in enumerate(jobs):
                if rel and rem < tasks[i].cost:
                    return [(i, k)]  # a started frame runs to its end
    if mode == "fifo":
        # released at age - rel_age ago: rel holds 1 + the age at release
        ready = [(jobs[k][0] - (jobs[k][1] - 1), i, k) for i, (_, jobs) in enumerate(combo)
                 for k in range(len(jobs)) if jobs[k][1]]
        if not ready:
            return [None]
        oldest = max(r[0] for r in ready)
        return [(i, k) for since, i, k in ready if since == oldest]
    best: tuple[int, int, int] | None = None
    pick: tuple[int, int] | None = None
    edf = mode == "edf"
    for i, (_, jobs) in enumerate(combo):
        for k, (age, rel, _rem) in enumerate(jobs):
            if not rel:
                break  # released jobs are a prefix (arrival order)
            key = (tasks[i].deadline - age, rank[i], k) if edf else (rank[i], k, 0)
            if best is None or key < best:
                best, pick = key, (i, k)
            if not edf:
                break  # FP: the task's oldest job
    return [pick]


def _task_options(t: BfTask, window: int, state: tuple[int, tuple[tuple[int, int, int], ...]]
                  ) -> list[tuple[int, tuple[tuple[int, int, int], ...]]]:
    """Every (phase, jobs) of one task at the start of a tick, after its arrival and
    release choices (phase as it will be decremented at the end of the tick)."""
    phase, jobs = state
    arrivals: list[tuple[int, tuple[tuple[int, int, int], ...]]] = []
    if phase < 0:
        waited = -phase - 1
        arrivals.append((t.period, (*jobs, (0, 0, t.cost))))  # first arrival now
        if waited < window - 1:
            arrivals.append((phase, jobs))  # keep waiting
    elif phase == 0:
        arrivals.append((t.period, (*jobs, (0, 0, t.cost))))
    else:
        arrivals.append((phase, jobs))
    out = []
    for ph, js in arrivals:
        unrel = [k for k, (_, r, _) in enumerate(js) if not r]
        forced = sum(1 for k in unrel if js[k][0] >= t.jitter)
        for m in range(forced, len(unrel) + 1):
            new = list(js)
            for k in unrel[:m]:
                a, _, rem = new[k]
                new[k] = (a, a + 1, rem)  # released: 1 + its age at release
            out.append((ph, tuple(new)))
    return out
