"""Text rendering of a :class:`~metah_py.analysis.report.SystemReport`.

Starts with the verdict of the whole analysis and its reasons (:mod:`.verdict`), then,
per processor, in the paper's words::

    Processor robot_cpu (rate monotonic)
      Total utilization = 83.5%
      Breakdown utilization = 96.7%
      Processor schedule is feasible

then the per-process table, the explanation and advice, buffers and flows.
Percentages are rounded half-up to one decimal from the exact fractions.
"""

from __future__ import annotations

from metah_py.analysis.bus import BusResult
from metah_py.analysis.dataflow import BufferReport, FlowReport
from metah_py.analysis.explain import Explanation
from metah_py.analysis.mode_changes import ChangeStatus, ModeChangeReport, transient_rows
from metah_py.analysis.offsets import OffsetMethod
from metah_py.analysis.report import (
    ModeReport,
    ProcessorReport,
    ProcessReport,
    ResponseKind,
    SystemReport,
    rate_monotonic_order,
    window_ns,
)
from metah_py.analysis.scaling import LimitStatus
from metah_py.analysis.verdict import Finding, describe, infeasibility_reason, pct
from metah_py.lang.times import format_time
from metah_py.lang.times import format_time_or as _t  # the one optional-time formatter
from metah_py.model import PortKind, Scheduling

__all__ = [
    "breakdown_cell",
    "max_exec_cell",
    "pct",
    "policy_name",
    "render_text",
    "render_verdict",
    "response_cell",
    "response_note",
    "sensitivity_note",
    "slack_cell",
    "text_table",
    "verdict_sentence",
    "work_cap_note",
]

def policy_name(s: Scheduling) -> str:
    """The policy in prose (``rate monotonic`` ... ``earliest deadline first``)."""
    return s.label


def response_cell(x: ProcessReport) -> str:
    """The response column: the value, ``<= D`` (EDF bound), ``not computed``, ``unbounded``."""
    if x.response_kind is ResponseKind.DEADLINE_BOUND:
        return f"<= {_t(x.response_time_ns)}"
    if x.response_kind is ResponseKind.NOT_COMPUTED:
        return "not computed"
    return _t(x.response_time_ns)


def slack_cell(x: ProcessReport) -> str:
    if x.slack_ns is None:
        return "-"
    return (">= " if x.response_kind is ResponseKind.DEADLINE_BOUND else "") + _t(x.slack_ns)


def max_exec_cell(x: ProcessReport) -> str:
    if x.sensitivity_status == "not_computed":
        return "not computed"
    return "-" if x.max_execution_time_ns is None else _t(x.max_execution_time_ns)


def breakdown_cell(p: ProcessorReport) -> str:
    bd = p.breakdown
    if bd.status is LimitStatus.CAP:
        return "not computed (the exact search reached its work cap)"
    return pct(bd.breakdown_utilization) + ("" if bd.exact else " (lower bound)")


def work_cap_note(p: ProcessorReport) -> str | None:
    """When breakdown or sensitivity stopped at a work cap: say so, and when to skip it."""
    capped = [x.name for x in p.processes if x.sensitivity_status == "not_computed"]
    parts = []
    if p.breakdown.status is LimitStatus.CAP:
        parts.append("the breakdown utilization")
    if capped:
        parts.append("the max exec of " + ", ".join(capped))
    if not parts:
        return None
    return (f"Not computed: {' and '.join(parts)}: the exact search stopped at its work cap "
            "(deadlines beyond the periods at high utilization make busy periods long). "
            "The verdict and the response times are exact; use --no-sensitivity to skip "
            "the per-process search.")


def sensitivity_note(p: ProcessorReport) -> str | None:
    """When the per-process sensitivity was left for a request (processor above the
    default size): say so and how to ask for it."""
    if p.sensitivity_reason != "size":
        return None
    return (f"Max exec not computed: {len(p.processes):,} processes on this processor, "
            f"above the {p.sensitivity_max_processes:,} for which it is computed by "
            "default; run with --sensitivity to compute it (with progress on a terminal).")


def response_note(p: ProcessorReport) -> str | None:
    """Why some responses are bounds or missing (``None`` when all were computed)."""
    kinds = {x.response_kind for x in p.processes}
    if ResponseKind.DEADLINE_BOUND in kinds:
        return ("Responses marked <= are the deadlines: the exact response computation "
                "stopped at its cap (too many jobs in the busy period), and the exact "
                "processor-demand test proves every deadline is met.")
    if ResponseKind.NOT_COMPUTED in kinds:
        return ("Responses not computed: the exact computation stopped at its cap (too "
                "many jobs or iterations); such processes are treated as missing their "
                "deadlines.")
    return None


def verdict_sentence(p: ProcessorReport) -> str:
    """The one-line verdict with its reason."""
    if p.feasible:
        return "Processor schedule is feasible"
    return "Processor schedule is infeasible: " + infeasibility_reason(p)


def _where(f: Finding, multi: bool) -> str:
    return f"{f.application}, mode {f.mode}: " if multi else ""


def render_verdict(report: SystemReport) -> list[str]:
    """The leading block: the verdict, every reason, every warning (one line each)."""
    v = report.verdict
    multi = _multi(report)
    n = len(v.reasons)
    if v.ok:
        lines = ["Verdict: feasible: every requirement holds"]
    else:
        lines = [f"Verdict: INFEASIBLE: {n} requirement{'s do' if n != 1 else ' does'} "
                 "not hold"]
        lines += [f"  - {_where(f, multi)}{describe(f)}" for f in v.reasons]
    if v.warnings:
        k = len(v.warnings)
        lines.append(f"Warning{'s' if k != 1 else ''}:")
        lines += [f"  - {_where(f, multi)}{describe(f)}" for f in v.warnings]
    return lines


def _table(p: ProcessorReport) -> list[str]:
    head = ["process", "period", "deadline", "exec", "effective", "prio", "response", "slack",
            "max exec", "ok"]
    if p.preemption == "nodes":
        head[8] = "blocking"
    # shared data with full preemption: a blocking column before the response
    extra = p.preemption != "nodes" and any(x.blocking_ns for x in p.processes)
    if extra:
        head.insert(6, "blocking")
    rows = [head]
    for x in p.processes:
        rows.append([
            x.name, _t(x.period_ns), _t(x.deadline_ns), _t(x.execution_time_ns),
            _t(x.effective_execution_time_ns),
            "-" if x.priority is None else str(x.priority),
            *([_t(x.blocking_ns)] if extra else []),
            response_cell(x),
            slack_cell(x),
            _t(x.blocking_ns) if p.preemption == "nodes" else max_exec_cell(x),
            "yes" if x.schedulable else "MISS",
        ])
    return text_table(rows, "    ")


def text_table(rows: list[list[str]], indent: str) -> list[str]:
    """Aligned text table lines: ``rows[0]`` is the header (followed by a dashed rule);
    the first column is left-aligned, the others right-aligned (figures)."""
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))]
    out = []
    for k, r in enumerate(rows):
        cells = [r[0].ljust(widths[0])] + [c.rjust(w) for c, w in zip(r[1:], widths[1:],
                                                                      strict=True)]
        out.append(indent + "  ".join(cells).rstrip())
        if k == 0:
            out.append(indent + "  ".join("-" * w for w in widths))
    return out


def _explanation(e: Explanation, p: ProcessorReport) -> list[str]:
    out = ["  Why:"]
    v = e.edf.first_violation if e.edf is not None else None
    sv = e.srp.violation if e.srp is not None else None
    if sv is not None:
        out.append(f"    jobs due by t = {_t(sv.t_ns)} need {_t(sv.demand_ns)}, and "
                   f"{sv.blocker}'s critical section on {sv.resource} (later deadline) can "
                   f"block them {_t(sv.blocking_ns)}: "
                   f"{_t(sv.demand_ns + sv.blocking_ns - sv.t_ns)} too much")
    if not p.policy.is_fixed_priority and v is not None:
        jobs = ", ".join(f"{k} x {n}" for n, k in v.jobs)
        out.append(f"    jobs due by t = {_t(v.t_ns)} need {_t(v.demand_ns)} ({jobs}): "
                   f"{_t(v.excess_ns)} more than the time available")
    kinds = {x.name: x.response_kind for x in p.processes}
    misses = e.misses
    if p.offsets.method is OffsetMethod.EXACT_SIMULATION:
        # the exact responses of the offset pattern, not the synchronous ones
        misses = ()
        for name, resp, arrival in p.offsets.responses:
            x = next(q for q in p.processes if q.name == name)
            if resp > x.deadline_ns:
                out.append(f"    {name} misses its deadline {_t(x.deadline_ns)} by "
                           f"{_t(resp - x.deadline_ns)}: worst response {_t(resp)} (the "
                           f"job arriving at {_t(arrival)} in the offset pattern)")
    elif p.offsets.method is OffsetMethod.OFFSET_TRANSACTIONS:
        misses = ()
        starts = dict(p.offsets.initiators)
        for name, resp, _ in p.offsets.responses:
            x = next(q for q in p.processes if q.name == name)
            if resp > x.deadline_ns:
                out.append(f"    {name} may miss its deadline {_t(x.deadline_ns)} by up to "
                           f"{_t(resp - x.deadline_ns)}: response bound {_t(resp)} (offset "
                           f"transactions, the busy period starting at the release of "
                           f"{starts.get(name, name)})")
    for m in misses:
        if m.response_ns is None:
            if kinds.get(m.task) is ResponseKind.NOT_COMPUTED and \
                    any(x.jitter_ns for x in p.processes):
                out.append(f"    {m.task}: response not computed (release jitter at 100% "
                           "level utilization: the busy period has no bound; treated as a "
                           "miss)")
            elif kinds.get(m.task) is ResponseKind.NOT_COMPUTED:
                out.append(f"    {m.task}: response not computed (the busy-period iteration "
                           "reached its cap; treated as a miss)")
            else:
                out.append(f"    {m.task}: busy period unbounded (level utilization above "
                           "100%)")
            continue
        out.append(f"    {m.task} misses its deadline {_t(m.deadline_ns)} by "
                   f"{_t(m.lateness_ns)}: worst response {_t(m.response_ns)} "
                   f"(job {m.critical_job} of a busy period of {_t(m.busy_period_ns)}"
                   + (f", released up to {_t(m.jitter_ns)} after its arrival"
                      if m.jitter_ns else "")
                   + (f", blocked {_t(m.blocking_ns)} by {m.blocker}'s critical section on "
                      f"{m.blocking_resource}" if m.blocking_ns else "") + ")")
        w = window_ns(e, m.task)
        for i in m.interference:
            out.append(f"      preempted by {i.task}: {i.jobs} x {_t(i.cost_ns)} = "
                       f"{_t(i.total_ns)} in the window [0, {_t(w)})")
    a = e.advice
    if a is None:
        return out
    out.append("  Advice:")
    alpha = a.scaling.scaling_factor
    if alpha is not None and alpha < 1:
        cut = (1 - alpha) * 100
        out.append(f"    scale every execution time by {float(alpha):.4f} "
                   f"(cut {float(cut):.2f}%)")
    for c in a.wcet_cuts:
        out.append(f"    or cut {c.task} alone from {_t(c.wcet_ns)} to "
                   f"{_t(c.max_wcet_ns)} (-{_t(c.cut_ns)})")
    if a.deadline_monotonic:
        out.append("    or use deadline-monotonic priorities (scheduling => "
                   "deadline_monotonic)")
    elif a.audsley is not None and a.audsley.feasible and a.audsley.names:
        out.append("    or use explicit priorities (fixed_priority), highest first: "
                   + ", ".join(a.audsley.names))
    if p.policy.is_fixed_priority and a.edf.feasible:
        out.append("    or schedule the processor with EDF (scheduling => edf)")
    elif not a.edf.feasible:
        out.append("    no scheduling policy can help on one processor (EDF is optimal): "
                   "cut execution time or lengthen periods")
    return out


def offsets_line(p: ProcessorReport) -> str | None:
    """How the responses treat the offsets (``None`` without offsets)."""
    o = p.offsets
    if o.method is OffsetMethod.EXACT_SIMULATION:
        return (f"Offsets: exact responses, the offset pattern simulated over "
                f"{_t(o.horizon_ns)} ({o.jobs} jobs; it repeats from then on)")
    if o.method is OffsetMethod.OFFSET_TRANSACTIONS:
        groups = "; ".join(f"{_t(g.period_ns)}: {', '.join(g.tasks)}"
                           for g in o.transactions)
        return (f"Offsets: offset transactions (safe bounds, tighter than synchronous "
                f"release) [{groups}]; not simulated exactly: {o.reason}")
    if o.method is OffsetMethod.SYNCHRONOUS_BOUND:
        return (f"Offsets: ignored, synchronous release assumed (a safe upper bound): "
                f"{o.reason}")
    return None


def blocking_cause(x: ProcessReport) -> str:
    """``b's critical section on pose`` / ``a node of b``: what blocks ``x``."""
    if x.blocking_resource is not None:
        return f"{x.blocker}'s critical section on {x.blocking_resource}"
    if x.blocker is not None:
        return f"a non-preemptive region of {x.blocker}"
    return "a lower-priority process"


def _blocking(p: ProcessorReport) -> list[str]:
    """Who blocks whom, by how much (shared data or non-preemptive regions)."""
    rows = [x for x in p.processes if x.blocking_ns]
    if not rows:
        return []
    if not any(x.blocking_resource for x in rows):
        rule = "non-preemptive regions"
    elif not p.policy.is_fixed_priority:
        rule = "stack resource policy, preemption levels by deadline"
    else:
        rule = f"{p.protocol.value.replace('_', ' ')} protocol"
    out = [f"  Blocking ({rule}; included in the response):"]
    for x in rows:
        out.append(f"    {x.name}: up to {_t(x.blocking_ns)} by {blocking_cause(x)}")
    return out


def _range(lo: int | None, hi: int | None, exact: bool) -> str:
    """``lo .. hi``, marked ``(bounds)`` unless both are attained."""
    return f"{_t(lo)} .. {_t(hi)}" + ("" if exact else " (bounds)")


def _connections(bs: tuple[BufferReport, ...]) -> list[str]:
    if not bs:
        return []
    out = ["  Connections:"]
    for b in bs:
        c = b.connection
        if b.port_kind is PortKind.EVENT_DATA:
            need = "unbounded" if b.queue_needed is None else str(b.queue_needed)
            buf = f"queue {need} needed"
            if b.queue_declared is not None:
                buf += f", {b.queue_declared} declared"
            ages = f"event age {_range(b.min_age_ns, b.max_age_ns, b.exact_age)}"
        else:
            buf = ("unbounded slots" if b.slots is None
                   else f"{b.slots} slot{'s' if b.slots != 1 else ''}")
            ages = (f"age {_range(b.min_age_ns, b.max_age_ns, b.exact_age)}, reaction "
                    f"{_range(b.min_reaction_ns, b.max_reaction_ns, b.reaction_exact)}")
        flag = ""
        if b.overflow:
            lost = (f"up to {b.events_lost} event{'s' if b.events_lost != 1 else ''} lost "
                    "per read" if b.events_lost else "events lost")
            policy = f", {b.overflow_policy.value}" if b.overflow_policy else ""
            flag = f"  OVERFLOW ({lost}{policy})"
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
            req = (f", latency required {_t(f.required_ns)}: "
                   f"{'met' if f.latency_met else 'VIOLATED'}")
        out.append(f"    {f.flow.name}: reaction time "
                   f"{_range(f.min_latency_ns, f.latency_ns, f.reaction_exact)}{req}")
        age_req = ""
        if f.required_age_ns is not None:
            age_req = (f", age required {_t(f.required_age_ns)}: "
                       f"{'met' if f.age_met else 'VIOLATED'}")
        pad = " " * (len(f.flow.name) + 6)
        out.append(f"{pad}data age {_range(f.min_age_ns, f.max_age_ns, f.age_exact)}"
                   f"{age_req}")
        if f.loses_events:
            out.append(f"{pad}a queue of this flow can drop events (see Connections)")
    return out


def _bounds(p: ProcessorReport) -> list[str]:
    """The sufficient utilization bounds, as information (rate-monotonic order, implicit
    deadlines: Liu & Layland 1973; Bini, Buttazzo & Buttazzo 2003)."""
    u = p.utilization
    if not rate_monotonic_order(p) or not p.processes:
        return []
    ll = "met" if u.liu_layland_ok else "not met"
    hb = "met" if u.hyperbolic_ok else "not met"
    return [f"  Sufficient bounds (information): Liu & Layland {pct(u.liu_layland_bound)} "
            f"{ll}; hyperbolic {hb}"]


def render_processor(p: ProcessorReport) -> list[str]:
    lines = [
        f"Processor {p.name} ({policy_name(p.policy)})",
        f"  Total utilization = {pct(p.utilization.utilization)}",
        f"  Breakdown utilization = {breakdown_cell(p)}",
        f"  {verdict_sentence(p)}",
    ]
    if p.preemption == "nodes":
        lines.append("  Preemption between nodes only (one interpreter, metah run "
                     "--isolation none): blocking by lower-priority nodes is charged")
    off = offsets_line(p)
    if off is not None:
        lines.append(f"  {off}")
    lines += [
        "",
    ]
    lines += _table(p)
    for note in (response_note(p), work_cap_note(p), sensitivity_note(p)):
        if note is not None:
            lines.append(f"  {note}")
    if p.breakdown.scaling_factor is not None:
        lines.append(f"  Scaling factor = {float(p.breakdown.scaling_factor):.6f} "
                     f"({p.breakdown.scaling_factor})")
    lines += _bounds(p)
    lines += _blocking(p)
    if not p.feasible and p.limited is None:
        lines += _explanation(p.explanation, p)
    lines += _connections(p.connections)
    lines += _flows(p.flows)
    return lines


def render_mode(app: str, m: ModeReport, multi: bool) -> list[str]:
    lines: list[str] = []
    if multi:
        lines.append(f"== {app}, mode {m.name}{' (initial)' if m.initial else ''}")
    if not m.processors:
        lines += ["  No process is active in this mode: nothing to schedule.", ""]
    for p in m.processors:
        lines += render_processor(p)
        lines.append("")
    for name, procs in m.inactive_flows:
        who = ", ".join(procs)
        lines += [f"  Flow {name}: not active in this mode ({who} inactive)", ""]
    for b in m.buses:
        lines += render_bus(b)
        lines.append("")
    return lines


def render_bus(b: BusResult) -> list[str]:
    """A bus: its load, then per message stream its frame time and worst delivery."""
    policy = "fixed-priority frames" if b.policy == "fixed_priority" else "FIFO"
    out = [f"Bus {b.name} ({policy}, latency {format_time(b.latency_ns)})",
           f"  Utilization = {float(b.utilization) * 100:.1f}%",
           "  Messages are delivered in time" if b.feasible
           else "  Bus is overloaded: some message delays are unbounded"]
    for m in b.messages:
        if m.response_ns is None or m.delivery_ns is None:
            out.append(f"  {m.name}: frame {format_time(m.cost_ns)}, delay unbounded")
            continue
        jit = "unbounded" if m.jitter_ns is None else format_time(m.jitter_ns)
        out.append(f"  {m.name}: frame {format_time(m.cost_ns)}, queued up to {jit} after "
                   f"the producer's release, sent within {format_time(m.response_ns)}, "
                   f"delivered within {format_time(m.delivery_ns)}"
                   + (f" (blocking {format_time(m.blocking_ns)})" if m.blocking_ns else ""))
    return out


def _multi(report: SystemReport) -> bool:
    """Does the output name applications and modes (more than the one default mode)?"""
    return len(report.applications) > 1 or any(
        len(a.modes) > 1 or (a.modes and a.modes[0].name != "default")
        for a in report.applications)


def render_changes(app: str, changes: tuple[ModeChangeReport, ...]) -> list[str]:
    """The mode changes of one application: per transition and processor the verdict in
    words, the offset, the latency and every process's worst transient response."""
    if not changes:
        return []
    lines = [f"== {app}, mode changes (asynchronous protocol with periodicity: unchanged "
             f"processes keep their releases, old ones finish the jobs already released, "
             f"new ones start at the request + an offset)"]
    for c in changes:
        lat = c.latency_ns
        head = {ChangeStatus.FEASIBLE: f"feasible, latency {_t(lat)}",
                ChangeStatus.INFEASIBLE: "INFEASIBLE",
                ChangeStatus.NOT_ANALYSED: "not analysed"}[c.status]
        lines.append(f"Mode change {c.transition.label}: {head}")
        for p in c.processors:
            lines.append(f"  {p.reason}")
            rows = [["process", "role", "deadline", "transient response", "ok"]]
            for r in transient_rows(p):
                rows.append([r.task.process, r.task.role.value,
                             format_time(r.task.deadline_ns),
                             f"> {format_time(r.task.deadline_ns)}" if r.response_ns is None
                             else format_time(r.response_ns),
                             "yes" if r.meets else "NO"])
            if len(rows) > 1:
                lines += text_table(rows, "    ")
        lines.append("")
    return lines


def render_text(report: SystemReport) -> str:
    """The verdict with its reasons first, then every mode and processor, then the mode
    changes."""
    lines = [*render_verdict(report), ""]
    multi = _multi(report)
    for a in report.applications:
        for m in a.modes:
            lines += render_mode(a.name, m, multi)
        lines += render_changes(a.name, a.mode_changes)
    return "\n".join(lines).rstrip() + "\n"
