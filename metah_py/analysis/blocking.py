"""Blocking on shared resources: the term ``B_i`` each analysis adds, per protocol.

A :class:`~metah_py.analysis.taskset.Resource` (the model's ``shared data``) lists the
tasks that lock it and each one's worst-case critical section (one per job, at most
its wcet). The processor's protocol decides who may wait for whom:

* **Fixed priority, priority ceiling protocol** (Sha, Rajkumar & Lehoczky 1990, "Priority
  inheritance protocols: an approach to real-time synchronization", IEEE ToC 39(9)) and
  **immediate ceiling protocol** (ICPP, "highest locker"): the ceiling of a resource is
  the highest priority of the tasks that lock it. A job of task ``i`` is blocked at most
  once per busy period, for at most one critical section of a lower-priority task ``j``
  on a resource whose ceiling is at least the priority of ``i``::

      B_i = max { cs_{j,r} : j in lp(i), ceil(r) >= prio(i) }

  (direct blocking, push-through/ceiling blocking and, for ICPP, the raised priority
  of the holder, all in one term; Buttazzo, "Hard real-time computing systems", 7.7).
* **EDF, stack resource policy** (Baker 1991, "Stack-based scheduling of realtime
  processes", Real-Time Systems 3(1)): preemption levels by relative deadline (shorter
  = higher); the ceiling of a resource is the highest level of its users. A job can be
  blocked only by a job with a *later* relative deadline holding a resource that some
  job with a deadline at most ``t`` uses. The processor-demand test becomes
  ``dbf(t) + B(t) <= t`` at every absolute deadline ``t`` (with the fully preemptive
  test for ``t >= D_max``, where ``B(t) = 0``)::

      B(t) = max { cs_{j,r} : D_j > t, some k != j locks r with D_k <= t }

  (Baker 1991; the demand form is Spuri 1996 and Baruah 2006, "Resource sharing in
  EDF-scheduled systems: a closer look", RTSS).

Non-preemptive regions (``preemptible => false``, :mod:`.limited`) block in the same way
(the longest lower-priority region); a job is blocked by one of the two at most, so the
analyses take the larger term.

The critical instant places the blocking critical section just before the synchronous
release, which is a legal scenario (the lower-priority job started it an instant
earlier): the term is charged in full, as in continuous time.
"""

from __future__ import annotations

from collections.abc import Collection, Iterable, Sequence
from dataclasses import dataclass

from metah_py.analysis.taskset import TaskSet

__all__ = ["Blocking", "EdfBlocker", "blocking_from", "edf_blocking_at", "fp_blocking",
           "fp_blocking_ns", "srp_blockers", "srp_blocking"]


@dataclass(frozen=True, slots=True)
class Blocking:
    """One task's blocking term and what causes it."""

    blocking_ns: int
    resource: str | None = None
    """The shared resource of the blocking critical section (``None``: no blocking, or
    a non-preemptive region when :attr:`blocker` is set)."""
    blocker: str | None = None
    """The lower-priority (later-deadline) task that blocks."""


NONE = Blocking(0)


@dataclass(frozen=True, slots=True)
class EdfBlocker:
    """A critical section (or non-preemptive region) that can block EDF jobs with an
    absolute deadline ``t`` in ``[reach_ns, deadline_ns)``."""

    deadline_ns: int
    """The relative deadline of the blocking task."""
    reach_ns: int
    """The shortest relative deadline of a task it can block."""
    length_ns: int
    blocker: str
    resource: str | None


def _users(ts: TaskSet) -> list[tuple[str, list[tuple[int, int]]]]:
    """Per resource with two users or more: ``(name, [(task index, cs)])``, ``cs``
    clipped to the task's wcet."""
    index = {t.name: i for i, t in enumerate(ts.tasks)}
    out = []
    for r in ts.resources:
        users = [(index[n], min(cs, ts.tasks[index[n]].wcet_ns)) for n, cs in r.accesses]
        if sum(1 for _, cs in users if cs > 0) >= 2:
            out.append((r.name, users))
    return out


def blocking_from(ts: TaskSet, hep: Collection[int], lower: Iterable[int]) -> Blocking:
    """Fixed priority: the blocking of a task whose higher-or-equal-priority tasks are
    ``hep`` (task indices, the task itself included) by the tasks ``lower`` (PCP/ICPP).
    It depends on the two sets only, not on the order inside them (so Audsley's
    algorithm may use it)."""
    low = set(lower)
    best = NONE
    for name, users in _users(ts):
        if not any(i in hep for i, _ in users):
            continue  # ceiling below the task: cannot block it
        for i, cs in users:
            if i in low and cs > best.blocking_ns:
                best = Blocking(cs, name, ts.tasks[i].name)
    return best


def fp_blocking(ts: TaskSet, order: Sequence[int] | None = None) -> tuple[Blocking, ...]:
    """Per priority rank (``order``, highest first; default ``ts.order``) the blocking
    term of the task at that rank (PCP/ICPP, module docstring)."""
    order = ts.order if order is None else tuple(order)
    n = len(order)
    out = [NONE] * n
    if not ts.resources:
        return tuple(out)
    rank = {idx: r for r, idx in enumerate(order)}
    for name, users in _users(ts):
        ceiling = min(rank[i] for i, _ in users)
        for i, cs in users:
            for r in range(ceiling, rank[i]):  # the ranks it can block
                if cs > out[r].blocking_ns:
                    out[r] = Blocking(cs, name, ts.tasks[i].name)
    return tuple(out)


def fp_blocking_ns(ts: TaskSet, order: Sequence[int] | None = None) -> list[int]:
    """:func:`fp_blocking` as plain numbers (all 0 without resources)."""
    if not ts.resources:
        return [0] * len(ts.tasks)
    return [b.blocking_ns for b in fp_blocking(ts, order)]


def srp_blockers(ts: TaskSet) -> list[EdfBlocker]:
    """Every critical section that can block under SRP (module docstring)."""
    out = []
    for name, users in _users(ts):
        for i, cs in users:
            d = ts.tasks[i].deadline_ns
            higher = [ts.tasks[k].deadline_ns for k, _ in users
                      if k != i and ts.tasks[k].deadline_ns < d]
            if cs > 0 and higher:
                out.append(EdfBlocker(d, min(higher), cs, ts.tasks[i].name, name))
    return out


def edf_blocking_at(blockers: Sequence[EdfBlocker], t: int) -> Blocking:
    """``B(t)``: the longest blocker with ``reach <= t < deadline``."""
    best = NONE
    for b in blockers:
        if b.reach_ns <= t < b.deadline_ns and b.length_ns > best.blocking_ns:
            best = Blocking(b.length_ns, b.resource, b.blocker)
    return best


def srp_blocking(ts: TaskSet) -> tuple[Blocking, ...]:
    """Per task (declaration order) ``B(D_i)``: the SRP blocking its first job can
    suffer after a synchronous release."""
    blockers = srp_blockers(ts)
    return tuple(edf_blocking_at(blockers, t.deadline_ns) for t in ts.tasks)
