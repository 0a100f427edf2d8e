"""Structural comparison (FORMATS.md §8) and the CNL writer, on hand-built networks.

The comparison must ignore ``$AN_`` names and nothing else; the writer's output must
be real CNL that the CNL reader turns back into the same structure.
"""

from __future__ import annotations

import dataclasses
import json
from pathlib import Path

from metah_py.diagnostics import Diagnostics
from metah_py.translate.cnl import read_network_text
from metah_py.translate.cnl_writer import write_cnl
from metah_py.translate.compare import compare, counts, network_sig, state_upstream
from metah_py.translate.network import (
    Fsa,
    FsaRule,
    FsaState,
    Link,
    NetNode,
    Network,
    Procedure,
    ProcInput,
    Source,
    network_from_json,
)


def net(prefix: str = "$AN_", label: str = "Go there", weight: str = "{0.5}") -> Network:
    """Wheels <- FSA(Start: stop, S1: coop(move, avoid)) with one rule Start->S1."""
    n = {k: f"{prefix}{v}" for k, v in
         {"w": 1, "f": 2, "stop": 3, "coop": 4, "mv": 5, "loc": 6, "av": 7, "t": 8}.items()}
    nodes = (
        NetNode(n["w"], "DRIVE", "The Wheels"),
        NetNode(n["f"], f"{n['f']}_proc", "The State Machine"),
        NetNode(n["stop"], "NOOP"),
        NetNode(n["coop"], "COOP", "go to"),
        NetNode(n["mv"], "MOVE_TO", None),
        NetNode(n["loc"], "GET_LOCATION", "Need heading"),
        NetNode(n["av"], "AVOID", None),
        NetNode(n["t"], "CONSTANT"),
    )
    L = Link
    links = (
        L(n["w"], "v", Source(node=n["f"])),
        L(n["w"], "max_vel", Source(const="{0.2}")),
        L(n["f"], "triggers", Source(node=n["t"])),
        L(n["f"], "society", Source(node=n["stop"])),
        L(n["f"], "society", Source(node=n["coop"])),
        L(n["coop"], "members", Source(node=n["mv"])),
        L(n["coop"], "members", Source(node=n["av"])),
        L(n["coop"], "weight", Source(const="{1.0}")),
        L(n["coop"], "weight", Source(const=weight)),
        L(n["mv"], "cur", Source(node=n["loc"])),
        L(n["av"], "cur", Source(node=n["loc"])),
        L(n["t"], "value", Source(const="{true}")),
    )
    states = (
        FsaState(0, "Start", "Start", "Stop", n["stop"], (n["t"],)),
        FsaState(1, f"{prefix}9", label, "GoTo", n["coop"], ()),
    )
    rules = (FsaRule("Start", f"{prefix}9", n["t"], 0, 0),)
    fsa = Fsa(n["f"], f"{n['f']}_proc", "The State Machine", (n["stop"], n["coop"]),
              (n["t"],), states, rules)
    proc = Procedure(f"{n['f']}_proc", "nprocedure", "Vector",
                     (ProcInput("society", "Vector", True), ProcInput("triggers", "boolean", True)),
                     ("once", "header", "body"))
    return Network("Robot1", nodes, links, (fsa,), (), (proc,))


def test_identical_up_to_names() -> None:
    a, b = net("$AN_"), net("$AN_99")
    assert compare(a, b) == []
    assert network_sig(a) == network_sig(b)


def test_counts_and_upstream() -> None:
    a = net()
    c = counts(a)
    assert (c["nodes"], c["links"], c["node_links"], c["const_links"]) == (8, 12, 8, 4)
    # Start: FSA + NOOP + CONSTANT; S1: FSA + COOP + MOVE_TO + AVOID + GET_LOCATION
    assert state_upstream(a, a.fsas[0]) == [3, 5]
    assert c["max_state_upstream"] == 5


def test_constant_change_is_a_difference() -> None:
    diffs = compare(net(), net(weight="{0.7}"))
    assert diffs and any("COOP" in d for d in diffs)


def test_state_label_change_is_a_difference() -> None:
    assert any("FSA" in d for d in compare(net(), net(label="Elsewhere")))


def test_shared_versus_copied_subtree_is_a_difference() -> None:
    a = net()
    extra = NetNode("$AN_60", "GET_LOCATION", "Need heading")
    links = tuple(
        Link(lk.node, lk.input, Source(node="$AN_60")) if (lk.node, lk.input) == ("$AN_7", "cur")
        else lk for lk in a.links
    )
    b = dataclasses.replace(a, nodes=(*a.nodes, extra), links=links)
    diffs = compare(a, b)
    assert any("counts.nodes" in d for d in diffs)
    assert any("GET_LOCATION" in d for d in diffs)


def test_link_order_matters() -> None:
    a = net()
    swapped = list(a.links)
    swapped[5], swapped[6] = swapped[6], swapped[5]
    assert compare(a, dataclasses.replace(a, links=tuple(swapped))) != []


def test_writer_shape_and_round_trip() -> None:
    a = net(label='say "hi" \\ there')
    text = write_cnl(a)
    lines = text.splitlines()
    assert "modulename = Robot1;" in lines
    assert lines.index("nprocedure Vector $AN_2_proc with") < lines.index(
        "node $AN_1 is DRIVE |The Wheels| with")
    for word in ("once", "header", "body", "pend"):
        assert word in lines
    assert "  const int Start = 0;" in lines and "  const int AN_9 = 1;" in lines
    assert '"say \\"hi\\" \\\\ there"' in text
    assert "    if (triggers[0]) next_state = AN_9;" in lines
    assert lines.count("nend") == 8
    d = Diagnostics()
    back = read_network_text(text, "Robot1.cnl", d)
    assert back is not None and not d.errors, [x.render() for x in d]
    assert compare(a, back) == []


def test_upstream_counts_agree_with_the_corpus(mlab: Path) -> None:
    """Our own per-state upstream computation reproduces the JSON's stored values."""
    checked = 0
    for f in sorted((mlab / "expected").rglob("*.json")):
        data = json.loads(f.read_text(encoding="utf-8"))
        n = network_from_json(data)
        for fj, fsa in zip(data["fsas"], n.fsas, strict=True):
            assert state_upstream(n, fsa) == [s["upstream_nodes"] for s in fj["states"]], f
            checked += 1
        c = counts(n)
        for key in ("nodes", "links", "node_links", "const_links", "fsas",
                    "max_state_upstream"):
            assert c[key] == data["counts"][key], (f, key)
    assert checked > 200
