"""FSA transitions and mode combinations (``metah_py.translate.fsa_modes``, the Modes
section of docs/mlab2mh.md): the enumerated product equals a brute-force exploration,
each combination's task set is never larger than the per-FSA modes', every transition's
trigger is a real out-port, and the real missions with several FSAs translate so."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path
from typing import Any

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py import codes
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.model import ExecTime, PortDirection
from metah_py.translate import cnl
from metah_py.translate.emit import Options, Translation, translate_network
from metah_py.translate.fsa_modes import (
    TooManyCombinations,
    machine,
    reachable_product,
)
from metah_py.translate.network import (
    Fsa,
    FsaRule,
    FsaState,
    Network,
    network_from_json,
)
from metah_py.translate.periods import Activation, top_level_fsas
from metah_py.translate.pipeline import render
from metah_py.translate.profile import Profile
from metah_py.validate import validate


def _load(name: str) -> Any:
    spec = importlib.util.spec_from_file_location(name, Path(__file__).with_name(f"{name}.py"))
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


brute = _load("fsa_brute")
mlab_paths = _load("mlab_paths")
MS = 1_000_000
ALWAYS = "imm"


# ----------------------------------------------------------------- random small FSAs


@st.composite
def fsas(draw: st.DrawFn, k: int) -> Fsa:
    n = draw(st.integers(1, 4))
    names = [f"F{k}S{i}" for i in range(n)]
    if draw(st.booleans()):
        names[draw(st.integers(0, n - 1))] = "Start" if k % 2 == 0 else "START"
    pool = [f"t{k}_{j}" for j in range(3)] + [ALWAYS]
    rules = []
    for name in names:
        for prio in range(draw(st.integers(0, 3))):
            rules.append(FsaRule(name, names[draw(st.integers(0, n - 1))],
                                 draw(st.sampled_from(pool)), len(rules), prio))
    order = draw(st.permutations(rules))  # the written order of rules is not their rank
    states = tuple(FsaState(i, nm, f"L{i}", "", f"b{k}_{i}") for i, nm in enumerate(names))
    return Fsa(f"F{k}", f"F{k}_proc", None, tuple(f"b{k}_{i}" for i in range(n)),
               tuple(r.trigger for r in rules), states, tuple(order))


@st.composite
def machines_(draw: st.DrawFn) -> list[Fsa]:
    return [draw(fsas(k)) for k in range(draw(st.integers(1, 3)))]


def _always(name: str) -> bool:
    return name == ALWAYS


@settings(max_examples=300, deadline=None)
@given(machines_())
def test_product_equals_brute_force_exploration(fs: list[Fsa]) -> None:
    ms = [machine(f, _always) for f in fs]
    prod = reachable_product(ms)
    combos, edges = brute.reachable(fs, _always)
    assert prod.combinations[0] == tuple(brute.start_of(f) for f in fs)
    assert len(set(prod.combinations)) == len(prod.combinations)
    assert set(prod.combinations) == combos
    got = {(prod.combinations[e.source], prod.combinations[e.target], e.transition.fsa,
            e.transition.trigger) for e in prod.edges}
    assert got == edges
    # each edge moves exactly the FSA it names, along one of its own live rules
    for e in prod.edges:
        a, b = prod.combinations[e.source], prod.combinations[e.target]
        assert [i for i in range(len(a)) if a[i] != b[i]] == [e.machine]
    # the limit: just enough passes, one less stops with the count reached
    n = len(prod.combinations)
    assert reachable_product(ms, n).combinations == prod.combinations
    if n > 1:
        with pytest.raises(TooManyCombinations) as info:
            reachable_product(ms, n - 1)
        assert info.value.found == n


def test_rules_after_an_always_true_trigger_never_fire() -> None:
    f = Fsa("F", "F_proc", None, ("a", "b", "c"), ("imm", "t"),
            (FsaState(0, "Start", "Start", "", "a"), FsaState(1, "S1", "Go", "", "b"),
             FsaState(2, "S2", "Done", "", "c")),
            (FsaRule("Start", "S1", "imm", 0, 0), FsaRule("Start", "S2", "t", 1, 1)))
    prod = reachable_product([machine(f, _always)])
    assert prod.combinations == (("Start",), ("S1",))


# ---------------------------------------------------------- a robot with two FSAs


def _link(node: str, inp: str, src: str | None = None, const: str | None = None
          ) -> dict[str, Any]:
    return {"node": node, "input": inp, "source": {"node": src, "const": const}}


def two_fsa_robot(ghost: bool = False) -> Network:
    """Wheels FSA W (Start -Immediate-> Go -at_goal-> Done) and camera FSA C (Look
    -seen-> Track -lost-> Look), each with its own sensors; the actuators consume them."""
    nodes = [("imm", "CONSTANT"), ("loc", "GET_LOCATION"), ("at_goal", "IS_AT_GOAL"),
             ("goto", "MOVE_TO"), ("stop", "STOP"), ("W", "W_proc"), ("wheels", "WHEELS"),
             ("cam", "CAMERA"), ("seen", "IS_AN_OBJECT"), ("lost", "NOT"),
             ("look", "LOOK"), ("track", "TRACK"), ("C", "C_proc"), ("pan", "PAN")]
    links = [_link("imm", "value", const="{true}"), _link("at_goal", "loc", "loc"),
             _link("goto", "loc", "loc"), _link("stop", "x", const="{0}"),
             _link("W", "triggers", "imm"), _link("W", "triggers", "at_goal"),
             _link("W", "society", "stop"), _link("W", "society", "goto"),
             _link("W", "society", "stop"), _link("wheels", "v", "W"),
             _link("seen", "img", "cam"), _link("lost", "x", "seen"),
             _link("look", "img", "cam"), _link("track", "img", "cam"),
             _link("C", "triggers", "seen"), _link("C", "triggers", "lost"),
             _link("C", "society", "look"), _link("C", "society", "track"),
             _link("pan", "v", "C")]
    w_rules = [{"from": "Start", "to": "G", "trigger": "imm", "trigger_index": 0,
                "priority": 0},
               {"from": "G", "to": "D", "trigger": "at_goal", "trigger_index": 1,
                "priority": 0}]
    if ghost:
        w_rules.append({"from": "G", "to": "Start", "trigger": "nowhere", "trigger_index": 2,
                        "priority": 1})
    data = {
        "module": "rover",
        "procedures": [{"name": "W_proc", "output": "Vector"},
                       {"name": "C_proc", "output": "Vector"}],
        "nodes": [{"name": n, "proc": p} for n, p in nodes],
        "links": links,
        "fsas": [
            {"node": "W", "proc": "W_proc", "society": ["stop", "goto", "stop"],
             "triggers": ["imm", "at_goal"],
             "states": [{"index": 0, "name": "Start", "label": "Start", "behaviour": "stop",
                         "triggers": ["imm"]},
                        {"index": 1, "name": "G", "label": "Go", "behaviour": "goto",
                         "triggers": ["at_goal"] + (["nowhere"] if ghost else [])},
                        {"index": 2, "name": "D", "label": "Done", "behaviour": "stop"}],
             "rules": w_rules},
            {"node": "C", "proc": "C_proc", "society": ["look", "track"],
             "triggers": ["seen", "lost"],
             "states": [{"index": 0, "name": "Start", "label": "Look", "behaviour": "look",
                         "triggers": ["seen"]},
                        {"index": 1, "name": "T", "label": "Track", "behaviour": "track",
                         "triggers": ["lost"]}],
             "rules": [{"from": "Start", "to": "T", "trigger": "seen", "trigger_index": 0,
                        "priority": 0},
                       {"from": "T", "to": "Start", "trigger": "lost", "trigger_index": 1,
                        "priority": 0}]},
        ],
    }
    return network_from_json(data)


def _translate(net: Network, d: Diagnostics, periods: dict[str, int] | None = None
               ) -> Translation:
    prof = Profile(exec_procs={}, fsa_exec=ExecTime(100_000),
                   period_nodes=periods or {})
    tr = translate_network(net, prof, cnl.ProcedureIndex(),
                           Options(default_period_ns=100 * MS, default_exec=ExecTime(MS)), d)
    assert tr is not None, [x.render() for x in d]
    return tr


def _active(tr: Translation, mode: str) -> set[str]:
    """Original node names active in ``mode`` of the translation."""
    (app,) = tr.system.applications
    m = next(m for m in app.modes if m.name == mode)
    back = {v: k for k, v in tr.node_names.items()}
    out: set[str] = set()
    for p in m.processes or ():
        listed = [n for q, n in m.nodes if q == p]
        out |= {back[n] for n in listed} if listed else set(tr.process_members[p])
    return out


def test_two_fsas_give_their_reachable_combinations_exactly() -> None:
    d = Diagnostics()
    net = two_fsa_robot()
    # cameras at 50 ms, the wheels' location at 100 ms: two processes
    tr = _translate(net, d, {"cam": 50 * MS, "loc": 100 * MS})
    assert not d.errors and not d.warnings, [x.render() for x in d]
    (app,) = tr.system.applications
    # W: Start, Go, Done reachable; C: Look, Track: 3 x 2, named by both states
    assert [(m.name, m.initial) for m in app.modes] == [
        ("W_Start__C_Look", True), ("W_Start__C_Track", False), ("W_Go__C_Look", False),
        ("W_Go__C_Track", False), ("W_Done__C_Look", False), ("W_Done__C_Track", False)]
    assert tr.mode_scheme == "product"
    assert tr.mode_states["W_Go__C_Track"] == (("W", "G", "Go"), ("C", "T", "Track"))
    assert tr.mode_origin["W_Go__C_Track"] == ("W", "G", "Go")
    # each combination runs exactly what both states need
    common = {"W", "wheels", "C", "pan", "cam"}
    assert _active(tr, "W_Start__C_Look") == common | {"stop", "imm", "look", "seen"}
    assert _active(tr, "W_Go__C_Track") == common | {"goto", "loc", "at_goal", "track",
                                                      "lost", "seen"}
    assert _active(tr, "W_Done__C_Look") == common | {"stop", "look", "seen"}
    # per-FSA modes would have run all the camera's nodes with every wheels state
    per_fsa = Activation(net).active(net.fsas[0], net.fsas[0].states[2])
    assert {"track", "lost"} <= per_fsa
    assert not {"track", "lost"} & _active(tr, "W_Done__C_Look")
    # transitions: one per live rule at each combination, labelled with the trigger
    got = {(t.source, t.target, t.process, t.port) for t in tr.transitions}
    assert ("W_Start__C_Look", "W_Go__C_Look", "rate_100ms", "imm") in got
    assert ("W_Go__C_Track", "W_Go__C_Look", "rate_50ms", "lost") in got
    assert len(tr.transitions) == 2 * 2 + 3 * 2  # W's 2 rules x 2 C states, C's 2 x 3
    checked_ports(tr)
    doc = tr.name_map()
    assert doc["mode_scheme"] == "product"
    assert doc["modes"]["W_Go__C_Track"]["combination"] == [
        {"fsa": "W", "state": "G", "label": "Go"}, {"fsa": "C", "state": "T",
                                                   "label": "Track"}]
    assert {"from": "W_Go__C_Look", "to": "W_Done__C_Look", "fsas": ["W"],
            "trigger": "at_goal", "priority": 0, "process": "rate_100ms",
            "port": "at_goal", "in_model": True} in doc["transitions"]
    json.dumps(doc)
    # the FSA nodes know their state in every mode and where each move leads
    w = tr.node_config["W"]["fsa"]
    assert w["holds"]["W_Done__C_Track"] == 2
    assert w["switch"]["W_Go__C_Track"] == {"2": "W_Done__C_Track"}
    assert tr.node_config["C"]["fsa"]["switch"]["W_Go__C_Track"] == {"0": "W_Go__C_Look"}
    assert tr.node_config["at_goal"]["port"] == "at_goal"
    round_trip(tr)


def round_trip(tr: Translation) -> None:
    """The model's transitions are the in-model ones; printed, parsed back and validated
    they stay the same (one target per mode and event)."""
    d = Diagnostics()
    text = render(tr, d)
    assert text is not None, [x.render() for x in d.errors]
    (app,) = tr.system.applications
    assert [(t.src, t.dst, t.process, t.port) for t in app.transitions] == [
        (t.source, t.target, t.process, t.port) for t in tr.transitions if t.in_model]
    back = load_text(text, "<round trip>", d)
    assert back is not None and not d.errors
    (app2,) = back.applications
    assert [(t.src, t.dst, t.event) for t in app2.transitions] == [
        (t.src, t.dst, t.event) for t in app.transitions]
    events = [(t.src, t.event) for t in app2.transitions]
    assert len(events) == len(set(events))
    assert not [x for x in validate(back) if x.severity.value == "error"]


def _mode(tr: Translation, combo: tuple[str, ...]) -> str:
    return next(m for m, parts in tr.mode_states.items()
                if tuple(s for _, s, _ in parts) == combo)


def checked_ports(tr: Translation) -> None:
    """Every transition's trigger is an out-port of the process that computes it."""
    procs = {p.name: p for p in tr.system.processes}
    for t in tr.transitions:
        if not t.in_model and t.process is None:
            continue
        assert t.process is not None and t.port is not None
        assert any(p.name == t.port and p.direction is PortDirection.OUT
                   for p in procs[t.process].ports), t
        assert tr.node_names[t.trigger] == t.port
        assert tr.node_names[t.trigger] in {n.name for n in procs[t.process].nodes}


def test_a_trigger_that_is_no_node_is_reported_and_left_without_port() -> None:
    d = Diagnostics()
    tr = _translate(two_fsa_robot(ghost=True), d)
    (w,) = [x for x in d.warnings if x.code == codes.FSA_TRIGGER_NO_NODE.code]
    assert "nowhere" in w.message and w.span.line >= 1
    ghost = [t for t in tr.transitions if t.trigger == "nowhere"]
    assert ghost and all(t.port is None and t.process is None for t in ghost)
    # it still leads somewhere: Go -> Start is a reachable move
    assert ("W_Go__C_Look", "W_Start__C_Look") in {(t.source, t.target) for t in ghost}
    assert not any(t.in_model for t in ghost)
    round_trip(tr)


def test_beyond_the_limit_per_fsa_modes_with_a_warning() -> None:
    from metah_py.translate import emit

    net = two_fsa_robot()
    d = Diagnostics()
    tr = _translate(net, d)
    assert len(tr.system.applications[0].modes) == 6
    d = Diagnostics()
    members = tr.process_members
    proc_of = {n: p for p, ns in members.items() for n in ns}
    fm = emit.fsa_modes(net, members, tr.node_names, proc_of, d, limit=5)
    (w,) = d.warnings
    assert w.code == codes.FSA_PRODUCT_LIMIT.code and "over-estimate" in w.message
    assert fm.scheme == "per-fsa"
    assert [m.name for m in fm.modes] == ["W_Start", "W_Go", "W_Done", "C_Look", "C_Track"]
    assert [m.initial for m in fm.modes] == [True, False, False, False, False]


# ------------------------------------------------------------- the shared missions


def _multi_fsa_rows() -> list[tuple[str, str, str]]:
    out = []
    for row in mlab_paths.ok_rows():
        path = mlab_paths.mlab_dir() / "expected" / row[2]
        data = json.loads(path.read_text(encoding="utf-8"))
        net = network_from_json(data)
        if len(top_level_fsas(net)) > 1:
            out.append(row)
    return out


MULTI = _multi_fsa_rows() or [("<corpus absent>", "-", "-")]


@pytest.mark.parametrize(("cdl", "robot", "json_path"), MULTI,
                         ids=[f"{r[0]}:{r[1]}" for r in MULTI])
def test_missions_with_several_fsas(cdl: str, robot: str, json_path: str) -> None:
    d0 = mlab_paths.require_mlab()
    net = network_from_json(json.loads((d0 / "expected" / json_path).read_text("utf-8")))
    d = Diagnostics()
    tr = _translate(net, d)
    assert not d.errors
    top = top_level_fsas(net)
    combos, edges = brute.reachable(top, brute.always_true(net))
    (app,) = tr.system.applications
    assert len(app.modes) == len(combos) and tr.mode_scheme == "product"
    assert {tuple(s for _, s, _ in parts) for parts in tr.mode_states.values()} == combos
    singles = [t for t in tr.transitions if len(t.fsas) == 1]
    assert {(t.source, t.target, t.fsas[0], t.trigger) for t in singles} == {
        (_mode(tr, a), _mode(tr, b), f, trig) for a, b, f, trig in edges}
    assert len(singles) == len(edges)
    # a trigger shared by both FSAs: their joint move is in the model instead (ML412)
    for t in tr.transitions:
        if len(t.fsas) > 1:
            a, b = tr.mode_states[t.source], tr.mode_states[t.target]
            moved = {f for (f, s1, _), (_, s2, _) in zip(a, b, strict=True) if s1 != s2}
            assert moved == set(t.fsas) and t.in_model
            assert sum(1 for u in singles if (u.source, u.trigger) == (t.source, t.trigger)
                       and not u.in_model) == len(t.fsas)
    assert any(len(t.fsas) > 1 for t in tr.transitions) == any(
        x.code == codes.FSA_SHARED_TRIGGER.code for x in d.warnings)
    checked_ports(tr)
    round_trip(tr)
    # exact, and never above the per-FSA modes it replaces
    act = Activation(net)
    by_name = {f.node: {s.name: s for s in f.states} for f in net.fsas}
    for mname, parts in tr.mode_states.items():
        active = _active(tr, mname)
        for f, s, _ in parts:
            fsa = next(x for x in net.fsas if x.node == f)
            assert active <= act.active(fsa, by_name[f][s])
    assert render(tr, d) is not None, [x.render() for x in d.errors]
