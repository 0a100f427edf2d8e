"""Dataflow rules on a robot network: node periods and the nodes active per FSA state.

Period rule (RT-MLab paper, "Periods"): data flows along the links, and a node runs at
least as often as its most frequent predecessor, so a non-critical node's period is the
minimum of its predecessors' periods. Critical nodes have their period fixed by the
profile (by node name, else by procedure) and ignore their inputs. Formally, for a
non-critical node ``n``::

    period(n) = min { period(c) | c critical, c ->+ n by a path whose inner nodes are
                                   all non-critical }

computed on the condensation (strongly connected components, networkx) of the link graph
with the links *into* critical nodes removed, in topological order; a cycle of
non-critical nodes gets the minimum of everything that reaches it. A node with no node
inputs and no profile period is an error listing every such node (``--default-period``
gives them one); a node that no critical node reaches (a cycle fed by nothing) is an
error listing them.

Activation rule (FORMATS.md §6): a node runs in a cycle only if it has no consumer (an
actuator or a dead end) or a running consumer requires its output; an FSA in state S
requires only ``society[S]`` and the triggers of S's rules. A mode "FSA F in state S" is
the upstream closure from every consumer-less node, following at F only S's behaviour
and triggers and at every other FSA all inputs (all their states). It over-approximates
every global state in which F is in S, so an analysis of the modes never under-estimates
the load.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping, Sequence
from dataclasses import dataclass

import networkx as nx

from metah_py import codes
from metah_py.diagnostics import NO_SPAN, Diagnostics, Span
from metah_py.translate.network import Fsa, FsaState, Network
from metah_py.translate.profile import Profile, format_time


@dataclass(frozen=True, slots=True)
class Periods:
    """Period (ns) of every node, and why each critical node has its period."""

    periods: dict[str, int]
    critical: dict[str, str]  # node -> "node" | "procedure" | "default"


def located(span: Span, fallback: Span | None = None) -> Span:
    """``span`` if it has a line, else ``fallback`` if it has one, else line 1 of the file:
    every diagnostic renders as ``path:line:col`` (a network read from JSON has no lines)."""
    if span.line > 0:
        return span
    if fallback is not None and fallback.line > 0:
        return fallback
    path = fallback.path if fallback is not None and span == NO_SPAN else span.path
    return Span(path, 1, 1)


def node_predecessors(net: Network) -> dict[str, list[str]]:
    """Node -> source nodes of its node links (in link order, without duplicates)."""
    preds: dict[str, list[str]] = {n.name: [] for n in net.nodes}
    for lk in net.links:
        src = lk.source.node
        if src is not None and lk.node in preds and src in preds and src not in preds[lk.node]:
            preds[lk.node].append(src)
    return preds


def derive_periods(
    net: Network, profile: Profile, default_period_ns: int | None, diags: Diagnostics
) -> Periods | None:
    """Periods of every node of ``net``; ``None`` with ML401/ML402 errors."""
    preds = node_predecessors(net)
    fixed: dict[str, int] = {}
    why: dict[str, str] = {}
    for n in net.nodes:
        if n.name in profile.period_nodes:
            fixed[n.name], why[n.name] = profile.period_nodes[n.name], "node"
        elif n.proc in profile.period_procs:
            fixed[n.name], why[n.name] = profile.period_procs[n.proc], "procedure"
    missing = [n for n in net.nodes if not preds[n.name] and n.name not in fixed]
    if missing:
        if default_period_ns is None:
            procs = sorted({n.proc for n in missing})
            shown = 10  # a big mission has hundreds: name the procedures, a few nodes
            listing = ", ".join(f"{n.name} ({n.proc})" for n in missing[:shown])
            if len(missing) > shown:
                listing += f" and {len(missing) - shown} more"
            diags.error(
                located(missing[0].span, net.origin),
                codes.PERIOD_MISSING,
                f"network '{net.module}': {len(missing)} node(s) with no inputs have no period: "
                f"{listing}; give them one in the profile ([periods.procedures] "
                f"{', '.join(procs)} or [periods.nodes]) or use --default-period",
            )
            return None
        for n in missing:
            fixed[n.name], why[n.name] = default_period_ns, "default"
    graph: nx.DiGraph = nx.DiGraph()
    graph.add_nodes_from(preds)
    for dst, srcs in preds.items():
        if dst in fixed:
            continue  # a critical node's period does not depend on its inputs
        for src in srcs:
            graph.add_edge(src, dst)
    cond = nx.condensation(graph)
    members: dict[int, list[str]] = {c: sorted(cond.nodes[c]["members"]) for c in cond.nodes}
    value: dict[int, int | None] = {}
    for comp in nx.topological_sort(cond):
        fixed_here = [fixed[m] for m in members[comp] if m in fixed]
        incoming = [value[p] for p in cond.predecessors(comp)]
        candidates = [v for v in (*fixed_here, *incoming) if v is not None]
        value[comp] = min(candidates) if candidates else None
    periods: dict[str, int] = {}
    unreached: list[str] = []
    for n in net.nodes:
        if n.name in fixed:
            periods[n.name] = fixed[n.name]
            continue
        v = value[cond.graph["mapping"][n.name]]
        if v is None:
            unreached.append(n.name)
        else:
            periods[n.name] = v
    if unreached:
        first = net.node(unreached[0])
        diags.error(
            located(first.span, net.origin),
            codes.PERIOD_UNREACHED,
            f"network '{net.module}': no critical node reaches {len(unreached)} node(s) (a "
            f"cycle with no period source): {', '.join(unreached)}; give one of them a "
            "period in [periods.nodes]",
        )
        return None
    return Periods(periods, why)


def describe(periods: Periods) -> dict[str, str]:
    return {k: format_time(v) for k, v in periods.periods.items()}


# --------------------------------------------------------------------------- modes


def fsa_nodes_inside(net: Network) -> dict[str, set[str]]:
    """FSA node -> the FSA nodes upstream of its society/trigger inputs (its sub-FSAs)."""
    preds = node_predecessors(net)
    names = {f.node for f in net.fsas}
    out: dict[str, set[str]] = {}
    for f in net.fsas:
        seen = upstream_closure(preds, [*f.society, *f.triggers])
        out[f.node] = (seen & names) - {f.node}
    return out


def top_level_fsas(net: Network) -> list[Fsa]:
    """FSAs that are no other FSA's sub-FSA, in file order."""
    inside = fsa_nodes_inside(net)
    nested = set().union(*inside.values()) if inside else set()
    return [f for f in net.fsas if f.node not in nested]


def upstream_closure(preds: Mapping[str, Sequence[str]], starts: Iterable[str]) -> set[str]:
    """``starts`` and every node upstream of them, ``preds`` mapping a node to its sources
    (:func:`node_predecessors`, or a per-state copy with gated inputs removed).

    The one closure of the translator (activation, sub-FSAs, alternatives, the network
    comparison). A depth-first walk over the mapping rather than ``networkx.ancestors``:
    the activation asks it once per FSA state on a differently gated graph, and a dict
    walk needs no graph to be rebuilt for each."""
    seen: set[str] = set()
    stack = list(starts)
    while stack:
        n = stack.pop()
        if n in seen:
            continue
        seen.add(n)
        stack.extend(p for p in preds.get(n, ()) if p not in seen)
    return seen


def _sink_nodes(preds: dict[str, list[str]]) -> list[str]:
    """Members of the sink components of the link graph: nodes with no consumer, and the
    cycles that feed nothing outside themselves (they run unconditionally)."""
    graph: nx.DiGraph = nx.DiGraph()
    graph.add_nodes_from(preds)
    graph.add_edges_from((s, d) for d, srcs in preds.items() for s in srcs)
    cond = nx.condensation(graph)
    out: list[str] = []
    for comp in cond.nodes:
        if cond.out_degree(comp) == 0:
            out.extend(sorted(cond.nodes[comp]["members"]))
    return out


class Activation:
    """The activation rule on one network, with its link graph computed once."""

    def __init__(self, net: Network) -> None:
        self.preds = node_predecessors(net)
        self.roots = _sink_nodes(self.preds)

    def active(self, fsa: Fsa | None = None, state: FsaState | None = None) -> set[str]:
        """Nodes that may run while ``fsa`` is in ``state`` (every node that feeds a
        consumer-less node when no FSA is constrained)."""
        if fsa is not None and state is not None:
            return self.active_in(((fsa, state),))
        return upstream_closure(self.preds, self.roots)

    def active_in(self, states: Iterable[tuple[Fsa, FsaState]]) -> set[str]:
        """Nodes that may run while every listed FSA is in its listed state at once (a
        combination of independent FSAs); FSAs not listed follow all their inputs."""
        preds = self.preds
        gated_any = False
        for fsa, state in states:
            if not gated_any:
                preds = dict(preds)
                gated_any = True
            gated = set(fsa.society) | set(fsa.triggers)
            keep = {state.behaviour, *state.triggers}
            preds[fsa.node] = [p for p in self.preds[fsa.node] if p in keep or p not in gated]
        return upstream_closure(preds, self.roots)


def active_nodes(net: Network, fsa: Fsa | None = None, state: FsaState | None = None) -> set[str]:
    """Nodes that may run while ``fsa`` is in ``state`` (see :class:`Activation`)."""
    return Activation(net).active(fsa, state)
