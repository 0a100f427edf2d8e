"""Unschedulability cores: the refutations the exact analysis gives the search.

A core says: *whenever* the tasks ``S`` (and the victim, for fixed priorities) are on the
processor with periods at most ``corner``, costs at least those of the refuted proposal
and (fixed priorities) ``S`` above the victim, the processor is infeasible. It is
proved by running the exact test **at the corner** (the largest periods, smallest costs
and fewest tasks the statement covers); the analyses are monotone in exactly these
directions, so the corner's miss implies a miss everywhere the statement applies:

* fixed priority: the worst-case response of a task does not decrease when a
  higher-priority task is added, gets a shorter period or a larger cost, or when its own
  period or deadline shrinks (Baruah & Burns 2006, "Sustainable scheduling analysis":
  response-time analysis is sustainable in execution times, periods and deadlines);
* EDF: the demand bound ``dbf(t)`` grows with costs and shrinks with periods and
  deadlines (Baruah, Rosier & Howell 1990), and with more tasks;
* any fixed-priority order (Audsley's OPA fails): a set that no order schedules cannot be
  scheduled with more tasks or more interference (every order of the larger set induces
  an order of the smaller one, which already fails).

This is the "unschedulability core" idea of Zhao & Zeng (2017, "An efficient
unschedulability core guided optimization for fixed-priority systems"): cores are
minimised by deletion (a task leaves ``S`` if the miss persists without it) and
maximised by raising each period as far as the miss persists (binary search), so one
refutation excludes a whole box of assignments.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from metah_py.analysis._kernel import Demand
from metah_py.analysis.audsley import audsley
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.rta import level_schedulable
from metah_py.analysis.taskset import Policy, Task, TaskSet

__all__ = ["Core", "edf_core", "fp_core", "opa_core"]

Raise = Callable[[str, int, Callable[[int], bool]], int]
"""``raise_(task, period, still_misses)``: the largest period of ``task`` in its domain,
at least ``period``, for which ``still_misses`` holds (monotone: holds on a prefix)."""


@dataclass(frozen=True, slots=True)
class Core:
    """A proved refutation: ``kind`` is ``fp`` (``victim`` misses below ``hp``), ``edf``
    or ``opa`` (no fixed-priority order schedules ``tasks``)."""

    kind: str
    victim: str | None
    tasks: tuple[str, ...]
    """The other tasks of the core (``hp`` for ``fp``), in the task set's order."""
    corner: dict[str, int]
    """Largest period of every task of the core (victim included) the core covers."""
    costs: dict[str, int]
    """Smallest cost of every task of the core."""


def _probe(test: Callable[[list[Task], dict[str, int]], bool], keep: list[Task],
           period: dict[str, int], name: str) -> Callable[[int], bool]:
    """``test`` with the period of ``name`` replaced."""
    def probe(p: int) -> bool:
        return test(keep, {**period, name: p})
    return probe


def fp_core(ts: TaskSet, victim: int, order: Sequence[int], implicit: set[str],
            raise_: Raise) -> Core:
    """Core of a fixed-priority miss of task ``victim`` under ``order`` (highest first).

    ``implicit`` names the tasks whose deadline is their period (they move together)."""
    tasks = ts.tasks
    v = tasks[victim]
    rank = list(order).index(victim)
    hp = [tasks[j] for j in order[:rank]]
    period = {t.name: t.period_ns for t in (*hp, v)}

    def misses(members: list[Task], periods: dict[str, int]) -> bool:
        demand = Demand([(periods[t.name], t.cost_ns) for t in members])
        vp = periods[v.name]
        vd = vp if v.name in implicit else v.deadline_ns
        ok, _ = level_schedulable(v.cost_ns, vp, vd, demand, len(members))
        return not ok

    assert misses(hp, period), "fp_core of a task that meets its deadline"
    keep = list(hp)
    for t in sorted(hp, key=lambda x: (x.cost_ns * 10**9) // x.period_ns):
        trial = [x for x in keep if x is not t]
        if misses(trial, period):
            keep = trial
    for t in [v, *keep]:
        period[t.name] = raise_(t.name, period[t.name], _probe(misses, keep, period, t.name))
    assert misses(keep, period), "core not proved at its corner"
    names = {t.name for t in keep}
    return Core("fp", v.name, tuple(t.name for t in tasks if t.name in names),
                {n: period[n] for n in (*names, v.name)},
                {t.name: t.cost_ns for t in (*keep, v)})


def _subset(ts: TaskSet, members: list[Task], periods: dict[str, int], implicit: set[str],
            policy: Policy) -> TaskSet:
    out = []
    for t in members:
        p = periods[t.name]
        d = p if t.name in implicit else t.deadline_ns
        out.append(Task(t.name, p, d, t.wcet_ns, t.overhead_ns, t.bcet_ns, t.offset_ns,
                        t.priority if t.priority is not None else 0, t.jitter_ns))
    return TaskSet(tuple(out), policy)


def _box_core(ts: TaskSet, kind: str, implicit: set[str], raise_: Raise,
              infeasible: Callable[[TaskSet], bool], policy: Policy) -> Core:
    tasks = list(ts.tasks)
    period = {t.name: t.period_ns for t in tasks}

    def bad(members: list[Task], periods: dict[str, int]) -> bool:
        return bool(members) and infeasible(_subset(ts, members, periods, implicit, policy))

    assert bad(tasks, period), f"{kind}_core of a feasible set"
    keep = list(tasks)
    for t in sorted(tasks, key=lambda x: (x.cost_ns * 10**9) // x.period_ns):
        trial = [x for x in keep if x is not t]
        if bad(trial, period):
            keep = trial
    for t in keep:
        period[t.name] = raise_(t.name, period[t.name], _probe(bad, keep, period, t.name))
    assert bad(keep, period), "core not proved at its corner"
    names = {t.name for t in keep}
    return Core(kind, None, tuple(t.name for t in tasks if t.name in names),
                {n: period[n] for n in names}, {t.name: t.cost_ns for t in keep})


def edf_core(ts: TaskSet, implicit: set[str], raise_: Raise) -> Core:
    """Core of an EDF-infeasible set: a minimal subset whose demand exceeds the supply."""
    return _box_core(ts, "edf", implicit, raise_,
                     lambda s: not edf_demand_test(s).feasible, Policy.EDF)


def opa_core(ts: TaskSet, implicit: set[str], raise_: Raise) -> Core | None:
    """Core of a set that no fixed-priority order schedules (``None`` if one does)."""
    if audsley(ts).feasible:
        return None
    return _box_core(ts, "opa", implicit, raise_, lambda s: not audsley(s).feasible,
                     Policy.FIXED_PRIORITY)
