"""Mode changes of a model: every ``mode a -> b when P.PORT;`` transition, analysed per
processor with :mod:`.transient` (the protocol and formulas are there and in
``docs/analysis.md``, "Mode changes").

Per transition and processor the tasks of both modes (the same task sets as the per-mode
analysis, :func:`~metah_py.analysis.system.mode_tasksets`) are classified: a process
active in both modes with the same cost, period, deadline, offset and priority is
*unchanged*; one only in the old mode, or whose cost differs (other nodes or input
transfers), is *old* (and, if it is in the new mode too, also *new*). Priorities are those
of the processor's policy over the union (the order of each mode's own analysis).

Fixed priority: the busy-window bound of :func:`.transient.minimal_offset` (per process
worst transient responses). EDF: the processor-demand test of
:func:`.transient.edf_minimal_offset` (a feasible change meets every deadline, so the
responses are bounded by the deadlines). Not analysed (said in the report, never a
silent pass): release jitter (``jitter =>`` or ``released_by``), shared data,
non-preemptive code, and preemption between nodes only (``--isolation none``).
"""

from __future__ import annotations

import enum
from dataclasses import dataclass, replace
from typing import Any

from metah_py.analysis.taskset import Task, TaskSet, priority_order
from metah_py.analysis.transient import (
    ChangeTask,
    Role,
    TaskTransient,
    Transient,
    minimal_offset,
)
from metah_py.model import Application, Mode, ModeTransition, System

__all__ = ["PROTOCOL", "ChangeStatus", "ModeChangeReport", "ProcessorChange",
           "analyse_change", "analyse_mode_changes", "change_json", "transient_rows"]

PROTOCOL = "asynchronous_periodic"
"""The JSON ``protocol`` of every transition (``docs/analysis.md``)."""


class ChangeStatus(enum.StrEnum):
    """Per processor (JSON ``verdict``; stable)."""

    FEASIBLE = "feasible"
    INFEASIBLE = "infeasible"
    NOT_ANALYSED = "not_analysed"


@dataclass(frozen=True, slots=True)
class ProcessorChange:
    processor: str
    status: ChangeStatus
    reason: str
    """Why, in words: the missing process and what delays it, or why not analysed."""
    transient: Transient | None = None
    offset_ns: int | None = None
    """The offset after the request at which new processes are first released."""

    @property
    def latency_ns(self) -> int | None:
        if self.transient is None or self.status is not ChangeStatus.FEASIBLE:
            return None
        return self.transient.latency_ns


@dataclass(frozen=True, slots=True)
class ModeChangeReport:
    transition: ModeTransition
    processors: tuple[ProcessorChange, ...]

    @property
    def status(self) -> ChangeStatus:
        ss = {p.status for p in self.processors}
        if ChangeStatus.INFEASIBLE in ss:
            return ChangeStatus.INFEASIBLE
        if ChangeStatus.NOT_ANALYSED in ss:
            return ChangeStatus.NOT_ANALYSED
        return ChangeStatus.FEASIBLE

    @property
    def latency_ns(self) -> int | None:
        """The worst latency over the processors (``None`` unless every one is
        feasible)."""
        if self.status is not ChangeStatus.FEASIBLE:
            return None
        return max((p.latency_ns or 0 for p in self.processors), default=0)


def _fmt(ns: int | None) -> str:
    from metah_py.lang.times import format_time_or

    return format_time_or(ns)


def _unanalysable(system: System, app: Application, modes: tuple[Mode, Mode], cpu: str,
                  sets: list[TaskSet], preemption: str) -> str | None:
    from metah_py.analysis.system import mode_tasksets, regions_of

    if preemption != "full":
        return "is not analysed with preemption between nodes only (--isolation none)"
    for ts in sets:
        jit = [t.name for t in ts.tasks if t.jitter_ns]
        if jit:
            return f"is not analysed: release jitter on {', '.join(jit)}"
        if ts.resources:
            return (f"is not analysed: shared data "
                    f"({', '.join(r.name for r in ts.resources)}) on this processor")
    procs = system.process_map()
    for m in modes:
        entry = mode_tasksets(system, app, m).get(cpu)
        if entry is not None and regions_of(entry[1], m) is not None:
            return f"is not analysed: non-preemptive code in mode '{m.name}'"
        if entry is not None and any(procs[x.process.name].released_by for x in entry[1]):
            return f"is not analysed: event-triggered processes in mode '{m.name}'"
    return None


def _classify(old: TaskSet | None, new: TaskSet | None) -> list[ChangeTask]:
    o = {t.name: t for t in (old.tasks if old else ())}
    n = {t.name: t for t in (new.tasks if new else ())}
    policy = (old or new).policy  # type: ignore[union-attr]
    names = list(o) + [x for x in n if x not in o]
    rep: list[Task] = [o.get(x) or n[x] for x in names]
    rank = {rep[i].name: r for r, i in enumerate(priority_order(rep, policy))}
    out: list[ChangeTask] = []
    for x in names:
        a, b = o.get(x), n.get(x)
        if a is not None and b is not None and (a.cost_ns, a.period_ns, a.deadline_ns,
                                                a.offset_ns, a.priority) == (
                b.cost_ns, b.period_ns, b.deadline_ns, b.offset_ns, b.priority):
            out.append(ChangeTask(x, x, Role.UNCHANGED, a.cost_ns, a.period_ns,
                                  a.deadline_ns, rank[x]))
            continue
        if a is not None:
            out.append(ChangeTask(x if b is None else f"{x} (old)", x, Role.OLD, a.cost_ns,
                                  a.period_ns, a.deadline_ns, rank[x]))
        if b is not None:
            out.append(ChangeTask(x if a is None else f"{x} (new)", x, Role.NEW, b.cost_ns,
                                  b.period_ns, b.deadline_ns, rank[x]))
    return out


def _miss_reason(t: Transient, label: str, cpu: str, fixable: bool) -> str:
    bad = [r for r in t.tasks if not r.meets]
    parts = []
    for r in bad[:3]:
        hp = [x for x in t.tasks if x.task is not r.task and (
            x.task.rank < r.task.rank or x.task.process == r.task.process)]
        olds = [x.task.name for x in hp if x.task.role is Role.OLD]
        news = [x.task.name for x in hp if x.task.role is Role.NEW]
        why = []
        if olds:
            why.append(f"old jobs of {', '.join(olds)} released before the request")
        if news:
            why.append(f"new {', '.join(news)} released at the request + {_fmt(t.delta_ns)}")
        resp = ("a worst response above it" if r.response_ns is None
                else f"a worst response of {_fmt(r.response_ns)}")
        parts.append(f"{r.task.name} ({r.task.role.value}) can miss its deadline "
                     f"{_fmt(r.task.deadline_ns)} with {resp}"
                     + (f", delayed by {' and '.join(why)}" if why else ""))
    more = f"; and {len(bad) - 3} more" if len(bad) > 3 else ""
    tail = "" if fixable else (" even with new processes delayed past the old mode's busy "
                               "period, so no offset makes the change safe")
    return f"change {label} on {cpu}: " + "; ".join(parts) + more + tail


def _steady_misses(sets: tuple[tuple[str, TaskSet | None], ...]) -> str:
    """Which of the two modes misses deadlines on its own (words; empty: neither)."""
    from metah_py.analysis.transient import edf_transient, transient

    out = []
    for name, ts in sets:
        if ts is None:
            continue
        rank = {ts.tasks[i].name: r for r, i in enumerate(ts.order)}
        tasks = [ChangeTask(t.name, t.name, Role.UNCHANGED, t.cost_ns, t.period_ns,
                            t.deadline_ns, rank[t.name]) for t in ts.tasks]
        if ts.policy.is_fixed_priority:
            bad = [r.task.name for r in transient(tasks, 0).tasks if not r.meets]
        else:
            bad = [] if edf_transient(tasks, 0).feasible is not False else \
                [t.name for t in ts.tasks]
        if bad:
            what = "its deadline" if len(bad) == 1 else "their deadlines"
            out.append(f"in mode '{name}' alone, released in the worst phasing, "
                       f"{', '.join(bad)} can miss {what}")
    return " and ".join(out)


def analyse_change(system: System, app: Application, tr: ModeTransition,
                   preemption: str = "full") -> ModeChangeReport:
    from metah_py.analysis.system import mode_tasksets

    src, dst = app.mode(tr.src), app.mode(tr.dst)
    assert src is not None and dst is not None, "analyse a validated model only"
    old_sets = {k: v[0] for k, v in mode_tasksets(system, app, src).items()}
    new_sets = {k: v[0] for k, v in mode_tasksets(system, app, dst).items()}
    rows: list[ProcessorChange] = []
    for cpu in [p.name for p in system.processors]:
        old, new = old_sets.get(cpu), new_sets.get(cpu)
        if old is None and new is None:
            continue
        present = [s for s in (old, new) if s is not None]
        why = _unanalysable(system, app, (src, dst), cpu, present, preemption)
        if why is not None:
            rows.append(ProcessorChange(cpu, ChangeStatus.NOT_ANALYSED,
                                        f"change {tr.label} on {cpu} {why}"))
            continue
        tasks = _classify(old, new)
        steady = _steady_misses(((src.name, old), (dst.name, new)))
        if steady:
            rows.append(ProcessorChange(cpu, ChangeStatus.INFEASIBLE,
                                        f"change {tr.label} on {cpu}: {steady}, so no "
                                        f"change between them can be safe"))
            continue
        if not present[0].policy.is_fixed_priority:
            rows.append(_edf_change(tasks, tr, cpu))
            continue
        t, ok = minimal_offset(tasks)
        if ok:
            reason = (f"change {tr.label} on {cpu}: every deadline is met with new "
                      f"processes released "
                      f"{_fmt(t.delta_ns)} after the request; the change completes "
                      f"within {_fmt(t.latency_ns)}")
            if not t.exact_steps:
                reason += " (work cap: the coarser union bound was used)"
            rows.append(ProcessorChange(cpu, ChangeStatus.FEASIBLE, reason, t, t.delta_ns))
        else:
            rows.append(ProcessorChange(cpu, ChangeStatus.INFEASIBLE,
                                        _miss_reason(t, tr.label, cpu, False), t, None))
    return ModeChangeReport(tr, tuple(rows))


def _edf_change(tasks: list[ChangeTask], tr: ModeTransition, cpu: str) -> ProcessorChange:
    """EDF: the processor-demand test of the transient (:func:`edf_minimal_offset`); a
    feasible change meets every deadline, so each transient response is bounded by the
    deadline."""
    from metah_py.analysis.transient import edf_minimal_offset

    e = edf_minimal_offset(tasks)
    if e.feasible is None:
        return ProcessorChange(cpu, ChangeStatus.NOT_ANALYSED,
                               f"change {tr.label} on {cpu} is not analysed: the EDF "
                               f"demand test passed its work cap (or a mode's utilization "
                               f"is exactly 100%)")
    rows = tuple(TaskTransient(t, t.deadline_ns if e.feasible else None, None)
                 for t in tasks)
    t = Transient(e.delta_ns, rows, True)
    if e.feasible:
        return ProcessorChange(cpu, ChangeStatus.FEASIBLE,
                               f"change {tr.label} on {cpu}: every deadline is met under "
                               f"EDF (processor-demand test of the transient) with new "
                               f"processes released {_fmt(e.delta_ns)} after the request; "
                               f"the change completes within {_fmt(t.latency_ns)} (old "
                               f"jobs finish by their deadlines)", t, e.delta_ns)
    return ProcessorChange(cpu, ChangeStatus.INFEASIBLE,
                           f"change {tr.label} on {cpu}: under EDF the jobs due in a "
                           f"window of {_fmt(e.window_ns)} (starting "
                           f"{_fmt(e.request_offset_ns)} before the request) need "
                           f"{_fmt(e.demand_ns)} even with new processes delayed past the "
                           f"old mode's busy period, so no offset makes the change safe",
                           t, None)


def analyse_mode_changes(system: System, app: Application, preemption: str = "full",
                         modes: tuple[str, ...] | None = None
                         ) -> tuple[ModeChangeReport, ...]:
    """Every transition of ``app`` (both modes among ``modes`` when given); transitions
    between the same two modes (other events) share one analysis."""
    done: dict[tuple[str, str], ModeChangeReport] = {}
    out = []
    for t in app.transitions:
        if modes is not None and not (t.src in modes and t.dst in modes):
            continue
        first = done.get((t.src, t.dst))
        if first is None:
            first = done[(t.src, t.dst)] = analyse_change(system, app, t, preemption)
            out.append(first)
        else:
            label = first.transition.label
            out.append(ModeChangeReport(t, tuple(
                replace(p, reason=p.reason.replace(label, t.label, 1))
                for p in first.processors)))
    return tuple(out)


def transient_rows(p: ProcessorChange) -> tuple[TaskTransient, ...]:
    return () if p.transient is None else p.transient.tasks


def change_json(c: ModeChangeReport) -> dict[str, Any]:
    """One entry of an application's ``mode_changes`` list (``docs/analysis.md``)."""
    t = c.transition
    return {
        "from": t.src,
        "to": t.dst,
        "when": t.event,
        "protocol": PROTOCOL,
        "verdict": c.status.value,
        "latency_ns": c.latency_ns,
        "processors": [
            {
                "name": p.processor,
                "verdict": p.status.value,
                "reason": p.reason,
                "offset_ns": p.offset_ns,
                "latency_ns": p.latency_ns,
                "exact": None if p.transient is None else p.transient.exact_steps,
                "processes": [
                    {"name": r.task.process, "role": r.task.role.value,
                     "deadline_ns": r.task.deadline_ns,
                     "transient_response_ns": r.response_ns,
                     "meets_deadline": r.meets}
                    for r in transient_rows(p)
                ],
            }
            for p in c.processors
        ],
    }
