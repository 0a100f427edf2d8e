"""What a translated mission needs to run: node order, implementations, node configs.

A ``.mh`` model carries processes, nodes and ports, but not each node's CNL procedure,
its constant parameters or the links between nodes of one process. ``mlab2mh translate``
therefore

- orders the nodes of every process **producers first** (a topological order of the
  links inside the process; network order among independent nodes and inside a cycle),
  because the runtime calls a process's nodes in declaration order and a consumer must
  see its producers' values of the same job (``ctx.local``);
- gives every node whose procedure the behaviour library has an ``implementation``
  (``metah_py.behaviors``; all generated FSA procedures are :func:`~metah_py.behaviors.fsa.
  fsa`) and reports the coverage;
- writes one configuration per node into the ``.map.json`` sidecar (``node_config``,
  keyed by the node's ``.mh`` identifier), which the runner passes as ``ctx.config``::

      {"procedure": "AVOID_OBSTACLES", "implementation": "metah_py.behaviors.motor:avoid_obstacles",
       "inputs": [["sphere", {"const": "{3.0}"}], ["readings", {"node": "AN_3236"}]],
       "port": "AN_3240"}

  ``inputs`` lists the CNL links in their order (list inputs repeat); a node source is
  the producer's identifier, read from ``ctx.local`` when it runs in the same process and
  from the in-port of that name otherwise; ``port`` is the out-port the node publishes on
  when another process consumes it. FSA nodes also get ``fsa`` (states, behaviours,
  rules in priority order, each state's mode; see :mod:`metah_py.behaviors.fsa`).
"""

from __future__ import annotations

from collections.abc import Collection, Mapping, Sequence
from typing import Any

import networkx as nx

from metah_py import behaviors
from metah_py.behaviors.values import ConstError, parse_const
from metah_py.translate.network import Fsa, Network


def topo_members(net: Network, members: Sequence[str]) -> tuple[str, ...]:
    """``members`` (one process's nodes, network order) ordered producers first."""
    inside = set(members)
    pos = {n: i for i, n in enumerate(members)}
    g: nx.DiGraph = nx.DiGraph()
    g.add_nodes_from(members)
    for lk in net.links:
        src = lk.source.node
        if src is not None and src in inside and lk.node in inside and src != lk.node:
            g.add_edge(src, lk.node)
    cond = nx.condensation(g)
    scc_members: dict[int, list[str]] = {
        c: sorted(cond.nodes[c]["members"], key=pos.__getitem__) for c in cond.nodes}
    order = nx.lexicographical_topological_sort(cond, key=lambda c: pos[scc_members[c][0]])
    out: list[str] = []
    for c in order:
        out.extend(scc_members[c])
    return tuple(out)


def _fsa_config(fsa: Fsa, ident: dict[str, str], mode_of: dict[tuple[str, str], str],
                drives: bool, switch: dict[str, dict[str, str]] | None = None,
                holds: dict[str, str] | None = None) -> dict[str, Any]:
    index = {s.name: s.index for s in fsa.states}
    rules: dict[str, list[tuple[int, str, int]]] = {}
    for r in fsa.rules:
        rules.setdefault(r.from_state, []).append((r.priority, r.trigger, index[r.to_state]))
    start = next((s.index for s in fsa.states if s.name.lower() == "start"), 0)
    states = []
    for s in sorted(fsa.states, key=lambda s: s.index):
        states.append({
            "name": s.name,
            "label": s.label or s.name,
            "behaviour": ident.get(s.behaviour, s.behaviour),
            "mode": mode_of.get((fsa.node, s.name)),
            "rules": [[ident.get(t, t), to] for _, t, to in sorted(rules.get(s.name, []))],
        })
    cfg: dict[str, Any] = {"start": start, "drives_modes": drives, "states": states}
    if switch is not None and holds is not None:
        # product modes: this FSA's state in every mode, and the mode each of its moves
        # leads to from each mode (metah_py.behaviors.fsa)
        cfg["holds"] = {m: index[s] for m, s in sorted(holds.items())}
        cfg["switch"] = {m: {str(index[t]): to for t, to in sorted(tbl.items(),
                                                                  key=lambda kv: index[kv[0]])}
                         for m, tbl in sorted(switch.items())}
        for st in states:
            st["mode"] = None  # a state alone names no mode: the combination does
    return cfg


def node_configs(net: Network, ident: dict[str, str], process_of: dict[str, str],
                 mode_origin: dict[str, tuple[str, str, str]], drives_fsa: str | None,
                 triggers: Collection[str] = (),
                 switch: Mapping[str, dict[str, dict[str, str]]] | None = None,
                 mode_states: Mapping[str, tuple[tuple[str, str, str], ...]] | None = None,
                 ) -> dict[str, dict[str, Any]]:
    """The ``node_config`` of every node, keyed by ``.mh`` identifier (sorted).

    ``triggers``: nodes whose value a mode transition reads (they publish on their
    out-port); ``switch`` (FSA -> mode -> target state -> mode) and ``mode_states`` (mode
    -> every FSA's state): product modes, each FSA of the product requests the modes."""
    generated = {p.name for p in net.procedures}
    exported: set[str] = set(triggers)
    for lk in net.links:
        src = lk.source.node
        if src is not None and src in process_of and lk.node in process_of \
                and process_of[src] != process_of[lk.node]:
            exported.add(src)
    mode_of = {(f, s): m for m, (f, s, _) in mode_origin.items()}
    fsas = {f.node: f for f in net.fsas}
    configs: dict[str, dict[str, Any]] = {}
    for n in net.nodes:
        inputs: list[list[Any]] = []
        for lk in net.inputs_of(n.name):
            if lk.source.node is not None:
                inputs.append([lk.input, {"node": ident.get(lk.source.node, lk.source.node)}])
            else:
                inputs.append([lk.input, {"const": lk.source.const or ""}])
        cfg: dict[str, Any] = {
            "procedure": n.proc,
            "implementation": behaviors.implementation(n.proc, n.proc in generated),
            "inputs": inputs,
            "port": ident[n.name] if n.name in exported else None,
        }
        if n.name in fsas:
            tbl = switch.get(n.name) if switch else None
            holds = None
            if tbl is not None and mode_states is not None:
                holds = {m: s for m, parts in mode_states.items()
                         for f, s, _ in parts if f == n.name}
            cfg["fsa"] = _fsa_config(fsas[n.name], ident, mode_of, n.name == drives_fsa,
                                     tbl, holds)
        configs[ident[n.name]] = cfg
    return dict(sorted(configs.items()))


def const_problems(net: Network) -> list[tuple[str, str, str]]:
    """(node, input, message) for every link constant the behaviours cannot read."""
    out = []
    for lk in net.links:
        if lk.source.const is not None:
            try:
                parse_const(lk.source.const)
            except ConstError as exc:
                out.append((lk.node, lk.input, str(exc)))
    return out
