"""The neutral task model that every analysis in this package consumes.

A :class:`TaskSet` is the set of periodic (or sporadic, with ``period_ns`` the minimum
inter-arrival time) tasks that share one processor in one mode, plus the scheduling
:class:`Policy`.  The wiring layer builds one task set per processor and mode from the
``.mh`` model; nothing here knows about that model.

Conventions (see ``docs/analysis-core.md``):

* :class:`Policy` is the model's own enum (:mod:`metah_py.model.policy`): one concept,
  one type, from the ``.mh`` text to the reports.
* All times are ``int`` nanoseconds.  Derived quantities are ``int`` or
  :class:`fractions.Fraction`; floats never appear inside an analysis.
* The processor time a job needs is its **cost** ``wcet_ns + overhead_ns``.  The overhead
  (context switches, dispatch, data transfer) is computed by the caller and is *fixed*:
  breakdown scaling and sensitivity change ``wcet_ns`` only.
* **Priorities: a larger number means a higher priority** (as in POSIX ``SCHED_FIFO`` and
  AADL's ``Priority`` property).  Equal explicit priorities are broken by declaration
  order: the task declared first gets the higher priority.
* Rate monotonic (Liu & Layland 1973): shorter period = higher priority; equal periods ->
  shorter deadline first, then declaration order.
* Deadline monotonic (Leung & Whitehead 1982): shorter relative deadline = higher priority;
  equal deadlines -> shorter period first, then declaration order.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field
from fractions import Fraction
from functools import lru_cache
from math import gcd

from metah_py.model.policy import Policy, priority_keys

__all__ = ["Policy", "Resource", "Task", "TaskSet", "exact_ratio_sum", "hyperperiod",
           "priority_order"]


@dataclass(frozen=True, slots=True)
class Task:
    """One periodic task.

    ``period_ns`` is the period (or minimum inter-arrival time), ``deadline_ns`` the relative
    deadline (may be shorter than, equal to or longer than the period), ``wcet_ns`` the
    worst-case execution time of the task's own code, ``overhead_ns`` the fixed per-job
    overhead charged by the caller (so a job needs ``cost_ns = wcet_ns + overhead_ns``),
    ``bcet_ns`` an optional best-case execution time (used by the simulator on request),
    ``offset_ns`` the arrival time of the first job, ``priority`` the explicit priority
    for :attr:`Policy.FIXED_PRIORITY` (larger = higher) and ``jitter_ns`` the release
    jitter: job ``k`` *arrives* at ``offset + k T`` and is *released* (becomes ready)
    anywhere in ``[arrival, arrival + jitter]``, jobs of one task in arrival order.  The
    deadline and the response time are measured from the arrival, so a response includes
    the job's own release delay (Tindell, Burns & Wellings 1994).
    """

    name: str
    period_ns: int
    deadline_ns: int
    wcet_ns: int
    overhead_ns: int = 0
    bcet_ns: int | None = None
    offset_ns: int = 0
    priority: int | None = None
    jitter_ns: int = 0

    def __post_init__(self) -> None:
        for label, value in (
            ("period_ns", self.period_ns),
            ("deadline_ns", self.deadline_ns),
            ("wcet_ns", self.wcet_ns),
            ("overhead_ns", self.overhead_ns),
            ("offset_ns", self.offset_ns),
            ("jitter_ns", self.jitter_ns),
        ):
            if not isinstance(value, int) or isinstance(value, bool):
                raise TypeError(f"{self.name}: {label} must be an int (ns), got {value!r}")
        if self.period_ns <= 0:
            raise ValueError(f"{self.name}: period_ns must be > 0")
        if self.deadline_ns <= 0:
            raise ValueError(f"{self.name}: deadline_ns must be > 0")
        if self.wcet_ns < 0 or self.overhead_ns < 0 or self.offset_ns < 0 or self.jitter_ns < 0:
            raise ValueError(f"{self.name}: wcet_ns, overhead_ns, offset_ns, jitter_ns "
                             f"must be >= 0")
        if self.bcet_ns is not None and not 0 <= self.bcet_ns <= self.wcet_ns:
            raise ValueError(f"{self.name}: bcet_ns must be in [0, wcet_ns]")

    @property
    def cost_ns(self) -> int:
        """Processor time per job: ``wcet_ns + overhead_ns``."""
        return self.wcet_ns + self.overhead_ns

    @property
    def utilization(self) -> Fraction:
        """``cost_ns / period_ns`` as an exact fraction."""
        return Fraction(self.cost_ns, self.period_ns)

    def with_wcet(self, wcet_ns: int) -> Task:
        """A copy with another ``wcet_ns`` (``bcet_ns`` clipped to stay <= wcet)."""
        bcet = None if self.bcet_ns is None else min(self.bcet_ns, wcet_ns)
        return Task(
            self.name,
            self.period_ns,
            self.deadline_ns,
            wcet_ns,
            self.overhead_ns,
            bcet,
            self.offset_ns,
            self.priority,
            self.jitter_ns,
        )


def exact_ratio_sum(pairs: list[tuple[int, int]]) -> Fraction:
    """``sum a/b`` over ``(a, b)`` pairs, exactly, with one normalisation at the end.

    Summing ``Fraction`` objects one by one re-normalises (a gcd of ever larger numbers)
    at every step; this builds the common denominator ``lcm(b)`` once instead. The sum of
    the same pairs is remembered (a pure function of them): one processor's analysis asks
    for its utilization several times, and with thousands of disharmonic periods the
    denominator has thousands of digits (5,000 processes: 22,000 bits, 0.16 s a sum).
    """
    return _ratio_sum(tuple(pairs))


@lru_cache(maxsize=64)
def _ratio_sum(pairs: tuple[tuple[int, int], ...]) -> Fraction:
    num, den = _tree_sum([(a, b) for a, b in pairs if a])  # a zero term adds nothing
    return Fraction(num, den)


def _tree_sum(pairs: Sequence[tuple[int, int]]) -> tuple[int, int]:
    """``(num, den)`` with ``num / den = sum a/b`` and ``den = lcm(b)``, summed as a
    balanced tree: each lcm and rescaling then involves numbers of similar size, where a
    left-to-right pass rescales an ever longer common denominator once per term
    (5,000 disharmonic periods: a 22,000-bit denominator, 0.2 s per sum -> ~0.01 s)."""
    if len(pairs) <= 16:
        den = 1
        for _, b in pairs:
            den = den * b // gcd(den, b)
        return sum(a * (den // b) for a, b in pairs), den
    mid = len(pairs) // 2
    n1, d1 = _tree_sum(pairs[:mid])
    n2, d2 = _tree_sum(pairs[mid:])
    g = gcd(d1, d2)
    return n1 * (d2 // g) + n2 * (d1 // g), d1 // g * d2


def priority_order(tasks: Sequence[Task], policy: Policy) -> tuple[int, ...]:
    """Indices of ``tasks`` from highest to lowest fixed priority under ``policy``.

    The order is total and stable (see the module docstring for the tie rules).  For
    :attr:`Policy.EDF`, which has no fixed priorities, the deadline-monotonic order is
    returned; it is the order the simulator uses to break ties between equal absolute
    deadlines.
    """
    if policy is Policy.FIXED_PRIORITY:
        missing = [t.name for t in tasks if t.priority is None]
        if missing:
            raise ValueError(f"FIXED_PRIORITY needs an explicit priority on {missing}")
    keys = priority_keys(policy, [t.period_ns for t in tasks], [t.deadline_ns for t in tasks],
                         [t.priority for t in tasks])
    return tuple(sorted(range(len(tasks)), key=keys.__getitem__))


def hyperperiod(tasks: Sequence[Task]) -> int:
    """Least common multiple of the periods (1 for an empty set)."""
    h = 1
    for t in tasks:
        h = h * t.period_ns // gcd(h, t.period_ns)
    return h


@dataclass(frozen=True, slots=True)
class Resource:
    """A shared resource (the model's ``shared data``) and the tasks that lock it: per
    accessing task the worst-case length of its critical section (one per job).

    Locked under the priority ceiling or immediate ceiling protocol (fixed priority) or
    Baker's stack resource policy (EDF); the analyses charge the blocking of
    :mod:`metah_py.analysis.blocking`. A critical section is part of the task's own
    execution: it is used as ``min(critical_ns, wcet_ns)``."""

    name: str
    accesses: tuple[tuple[str, int], ...]
    """``(task name, critical section ns)``."""

    def __post_init__(self) -> None:
        if not isinstance(self.accesses, tuple):
            object.__setattr__(self, "accesses", tuple(self.accesses))
        for task, cs in self.accesses:
            if not isinstance(cs, int) or isinstance(cs, bool) or cs < 0:
                raise ValueError(f"{self.name}: critical section of {task} must be an "
                                 f"int >= 0 (ns)")

    def scaled(self, num: int, shift: int) -> Resource:
        """Every critical section times ``num / 2**shift``, rounded up."""
        return Resource(self.name, tuple((t, -(-cs * num >> shift))
                                         for t, cs in self.accesses))


@dataclass(frozen=True, slots=True)
class TaskSet:
    """The tasks of one processor in one mode and the policy that schedules them.

    Task names must be unique.  ``order`` (highest priority first, indices into ``tasks``)
    is derived from the policy; :meth:`with_order` builds a copy that uses an explicit
    fixed-priority order instead (e.g. one found by Audsley's algorithm).
    """

    tasks: tuple[Task, ...]
    policy: Policy = Policy.RATE_MONOTONIC
    order: tuple[int, ...] = field(default=())
    resources: tuple[Resource, ...] = ()
    """Shared resources (blocking, :mod:`metah_py.analysis.blocking`); every accessing
    task must be in :attr:`tasks`."""

    def __post_init__(self) -> None:
        if not isinstance(self.tasks, tuple):
            object.__setattr__(self, "tasks", tuple(self.tasks))
        if not isinstance(self.resources, tuple):
            object.__setattr__(self, "resources", tuple(self.resources))
        names = [t.name for t in self.tasks]
        if len(set(names)) != len(names):
            raise ValueError("task names must be unique")
        if self.resources:
            known = set(names)
            for r in self.resources:
                users = [n for n, _ in r.accesses]
                if len(set(users)) != len(users) or not known.issuperset(users):
                    raise ValueError(f"resource {r.name}: accesses must name distinct tasks "
                                     f"of the set")
        if not self.order:
            object.__setattr__(self, "order", priority_order(self.tasks, self.policy))
        elif sorted(self.order) != list(range(len(self.tasks))):
            raise ValueError("order must be a permutation of the task indices")

    def with_order(self, order: Sequence[int]) -> TaskSet:
        """Same tasks under an explicit fixed-priority order (highest first)."""
        return TaskSet(self.tasks, Policy.FIXED_PRIORITY if not self.policy.is_fixed_priority
                       else self.policy, tuple(order), self.resources)

    def with_policy(self, policy: Policy) -> TaskSet:
        """Same tasks under another policy (order recomputed)."""
        return TaskSet(self.tasks, policy, (), self.resources)

    def with_tasks(self, tasks: Sequence[Task]) -> TaskSet:
        """Other tasks (same length and names), same policy, order and resources."""
        return TaskSet(tuple(tasks), self.policy, self.order, self.resources)

    def with_resources(self, resources: Sequence[Resource]) -> TaskSet:
        """Same tasks, policy and order, other shared resources."""
        return TaskSet(self.tasks, self.policy, self.order, tuple(resources))

    @property
    def has_blocking(self) -> bool:
        """Some resource is locked by two tasks with critical sections (a task can be
        blocked)."""
        return any(sum(1 for _, cs in r.accesses if cs > 0) >= 2 for r in self.resources)

    @property
    def by_priority(self) -> tuple[Task, ...]:
        """Tasks from highest to lowest priority."""
        return tuple(self.tasks[i] for i in self.order)

    def index(self, name: str) -> int:
        """Declaration index of the task called ``name``."""
        for i, t in enumerate(self.tasks):
            if t.name == name:
                return i
        raise KeyError(name)

    @property
    def utilization(self) -> Fraction:
        """Total utilization ``sum cost/period`` (exact)."""
        return exact_ratio_sum([(t.cost_ns, t.period_ns) for t in self.tasks])

    @property
    def has_jitter(self) -> bool:
        """Some task has a non-zero release jitter."""
        return any(t.jitter_ns for t in self.tasks)

    @property
    def hyperperiod_ns(self) -> int:
        """Least common multiple of the periods."""
        return hyperperiod(self.tasks)
