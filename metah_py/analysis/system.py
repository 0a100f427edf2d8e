"""System-level analysis: a validated :class:`~metah_py.model.System` in, a frozen
:class:`~metah_py.analysis.report.SystemReport` out.

For every application, every mode (a model without modes has one mode, ``default``) and
every processor, this builds the neutral task set (:mod:`.taskset`) and runs the exact
analyses on it; then it analyses every connection and flow of the mode with the
computed response times. Formulas: ``docs/analysis.md``.

Effective execution time of a process in a mode (what one job costs the processor)::

    C_eff = C + 2 * context_switch + dispatch_overhead + sum(transfer_time of its inputs)

where ``C`` is the declared worst-case ``execution_time`` or the sum of the worst-case
times of the process's nodes active in the mode. Context switches are charged twice per
job (in and out), the dispatch once, and every active connection's ``transfer_time`` to
the consumer (LET copies inputs at the consumer's dispatch). Breakdown scaling and
sensitivity scale ``C`` only; the overheads stay fixed.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, replace

from metah_py.analysis import holistic, network
from metah_py.analysis.blocking import Blocking
from metah_py.analysis.breakdown import Breakdown, breakdown
from metah_py.analysis.dataflow import (
    BufferReport,
    FlowReport,
    ProcTiming,
    analyse_connection,
    analyse_flow,
)
from metah_py.analysis.jitter_search import jitter_breakdown, jitter_sensitivity
from metah_py.analysis.limited import Chunks, LimitedEdfResult, LimitedFpResult, Regions
from metah_py.analysis.mode_changes import analyse_mode_changes
from metah_py.analysis.offsets import (
    ADVISORY_JOBS,
    OffsetJudge,
    OffsetMethod,
    offset_responses,
)
from metah_py.analysis.report import (
    AppReport,
    Holistic,
    ModeReport,
    ProcessorReport,
    ProcessReport,
    ResponseKind,
    SystemReport,
)
from metah_py.analysis.scaling import LimitStatus
from metah_py.analysis.schedulers import SCHEDULERS
from metah_py.analysis.sensitivity import MAX_EVALUATIONS, sensitivity
from metah_py.analysis.taskset import Resource, Task, TaskSet
from metah_py.model import Application, Connection, Mode, Process, System, Timing

__all__ = ["SENSITIVITY_DEFAULT_MAX_PROCESSES", "AnalysisConfig", "analyse_system", "chunks_of",
           "mode_tasksets", "node_layout", "regions_of"]

@dataclass(frozen=True, slots=True)
class AnalysisConfig:
    """Options of :func:`analyse_system`."""

    modes: tuple[str, ...] | None = None
    """Analyse only these modes (``None``: all)."""
    sensitivity: bool = True
    advice: bool = True
    breakdown: bool = True
    """Compute the breakdown utilization (``False``: reported as not computed)."""
    preemption: str = "full"
    """``full``: fully preemptive (what ``metah run --isolation process`` runs: one OS
    process per rate group under ``SCHED_FIFO``); ``nodes``: preemption between nodes only
    (one interpreter, ``--isolation none``), analysed with :mod:`.limited` (blocking by the
    longest lower-priority node). Sensitivity is not computed for ``nodes``; the breakdown
    is a verified lower bound."""
    sensitivity_max_processes: int | None = None
    """Compute the sensitivity only on processors with at most this many processes
    (``None``: on every processor). ``metah analyze`` passes
    :data:`SENSITIVITY_DEFAULT_MAX_PROCESSES` unless ``--sensitivity`` is given; a
    processor above it reports its sensitivity as not computed, with the reason
    (:attr:`ProcessorReport.sensitivity_reason`)."""
    sensitivity_evaluations: int = MAX_EVALUATIONS
    """Work cap of the fixed-priority sensitivity search per processor (demand
    evaluations; deterministic). Past it the remaining processes' max exec is "not
    computed"."""
    on_mode: Callable[[str], None] | None = field(default=None, compare=False)
    """Called with ``"app/mode"`` as each mode's analysis starts (progress lines only:
    never part of a result)."""
    on_sensitivity: Callable[[str, int, int], None] | None = field(default=None,
                                                                   compare=False)
    """Called with ``(processor, done, total)`` as the sensitivity of each process is
    settled (the longest part of a big processor's analysis)."""


DEFAULT_MODE = Mode("default", initial=True)

SENSITIVITY_DEFAULT_MAX_PROCESSES = 300
"""``metah analyze`` computes the per-process sensitivity by default on processors of at
most this many processes; above, on request (``--sensitivity``, with progress). Where
the cost stops being "a few times the analysis": measured in-process (RM, periods
1 ms - 1 s, U = 0.7; ``bench/bench_sensitivity.py``) 200 processes 0.3 s, 300 0.6 s, 500
1.7 s, 1,000 ~4.5 s, 2,000 ~11 s, against a command without it of ~0.8 s at 300 processes
(start-up, parse, analysis)."""


@dataclass(frozen=True, slots=True)
class Member:
    """One process active in a mode: its declared times there and its input transfers."""

    process: Process
    declared_worst: int
    declared_best: int
    transfer: int
    """Sum of the transfer times of the process's active input connections."""


def _active(app: Application, mode: Mode, procs: dict[str, Process]) -> list[Member]:
    names = set(mode.processes if mode.processes is not None else app.processes)
    active = [procs[n] for n in app.processes if n in names]
    active_names = {p.name for p in active}
    by_proc: dict[str, set[str]] = {}
    for pname, nname in mode.nodes:
        by_proc.setdefault(pname, set()).add(nname)
    transfer: dict[str, int] = {}
    for c in app.connections:
        if c.src_process in active_names and c.dst_process in active_names:
            transfer[c.dst_process] = transfer.get(c.dst_process, 0) + c.transfer_ns
    out = []
    for p in active:
        t = p.declared_time(frozenset(by_proc[p.name]) if p.name in by_proc else None)
        assert t is not None and p.period_ns is not None, "analyse a validated model only"
        out.append(Member(p, t.worst, t.best_or_worst, transfer.get(p.name, 0)))
    return out


def mode_tasksets(system: System, app: Application, mode: Mode
                  ) -> dict[str, tuple[TaskSet, list[Member]]]:
    """Per processor (declaration order) the task set of ``mode`` and its members."""
    procs = system.process_map()
    processors = system.processor_map()
    members = _active(app, mode, procs)
    out: dict[str, tuple[TaskSet, list[Member]]] = {}
    for cpu in system.processors:
        on_cpu = [m for m in members if app.processor_of(m.process.name) == cpu.name]
        if not on_cpu:
            continue
        proc = processors[cpu.name]
        per_job = 2 * proc.context_switch_ns + proc.dispatch_overhead_ns
        tasks = []
        for m in on_cpu:
            p = m.process
            assert p.period_ns is not None
            deadline = p.effective_deadline_ns
            assert deadline is not None
            tasks.append(Task(p.name, p.period_ns, deadline, m.declared_worst,
                              per_job + m.transfer, min(m.declared_best, m.declared_worst),
                              p.offset_ns, p.priority, p.jitter_ns))
        names = {t.name for t in tasks}
        resources = tuple(
            Resource(d.name, tuple((a.process, a.critical_ns) for a in d.accesses
                                   if a.process in names))
            for d in system.shared if any(a.process in names for a in d.accesses))
        out[cpu.name] = (TaskSet(tuple(tasks), proc.scheduling, (), resources), on_cpu)
    return out


def analyse_system(system: System, config: AnalysisConfig | None = None) -> SystemReport:
    cfg = config or AnalysisConfig()
    apps = []
    # Modes that share a processor's task set share its analysis, and connections whose
    # two ends keep their timing share theirs (a translated robot's FSA states often
    # differ in a few nodes only): every entry is a pure function of its key.
    memo: Memo = {}
    for app in system.applications:
        modes = app.modes or (DEFAULT_MODE,)
        reports = []
        for m in modes:
            if cfg.modes is None or m.name in cfg.modes:
                if cfg.on_mode is not None:
                    cfg.on_mode(f"{app.name}/{m.name}")
                reports.append(_mode(system, app, m, cfg, memo))
        analysed = tuple(r.name for r in reports)
        changes = analyse_mode_changes(system, app, cfg.preemption, analysed)
        apps.append(AppReport(app.name, tuple(reports), changes))
    return SystemReport(tuple(apps))


def chunks_of(member: Member, mode: Mode) -> list[int]:
    """The non-preemptive regions of one job of ``member`` in ``mode`` when preemption
    happens between nodes only: its active nodes' worst-case times (one region, the whole
    execution time, for a process without nodes)."""
    p = member.process
    if p.nodes is None or not p.preemptible:
        return [member.declared_worst]
    listed = {n for q, n in mode.nodes if q == p.name}
    return [n.time.worst for n in p.nodes if not listed or n.name in listed]


def node_layout(member: Member, mode: Mode) -> list[tuple[int, bool]]:
    """The stretches of one job of ``member`` in ``mode`` as ``(worst time,
    non-preemptive)``: its active nodes, or one stretch (``preemptible => false``: one
    non-preemptive stretch). What the simulator runs (:func:`.simulate.simulate`)."""
    p = member.process
    if not p.preemptible:
        return [(member.declared_worst, True)]
    if p.nodes is None:
        return [(member.declared_worst, False)]
    listed = {n for q, n in mode.nodes if q == p.name}
    return [(n.time.worst, not n.preemptible) for n in p.nodes
            if not listed or n.name in listed]


def regions_of(members: list[Member], mode: Mode) -> Regions | None:
    """With full preemption: the non-preemptive regions of each member's jobs
    (``preemptible => false`` on the process, or on some of its active nodes), ``None``
    when every member is fully preemptive. A non-preemptive process is one region; a
    non-preemptive node is one region (preemption is possible at the boundary with the
    next node)."""
    longest: list[int] = []
    last: list[int] = []
    for m in members:
        p = m.process
        if not p.preemptible:
            longest.append(m.declared_worst)
            last.append(m.declared_worst)
            continue
        listed = {n for q, n in mode.nodes if q == p.name}
        nodes = [n for n in p.nodes or () if not listed or n.name in listed]
        np_times = [n.time.worst for n in nodes if not n.preemptible]
        longest.append(max(np_times, default=0))
        last.append(nodes[-1].time.worst if nodes and not nodes[-1].preemptible else 0)
    if not any(longest):
        return None
    return Regions(tuple(longest), tuple(last))


MAX_HOLISTIC_ITERATIONS = 1000
"""Cap of the holistic fixed-point iteration (each step one analysis of the mode)."""
JITTER_LIMIT = 64
"""The iteration stops as diverging when a release jitter passes this many times the
longest period of the application (the response bounds are reported unbounded)."""


Memo = dict[tuple[object, ...], "ProcessorReport | BufferReport"]
"""Results shared between the modes of one :func:`analyse_system` call, keyed by
everything they depend on."""


def _mode(system: System, app: Application, mode: Mode, cfg: AnalysisConfig,
          memo: Memo | None = None) -> ModeReport:
    """One mode; with event-triggered processes (``released_by``) the holistic fixed point
    of Tindell & Clark (1994): start with no release jitter, analyse every processor and
    bus, set each event-triggered process's jitter to the latest delivery of its trigger
    (measured from the arrival of the chain's time-triggered head), repeat until nothing
    changes. Jitters only grow, so the iterates rise to the least fixed point, which is a
    safe bound. If it is not reached (a jitter past :data:`JITTER_LIMIT` periods, an
    unbounded delivery, or :data:`MAX_HOLISTIC_ITERATIONS`), every response of the mode is
    reported unbounded: an iterate below the fixed point would be optimistic."""
    heads = holistic.event_triggered(system, app, mode)
    if not heads:
        return _mode_once(system, app, mode, cfg, memo=memo)[0]
    quick = replace(cfg, sensitivity=False, advice=False, breakdown=False)
    procs = system.process_map()
    limit = JITTER_LIMIT * max((procs[n].period_ns or 0) for n in app.processes)
    jitter = dict.fromkeys(heads, 0)
    iterations = 0
    converged = False
    while iterations < MAX_HOLISTIC_ITERATIONS:
        iterations += 1
        _rep, timing, delivery = _mode_once(holistic.with_releases(system, heads, jitter),
                                            app, mode, quick)
        new = holistic.next_jitter(app, heads, timing, delivery)
        if new is None:
            break
        new = {k: max(v, jitter[k]) for k, v in new.items()}
        if new == jitter:
            converged = True
            break
        jitter = new
        if any(j > limit for j in jitter.values()):
            break  # diverging: report unbounded
    final, _t, _d = _mode_once(holistic.with_releases(system, heads, jitter), app, mode, cfg,
                               unbounded=not converged)
    return replace(final, holistic=Holistic(iterations, converged,
                                            tuple(sorted(jitter.items()))))


def _mode_once(system: System, app: Application, mode: Mode, cfg: AnalysisConfig,
               unbounded: bool = False, memo: Memo | None = None
               ) -> tuple[ModeReport, dict[str, ProcTiming],
                          dict[tuple[str, str, str], network.Delivery]]:
    sets = mode_tasksets(system, app, mode)
    cpu_reports: dict[str, ProcessorReport] = {}
    timing: dict[str, ProcTiming] = {}
    for cpu_name, (ts, members) in sets.items():
        chunks: Chunks | None = ([chunks_of(m, mode) for m in members]
                                 if cfg.preemption == "nodes" else regions_of(members, mode))
        # the report depends on the task set only (names and priorities come with it)
        key = ("processor", cpu_name, ts) if chunks is None and memo is not None else None
        hit = memo.get(key) if key is not None and memo is not None else None
        if isinstance(hit, ProcessorReport):
            rep = hit
        else:
            rep = _processor(system, cpu_name, ts, members, cfg, chunks)
            if key is not None and memo is not None:
                memo[key] = rep
        if unbounded:
            rep = holistic.unbounded(rep)
        cpu_reports[cpu_name] = rep
        for pr in rep.processes:
            timing[pr.name] = ProcTiming(pr.period_ns, pr.deadline_ns, pr.offset_ns,
                                         pr.best_effective_ns, pr.response_time_ns)
    procs = system.process_map()
    bus_results, delivery = network.analyse_buses(system, app, timing)
    buffers: dict[str, list[BufferReport]] = {c: [] for c in cpu_reports}
    by_conn: dict[tuple[str, str, str, str], BufferReport] = {}
    for c in app.connections:
        if c.src_process not in timing or c.dst_process not in timing:
            continue
        seen = network.producer_timing(app, c, timing, delivery)
        ckey = ("connection", c, seen[c.src_process], seen[c.dst_process])
        got = memo.get(ckey) if memo is not None else None
        if isinstance(got, BufferReport):
            br = got
        else:
            br = _connection(c, procs, seen)
            if memo is not None:
                memo[ckey] = br
        if c.timing is Timing.DELAYED and seen[c.src_process].deadline_ns != \
                timing[c.src_process].deadline_ns:
            br = replace(br, publication_ns=seen[c.src_process].deadline_ns)
        by_conn[(c.src_process, c.src_port, c.dst_process, c.dst_port)] = br
        cpu = app.processor_of(c.dst_process)
        if cpu in buffers:
            buffers[cpu].append(br)
    flows: dict[str, list[FlowReport]] = {c: [] for c in cpu_reports}
    inactive: list[tuple[str, tuple[str, ...]]] = []
    for f in app.flows:
        keys = [(s.src_process, s.src_port, s.dst_process, s.dst_port) for s in f.steps]
        if not all(k in by_conn for k in keys):
            names = [f.steps[0].src_process] + [s.dst_process for s in f.steps]
            inactive.append((f.name, tuple(dict.fromkeys(n for n in names
                                                         if n not in timing))))
            continue
        last = f.steps[-1].dst_process
        chain = [timing[f.steps[0].src_process]] + [timing[s.dst_process] for s in f.steps]
        fr = analyse_flow(f, [by_conn[k] for k in keys], chain)
        cpu = app.processor_of(last)
        if cpu in flows:
            flows[cpu].append(fr)
    final = tuple(
        replace(r, connections=tuple(buffers[name]), flows=tuple(flows[name]))
        for name, r in cpu_reports.items()
    )
    return (ModeReport(mode.name, mode.initial or not app.modes, final, tuple(inactive),
                       bus_results), timing, delivery)


def _connection(c: Connection, procs: dict[str, Process],
                timing: dict[str, ProcTiming]) -> BufferReport:
    dst = procs[c.dst_process].port(c.dst_port)
    src = procs[c.src_process].port(c.src_port)
    assert dst is not None and src is not None
    return analyse_connection(c, dst.kind, dst.queue_size, dst.overflow or src.overflow,
                              timing[c.src_process], timing[c.dst_process])


def _processor(system: System, cpu_name: str, ts: TaskSet, members: list[Member],
               cfg: AnalysisConfig, chunks: Chunks | None = None) -> ProcessorReport:
    cpu = system.processor_map()[cpu_name]
    sched = SCHEDULERS[ts.policy]
    if not cfg.breakdown:
        bd = Breakdown(ts.policy, LimitStatus.CAP, None, None, ts.utilization, None, None,
                       None, exact=False)
    else:
        # the policy-level entry points: the scheduler's, "not computed" with jitter
        bd = breakdown(ts) if chunks is None else sched.limited_breakdown(ts, chunks)
    # Sensitivity is a fully preemptive search: not computed with preemption between
    # nodes only (it would be optimistic there).
    on_task = None
    if cfg.on_sensitivity is not None:
        report_to = cfg.on_sensitivity

        def on_task(done: int, total: int) -> None:
            report_to(cpu_name, done, total)

    too_big = cfg.sensitivity_max_processes is not None and \
        len(ts.tasks) > cfg.sensitivity_max_processes
    wanted = cfg.sensitivity and chunks is None and not too_big
    sens_reason = (None if wanted else "skipped" if not cfg.sensitivity else
                   "preemption" if chunks is not None else "size")
    sens_all = (sensitivity(ts, max_evaluations=cfg.sensitivity_evaluations,
                            on_task=on_task)
                if wanted else None)
    # Offsets: the exact responses of the offset pattern where it can be simulated
    # exactly (fixed priority, fully preemptive, no jitter or shared data), else the
    # synchronous analysis stands (a safe bound); the report says which. Breakdown and
    # sensitivity then search the exact offset verdict when the pattern is small, and
    # are otherwise the synchronous ones (lower bounds).
    offsets = offset_responses(ts, nonpreemptive=chunks is not None)
    if offsets.method is OffsetMethod.EXACT_SIMULATION:
        small = (offsets.jobs or 0) <= ADVISORY_JOBS
        judge = OffsetJudge()
        if cfg.breakdown:
            bd = jitter_breakdown(ts, judge=judge) if small else replace(bd, exact=False)
        if sens_all is not None:
            sens_all = (jitter_sensitivity(ts, judge=judge) if small else
                        tuple(replace(x, exact=False) for x in sens_all))
            if not judge.exact:
                sens_all = tuple(replace(x, exact=False) for x in sens_all)
        if not judge.exact:
            bd = replace(bd, exact=False)
    elif offsets.method is OffsetMethod.OFFSET_TRANSACTIONS:
        # tighter responses than the synchronous ones: the synchronous limits are
        # lower bounds of the real ones
        bd = replace(bd, exact=False)
        if sens_all is not None:
            sens_all = tuple(replace(x, exact=False) for x in sens_all)
    sens = {s.task: s for s in sens_all} if sens_all is not None else {}
    why = sched.explain(ts, advice=cfg.advice, cuts=wanted,
                        scaling=bd if chunks is None and cfg.breakdown else None,
                        sensitivities=sens_all)
    responses = sched.responses(ts, why)
    limited: LimitedFpResult | LimitedEdfResult | None = None
    feasible = why.schedulable
    if chunks is not None:
        # preemption between nodes only: the limited-preemptive bounds replace the
        # fully preemptive ones (rank and explanation kept)
        lim = sched.limited(ts, chunks)
        limited, feasible = lim.result, lim.feasible
        for name, (bound, kind) in lim.responses.items():
            cause = (lim.blockers or {}).get(name, Blocking(lim.blocking_ns[name]))
            responses[name] = replace(responses[name], response_ns=bound, kind=kind,
                                      blocking=replace(cause,
                                                       blocking_ns=lim.blocking_ns[name]))
    if offsets.method in (OffsetMethod.EXACT_SIMULATION, OffsetMethod.OFFSET_TRANSACTIONS):
        for name, exact, _ in offsets.responses:
            responses[name] = replace(responses[name], response_ns=exact,
                                      kind=ResponseKind.COMPUTED)
        feasible = all(responses[t.name].response_ns is not None and
                       responses[t.name].response_ns <= t.deadline_ns  # type: ignore[operator]
                       for t in ts.tasks)
    processes = []
    for m, task in zip(members, ts.tasks, strict=True):
        p = m.process
        row = responses[task.name]
        resp, rank, detail, kind = row.response_ns, row.rank, row.detail, row.kind
        s = sens.get(task.name)
        if s is None:
            sens_status = "skipped"
        elif s.status is LimitStatus.CAP:
            sens_status = "not_computed"
        elif s.max_wcet_ns is None:
            sens_status = "none"
        else:
            sens_status = "exact" if s.exact else "lower_bound"
        processes.append(ProcessReport(
            name=p.name,
            period_ns=task.period_ns,
            deadline_ns=task.deadline_ns,
            offset_ns=task.offset_ns,
            jitter_ns=task.jitter_ns,
            execution_time_ns=task.wcet_ns,
            best_execution_time_ns=task.bcet_ns if task.bcet_ns is not None else task.wcet_ns,
            overhead_ns=task.overhead_ns,
            effective_execution_time_ns=task.cost_ns,
            priority=rank,
            declared_priority=p.priority,
            response_time_ns=resp,
            slack_ns=None if resp is None else task.deadline_ns - resp,
            schedulable=resp is not None and resp <= task.deadline_ns,
            max_execution_time_ns=None if s is None else s.max_wcet_ns,
            sensitivity_exact=(True if s is None else s.exact) if chunks is None else False,
            detail=detail,
            response_kind=kind,
            sensitivity_status=sens_status,
            blocking_ns=row.blocking.blocking_ns,
            blocking_resource=row.blocking.resource,
            blocker=row.blocking.blocker,
        ))
    return ProcessorReport(
        name=cpu_name,
        policy=cpu.scheduling,
        context_switch_ns=cpu.context_switch_ns,
        dispatch_overhead_ns=cpu.dispatch_overhead_ns,
        utilization=why.utilization,
        breakdown=bd,
        feasible=feasible,
        processes=tuple(processes),
        connections=(),
        flows=(),
        explanation=why,
        preemption="nodes" if chunks is not None and not isinstance(chunks, Regions)
        else "full",
        limited=limited,
        protocol=cpu.protocol,
        offsets=offsets,
        sensitivity_reason=sens_reason,
        sensitivity_max_processes=cfg.sensitivity_max_processes,
    )

