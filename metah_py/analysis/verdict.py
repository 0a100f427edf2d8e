"""The verdict of a whole analysis: does every requirement of the model hold?

A model states requirements in three places, and the verdict checks each of them on the
analysed report (:class:`~metah_py.analysis.report.SystemReport`), never by re-deriving
the numbers:

* every **processor schedule** of every analysed mode is feasible
  (:attr:`ProcessorReport.feasible`: every process meets its deadline);
* every **flow latency requirement** (``latency => T``) is met
  (:attr:`FlowReport.met` is not ``False``; an unbounded latency does not meet it);
* every **event queue** whose declared ``queue_size`` is smaller than needed
  (:attr:`BufferReport.overflow`) is one the model allows to lose events: with
  ``overflow => drop_oldest`` or ``drop_newest`` the loss is a *warning*; with
  ``overflow => error``, or with no policy declared (the model never said events may be
  lost), it is a violated requirement.

``metah analyze`` and ``metah report`` exit with status 3 when the verdict is not ok, and
lead their output with the reasons (``docs/analysis.md``, "Verdict").

The findings are typed data; :func:`describe` words them (one sentence each) for the text,
HTML and JSON renderers, so all three say the same thing.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from metah_py.lang.times import format_time_or as _t  # the one optional-time formatter
from metah_py.model import Overflow, Scheduling

if TYPE_CHECKING:
    from metah_py.analysis.bus import BusResult
    from metah_py.analysis.dataflow import BufferReport, FlowReport
    from metah_py.analysis.mode_changes import ModeChangeReport, ProcessorChange
    from metah_py.analysis.report import ModeReport, ProcessorReport

__all__ = ["Finding", "Kind", "Verdict", "combine", "describe", "infeasibility_reason",
           "mode_verdict", "pct", "verdict_json"]

ALLOWED_LOSS = (Overflow.DROP_OLDEST, Overflow.DROP_NEWEST)
"""Overflow policies under which a model accepts that events are lost."""


class Kind(enum.StrEnum):
    """What a finding is about (the JSON ``kind``; stable)."""

    PROCESSOR_INFEASIBLE = "processor_infeasible"
    FLOW_LATENCY_VIOLATED = "flow_latency_violated"
    """The flow's reaction time can exceed its ``latency =>`` requirement."""
    FLOW_AGE_VIOLATED = "flow_age_violated"
    """The flow's data age can exceed its ``age =>`` requirement."""
    QUEUE_OVERFLOW = "queue_overflow"
    """A reason: the queue loses events and the model does not allow it."""
    QUEUE_OVERFLOW_ALLOWED = "queue_overflow_allowed"
    """A warning: the queue loses events, as its declared policy allows."""
    BUS_INFEASIBLE = "bus_infeasible"
    """A bus is overloaded: some message delay is unbounded (docs/distribution.md)."""
    MODE_CHANGE_INFEASIBLE = "mode_change_infeasible"
    """A deadline can be missed during a mode change, whatever the offset."""
    MODE_CHANGE_NOT_ANALYSED = "mode_change_not_analysed"
    """A warning: a transition on a processor the transient analysis does not cover."""


@dataclass(frozen=True, slots=True)
class Finding:
    """One requirement that does not hold (a reason) or a loss the model allows (a warning)."""

    kind: Kind
    application: str
    mode: str
    processor: str
    subject: str
    """The processor, flow or connection (``src.port -> dst.port``) concerned."""
    processor_report: ProcessorReport
    flow: FlowReport | None = None
    connection: BufferReport | None = None
    bus: BusResult | None = None
    change: ProcessorChange | None = None


@dataclass(frozen=True, slots=True)
class Verdict:
    reasons: tuple[Finding, ...]
    """Requirements that do not hold; the verdict is ok iff there is none."""
    warnings: tuple[Finding, ...]

    @property
    def ok(self) -> bool:
        return not self.reasons


def mode_verdict(app: str, mode: ModeReport) -> Verdict:
    """Findings of one analysed mode, processor by processor (declaration order)."""
    reasons: list[Finding] = []
    warnings: list[Finding] = []
    for p in mode.processors:
        if not p.feasible:
            reasons.append(Finding(Kind.PROCESSOR_INFEASIBLE, app, mode.name, p.name, p.name,
                                   p))
        for b in p.connections:
            if not b.overflow:
                continue
            allowed = b.overflow_policy in ALLOWED_LOSS
            f = Finding(Kind.QUEUE_OVERFLOW_ALLOWED if allowed else Kind.QUEUE_OVERFLOW, app,
                        mode.name, p.name, b.connection.label, p, connection=b)
            (warnings if allowed else reasons).append(f)
        for fl in p.flows:
            if fl.latency_met is False:
                reasons.append(Finding(Kind.FLOW_LATENCY_VIOLATED, app, mode.name, p.name,
                                       fl.flow.name, p, flow=fl))
            if fl.age_met is False:
                reasons.append(Finding(Kind.FLOW_AGE_VIOLATED, app, mode.name, p.name,
                                       fl.flow.name, p, flow=fl))
    for bus in mode.buses:
        if not bus.feasible and mode.processors:
            reasons.append(Finding(Kind.BUS_INFEASIBLE, app, mode.name, bus.name, bus.name,
                                   mode.processors[0], bus=bus))
    return Verdict(tuple(reasons), tuple(warnings))


def change_verdict(app: str, modes: tuple[ModeReport, ...],
                   changes: tuple[ModeChangeReport, ...]) -> Verdict:
    """A transient that can miss a deadline is a reason; a processor whose transient is
    not analysed (jitter, shared data, non-preemptive code) a warning."""
    from metah_py.analysis.mode_changes import ChangeStatus

    reasons: list[Finding] = []
    warnings: list[Finding] = []
    by_name = {m.name: m for m in modes}
    for c in changes:
        t = c.transition
        for p in c.processors:
            if p.status is ChangeStatus.FEASIBLE:
                continue
            rep = next((x for m in (by_name.get(t.src), by_name.get(t.dst)) if m
                        for x in m.processors if x.name == p.processor), None)
            if rep is None:
                continue
            f = Finding(Kind.MODE_CHANGE_INFEASIBLE if p.status is ChangeStatus.INFEASIBLE
                        else Kind.MODE_CHANGE_NOT_ANALYSED, app, f"{t.src} -> {t.dst}",
                        p.processor, t.label, rep, change=p)
            (reasons if p.status is ChangeStatus.INFEASIBLE else warnings).append(f)
    return Verdict(tuple(reasons), tuple(warnings))


def combine(verdicts: list[Verdict]) -> Verdict:
    return Verdict(tuple(r for v in verdicts for r in v.reasons),
                   tuple(w for v in verdicts for w in v.warnings))


# --- wording ------------------------------------------------------------------------------


def pct(x: Fraction | None) -> str:
    """``0.8354`` -> ``"83.5%"`` (exact, half-up to one decimal). A value other than 1
    that would round to ``100.0%`` gets more decimals (``99.99997%``, ``100.0004%``): at
    the boundary of feasibility a rounded 100% would contradict the verdict."""
    if x is None:
        return "n/a"
    digits = 1
    while True:
        scale = 10 ** (digits + 2)
        units = (x * scale + Fraction(1, 2)).__floor__()
        if x == 1 or units != scale:
            break
        if digits >= 9:  # round away from 100%: below stays below, above stays above
            units = (x * scale).__floor__() if x < 1 else (x * scale).__ceil__()
            break
        digits += 1
    whole, frac = divmod(units, 10 ** digits)
    return f"{whole}.{frac:0{digits}d}%"


_POLICY = {
    Scheduling.RATE_MONOTONIC: "rate-monotonic",
    Scheduling.DEADLINE_MONOTONIC: "deadline-monotonic",
    Scheduling.FIXED_PRIORITY: "the declared",
}


def limited_reason(p: ProcessorReport) -> str:
    """Why a processor is infeasible when preemption happens between nodes only
    (``metah analyze --isolation none``; :mod:`metah_py.analysis.limited`)."""
    from metah_py.analysis.limited import LimitedEdfResult, LimitedFpResult

    lim = p.limited
    if isinstance(lim, LimitedEdfResult):
        v = lim.violation
        if not lim.preemptive.feasible:
            return "infeasible even with full preemption (processor demand test)"
        if v is None:
            return "the limited-preemption demand test did not complete (treated as infeasible)"
        what = (f"{v.blocker}'s critical section on {v.resource}" if v.resource is not None
                else f"a node of {v.blocker}")
        return (f"at t = {_t(v.t_ns)} the jobs due need {_t(v.demand_ns)} and {what} "
                f"that started just before can hold the processor "
                f"{_t(v.blocking_ns)}: {_t(v.demand_ns + v.blocking_ns - v.t_ns)} too much")
    assert isinstance(lim, LimitedFpResult)
    parts = []
    for r in sorted((r for r in lim.responses if not r.schedulable), key=lambda r: r.rank):
        if r.response_ns is None:
            from metah_py.analysis.rta import ResponseStatus

            parts.append(f"{r.task}: response not computed (treated as a miss)"
                         if r.status is ResponseStatus.ITERATION_CAP else
                         f"{r.task}: active period unbounded")
            continue
        by = (f", blocked {_t(r.blocking_ns)} by {r.blocker}'s critical section on "
              f"{r.blocking_resource}" if r.blocking_resource else
              f", blocked {_t(r.blocking_ns)} by a node of {r.blocker}" if r.blocker else "")
        parts.append(f"{r.task} can respond in {_t(r.response_ns)} > deadline "
                     f"{_t(r.deadline_ns)} (job {r.critical_job} of its active period{by})")
    return "; ".join(parts) or "some process can miss its deadline"


def infeasibility_reason(p: ProcessorReport) -> str:
    """Why an infeasible processor is infeasible, in one clause (empty when feasible)."""
    if p.feasible:
        return ""
    if p.limited is not None:
        return limited_reason(p)
    e = p.explanation
    u_frac = e.utilization.utilization
    u = pct(u_frac)
    if u_frac > 1:
        return f"the processes need {u} of the processor"
    from metah_py.analysis.offsets import OffsetMethod

    if p.offsets.method is OffsetMethod.EXACT_SIMULATION:
        late = [x.name for x in p.processes if not x.schedulable]
        n = len(late)
        return (f"{n} process{'es' if n != 1 else ''} can miss "
                f"{'their deadlines' if n != 1 else 'its deadline'} with the offsets "
                f"(exact: the offset pattern simulated)")
    if p.offsets.method is OffsetMethod.OFFSET_TRANSACTIONS:
        late = [x.name for x in p.processes if not x.schedulable]
        n = len(late)
        return (f"{n} process{'es' if n != 1 else ''} may miss "
                f"{'their deadlines' if n != 1 else 'its deadline'} with the offsets "
                f"(offset transactions: a safe bound, not exact)")
    if not p.policy.is_fixed_priority and e.srp is not None and e.srp.violation is not None:
        sv = e.srp.violation
        return (f"at t = {_t(sv.t_ns)} the jobs due need {_t(sv.demand_ns)} and "
                f"{sv.blocker}'s critical section on {sv.resource} can block them "
                f"{_t(sv.blocking_ns)}: {_t(sv.demand_ns + sv.blocking_ns - sv.t_ns)} too "
                f"much (stack resource policy)")
    if not p.policy.is_fixed_priority:
        v = e.edf.first_violation if e.edf is not None else None
        if v is None:
            return "the processor-demand test did not complete (treated as infeasible)"
        return (f"processor demand exceeds the time available by {_t(v.excess_ns)} "
                f"at t = {_t(v.t_ns)}")
    parts = []
    aud = e.advice.audsley if e.advice is not None else None
    if aud is not None and not aud.feasible:
        parts.append(f"infeasible under any fixed-priority order although utilization is {u}")
    elif e.advice is not None and e.advice.deadline_monotonic:
        parts.append(f"infeasible under {_POLICY[p.policy]} priorities, but "
                     f"deadline-monotonic priorities are feasible")
    elif aud is not None:
        parts.append(f"infeasible under {_POLICY[p.policy]} priorities, but a feasible "
                     f"fixed-priority order exists")
    else:
        n = len(e.misses)
        parts.append(f"{n} process{'es' if n != 1 else ''} can miss "
                     f"{'their deadlines' if n != 1 else 'its deadline'}")
    if e.advice is not None:
        parts.append("feasible under EDF" if e.advice.edf.feasible
                     else "infeasible under EDF too, so under every policy")
    return "; ".join(parts)


def describe(f: Finding) -> str:
    """One sentence for a finding (without the application/mode prefix)."""
    if f.change is not None:
        return f.change.reason
    if f.kind is Kind.PROCESSOR_INFEASIBLE:
        p = f.processor_report
        misses = [x for x in p.processes if not x.schedulable]
        if p.utilization.utilization > 1 or not p.policy.is_fixed_priority or not misses:
            return f"processor {f.processor} is infeasible: {infeasibility_reason(p)}"
        from metah_py.analysis.offsets import OffsetMethod
        from metah_py.analysis.report import ResponseKind

        # offset transactions give a safe bound, not a response known to be attained
        what = ("response bound" if p.offsets.method is OffsetMethod.OFFSET_TRANSACTIONS
                else "worst response")
        shown = [f"{x.name} can miss its deadline {_t(x.deadline_ns)} ("
                 + ("response not computed: treated as a miss"
                    if x.response_kind is ResponseKind.NOT_COMPUTED else
                    f"{what} {_t(x.response_time_ns)}") + ")" for x in misses[:3]]
        if len(misses) > 3:
            shown.append(f"and {len(misses) - 3} more")
        return f"processor {f.processor} is infeasible: " + "; ".join(shown)
    if f.kind is Kind.BUS_INFEASIBLE:
        assert f.bus is not None
        late = [m.name for m in f.bus.messages if m.response_ns is None]
        return (f"bus {f.subject} is overloaded (utilization {pct(f.bus.utilization)}): "
                f"unbounded delay for {', '.join(late)}")
    if f.kind is Kind.FLOW_LATENCY_VIOLATED:
        fl = f.flow
        assert fl is not None
        if fl.latency_ns is None:
            return (f"flow {f.subject}: latency (reaction time) is unbounded, required "
                    f"{_t(fl.required_ns)}")
        return (f"flow {f.subject}: latency up to {_t(fl.latency_ns)} (reaction time) "
                f"exceeds the required {_t(fl.required_ns)}")
    if f.kind is Kind.FLOW_AGE_VIOLATED:
        fl = f.flow
        assert fl is not None
        return (f"flow {f.subject}: data age up to {_t(fl.max_age_ns)} exceeds the "
                f"required {_t(fl.required_age_ns)}")
    b = f.connection
    assert b is not None
    needed = "an unbounded queue" if b.queue_needed is None else (
        f"queue {b.queue_needed} needed")
    declared = ("no queue_size declared" if b.queue_declared is None
                else f"{b.queue_declared} declared")
    if f.kind is Kind.QUEUE_OVERFLOW_ALLOWED:
        assert b.overflow_policy is not None
        return (f"connection {f.subject}: {needed}, {declared}; events will be dropped "
                f"({b.overflow_policy.value}, as the model allows)")
    policy = ("overflow => error" if b.overflow_policy is Overflow.ERROR
              else "no overflow policy allows losing events")
    return f"connection {f.subject}: {needed}, {declared} ({policy})"


def verdict_json(v: Verdict) -> dict[str, Any]:
    """``{"ok", "reasons": [...], "warnings": [...]}`` (``docs/analysis.md``)."""
    def one(f: Finding) -> dict[str, Any]:
        return {"kind": f.kind.value, "application": f.application, "mode": f.mode,
                "processor": f.processor, "subject": f.subject, "message": describe(f)}
    return {"ok": v.ok, "reasons": [one(f) for f in v.reasons],
            "warnings": [one(f) for f in v.warnings]}
