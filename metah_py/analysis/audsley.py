"""Optimal fixed-priority assignment (Audsley 1991; Audsley 2001).

Audsley, "Optimal priority assignment and feasibility of static priority tasks with
arbitrary start times" (1991, University of York YCS 164) and "On priority assignment in
fixed priority scheduling", Information Processing Letters 79 (2001): assign priorities
from the lowest level up; at each level pick any unassigned task that is schedulable with
all other unassigned tasks above it.  Because the exact response-time test (including the
arbitrary-deadline busy-period form, Lehoczky 1990) depends only on the *set* of
higher-priority tasks, not on their relative order, the algorithm is optimal: if it fails
at some level, no fixed-priority order schedules the set (such tests are called
OPA-compatible; see Davis, Cucu-Grosjean, Bertogna & Burns 2016, "A review of priority
assignment in real-time systems", J. Systems Architecture 65).

Tie rule: at each level the candidates are tried from the lowest priority of the task
set's own order upward (deadline monotonic for RM/DM/EDF sets, the explicit priorities for
FIXED_PRIORITY), so when that order works the result is usually that order.
"""

from __future__ import annotations

from dataclasses import dataclass

from metah_py.analysis._kernel import Demand
from metah_py.analysis.blocking import blocking_from
from metah_py.analysis.rta import level_schedulable
from metah_py.analysis.taskset import Policy, TaskSet, priority_order

__all__ = ["PriorityAssignment", "audsley"]


@dataclass(frozen=True, slots=True)
class PriorityAssignment:
    """Result of Audsley's algorithm."""

    feasible: bool
    order: tuple[int, ...] | None
    """Task indices, highest priority first, when feasible."""
    names: tuple[str, ...] | None
    """Task names in that order."""
    assigned_from_bottom: tuple[str, ...]
    """Tasks that received the lowest levels before a failure (lowest first)."""
    unassignable: tuple[str, ...]
    """When infeasible: the unassigned tasks, none of which can take the next level."""


def audsley(ts: TaskSet) -> PriorityAssignment:
    """Find a feasible fixed-priority order with the exact test, or prove none exists."""
    base = ts.order if ts.policy.is_fixed_priority else priority_order(ts.tasks,
                                                                      Policy.DEADLINE_MONOTONIC)
    remaining = list(base)  # highest first
    bottom: list[int] = []  # lowest first
    tasks = ts.tasks
    while remaining:
        chosen = -1
        for cand in reversed(remaining):
            others = [j for j in remaining if j != cand]
            demand = Demand([(tasks[j].period_ns, tasks[j].cost_ns) for j in others],
                            [tasks[j].jitter_ns for j in others])
            t = tasks[cand]
            b = blocking_from(ts, remaining, bottom).blocking_ns if ts.resources else 0
            ok, _ = level_schedulable(t.cost_ns, t.period_ns, t.deadline_ns, demand,
                                      len(others), jitter=t.jitter_ns, blocking=b)
            if ok:
                chosen = cand
                break
        if chosen < 0:
            return PriorityAssignment(False, None, None, tuple(tasks[i].name for i in bottom),
                                      tuple(tasks[i].name for i in remaining))
        remaining.remove(chosen)
        bottom.append(chosen)
    order = tuple(reversed(bottom))
    return PriorityAssignment(True, order, tuple(tasks[i].name for i in order),
                              tuple(tasks[i].name for i in bottom), ())
