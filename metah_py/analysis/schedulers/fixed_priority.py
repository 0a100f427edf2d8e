"""Preemptive fixed priority (rate monotonic, deadline monotonic, explicit priorities) and
its limited-preemptive variant.

Verdict and responses: exact response-time analysis (Joseph & Pandya 1986; Lehoczky 1990;
Tindell, Burns & Wellings 1994, :mod:`..rta`), with the blocking of shared resources under
the priority or immediate ceiling protocol (Sha, Rajkumar & Lehoczky 1990,
:mod:`..blocking`). Scaling and sensitivity: exact critical
scaling (Lehoczky, Sha & Ding 1989, :mod:`..breakdown`, :mod:`..sensitivity`). Preemption
between nodes only: Bril, Lukkien & Verhaegh 2009 (:mod:`..limited`). The three policies
differ only in the priority order, which :class:`~metah_py.analysis.taskset.TaskSet`
derives from the policy.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from metah_py.analysis.audsley import audsley
from metah_py.analysis.blocking import Blocking
from metah_py.analysis.breakdown import Breakdown, breakdown, fp_breakdown
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.explain import Advice, Explanation, cuts_of, miss_of
from metah_py.analysis.limited import (
    Chunks,
    LimitedStatus,
    limited_breakdown,
    limited_fp_response_times,
)
from metah_py.analysis.report import ResponseKind
from metah_py.analysis.rta import ResponseStatus, fp_schedulable, response_times
from metah_py.analysis.schedulers.base import Dispatch, LimitedOutcome, Response
from metah_py.analysis.sensitivity import (
    MAX_EVALUATIONS,
    Sensitivity,
    fp_sensitivity,
    sensitivity,
)
from metah_py.analysis.taskset import TaskSet
from metah_py.analysis.utilization import utilization_info
from metah_py.model.policy import Policy

__all__ = ["FixedPriority"]

_KIND = {ResponseStatus.BOUNDED: ResponseKind.COMPUTED,
         ResponseStatus.UNBOUNDED: ResponseKind.UNBOUNDED,
         ResponseStatus.ITERATION_CAP: ResponseKind.NOT_COMPUTED}
_LIMITED_KIND = {LimitedStatus.BOUNDED: ResponseKind.COMPUTED,
                 LimitedStatus.UNBOUNDED: ResponseKind.UNBOUNDED}


@dataclass(frozen=True, slots=True)
class FixedPriority:
    """The scheduler of one fixed-priority policy."""

    policy: Policy
    dispatch: Dispatch = Dispatch.PRIORITY

    def feasible(self, ts: TaskSet) -> bool:
        return fp_schedulable(ts)

    def explain(self, ts: TaskSet, *, advice: bool = True, cuts: bool = True,
                scaling: Breakdown | None = None,
                sensitivities: tuple[Sensitivity, ...] | None = None) -> Explanation:
        info = utilization_info(ts)
        edf = edf_demand_test(ts)
        rta = response_times(ts)
        ok = rta.schedulable
        misses = tuple(miss_of(r) for r in rta.misses)
        adv = None
        if advice and not ok:
            dm = None
            if ts.policy is not Policy.DEADLINE_MONOTONIC and any(
                    t.deadline_ns != t.period_ns for t in ts.tasks):
                dm = response_times(ts.with_policy(Policy.DEADLINE_MONOTONIC)).schedulable
            # the guarded entry points: a search on the exact verdict with blocking
            sens = sensitivities if sensitivities is not None else (
                sensitivity(ts) if cuts else ())
            adv = Advice(scaling if scaling is not None else breakdown(ts), cuts_of(sens),
                         audsley(ts), edf, dm)
        return Explanation(ts.policy, ok, info, rta, None, misses, adv)

    def responses(self, ts: TaskSet, why: Explanation) -> dict[str, Response]:
        assert why.rta is not None
        return {r.task: Response(r.response_ns, r.rank + 1, r, _KIND[r.status],
                                 Blocking(r.blocking_ns, r.blocking_resource, r.blocker))
                for r in why.rta.responses}

    def breakdown(self, ts: TaskSet) -> Breakdown:
        return fp_breakdown(ts)

    def sensitivity(self, ts: TaskSet, tasks: Sequence[str] | None = None, *,
                    max_evaluations: int | None = MAX_EVALUATIONS,
                    on_task: Callable[[int, int], None] | None = None
                    ) -> tuple[Sensitivity, ...]:
        return fp_sensitivity(ts, tasks=tasks, max_evaluations=max_evaluations,
                              on_task=on_task)

    def limited(self, ts: TaskSet, chunks: Chunks) -> LimitedOutcome:
        lim = limited_fp_response_times(ts, chunks)
        return LimitedOutcome(
            lim, lim.schedulable,
            {r.task: (r.response_ns, _LIMITED_KIND.get(r.status, ResponseKind.NOT_COMPUTED))
             for r in lim.responses},
            {r.task: r.blocking_ns for r in lim.responses},
            {r.task: Blocking(r.blocking_ns, r.blocking_resource, r.blocker)
             for r in lim.responses})

    def limited_breakdown(self, ts: TaskSet, chunks: Chunks) -> Breakdown:
        return limited_breakdown(ts, chunks)
