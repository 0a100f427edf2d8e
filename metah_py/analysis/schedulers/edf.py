"""Preemptive earliest deadline first and its limited-preemptive variant.

Verdict: the exact processor-demand test (Baruah, Rosier & Howell 1990; :mod:`..edf`).
Responses: Spuri 1996 / Palencia & González Harbour 2003 (:mod:`..edf_response`); when
that computation reaches its cap but the demand test proves every deadline met, the
deadline is the (safe) response bound. Scaling and sensitivity: exact, on the demand
test (:mod:`..breakdown`, :mod:`..sensitivity`). Preemption between nodes only: Baruah
2005; Bertogna & Baruah 2010 (:mod:`..limited`).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from metah_py.analysis.breakdown import Breakdown, edf_breakdown
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.edf_response import EdfResponseStatus, edf_response_times
from metah_py.analysis.explain import Advice, Explanation, cuts_of
from metah_py.analysis.limited import limited_breakdown, limited_edf_test
from metah_py.analysis.report import ResponseKind
from metah_py.analysis.schedulers.base import Dispatch, LimitedOutcome, Response
from metah_py.analysis.sensitivity import MAX_EVALUATIONS, Sensitivity, edf_sensitivity
from metah_py.analysis.taskset import TaskSet
from metah_py.analysis.utilization import utilization_info
from metah_py.model.policy import Policy

__all__ = ["Edf"]


@dataclass(frozen=True, slots=True)
class Edf:
    """The EDF scheduler."""

    policy: Policy = Policy.EDF
    dispatch: Dispatch = Dispatch.DEADLINE

    def feasible(self, ts: TaskSet) -> bool:
        return edf_demand_test(ts).feasible

    def explain(self, ts: TaskSet, *, advice: bool = True, cuts: bool = True,
                scaling: Breakdown | None = None,
                sensitivities: tuple[Sensitivity, ...] | None = None) -> Explanation:
        info = utilization_info(ts)
        edf = edf_demand_test(ts)
        ok = edf.feasible
        adv = None
        if advice and not ok:
            sens = sensitivities if sensitivities is not None else (
                edf_sensitivity(ts) if cuts else ())
            adv = Advice(scaling if scaling is not None else edf_breakdown(ts), cuts_of(sens),
                         None, edf)
        return Explanation(ts.policy, ok, info, None, edf, (), adv)

    def responses(self, ts: TaskSet, why: Explanation) -> dict[str, Response]:
        out: dict[str, Response] = {}
        for er in edf_response_times(ts).responses:
            if er.status is EdfResponseStatus.BOUNDED:
                out[er.task] = Response(er.response_ns, None, er, ResponseKind.COMPUTED)
            elif er.status is EdfResponseStatus.UNBOUNDED:
                out[er.task] = Response(None, None, er, ResponseKind.UNBOUNDED)
            elif why.schedulable:
                # the exact demand test proves every deadline met: D bounds the response
                out[er.task] = Response(er.deadline_ns, None, er, ResponseKind.DEADLINE_BOUND)
            else:
                out[er.task] = Response(None, None, er, ResponseKind.NOT_COMPUTED)
        return out

    def breakdown(self, ts: TaskSet) -> Breakdown:
        return edf_breakdown(ts)

    def sensitivity(self, ts: TaskSet, tasks: Sequence[str] | None = None, *,
                    max_evaluations: int | None = MAX_EVALUATIONS
                    ) -> tuple[Sensitivity, ...]:
        return edf_sensitivity(ts, tasks)

    def limited(self, ts: TaskSet, chunks: Sequence[Sequence[int]]) -> LimitedOutcome:
        res = limited_edf_test(ts, chunks)
        # Feasible: every job meets its deadline, the deadline is the bound; else unknown.
        kind = ResponseKind.DEADLINE_BOUND if res.feasible else ResponseKind.NOT_COMPUTED
        return LimitedOutcome(
            res, res.feasible,
            {t.name: (t.deadline_ns if res.feasible else None, kind) for t in ts.tasks},
            {t.name: b for t, b in zip(ts.tasks, res.blocking_ns, strict=True)})

    def limited_breakdown(self, ts: TaskSet, chunks: Sequence[Sequence[int]]) -> Breakdown:
        return limited_breakdown(ts, chunks)
