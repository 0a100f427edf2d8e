"""The frozen result of :func:`metah_py.analysis.system.analyse_system` and its JSON form.

The JSON names are a contract (``docs/analysis.md``): utilizations are floats (fractions
of 1), every time is an integer in ns, ``response_time_ns`` is null only when the busy
period is unbounded or its computation reached a cap on an infeasible processor
(``response_time_kind`` says which), and a model without modes has one mode named
``default``.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, field
from fractions import Fraction
from itertools import pairwise
from typing import Any

from metah_py.analysis.breakdown import Breakdown
from metah_py.analysis.bus import BusResult
from metah_py.analysis.dataflow import BufferReport, FlowReport
from metah_py.analysis.edf_response import EdfResponse
from metah_py.analysis.explain import Explanation
from metah_py.analysis.limited import LimitedEdfResult, LimitedFpResult
from metah_py.analysis.mode_changes import ModeChangeReport, change_json
from metah_py.analysis.offsets import OffsetAnalysis, OffsetMethod
from metah_py.analysis.rta import ResponseTime
from metah_py.analysis.utilization import UtilizationInfo
from metah_py.analysis.verdict import (
    Verdict,
    change_verdict,
    combine,
    mode_verdict,
    verdict_json,
)
from metah_py.model import LockProtocol, Scheduling

__all__ = ["AppReport", "Holistic", "ModeReport", "ProcessReport", "ProcessorReport",
           "ResponseKind", "SystemReport", "rate_monotonic_order", "to_json"]


class ResponseKind(enum.StrEnum):
    """What ``response_time_ns`` of a process is (JSON ``response_time_kind``)."""

    COMPUTED = "computed"
    """The worst-case response computed by the exact analysis."""
    DEADLINE_BOUND = "deadline_bound"
    """EDF: the response computation reached its cap, but the exact processor-demand
    test proves every deadline met, so the deadline bounds the response (safe, maybe
    pessimistic)."""
    NOT_COMPUTED = "not_computed"
    """The computation reached its cap on an infeasible processor (value null)."""
    UNBOUNDED = "unbounded"
    """The busy period is unbounded (level utilization above 1; value null)."""


@dataclass(frozen=True, slots=True)
class ProcessReport:
    name: str
    period_ns: int
    deadline_ns: int
    offset_ns: int
    execution_time_ns: int
    """Declared worst case (``execution_time``, or the sum of the mode's active nodes)."""
    best_execution_time_ns: int
    overhead_ns: int
    effective_execution_time_ns: int
    priority: int | None
    """Priority rank on the processor, 1 = highest (``None`` under EDF)."""
    declared_priority: int | None
    response_time_ns: int | None
    slack_ns: int | None
    schedulable: bool
    max_execution_time_ns: int | None
    """Sensitivity: the largest execution time with everything else unchanged and the
    processor still feasible (``None``: no value works, or not computed)."""
    sensitivity_exact: bool
    detail: ResponseTime | EdfResponse
    """The analysis' own result (busy window, interference), for renderers that show more."""
    response_kind: ResponseKind = ResponseKind.COMPUTED
    sensitivity_status: str = "exact"
    """``max_execution_time_ns`` is ``exact``, a verified ``lower_bound``, ``none`` (no
    execution time makes the processor feasible), ``not_computed`` (the search reached
    its work cap) or ``skipped`` (not asked for: ``--no-sensitivity``, or the processor
    is above the default size; its :attr:`ProcessorReport.sensitivity_reason` says
    which)."""
    blocking_ns: int = 0
    """Blocking ``B_i`` (included in :attr:`response_time_ns`): the longest critical
    section on shared data of a lower-priority (later-deadline) process that can block,
    or the longest lower-priority non-preemptive region."""
    blocking_resource: str | None = None
    """The shared data of the blocking critical section (``None``: no blocking, or a
    non-preemptive region)."""
    blocker: str | None = None
    """The process whose critical section or non-preemptive region blocks."""
    jitter_ns: int = 0
    """Release jitter (included in :attr:`response_time_ns`, measured from the arrival)."""

    @property
    def best_effective_ns(self) -> int:
        return self.best_execution_time_ns + self.overhead_ns


@dataclass(frozen=True, slots=True)
class ProcessorReport:
    name: str
    policy: Scheduling
    context_switch_ns: int
    dispatch_overhead_ns: int
    utilization: UtilizationInfo
    breakdown: Breakdown
    feasible: bool
    processes: tuple[ProcessReport, ...]
    connections: tuple[BufferReport, ...]
    """Connections whose consumer runs on this processor."""
    flows: tuple[FlowReport, ...]
    """Flows whose last process runs on this processor."""
    explanation: Explanation
    """Verdict, misses and (when infeasible) computed advice (of the fully preemptive
    analysis; with ``preemption == "nodes"`` the verdict is :attr:`limited`'s)."""
    preemption: str = "full"
    """``full`` (fully preemptive) or ``nodes`` (preemption between nodes only: one
    interpreter, ``metah run --isolation none``)."""
    limited: LimitedFpResult | LimitedEdfResult | None = None
    """The limited-preemptive analysis when ``preemption == "nodes"``."""
    protocol: LockProtocol = LockProtocol.NONE
    """The processor's locking protocol for shared data (``protocol => ...;``)."""
    offsets: OffsetAnalysis = field(
        default_factory=lambda: OffsetAnalysis(OffsetMethod.SYNCHRONOUS))
    """How the responses treat release offsets: exact by simulating the offset pattern,
    or the synchronous analysis (exact without offsets, a safe bound with them)."""
    sensitivity_reason: str | None = None
    """Why the per-process sensitivity was not computed on this processor: ``None`` (it
    was), ``skipped`` (``--no-sensitivity``), ``size`` (more processes than
    :attr:`sensitivity_max_processes`, the default limit of ``metah analyze``: computed
    on request, ``--sensitivity``) or ``preemption`` (limited preemption: between nodes
    only, or non-preemptive regions; the fully preemptive search would be optimistic)."""
    sensitivity_max_processes: int | None = None
    """The size limit the analysis was run with (``None``: none)."""

    def _repr_html_(self) -> str:
        """Jupyter: the processor's table (as in ``metah report``)."""
        from metah_py.analysis.notebook import processor_html

        return processor_html(self)


@dataclass(frozen=True, slots=True)
class Holistic:
    """The holistic fixed point of a mode with event-triggered processes (JSON
    ``holistic``): steps taken, whether the least fixed point was reached (if not, every
    response of the mode is reported unbounded), and the release jitter of every
    event-triggered process at the end (from the arrival of its chain's head)."""

    iterations: int
    converged: bool
    jitter_ns: tuple[tuple[str, int], ...]


@dataclass(frozen=True, slots=True)
class ModeReport:
    name: str
    initial: bool
    processors: tuple[ProcessorReport, ...]
    inactive_flows: tuple[tuple[str, tuple[str, ...]], ...] = ()
    """Flows not analysed in this mode (a process of theirs is inactive): (flow, the
    inactive processes). A stimulus gets no response through them in this mode."""
    buses: tuple[BusResult, ...] = ()
    """Message responses on every bus the mode's connections use (declaration order)."""
    holistic: Holistic | None = None
    """The holistic iteration of a mode with event-triggered processes (else ``None``)."""

    @property
    def schedulable(self) -> bool:
        """Every processor schedule of the mode is feasible."""
        return all(p.feasible for p in self.processors)

    @property
    def flows_met(self) -> bool:
        return all(f.met is not False for p in self.processors for f in p.flows)

    @property
    def feasible(self) -> bool:
        """Every requirement of the mode holds (schedules, flow latencies, queues):
        :func:`~metah_py.analysis.verdict.mode_verdict`."""
        return mode_verdict("", self).ok


@dataclass(frozen=True, slots=True)
class AppReport:
    name: str
    modes: tuple[ModeReport, ...]
    mode_changes: tuple[ModeChangeReport, ...] = ()
    """Every analysed ``mode a -> b when P.PORT;`` transition (:mod:`.mode_changes`)."""

    @property
    def verdict(self) -> Verdict:
        return combine([mode_verdict(self.name, m) for m in self.modes]
                       + [change_verdict(self.name, self.modes, self.mode_changes)])


@dataclass(frozen=True, slots=True)
class SystemReport:
    applications: tuple[AppReport, ...]

    @property
    def schedulable(self) -> bool:
        """Every processor schedule of every analysed mode is feasible."""
        return all(m.schedulable for a in self.applications for m in a.modes)

    def _repr_html_(self) -> str:
        """Jupyter: the verdict and every processor's table."""
        from metah_py.analysis.notebook import report_html

        return report_html(self)

    @property
    def verdict(self) -> Verdict:
        """Every requirement that does not hold, and the losses the model allows."""
        return combine([a.verdict for a in self.applications])

    @property
    def feasible(self) -> bool:
        """The verdict is ok: every requirement of every analysed mode holds."""
        return self.verdict.ok


def rate_monotonic_order(p: ProcessorReport) -> bool:
    """Do the Liu & Layland and hyperbolic bounds apply: fixed priorities in
    rate-monotonic order (shorter period never below a longer one) and implicit
    deadlines? True for ``rate_monotonic``, for ``deadline_monotonic`` with implicit
    deadlines, and for ``fixed_priority`` when the declared order happens to be RM."""
    if not p.policy.is_fixed_priority or not p.utilization.implicit_deadlines:
        return False
    ranked = sorted(p.processes, key=lambda x: x.priority or 0)
    return all(a.period_ns <= b.period_ns for a, b in pairwise(ranked))


# --- JSON -----------------------------------------------------------------------------


def _f(x: Fraction | None) -> float | None:
    return None if x is None else float(x)


def _frac(x: Fraction | None) -> str | None:
    return None if x is None else str(x)


def _process(p: ProcessReport) -> dict[str, Any]:
    return {
        "name": p.name,
        "period_ns": p.period_ns,
        "deadline_ns": p.deadline_ns,
        "offset_ns": p.offset_ns,
        "jitter_ns": p.jitter_ns,
        "execution_time_ns": p.execution_time_ns,
        "best_execution_time_ns": p.best_execution_time_ns,
        "overhead_ns": p.overhead_ns,
        "effective_execution_time_ns": p.effective_execution_time_ns,
        "utilization": float(Fraction(p.effective_execution_time_ns, p.period_ns)),
        "priority": p.priority,
        "declared_priority": p.declared_priority,
        "response_time_ns": p.response_time_ns,
        "response_time_kind": p.response_kind.value,
        "slack_ns": p.slack_ns,
        "schedulable": p.schedulable,
        "max_execution_time_ns": p.max_execution_time_ns,
        "blocking_ns": p.blocking_ns,
        "blocking_resource": p.blocking_resource,
        "blocker": p.blocker,
        "max_execution_time_status": p.sensitivity_status,
    }


def _bus(b: BusResult) -> dict[str, Any]:
    return {
        "name": b.name,
        "policy": b.policy,
        "utilization": float(b.utilization),
        "utilization_exact": _frac(b.utilization),
        "latency_ns": b.latency_ns,
        "feasible": b.feasible,
        "messages": [{
            "name": m.name,
            "rank": None if m.rank is None else m.rank + 1,
            "transmission_ns": m.cost_ns,
            "jitter_ns": m.jitter_ns,
            "blocking_ns": m.blocking_ns,
            "response_time_ns": m.response_ns,
            "delivery_ns": m.delivery_ns,
        } for m in b.messages],
    }


def _connection(b: BufferReport) -> dict[str, Any]:
    c = b.connection
    return {
        "publication_ns": b.publication_ns,
        "source": f"{c.src_process}.{c.src_port}",
        "destination": f"{c.dst_process}.{c.dst_port}",
        "timing": c.timing.value,
        "port_kind": b.port_kind.value,
        "sampling": b.sampling.value,
        "rate_ratio": f"{b.ratio_num}:{b.ratio_den}",
        "slots": b.slots,
        "slots_exact": b.slots_exact,
        "queue_needed": b.queue_needed,
        "queue_exact": b.queue_exact,
        "startup_backlog": b.startup_backlog,
        "queue_declared": b.queue_declared,
        "overflow_policy": b.overflow_policy.value if b.overflow_policy else None,
        "overflow": b.overflow,
        "events_lost": b.events_lost,
        "min_age_ns": b.min_age_ns,
        "max_age_ns": b.max_age_ns,
        "ages_exact": b.exact_age,
        "min_reaction_ns": b.min_reaction_ns,
        "max_reaction_ns": b.max_reaction_ns,
        "reaction_exact": b.reaction_exact,
        "max_reads_per_value": b.max_reads_per_value,
        "max_values_skipped": b.max_values_skipped,
        "freshness_exact": b.freshness_exact,
        "deterministic": b.deterministic,
    }


def _flow(f: FlowReport) -> dict[str, Any]:
    return {
        "name": f.flow.name,
        "latency_ns": f.latency_ns,
        "min_latency_ns": f.min_latency_ns,
        "required_latency_ns": f.required_ns,
        "met": f.met,
        "latency_constrains": "reaction_time",
        "reaction_ns": f.latency_ns,
        "min_reaction_ns": f.min_latency_ns,
        "reaction_exact": f.reaction_exact,
        "latency_met": f.latency_met,
        "min_age_ns": f.min_age_ns,
        "max_age_ns": f.max_age_ns,
        "age_exact": f.age_exact,
        "required_age_ns": f.required_age_ns,
        "age_met": f.age_met,
        "loses_events": f.loses_events,
        "hops": [{"connection": h.connection, "min_age_ns": h.min_age_ns,
                  "max_age_ns": h.max_age_ns, "min_reaction_ns": h.min_reaction_ns,
                  "max_reaction_ns": h.max_reaction_ns} for h in f.hops],
        "last_response_time_ns": f.last_response_ns,
    }


def _explanation(e: Explanation) -> dict[str, Any]:
    u = e.utilization.utilization
    out: dict[str, Any] = {
        "verdict": "feasible" if e.schedulable else "infeasible",
        "utilization": float(u),
        "utilization_exceeds_one": u > 1,
        "misses": [
            {
                "process": m.task,
                "response_time_ns": m.response_ns,
                "deadline_ns": m.deadline_ns,
                "lateness_ns": m.lateness_ns,
                "busy_period_ns": m.busy_period_ns,
                "critical_job": m.critical_job,
                "window_ns": window_ns(e, m.task),
                "interference": [
                    {"process": i.task, "jobs": i.jobs, "cost_ns": i.cost_ns,
                     "total_ns": i.total_ns}
                    for i in m.interference
                ],
            }
            for m in e.misses
        ],
        "demand_violation": None,
        "advice": None,
    }
    v = e.edf.first_violation if e.edf is not None else None
    if v is not None:
        out["demand_violation"] = {"t_ns": v.t_ns, "demand_ns": v.demand_ns,
                                   "excess_ns": v.excess_ns,
                                   "jobs": [{"process": n, "jobs": k} for n, k in v.jobs]}
    a = e.advice
    if a is not None:
        out["advice"] = {
            "scaling_factor": _f(a.scaling.scaling_factor),
            "scaling_factor_exact": _frac(a.scaling.scaling_factor),
            "execution_time_cuts": [
                {"process": c.task, "execution_time_ns": c.wcet_ns,
                 "max_execution_time_ns": c.max_wcet_ns, "cut_ns": c.cut_ns}
                for c in a.wcet_cuts
            ],
            "fixed_priority_order_exists": None if a.audsley is None else a.audsley.feasible,
            "deadline_monotonic_feasible": a.deadline_monotonic,
            "fixed_priority_order": list(a.audsley.names)
            if a.audsley is not None and a.audsley.names else None,
            "edf_feasible": None if not e.policy.is_fixed_priority else a.edf.feasible,
        }
    return out


def window_ns(e: Explanation, task: str) -> int | None:
    """Completion of the critical job of ``task`` (its interference window is [0, w))."""
    if e.rta is None:
        return None
    return e.rta.of(task).completion_ns


def _processor(p: ProcessorReport) -> dict[str, Any]:
    u = p.utilization
    return {
        "name": p.name,
        "policy": p.policy.value,
        "total_utilization": float(u.utilization),
        "breakdown_utilization": _f(p.breakdown.breakdown_utilization),
        "scaling_factor": _f(p.breakdown.scaling_factor),
        "scaling_factor_exact": _frac(p.breakdown.scaling_factor),
        "breakdown_exact": p.breakdown.exact,
        "feasible": p.feasible,
        "liu_layland_bound": float(u.liu_layland_bound),
        "liu_layland_ok": u.liu_layland_ok,
        "utilization_bounds_apply": rate_monotonic_order(p),
        "hyperbolic_ok": u.hyperbolic_ok,
        "context_switch_ns": p.context_switch_ns,
        "dispatch_overhead_ns": p.dispatch_overhead_ns,
        "processes": [_process(x) for x in p.processes],
        "connections": [_connection(c) for c in p.connections],
        "flows": [_flow(f) for f in p.flows],
        "explanation": _explanation(p.explanation),
        "preemption": p.preemption,
        "protocol": p.protocol.value,
        "offset_analysis": {"method": p.offsets.method.value, "reason": p.offsets.reason,
                            "horizon_ns": p.offsets.horizon_ns, "jobs": p.offsets.jobs,
                            "transactions": [
                                {"period_ns": g.period_ns, "processes": list(g.tasks)}
                                for g in p.offsets.transactions]},
        "limited_preemption": _limited(p),
        "sensitivity": {
            "status": "computed" if p.sensitivity_reason is None else "not_computed",
            "reason": p.sensitivity_reason,
            "processes": len(p.processes),
            "max_processes": p.sensitivity_max_processes,
            "request": "--sensitivity" if p.sensitivity_reason == "size" else None,
        },
    }


def _limited(p: ProcessorReport) -> dict[str, Any] | None:
    lim = p.limited
    if isinstance(lim, LimitedFpResult):
        return {"policy": "fixed_priority", "schedulable": lim.schedulable, "processes": [
            {"process": r.task, "response_time_ns": r.response_ns,
             "blocking_ns": r.blocking_ns, "blocker": r.blocker,
             "last_node_ns": r.last_chunk_ns, "critical_job": r.critical_job,
             "active_period_ns": r.active_period_ns,
             "jobs_in_active_period": r.jobs_in_active_period,
             "first_job_response_time_ns": r.first_job_response_ns}
            for r in lim.responses]}
    if isinstance(lim, LimitedEdfResult):
        v = lim.violation
        return {"policy": "edf", "schedulable": lim.feasible,
                "preemptive_feasible": lim.preemptive.feasible,
                "violation": None if v is None else {
                    "t_ns": v.t_ns, "demand_ns": v.demand_ns, "blocking_ns": v.blocking_ns,
                    "blocker": v.blocker}}
    return None
SCHEMA = "metah-analyze/1"


def to_json(report: SystemReport) -> dict[str, Any]:
    verdict = report.verdict
    return {
        "schema": SCHEMA,
        "feasible": verdict.ok,
        "schedulable": report.schedulable,
        "verdict": verdict_json(verdict),
        "applications": [
            {
                "name": a.name,
                "modes": [
                    {
                        "name": m.name,
                        "initial": m.initial,
                        "feasible": m.feasible,
                        "schedulable": m.schedulable,
                        "processors": [_processor(p) for p in m.processors],
                        "inactive_flows": [{"name": n, "inactive_processes": list(ps)}
                                           for n, ps in m.inactive_flows],
                        "buses": [_bus(b) for b in m.buses],
                        **({} if m.holistic is None else {"holistic": {
                            "iterations": m.holistic.iterations,
                            "converged": m.holistic.converged,
                            "release_jitter_ns": dict(m.holistic.jitter_ns)}}),
                    }
                    for m in a.modes
                ],
                "mode_changes": [change_json(c) for c in a.mode_changes],
            }
            for a in report.applications
        ],
    }
