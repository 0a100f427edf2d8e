"""Model checks: ``validate(system) -> list[Diagnostic]``, every problem in one pass.

Each check is a small function over the model; none stops at the first problem.
Analyses run only on a model for which :func:`validate` found no error.
"""

from __future__ import annotations

from collections import defaultdict
from collections.abc import Iterable, Mapping

from metah_py import codes
from metah_py.diagnostics import Diagnostic, Diagnostics, Span, did_you_mean
from metah_py.lang.times import format_time
from metah_py.model import (
    Application,
    Connection,
    LockProtocol,
    ModeTransition,
    PortDirection,
    PortKind,
    Process,
    Scheduling,
    System,
    Timing,
)
from metah_py.model.policy import priority_keys
from metah_py.perf import gc_paused
from metah_py.validate.synth import check_application as _synth_application
from metah_py.validate.synth import exclusive_options

__all__ = ["validate"]


def validate(system: System) -> list[Diagnostic]:
    with gc_paused():
        return _validate(system)


def _validate(system: System) -> list[Diagnostic]:
    diags = Diagnostics()
    _names(system, diags)
    types = {t.name for t in system.types}
    for proc in system.processes:
        _process(proc, types, diags)
    procs = system.process_map()
    processors = system.processor_map()
    for bus in system.buses:
        if bus.bandwidth_bps is None or bus.bandwidth_bps <= 0:
            diags.error(bus.attr_spans.get("bandwidth", bus.span), codes.BUS_BANDWIDTH,
                        f"bus '{bus.name}' needs 'bandwidth => N;' (bit/s, N > 0)")
    _shared(system, diags)
    for app in system.applications:
        _shared_app(app, system, diags)
        _application(app, procs, processors, diags)
        _synth_application(app, procs, processors, diags)
        _buses(app, system, diags)
        _event_triggered(app, procs, diags)
        _apart(app, procs, diags)
    # a problem found through two applications is reported once
    return list(dict.fromkeys(diags.items))


def _shared(system: System, diags: Diagnostics) -> None:
    """Shared data: every access names a process once, with a critical section no longer
    than the process's worst-case execution time."""
    procs = system.process_map()
    for d in system.shared:
        seen: dict[str, Span] = {}
        for a in d.accesses:
            if a.process in seen:
                diags.error(a.span, codes.SHARED_TWICE,
                            f"process '{a.process}' is listed twice in the accesses of "
                            f"shared data '{d.name}' (first at line {seen[a.process].line}); "
                            f"give its longest critical section once")
                continue
            seen[a.process] = a.span
            p = procs.get(a.process)
            if p is None:
                diags.error(a.span, codes.UNRESOLVED,
                            f"unknown process '{a.process}' in the accesses of shared data "
                            f"'{d.name}'{did_you_mean(a.process, procs)}")
                continue
            t = p.declared_time()
            if t is not None and a.critical_ns > t.worst:
                diags.error(a.span, codes.CRITICAL_ABOVE_EXEC,
                            f"critical section of '{a.process}' on '{d.name}' "
                            f"({format_time(a.critical_ns)}) is longer than its worst-case "
                            f"execution time ({format_time(t.worst)}): the section is part "
                            f"of the job's execution")


def _shared_app(app: Application, system: System, diags: Diagnostics) -> None:
    """Shared data in one application: its processes are on one processor (no
    multiprocessor locking protocol is analysed), and that processor bounds the
    blocking (``protocol => priority_ceiling | immediate_ceiling``)."""
    members = set(app.members)
    processors = system.processor_map()
    known = system.process_map()
    for d in system.shared:
        by_cpu: dict[str, list[str]] = {}
        for a in d.accesses:
            if a.process in members and a.process in known:
                cpu = app.processor_of(a.process)
                if cpu is not None and cpu in processors and \
                        a.process not in by_cpu.get(cpu, []):
                    by_cpu.setdefault(cpu, []).append(a.process)
        if len(by_cpu) > 1:
            where = ", ".join(f"{', '.join(ps)} on '{c}'" for c, ps in by_cpu.items())
            diags.error(d.span, codes.SHARED_ACROSS_PROCESSORS,
                        f"shared data '{d.name}' is locked from two processors in "
                        f"application '{app.name}' ({where}); no multiprocessor locking "
                        f"protocol is analysed: put its processes on one processor or "
                        f"exchange the data through connections")
            continue
        for cpu_name, users in by_cpu.items():
            proc = processors[cpu_name]
            if len(users) < 2 or proc.protocol is not LockProtocol.NONE:
                continue
            holder, waiter = _inversion_pair(users, system, proc.scheduling)
            diags.error(
                proc.attr_spans.get("protocol", d.span), codes.PRIORITY_INVERSION,
                f"shared data '{d.name}' is locked by {', '.join(users)} on processor "
                f"'{cpu_name}', whose protocol is none: while {holder} holds it, any "
                f"process that outranks {holder} but not {waiter} can run for as long as "
                f"it is released, and {waiter} waits all that time (unbounded priority "
                f"inversion, no bound exists); declare 'protocol => priority_ceiling;' "
                f"or 'protocol => immediate_ceiling;' on processor '{cpu_name}'")


def _inversion_pair(users: list[str], system: System, policy: Scheduling) -> tuple[str, str]:
    """(lowest, highest) of ``users`` by the processor's priority order (EDF: by
    deadline), for the message."""
    procs = system.process_map()
    ps = [procs[u] for u in users]
    keys = priority_keys(policy, [p.period_ns or 0 for p in ps],
                         [p.effective_deadline_ns or 0 for p in ps],
                         [p.priority for p in ps])
    order = sorted(range(len(ps)), key=keys.__getitem__)
    return users[order[-1]], users[order[0]]


def _apart(app: Application, procs: Mapping[str, Process], diags: Diagnostics) -> None:
    """``apart (p, q, ...);``: two or more distinct processes of the application; those
    already bound sit on pairwise different processors (``metah allocate`` places the
    others accordingly)."""
    members = set(app.members)
    for ap in app.apart:
        for name in ap.processes:
            if name not in members:
                code = codes.UNRESOLVED if name not in procs else codes.NOT_IN_APPLICATION
                diags.error(ap.ref_spans.get(name, ap.span), code,
                            f"apart names process '{name}', which is not in application "
                            f"'{app.name}'{did_you_mean(name, sorted(members))}")
        distinct = list(dict.fromkeys(ap.processes))
        if len(distinct) < len(ap.processes):
            dup = next(n for n in ap.processes if ap.processes.count(n) > 1)
            diags.error(ap.ref_spans.get(dup, ap.span), codes.APART_TOO_FEW,
                        f"apart lists '{dup}' twice")
        elif len(distinct) < 2:
            diags.error(ap.span, codes.APART_TOO_FEW,
                        "apart needs two or more distinct processes (replicas to keep on "
                        "different processors)")
        seen: dict[str, str] = {}
        for name in distinct:
            cpu = app.processor_of(name) if name in members else None
            if cpu is None:
                continue
            if cpu in seen:
                diags.error(ap.ref_spans.get(name, ap.span), codes.APART_SHARED,
                            f"processes '{seen[cpu]}' and '{name}' must be apart but are "
                            f"both bound to processor '{cpu}'")
            else:
                seen[cpu] = name


def _event_triggered(app: Application, procs: Mapping[str, Process],
                     diags: Diagnostics) -> None:
    """``released_by => PORT;`` (docs/distribution.md, "Event-triggered chains"): the port
    is an in port fed by exactly one connection of the application, whose producer has the
    same period; the process's connections are sampled (its releases are not on a time
    grid, so LET and immediate do not apply); it declares no offset or jitter of its own
    (both come from its trigger); following triggers reaches a time-triggered process."""
    members = set(app.members)
    trigger: dict[str, str] = {}
    for name in app.members:
        p = procs.get(name)
        if p is None or p.released_by is None:
            continue
        at = p.attr_spans.get("released_by", p.span)
        port = p.port(p.released_by)
        if port is None or port.direction is not PortDirection.IN:
            ins = [q.name for q in p.ports if q.direction is PortDirection.IN]
            diags.error(at, codes.RELEASED_BY_PORT,
                        f"process '{p.name}' has no in port '{p.released_by}' to be released "
                        f"by{did_you_mean(p.released_by, ins)}")
            continue
        feeds = [c for c in app.connections
                 if c.dst_process == p.name and c.dst_port == p.released_by]
        if len(feeds) != 1:
            diags.error(at, codes.RELEASED_BY_SOURCE,
                        f"in application '{app.name}', {len(feeds)} connections feed "
                        f"'{p.name}.{p.released_by}'; an event-triggered process is released "
                        "by exactly one")
            continue
        src = procs.get(feeds[0].src_process)
        if src is None or src.name not in members:
            continue
        trigger[p.name] = src.name
        if src.period_ns is not None and p.period_ns != src.period_ns:
            diags.error(p.attr_spans.get("period", at), codes.RELEASED_BY_PERIOD,
                        f"process '{p.name}' is released by each message of "
                        f"'{src.name}' (period {format_time(src.period_ns)}): declare "
                        f"'period => {format_time(src.period_ns)};'")
        for attr in ("offset", "jitter"):
            if attr in p.attr_spans:
                diags.error(p.attr_spans[attr], codes.RELEASED_BY_OWN_RELEASE,
                            f"process '{p.name}' is event-triggered: its {attr} comes from "
                            f"'{src.name}' and the holistic analysis; remove '{attr}'")
        for c in app.connections:
            if (p.name in (c.src_process, c.dst_process) and c.timing is not Timing.SAMPLED):
                diags.error(c.attr_spans.get("timing", c.span), codes.RELEASED_BY_TIMING,
                            f"connection {c.src_process}.{c.src_port} -> "
                            f"{c.dst_process}.{c.dst_port} touches event-triggered process "
                            f"'{p.name}': write '{{ timing => sampled; }}' (its jobs read "
                            "at their start, not on a time grid)")
    for start in sorted(trigger):
        seen = [start]
        cur = start
        while cur in trigger:
            cur = trigger[cur]
            if cur in seen:
                p = procs[start]
                diags.error(p.attr_spans.get("released_by", p.span), codes.RELEASED_BY_NO_HEAD,
                            f"process '{start}' is released through a cycle of "
                            f"event-triggered processes ({' <- '.join([*seen, cur])}); one "
                            "of them must be periodic")
                break
            seen.append(cur)


def _buses(app: Application, system: System, diags: Diagnostics) -> None:
    """Connections on buses (docs/distribution.md): the bus exists, joins two processors,
    and the source port says how big a message is."""
    buses = system.bus_map()
    procs = system.process_map()
    for c in app.connections:
        src = procs.get(c.src_process)
        port = src.port(c.src_port) if src is not None else None
        at = c.attr_spans
        if c.bus is None:
            if c.priority is not None:
                diags.warning(at.get("priority", c.span), codes.BUS_ATTRIBUTE_ON_LOCAL,
                              f"frame priority on {c.label} has no effect: it is on no bus")
            continue
        if c.bus not in buses:
            diags.error(at.get("bus", c.span), codes.UNRESOLVED,
                        f"unknown bus '{c.bus}'{did_you_mean(c.bus, buses)}")
            continue
        cpu_s, cpu_d = app.processor_of(c.src_process), app.processor_of(c.dst_process)
        if cpu_s is not None and cpu_s == cpu_d:
            diags.warning(at.get("bus", c.span), codes.BUS_SAME_PROCESSOR,
                          f"{c.label} joins two processes on processor '{cpu_s}': the bus "
                          f"'{c.bus}' is not used")
            continue
        if port is not None and port.message_size is None:
            diags.error(at.get("bus", c.span), codes.BUS_NO_SIZE,
                        f"{c.label} travels on bus '{c.bus}' but port "
                        f"'{c.src_process}.{c.src_port}' has no size: give it "
                        f"'{{ message_size => N; }}' (bytes)")


def _dup(diags: Diagnostics, span: Span, kind: str, name: str, first: Span) -> None:
    diags.error(span, codes.DUPLICATE,
                f"duplicate {kind} '{name}' (first declared at {first})")


def _names(system: System, diags: Diagnostics) -> None:
    seen: dict[str, tuple[str, Span]] = {}
    decls: Iterable[tuple[str, str, Span]] = (
        [("type", t.name, t.span) for t in system.types]
        + [("processor", p.name, p.span) for p in system.processors]
        + [("bus", b.name, b.span) for b in system.buses]
        + [("shared data", d.name, d.span) for d in system.shared]
        + [("process", p.name, p.span) for p in system.processes]
        + [("application", a.name, a.span) for a in system.applications]
    )
    for kind, name, span in sorted(decls, key=lambda d: (d[2].path, d[2].line, d[2].col)):
        if name in seen:
            _dup(diags, span, "name", name, seen[name][1])
        else:
            seen[name] = (kind, span)


def _process(p: Process, types: set[str], diags: Diagnostics) -> None:
    seen_ports: dict[str, Span] = {}
    for port in p.ports:
        if port.name in seen_ports:
            _dup(diags, port.span, f"port of process '{p.name}'", port.name, seen_ports[port.name])
        else:
            seen_ports[port.name] = port.span
        if (port.direction is PortDirection.OUT and port.kind is PortKind.EVENT_DATA
                and port.queue_size is not None):
            diags.warning(port.attr_spans.get("queue_size", port.span),
                          codes.QUEUE_ON_OUT_PORT,
                          f"queue_size of out port '{p.name}.{port.name}' is ignored: a queue "
                          f"belongs to the receiving in-port (give queue_size there or on "
                          f"the connection)")
        if port.type not in types:
            diags.error(
                port.type_span if port.type_span.line else port.span,
                codes.UNRESOLVED,
                f"unknown type '{port.type}' for port '{p.name}.{port.name}'"
                + (f"{did_you_mean(port.type, types)} Otherwise declare"
                   if did_you_mean(port.type, types) else "; declare")
                + f" it with 'type {port.type};'",
            )
    seen_nodes: dict[str, Span] = {}
    for node in p.nodes or ():
        if node.name in seen_nodes:
            _dup(diags, node.span, f"node of process '{p.name}'", node.name, seen_nodes[node.name])
        else:
            seen_nodes[node.name] = node.span
    at = p.attr_spans
    if p.period_ns is None:
        if "period" not in at:
            diags.error(p.span, codes.MISSING_PERIOD, f"process '{p.name}' has no period")
    elif p.period_ns <= 0:
        diags.error(at.get("period", p.span), codes.NON_POSITIVE_PERIOD,
                    f"period of process '{p.name}' must be positive")
    if p.deadline_ns is not None and p.deadline_ns <= 0:
        diags.error(at.get("deadline", p.span), codes.NON_POSITIVE_DEADLINE,
                    f"deadline of process '{p.name}' must be positive")
    if p.period_ns and p.offset_ns >= p.period_ns:
        diags.warning(at.get("offset", p.span), codes.OFFSET_TOO_LARGE,
                      f"offset of process '{p.name}' is not smaller than its period")
    # written (even if its value was wrong and reported) or set by a tool building the model
    has_exec = "execution_time" in at or p.execution_time is not None
    has_nodes = "nodes" in at or p.nodes is not None
    if has_exec and has_nodes:
        diags.error(at.get("nodes", p.span), codes.BOTH_EXEC_AND_NODES,
                    f"process '{p.name}' gives both execution_time and nodes; give one")
    elif not has_exec and not has_nodes:
        diags.error(p.span, codes.MISSING_EXEC,
                    f"process '{p.name}' has neither execution_time nor nodes")
    if p.implementation is not None and p.nodes is not None:
        diags.error(at.get("implementation", p.span), codes.IMPLEMENTATION_WITH_NODES,
                    f"process '{p.name}' has nodes: give each node its implementation "
                    f"('name => time {{ implementation => \"pkg.mod:fn\"; }}')")
    t = p.declared_time()
    if t is not None and t.worst == 0:
        where = at.get("execution_time") or at.get("nodes") or p.span
        diags.warning(where, codes.ZERO_EXECUTION_TIME,
                      f"process '{p.name}' takes no time (worst-case execution time 0 ns): "
                      f"the analysis then counts only its overheads; measure it or give "
                      f"an upper bound")
    deadline = p.effective_deadline_ns
    if t is not None and deadline is not None and deadline > 0 and t.worst > deadline:
        where = at.get("execution_time") or at.get("nodes") or p.span
        diags.warning(where, codes.EXEC_ABOVE_DEADLINE,
                      f"execution time of process '{p.name}' ({format_time(t.worst)}) "
                      f"exceeds its deadline ({format_time(deadline)}): it can never meet it")


def _application(
    app: Application,
    procs: dict[str, Process],
    processors: Mapping[str, object],
    diags: Diagnostics,
) -> None:
    members: dict[str, Span] = {}
    for name in app.processes:
        span = app.process_spans.get(name, app.span)
        if name in members:
            diags.error(span, codes.DUPLICATE,
                        f"process '{name}' listed twice in application '{app.name}'")
            continue
        members[name] = span
        if name not in procs:
            diags.error(span, codes.UNRESOLVED,
                        f"unknown process '{name}'{did_you_mean(name, procs)}")
    for choice in app.choices:  # an option's processes join when it is chosen
        for opt in choice.options:
            for name in opt.processes:
                if name in members or name not in procs:
                    continue  # reported by validate.synth
                members[name] = opt.ref_spans.get(name, opt.span)

    def member(name: str, span: Span, what: str) -> Process | None:
        if name not in procs:
            diags.error(span, codes.UNRESOLVED,
                        f"unknown process '{name}' in {what}{did_you_mean(name, procs)}")
            return None
        if name not in members:
            diags.error(span, codes.NOT_IN_APPLICATION,
                        f"process '{name}' is not part of application '{app.name}' "
                        f"(add it to 'processes')")
            return None
        return procs[name]

    _connections(app, member, diags, exclusive_options(app))
    _bindings(app, procs, processors, members, diags)
    _immediate(app, procs, processors, members, diags)
    _modes(app, member, diags)
    _flows(app, diags)
    _unconnected(app, procs, members, diags)


def _connections(app: Application, member, diags: Diagnostics,  # type: ignore[no-untyped-def]
                 exclusive: frozenset[tuple[str, str]] = frozenset()) -> None:
    writers: dict[tuple[str, str], Connection] = {}
    seen: dict[tuple[str, str, str, str], Connection] = {}
    immediate: list[Connection] = []
    for c in app.connections:
        ends = (c.src_process, c.src_port, c.dst_process, c.dst_port)
        if ends in seen:
            # an event would be delivered twice; a data port would have "two writers"
            diags.error(c.span, codes.DUPLICATE_CONNECTION,
                        f"connection {c.label} is given twice (first at {seen[ends].span})")
            continue
        seen[ends] = c
        src = member(c.src_process, c.span, "a connection")
        dst = member(c.dst_process, c.span, "a connection")
        sp = src.port(c.src_port) if src else None
        dp = dst.port(c.dst_port) if dst else None
        if src and sp is None:
            diags.error(c.span, codes.UNRESOLVED,
                        f"process '{src.name}' has no port '{c.src_port}'"
                        f"{did_you_mean(c.src_port, (x.name for x in src.ports))}")
        if dst and dp is None:
            diags.error(c.span, codes.UNRESOLVED,
                        f"process '{dst.name}' has no port '{c.dst_port}'"
                        f"{did_you_mean(c.dst_port, (x.name for x in dst.ports))}")
        if c.timing is Timing.SAMPLED:
            diags.warning(c.span, codes.SAMPLED_CONNECTION,
                          f"connection {c.label} is sampled: what the consumer reads depends "
                          f"on execution jitter (use delayed for deterministic dataflow)")
        if c.timing is Timing.IMMEDIATE:
            immediate.append(c)
        if sp is None or dp is None:
            continue
        if sp.direction is not PortDirection.OUT:
            diags.error(c.span, codes.PORT_DIRECTION,
                        f"connection source '{c.src_process}.{c.src_port}' is an in-port")
        if dp.direction is not PortDirection.IN:
            diags.error(c.span, codes.PORT_DIRECTION,
                        f"connection destination '{c.dst_process}.{c.dst_port}' is an out-port")
        if sp.kind is not dp.kind:
            diags.error(c.span, codes.PORT_KIND,
                        f"connection {c.label} joins a {sp.kind.value} port to a "
                        f"{dp.kind.value} port")
        if sp.type != dp.type:
            diags.error(c.span, codes.PORT_TYPE,
                        f"connection {c.label} joins type '{sp.type}' to type '{dp.type}'")
        if (c.queue_size is not None or c.overflow is not None) and dp.kind is PortKind.DATA:
            diags.error(c.span, codes.QUEUE_ON_DATA_PORT,
                        f"connection {c.label} has queue settings but ends at a data port")
        if dp.kind is PortKind.DATA and dp.direction is PortDirection.IN:
            key = (c.dst_process, c.dst_port)
            if key in writers and (writers[key].src_process, c.src_process) in exclusive:
                pass  # writers in different options of one choice never coexist
            elif key in writers:
                diags.error(c.span, codes.TWO_WRITERS,
                            f"data in-port '{c.dst_process}.{c.dst_port}' already has a writer "
                            f"({writers[key].label} at {writers[key].span}); a data port takes "
                            f"one writer")
            else:
                writers[key] = c
    if not immediate:
        return
    import networkx as nx  # only here: importing it costs more than checking a small model

    graph: nx.DiGraph = nx.DiGraph()
    for c in immediate:
        graph.add_edge(c.src_process, c.dst_process, span=c.span)
    for comp in nx.strongly_connected_components(graph):
        if len(comp) > 1 or any(graph.has_edge(n, n) for n in comp):
            cycle = sorted(comp)
            edges = [d["span"] for u, v, d in graph.edges(data=True) if u in comp and v in comp]
            diags.error(min(edges), codes.IMMEDIATE_CYCLE,
                        f"immediate connections form a cycle through {', '.join(cycle)}; "
                        f"make one of them delayed")


def _bindings(app: Application, procs: dict[str, Process], processors: Mapping[str, object],
              members: dict[str, Span], diags: Diagnostics) -> None:
    explicit: dict[str, str] = {}
    for b in app.bindings:
        if b.processor not in processors:
            diags.error(b.span, codes.UNRESOLVED,
                        f"unknown processor '{b.processor}'{did_you_mean(b.processor, processors)}")
        for name in b.processes or ():
            if name not in members:
                code = codes.UNRESOLVED if name not in procs else codes.NOT_IN_APPLICATION
                diags.error(b.span, code,
                            f"binding names process '{name}', which is not in application "
                            f"'{app.name}'")
            elif name in explicit and explicit[name] != b.processor:
                diags.error(b.span, codes.PROCESS_TWO_PROCESSORS,
                            f"process '{name}' is bound to both '{explicit[name]}' and "
                            f"'{b.processor}'")
            else:
                explicit[name] = b.processor
    by_cpu: dict[str, list[Process]] = defaultdict(list)
    for name, span in members.items():
        cpu = app.processor_of(name)
        if cpu is None:
            diags.error(span, codes.UNBOUND_PROCESS,
                        f"process '{name}' is bound to no processor; add 'on CPU;' to "
                        f"application '{app.name}'")
        elif name in procs:
            by_cpu[cpu].append(procs[name])
    for cpu, plist in by_cpu.items():
        proc = processors.get(cpu)
        sched = getattr(proc, "scheduling", None)
        if sched is not Scheduling.FIXED_PRIORITY:
            if sched is not None:
                _ignored_priorities(cpu, sched, plist, diags)
            continue
        seen: dict[int, str] = {}
        for p in plist:
            if p.priority is None and p.priority_free:
                continue  # chosen by metah synthesize
            if p.priority is None:
                diags.error(p.span, codes.MISSING_PRIORITY,
                            f"process '{p.name}' runs on fixed_priority processor '{cpu}' "
                            f"but has no priority (give one, or 'priority => free;' for "
                            f"metah synthesize to choose it)")
            elif p.priority in seen:
                diags.error(p.attr_spans.get("priority", p.span), codes.DUPLICATE_PRIORITY,
                            f"processes '{seen[p.priority]}' and '{p.name}' on '{cpu}' share "
                            f"priority {p.priority}")
            else:
                seen[p.priority] = p.name


def _ignored_priorities(cpu: str, sched: Scheduling, plist: list[Process],
                        diags: Diagnostics) -> None:
    """A ``priority`` on a processor whose policy derives the order itself is ignored by
    the analysis (and the runtime): say so rather than let it look meaningful."""
    for p in plist:
        if p.priority is not None:
            diags.warning(p.attr_spans.get("priority", p.span), codes.PRIORITY_IGNORED,
                          f"priority of process '{p.name}' is ignored: processor '{cpu}' "
                          f"schedules {sched.value} ({sched.rule}); use 'scheduling => "
                          f"fixed_priority;' for explicit priorities, or remove it")


def _immediate(app: Application, procs: dict[str, Process], processors: Mapping[str, object],
               members: dict[str, Span], diags: Diagnostics) -> None:
    """Immediate connections need precedence: the consumer job runs after the producer job
    of the same frame. The analysis accounts for no precedence blocking, so it must come
    for free from the schedule: same processor, same period and offset, and the producer
    ahead of the consumer in the processor's own order (higher fixed priority, or a
    strictly earlier deadline under EDF)."""
    for c in app.connections:
        if c.timing is not Timing.IMMEDIATE:
            continue
        src, dst = procs.get(c.src_process), procs.get(c.dst_process)
        if src is None or dst is None or src.name not in members or dst.name not in members:
            continue
        cpu_s, cpu_d = app.processor_of(src.name), app.processor_of(dst.name)
        if cpu_s != cpu_d:
            diags.error(c.span, codes.IMMEDIATE_RATES,
                        f"immediate connection {c.label} joins processes on different "
                        f"processors; make it delayed")
            continue
        if src.period_domain is not None or dst.period_domain is not None \
                or src.priority_free or dst.priority_free:
            continue  # metah synthesize gives both one period and the producer precedence
        if src.period_ns != dst.period_ns or src.offset_ns != dst.offset_ns:
            diags.error(c.span, codes.IMMEDIATE_RATES,
                        f"immediate connection {c.label} joins processes of different periods "
                        f"or offsets; make it delayed (LET) or give both the same rate")
            continue
        cpu = processors.get(cpu_s or "")
        sched = getattr(cpu, "scheduling", None)
        if sched is None or src.period_ns is None or src.period_ns <= 0:
            continue
        if not sched.is_fixed_priority:
            ds, dd = src.effective_deadline_ns, dst.effective_deadline_ns
            if ds is not None and dd is not None and ds >= dd:
                diags.error(c.span, codes.IMMEDIATE_PRECEDENCE,
                            f"immediate connection {c.label} on EDF processor '{cpu_s}': "
                            f"give '{src.name}' a shorter deadline than '{dst.name}' so "
                            f"that it always runs first")
            continue
        if sched is Scheduling.FIXED_PRIORITY and (src.priority is None or dst.priority is None):
            continue  # reported as MH310
        on_cpu = [procs[n] for n in members if n in procs and app.processor_of(n) == cpu_s]
        idx = {p.name: i for i, p in enumerate(on_cpu)}
        keys = priority_keys(sched, [max(1, p.period_ns or 1) for p in on_cpu],
                             [max(1, p.effective_deadline_ns or 1) for p in on_cpu],
                             [p.priority or 0 for p in on_cpu])
        order = sorted(range(len(on_cpu)), key=keys.__getitem__)
        rank = {i: r for r, i in enumerate(order)}
        if rank[idx[src.name]] > rank[idx[dst.name]]:
            diags.error(c.span, codes.IMMEDIATE_PRECEDENCE,
                        f"immediate connection {c.label}: producer '{src.name}' has a lower "
                        f"priority than consumer '{dst.name}' on '{cpu_s}', so the consumer "
                        f"could run first; swap their priorities or make it delayed")


def _modes(app: Application, member, diags: Diagnostics) -> None:  # type: ignore[no-untyped-def]
    seen: dict[str, Span] = {}
    initial = [m for m in app.modes if m.initial]
    for m in app.modes:
        if m.name in seen:
            _dup(diags, m.span, "mode", m.name, seen[m.name])
        seen[m.name] = m.span
        if m.processes is None and not m.nodes:
            diags.warning(m.span, codes.EMPTY_MODE,
                          f"mode '{m.name}' lists no processes and no nodes, so every "
                          f"process of application '{app.name}' is active in it; list them "
                          f"('processes a, b;') if that is not meant")
        active = set(m.processes) if m.processes is not None else set(app.processes)
        for name in m.processes or ():
            member(name, m.ref_spans.get(name, m.span), f"mode '{m.name}'")
        for pname, nname in m.nodes:
            where = m.ref_spans.get(f"{pname}.{nname}", m.span)
            proc = member(pname, where, f"mode '{m.name}'")
            if proc is None:
                continue
            if proc.node(nname) is None:
                diags.error(where, codes.UNRESOLVED,
                            f"process '{pname}' has no node '{nname}' (mode '{m.name}')"
                            f"{did_you_mean(nname, (n.name for n in proc.nodes or ()))}")
            elif pname not in active:
                diags.error(where, codes.NODE_NOT_IN_MODE_PROCESS,
                            f"mode '{m.name}' activates node '{pname}.{nname}' but not "
                            f"process '{pname}'")
    if app.modes and not initial:
        diags.error(app.modes[0].span, codes.NO_INITIAL_MODE,
                    f"application '{app.name}' declares modes but none is 'initial'")
    for m in initial[1:]:
        diags.error(m.span, codes.TWO_INITIAL_MODES,
                    f"mode '{m.name}' is initial, but so is '{initial[0].name}'")
    _transitions(app, member, diags)


def _transitions(app: Application, member, diags: Diagnostics) -> None:  # type: ignore[no-untyped-def]
    """``mode a -> b when P.PORT;``: known modes, an out port or node of a process active
    in ``a``, no self-loop, one target per (mode, event); modes no chain of transitions
    reaches from the initial mode are reported (warning)."""
    if not app.transitions:
        return
    modes = {m.name: m for m in app.modes}
    seen: dict[tuple[str, str], ModeTransition] = {}
    for t in app.transitions:
        known = True
        for key, name in (("src", t.src), ("dst", t.dst)):
            if name not in modes:
                known = False
                diags.error(t.ref_spans.get(key, t.span), codes.TRANSITION_UNKNOWN_MODE,
                            f"transition {t.label}: application '{app.name}' has no mode "
                            f"'{name}'{did_you_mean(name, modes)}")
        if t.src == t.dst:
            diags.error(t.span, codes.TRANSITION_TO_ITSELF,
                        f"transition {t.label} leads from mode '{t.src}' to itself")
        where = t.ref_spans.get("event", t.span)
        first = seen.get((t.src, t.event))
        if t.src == t.dst:
            pass  # reported above; a self-loop does not claim the event
        elif first is not None:
            if first.dst == t.dst:
                msg = f"transition {t.label} given twice (first at {first.span})"
            else:
                msg = (f"transition {t.label}: event {t.event} already leads from mode "
                       f"'{t.src}' to '{first.dst}' (at {first.span}); which target is "
                       f"taken would be undefined")
            diags.error(t.span, codes.DUPLICATE_TRANSITION, msg)
        else:
            seen[(t.src, t.event)] = t
        proc = member(t.process, where, f"transition {t.label}")
        if proc is None:
            continue
        port = proc.port(t.port)
        node = proc.node(t.port)
        if port is None and node is None:
            outs = [p.name for p in proc.ports if p.direction is PortDirection.OUT]
            outs += [n.name for n in proc.nodes or ()]
            diags.error(where, codes.TRANSITION_UNKNOWN_PORT,
                        f"transition {t.label}: process '{t.process}' has no out port or node "
                        f"'{t.port}'{did_you_mean(t.port, outs)}")
            continue
        if port is not None and port.direction is not PortDirection.OUT:
            diags.error(where, codes.TRANSITION_UNKNOWN_PORT,
                        f"transition {t.label}: '{t.event}' is an in port; the event must "
                        f"be an out port (or a node) of the process that signals it")
            continue
        if not known:
            continue
        src = modes[t.src]
        active = set(src.processes) if src.processes is not None else set(app.members)
        active_nodes = {n for p, n in src.nodes if p == t.process}
        if t.process not in active:
            diags.error(where, codes.TRANSITION_EVENT_INACTIVE,
                        f"transition {t.label}: process '{t.process}' is not active in mode "
                        f"'{t.src}', so the event can never happen there")
        elif port is None and active_nodes and t.port not in active_nodes:
            diags.error(where, codes.TRANSITION_EVENT_INACTIVE,
                        f"transition {t.label}: node '{t.event}' is not active in mode "
                        f"'{t.src}', so the event can never happen there")
    initial = app.initial_mode
    if initial is None:
        return
    succ: dict[str, set[str]] = {}
    for t in app.transitions:
        succ.setdefault(t.src, set()).add(t.dst)
    reached = {initial.name}
    todo = [initial.name]
    while todo:
        for nxt in sorted(succ.get(todo.pop(), ())):
            if nxt not in reached:
                reached.add(nxt)
                todo.append(nxt)
    for m in app.modes:
        if m.name not in reached:
            diags.warning(m.span, codes.UNREACHABLE_MODE,
                          f"mode '{m.name}' is unreachable: no chain of transitions leads "
                          f"to it from the initial mode '{initial.name}'")


def _flows(app: Application, diags: Diagnostics) -> None:
    conns = {(c.src_process, c.src_port, c.dst_process, c.dst_port) for c in app.connections}
    seen: dict[str, Span] = {}
    for f in app.flows:
        if f.name in seen:
            _dup(diags, f.span, "flow", f.name, seen[f.name])
        seen[f.name] = f.span
        prev = None
        for s in f.steps:
            if (s.src_process, s.src_port, s.dst_process, s.dst_port) not in conns:
                diags.error(s.span, codes.FLOW_BROKEN,
                            f"flow '{f.name}': {s.src_process}.{s.src_port} -> "
                            f"{s.dst_process}.{s.dst_port} is not a connection of "
                            f"application '{app.name}'")
            if prev is not None and prev.dst_process != s.src_process:
                diags.error(s.span, codes.FLOW_BROKEN,
                            f"flow '{f.name}': step starts at '{s.src_process}' but the "
                            f"previous step ends at '{prev.dst_process}'")
            prev = s
        if f.latency_ns is not None and f.latency_ns <= 0:
            diags.error(f.span, codes.BAD_VALUE, f"flow '{f.name}': latency must be positive")
        if f.age_ns is not None and f.age_ns <= 0:
            diags.error(f.span, codes.BAD_VALUE, f"flow '{f.name}': age must be positive")


def _unconnected(app: Application, procs: dict[str, Process], members: dict[str, Span],
                 diags: Diagnostics) -> None:
    fed = {(c.dst_process, c.dst_port) for c in app.connections}
    for name in members:
        p = procs.get(name)
        for port in p.ports if p else ():
            if port.direction is PortDirection.IN and (name, port.name) not in fed:
                diags.warning(port.span, codes.UNCONNECTED_IN_PORT,
                              f"in-port '{name}.{port.name}' is not connected in application "
                              f"'{app.name}'")
