"""Incremental exact schedulability for the heuristic: re-analyse only what a move changes.

The heuristic (:mod:`metah_py.synth.heuristic`) judges thousands of one-period moves. A
full judgement (determine the model, build every task set, analyse every processor) costs
the same for every move, so a constructive start that compares every possible move at
every step is quadratic in the processes (at 100 free periods it did not finish within 60
million units of work). Two facts make a move cheap instead:

* a period belongs to one process, which sits on one processor per mode: only those task
  sets change;
* under fixed priorities the response of a level depends only on the tasks at and above
  it (Joseph & Pandya 1986; Lehoczky 1990): when a move changes a task set, every level
  above the first rank whose task (or prefix) differs keeps its response, and only the
  levels from there down are recomputed, with the same exact level iteration as
  :func:`~metah_py.analysis.rta.response_times` (:func:`~metah_py.analysis.rta.level_response`).

The task sets are those of the analysis' own wiring (:func:`~metah_py.analysis.system.mode_tasksets`
of one determined model); a move replaces the task's period and, when the deadline is
implicit, its deadline. This is guidance only: whatever the heuristic returns is judged
again by the full oracle, and the search re-proves it by the exact analysis of the
printed model. Work is charged per level computed (:data:`~metah_py.synth.budget.ORACLE_UNITS`
each, as a full judgement charges per process), so it stays counted and deterministic.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from fractions import Fraction

from metah_py.analysis._kernel import Demand
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.rta import ResponseStatus, level_response
from metah_py.analysis.system import mode_tasksets
from metah_py.analysis.taskset import Policy, Task, TaskSet, priority_order
from metah_py.synth.budget import ORACLE_UNITS, Budget
from metah_py.synth.determine import Assignment, determine
from metah_py.synth.problem import Problem

__all__ = ["Levels", "TaskLevels"]

Level = tuple[ResponseStatus, int | None, int]
"""One priority level's ``(status, worst response or None, w0)``."""


def _bad(t: Task, lv: Level) -> bool:
    return lv[1] is None or lv[1] > t.deadline_ns


@dataclass
class TaskLevels:
    """One processor's task set in one mode, with its per-level results (highest first)."""

    mode: str
    cpu: str
    policy: Policy
    tasks: list[Task]
    """Declaration order (as the analysis builds it)."""
    order: tuple[int, ...]
    levels: list[Level]
    """Per rank; for EDF one pseudo-level: the whole set's verdict."""

    @classmethod
    def build(cls, mode: str, cpu: str, ts: TaskSet, budget: Budget) -> TaskLevels:
        tl = cls(mode, cpu, ts.policy, list(ts.tasks), ts.order, [])
        tl.levels = tl._compute(tl.tasks, tl.order, 0, [], budget, stop_at_miss=False)
        return tl

    @property
    def edf(self) -> bool:
        return self.policy is Policy.EDF

    def index(self, name: str) -> int | None:
        for i, t in enumerate(self.tasks):
            if t.name == name:
                return i
        return None

    def rank(self, name: str) -> int:
        i = self.index(name)
        assert i is not None
        return self.order.index(i)

    # --- computing levels -----------------------------------------------------------

    def _compute(self, tasks: list[Task], order: tuple[int, ...], first: int,
                 prev: list[Level], budget: Budget, *, stop_at_miss: bool) -> list[Level]:
        """The levels of ``tasks`` under ``order``: ``prev[:first]`` reused (their prefix
        is unchanged), the rest computed; with ``stop_at_miss`` the list ends at the
        first miss."""
        if self.edf:
            budget.charge(ORACLE_UNITS * max(1, len(tasks)))
            ok = edf_demand_test(TaskSet(tuple(tasks), self.policy, order)).feasible
            return [(ResponseStatus.BOUNDED if ok else ResponseStatus.UNBOUNDED,
                     0 if ok else None, 0)]
        ordered = [tasks[i] for i in order]
        demand = Demand([(t.period_ns, t.cost_ns) for t in ordered],
                        [t.jitter_ns for t in ordered])
        out = list(prev[:first])
        for k in range(first, len(ordered)):
            t = ordered[k]
            start = 0
            if k > 0 and out[k - 1][1] is not None:
                start = out[k - 1][2] + t.cost_ns
            budget.charge(ORACLE_UNITS)
            lv = level_response(t.cost_ns, t.period_ns, demand, k, start, jitter=t.jitter_ns)
            out.append(lv)
            if stop_at_miss and _bad(t, lv):
                break
        return out

    def moved(self, name: str, task: Task) -> tuple[list[Task], tuple[int, ...], int]:
        """The task list and order with ``name`` replaced by ``task``, and the first rank
        whose level may differ."""
        i = self.index(name)
        assert i is not None
        tasks = list(self.tasks)
        tasks[i] = task
        order = self.order if self.policy is Policy.FIXED_PRIORITY \
            else priority_order(tasks, self.policy)
        first = 0
        if not self.edf:
            n = len(order)
            while first < n and order[first] == self.order[first] \
                    and tasks[order[first]] == self.tasks[order[first]]:
                first += 1
        return tasks, order, first

    def trial(self, name: str, task: Task, budget: Budget, *, stop_at_miss: bool
              ) -> tuple[list[Task], tuple[int, ...], list[Level]]:
        tasks, order, first = self.moved(name, task)
        return tasks, order, self._compute(tasks, order, first, self.levels, budget,
                                           stop_at_miss=stop_at_miss)

    def apply(self, tasks: list[Task], order: tuple[int, ...], levels: list[Level]) -> None:
        self.tasks, self.order, self.levels = tasks, order, levels

    # --- reading --------------------------------------------------------------------

    def schedulable(self, levels: list[Level] | None = None,
                    order: tuple[int, ...] | None = None,
                    tasks: list[Task] | None = None) -> bool:
        lv = self.levels if levels is None else levels
        od = self.order if order is None else order
        tk = self.tasks if tasks is None else tasks
        if self.edf:
            return lv[0][1] is not None
        if len(lv) < len(od):
            return False  # stopped at a miss
        return not any(_bad(tk[od[k]], lv[k]) for k in range(len(od)))

    def misses(self) -> list[int]:
        """Ranks that miss (fixed priority only)."""
        return [k for k in range(len(self.levels))
                if _bad(self.tasks[self.order[k]], self.levels[k])]

    def badness(self, rank: int, tasks: list[Task] | None = None,
                order: tuple[int, ...] | None = None,
                levels: list[Level] | None = None) -> Fraction:
        """How far the task at ``rank`` is from meeting its deadline: its lateness when
        its response is bounded (negative: slack), else ten deadlines plus its level's
        utilization times the deadline (so relieving an unbounded level still counts)."""
        tk = self.tasks if tasks is None else tasks
        od = self.order if order is None else order
        lv = self.levels if levels is None else levels
        t = tk[od[rank]]
        worst = lv[rank][1]
        if worst is not None:
            return Fraction(worst - t.deadline_ns)
        u = sum((Fraction(tk[od[j]].cost_ns, tk[od[j]].period_ns) for j in range(rank + 1)),
                Fraction(0))
        return 10 * t.deadline_ns + u * t.deadline_ns

    def level_of(self, name: str, tasks: list[Task], order: tuple[int, ...], budget: Budget
                 ) -> tuple[int, Level]:
        """The rank of ``name`` under ``order`` and its level, computed alone (start 0)."""
        i = next(k for k, t in enumerate(tasks) if t.name == name)
        rank = order.index(i)
        ordered = [tasks[j] for j in order[: rank + 1]]
        demand = Demand([(t.period_ns, t.cost_ns) for t in ordered],
                        [t.jitter_ns for t in ordered])
        t = ordered[-1]
        budget.charge(ORACLE_UNITS)
        return rank, level_response(t.cost_ns, t.period_ns, demand, rank, 0,
                                    jitter=t.jitter_ns)


class Levels:
    """Every task set of one application under one assignment, updated move by move."""

    def __init__(self, prob: Problem, periods: dict[str, int], options: dict[str, str],
                 budget: Budget) -> None:
        self.prob = prob
        self.options = options
        self.periods = dict(periods)
        self.budget = budget
        present = {p: v for p, v in periods.items() if prob.is_present(p, options)}
        sysd = determine(prob.system, prob.app.name, Assignment(present, {}, {}, options))
        app = next(a for a in sysd.applications if a.name == prob.app.name)
        self.sets: list[TaskLevels] = []
        for mode in prob.modes:
            for cpu, (ts, _) in mode_tasksets(sysd, app, mode).items():
                self.sets.append(TaskLevels.build(mode.name, cpu, ts, budget))
        self.where: dict[str, list[int]] = {}
        for k, tl in enumerate(self.sets):
            for t in tl.tasks:
                self.where.setdefault(t.name, []).append(k)
        self.implicit = {p for p in prob.members if prob.explicit_deadline(p) is None}

    def task(self, tl: TaskLevels, name: str, period: int) -> Task:
        i = tl.index(name)
        assert i is not None
        t = tl.tasks[i]
        if name in self.implicit:
            return replace(t, period_ns=period, deadline_ns=period)
        return replace(t, period_ns=period)

    def schedulable(self) -> bool:
        return all(tl.schedulable() for tl in self.sets)

    def feasible_with(self, name: str, period: int) -> bool:
        """Whether every task set stays schedulable with ``name``'s period ``period``
        (early exit at the first miss; nothing is changed)."""
        for k in self.where.get(name, []):
            tl = self.sets[k]
            tasks, order, lv = tl.trial(name, self.task(tl, name, period), self.budget,
                                        stop_at_miss=True)
            if not tl.schedulable(lv, order, tasks):
                return False
        return True

    def move(self, name: str, period: int) -> None:
        """Set ``name``'s period to ``period`` (every level it can affect recomputed)."""
        self.periods[name] = period
        for k in self.where.get(name, []):
            tl = self.sets[k]
            tl.apply(*tl.trial(name, self.task(tl, name, period), self.budget,
                               stop_at_miss=False))

    def victim_badness(self, tl: TaskLevels, victim: str, name: str, period: int
                       ) -> Fraction:
        """The victim's :meth:`TaskLevels.badness` if ``name``'s period were ``period``."""
        tasks, order, _ = tl.moved(name, self.task(tl, name, period))
        rank, lv = tl.level_of(victim, tasks, order, self.budget)
        levels = [lv] * (rank + 1)  # only index ``rank`` is read
        return tl.badness(rank, tasks, order, levels)

    def set_badness(self, tl: TaskLevels, name: str | None = None, period: int = 0
                    ) -> Fraction:
        """Total lateness of the misses of one set (with a trial move)."""
        if name is None:
            tasks, order, lv = tl.tasks, tl.order, tl.levels
        else:
            tasks, order, lv = tl.trial(name, self.task(tl, name, period), self.budget,
                                        stop_at_miss=False)
        total = Fraction(0)
        for k in range(len(lv)):
            if _bad(tasks[order[k]], lv[k]):
                total += tl.badness(k, tasks, order, lv)
        return total
