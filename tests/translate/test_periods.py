"""Period derivation (RT-MLab paper, "Periods") and per-state activation."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.translate import cnl
from metah_py.translate.network import Link, NetNode, Network, Source
from metah_py.translate.periods import active_nodes, derive_periods, top_level_fsas
from metah_py.translate.profile import Profile

DATA = Path(__file__).parent / "data"
MS = 1_000_000


def net_of(edges: list[tuple[str, str]], extra: tuple[str, ...] = ()) -> Network:
    """A network from ``src -> dst`` pairs; every node has procedure ``P_<name>``."""
    names = list(dict.fromkeys([*extra, *(n for e in edges for n in e)]))
    nodes = tuple(NetNode(n, f"P_{n}") for n in names)
    links = tuple(Link(d, "in", Source(node=s)) for s, d in edges)
    return Network("r", nodes, links)


def periods_of(net: Network, fixed: dict[str, int], default: int | None = None,
               ) -> tuple[dict[str, int] | None, Diagnostics]:
    d = Diagnostics()
    res = derive_periods(net, Profile(period_nodes=fixed), default, d)
    return (res.periods if res else None), d


def test_paper_goto_example() -> None:
    """The paper's Figure 3 numbers: 500/250/100 ms sources propagate downstream."""
    d = Diagnostics()
    net = cnl.read_network(DATA / "goto_xy.cnl", d)
    assert net is not None
    per, d = periods_of(net, {"extract_goal": 500 * MS, "get_location": 250 * MS,
                              "detect_obstacle": 100 * MS})
    assert per is not None, [x.render() for x in d]
    assert {k: v // MS for k, v in per.items()} == {
        "extract_goal": 500, "get_location": 250, "detect_obstacle": 100,
        "nav_at_goal": 250, "stop_robot": 250,
        "avoid_obstacle": 100, "navigate": 100, "move_robot": 100,
    }


CASES = [
    # name, edges, fixed (ms), expected (ms)
    ("chain", [("a", "b"), ("b", "c")], {"a": 40}, {"a": 40, "b": 40, "c": 40}),
    ("min of two", [("a", "c"), ("b", "c")], {"a": 40, "b": 10}, {"a": 40, "b": 10, "c": 10}),
    ("critical with inputs keeps its period",
     [("a", "b"), ("b", "c")], {"a": 10, "b": 50}, {"a": 10, "b": 50, "c": 50}),
    ("cycle gets min of what reaches it",
     [("a", "x"), ("x", "y"), ("y", "x"), ("b", "y"), ("y", "z")], {"a": 30, "b": 20},
     {"a": 30, "b": 20, "x": 20, "y": 20, "z": 20}),
    ("cycle through a critical node",
     [("a", "x"), ("x", "c"), ("c", "x")], {"a": 30, "c": 5},
     {"a": 30, "c": 5, "x": 5}),
    ("self loop", [("a", "x"), ("x", "x")], {"a": 7}, {"a": 7, "x": 7}),
]


@pytest.mark.parametrize(("name", "edges", "fixed", "expected"), CASES,
                         ids=[c[0] for c in CASES])
def test_period_rule(name: str, edges: list[tuple[str, str]], fixed: dict[str, int],
                     expected: dict[str, int]) -> None:
    per, d = periods_of(net_of(edges), {k: v * MS for k, v in fixed.items()})
    assert per is not None, [x.render() for x in d]
    assert {k: v // MS for k, v in per.items()} == expected


def test_periods_by_procedure_and_node_override() -> None:
    net = net_of([("s1", "x"), ("s2", "x")])
    prof = Profile(period_procs={"P_s1": 100 * MS, "P_s2": 100 * MS},
                   period_nodes={"s2": 20 * MS})
    res = derive_periods(net, prof, None, Diagnostics())
    assert res is not None
    assert res.periods["x"] == 20 * MS
    assert res.critical == {"s1": "procedure", "s2": "node"}


def test_sources_without_period_listed_in_one_error() -> None:
    per, d = periods_of(net_of([("a", "c"), ("b", "c"), ("e", "c")]), {"b": 10 * MS})
    assert per is None
    (err,) = d.errors
    assert err.code == "ML401"
    assert "a (P_a)" in err.message and "e (P_e)" in err.message
    assert "b (P_b)" not in err.message
    assert "--default-period" in err.message


def test_default_period_escape_hatch() -> None:
    per, _d = periods_of(net_of([("a", "c"), ("b", "c")]), {"b": 10 * MS}, default=5 * MS)
    assert per == {"a": 5 * MS, "b": 10 * MS, "c": 5 * MS}


def test_cycle_without_critical_node() -> None:
    per, d = periods_of(net_of([("a", "b"), ("x", "y"), ("y", "x")]), {"a": 10 * MS})
    assert per is None
    (err,) = d.errors
    assert err.code == "ML402"
    assert "x, y" in err.message


def test_activation_per_fsa_state() -> None:
    net = cnl.read_network(DATA / "fsa_patrol.cnl", Diagnostics())
    assert net is not None
    (fsa,) = net.fsas
    assert top_level_fsas(net) == [fsa]
    start, go_a, go_b = fsa.states
    assert active_nodes(net, fsa, start) == {"$wheels", "Patrol*FSA", "$stop", "$always"}
    assert active_nodes(net, fsa, go_a) == {
        "$wheels", "Patrol*FSA", "$go_a", "$to_a", "$avoid", "$obs", "$loc", "$at_a",
        "$stuck"}
    assert active_nodes(net, fsa, go_b) == {
        "$wheels", "Patrol*FSA", "$go_b", "$to_b", "$avoid", "$obs", "$loc", "$at_b"}
    # unconstrained: everything that feeds a consumer-less node
    assert active_nodes(net) == {n.name for n in net.nodes}


def test_activation_sink_cycle_always_runs() -> None:
    net = net_of([("a", "x"), ("x", "y"), ("y", "x")])
    assert active_nodes(net) == {"a", "x", "y"}
