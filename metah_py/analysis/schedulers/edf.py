"""Preemptive earliest deadline first and its limited-preemptive variant.

Verdict: the exact processor-demand test (Baruah, Rosier & Howell 1990; :mod:`..edf`);
with shared resources under the stack resource policy, also ``dbf(t) + B(t) <= t``
(Baker 1991, :mod:`..blocking`, :func:`..limited.edf_blocking_test`).
Responses: Spuri 1996 / Palencia & González Harbour 2003 (:mod:`..edf_response`); when
that computation reaches its cap but the demand test proves every deadline met, the
deadline is the (safe) response bound. Scaling and sensitivity: exact, on the demand
test (:mod:`..breakdown`, :mod:`..sensitivity`). Preemption between nodes only: Baruah
2005; Bertogna & Baruah 2010 (:mod:`..limited`).
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from metah_py.analysis.blocking import srp_blockers, srp_blocking
from metah_py.analysis.breakdown import Breakdown, breakdown, edf_breakdown
from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.edf_response import EdfResponseStatus, edf_response_times
from metah_py.analysis.explain import Advice, Explanation, cuts_of
from metah_py.analysis.limited import (
    Chunks,
    edf_blocking_test,
    limited_breakdown,
    limited_edf_test,
)
from metah_py.analysis.report import ResponseKind
from metah_py.analysis.schedulers.base import Dispatch, LimitedOutcome, Response
from metah_py.analysis.sensitivity import (
    MAX_EVALUATIONS,
    Sensitivity,
    edf_sensitivity,
    sensitivity,
)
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
        if ts.has_blocking:
            return edf_blocking_test(ts, srp_blockers(ts)).feasible
        return edf_demand_test(ts).feasible

    def explain(self, ts: TaskSet, *, advice: bool = True, cuts: bool = True,
                scaling: Breakdown | None = None,
                sensitivities: tuple[Sensitivity, ...] | None = None) -> Explanation:
        info = utilization_info(ts)
        edf = edf_demand_test(ts)
        srp = edf_blocking_test(ts, srp_blockers(ts)) if ts.has_blocking else None
        ok = edf.feasible if srp is None else srp.feasible
        adv = None
        if advice and not ok:
            # the guarded entry points: a search on the exact verdict with blocking
            sens = sensitivities if sensitivities is not None else (
                sensitivity(ts) if cuts else ())
            adv = Advice(scaling if scaling is not None else breakdown(ts), cuts_of(sens),
                         None, edf)
        return Explanation(ts.policy, ok, info, None, edf, (), adv, srp)

    def responses(self, ts: TaskSet, why: Explanation) -> dict[str, Response]:
        out: dict[str, Response] = {}
        if ts.has_blocking:
            # Spuri's response analysis knows no blocking: with SRP the feasible verdict
            # bounds every response by its deadline (safe); otherwise none is claimed.
            kind = ResponseKind.DEADLINE_BOUND if why.schedulable else \
                ResponseKind.NOT_COMPUTED
            blocks = srp_blocking(ts)
            for er in edf_response_times(ts).responses:
                out[er.task] = Response(er.deadline_ns if why.schedulable else None, None,
                                        er, kind, blocks[er.index])
            return out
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
                    max_evaluations: int | None = MAX_EVALUATIONS,
                    on_task: Callable[[int, int], None] | None = None
                    ) -> tuple[Sensitivity, ...]:
        return edf_sensitivity(ts, tasks, on_task)

    def limited(self, ts: TaskSet, chunks: Chunks) -> LimitedOutcome:
        res = limited_edf_test(ts, chunks)
        # Feasible: every job meets its deadline, the deadline is the bound; else unknown.
        kind = ResponseKind.DEADLINE_BOUND if res.feasible else ResponseKind.NOT_COMPUTED
        return LimitedOutcome(
            res, res.feasible,
            {t.name: (t.deadline_ns if res.feasible else None, kind) for t in ts.tasks},
            {t.name: b for t, b in zip(ts.tasks, res.blocking_ns, strict=True)})

    def limited_breakdown(self, ts: TaskSet, chunks: Chunks) -> Breakdown:
        return limited_breakdown(ts, chunks)
