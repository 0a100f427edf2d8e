"""Graphviz diagrams of a model and of translated MissionLab missions.

Three views, each a pure function returning ``{file name: DOT text}``:

* :func:`architecture_views` -- per application and mode: processors as clusters,
  processes as clusters of their nodes, connections as edges labelled with their timing
  semantics, the producer:consumer rate ratio and the buffer slots / queue capacity the
  analysis computed; over- and under-sampling coloured, infeasible processes red with
  response and deadline in the label (``docs/visualize.md`` has the legend).
* :func:`dataflow_views` -- a robot :class:`~metah_py.translate.network.Network`, nodes
  coloured by derived period (:func:`metah_py.translate.periods.derive_periods`); one
  view of the whole network and one per mode (the nodes active in that mode).
* :func:`behaviour_view` -- FSA states and transitions, the behaviour of each state,
  the CNL nodes behind each behaviour and the process each node runs in (the paper's
  Figures 4 and 7).

Output is deterministic: declaration or sorted order everywhere, no timestamps.
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterable
from dataclasses import dataclass, replace

from metah_py.analysis.dataflow import BufferReport, Sampling
from metah_py.analysis.render import pct, policy_name, response_cell, verdict_sentence
from metah_py.analysis.report import (
    ModeReport,
    ProcessorReport,
    ProcessReport,
    ResponseKind,
    SystemReport,
)
from metah_py.analysis.scaling import LimitStatus
from metah_py.generate.dotgraph import Cluster, Edge, Graph, Node, render_graph
from metah_py.generate.templates import HtmlLabel
from metah_py.lang.times import format_time_or as _t  # the one optional-time formatter
from metah_py.model import Application, Mode, PortKind, Process, System, Timing
from metah_py.output import file_part
from metah_py.translate.emit import Translation
from metah_py.translate.network import Fsa, FsaState, Network
from metah_py.translate.periods import Activation, node_predecessors

__all__ = [
    "PERIOD_COLOURS",
    "SAMPLING_COLOURS",
    "TIMING_STYLES",
    "architecture_views",
    "behaviour_view",
    "dataflow_views",
    "file_part",
]

FONT = "Helvetica"
RED = "#c0392b"
RED_FILL = "#fadbd8"
OK_FILL = "#eaf5ea"
GREY = "#9e9e9e"
TIMING_STYLES: dict[Timing, dict[str, str]] = {
    Timing.DELAYED: {"style": "solid", "penwidth": "1.2"},
    Timing.IMMEDIATE: {"style": "bold", "penwidth": "2.4"},
    Timing.SAMPLED: {"style": "dashed", "penwidth": "1.2"},
}
SAMPLING_COLOURS: dict[Sampling, str] = {
    Sampling.SAME_RATE: "#333333",
    Sampling.OVER_SAMPLING: "#1f77b4",
    Sampling.UNDER_SAMPLING: "#e67e22",
}
# Fill colours of periods, fastest first (ColorBrewer Set3, colour-blind friendlier order).
PERIOD_COLOURS = ("#fb8072", "#80b1d3", "#fdb462", "#b3de69", "#bebada", "#ffffb3",
                  "#8dd3c7", "#fccde5", "#bc80bd", "#ccebc5", "#ffed6f", "#d9d9d9")


# --------------------------------------------------------------------------- architecture


def architecture_views(system: System, report: SystemReport,
                       modes: Iterable[str] | None = None) -> dict[str, str]:
    """``{"<app>.<mode>.architecture.dot": text}`` for every application and mode (all
    modes, or only ``modes``) of ``system``, drawn with its analysis ``report`` (which
    must cover those modes: :func:`metah_py.analysis.system.analyse_system`).

    Modes whose drawings differ only in their name (the same processes, nodes and
    figures: many FSA states of a translated mission) share one drawing, titled with
    every mode it shows; each mode still has its file, and Graphviz lays the drawing out
    once (:func:`metah_py.generate.dotgraph.render_images` renders equal texts once)."""
    wanted = None if modes is None else set(modes)
    out: dict[str, str] = {}
    by_app = {a.name: a for a in report.applications}
    for app in system.applications:
        app_rep = by_app.get(app.name)
        if app_rep is None:
            continue
        mode_decls = {m.name: m for m in app.modes}
        groups: dict[str, list[tuple[str, Graph, bool]]] = {}  # drawing -> its modes
        for mrep in app_rep.modes:
            if wanted is not None and mrep.name not in wanted:
                continue
            mode = mode_decls.get(mrep.name, Mode(mrep.name, initial=True))
            graph = architecture_graph(system, app, mode, mrep)
            neutral = replace(graph, name="", comment=[],
                              attrs={**graph.attrs, "label": ""})
            key = repr(neutral)  # dataclasses of str/int/dict: equal repr, equal drawing
            groups.setdefault(key, []).append((mrep.name, graph, mrep.initial))
        for members in groups.values():
            graph = members[0][1] if len(members) == 1 else _shared_view(app, members)
            text = render_graph(graph, "architecture.dot.j2")
            for name, _, _ in members:
                out[f"{file_part(app.name)}.{file_part(name)}.architecture.dot"] = text
    return dict(sorted(out.items()))


SHARED_TITLE_MODES = 4
"""A shared drawing's title names up to this many modes (its comment names them all)."""


def _shared_view(app: Application, members: list[tuple[str, Graph, bool]]) -> Graph:
    """The drawing of several modes that show the same thing: the first one's graph,
    titled and commented with every mode."""
    names = [n for n, _, _ in members]
    first = members[0][1]
    shown = ", ".join(n + (" (initial)" if initial else "")
                      for n, _, initial in members[:SHARED_TITLE_MODES])
    if len(names) > SHARED_TITLE_MODES:
        shown += f" and {len(names) - SHARED_TITLE_MODES} more"
    verdict = str(first.attrs["label"]).split(": ", 1)[-1]
    title = f"{app.name}, modes {shown} (the same processes and nodes): {verdict}"
    return replace(first, name=f"{app.name}.{names[0]}",
                   comment=[f"metah gen dot: application {app.name}, modes "
                            + ", ".join(names)],
                   attrs={**first.attrs, "label": title})


def _process_label(p: Process, pr: ProcessReport | None) -> str:
    if pr is None:
        return f"{p.name}\ninactive in this mode"
    lines = [p.name, f"T {_t(pr.period_ns)}   D {_t(pr.deadline_ns)}   "
                     f"C {_t(pr.effective_execution_time_ns)}"]
    prio = "" if pr.priority is None else f"   priority {pr.priority}"
    if pr.response_kind is ResponseKind.DEADLINE_BOUND:
        lines.append(f"R <= D (bound){prio}")
    elif pr.schedulable:
        lines.append(f"R {_t(pr.response_time_ns)} <= D{prio}")
    else:
        lines.append(f"MISS: R {response_cell(pr)} > D {_t(pr.deadline_ns)}{prio}")
    if pr.offset_ns:
        lines.append(f"offset {_t(pr.offset_ns)}")
    return "\n".join(lines)


def _cpu_label(cpu: ProcessorReport) -> str:
    return "\n".join([
        f"Processor {cpu.name} ({policy_name(cpu.policy)})",
        f"Total utilization = {pct(cpu.utilization.utilization)}   "
        "Breakdown utilization = " + ("not computed" if cpu.breakdown.status is LimitStatus.CAP
                                      else pct(cpu.breakdown.breakdown_utilization)),
        verdict_sentence(cpu),
    ])


def _connection_label(b: BufferReport | None, timing: Timing) -> str:
    """Everything of a connection's label but its port line."""
    if b is None:
        return f"{timing.value} (inactive)"
    lines = [f"{timing.value}, {b.ratio_num}:{b.ratio_den} {b.sampling.value}"]
    if b.port_kind is PortKind.EVENT_DATA:
        need = "unbounded" if b.queue_needed is None else str(b.queue_needed)
        q = f"queue {need} needed"
        if b.queue_declared is not None:
            q += f", {b.queue_declared} declared"
        if b.overflow_policy is not None:
            q += f" ({b.overflow_policy.value})"
        if b.overflow:
            q += "  OVERFLOW"
        lines.append(q)
    elif b.slots is None:
        lines.append("unbounded slots")
    else:
        lines.append(f"{b.slots} slot{'s' if b.slots != 1 else ''}")
    lines.append(f"age {_t(b.min_age_ns)} .. {_t(b.max_age_ns)}")
    return "\n".join(lines)


def _body_id(process: str, node: str | None) -> str:
    # ``.mh`` identifiers never contain '/' or ':', so these ids cannot collide.
    return f"P:{process}" if node is None else f"N:{process}/{node}"


def architecture_graph(system: System, app: Application, mode: Mode,
                       mrep: ModeReport) -> Graph:
    procs = system.process_map()
    cpu_reports = {c.name: c for c in mrep.processors}
    preport: dict[str, ProcessReport] = {
        p.name: p for c in mrep.processors for p in c.processes}
    buffers: dict[tuple[str, str, str, str], BufferReport] = {}
    for crep in mrep.processors:
        for br in crep.connections:
            k = br.connection
            buffers[(k.src_process, k.src_port, k.dst_process, k.dst_port)] = br
    active_nodes_of: dict[str, set[str]] = {}
    for pname, nname in mode.nodes:
        active_nodes_of.setdefault(pname, set()).add(nname)
    feasible = mrep.feasible
    title = (f"{app.name}, mode {mode.name}{' (initial)' if mrep.initial else ''}: "
             + ("every processor schedule is feasible" if feasible
                else "some process can miss its deadline"))
    g = Graph(
        name=f"{app.name}.{mode.name}",
        comment=[f"metah gen dot: application {app.name}, mode {mode.name}"],
        attrs={"rankdir": "LR", "compound": "true", "newrank": "true", "fontname": FONT,
               "label": title, "labelloc": "t", "fontsize": 16, "nodesep": "0.3",
               "ranksep": "1.1", "fontcolor": "#000000" if feasible else RED},
        node_defaults={"fontname": FONT, "fontsize": 10, "shape": "box", "style": "filled",
                       "fillcolor": "#ffffff"},
        edge_defaults={"fontname": FONT, "fontsize": 9},
    )
    anchor: dict[str, str] = {}
    tail: dict[str, str] = {}
    for cpu in system.processors:
        members = [n for n in app.processes if app.processor_of(n) == cpu.name]
        if not members:
            continue
        cpu_rep = cpu_reports.get(cpu.name)
        cl = Cluster(
            id=f"cpu:{cpu.name}",
            attrs={"label": _cpu_label(cpu_rep) if cpu_rep is not None
                   else f"Processor {cpu.name}\nidle in this mode",
                   "style": "rounded", "penwidth": 2 if cpu_rep is not None else 1,
                   "color": "#000000" if cpu_rep is None or cpu_rep.feasible else RED,
                   "fontcolor": "#000000" if cpu_rep is None or cpu_rep.feasible else RED,
                   "labeljust": "l", "fontsize": 12},
        )
        for pname in members:
            p = procs.get(pname)
            if p is None:
                continue
            pr = preport.get(pname)
            inactive = pr is None
            bad = pr is not None and not pr.schedulable
            pc = Cluster(
                id=f"proc:{pname}",
                attrs={"label": _process_label(p, pr),
                       "style": "dashed" if inactive else "filled,rounded",
                       "fillcolor": RED_FILL if bad else OK_FILL,
                       "color": GREY if inactive else (RED if bad else "#4a7a4a"),
                       "fontcolor": GREY if inactive else (RED if bad else "#000000"),
                       "penwidth": 2 if bad else 1, "fontsize": 11},
            )
            wanted = active_nodes_of.get(pname)
            if p.nodes:
                for n in p.nodes:
                    on = not inactive and (wanted is None or n.name in wanted)
                    pc.nodes.append(Node(_body_id(pname, n.name), {
                        "label": f"{n.name}\n{_t(n.time.worst)}",
                        "style": "filled" if on else "dashed",
                        "fontcolor": None if on else GREY,
                        "color": None if on else GREY,
                    }))
            else:
                t = p.execution_time
                pc.nodes.append(Node(_body_id(pname, None), {
                    "label": "execution_time\n" + (_t(t.worst) if t is not None else "?"),
                    "style": "filled" if not inactive else "dashed",
                    "fontcolor": GREY if inactive else None,
                    "color": GREY if inactive else None,
                }))
            anchor[pname] = pc.nodes[0].id
            tail[pname] = pc.nodes[-1].id
            # Nodes run one after the other in their process: keep them in one row.
            for first, second in itertools.pairwise(pc.nodes):
                g.edges.append(Edge(first.id, second.id, {"style": "invis", "weight": 10}))
            cl.clusters.append(pc)
        g.clusters.append(cl)
    # Connections between the same two processes with the same semantics and buffers
    # share one edge whose label lists their ports (parallel labels would overlap).
    merged: dict[tuple[str, str, str, Timing, str], list[str]] = {}
    for c in app.connections:
        if c.src_process not in anchor or c.dst_process not in anchor:
            continue
        b = buffers.get((c.src_process, c.src_port, c.dst_process, c.dst_port))
        if b is None:
            colour = GREY
        elif b.overflow:
            colour = RED
        else:
            colour = SAMPLING_COLOURS[b.sampling]
        port = c.src_port if c.src_port == c.dst_port else f"{c.src_port} -> {c.dst_port}"
        key = (c.src_process, c.dst_process, _connection_label(b, c.timing), c.timing, colour)
        merged.setdefault(key, []).append(port)
    for (src, dst, body, timing, colour), ports in merged.items():
        style = dict(TIMING_STYLES[timing])
        if colour == GREY:
            style["style"] = "dotted"
        attrs: dict[str, str | int | None] = {
            "label": ", ".join(ports) + "\n" + body,
            "color": colour, "fontcolor": colour, **style,
        }
        if src != dst:
            attrs["ltail"] = f"cluster_proc:{src}"
            attrs["lhead"] = f"cluster_proc:{dst}"
        g.edges.append(Edge(tail[src], anchor[dst], attrs))
    _architecture_legend(g)
    return g


def _legend_row(sample: str, colour: str, text: str) -> str:
    return (f'<tr><td align="left"><font color="{colour}">{sample}</font></td>'
            f'<td align="left">{text}</td></tr>')


ARCHITECTURE_LEGEND = HtmlLabel(
    '<table border="0" cellborder="0" cellspacing="2">'
    '<tr><td colspan="2" align="left"><b>Legend</b></td></tr>'
    + _legend_row("&#9472;&#9472;&#9472;&#9654;", "#333333", "delayed (LET): deterministic")
    + _legend_row("<b>&#9473;&#9473;&#9473;&#9654;</b>", "#333333", "immediate: same frame")
    + _legend_row("- - - &#9654;", "#333333", "sampled: non-deterministic")
    + _legend_row("&#9472;&#9472;&#9472;&#9654;", SAMPLING_COLOURS[Sampling.SAME_RATE],
                  "same rate (ratio producer:consumer period)")
    + _legend_row("&#9472;&#9472;&#9472;&#9654;", SAMPLING_COLOURS[Sampling.OVER_SAMPLING],
                  "over-sampling: consumer faster, reads a value again")
    + _legend_row("&#9472;&#9472;&#9472;&#9654;", SAMPLING_COLOURS[Sampling.UNDER_SAMPLING],
                  "under-sampling: consumer slower, values overwritten or queued")
    + _legend_row("&#9472;&#9472;&#9472;&#9654;", RED, "queue smaller than needed (overflow)")
    + _legend_row("&#9632;&#9632;", RED, "process that can miss its deadline (R &gt; D)")
    + _legend_row("&#183;&#183;&#183;&#183;", GREY, "inactive in this mode")
    + "<tr><td colspan=\"2\" align=\"left\">T period, D deadline, C execution time with "
      "overheads, R worst response</td></tr>"
    "</table>")


def _architecture_legend(g: Graph) -> None:
    g.nodes.append(Node("legend", {"shape": "plaintext", "style": "", "fontsize": 9,
                                   "label": ARCHITECTURE_LEGEND}))


# --------------------------------------------------------------------------- networks


@dataclass(frozen=True, slots=True)
class ModeView:
    """One mode of a network: a combination of FSA states (``fsa`` in ``state``, and the
    ``others`` of a combination of several FSAs), named as the translation names it."""

    name: str
    fsa: Fsa
    state: FsaState
    others: tuple[tuple[Fsa, FsaState], ...] = ()

    def constraints(self) -> tuple[tuple[Fsa, FsaState], ...]:
        return ((self.fsa, self.state), *self.others)


def network_modes(net: Network, translation: Translation | None = None) -> list[ModeView]:
    """The modes of the network as :mod:`mlab2mh <metah_py.translate.emit>` makes them
    (its reachable combinations of FSA states, with a translation), else every (FSA,
    state) in file order named ``<fsa node>_<label>``."""
    fsas = {f.node: f for f in net.fsas}
    states = {(f.node, st.name): st for f in net.fsas for st in f.states}
    if translation is not None and translation.mode_states:
        out = []
        for mname, parts in translation.mode_states.items():
            cons = [(fsas[f], states[(f, s)]) for f, s, _ in parts
                    if f in fsas and (f, s) in states]
            if cons:
                out.append(ModeView(mname, cons[0][0], cons[0][1], tuple(cons[1:])))
        return out
    return [ModeView(f"{f.node}_{st.label or st.name}", f, st)
            for f in net.fsas for st in f.states]


def _node_label(net: Network, name: str, period: int | None) -> str:
    n = net.node(name)
    lines = [name, n.proc]
    if n.desc:
        lines.append(f"\u201c{n.desc}\u201d")
    if period is not None:
        lines.append(_t(period))
    return "\n".join(lines)


def _period_colours(periods: dict[str, int] | None) -> dict[int, str]:
    if not periods:
        return {}
    distinct = sorted(set(periods.values()))
    return {p: PERIOD_COLOURS[i % len(PERIOD_COLOURS)] for i, p in enumerate(distinct)}


def dataflow_views(net: Network, periods: dict[str, int] | None = None,
                   translation: Translation | None = None,
                   modes: Iterable[str] | None = None, stem: str | None = None
                   ) -> dict[str, str]:
    """``{"<robot>.dataflow.dot": ..., "<robot>.<mode>.dataflow.dot": ...}``.

    ``periods`` (node -> ns) colours the nodes; one extra view per mode (only ``modes``
    when given: :func:`network_modes`) greys out the nodes that do not run in it
    (:meth:`metah_py.translate.periods.Activation.active_in`).
    """
    base = stem or file_part(net.module)
    wanted = None if modes is None else set(modes)
    out: dict[str, str] = {}
    if wanted is None:
        out[f"{base}.dataflow.dot"] = render_graph(
            dataflow_graph(net, periods, None, f"robot {net.module}: dataflow network"),
            "dataflow.dot.j2")
    activation = Activation(net)
    for mv in network_modes(net, translation):
        if wanted is not None and mv.name not in wanted:
            continue
        active = activation.active_in(mv.constraints())
        where = ", ".join(f"FSA {f.node} in state {st.label or st.name}"
                          for f, st in mv.constraints())
        title = (f"robot {net.module}, mode {mv.name}: {where} ({len(active)} of "
                 f"{len(net.nodes)} nodes run)")
        out[f"{base}.{file_part(mv.name)}.dataflow.dot"] = render_graph(
            dataflow_graph(net, periods, active, title), "dataflow.dot.j2")
    return out


def dataflow_graph(net: Network, periods: dict[str, int] | None, active: set[str] | None,
                   title: str) -> Graph:
    colours = _period_colours(periods)
    fsa_nodes = {f.node for f in net.fsas}
    preds = node_predecessors(net)
    consumers = {s for srcs in preds.values() for s in srcs}
    g = Graph(
        name=f"{net.module}.dataflow",
        comment=[f"metah gen dot: network {net.module}"],
        attrs={"rankdir": "LR", "fontname": FONT, "label": title, "labelloc": "t",
               "fontsize": 16, "ranksep": "0.8"},
        node_defaults={"fontname": FONT, "fontsize": 9, "shape": "box",
                       "style": "filled,rounded", "fillcolor": "#ffffff"},
        edge_defaults={"fontname": FONT, "fontsize": 8, "color": "#555555"},
    )
    consts: dict[str, list[str]] = {}
    for lk in net.links:
        if lk.source.node is None:
            consts.setdefault(lk.node, []).append(f"{lk.input} = {lk.source.const}")
    for n in net.nodes:
        per = periods.get(n.name) if periods else None
        on = active is None or n.name in active
        shape = "box"
        if n.name in fsa_nodes:
            shape = "doubleoctagon"
        elif not preds[n.name]:
            shape = "invhouse"  # a source: sensor or constant provider
        elif n.name not in consumers:
            shape = "house"  # a sink: actuator
        attrs: dict[str, str | int | None] = {
            "label": _node_label(net, n.name, per),
            "shape": shape,
            "fillcolor": (colours.get(per, "#ffffff") if per is not None else "#ffffff")
            if on else "#f2f2f2",
            "fontcolor": None if on else GREY,
            "color": None if on else GREY,
            "style": None if on else "filled,rounded,dashed",
        }
        if n.name in consts:
            attrs["tooltip"] = "\n".join(consts[n.name])
        g.nodes.append(Node(n.name, attrs))
    seen: set[tuple[str, str, str]] = set()
    names = {n.name for n in net.nodes}
    for lk in net.links:
        src = lk.source.node
        if src is None or src not in names or lk.node not in names:
            continue
        key = (src, lk.node, lk.input)
        if key in seen:
            continue
        seen.add(key)
        on = active is None or (src in active and lk.node in active)
        g.edges.append(Edge(src, lk.node, {
            "label": lk.input,
            "color": None if on else "#d0d0d0",
            "fontcolor": None if on else "#c0c0c0",
            "style": None if on else "dashed",
        }))
    legend = Cluster("legend", {"label": "Legend", "style": "rounded", "color": GREY,
                                "fontsize": 10})
    for per, colour in colours.items():
        legend.nodes.append(Node(f"legend:period:{per}", {
            "label": f"period {_t(per)}", "fillcolor": colour, "shape": "box"}))
    legend.nodes.append(Node("legend:shapes", {
        "shape": "plaintext", "style": "",
        "label": "double octagon: FSA   inverted house: source (sensor)\n"
                 "house: sink (actuator)   grey dashed: does not run in this mode"}))
    g.legend = legend
    return g


def _closure(preds: dict[str, list[str]], start: str) -> list[str]:
    seen: set[str] = set()
    order: list[str] = []
    stack = [start]
    while stack:
        n = stack.pop()
        if n in seen or n not in preds:
            continue
        seen.add(n)
        order.append(n)
        stack.extend(reversed(preds[n]))
    return order


def behaviour_view(net: Network, translation: Translation | None,
                   periods: dict[str, int] | None = None, stem: str | None = None
                   ) -> dict[str, str]:
    """``{"<robot>.behaviour.dot": text}`` (see :func:`behaviour_graph`)."""
    base = stem or file_part(net.module)
    return {f"{base}.behaviour.dot": render_graph(behaviour_graph(net, translation, periods),
                                                  "behaviour.dot.j2")}


def behaviour_graph(net: Network, translation: Translation | None,
                    periods: dict[str, int] | None = None) -> Graph:
    """FSAs (states, transitions with their rule priority, start state doubled), one box
    per behaviour (a state's ``behaviour`` node) with edges to every CNL node it needs
    (its upstream closure in the link graph), and the CNL nodes grouped by process (the
    translation's rate groups; without a translation, by period, else one group)."""
    preds = node_predecessors(net)
    g = Graph(
        name=f"{net.module}.behaviour",
        comment=[f"metah gen dot: behaviours of network {net.module}"],
        attrs={"rankdir": "TB", "fontname": FONT, "compound": "true", "fontsize": 16,
               "label": f"robot {net.module}: behaviours -> nodes -> processes",
               "labelloc": "t", "ranksep": "1.0", "newrank": "true"},
        node_defaults={"fontname": FONT, "fontsize": 9, "shape": "box", "style": "filled",
                       "fillcolor": "#ffffff"},
        edge_defaults={"fontname": FONT, "fontsize": 8},
    )
    state_ids: dict[tuple[int, str], str] = {}
    behaviours: list[str] = []
    names = {n.name for n in net.nodes}
    for fi, f in enumerate(net.fsas):
        fc = Cluster(f"fsa:{fi}", {
            "label": f"FSA {f.node}" + (f" \u201c{f.desc}\u201d" if f.desc else ""),
            "style": "rounded,filled", "fillcolor": "#f4f6fb", "color": "#5b6ea8"})
        for st in f.states:
            sid = f"S:{fi}:{st.index}"
            state_ids[(fi, st.name)] = sid
            start = st.name.lower() == "start"
            fc.nodes.append(Node(sid, {
                "label": (st.label or st.name) + (f"\n{st.task}" if st.task else ""),
                "shape": "ellipse", "peripheries": 2 if start else 1,
                "fillcolor": "#dfe6f7"}))
            if st.behaviour not in behaviours:
                behaviours.append(st.behaviour)
        g.clusters.append(fc)
        for r in sorted(f.rules, key=lambda r: (r.from_state, r.priority, r.trigger_index)):
            a, b = state_ids.get((fi, r.from_state)), state_ids.get((fi, r.to_state))
            if a is None or b is None:
                continue
            trig = (r.trigger if r.trigger not in names
                    else f"{r.trigger} ({net.node(r.trigger).proc})")
            g.edges.append(Edge(a, b, {
                "label": f"#{r.priority} {trig}", "color": "#5b6ea8",
                "fontcolor": "#5b6ea8"}))
    bcl = Cluster("behaviours", {"label": "Behaviours", "style": "rounded",
                                 "color": "#7d5ba6"})
    palette = ("#7d5ba6", "#1f77b4", "#2ca02c", "#d62728", "#8c564b", "#e377c2",
               "#17becf", "#bcbd22", "#ff7f0e", "#7f7f7f")
    needs: list[tuple[str, str, str]] = []
    for bi, beh in enumerate(behaviours):
        if beh not in names:
            continue
        n = net.node(beh)
        bid = f"B:{beh}"
        bcl.nodes.append(Node(bid, {
            "label": "\n".join([beh, n.proc] + ([f"\u201c{n.desc}\u201d"] if n.desc else [])),
            "shape": "component", "fillcolor": "#efe7f7"}))
        colour = palette[bi % len(palette)]
        for req in _closure(preds, beh):
            needs.append((bid, req, colour))
    g.clusters.append(bcl)
    for fi, f in enumerate(net.fsas):
        for st in f.states:
            if st.behaviour in names:
                g.edges.append(Edge(state_ids[(fi, st.name)], f"B:{st.behaviour}", {
                    "style": "dashed", "arrowhead": "vee", "color": "#7d5ba6"}))
    groups = _groups(net, translation, periods)
    colours = _period_colours(periods)
    for gi, (gname, per, members) in enumerate(groups):
        pcl = Cluster(f"group:{gi}", {
            "label": gname + (f"  (period {_t(per)})" if per is not None else ""),
            "style": "rounded,filled", "color": "#4a7a4a",
            "fillcolor": colours[per] + "55" if per in colours else "#f7f7f7"})
        for m in members:
            pcl.nodes.append(Node(f"N:{m}", {"label": f"{m}\n{net.node(m).proc}"}))
        g.clusters.append(pcl)
        # A grid rather than one endless row: node i sits above node i + cols.
        cols = max(3, math.isqrt(len(members) - 1) + 1) if members else 1
        for i in range(len(members) - cols):
            g.edges.append(Edge(f"N:{members[i]}", f"N:{members[i + cols]}",
                                {"style": "invis"}))
    for bid, req, colour in needs:
        g.edges.append(Edge(bid, f"N:{req}", {"color": colour, "arrowsize": "0.5",
                                              "penwidth": "0.7"}))
    return g


def _groups(net: Network, translation: Translation | None, periods: dict[str, int] | None
            ) -> list[tuple[str, int | None, tuple[str, ...]]]:
    if translation is not None and translation.process_members:
        per = {p.name: p.period_ns for p in translation.system.processes}
        return [(name, per.get(name), members)
                for name, members in translation.process_members.items()]
    if periods:
        by: dict[int, list[str]] = {}
        for n in net.nodes:
            by.setdefault(periods[n.name], []).append(n.name)
        return [(f"period {_t(p)}", p, tuple(by[p])) for p in sorted(by)]
    return [("all nodes", None, tuple(n.name for n in net.nodes))]
