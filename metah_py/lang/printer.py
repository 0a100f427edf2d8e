"""Canonical pretty-printer: :class:`~metah_py.model.System` -> ``.mh`` text.

Parse -> print -> parse yields an equal model (spans aside); ``metah fmt`` and the
MissionLab translator both emit through :func:`format_system`. Layout is fixed: two-space
indentation, declarations in model order, attributes in a fixed order, times in the
largest unit that keeps them exact (:func:`~metah_py.lang.times.format_time`).
"""

from __future__ import annotations

from collections.abc import Iterable

from metah_py.lang import printer_synth
from metah_py.lang.times import format_time
from metah_py.model import (
    Application,
    Connection,
    ExecTime,
    Flow,
    Mode,
    Port,
    PortKind,
    Process,
    Processor,
    Scheduling,
    System,
    Timing,
)

_WIDTH = 96


def format_system(system: System, only_path: str | None = None) -> str:
    """The model as ``.mh`` text.

    ``only_path``: print only the declarations that come from that file (plus its
    ``import`` lines), as ``metah fmt`` does for a file that imports others.
    """

    def own(span_path: str) -> bool:
        return only_path is None or span_path == only_path

    blocks: list[str] = []
    if system.imports:
        blocks.append("".join(f'import "{imp}";\n' for imp in system.imports))
    types = [t for t in system.types if own(t.span.path)]
    if types:
        blocks.append("".join(f"type {t.name};\n" for t in types))
    blocks += [_processor(p) for p in system.processors if own(p.span.path)]
    blocks += [_process(p) for p in system.processes if own(p.span.path)]
    blocks += [_application(a) for a in system.applications if own(a.span.path)]
    return "\n".join(blocks)


def _processor(p: Processor) -> str:
    lines = [f"processor {p.name} is", f"  scheduling => {p.scheduling.value};"]
    if p.context_switch_ns:
        lines.append(f"  context_switch => {format_time(p.context_switch_ns)};")
    if p.dispatch_overhead_ns:
        lines.append(f"  dispatch_overhead => {format_time(p.dispatch_overhead_ns)};")
    lines.append(f"end {p.name};")
    return "\n".join(lines) + "\n"


def _port(p: Port) -> str:
    props = []
    if p.queue_size is not None:
        props.append(f"queue_size => {p.queue_size};")
    if p.overflow is not None:
        props.append(f"overflow => {p.overflow.value};")
    tail = f" {{ {' '.join(props)} }}" if props else ""
    kind = "event data" if p.kind is PortKind.EVENT_DATA else "data"
    return f"  {p.name} : {p.direction.value} {kind} {p.type}{tail};"


def _exec(t: ExecTime) -> str:
    if t.best is None:
        return format_time(t.worst)
    return f"{format_time(t.best)} .. {format_time(t.worst)}"


def _process(p: Process) -> str:
    lines = [f"process {p.name} is"]
    lines += [_port(x) for x in p.ports]
    attrs: list[str] = []
    if p.period_domain is not None:
        attrs.append(f"  period => {printer_synth.period_domain(p.period_domain)};")
    elif p.period_ns is not None:
        attrs.append(f"  period => {format_time(p.period_ns)};")
    if p.deadline_ns is not None:
        attrs.append(f"  deadline => {format_time(p.deadline_ns)};")
    if p.offset_ns:
        attrs.append(f"  offset => {format_time(p.offset_ns)};")
    if p.execution_time is not None:
        attrs.append(f"  execution_time => {_exec(p.execution_time)};")
    if p.nodes is not None:
        items = [f"{n.name} => {_exec(n.time)}" for n in p.nodes]
        one_line = f"  nodes => ({', '.join(items)});"
        if len(one_line) <= _WIDTH:
            attrs.append(one_line)
        else:
            attrs.append("  nodes => (\n" + ",\n".join(f"    {i}" for i in items) + "\n  );")
    if p.priority_free:
        attrs.append("  priority => free;")
    elif p.priority is not None:
        attrs.append(f"  priority => {p.priority};")
    if p.criticality is not None:
        attrs.append(f"  criticality => {p.criticality};")
    if attrs:
        lines.append("attributes")
        lines += attrs
    lines.append(f"end {p.name};")
    return "\n".join(lines) + "\n"


def _names(prefix: str, names: Iterable[str], indent: str) -> list[str]:
    """``prefix a, b, c;`` wrapped at the page width."""
    out: list[str] = []
    line = indent + prefix
    first = True
    for n in names:
        piece = (" " if first else ", ") + n
        if not first and len(line) + len(piece) + 1 > _WIDTH:
            out.append(line + ",")
            line = indent + "  " + n
        else:
            line += piece
        first = False
    out.append(line + ";")
    return out


def _connection(c: Connection) -> str:
    props = []
    if c.timing is not Timing.DELAYED:
        props.append(f"timing => {c.timing.value};")
    if c.queue_size is not None:
        props.append(f"queue_size => {c.queue_size};")
    if c.overflow is not None:
        props.append(f"overflow => {c.overflow.value};")
    if c.transfer_ns:
        props.append(f"transfer_time => {format_time(c.transfer_ns)};")
    tail = f" {{ {' '.join(props)} }}" if props else ""
    return f"    {c.src_process}.{c.src_port} -> {c.dst_process}.{c.dst_port}{tail};"


def _mode(m: Mode) -> list[str]:
    lines = [f"    {'initial ' if m.initial else ''}mode {m.name} is"]
    if m.processes is not None:
        lines += _names("processes", m.processes, "      ")
    if m.nodes:
        lines += _names("nodes", (f"{p}.{n}" for p, n in m.nodes), "      ")
    lines.append(f"    end {m.name};")
    return lines


def _flow(f: Flow) -> str:
    steps = ", ".join(
        f"{s.src_process}.{s.src_port} -> {s.dst_process}.{s.dst_port}" for s in f.steps
    )
    tail = f" {{ latency => {format_time(f.latency_ns)}; }}" if f.latency_ns is not None else ""
    return f"    flow {f.name} : {steps}{tail};"


def _application(a: Application) -> str:
    lines = [f"application {a.name} is"]
    if a.processes:
        lines += _names("processes", a.processes, "  ")
    for c in a.choices:
        lines += printer_synth.choice(c)
    if a.connections:
        lines.append("  connections")
        lines += [_connection(c) for c in a.connections]
    for b in a.bindings:
        if b.processes is None:
            lines.append(f"  on {b.processor};")
        else:
            lines += _names(f"on {b.processor} (", b.processes, "  ")
            lines[-1] = lines[-1][:-1].replace("( ", "(", 1) + ");"
    if a.modes:
        lines.append("  modes")
        for m in a.modes:
            lines += _mode(m)
    if a.flows:
        lines.append("  flows")
        lines += [_flow(f) for f in a.flows]
    lines += [printer_synth.harmonic(h) for h in a.harmonic]
    lines += [printer_synth.constant(c) for c in a.constants]
    lines += [printer_synth.parameter(p) for p in a.parameters]
    lines += [printer_synth.constraint(c) for c in a.constraints]
    lines.append(f"end {a.name};")
    return "\n".join(lines) + "\n"


__all__ = ["Scheduling", "format_system"]
