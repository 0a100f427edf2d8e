"""Explanations and computed advice for a processor's verdict.

Everything here is typed data (rendered elsewhere): which processes miss and by how
much, the busy window and the interference of each higher-priority process, and
advice computed from exact analyses — the uniform execution-time cut (breakdown
factor), the cut of each single process that alone would restore feasibility
(sensitivity), whether some fixed-priority order exists (Audsley 1991) and whether EDF
would schedule the set (processor demand; EDF is optimal on one preemptive processor,
Dertouzos 1974, so when EDF fails no policy can succeed).
"""

from __future__ import annotations

import enum
from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

from metah_py.analysis.breakdown import Breakdown
from metah_py.analysis.edf import EdfResult, edf_demand_test
from metah_py.analysis.rta import ResponseTime, response_times
from metah_py.analysis.sensitivity import sensitivity
from metah_py.analysis.taskset import Policy, TaskSet

__all__ = ["AUDSLEY_MAX_TASKS", "Cut", "Explanation", "Interfering", "Miss", "Verdict",
           "audsley", "explain"]

AUDSLEY_MAX_TASKS = 300
"""Audsley's search needs O(n^2) response-time tests; above this size it is skipped."""


class Verdict(str, enum.Enum):
    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"


@dataclass(frozen=True, slots=True)
class Interfering:
    process: str
    jobs: int
    cost_ns: int

    @property
    def total_ns(self) -> int:
        return self.jobs * self.cost_ns


@dataclass(frozen=True, slots=True)
class Miss:
    """One process that can miss its deadline (fixed priority) or the first EDF overload."""

    process: str
    response_ns: int | None
    deadline_ns: int
    lateness_ns: int | None
    busy_period_ns: int | None
    critical_job: int | None
    window_ns: int | None
    """The critical job's completion, measured from the critical instant."""
    interference: tuple[Interfering, ...]


@dataclass(frozen=True, slots=True)
class Cut:
    """The execution time of ``process`` alone that restores (or keeps) feasibility."""

    process: str
    execution_time_ns: int
    max_execution_time_ns: int | None
    """``None``: no value of this process's time alone makes the processor feasible."""

    @property
    def cut_ns(self) -> int | None:
        if self.max_execution_time_ns is None:
            return None
        return max(0, self.execution_time_ns - self.max_execution_time_ns)


@dataclass(frozen=True, slots=True)
class Explanation:
    verdict: Verdict
    policy: Policy
    utilization: Fraction
    utilization_exceeds_one: bool
    misses: tuple[Miss, ...]
    scaling_factor: Fraction | None
    """Breakdown factor: all execution times may be scaled by it (< 1: must be cut)."""
    cuts: tuple[Cut, ...]
    """Single-process cuts that alone restore feasibility (infeasible sets only)."""
    audsley_feasible: bool | None
    """Some fixed-priority order is feasible (``None``: not applicable or not tried)."""
    audsley_order: tuple[str, ...] | None
    """That order, highest priority first."""
    edf_feasible: bool | None
    """EDF would schedule the set (``None`` when the processor already uses EDF)."""
    edf: EdfResult | None
    """The EDF demand test result (EDF processors, or the what-if for fixed priority)."""


def audsley(ts: TaskSet) -> tuple[str, ...] | None:
    """Optimal priority assignment (Audsley 1991): a feasible fixed-priority order, highest
    first, or ``None`` if no order is feasible.

    From the lowest level up, any remaining task that meets its deadline at that level
    (with all other remaining tasks above it, in any order: its response does not depend
    on their relative order) is placed there; the exact response-time test makes the
    result optimal among fixed-priority assignments.
    """
    remaining = list(range(len(ts.tasks)))
    lowest_first: list[int] = []
    while remaining:
        for cand in remaining:
            others = [i for i in remaining if i != cand]
            order = others + [cand] + lowest_first[::-1]
            r = response_times(ts, order).responses[cand]
            if r.schedulable:
                lowest_first.append(cand)
                remaining.remove(cand)
                break
        else:
            return None
    return tuple(ts.tasks[i].name for i in reversed(lowest_first))


def _miss(r: ResponseTime) -> Miss:
    return Miss(
        process=r.task,
        response_ns=r.response_ns,
        deadline_ns=r.deadline_ns,
        lateness_ns=r.lateness_ns,
        busy_period_ns=r.busy_period_ns,
        critical_job=r.critical_job,
        window_ns=r.completion_ns,
        interference=tuple(Interfering(i.task, i.jobs, i.cost_ns) for i in r.interference),
    )


def explain(ts: TaskSet, feasible: bool, bd: Breakdown, edf: EdfResult | None,
            sens_tasks: Sequence[str] | None = None) -> Explanation:
    """Explanation and advice for one processor's task set."""
    from metah_py.analysis.utilization import total_utilization

    u = total_utilization(ts.tasks)
    misses: tuple[Miss, ...] = ()
    cuts: tuple[Cut, ...] = ()
    aud_ok: bool | None = None
    aud_order: tuple[str, ...] | None = None
    edf_ok: bool | None = None
    edf_res = edf
    if ts.policy is Policy.EDF:
        if edf is not None and edf.first_violation is not None:
            v = edf.first_violation
            misses = (Miss(process=", ".join(n for n, _ in v.jobs), response_ns=None,
                           deadline_ns=v.t_ns, lateness_ns=v.excess_ns, busy_period_ns=None,
                           critical_job=None, window_ns=v.t_ns,
                           interference=()),)
    else:
        rta = response_times(ts)
        misses = tuple(_miss(r) for r in rta.misses)
        if not feasible:
            if len(ts.tasks) <= AUDSLEY_MAX_TASKS:
                aud_order = audsley(ts)
                aud_ok = aud_order is not None
            edf_res = edf_demand_test(ts.with_policy(Policy.EDF))
            edf_ok = edf_res.feasible
    if not feasible:
        cuts = tuple(
            Cut(s.task, s.wcet_ns, s.max_wcet_ns)
            for s in sensitivity(ts, sens_tasks)
        )
    return Explanation(
        verdict=Verdict.FEASIBLE if feasible else Verdict.INFEASIBLE,
        policy=ts.policy,
        utilization=u,
        utilization_exceeds_one=u > 1,
        misses=misses,
        scaling_factor=bd.scaling_factor,
        cuts=cuts,
        audsley_feasible=aud_ok,
        audsley_order=aud_order,
        edf_feasible=edf_ok,
        edf=edf_res,
    )
