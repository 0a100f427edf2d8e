"""Typed explanations and computed advice for one task set.

:func:`explain` runs the exact test of the set's policy and, when asked, the advice that
would make an infeasible set feasible: the uniform wcet scaling factor (breakdown,
Lehoczky, Sha & Ding 1989), the per-task wcet each task could have alone (sensitivity), a
fixed-priority order found by Audsley's algorithm, and the EDF verdict.  Everything is
frozen data; rendering is the caller's business.
"""

from __future__ import annotations

from dataclasses import dataclass

from metah_py.analysis.audsley import PriorityAssignment
from metah_py.analysis.breakdown import Breakdown
from metah_py.analysis.edf import EdfResult
from metah_py.analysis.limited import LimitedEdfResult
from metah_py.analysis.rta import Interference, ResponseTime, RtaResult
from metah_py.analysis.sensitivity import Sensitivity
from metah_py.analysis.taskset import Policy, TaskSet
from metah_py.analysis.utilization import UtilizationInfo

__all__ = ["Advice", "Explanation", "Miss", "WcetCut", "cuts_of", "explain", "miss_of"]


@dataclass(frozen=True, slots=True)
class Miss:
    """One task that can miss its deadline (fixed priority)."""

    task: str
    deadline_ns: int
    response_ns: int | None
    """Worst-case response; ``None`` when unbounded (level utilization > 1)."""
    lateness_ns: int | None
    """``response - deadline`` (> 0), ``None`` when unbounded."""
    busy_period_ns: int | None
    critical_job: int | None
    interference: tuple[Interference, ...]
    jitter_ns: int = 0
    """The task's own release jitter (part of :attr:`response_ns`)."""
    blocking_ns: int = 0
    """Blocking by a lower-priority critical section (part of :attr:`response_ns`)."""
    blocking_resource: str | None = None
    blocker: str | None = None


@dataclass(frozen=True, slots=True)
class WcetCut:
    """The wcet one task would need, all others unchanged, for the set to be feasible."""

    task: str
    wcet_ns: int
    max_wcet_ns: int
    cut_ns: int
    """``wcet - max_wcet`` (> 0): how much to remove from this task alone."""


@dataclass(frozen=True, slots=True)
class Advice:
    """What would make the set schedulable."""

    scaling: Breakdown
    """Uniform scaling: all wcets times ``scaling.scaling_factor`` (< 1 = a cut)."""
    wcet_cuts: tuple[WcetCut, ...]
    """Single-task cuts that suffice, by increasing cut."""
    audsley: PriorityAssignment | None
    """For fixed priority: does any fixed-priority order work (and which)?"""
    edf: EdfResult
    """Would EDF schedule the set as it is?"""
    deadline_monotonic: bool | None = None
    """Fixed priority with deadlines other than the periods and a policy other than
    ``deadline_monotonic``: would deadline-monotonic priorities schedule the set (exact
    test)? ``None`` when the question does not arise. DM is the optimal fixed-priority
    order for constrained deadlines (Leung & Whitehead 1982), so when it is feasible it
    is the advice to give before explicit priorities."""


@dataclass(frozen=True, slots=True)
class Explanation:
    """Verdict of one task set and its explanation."""

    policy: Policy
    schedulable: bool
    utilization: UtilizationInfo
    rta: RtaResult | None
    """Fixed priority: all response times (with busy windows and interference)."""
    edf: EdfResult | None
    """EDF: the processor-demand verdict (first violating deadline when infeasible)."""
    misses: tuple[Miss, ...]
    """Fixed priority: the tasks that may miss, by priority."""
    advice: Advice | None
    """Present when the set is infeasible and advice was requested."""
    srp: LimitedEdfResult | None = None
    """EDF with shared resources: the demand test with SRP blocking (Baker 1991;
    :func:`.limited.edf_blocking_test`), which must hold as well as :attr:`edf`."""


def miss_of(r: ResponseTime) -> Miss:
    """The :class:`Miss` that a fixed-priority response explains."""
    return Miss(r.task, r.deadline_ns, r.response_ns, r.lateness_ns, r.busy_period_ns,
                r.critical_job, r.interference, r.jitter_ns, r.blocking_ns,
                r.blocking_resource, r.blocker)


def cuts_of(sens: tuple[Sensitivity, ...]) -> tuple[WcetCut, ...]:
    """The single-process wcet cuts that the sensitivities advise, smallest first."""
    # A cut to 0 ns would mean deleting the process: never advice.
    cuts = [WcetCut(s.task, s.wcet_ns, s.max_wcet_ns, s.wcet_ns - s.max_wcet_ns)
            for s in sens if s.max_wcet_ns is not None and 0 < s.max_wcet_ns < s.wcet_ns]
    return tuple(sorted(cuts, key=lambda c: (c.cut_ns, c.task)))


def explain(ts: TaskSet, *, advice: bool = True, cuts: bool = True,
            scaling: Breakdown | None = None,
            sensitivities: tuple[Sensitivity, ...] | None = None) -> Explanation:
    """Exact verdict of ``ts`` under its policy, with advice when infeasible.

    ``scaling`` and ``sensitivities``, when the caller has them already (the system
    analysis computes both for the report), are reused instead of computed again; with
    ``cuts=False`` the single-process cuts (a sensitivity analysis) are left out. The
    policy's :class:`~metah_py.analysis.schedulers.Scheduler` does the work."""
    from metah_py.analysis.schedulers import SCHEDULERS  # the table imports this module

    return SCHEDULERS[ts.policy].explain(ts, advice=advice, cuts=cuts, scaling=scaling,
                                         sensitivities=sensitivities)
