"""Mode-change transients on one fixed-priority processor (``docs/analysis.md``, "Mode
changes").

Protocol (Real & Crespo 2004's classification: an *asynchronous protocol with
periodicity*, the family of Tindell, Burns & Wellings 1992 and Pedro & Burns 1998). A mode
change request (MCR) arrives at an arbitrary instant ``Y``:

* an **unchanged** process (active in both modes with the same cost, period, deadline
  and priority) keeps its release pattern: the change does not touch it;
* an **old** process (only in the old mode, or the old version of a *changed* one)
  completes the jobs released before ``Y`` and is not released again;
* a **new** process (only in the new mode, or the new version of a changed one) is first
  released at ``Y + delta`` and periodically after that; ``delta`` (the same for every
  new process of the processor) is the smallest offset for which the analysis below
  proves every deadline in the transient, computed by :func:`minimal_offset`.

The **mode-change latency** is the time from ``Y`` until the change is complete: every
new process has been released (``Y + delta``) and every old job has finished.

Analysis. For a job of task ``i`` let ``s`` be the start of the level-``i`` busy period
that contains it and ``x = Y - s`` (any integer: ``x <= 0`` means the request came
before the busy period started). The higher-priority work released in ``[s, s + w)`` is
at most

    sum_U ceil(w/T_j) C_j  +  sum_O ceil+(min(w, x)/T_j) C_j
                           +  sum_N ceil+((w - max(0, x + delta))/T_j) C_j

(``ceil+`` is ``ceil`` clipped at 0; an old task releases only before ``Y``, a new one
only from ``Y + delta``), and the ``k``-th job of ``i`` in the busy period is released at
``(k-1) T_i`` after ``s`` (after ``s + max(0, x + delta)`` for a new ``i``; for an old
``i`` only while ``(k-1) T_i < x``). Its completion is the least fixed point ``w_k`` of
``k C_i + interference(w)`` and its response at most ``w_k - release_k`` (the busy-window
analysis of Lehoczky 1990 / Tindell et al. 1994 with these arrival bounds). The bound is
a step function of ``x`` that is constant between the points ``m T_j + 1`` of the old
higher-priority tasks (and of an old ``i``) and otherwise only falls as ``x`` grows, so
the maximum over all ``x`` is the maximum over those points, ``x <= 0`` (the new mode's
steady state) and ``x`` past the old busy period (the old mode's steady state). Every
count above is an upper bound for any phasing of the unchanged and old tasks, and
preemptive fixed-priority scheduling is sustainable in execution times, so the bound is
safe for any request instant, any phasing and any execution time up to the worst case.
Two versions of one changed process have the same priority: each counts the other as
higher priority (safe for either tie rule).

Responses fall as ``delta`` grows, so the smallest safe ``delta`` is found by bisection;
with ``delta`` at least the old mode's busy period the transient is no worse than the two
steady states, so if even that fails the transient is infeasible whatever the offset.

Everything is integer nanoseconds. Work is capped (:data:`MAX_STEPS` fixed-point steps per
transition): past the cap the x-free *union bound* (every task of both modes released
synchronously) is used, which is safe but coarser, and the report says so.
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass

__all__ = ["MAX_JOBS", "MAX_STEPS", "ChangeTask", "EdfTransient", "Role", "TaskTransient",
           "Transient", "edf_minimal_offset", "edf_transient", "minimal_offset",
           "transient"]

MAX_STEPS = 2_000_000
"""Fixed-point steps allowed for one analysis at one offset (deterministic work cap)."""
MAX_JOBS = 100_000
"""Jobs of one task followed in one busy window before the bound is declared unknown."""


class Role(enum.StrEnum):
    """What the change does to a task (JSON ``role``; stable)."""

    OLD = "old"
    UNCHANGED = "unchanged"
    NEW = "new"


@dataclass(frozen=True, slots=True)
class ChangeTask:
    """One task of the transient: ``rank`` orders priorities (0 highest); two tasks with
    the same ``process`` are the old and new versions of one changed process."""

    name: str
    process: str
    role: Role
    cost_ns: int
    period_ns: int
    deadline_ns: int
    rank: int


@dataclass(frozen=True, slots=True)
class TaskTransient:
    task: ChangeTask
    response_ns: int | None
    """Worst response of any of its jobs in (or around) a change; ``None``: it can miss
    its deadline (the fixed point passed the deadline or the work cap)."""
    request_offset_ns: int | None
    """The ``x = Y - s`` of the worst case found (``None``: a steady state or unknown)."""

    @property
    def meets(self) -> bool:
        return self.response_ns is not None and self.response_ns <= self.task.deadline_ns


@dataclass(frozen=True, slots=True)
class Transient:
    delta_ns: int
    tasks: tuple[TaskTransient, ...]
    exact_steps: bool
    """``False``: the work cap was hit and the union bound was used."""

    @property
    def feasible(self) -> bool:
        return all(t.meets for t in self.tasks)

    @property
    def latency_ns(self) -> int | None:
        """``max(delta, latest completion of an old job after Y)``; an old job is released
        at ``Y - 1`` at the latest, so it ends by ``Y + R - 1``. ``None``: unbounded."""
        worst = self.delta_ns
        for t in self.tasks:
            if t.task.role is Role.OLD:
                if t.response_ns is None:
                    return None
                worst = max(worst, t.response_ns - 1)
        return worst


class _Budget:
    def __init__(self, steps: int) -> None:
        self.left = steps

    def spend(self) -> bool:
        self.left -= 1
        return self.left >= 0


def _ceil_pos(a: int, b: int) -> int:
    return -(-a // b) if a > 0 else 0


def _hp(tasks: Sequence[ChangeTask], i: ChangeTask) -> list[ChangeTask]:
    return [j for j in tasks if j is not i and (j.rank < i.rank or j.process == i.process)]


def _interference(hp: Sequence[ChangeTask], x: int | None, delta: int, w: int) -> int:
    """Higher-priority work released in a window of length ``w`` whose start is ``x``
    before the request (``None``: no request in sight, the union of both modes)."""
    total = 0
    for j in hp:
        if x is None or j.role is Role.UNCHANGED:
            n = _ceil_pos(w, j.period_ns)
        elif j.role is Role.OLD:
            n = _ceil_pos(min(w, x), j.period_ns)
        else:
            n = _ceil_pos(w - max(0, x + delta), j.period_ns)
        total += n * j.cost_ns
    return total


def _fixpoint(start: int, demand: int, hp: Sequence[ChangeTask], x: int | None, delta: int,
              limit: int, budget: _Budget) -> int | None:
    """Least ``w >= start`` with ``demand + interference(w) <= w``; ``None`` past
    ``limit`` or the budget."""
    w = max(start, 1)
    while True:
        if not budget.spend():
            return None
        nxt = demand + _interference(hp, x, delta, w)
        if nxt <= w:
            return w
        if nxt > limit:
            return None
        w = nxt


def _window(i: ChangeTask, hp: Sequence[ChangeTask], x: int | None, delta: int,
            budget: _Budget) -> int | None:
    """Worst response of ``i``'s jobs in a busy window starting ``x`` before the request
    (``x = None``: union bound); ``None`` when a job can miss (or the cap is hit)."""
    shift = max(0, x + delta) if (i.role is Role.NEW and x is not None) else 0
    worst = 0
    w = 0
    k = 1
    while True:
        rel = shift + (k - 1) * i.period_ns
        w_k = _fixpoint(w, k * i.cost_ns, hp, x, delta, rel + i.deadline_ns, budget)
        if w_k is None:
            return None
        worst = max(worst, w_k - rel)
        next_rel = rel + i.period_ns
        if w_k <= next_rel:
            return worst  # the busy window ends before the next job of i
        if i.role is Role.OLD and x is not None and k * i.period_ns >= x:
            return worst  # no further old job of i is released before the request
        k += 1
        if k > MAX_JOBS:
            return None
        w = w_k


def _candidates(i: ChangeTask, hp: Sequence[ChangeTask], horizon: int) -> list[int]:
    """The request offsets ``x`` in ``[1, horizon]`` at which the bound can be largest:
    ``m T_j + 1`` for the old higher-priority tasks (and an old ``i``)."""
    olds = [j for j in hp if j.role is Role.OLD]
    if i.role is Role.OLD:
        olds.append(i)
    xs = {1}
    for j in olds:
        xs.update(range(j.period_ns + 1, horizon + 1, j.period_ns))
    return sorted(x for x in xs if x <= horizon)


def _busy(tasks: Sequence[ChangeTask], limit: int, budget: _Budget) -> int | None:
    """Synchronous busy period of ``tasks`` (all released together, periodically)."""
    demand_once = sum(t.cost_ns for t in tasks)
    return _fixpoint(demand_once, 0, tasks, None, 0, limit, budget) if tasks else 0


def _task(i: ChangeTask, tasks: Sequence[ChangeTask], delta: int, busy_old: int | None,
          budget: _Budget) -> tuple[int | None, int | None]:
    hp = _hp(tasks, i)
    if busy_old is None:  # no finite old busy period: the union bound only
        return _window(i, hp, None, delta, budget), None
    worst = 0
    at: int | None = None
    # steady states: the new mode (x <= -delta) and the old mode (x past every window)
    if i.role is not Role.OLD:
        r = _window(i, hp, -delta, delta, budget)
        if r is None:
            return None, -delta
        worst = r
    if i.role is not Role.NEW:
        r = _window(i, hp, busy_old + 1 + delta, delta, budget)
        if r is None:
            return None, busy_old + 1 + delta
        worst = max(worst, r)
    for x in _candidates(i, hp, busy_old):
        if i.role is Role.NEW:
            # the job of i is released at s + x + delta: the higher-priority work must
            # keep the processor busy until then, or s is not the busy period's start
            hp_busy = _fixpoint(1, 0, hp, x, delta, x + delta, budget)
            if hp_busy is not None and hp_busy < x + delta:
                continue
        r = _window(i, hp, x, delta, budget)
        if r is None:
            return None, x
        if r > worst:
            worst, at = r, x
    return worst, at


def transient(tasks: Sequence[ChangeTask], delta_ns: int, max_steps: int = MAX_STEPS
              ) -> Transient:
    """Worst responses of every task of one processor around a change with new tasks
    released ``delta_ns`` after the request (see the module docstring)."""
    budget = _Budget(max_steps)
    olds = [t for t in tasks if t.role is not Role.NEW]
    limit = 64 * max((t.period_ns for t in tasks), default=1) * max(1, len(tasks))
    busy_old = _busy(olds, limit, budget)
    rows = []
    for i in tasks:
        r, at = _task(i, tasks, delta_ns, busy_old, budget)
        rows.append((i, r, at))
    if budget.left >= 0:
        return Transient(delta_ns, tuple(TaskTransient(i, r, at) for i, r, at in rows), True)
    # work cap: the union bound (x-free) for every task
    fallback = _Budget(max_steps)
    return Transient(delta_ns, tuple(
        TaskTransient(i, _window(i, _hp(tasks, i), None, delta_ns, fallback), None)
        for i in tasks), False)


def minimal_offset(tasks: Sequence[ChangeTask], max_steps: int = MAX_STEPS
                   ) -> tuple[Transient, bool]:
    """The transient at the smallest safe offset ``delta`` (bisection), and whether one
    exists; when none does, the transient at the largest offset tried (whose misses
    are the ones no offset removes)."""
    if not any(t.role is Role.NEW for t in tasks):
        return (t0 := transient(tasks, 0, max_steps)), t0.feasible
    first = transient(tasks, 0, max_steps)
    if first.feasible:
        return first, True
    olds = [t for t in tasks if t.role is not Role.NEW]
    limit = 64 * max((t.period_ns for t in tasks), default=1) * max(1, len(tasks))
    hi = _busy(olds, limit, _Budget(max_steps))
    hi = limit if hi is None else hi + 1
    top = transient(tasks, hi, max_steps)
    if not top.feasible:
        return top, False
    lo = 0  # infeasible at lo, feasible at hi
    best = top
    while hi - lo > 1:
        mid = (lo + hi) // 2
        t = transient(tasks, mid, max_steps)
        if t.feasible:
            hi, best = mid, t
        else:
            lo = mid
    return best, True


# --------------------------------------------------------------------------- EDF

def _edf_demand(tasks: Sequence[ChangeTask], x: int | None, delta: int, length: int) -> int:
    """Upper bound on the work of the jobs released in ``[t1, t1 + length)`` with their
    deadlines in it, ``x = Y - t1`` (``None``: a steady state, every task periodic)."""
    total = 0
    for j in tasks:
        span = length - j.deadline_ns  # a release r must satisfy r - t1 <= span
        if span < 0:
            continue
        if x is None or j.role is Role.UNCHANGED:
            n = span // j.period_ns + 1
        elif j.role is Role.OLD:
            a = min(x - 1, span)  # released before Y
            n = a // j.period_ns + 1 if a >= 0 else 0
        else:
            b = span - max(0, x + delta)  # released from Y + delta
            n = b // j.period_ns + 1 if b >= 0 else 0
        total += n * j.cost_ns
    return total


def _edf_points(tasks: Sequence[ChangeTask], x: int | None, delta: int, limit: int
                ) -> list[int]:
    """The window lengths at which the demand bound steps up (up to ``limit``)."""
    pts: set[int] = set()
    for j in tasks:
        first = j.deadline_ns
        if x is not None and j.role is Role.NEW:
            first += max(0, x + delta)
        if x is not None and j.role is Role.OLD and x < 1:
            continue
        pts.update(range(first, limit + 1, j.period_ns))
    return sorted(pts)


@dataclass(frozen=True, slots=True)
class EdfTransient:
    """The EDF transient at one offset: ``feasible`` (``None``: not decided within the
    work cap), the first window found whose demand exceeds its length."""

    delta_ns: int
    feasible: bool | None
    window_ns: int | None = None
    request_offset_ns: int | None = None
    demand_ns: int | None = None
    tasks: tuple[ChangeTask, ...] = ()

    @property
    def latency_ns(self) -> int | None:
        """Old jobs finish by their deadlines: ``max(delta, max D_old - 1)``."""
        if not self.feasible:
            return None
        return max([self.delta_ns] + [t.deadline_ns - 1 for t in self.tasks
                                       if t.role is Role.OLD])


def edf_transient(tasks: Sequence[ChangeTask], delta_ns: int, max_steps: int = MAX_STEPS
                  ) -> EdfTransient:
    """Processor-demand test of the transient under preemptive EDF (a job set is
    EDF-feasible iff no window's demand exceeds its length: Baruah, Rosier & Howell
    1990), with the demand of a window bounded per role as in :func:`_edf_demand`, for
    every position ``x`` of the request: the steady states, and the points ``m T_j + 1``
    of the old tasks (the bound is constant in between except for the new tasks' part,
    which falls as ``x`` grows). Window lengths up to ``L* = sum C / (1 - max(U_old,
    U_new))``, past which no window can be overloaded."""
    olds = [t for t in tasks if t.role is not Role.NEW]
    news = [t for t in tasks if t.role is not Role.OLD]
    from fractions import Fraction

    u = max(sum((Fraction(t.cost_ns, t.period_ns) for t in s), Fraction(0))
            for s in (olds, news))
    if u >= 1:
        return EdfTransient(delta_ns, None if u == 1 else False, tasks=tuple(tasks))
    total = sum(t.cost_ns for t in tasks)
    limit = int(Fraction(total) / (1 - u)) + max(t.deadline_ns for t in tasks) + 1
    steps = 0
    xs: list[int | None] = [None, -delta_ns]
    cand = {1}
    for j in olds:
        if j.role is Role.OLD:
            cand.update(range(j.period_ns + 1, limit + 1, j.period_ns))
    xs += sorted(cand)
    for x in xs:
        for length in _edf_points(tasks if x is not None else olds, x, delta_ns, limit):
            steps += 1
            if steps > max_steps:
                return EdfTransient(delta_ns, None, tasks=tuple(tasks))
            d = _edf_demand(tasks if x is not None else olds, x, delta_ns, length)
            if d > length:
                return EdfTransient(delta_ns, False, length, x, d, tuple(tasks))
    return EdfTransient(delta_ns, True, tasks=tuple(tasks))


def edf_minimal_offset(tasks: Sequence[ChangeTask], max_steps: int = MAX_STEPS
                       ) -> EdfTransient:
    """The EDF transient at the smallest offset it proves (bisection; the demand bound
    only falls as the offset grows); at the largest offset tried when none is proven."""
    first = edf_transient(tasks, 0, max_steps)
    if first.feasible or first.feasible is None or not any(
            t.role is Role.NEW for t in tasks):
        return first
    from fractions import Fraction

    u = max(sum((Fraction(t.cost_ns, t.period_ns) for t in tasks if t.role is not r),
                Fraction(0)) for r in (Role.NEW, Role.OLD))
    # past this offset no checked window holds a new job: only the steady states remain
    hi = int(Fraction(sum(t.cost_ns for t in tasks)) / (1 - u)) + \
        max(t.deadline_ns for t in tasks) + 2
    top = edf_transient(tasks, hi, max_steps)
    if not top.feasible:
        return top
    lo, best = 0, top
    while hi - lo > 1:
        mid = (lo + hi) // 2
        t = edf_transient(tasks, mid, max_steps)
        if t.feasible is None:
            return t
        if t.feasible:
            hi, best = mid, t
        else:
            lo = mid
    return best
