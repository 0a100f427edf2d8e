"""From a validated model to the :class:`~metah_py.runtime.spec.ApplicationSpec` the
runtime executes, with everything timing-related taken from :mod:`metah_py.analysis`:

* the priority order of every processor (:func:`~metah_py.analysis.taskset.priority_order`
  over all the application's processes on it: RM, DM or declared priorities; under EDF the
  analysis' tie-break order);
* per connection, the analysed buffer slots, queue capacity and data ages
  (:func:`~metah_py.analysis.system.analyse_system`, every mode), and per mode the
  analysed worst-case responses for both ways of running it: fully preemptive
  (``--isolation process``) and limited-preemptive (``--isolation none``).
"""

from __future__ import annotations

from fractions import Fraction
from math import gcd

from metah_py.analysis.dataflow import BufferReport
from metah_py.analysis.mode_changes import ModeChangeReport, transient_rows
from metah_py.analysis.report import ModeReport
from metah_py.analysis.system import DEFAULT_MODE, AnalysisConfig, analyse_system
from metah_py.analysis.taskset import Task, priority_order
from metah_py.model import Application, PortKind, Process, System, Timing
from metah_py.runtime.spec import (
    AnalysedMode,
    AnalysedProcess,
    ApplicationSpec,
    ChangeProcess,
    ChangeProcessor,
    ConnectionSpec,
    LockSpec,
    ModeSpec,
    NodeSpec,
    PortSpec,
    ProcessorSpec,
    ProcessSpec,
    TransitionSpec,
)

__all__ = ["build_application", "find_application", "settle_bound"]


def find_application(system: System, name: str | None) -> Application:
    """The application called ``name`` (the only/first one when ``None``)."""
    if name is None:
        if not system.applications:
            raise KeyError("the model has no application")
        return system.applications[0]
    for a in system.applications:
        if a.name == name:
            return a
    raise KeyError(f"no application {name!r} (applications: "
                   f"{', '.join(a.name for a in system.applications)})")


def _ranks(system: System, app: Application) -> dict[str, int]:
    procs = system.process_map()
    out: dict[str, int] = {}
    for cpu in system.processors:
        members = [procs[n] for n in app.processes if app.processor_of(n) == cpu.name]
        if not members:
            continue
        tasks = [Task(p.name, p.period_ns or 1, p.effective_deadline_ns or 1, 0,
                      priority=p.priority) for p in members]
        for rank, idx in enumerate(priority_order(tasks, cpu.scheduling)):
            out[members[idx].name] = rank
    return out


def _nodes(p: Process) -> tuple[NodeSpec, ...]:
    if p.nodes is None:
        t = p.execution_time
        assert t is not None
        return (NodeSpec(p.name, t.worst, t.best, p.implementation),)
    return tuple(NodeSpec(n.name, n.time.worst, n.time.best, n.implementation,
                          preemptible=n.preemptible)
                 for n in p.nodes)


def _locks(system: System, app: Application, ranks: dict[str, int]
           ) -> dict[str, tuple[LockSpec, ...]]:
    """Per process, the shared data it locks with the object's ceiling: the best rank of
    its users on the same processor (validation keeps one object on one processor)."""
    out: dict[str, list[LockSpec]] = {}
    for d in system.shared:
        users = [a for a in d.accesses if a.process in ranks]
        for a in users:
            cpu = app.processor_of(a.process)
            ceiling = min(ranks[u.process] for u in users
                          if app.processor_of(u.process) == cpu)
            out.setdefault(a.process, []).append(LockSpec(d.name, a.critical_ns, ceiling))
    return {k: tuple(v) for k, v in out.items()}


def _analysed(report_modes: tuple[ModeReport, ...], isolation: str) -> list[AnalysedMode]:
    out = []
    for m in report_modes:
        procs = []
        cpus = []
        for cpu in m.processors:
            cpus.append((cpu.name, cpu.feasible))
            for pr in cpu.processes:
                procs.append(AnalysedProcess(pr.name, pr.response_time_ns,
                                             pr.execution_time_ns, pr.blocking_ns,
                                             pr.schedulable))
        out.append(AnalysedMode(m.name, isolation, tuple(cpus), tuple(procs)))
    return out


SETTLE_STEPS = 1_000_000
"""Fixed-point steps allowed for :func:`settle_bound` (past them: ``None``)."""


def _busy(tasks: list[Task], base: int = 0) -> int | None:
    """The least ``w >= base`` with ``w = base + sum ceil((w + J) / T) C`` (``None``:
    utilization of ``tasks`` at least 1, no fixed point). With utilization below 1 the
    iteration converges (Lehoczky 1990's busy period)."""
    if sum(Fraction(t.cost_ns, t.period_ns) for t in tasks) >= 1:
        return None
    w = base + sum(t.cost_ns for t in tasks)
    for _ in range(SETTLE_STEPS):
        nxt = base + sum(-(-(w + t.jitter_ns) // t.period_ns) * t.cost_ns for t in tasks)
        if nxt == w:
            return w
        w = nxt
    return None


def settle_bound(old: list[Task], new: list[Task]) -> int | None:
    """An upper bound on any busy period of a processor that contains an instant after
    a change from the task set ``old`` to ``new`` (``None`` when a mode's utilization is
    at least 1). A busy period starts idle; if it starts before the request, the part
    before it holds only old-mode work, so it is an old-mode busy period prefix, at most
    ``L_old`` long, and at most ``L_old`` of old-mode work is released in it; from then
    on at most ``ceil((w + J) / T)`` jobs of each new-mode task (unchanged processes are
    counted on both sides: safe). So its length is at most the least ``w = L_old + sum
    over new ceil((w + J) / T) C``; one starting after the request is a new-mode busy
    period, shorter."""
    l_old = _busy(old) if old else 0
    if l_old is None:
        return None
    return _busy(new, l_old) if new else l_old


def _union(system: System, app: Application, src: str, dst: str) -> dict[str, int | None]:
    """Per processor, :func:`settle_bound` from mode ``src``'s tasks to ``dst``'s."""
    from metah_py.analysis.system import mode_tasksets

    a, b = app.mode(src), app.mode(dst)
    assert a is not None and b is not None
    sets_a = {k: v[0] for k, v in mode_tasksets(system, app, a).items()}
    sets_b = {k: v[0] for k, v in mode_tasksets(system, app, b).items()}
    return {cpu: settle_bound(list(sets_a[cpu].tasks) if cpu in sets_a else [],
                              list(sets_b[cpu].tasks) if cpu in sets_b else [])
            for cpu in set(sets_a) | set(sets_b)}


def _changes(system: System, app: Application, reports: tuple[ModeChangeReport, ...],
             isolation: str) -> list[tuple[ModeChangeReport, tuple[ChangeProcessor, ...]]]:
    out = []
    for c in reports:
        settle = _union(system, app, c.transition.src, c.transition.dst)
        rows = tuple(
            ChangeProcessor(p.processor, isolation, p.status.value, p.offset_ns,
                            p.latency_ns,
                            tuple(ChangeProcess(r.task.process, r.task.role.value,
                                                r.response_ns)
                                  for r in transient_rows(p)),
                            p.reason, settle.get(p.processor))
            for p in c.processors)
        out.append((c, rows))
    return out


def _transitions(system: System, app: Application, full: tuple[ModeChangeReport, ...],
                 limited: tuple[ModeChangeReport, ...]) -> tuple[TransitionSpec, ...]:
    """Every declared transition (model order) with its analysis for both ways of
    running it: ``process`` (fully preemptive) and ``none`` (preemption between nodes)."""
    lim = {id_of(c): rows for c, rows in _changes(system, app, limited, "none")}
    out = []
    for c, rows in _changes(system, app, full, "process"):
        t = c.transition
        out.append(TransitionSpec(t.src, t.dst, t.process, t.port, t.span.line,
                                  t.span.col, rows + lim.get(id_of(c), ())))
    return tuple(out)


def id_of(c: ModeChangeReport) -> tuple[str, str, str, str, int, int]:
    t = c.transition
    return (t.src, t.dst, t.process, t.port, t.span.line, t.span.col)


def build_application(system: System, app_name: str | None = None) -> ApplicationSpec:
    """The runtime's view of one application of a validated model."""
    app = find_application(system, app_name)
    procs = system.process_map()
    ranks = _ranks(system, app)
    full = analyse_system(system, AnalysisConfig(sensitivity=False, advice=False,
                                                 breakdown=False))
    limited = analyse_system(system, AnalysisConfig(sensitivity=False, advice=False,
                                                    breakdown=False, preemption="nodes"))
    rep_full = next(a for a in full.applications if a.name == app.name)
    rep_lim = next(a for a in limited.applications if a.name == app.name)
    overhead: dict[str, int] = {}
    buffers: dict[tuple[str, str, str, str], list[BufferReport]] = {}
    for m in rep_full.modes:
        for cpu in m.processors:
            for pr in cpu.processes:
                overhead[pr.name] = max(overhead.get(pr.name, 0), pr.overhead_ns)
            for b in cpu.connections:
                c = b.connection
                buffers.setdefault((c.src_process, c.src_port, c.dst_process, c.dst_port),
                                   []).append(b)
    cpus_used = {app.processor_of(n) for n in app.processes}
    processors = tuple(ProcessorSpec(c.name, c.scheduling.value, c.context_switch_ns,
                                     c.dispatch_overhead_ns, c.protocol.value)
                       for c in system.processors if c.name in cpus_used)
    locks = _locks(system, app, ranks)
    processes = []
    for name in app.processes:
        p = procs[name]
        assert p.period_ns is not None and p.effective_deadline_ns is not None
        bound = app.processor_of(name)
        assert bound is not None
        processes.append(ProcessSpec(
            name=name, processor=bound, period_ns=p.period_ns,
            deadline_ns=p.effective_deadline_ns, offset_ns=p.offset_ns, rank=ranks[name],
            nodes=_nodes(p),
            ports=tuple(PortSpec(x.name, x.direction.value, x.kind.value, x.type)
                        for x in p.ports),
            has_nodes=p.nodes is not None, overhead_ns=overhead.get(name, 0),
            on_overrun=(p.on_overrun.value if p.on_overrun else "log"),
            on_miss=(p.on_miss.value if p.on_miss else "log"),
            preemptible=p.preemptible, locks=locks.get(name, ())))
    connections = []
    for c in app.connections:
        src, dst = procs[c.src_process], procs[c.dst_process]
        sp, dp = src.port(c.src_port), dst.port(c.dst_port)
        assert sp is not None and dp is not None and src.period_ns and dst.period_ns
        reps = buffers.get((c.src_process, c.src_port, c.dst_process, c.dst_port), [])
        event = dp.kind is PortKind.EVENT_DATA
        declared = c.queue_size if c.queue_size is not None else dp.queue_size
        needed = [b.queue_needed for b in reps]
        capacity = declared if declared is not None else (
            max(x for x in needed if x is not None)
            if needed and all(x is not None for x in needed) else None)
        slots = [b.slots for b in reps]
        policy = c.overflow or dp.overflow or sp.overflow
        maxes = [b.max_age_ns for b in reps]
        connections.append(ConnectionSpec(
            c.src_process, c.src_port, c.dst_process, c.dst_port, c.timing.value,
            dp.kind.value,
            0 if event or not slots or any(x is None for x in slots)
            else max(x for x in slots if x is not None),
            capacity if event else None,
            policy.value if policy else "drop_oldest",
            any(b.overflow for b in reps),
            min((b.min_age_ns for b in reps), default=0),
            None if not reps or any(x is None for x in maxes)
            else max(x for x in maxes if x is not None),
            gcd(src.period_ns, dst.period_ns) if c.timing is Timing.DELAYED else None,
            max((b.publication_ns for b in reps if b.publication_ns is not None),
                default=None)))
    modes = tuple(ModeSpec(m.name, m.initial or not app.modes,
                           tuple(n for n in app.processes
                                 if m.processes is None or n in m.processes),
                           tuple(m.nodes))
                  for m in (app.modes or (DEFAULT_MODE,)))
    analysis = tuple(_analysed(rep_full.modes, "process") + _analysed(rep_lim.modes, "none"))
    return ApplicationSpec(app.name, system.path, processors, tuple(processes),
                           tuple(connections), modes, analysis,
                           _transitions(system, app, rep_full.mode_changes,
                                        rep_lim.mode_changes))
