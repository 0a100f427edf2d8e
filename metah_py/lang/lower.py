"""Lowering: textX tree -> :mod:`metah_py.model`, with value-level checks.

Lowering checks what can be judged locally (attribute names, value kinds, units,
enumerations, ``end NAME``); :mod:`metah_py.validate` checks what needs the whole model
(references, types, bindings, cycles). Both append to one :class:`Diagnostics`.
"""

from __future__ import annotations

import bisect
import keyword
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from enum import Enum
from typing import Any, TypeVar

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span, did_you_mean
from metah_py.lang import lower_synth
from metah_py.lang.parser import keywords, location, offset_span
from metah_py.lang.textx_boundary import RuleTable
from metah_py.lang.times import (
    NUMBER_WORD,
    UNIT_NS,
    TimeError,
    checked_ns,
    spelling_problem,
)
from metah_py.model import (
    Apart,
    Application,
    Binding,
    Bus,
    BusPolicy,
    Connection,
    ExecTime,
    Flow,
    FlowStep,
    LockProtocol,
    MissPolicy,
    Mode,
    ModeTransition,
    Node,
    Overflow,
    OverrunPolicy,
    Port,
    PortDirection,
    PortKind,
    Process,
    Processor,
    Scheduling,
    SharedAccess,
    SharedData,
    Timing,
    TypeDef,
)

E = TypeVar("E", bound=Enum)

_TIME = re.compile(r"(-?[0-9]+(?:\.[0-9]+)?)\s*(ns|us|ms|s)\Z")
_NUMBER = re.compile(r"-?[0-9]+(?:\.[0-9]+)?\Z")
_IDENT = r"[A-Za-z_][A-Za-z0-9_]*"
_IMPLEMENTATION = re.compile(rf"{_IDENT}(?:\.{_IDENT})*:{_IDENT}\Z")
_MAX_DIGITS = 18  # whole numbers (priorities, queue sizes) fit in 64 bits


@dataclass(frozen=True, slots=True)
class _Val:
    """A lowered attribute value: ``kind`` is TimeValue, NumberValue, StrValue, NameValue,
    RangeValue (``low``/``high``), NodeList (``items``), OneOf (``items``) or Invalid (a
    misspelt number or an unknown unit, already reported).

    ``span`` is the attribute's; :meth:`_Lowerer.span` of a value finds the value itself
    (only when a diagnostic needs it): it is the token ``text`` written after the ``=>``
    of the attribute or node starting at offset ``at``, plus ``sub`` characters."""

    kind: str
    span: Span
    amount: str = ""
    unit: str = ""
    value: str = ""
    low: _Val | None = None
    high: _Val | None = None
    items: tuple[tuple[str, _Val, Span], ...] = ()
    item_props: tuple[tuple[Any, ...], ...] = ()
    """The raw ``{ ... }`` properties of each item (parallel to ``items``)."""
    at: int = -1
    text: str = ""
    sub: int = 0


@dataclass(frozen=True, slots=True)
class _Prop:
    name: str
    value: _Val
    span: Span
    step: _Val | None = None
    """``period => a .. b step s;`` (synthesis; only a period may have one)."""


@dataclass
class Lowered:
    """The declarations of one file."""

    path: str
    imports: list[tuple[str, Span]] = field(default_factory=list)
    types: list[TypeDef] = field(default_factory=list)
    processors: list[Processor] = field(default_factory=list)
    buses: list[Bus] = field(default_factory=list)
    processes: list[Process] = field(default_factory=list)
    applications: list[Application] = field(default_factory=list)
    shared: list[SharedData] = field(default_factory=list)


class _Lowerer:
    def __init__(self, path: str, text: str, diags: Diagnostics) -> None:
        self.path = path
        self.text = text
        self.diags = diags
        self.line_starts = [0] + [m.end() for m in re.finditer("\n", text)]

    # --- helpers ---------------------------------------------------------------------

    def span(self, obj: Any) -> Span:
        if isinstance(obj, _Val):
            return self.value_span(obj)
        if isinstance(obj, _Prop):
            return obj.span
        pos = getattr(obj, "_tx_position", None)
        if pos is None:
            return location(obj, self.path)
        return self.offset_span(pos)

    def offset_span(self, pos: int) -> Span:
        line = bisect.bisect_right(self.line_starts, pos)
        return Span(self.path, line, pos - self.line_starts[line - 1] + 1)

    def value_span(self, v: _Val, extra: int = 0) -> Span:
        """Where the value ``v`` (plus ``extra`` characters) is written."""
        if v.at < 0 or not v.text:
            return v.span
        arrow = self.text.find("=>", v.at)
        m = re.compile(r"(?<![\w.])" + re.escape(v.text)).search(self.text, arrow + 2)
        if arrow < 0 or m is None:
            return v.span
        return self.offset_span(m.start() + v.sub + extra)

    def value(self, v: Any, span: Span, at: int = -1) -> _Val:
        """Classify a value token (see :class:`_Val`); ``at``: offset of the attribute or
        node the value belongs to."""
        if isinstance(v, str):
            return self.atom(v, span, at, v, 0)
        if _cls(v) == "OneOf":
            return _Val("OneOf", span, items=tuple(("", self.value(it, span, at), span)
                                                   for it in v.items))
        items = []
        for it in v.items:
            sp = self.span(it)
            items.append((it.name, self.value(it.value, sp, it._tx_position), sp))
        props = tuple(tuple(it.props.props) if it.props else () for it in v.items)
        return _Val("NodeList", span, items=tuple(items), at=at, text="(", item_props=props)

    def atom(self, v: str, span: Span, at: int, text: str, sub: int) -> _Val:
        if v.startswith('"'):
            return _Val("StrValue", span, value=v[1:-1], at=at, text=text, sub=sub)
        if ".." in v:
            cut = v.index("..")
            high = cut + 2 + (len(v) - cut - 2 - len(v[cut + 2:].lstrip()))
            return _Val("RangeValue", span, low=self.atom(v[:cut].strip(), span, at, text, sub),
                        high=self.atom(v[high:], span, at, text, sub + high),
                        at=at, text=text, sub=sub)
        m = _TIME.match(v)
        if m:
            return _Val("TimeValue", span, amount=m.group(1), unit=m.group(2),
                        at=at, text=text, sub=sub)
        if _NUMBER.match(v):
            return _Val("NumberValue", span, amount=v, at=at, text=text, sub=sub)
        m = NUMBER_WORD.match(v)
        if m is None:
            return _Val("NameValue", span, value=v, at=at, text=text, sub=sub)
        amount, unit = m.group(1), m.group(2)
        problem = spelling_problem(amount, unit)
        if problem is None:  # a plain number and a known unit, spaced unusually
            return _Val("TimeValue" if unit else "NumberValue", span, amount=amount,
                        unit=unit or "", at=at, text=text, sub=sub)
        bad = _Val("Invalid", span, amount=amount, unit=unit or "", at=at, text=text, sub=sub)
        where = m.start(2) if unit and unit not in UNIT_NS else 0
        self.diags.error(self.value_span(bad, where), codes.BAD_VALUE, problem)
        return bad

    def reserved(self, obj: Any, kind: str, skip: int = 1) -> None:
        """MH207 when the name of ``obj`` (after ``skip`` leading words: ``process``,
        ``initial mode``, ...) is a keyword of the grammar."""
        if obj.name not in keywords():
            return
        pos = obj._tx_position
        m = re.compile(rf"(?:[A-Za-z_]\w*\s+){{{skip}}}").match(self.text, pos)
        self.reserved_name(obj.name, self.offset_span(m.end() if m else pos), kind)

    def reserved_name(self, name: str, where: Span, kind: str) -> None:
        if name in keywords():
            article = "an" if kind[0] in "aeiou" else "a"
            self.diags.error(where, codes.RESERVED_NAME,
                             f"'{name}' is a reserved word and cannot name {article} {kind}; "
                             f"choose another name (e.g. '{name}_')")

    def check_end(self, obj: Any, kind: str, skip: int | None = None) -> None:
        """``end NAME`` must repeat the name (MH203), which must not be a keyword
        (``skip``: the words before the name, default 1, 2 after ``initial``)."""
        self.reserved(obj, kind, skip if skip is not None else
                      2 if getattr(obj, "initial", False) else 1)
        if obj.end != obj.name:
            self.diags.error(
                offset_span(obj, self.path, self.text, obj.end),
                codes.END_MISMATCH,
                f"'end {obj.end}' closes {kind} '{obj.name}'; write 'end {obj.name}'",
            )

    def props(self, props: list[Any], known: set[str], owner: str) -> dict[str, _Prop]:
        """Attributes by name; unknown or repeated ones are reported and dropped."""
        out: dict[str, _Prop] = {}
        for raw in props:
            sp = self.span(raw)
            step = getattr(raw, "step", None)
            at = raw._tx_position
            p = _Prop(raw.name, self.value(raw.value, sp, at), sp,
                      self.value(step, sp, at) if step is not None else None)
            if p.name != "period" and (p.step is not None or p.value.kind == "OneOf"):
                self.diags.error(sp, codes.NOT_FREE_ATTRIBUTE,
                                 f"'{p.name}' cannot be free: only a process 'period' takes "
                                 f"'one of (...)' or a range with 'step'")
                continue
            if p.name not in known:
                self.diags.error(
                    self.span(p),
                    codes.UNKNOWN_ATTRIBUTE,
                    f"unknown attribute '{p.name}' for {owner}; "
                    f"expected one of: {', '.join(sorted(known))}{did_you_mean(p.name, known)}",
                )
            elif p.name in out:
                self.diags.error(
                    self.span(p),
                    codes.DUPLICATE_ATTRIBUTE,
                    f"attribute '{p.name}' is given twice for {owner}",
                )
            else:
                out[p.name] = p
        return out

    def kind_error(self, prop: Any, wanted: str) -> None:
        if _cls(prop.value) == "Invalid":
            return  # reported where it was read
        self.diags.error(
            self.span(prop.value),
            codes.BAD_VALUE,
            f"'{prop.name}' needs {wanted}, not {_describe(prop.value)}",
        )

    def time_value(self, v: Any, prop: Any, wanted: str = "a time such as '10 ms'"
                   ) -> int | None:
        """Integer ns of a time value; a located error for anything else."""
        kind = _cls(v)
        if kind == "TimeValue":
            try:
                return checked_ns(v.amount, v.unit)
            except TimeError as exc:
                self.diags.error(self.span(v), exc.code, f"'{prop.name}': {exc}")
                return None
        if kind == "NumberValue":
            self.diags.error(self.span(v), codes.BAD_VALUE,
                             f"'{prop.name}' needs a unit: write e.g. '{v.amount} ms'")
        elif kind != "Invalid":
            self.diags.error(self.span(v), codes.BAD_VALUE,
                             f"'{prop.name}' needs {wanted}, not {_describe(v)}")
        return None

    def time(self, prop: Any | None) -> int | None:
        return None if prop is None else self.time_value(prop.value, prop)

    def exec_time(self, v: Any, prop: Any) -> ExecTime | None:
        if _cls(v) != "RangeValue":
            worst = self.time_value(v, prop, "a time or a range 'best .. worst'")
            return None if worst is None else ExecTime(worst)
        best = self.time_value(v.low, prop)
        worst = self.time_value(v.high, prop)
        if best is None or worst is None:
            return None
        if best > worst:
            self.diags.error(
                self.span(v),
                codes.BAD_RANGE,
                f"'{prop.name}': best case {v.low.amount} {v.low.unit} exceeds "
                f"worst case {v.high.amount} {v.high.unit}",
            )
            return None
        return ExecTime(worst, best)

    def integer(self, prop: Any | None, *, positive: bool = False) -> int | None:
        if prop is None:
            return None
        v = prop.value
        if _cls(v) != "NumberValue" or "." in v.amount:
            self.kind_error(prop, "a whole number")
            return None
        if len(v.amount.lstrip("-")) > _MAX_DIGITS:
            self.diags.error(self.span(v), codes.BAD_VALUE,
                             f"'{prop.name}': {v.amount} has more than {_MAX_DIGITS} digits")
            return None
        value = int(v.amount)
        if positive and value <= 0:
            self.diags.error(
                self.span(v),
                codes.BAD_QUEUE_SIZE,
                f"'{prop.name}' must be a positive whole number, not {value}",
            )
            return None
        return value

    def enum(self, prop: Any | None, enum: type[E]) -> E | None:
        if prop is None:
            return None
        v = prop.value
        allowed = [e.value for e in enum]
        if _cls(v) == "Invalid":
            return None
        if _cls(v) != "NameValue" or v.value not in allowed:
            shown = f"'{v.value}' is not" if _cls(v) == "NameValue" else f"{_describe(v)} is not"
            hint = (f"; write {v.value} without quotes"
                    if _cls(v) == "StrValue" and v.value in allowed else
                    did_you_mean(v.value, allowed) if _cls(v) == "NameValue" else "")
            self.diags.error(
                self.span(v),
                codes.UNKNOWN_ENUM,
                f"{shown} a valid '{prop.name}'; expected one of: {' | '.join(allowed)}{hint}",
            )
            return None
        return enum(v.value)

    # --- declarations ----------------------------------------------------------------

    def type_decl(self, d: Any) -> TypeDef:
        self.reserved(d, "type")
        return TypeDef(d.name, self.span(d))

    def processor(self, d: Any) -> Processor:
        self.check_end(d, "processor")
        p = self.props(
            d.props, {"scheduling", "context_switch", "dispatch_overhead", "protocol"},
            "a processor"
        )
        return Processor(
            name=d.name,
            scheduling=self.enum(p.get("scheduling"), Scheduling) or Scheduling.RATE_MONOTONIC,
            protocol=self.enum(p.get("protocol"), LockProtocol) or LockProtocol.NONE,
            context_switch_ns=self.time(p.get("context_switch")) or 0,
            dispatch_overhead_ns=self.time(p.get("dispatch_overhead")) or 0,
            span=self.span(d),
            attr_spans={k: v.span for k, v in p.items()},
        )

    def boolean(self, prop: _Prop | None, default: bool) -> bool:
        """``true`` or ``false`` (a name), else reported."""
        if prop is None:
            return default
        v = prop.value
        if _cls(v) == "NameValue" and v.value in ("true", "false"):
            return v.value == "true"
        if _cls(v) != "Invalid":
            self.kind_error(prop, "true or false")
        return default

    def shared(self, d: Any) -> SharedData:
        """``shared data NAME is access => (p => 2 ms, ...); end NAME;``."""
        self.check_end(d, "shared data", 2)
        p = self.props(d.props, {"access"}, "shared data")
        accesses: list[SharedAccess] = []
        prop = p.get("access")
        if prop is None:
            self.diags.error(self.span(d), codes.SHARED_NO_ACCESS,
                             f"shared data '{d.name}' needs 'access => (process => time, "
                             f"...);': the worst-case critical section of each process")
        elif _cls(prop.value) != "NodeList":
            self.kind_error(prop, "a list such as '(p => 2 ms, q => 500 us)'")
        else:
            for (name, value, span), raw in zip(
                    prop.value.items, prop.value.item_props or
                    tuple(() for _ in prop.value.items), strict=True):
                if raw:
                    self.props(list(raw), set(), f"an access to '{d.name}'")
                t = self.time_value(value, prop)
                if t is not None:
                    accesses.append(SharedAccess(name, t, span))
        return SharedData(d.name, tuple(accesses), self.span(d))

    def bus(self, d: Any) -> Bus:
        self.check_end(d, "bus")
        self.reserved(d, "bus")
        p = self.props(d.props, {"bandwidth", "latency", "policy", "frame_overhead"}, "a bus")
        overhead = self.integer(p.get("frame_overhead"))
        if overhead is not None and overhead < 0:
            self.kind_error(p["frame_overhead"], "a whole number of bits >= 0")
            overhead = None
        return Bus(
            name=d.name,
            bandwidth_bps=self.integer(p.get("bandwidth")),
            latency_ns=self.time(p.get("latency")) or 0,
            policy=self.enum(p.get("policy"), BusPolicy) or BusPolicy.FIXED_PRIORITY,
            frame_overhead_bits=overhead or 0,
            span=self.span(d),
            attr_spans={k: v.span for k, v in p.items()},
        )

    def port(self, d: Any) -> Port:
        self.reserved(d, "port", 0)
        kind = PortKind.EVENT_DATA if d.kind.startswith("event") else PortKind.DATA
        p = self.props(d.props or [], {"queue_size", "overflow", "message_size"}, "a port")
        size = p.pop("message_size", None)
        if kind is PortKind.DATA and p:
            first = next(iter(p.values()))
            self.diags.error(
                self.span(first),
                codes.QUEUE_ON_DATA_PORT,
                f"port '{d.name}' is a data port; queue settings need an 'event data' port",
            )
        return Port(
            name=d.name,
            direction=PortDirection(d.direction),
            kind=kind,
            type=d.type,
            queue_size=self.integer(p.get("queue_size"), positive=True),
            overflow=self.enum(p.get("overflow"), Overflow),
            span=self.span(d),
            type_span=offset_span(d, self.path, self.text, d.type),
            attr_spans={k: v.span for k, v in p.items()}
            | ({"message_size": size.span} if size is not None else {}),
            message_size=self.integer(size, positive=True),
        )

    def process(self, d: Any) -> Process:
        self.check_end(d, "process")
        known = {"period", "deadline", "offset", "jitter", "execution_time", "nodes", "priority",
                 "criticality", "implementation", "on_overrun", "on_miss", "preemptible",
                 "released_by"}
        p = self.props(d.props or [], known, "a process")
        exec_time = None
        if "execution_time" in p:
            exec_time = self.exec_time(p["execution_time"].value, p["execution_time"])
        nodes: tuple[Node, ...] | None = None
        if "nodes" in p:
            nodes = self.nodes(p["nodes"])
        period_ns, domain = lower_synth.period(self, p.get("period"))
        released_by = p.get("released_by")
        if released_by is not None and _cls(released_by.value) != "NameValue":
            self.kind_error(released_by, "the name of one of the process's in ports")
            released_by = None
        free_priority = lower_synth.priority_is_free(p.get("priority"))
        return Process(
            name=d.name,
            ports=tuple(self.port(x) for x in d.ports),
            period_ns=period_ns,
            period_domain=domain,
            priority_free=free_priority,
            deadline_ns=self.time(p.get("deadline")),
            offset_ns=self.time(p.get("offset")) or 0,
            jitter_ns=self.time(p.get("jitter")) or 0,
            execution_time=exec_time,
            nodes=nodes,
            priority=None if free_priority else self.integer(p.get("priority")),
            criticality=self.integer(p.get("criticality")),
            implementation=self.implementation(p.get("implementation")),
            on_overrun=self.enum(p.get("on_overrun"), OverrunPolicy),
            on_miss=self.enum(p.get("on_miss"), MissPolicy),
            preemptible=self.boolean(p.get("preemptible"), True),
            span=self.span(d),
            attr_spans={k: v.span for k, v in p.items()},
            released_by=released_by.value.value if released_by is not None else None,
        )

    def nodes(self, prop: Any) -> tuple[Node, ...] | None:
        v = prop.value
        if _cls(v) != "NodeList":
            self.kind_error(prop, "a node list such as '(a => 1 ms, b => 2 ms)'")
            return None
        out = []
        raws = v.item_props or tuple(() for _ in v.items)
        for (name, value, span), raw in zip(v.items, raws, strict=True):
            self.reserved_name(name, span, "node")
            t = self.exec_time(value, prop)
            node_props = self.props(list(raw), {"implementation", "preemptible"},
                                    f"node '{name}'")
            impl = node_props.get("implementation")
            preemptible = self.boolean(node_props.get("preemptible"), True)
            if t is not None:
                out.append(Node(name, t, self.implementation(impl), span,
                                self.span(impl) if impl is not None else span, preemptible))
        return tuple(out)

    def implementation(self, prop: _Prop | None) -> str | None:
        """An ``implementation => "package.module:function"`` string, syntax-checked."""
        if prop is None:
            return None
        v = prop.value
        if _cls(v) != "StrValue":
            self.kind_error(prop, 'a string such as "robot.nodes:steer"')
            return None
        if not _IMPLEMENTATION.match(v.value) or any(
                keyword.iskeyword(part) for part in re.split(r"[.:]", v.value)):
            self.diags.error(
                self.span(v), codes.BAD_IMPLEMENTATION,
                f"implementation \"{v.value}\" is not an importable name; write "
                f"\"package.module:function\" (Python identifiers, not keywords)")
            return None
        return v.value

    def application(self, d: Any) -> Application:
        self.check_end(d, "application")
        synth = lower_synth.AppSynth()
        raw_props = [item for item in d.items if _cls(item) == "Prop"]
        attrs = self.props(raw_props, {"clock_skew"}, "an application")
        acc = _AppItems(synth=synth)
        for item in d.items:
            handler = _APP_ITEMS.get(item)
            if handler is not None:
                handler(self, item, acc)
        processes, spans = acc.processes, acc.spans
        connections, bindings, modes, flows = acc.connections, acc.bindings, acc.modes, acc.flows
        return Application(
            name=d.name,
            processes=tuple(processes),
            connections=tuple(connections),
            bindings=tuple(bindings),
            modes=tuple(modes),
            flows=tuple(flows),
            span=self.span(d),
            process_spans=spans,
            **synth.fields(),
            clock_skew_ns=self.time(attrs.get("clock_skew")) or 0,
            apart=tuple(acc.apart),
            attr_spans={k: v.span for k, v in attrs.items()},
            transitions=tuple(acc.transitions),
        )

    def connection(self, c: Any) -> Connection:
        p = self.props(
            c.props or [], {"timing", "queue_size", "overflow", "transfer_time", "bus",
                            "priority"}, "a connection"
        )
        bus = p.get("bus")
        if bus is not None and _cls(bus.value) != "NameValue":
            self.kind_error(bus, "the name of a bus")
            bus = None
        (sp, so), (dp, do) = _ref(c.src), _ref(c.dst)
        return Connection(
            src_process=sp,
            src_port=so,
            dst_process=dp,
            dst_port=do,
            timing=self.enum(p.get("timing"), Timing) or Timing.DELAYED,
            queue_size=self.integer(p.get("queue_size"), positive=True),
            overflow=self.enum(p.get("overflow"), Overflow),
            transfer_ns=self.time(p.get("transfer_time")) or 0,
            span=self.span(c),
            attr_spans={k: v.span for k, v in p.items()},
            bus=bus.value.value if bus is not None else None,
            priority=self.integer(p.get("priority")),
        )

    def mode(self, m: Any) -> Mode:
        self.check_end(m, "mode")
        processes: list[str] | None = None
        nodes: list[tuple[str, str]] = []
        refs: dict[str, Span] = {}
        for item in m.items:
            if _cls(item) == "ModeProcesses":
                processes = (processes or []) + [r.name for r in item.names]
                for r in item.names:
                    refs.setdefault(r.name, self.span(r))
            else:
                for r in item.nodes:
                    pname, nname = _ref(r)
                    nodes.append((pname, nname))
                    refs.setdefault(f"{pname}.{nname}", self.span(item))
        return Mode(
            name=m.name,
            initial=bool(m.initial),
            processes=tuple(processes) if processes is not None else None,
            nodes=tuple(nodes),
            span=self.span(m),
            ref_spans=refs,
        )

    def transition(self, t: Any) -> ModeTransition:
        """``mode a -> b when P.PORT;`` (names are checked by validation)."""
        process, port = _ref(t.event)
        pos = t._tx_position
        m = re.compile(r"\bwhen\s+").search(self.text, pos)
        event_span = self.offset_span(m.end()) if m else self.span(t)
        return ModeTransition(
            src=t.src.name, dst=t.dst.name, process=process, port=port, span=self.span(t),
            ref_spans={"src": self.span(t.src), "dst": self.span(t.dst), "event": event_span},
        )

    def flow(self, f: Any) -> Flow:
        self.reserved(f, "flow")
        p = self.props(f.props or [], {"latency", "age"}, "a flow")
        steps = tuple(
            FlowStep(*_ref(s.src), *_ref(s.dst), self.span(s)) for s in f.steps
        )
        return Flow(f.name, steps, self.time(p.get("latency")), self.span(f),
                    attr_spans={k: v.span for k, v in p.items()},
                    age_ns=self.time(p.get("age")))


def lower(tree: Any, path: str, text: str, diags: Diagnostics) -> Lowered:
    """Lower one parsed file; ``text`` is what was parsed (comments blanked out)."""
    lw = _Lowerer(path, text, diags)
    out = Lowered(path)
    if not hasattr(tree, "decls"):  # textX returns "" for a file with nothing in it
        return out
    out.imports = [(imp.path[1:-1], lw.span(imp)) for imp in tree.imports]
    for d in tree.decls:
        lower_decl, into = _DECLS[d]
        getattr(out, into).append(lower_decl(lw, d))
    return out


# --------------------------------------------------------------------------- dispatch

_DECLS: RuleTable[tuple[Callable[[_Lowerer, Any], Any], str]] = RuleTable(
    "metah.tx", "Decl", {
        "TypeDecl": (_Lowerer.type_decl, "types"),
        "ProcessorDecl": (_Lowerer.processor, "processors"),
        "BusDecl": (_Lowerer.bus, "buses"),
        "SharedDecl": (_Lowerer.shared, "shared"),
        "ProcessDecl": (_Lowerer.process, "processes"),
        "ApplicationDecl": (_Lowerer.application, "applications"),
    })
"""Top-level declarations: how each is lowered and which :class:`Lowered` list gets it."""


@dataclass(slots=True)
class _AppItems:
    """What an application's items add up to, in source order."""

    synth: lower_synth.AppSynth
    processes: list[str] = field(default_factory=list)
    spans: dict[str, Span] = field(default_factory=dict)
    connections: list[Connection] = field(default_factory=list)
    bindings: list[Binding] = field(default_factory=list)
    apart: list[Apart] = field(default_factory=list)
    modes: list[Mode] = field(default_factory=list)
    transitions: list[ModeTransition] = field(default_factory=list)
    flows: list[Flow] = field(default_factory=list)


def _app_processes(lw: _Lowerer, item: Any, acc: _AppItems) -> None:
    for ref in item.names:
        acc.processes.append(ref.name)
        acc.spans.setdefault(ref.name, lw.span(ref))


def _app_bind(lw: _Lowerer, item: Any, acc: _AppItems) -> None:
    names = tuple(r.name for r in item.names) if item.names else None
    acc.bindings.append(Binding(item.processor.name, names, lw.span(item)))


def _app_apart(lw: _Lowerer, item: Any, acc: _AppItems) -> None:
    acc.apart.append(Apart(tuple(r.name for r in item.names), lw.span(item),
                           {r.name: lw.span(r) for r in item.names}))


def _app_modes(lw: _Lowerer, item: Any, acc: _AppItems) -> None:
    acc.modes.extend(lw.mode(m) for m in item.modes)
    acc.transitions.extend(lw.transition(t) for t in item.transitions)


def _app_synth(lw: _Lowerer, item: Any, acc: _AppItems) -> None:
    lower_synth.app_item(lw, item, acc.synth)


_APP_ITEMS: RuleTable[Callable[[_Lowerer, Any, _AppItems], None]] = RuleTable(
    "metah.tx", "AppItem", {
        "ProcessesClause": _app_processes,
        "ConnectionsClause": lambda lw, it, acc: acc.connections.extend(
            lw.connection(c) for c in it.connections),
        "BindClause": _app_bind,
        "ApartClause": _app_apart,
        "ModesClause": _app_modes,
        "FlowsClause": lambda lw, it, acc: acc.flows.extend(lw.flow(f) for f in it.flows),
        **{kind: _app_synth for kind in lower_synth.SYNTH_ITEMS},
    }, rest=("Prop",))
"""Application items (the ``Prop`` items are system attributes, read beforehand)."""


def _cls(obj: Any) -> str:
    if isinstance(obj, _Val):
        return obj.kind
    return type(obj).__name__


def _ref(text: str) -> tuple[str, str]:
    """``"proc . port"`` -> ``("proc", "port")``."""
    a, b = text.split(".", 1)
    return a.strip(), b.strip()


def _describe(v: Any) -> str:
    kind = _cls(v)
    if kind == "TimeValue":
        return f"the time '{v.amount} {v.unit}'"
    if kind == "RangeValue":
        return "a time range"
    if kind == "NumberValue":
        return f"the number '{v.amount}'"
    if kind == "StrValue":
        return "a string"
    if kind == "NameValue":
        return f"the name '{v.value}'"
    if kind == "NodeList":
        return "a node list"
    if kind == "OneOf":
        return "a choice 'one of (...)'"
    return "this value"
