"""Name-independent structural comparison of two networks (FORMATS.md §8).

``$AN_`` numbers are an artefact of MissionLab's load order, so two networks are
compared by structure only: counts, per-procedure node counts, the multiset of
structural signatures (computed here, identically on both sides, never taken from a
file), FSA state labels, rules and per-state upstream counts (also computed here from
the links). :func:`compare` returns human-readable differences; empty means identical.
"""

from __future__ import annotations

import hashlib
from collections import Counter
from collections.abc import Iterable

from metah_py.translate.network import Fsa, Network
from metah_py.translate.periods import upstream_closure

_FSA = "FSA"


def _h(parts: Iterable[str]) -> str:
    return hashlib.sha256("\x1f".join(parts).encode()).hexdigest()[:16]


class _Sig:
    """Structural signatures: procedure, description and ordered (input, source) pairs."""

    def __init__(self, net: Network) -> None:
        self.net = net
        self.nodes = {n.name: n for n in net.nodes}
        self.inputs: dict[str, list[tuple[str, str | None, str | None]]] = {}
        for lk in net.links:
            self.inputs.setdefault(lk.node, []).append(
                (lk.input, lk.source.node, lk.source.const))
        self.fsa = {f.node: f for f in net.fsas}
        self.memo: dict[str, str] = {}
        self.stack: set[str] = set()

    def proc_key(self, name: str) -> str:
        f = self.fsa.get(name)
        if f is None:
            node = self.nodes.get(name)
            return node.proc if node is not None else "?missing"
        return _FSA + _fsa_table(f)

    def sig(self, name: str) -> str:
        if name in self.memo:
            return self.memo[name]
        if name in self.stack or name not in self.nodes:
            return "cycle" if name in self.stack else "missing"
        self.stack.add(name)
        node = self.nodes[name]
        parts = [self.proc_key(name), node.desc or "\x00"]
        for inp, src, const in self.inputs.get(name, ()):
            parts.append(inp)
            parts.append("n:" + self.sig(src) if src is not None else "c:" + (const or ""))
        self.stack.discard(name)
        s = _h(parts)
        self.memo[name] = s
        return s


def _fsa_table(f: Fsa) -> str:
    labels = {s.name: s.label for s in f.states}
    states = "|".join(s.label for s in f.states)
    rules = "|".join(
        f"{labels.get(r.from_state, '?')}>{labels.get(r.to_state, '?')}#{r.priority}"
        for r in f.rules)
    return f"[{states}][{rules}]"


def upstream(net: Network, starts: Iterable[str]) -> set[str]:
    """The transitive upstream closure of ``starts`` over all links (starts included)."""
    ins: dict[str, list[str]] = {}
    for lk in net.links:
        if lk.source.node is not None:
            ins.setdefault(lk.node, []).append(lk.source.node)
    return upstream_closure(ins, starts)


def state_upstream(net: Network, f: Fsa) -> list[int]:
    """Per state: the FSA node plus the closure of its behaviour and its rules' triggers."""
    out = []
    for s in f.states:
        trig = [r.trigger for r in f.rules if r.from_state == s.name]
        out.append(len(upstream(net, [s.behaviour, *trig]) | {f.node}))
    return out


def counts(net: Network) -> dict[str, int]:
    """The ``counts`` block of FORMATS.md §8 (without the hash)."""
    node_links = sum(1 for lk in net.links if lk.source.node is not None)
    ups = [u for f in net.fsas for u in state_upstream(net, f)]
    return {
        "nodes": len(net.nodes),
        "links": len(net.links),
        "node_links": node_links,
        "const_links": len(net.links) - node_links,
        "fsas": len(net.fsas),
        # A Network always knows its rules (the JSON counts FSAs whose rules were recovered).
        "fsas_with_rules": len(net.fsas),
        "max_state_upstream": max(ups, default=0),
    }


def signatures(net: Network) -> Counter[str]:
    """The multiset of node signatures of ``net``."""
    s = _Sig(net)
    return Counter(s.sig(n.name) for n in net.nodes)


def network_sig(net: Network) -> str:
    """A hash of the sorted signature multiset: equal for networks equal up to names."""
    return _h(sorted(signatures(net).elements()))


def compare(expected: Network, actual: Network) -> list[str]:
    """Differences between ``expected`` and ``actual``, ignoring node names."""
    diffs: list[str] = []
    if expected.module != actual.module and not (
        expected.module.startswith("$AN_") and actual.module.startswith("$AN_")
    ):
        diffs.append(f"module: expected {expected.module!r}, got {actual.module!r}")
    if sorted(expected.modules) != sorted(actual.modules):
        diffs.append(f"modules: expected {sorted(expected.modules)}, got {sorted(actual.modules)}")
    ce, ca = counts(expected), counts(actual)
    for k, v in ce.items():
        if ca[k] != v:
            diffs.append(f"counts.{k}: expected {v}, got {ca[k]}")
    se, sa = _Sig(expected), _Sig(actual)
    pe = Counter(_FSA if n.name in se.fsa else n.proc for n in expected.nodes)
    pa = Counter(_FSA if n.name in sa.fsa else n.proc for n in actual.nodes)
    for proc in sorted(set(pe) | set(pa)):
        if pe[proc] != pa[proc]:
            diffs.append(f"procedure {proc}: expected {pe[proc]} nodes, got {pa[proc]}")
    ge = Counter(se.sig(n.name) for n in expected.nodes)
    ga = Counter(sa.sig(n.name) for n in actual.nodes)
    if ge != ga:
        miss, extra = ge - ga, ga - ge
        ex_e = {se.sig(n.name): n for n in expected.nodes}
        ex_a = {sa.sig(n.name): n for n in actual.nodes}
        for s, cnt in sorted(miss.items())[:8]:
            nd = ex_e[s]
            diffs.append(f"missing {cnt}x node like expected {nd.name} ({nd.proc}, {nd.desc!r})")
        for s, cnt in sorted(extra.items())[:8]:
            nd = ex_a[s]
            diffs.append(f"unexpected {cnt}x node like {nd.name} ({nd.proc}, {nd.desc!r})")
    diffs.extend(_compare_fsas(expected, actual, se, sa))
    return diffs


def _compare_fsas(expected: Network, actual: Network, se: _Sig, sa: _Sig) -> list[str]:
    diffs: list[str] = []
    fe = {se.sig(f.node): f for f in expected.fsas}
    fa = {sa.sig(f.node): f for f in actual.fsas}
    tables_e = Counter(_fsa_table(f) for f in expected.fsas)
    tables_a = Counter(_fsa_table(f) for f in actual.fsas)
    for t in sorted((tables_e - tables_a).elements()):
        diffs.append(f"FSA states/rules {t} expected but not produced")
    for t in sorted((tables_a - tables_e).elements()):
        diffs.append(f"FSA states/rules {t} produced but not expected")
    for s, f in fe.items():
        g = fa.get(s)
        if g is None:
            continue
        ue, ua = state_upstream(expected, f), state_upstream(actual, g)
        if ue != ua:
            diffs.append(f"FSA {f.node}: per-state upstream counts expected {ue}, got {ua}")
        for st_e, st_a in zip(f.states, g.states, strict=False):
            be, ba = se.sig(st_e.behaviour), sa.sig(st_a.behaviour)
            te = [se.sig(t) for t in st_e.triggers]
            ta = [sa.sig(t) for t in st_a.triggers]
            if be != ba or te != ta:
                diffs.append(f"FSA {f.node} state {st_e.label!r}: behaviour or required "
                             "triggers differ structurally")
    return diffs
