"""Brute-force reference for the FSA product (``metah_py.translate.fsa_modes``), written
independently of it: which rules can fire is decided by evaluating *every* assignment of
the triggers with MissionLab's first-true-rule semantics, and reachability by building
the whole product graph and asking networkx for the descendants of the start."""

from __future__ import annotations

import itertools
from collections.abc import Callable, Sequence

import networkx as nx

from metah_py.translate.network import Fsa, Network


def start_of(fsa: Fsa) -> str:
    named = [s.name for s in fsa.states if s.name.lower() == "start"]
    return named[0] if named else sorted(fsa.states, key=lambda s: s.index)[0].name


def fired(fsa: Fsa, always: Callable[[str], bool]) -> dict[str, set[tuple[str, str]]]:
    """state -> {(trigger, target)} of the moves some trigger assignment makes happen
    (the first true rule in priority order wins; a move to the same state is none)."""
    out: dict[str, set[tuple[str, str]]] = {s.name: set() for s in fsa.states}
    for st in fsa.states:
        rules = sorted((r for r in fsa.rules if r.from_state == st.name),
                       key=lambda r: r.priority)
        free = sorted({r.trigger for r in rules if not always(r.trigger)})
        for values in itertools.product((False, True), repeat=len(free)):
            val = dict(zip(free, values, strict=True))
            for r in rules:
                if always(r.trigger) or val[r.trigger]:
                    if r.to_state != st.name:
                        out[st.name].add((r.trigger, r.to_state))
                    break
    return out


def reachable(fsas: Sequence[Fsa], always: Callable[[str], bool],
              ) -> tuple[set[tuple[str, ...]], set[tuple[tuple[str, ...], tuple[str, ...], str,
                                                       str]]]:
    """(reachable combinations, edges (source, target, fsa, trigger) between them)."""
    moves = [fired(f, always) for f in fsas]
    g: nx.MultiDiGraph = nx.MultiDiGraph()
    edges = set()
    for combo in itertools.product(*[[s.name for s in f.states] for f in fsas]):
        g.add_node(combo)
        for k, f in enumerate(fsas):
            for trig, to in moves[k].get(combo[k], ()):
                nxt = tuple(to if i == k else s for i, s in enumerate(combo))
                g.add_edge(combo, nxt)
                edges.add((combo, nxt, f.node, trig))
    start = tuple(start_of(f) for f in fsas)
    seen = {start} | nx.descendants(g, start)
    return seen, {e for e in edges if e[0] in seen}


def always_true(net: Network) -> Callable[[str], bool]:
    def check(name: str) -> bool:
        try:
            n = net.node(name)
        except KeyError:
            return False
        links = net.inputs_of(name)
        return (n.proc == "CONSTANT" and len(links) == 1
                and (links[0].source.const or "").replace(" ", "").lower() == "{true}")
    return check
