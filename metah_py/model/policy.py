"""The scheduling policy of a processor: one enum for the language, the model and every
analysis.

The values are the ``.mh`` spellings (``scheduling => rate_monotonic;``) and the JSON
``"policy"`` strings. What a policy *means* to the analyses (feasibility, response times,
scaling, sensitivity, explanation, simulation dispatch) lives in one table,
:data:`metah_py.analysis.schedulers.SCHEDULERS`; this module holds only what the model
and its validation need to know (names, whether priorities are fixed).
"""

from __future__ import annotations

from collections.abc import Sequence
from enum import StrEnum

__all__ = ["LockProtocol", "Policy", "Scheduling", "priority_keys"]


class Policy(StrEnum):
    """Scheduling policy of one processor (all preemptive; ``metah analyze --preemption
    nodes`` analyses the limited-preemptive variant of each)."""

    RATE_MONOTONIC = "rate_monotonic"
    """Fixed priority, shorter period first (Liu & Layland 1973)."""
    DEADLINE_MONOTONIC = "deadline_monotonic"
    """Fixed priority, shorter relative deadline first (Leung & Whitehead 1982)."""
    FIXED_PRIORITY = "fixed_priority"
    """Fixed priority from each task's explicit ``priority`` (larger = higher)."""
    EDF = "edf"
    """Earliest absolute deadline first (Liu & Layland 1973)."""

    @property
    def is_fixed_priority(self) -> bool:
        """True for the policies that give every task one fixed priority."""
        return self is not Policy.EDF

    @property
    def short(self) -> str:
        """Two- or three-letter abbreviation (``rm``, ``dm``, ``fp``, ``edf``)."""
        return _SHORT[self]

    @property
    def label(self) -> str:
        """Name in prose: ``rate monotonic`` ... ``earliest deadline first``."""
        return _LABEL[self]

    @property
    def rule(self) -> str:
        """Who runs first, in prose (for messages)."""
        return _RULE[self]


_SHORT = {Policy.RATE_MONOTONIC: "rm", Policy.DEADLINE_MONOTONIC: "dm",
          Policy.FIXED_PRIORITY: "fp", Policy.EDF: "edf"}
_LABEL = {Policy.RATE_MONOTONIC: "rate monotonic",
          Policy.DEADLINE_MONOTONIC: "deadline monotonic",
          Policy.FIXED_PRIORITY: "fixed priority",
          Policy.EDF: "earliest deadline first"}
_RULE = {Policy.RATE_MONOTONIC: "the shorter period runs first",
         Policy.DEADLINE_MONOTONIC: "the shorter deadline runs first",
         Policy.FIXED_PRIORITY: "the larger priority runs first",
         Policy.EDF: "the earliest absolute deadline runs first"}

class LockProtocol(StrEnum):
    """How a processor grants the shared data its processes access (``protocol => ...;``,
    ``docs/language.md``). Under EDF both ceiling protocols mean Baker's stack resource
    policy (SRP, 1991) with preemption levels by relative deadline."""

    PRIORITY_CEILING = "priority_ceiling"
    """Sha, Rajkumar & Lehoczky 1990: a job may lock only above the system ceiling; at
    most one lower-priority critical section blocks a job."""
    IMMEDIATE_CEILING = "immediate_ceiling"
    """A job runs at the resource's ceiling while it holds it (ICPP, "highest locker");
    same worst-case blocking as the priority ceiling protocol."""
    NONE = "none"
    """Plain locks: a medium-priority job can preempt the holder while a high-priority job
    waits (unbounded priority inversion); rejected for data shared on one processor."""


def priority_keys(policy: Policy, periods_ns: Sequence[int], deadlines_ns: Sequence[int],
                  priorities: Sequence[int | None]) -> list[tuple[int, int, int]]:
    """Sort key of each declared task under ``policy`` (smaller runs first): sorting the
    indices by them gives the priority order, highest first.

    Rate monotonic (Liu & Layland 1973): shorter period, then shorter deadline; deadline
    monotonic (Leung & Whitehead 1982) and EDF's tie order: shorter deadline, then shorter
    period; explicit priorities: larger ``priority`` first. Every key ends in declaration
    order, so the order is total and stable. The one definition of the order (the
    analyses' ``priority_order`` and the validation of immediate connections use it); one
    list comprehension per call, no function call per task.
    """
    if policy is Policy.RATE_MONOTONIC:
        return [(p, d, i) for i, (p, d) in enumerate(zip(periods_ns, deadlines_ns,
                                                          strict=True))]
    if policy is Policy.FIXED_PRIORITY:
        return [(-(q or 0), i, 0) for i, q in enumerate(priorities)]
    return [(d, p, i) for i, (p, d) in enumerate(zip(periods_ns, deadlines_ns, strict=True))]


Scheduling = Policy
"""The model's former name of :class:`Policy` (kept so that existing code keeps working)."""
