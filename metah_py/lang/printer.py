"""Canonical pretty-printer: :class:`~metah_py.model.System` -> ``.mh`` text, comments kept.

Parse -> print -> parse yields an equal model (spans aside); ``metah fmt`` and the
MissionLab translator both emit through :func:`format_system`. Layout is fixed: two-space
indentation, port names padded to a column, times in the largest unit that keeps them
exact (:func:`~metah_py.lang.times.format_time`), lists wrapped at 96 columns, trailing
comments of consecutive lines aligned. A model read from a file keeps the order in which
its declarations, attributes and clauses were written, and an attribute written with its
default value (``offset => 0 ms;``) stays; a model built in code (the translator) prints
in the canonical order of ``docs/language.md`` and omits defaults.

How comments survive
--------------------
Printing first builds a tree of :class:`Item` from the model: one item per construct
(declaration, port, attribute, node, connection, binding, mode, flow, ...), each holding
the source span(s) at which the model says the construct was written (its *anchors*).
Given the file's :class:`~metah_py.lang.source.Layout` (``metah fmt`` reads it with
:func:`metah_py.lang.load_with_layout`), :func:`_attach` then places every comment by
position alone:

- inside a construct that has a body (a block, a node list, a ``{ ... }`` property block):
  handled at that level, recursively;
- after code on the line where a construct ends: that construct's trailing comment;
  on a block's first line: the block's head comment; on a keyword line such as
  ``attributes`` or ``connections``: that keyword's trailing comment;
- otherwise (an own-line comment, or one inside a one-line construct): a leading comment
  of the next construct in the same block, or, when none follows, a closing comment
  printed before the block's ``end``.

A block with a comment inside is printed in its multi-line form (``nodes => (`` one node
per line ``);``, ``{`` one property per line ``};``). A blank line in the source before a
construct or an own-line comment is kept (several collapse to one), except right after a
block's head. ``fmt(fmt(x)) == fmt(x)``; ``tests/lang/test_fmt.py`` checks that the
comments (as a sequence) and the model survive, on random models with comments at every
position.

Extending the printer for new syntax
------------------------------------
1. Keep the construct's source span in the model: a ``span`` field on its dataclass, or
   an entry in its owner's ``attr_spans`` (attributes: :meth:`_Lowerer.props` already
   records them), always with ``compare=False``.
2. Build an :class:`Item` for it in its owner's builder below, passing that span as
   ``anchors``: ``_leaf(f"on_overrun => {p.on_overrun};", p.attr_spans.get("on_overrun"))``
   for a one-line attribute (add it to the list in :func:`_process_attrs`), or an item with
   ``children=`` and ``close=`` (and ``flat=`` for a one-line form) for something with a
   body. A new top-level declaration goes into :func:`_declarations` with its ``kind``.
3. Nothing else: comments attach to the new item by position. An item with no anchor
   still prints, and comments near it attach to its neighbours: a comment is never lost
   (the fmt property test fails if one is), only placed less precisely.
"""

from __future__ import annotations

import bisect
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field

from metah_py.diagnostics import Span
from metah_py.lang import printer_synth
from metah_py.lang.source import Comment, Layout, Pos
from metah_py.lang.times import format_time
from metah_py.model import (
    Application,
    Bus,
    Choice,
    Connection,
    ExecTime,
    Flow,
    LockProtocol,
    Mode,
    ModeTransition,
    Node,
    Port,
    PortKind,
    Process,
    Processor,
    Scheduling,
    SharedData,
    System,
    Timing,
)

_WIDTH = 96
_INDENT = "  "


@dataclass(eq=False)
class Item:
    """One printed construct.

    ``text`` is a leaf's text (continuation lines of a wrapped list follow ``\\n``, indented
    relative to the item) or a block's head line. A block has ``close`` (its last line,
    e.g. ``end p;`` or ``);``), ``children`` and optionally ``flat``, its one-line form
    used when no comment sits inside it. ``sep`` ends every child line but the last
    (``,`` in a node list). ``group`` names the keyword (``attributes``, ``connections``,
    ...) that introduces a run of such items; ``kind`` groups top-level one-liners
    (``type``, ``import``) without blank lines between them.
    """

    text: str
    anchors: tuple[Span, ...] = ()
    children: list[Item] = field(default_factory=list)
    close: str | None = None
    flat: str | None = None
    sep: str = ""
    group: str | None = None
    kind: str = ""
    keyword: bool = False
    indent: int = 0  # extra depth (items under ``connections``; ``attributes`` is outdented)
    # Placed by _attach:
    leading: list[Comment] = field(default_factory=list)
    trailing: Comment | None = None
    head_comment: Comment | None = None
    closing: list[Comment] = field(default_factory=list)
    blank: bool = False

    @property
    def is_block(self) -> bool:
        return self.close is not None


def _leaf(text: str, *anchors: Span | None, group: str | None = None, kind: str = "") -> Item:
    return Item(text, _spans(anchors), group=group, kind=kind)


def _spans(anchors: Iterable[Span | None]) -> tuple[Span, ...]:
    return tuple(a for a in anchors if a is not None and a.line > 0)


def format_system(system: System, only_path: str | None = None,
                  layout: Layout | None = None) -> str:
    """The model as ``.mh`` text.

    ``only_path``: print only the declarations that come from that file (plus its
    ``import`` lines), as ``metah fmt`` does for a file that imports others.
    ``layout``: the comments and blank lines of that file, woven back in.
    """
    items = _declarations(system, only_path)
    closing: list[Comment] = []
    if layout is not None:
        root = Item("", children=items)
        _attach(root, list(layout.comments), layout, top=True)
        _blanks(items, layout)
        closing = root.closing
    lines: list[_Line] = []
    for i, item in enumerate(items):
        prev = items[i - 1] if i else None
        force = prev is not None and not (item.kind and item.kind == prev.kind)
        _render(item, 0, "", lines, first_blank=force, after_first=prev is not None)
    for c in closing:
        if c.blank_before and lines:
            lines.append(None)
        lines.append((0, c.text, None))
    return _join(lines)


# --- building the item tree -----------------------------------------------------------


def _declarations(system: System, only_path: str | None) -> list[Item]:
    def own(span: Span) -> bool:
        return only_path is None or span.path == only_path

    spans = system.import_spans
    imports = [
        _leaf(f"import {_string(imp)};", spans[i] if i < len(spans) else None, kind="import")
        for i, imp in enumerate(system.imports)
    ]
    decls = [_leaf(f"type {t.name};", t.span, kind="type") for t in system.types if own(t.span)]
    decls += [_processor(p) for p in system.processors if own(p.span)]
    decls += [_bus(b) for b in system.buses if own(b.span)]
    decls += [_shared(d) for d in system.shared if own(d.span)]
    decls += [_process(p) for p in system.processes if own(p.span)]
    decls += [_application(a) for a in system.applications if own(a.span)]
    return imports + _ordered(decls)


def _ordered(items: list[Item]) -> list[Item]:
    """Items in source order when they were read from a file; an item without a source
    position keeps its place after its predecessor in canonical order."""
    keys: list[tuple[str, int, int]] = []
    last = ("", 0, 0)
    for it in items:
        if it.anchors:
            a = it.anchors[0]
            last = (a.path, a.line, a.col)
        keys.append(last)
    order = sorted(range(len(items)), key=lambda i: keys[i])
    return [items[i] for i in order]


# keyword -> (depth of its line, depth of its items), relative to the block's children
_KEYWORD_INDENT = {"attributes": (-1, 0)}


def _with_keywords(items: list[Item]) -> list[Item]:
    """Insert the keyword line (``attributes``, ``connections``, ...) before each run of
    items of its group; items under ``connections``, ``modes``, ``flows`` are indented."""
    out: list[Item] = []
    prev: str | None = None
    for it in items:
        if it.group is not None:
            kw_indent, it.indent = _KEYWORD_INDENT.get(it.group, (0, 1))
            if it.group != prev:
                out.append(Item(it.group, keyword=True, indent=kw_indent))
        prev = it.group
        out.append(it)
    return out


def _block(head: str, close: str, anchors: Sequence[Span | None], children: list[Item],
           flat: str | None = None, sep: str = "", group: str | None = None,
           kind: str = "") -> Item:
    return Item(head, _spans(anchors), children, close, flat, sep, group, kind)


def _props(head: str, items: list[Item], anchor: Span | None, group: str | None = None
           ) -> Item:
    """A construct with an optional ``{ name => value; ... }`` property block: a leaf
    ``head;`` without properties."""
    if not items:
        return _leaf(f"{head};", anchor, group=group)
    items = _ordered(items)
    flat = f"{head} {{ {' '.join(i.text for i in items)} }};"
    return _block(f"{head} {{", "};", [anchor], items, flat=flat, group=group)


def _attr(name: str, value: str, spans: dict[str, Span]) -> Item:
    return _leaf(f"{name} => {value};", spans.get(name))


def _processor(p: Processor) -> Item:
    at = p.attr_spans
    attrs = [_attr("scheduling", p.scheduling.value, at)]
    if p.context_switch_ns or "context_switch" in at:
        attrs.append(_attr("context_switch", format_time(p.context_switch_ns), at))
    if p.dispatch_overhead_ns or "dispatch_overhead" in at:
        attrs.append(_attr("dispatch_overhead", format_time(p.dispatch_overhead_ns), at))
    if p.protocol is not LockProtocol.NONE or "protocol" in at:
        attrs.append(_attr("protocol", p.protocol.value, at))
    return _block(f"processor {p.name} is", f"end {p.name};", [p.span], _ordered(attrs))


def _shared(d: SharedData) -> Item:
    items = [_leaf(f"{a.process} => {format_time(a.critical_ns)}", a.span)
             for a in d.accesses]
    flat = _wrap("access => (", [i.text for i in items], 1, ");", hang=" " * 11)
    access = _block("access => (", ");", [d.accesses[0].span if d.accesses else None],
                    items, flat=flat, sep=",")
    return _block(f"shared data {d.name} is", f"end {d.name};", [d.span], [access])


def _bus(b: Bus) -> Item:
    at = b.attr_spans
    attrs = []
    if b.bandwidth_bps is not None:
        attrs.append(_attr("bandwidth", str(b.bandwidth_bps), at))
    if b.latency_ns or "latency" in at:
        attrs.append(_attr("latency", format_time(b.latency_ns), at))
    attrs.append(_attr("policy", b.policy.value, at))
    if b.frame_overhead_bits or "frame_overhead" in at:
        attrs.append(_attr("frame_overhead", str(b.frame_overhead_bits), at))
    return _block(f"bus {b.name} is", f"end {b.name};", [b.span], _ordered(attrs))


def _port(p: Port, width: int) -> Item:
    props = []
    if p.message_size is not None:
        props.append(_attr("message_size", str(p.message_size), p.attr_spans))
    if p.queue_size is not None:
        props.append(_attr("queue_size", str(p.queue_size), p.attr_spans))
    if p.overflow is not None:
        props.append(_attr("overflow", p.overflow.value, p.attr_spans))
    kind = "event data" if p.kind is PortKind.EVENT_DATA else "data"
    return _props(f"{p.name:<{width}} : {p.direction.value} {kind} {p.type}", props, p.span)


def _exec(t: ExecTime) -> str:
    if t.best is None:
        return format_time(t.worst)
    return f"{format_time(t.best)} .. {format_time(t.worst)}"


def _process_attrs(p: Process) -> list[Item]:
    at = p.attr_spans
    attrs: list[Item] = []
    if p.period_domain is not None:
        attrs.append(_attr("period", printer_synth.period_domain(p.period_domain), at))
    elif p.period_ns is not None:
        attrs.append(_attr("period", format_time(p.period_ns), at))
    if p.deadline_ns is not None:
        attrs.append(_attr("deadline", format_time(p.deadline_ns), at))
    if p.offset_ns or "offset" in at:
        attrs.append(_attr("offset", format_time(p.offset_ns), at))
    if p.jitter_ns or "jitter" in at:
        attrs.append(_attr("jitter", format_time(p.jitter_ns), at))
    if p.released_by is not None:
        attrs.append(_attr("released_by", p.released_by, at))
    if p.execution_time is not None:
        attrs.append(_attr("execution_time", _exec(p.execution_time), at))
    if p.nodes is not None:
        nodes = [_leaf(f"{n.name} => {_exec(n.time)}{_node_props(n)}", n.span)
                 for n in p.nodes]
        flat = _wrap("nodes => (", [n.text for n in nodes], 1, ");", hang=" " * 10)
        attrs.append(_block("nodes => (", ");", [at.get("nodes")], nodes, flat=flat, sep=","))
    if p.priority_free:
        attrs.append(_attr("priority", "free", at))
    elif p.priority is not None:
        attrs.append(_attr("priority", str(p.priority), at))
    if p.criticality is not None:
        attrs.append(_attr("criticality", str(p.criticality), at))
    if p.implementation is not None:
        attrs.append(_attr("implementation", f'"{p.implementation}"', at))
    if p.on_overrun is not None:
        attrs.append(_attr("on_overrun", p.on_overrun.value, at))
    if p.on_miss is not None:
        attrs.append(_attr("on_miss", p.on_miss.value, at))
    if not p.preemptible or "preemptible" in at:
        attrs.append(_attr("preemptible", "true" if p.preemptible else "false", at))
    return attrs


def _node_props(n: Node) -> str:
    props = []
    if n.implementation is not None:
        props.append(f'implementation => "{n.implementation}";')
    if not n.preemptible:
        props.append("preemptible => false;")
    return f" {{ {' '.join(props)} }}" if props else ""


def _process(p: Process) -> Item:
    width = max((len(x.name) for x in p.ports), default=0)
    ports = _ordered([_port(x, width) for x in p.ports])
    attrs = _ordered(_process_attrs(p))
    for a in attrs:
        a.group = "attributes"
    return _block(f"process {p.name} is", f"end {p.name};", [p.span],
                  _with_keywords(ports + attrs))


def _wrap(prefix: str, names: Sequence[str], depth: int, close: str = ";",
          hang: str = _INDENT) -> str:
    """``prefix a, b, c;`` wrapped at the page width; continuation lines start with
    ``hang`` (relative to the first line)."""
    indent = len(_INDENT) * depth
    lines: list[str] = []
    line = prefix
    for i, n in enumerate(names):
        piece = (" " if i == 0 and not prefix.endswith("(") else ", " if i else "") + n
        if i and indent + len(line) + len(piece) + len(close) > _WIDTH:
            lines.append(line + ",")
            line = hang + n
        else:
            line += piece
    lines.append(line + close)
    return "\n".join(lines)


def _connection(c: Connection) -> Item:
    at = c.attr_spans
    props = []
    if c.timing is not Timing.DELAYED or "timing" in at:
        props.append(_attr("timing", c.timing.value, at))
    if c.queue_size is not None:
        props.append(_attr("queue_size", str(c.queue_size), at))
    if c.overflow is not None:
        props.append(_attr("overflow", c.overflow.value, at))
    if c.transfer_ns or "transfer_time" in at:
        props.append(_attr("transfer_time", format_time(c.transfer_ns), at))
    if c.bus is not None:
        props.append(_attr("bus", c.bus, at))
    if c.priority is not None:
        props.append(_attr("priority", str(c.priority), at))
    head = f"{c.src_process}.{c.src_port} -> {c.dst_process}.{c.dst_port}"
    return _props(head, props, c.span, group="connections")


def _mode(m: Mode) -> Item:
    items = []
    if m.processes is not None:
        items.append(_leaf(_wrap("processes", m.processes, 3),
                           *(m.ref_spans.get(n) for n in m.processes)))
    if m.nodes:
        refs = [f"{p}.{n}" for p, n in m.nodes]
        items.append(_leaf(_wrap("nodes", refs, 3), *(m.ref_spans.get(r) for r in refs)))
    head = f"{'initial ' if m.initial else ''}mode {m.name} is"
    return _block(head, f"end {m.name};", [m.span], _ordered(items), group="modes")


def _transition(t: ModeTransition) -> Item:
    return _leaf(f"mode {t.src} -> {t.dst} when {t.process}.{t.port};", t.span, group="modes")


def _flow(f: Flow) -> Item:
    steps = ", ".join(
        f"{s.src_process}.{s.src_port} -> {s.dst_process}.{s.dst_port}" for s in f.steps
    )
    props = []
    if f.latency_ns is not None:
        props.append(_attr("latency", format_time(f.latency_ns), f.attr_spans))
    if f.age_ns is not None:
        props.append(_attr("age", format_time(f.age_ns), f.attr_spans))
    return _props(f"flow {f.name} : {steps}", props, f.span, group="flows")


def _choice(c: Choice) -> Item:
    options = []
    for o in c.options:
        items = []
        if o.processes:
            items.append(_leaf(_wrap("processes", o.processes, 3),
                               *(o.ref_spans.get(n) for n in o.processes)))
        if o.nodes:
            refs = [f"{p}.{n}" for p, n in o.nodes]
            items.append(_leaf(_wrap("nodes", refs, 3), *(o.ref_spans.get(r) for r in refs)))
        items.append(_leaf(f"quality => {o.quality_text};"))
        options.append(_block(f"option {o.name} is", f"end {o.name};", [o.span],
                              _ordered(items)))
    return _block(f"choice {c.name} is", f"end {c.name};", [c.span], options)


def _application(a: Application) -> Item:
    items: list[Item] = []
    if a.processes:
        items.append(_leaf(_wrap("processes", a.processes, 1),
                           *(a.process_spans.get(n) for n in a.processes)))
    if a.clock_skew_ns or "clock_skew" in a.attr_spans:
        items.append(_attr("clock_skew", format_time(a.clock_skew_ns), a.attr_spans))
    items += [_choice(c) for c in a.choices]
    items += [_connection(c) for c in a.connections]
    for b in a.bindings:
        if b.processes is None:
            items.append(_leaf(f"on {b.processor};", b.span))
        else:
            items.append(_leaf(_wrap(f"on {b.processor} (", b.processes, 1, ");"), b.span))
    items += [_leaf(_wrap("apart (", ap.processes, 1, ");"), ap.span) for ap in a.apart]
    items += [_mode(m) for m in a.modes]
    items += [_transition(t) for t in a.transitions]
    items += [_flow(f) for f in a.flows]
    items += [_leaf(printer_synth.harmonic(h), h.span) for h in a.harmonic]
    items += [_leaf(printer_synth.constant(c), c.span) for c in a.constants]
    items += [_leaf(printer_synth.parameter(p), p.span) for p in a.parameters]
    items += [_leaf(printer_synth.constraint(c), c.span) for c in a.constraints]
    return _block(f"application {a.name} is", f"end {a.name};", [a.span],
                  _with_keywords(_ordered(items)))


def _string(s: str) -> str:
    return f'"{s}"'


# --- placing comments -----------------------------------------------------------------


def _extent(item: Item, layout: Layout) -> tuple[Pos, Pos]:
    starts = [(a.line, a.col) for a in item.anchors]
    return min(starts), max(layout.end_of(s) for s in starts)


def _attach(owner: Item, comments: list[Comment], layout: Layout, top: bool = False) -> None:
    """Give each comment (all inside ``owner``, in source order) its place among
    ``owner``'s children; recurse into children with a body. See the module docstring.
    Anchored children are in source order, so each comment is placed by bisection."""
    kids = owner.children
    index = {id(k): i for i, k in enumerate(kids)}
    placed = [(_extent(k, layout), k) for k in kids if k.anchors]
    starts = [s for (s, _), _ in placed]
    inner: dict[int, list[Comment]] = {}
    head_line = owner.anchors[0].line if owner.anchors and not top else -1
    for c in comments:
        p = c.pos
        i = bisect.bisect_right(starts, p) - 1  # the last child starting at or before c
        if i >= 0 and p < placed[i][0][1]:
            host = placed[i][1]
            if host.is_block:
                inner.setdefault(id(host), []).append(c)
            else:
                host.leading.append(c)
            continue
        nxt = placed[i + 1][1] if i + 1 < len(placed) else None
        if c.trailing:
            if i >= 0 and _end_line(placed[i][0][1]) == c.line and placed[i][1].trailing is None:
                placed[i][1].trailing = c
                continue
            if c.line == head_line and owner.head_comment is None and i < 0:
                owner.head_comment = c
                continue
            j = index[id(nxt)] if nxt is not None else len(kids)
            if (j > 0 and kids[j - 1].keyword and kids[j - 1].trailing is None
                    and (nxt is None or not nxt.leading)):
                kids[j - 1].trailing = c
                continue
        if nxt is not None:
            nxt.leading.append(c)
        else:
            owner.closing.append(c)
    for k in kids:
        if id(k) in inner:
            _attach(k, inner[id(k)], layout)


def _end_line(end: Pos) -> int:
    """The line of a construct's last character, from the position just past it."""
    return end[0]


def _blanks(items: list[Item], layout: Layout, after: Pos = (0, 0)) -> None:
    """Mark the items (and keyword lines) that a blank line precedes in the source."""
    for i, it in enumerate(items):
        if not it.anchors:
            continue
        anchor, end = _extent(it, layout)
        start = layout.outer_start(anchor, after)
        keyword = items[i - 1] if i and items[i - 1].keyword else None
        if keyword is not None and start == anchor:  # `attributes`: no construct of its own
            at = layout.find_word(keyword.text, after, anchor)
            start = at if at is not None else start
        if keyword is not None and start < anchor:
            # the blank line before `connections` belongs to the keyword line
            keyword.blank = layout.blank_before(start)
            it.blank = layout.blank_before(anchor)
        else:
            # a blank line right above the item counts too when its enclosing construct
            # opened on an earlier line (`nodes => (  -- c` then a blank, then `a => ...`)
            it.blank = layout.blank_before(start) or (
                start[0] < anchor[0] and layout.blank_before(anchor))
        _blanks(it.children, layout, anchor)
        after = end


# --- rendering ------------------------------------------------------------------------

# (depth, code, trailing comment) or None for a blank line
_Line = tuple[int, str, str | None] | None


def _has_comments(item: Item) -> bool:
    return bool(item.head_comment or item.closing or any(
        k.leading or k.trailing or _has_comments(k) for k in item.children))


def _render(item: Item, depth: int, sep: str, out: list[_Line], *, first_blank: bool,
            after_first: bool) -> None:
    """Append ``item``'s lines. ``first_blank``: a blank line must precede it;
    ``after_first``: something precedes it in its block (a source blank line may be kept)."""
    depth += item.indent
    for c in item.leading:
        if first_blank or (after_first and c.blank_before):
            out.append(None)
        out.append((depth, c.text, None))
        first_blank, after_first = False, True
    if first_blank or (after_first and item.blank):
        out.append(None)
    tail = item.trailing.text if item.trailing else None
    one = item.text if not item.is_block else item.flat if not _has_comments(item) else None
    if one is not None:
        lines = one.split("\n")
        for ln in lines[:-1]:
            out.append((depth, ln, None))
        out.append((depth, lines[-1] + sep, tail))
        return
    out.append((depth, item.text, item.head_comment.text if item.head_comment else None))
    n = len(item.children)
    for i, k in enumerate(item.children):
        _render(k, depth + 1, item.sep if i < n - 1 else "", out,
                first_blank=False, after_first=i > 0)
    for j, c in enumerate(item.closing):
        if c.blank_before and (n or j):
            out.append(None)
        out.append((depth + 1, c.text, None))
    out.append((depth, (item.close or "") + sep, tail))


def _join(lines: list[_Line]) -> str:
    """The text, with the trailing comments of consecutive lines (same depth) aligned two
    columns after the longest code among them."""
    col: dict[int, int] = {}
    run: list[tuple[int, int]] = []  # (line index, code width)

    def flush() -> None:
        width = max((w for _, w in run), default=0)
        for i, _ in run:
            col[i] = width + 2
        run.clear()

    prev_depth = -1
    for i, ln in enumerate(lines):
        if ln is None or ln[2] is None or ln[0] != prev_depth:
            flush()
        if ln is not None and ln[2] is not None:
            run.append((i, len(_INDENT) * ln[0] + len(ln[1])))
        prev_depth = ln[0] if ln is not None else -1
    flush()
    out: list[str] = []
    for i, ln in enumerate(lines):
        if ln is None:
            out.append("")
            continue
        depth, code, comment = ln
        text = _INDENT * depth + code
        if comment is not None:
            text = text.ljust(col[i]) + comment
        out.append(text)
    return "\n".join(out) + "\n" if out else ""


__all__ = ["Item", "Scheduling", "format_system"]
