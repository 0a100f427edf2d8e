"""Text rendering of a :class:`~metah_py.analysis.report.SystemReport`.

Starts, per processor, in the paper's words::

    Processor robot_cpu (rate monotonic)
      Total utilization = 83.5%
      Breakdown utilization = 96.7%
      Processor schedule is feasible

then the per-process table, the explanation and advice, buffers and flows.
Percentages are rounded half-up to one decimal from the exact fractions.
"""

from __future__ import annotations

from fractions import Fraction

from metah_py.analysis.advice import Explanation
from metah_py.analysis.dataflow import BufferReport, FlowReport
from metah_py.analysis.report import ModeReport, ProcessorReport, SystemReport
from metah_py.lang.times import format_time
from metah_py.model import Scheduling

__all__ = ["pct", "policy_name", "render_text", "verdict_sentence"]

_POLICY = {
    Scheduling.RATE_MONOTONIC: "rate monotonic",
    Scheduling.DEADLINE_MONOTONIC: "deadline monotonic",
    Scheduling.FIXED_PRIORITY: "fixed priority",
    Scheduling.EDF: "earliest deadline first",
}


def policy_name(s: Scheduling) -> str:
    return _POLICY[s]


def pct(x: Fraction | None) -> str:
    """``0.8354`` -> ``"83.5%"`` (exact, half-up)."""
    if x is None:
        return "n/a"
    tenths = (x * 1000 + Fraction(1, 2)).__floor__()
    return f"{tenths // 10}.{tenths % 10}%"


def _t(ns: int | None) -> str:
    return "unbounded" if ns is None else format_time(ns)


def verdict_sentence(p: ProcessorReport) -> str:
    """The one-line verdict with its reason."""
    if p.feasible:
        return "Processor schedule is feasible"
    e = p.explanation
    if e is None:
        return "Processor schedule is infeasible"
    return "Processor schedule is infeasible: " + _reason(e, p)


def _reason(e: Explanation, p: ProcessorReport) -> str:
    u = pct(e.utilization)
    if e.utilization_exceeds_one:
        return f"the processes need {u} of the processor"
    parts = []
    if p.policy is Scheduling.EDF:
        if e.misses:
            m = e.misses[0]
            parts.append(f"processor demand exceeds the time available by {_t(m.lateness_ns)} "
                         f"at t = {_t(m.deadline_ns)}")
        return "; ".join(parts) or "the processor demand test fails"
    if e.audsley_feasible is False:
        parts.append(f"infeasible under any fixed-priority order although utilization is {u}")
    elif e.audsley_feasible:
        parts.append(f"infeasible under {policy_name(p.policy)} priorities, but a feasible "
                     f"fixed-priority order exists")
    else:
        n = len(e.misses)
        parts.append(f"{n} process{'es' if n != 1 else ''} can miss "
                     f"{'their deadlines' if n != 1 else 'its deadline'}")
    if e.edf_feasible is True:
        parts.append("feasible under EDF")
    elif e.edf_feasible is False:
        parts.append("infeasible under EDF too, so under every policy")
    return "; ".join(parts)


def _table(p: ProcessorReport) -> list[str]:
    head = ["process", "period", "deadline", "exec", "effective", "prio", "response", "slack",
            "max exec", "ok"]
    rows = [head]
    for x in p.processes:
        rows.append([
            x.name, _t(x.period_ns), _t(x.deadline_ns), _t(x.execution_time_ns),
            _t(x.effective_execution_time_ns),
            "-" if x.priority is None else str(x.priority),
            _t(x.response_time_ns),
            "-" if x.slack_ns is None else _t(x.slack_ns),
            "-" if x.max_execution_time_ns is None else _t(x.max_execution_time_ns),
            "yes" if x.schedulable else "MISS",
        ])
    widths = [max(len(r[i]) for r in rows) for i in range(len(head))]
    out = []
    for k, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:],
                                                                      strict=True)]
        out.append("    " + "  ".join(cells).rstrip())
        if k == 0:
            out.append("    " + "  ".join("-" * w for w in widths))
    return out


def _explanation(e: Explanation, p: ProcessorReport) -> list[str]:
    out = ["  Why:"]
    for m in e.misses:
        if p.policy is Scheduling.EDF:
            out.append(f"    demand of {m.process} due by t = {_t(m.deadline_ns)} exceeds it by "
                       f"{_t(m.lateness_ns)}")
            continue
        if m.response_ns is None:
            out.append(f"    {m.process}: busy period unbounded (level utilization > 100%)")
            continue
        out.append(f"    {m.process} misses its deadline {_t(m.deadline_ns)} by "
                   f"{_t(m.lateness_ns)}: worst response {_t(m.response_ns)} "
                   f"(job {m.critical_job} of a busy period of {_t(m.busy_period_ns)})")
        for i in m.interference:
            out.append(f"      preempted by {i.process}: {i.jobs} x {_t(i.cost_ns)} = "
                       f"{_t(i.total_ns)} in the window [0, {_t(m.window_ns)})")
    out.append("  Advice:")
    if e.scaling_factor is not None and e.scaling_factor < 1:
        cut = (1 - e.scaling_factor) * 100
        out.append(f"    scale every execution time by {float(e.scaling_factor):.4f} "
                   f"(cut {float(cut):.2f}%)")
    for c in e.cuts:
        if c.max_execution_time_ns is None:
            continue
        out.append(f"    or cut {c.process} alone from {_t(c.execution_time_ns)} to "
                   f"{_t(c.max_execution_time_ns)} (-{_t(c.cut_ns)})")
    if e.audsley_feasible and e.audsley_order:
        out.append("    or use explicit priorities (fixed_priority), highest first: "
                   + ", ".join(e.audsley_order))
    if e.edf_feasible:
        out.append("    or schedule the processor with EDF (scheduling => edf)")
    if e.edf_feasible is False or (p.policy is Scheduling.EDF):
        out.append("    no scheduling policy can help on one processor (EDF is optimal): "
                   "cut execution time or lengthen periods")
    return out


def _connections(bs: tuple[BufferReport, ...]) -> list[str]:
    if not bs:
        return []
    out = ["  Connections:"]
    for b in bs:
        c = b.connection
        ages = (f"age {_t(b.min_age_ns)} .. {_t(b.max_age_ns)}"
                + ("" if b.exact_age else " (bounds)"))
        buf = (f"queue {b.queue_needed} needed" if b.queue_needed is not None
               else f"{b.slots} slot{'s' if b.slots != 1 else ''}")
        if b.queue_declared is not None:
            buf += f", {b.queue_declared} declared"
        flag = "  OVERFLOW" if b.overflow else ""
        out.append(f"    {c.label} [{c.timing.value}] {b.sampling.value} "
                   f"{b.ratio_num}:{b.ratio_den}, {buf}, {ages}{flag}")
    return out


def _flows(fs: tuple[FlowReport, ...]) -> list[str]:
    if not fs:
        return []
    out = ["  Flows:"]
    for f in fs:
        req = ""
        if f.required_ns is not None:
            req = f", required {_t(f.required_ns)}: {'met' if f.met else 'VIOLATED'}"
        out.append(f"    {f.flow.name}: latency {_t(f.min_latency_ns)} .. "
                   f"{_t(f.latency_ns)}{req}")
    return out


def render_processor(p: ProcessorReport) -> list[str]:
    lines = [
        f"Processor {p.name} ({policy_name(p.policy)})",
        f"  Total utilization = {pct(p.utilization.utilization)}",
        f"  Breakdown utilization = {pct(p.breakdown.breakdown_utilization)}"
        + ("" if p.breakdown.exact else " (lower bound)"),
        f"  {verdict_sentence(p)}",
        "",
    ]
    lines += _table(p)
    if p.breakdown.scaling_factor is not None:
        lines.append(f"  Scaling factor = {float(p.breakdown.scaling_factor):.6f} "
                     f"({p.breakdown.scaling_factor})")
    if p.explanation is not None and not p.feasible:
        lines += _explanation(p.explanation, p)
    lines += _connections(p.connections)
    lines += _flows(p.flows)
    return lines


def render_mode(app: str, m: ModeReport, multi: bool) -> list[str]:
    lines: list[str] = []
    if multi:
        lines.append(f"== {app}, mode {m.name}{' (initial)' if m.initial else ''}")
    for p in m.processors:
        lines += render_processor(p)
        lines.append("")
    return lines


def render_text(report: SystemReport) -> str:
    lines: list[str] = []
    for a in report.applications:
        multi = len(a.modes) > 1 or a.modes[0].name != "default" or len(report.applications) > 1
        for m in a.modes:
            lines += render_mode(a.name, m, multi)
    return "\n".join(lines).rstrip() + "\n"
