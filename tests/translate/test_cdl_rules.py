"""Each expansion rule on small inline CDL (tables of input -> expected, sqlglot style).

A tiny library (written to a temporary folder) stands in for MissionLab's: it has a
free level, one architecture (``AuRA``) that re-binds some classes, a sensor binding
point bound in ``agents.AuRA``, and assemblages with pushed-up parameters. Networks
are summarised as sorted ``PROC(input=source, ...)`` strings, where a node source is
shown as its procedure, so expectations do not depend on ``$AN_`` numbering.
"""

from __future__ import annotations

from collections import Counter
from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.translate.cdl import expand_mission
from metah_py.translate.network import Network

DEFAULT_GEN = """
defType displacement;
defIBP number sense_range(number range);
defIBP number sense_spot();
defOBP void movement(displacement v, const number base_vel = {1});
defRBP vehicle();
defSensor binds sense_range number RANGER |range finder| (number range);
defSensor binds sense_spot number SPOTTER ();
defActuator binds movement void DRIVE (displacement v, number max_vel = {0.2});
defRobot binds vehicle BOT(actuator base:DRIVE, sensor eye:RANGER, sensor spot:SPOTTER);
defOp displacement FSA FSAstyle(list [boolean triggers, expression rules, member society]);
defOp displacement COOP SELECTstyle(list [displacement members, const number weight]);
defAgent displacement NOOP();
defAgent boolean CONSTANT(const boolean value);
defAgent displacement MOVE(number gain, number reading);
defAgent displacement SCALE(displacement v, number k);
defAgent boolean NEAR(number reading, number dist);
"""

DEFAULT_AURA = """
defAgent[AuRA] binds MOVE Vector MOVE_A(double gain, double reading);
defAgent[AuRA] binds SCALE Vector SCALE_A(Vector v, double k);
defAgent[AuRA] binds NEAR boolean NEAR_A(double reading, double dist);
defOp[AuRA] binds FSA Vector FSA FSAstyle(list [boolean triggers, expression rules,
                                             member society]);
defOp[AuRA] binds COOP Vector COOP SELECTstyle(list [Vector members, const float weight]);
"""

AGENTS_GEN = """
instBP |raw ranger| $Range from sense_range();
Stop:[ NOOP() ]
Immediate:[ CONSTANT(value = {true}) ]
$Move:[ %gain = {^}, MOVE(gain = {^}, %range = {^}, reading = $Range)|move| ]
Go:[ %gain = {1.0}, %range = {5},
     COOP(members[A] = $Move, weight[A] = {^Range_01 %gain})|go| ]
Near:[ %dist = {2}, NEAR(reading = $Range, dist = {^Distances_10 %dist}) ]
Scaled:[ %factor = {3}, SCALE(v = [ Stop ], k = {^ %factor}) ]
Spot:[ %unused = {0}, SCALE(v = Stop, k = $SpotBP) ]
instBP |spot bp| $SpotBP from sense_spot();
"""

AGENTS_AURA = """
bindArch AuRA;
instBP |aura ranger| $Range from sense_range(
    bound_to = eye:RANGER(range = {^}));
$Move:[ %gain = {^}, MOVE(gain = {^}, %range = {^}, reading = $Range)|move A| ]
GoA:[ %gain = {0.5}, %range = {7},
      COOP(members[A] = $Move, weight[A] = {^Range_01 %gain})|go A| ]
bindArch free;
"""


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("cdllib")
    (d / "default.gen").write_text(DEFAULT_GEN, encoding="utf-8")
    (d / "default.AuRA").write_text(DEFAULT_AURA, encoding="utf-8")
    (d / "agents.gen").write_text(AGENTS_GEN, encoding="utf-8")
    (d / "agents.AuRA").write_text(AGENTS_AURA, encoding="utf-8")
    return d


def mission(behaviour: str, arch: str = "AuRA", robots: int = 1) -> str:
    """A one-FSA-per-robot mission whose wheels run ``behaviour`` (an FSA or agent)."""
    out = [f"bindArch {arch};"]
    bps = []
    for k in range(1, robots + 1):
        out.append(f"""
instBP |Wheels| $W{k} from movement(v = ,
    bound_to = base:DRIVE(v = {behaviour}, max_vel = {{0.3}}));
instBP $R{k} from vehicle(bound_to = Bot{k}:BOT(Bot{k}:[ $W{k} ]));""")
        bps.append(f"$R{k}")
    out.append(f"[ [ {', '.join(bps)} ] ]")
    return "\n".join(out)


def fsa(*states: str, rules: str = "") -> str:
    body = ",\n".join(states)
    return f"FSA1:FSA({body}{',' if rules else ''}{rules})|The FSA|"


def run(lib: Path, tmp_path: Path, text: str) -> tuple[list[Network], Diagnostics]:
    p = tmp_path / "m.cdl"
    p.write_text(text, encoding="utf-8")
    d = Diagnostics()
    return expand_mission(p, lib, d), d


def summary(net: Network) -> Counter[str]:
    procs = {n.name: n.proc for n in net.nodes}
    fsa_nodes = {f.node for f in net.fsas}
    out: Counter[str] = Counter()
    for n in net.nodes:
        ins = []
        for lk in net.inputs_of(n.name):
            src = lk.source
            if src.node is not None:
                shown = "FSA" if src.node in fsa_nodes else procs[src.node]
            else:
                shown = src.const or ""
            ins.append(f"{lk.input}={shown}")
        out["FSA" if n.name in fsa_nodes else n.proc] += 0
        out[f"{'FSA' if n.name in fsa_nodes else n.proc}({', '.join(ins)})"] += 1
    return +out


# (rule, behaviour, expected node summaries (multiset subset), expected node count)
RULES = [
    (
        "assemblage default values",
        fsa("society[Start]|Start| = [ Go ]"),
        {"COOP(members=MOVE_A, weight={1.0})": 1, "MOVE_A(gain={1.0}, reading=RANGER)": 1,
         "RANGER(range={5})": 1},
        5,
    ),
    (
        "mission group overrides the assemblage default (closest to root wins)",
        fsa("society[Start]|Start| = [ %gain = {0.7}, Go ]"),
        {"COOP(members=MOVE_A, weight={0.7})": 1, "MOVE_A(gain={0.7}, reading=RANGER)": 1},
        5,
    ),
    (
        "{^TYPE %q} takes another parameter's value; the TYPE is ignored",
        fsa("society[Start]|Start| = [ %factor = {9}, Scaled ]"),
        {"SCALE_A(v=NOOP, k={9})": 1},
        4,
    ),
    (
        "architecture scope first: AuRA's GoA and its own $Move and bound $Range",
        fsa("society[Start]|Start| = [ GoA ]"),
        {"COOP(members=MOVE_A, weight={0.5})": 1, "RANGER(range={7})": 1},
        5,
    ),
    (
        "parameterised states get their own deep copy of a shared assemblage",
        fsa("society[Start]|Start| = [ %gain = {0.1}, Go ]",
            "society[S2]|Two| = [ %gain = {0.2}, Go ]",
            rules="rules[Start]|Start| = if [ Immediate ] goto S2"),
        {"COOP(members=MOVE_A, weight={0.1})": 1, "COOP(members=MOVE_A, weight={0.2})": 1,
         "RANGER(range={5})": 2, "CONSTANT(value={true})": 1},
        9,
    ),
    (
        "groups that set nothing keep sharing (one NOOP for two Stop states)",
        fsa("society[Start]|Start| = [ Stop ]", "society[S2]|Two| = [ Stop ]",
            rules="rules[Start]|Start| = if [ Immediate ] goto S2"),
        {"NOOP()": 1, "FSA(triggers=CONSTANT, society=NOOP, society=NOOP)": 1},
        4,
    ),
    (
        "unbound sensor BP is bound through the robot class's slot",
        fsa("society[Start]|Start| = [ Spot ]"),
        {"SCALE_A(v=NOOP, k=SPOTTER)": 1, "SPOTTER()": 1},
        5,
    ),
    (
        "free-level assemblage: generic NEAR runs as AuRA's NEAR_A; the unbound $Range "
        "is bound through the robot slot and takes %range from the path",
        fsa("society[Start]|Start| = [ %range = {3}, Near ]"),
        {"NEAR_A(reading=RANGER, dist={2})": 1, "RANGER(range={3})": 1},
        4,
    ),
    (
        "FSA: triggers in written rule order, society in state order, Start not first",
        fsa("society[S2]|Two| = [ Stop ]", "society[Start]|Start| = [ Stop ]",
            rules="rules[Start]|Start| = if [ Immediate ] goto S2, "
                  "rules[S2]|Two| = if [ %dist = {4}, %range = {1}, Near ] goto Start"),
        {"FSA(triggers=CONSTANT, triggers=NEAR_A, society=NOOP, society=NOOP)": 1,
         "NEAR_A(reading=RANGER, dist={4})": 1},
        6,
    ),
]


@pytest.mark.parametrize(("rule", "behaviour", "expected", "count"), RULES,
                         ids=[r[0] for r in RULES])
def test_rule(lib: Path, tmp_path: Path, rule: str, behaviour: str,
              expected: dict[str, int], count: int) -> None:
    nets, d = run(lib, tmp_path, mission(behaviour))
    assert not d.errors, [x.render() for x in d]
    (net,) = nets
    got = summary(net)
    for key, k in expected.items():
        assert got[key] == k, (rule, key, sorted(got))
    assert len(net.nodes) == count, sorted(got)


def test_bp_node_is_named_after_the_bp_with_device_proc(lib: Path, tmp_path: Path) -> None:
    nets, d = run(lib, tmp_path, mission(fsa("society[Start]|Start| = [ Stop ]")))
    assert not d.errors
    (net,) = nets
    wheels = net.nodes[0]
    assert (wheels.proc, wheels.desc) == ("DRIVE", "Wheels")
    assert [(lk.input, lk.source.node is not None or lk.source.const)
            for lk in net.inputs_of(wheels.name)] == [("v", True), ("max_vel", "{0.3}")]
    fsa_node = net.node("FSA1")  # a user's inline name names the node
    assert fsa_node.proc == "FSA1_proc" and fsa_node.desc == "The FSA"
    assert [p.name for p in net.procedures] == ["FSA1_proc"]


def test_fsa_states_rules_and_required_triggers(lib: Path, tmp_path: Path) -> None:
    behaviour = fsa(
        "society[S2]|Two| = [ Stop ]",
        "society[Start]|Start| = [ Go ]",
        rules="rules[Start]|Start| = if [ %dist = {1}, %range = {1}, Near ] goto S2, "
              "rules[Start]|Start| = if [ Immediate ] goto S2, "
              "rules[S2]|Two| = if [ Immediate ] goto Start",
    )
    nets, d = run(lib, tmp_path, mission(behaviour))
    assert not d.errors, [x.render() for x in d]
    (f,) = nets[0].fsas
    assert [(s.index, s.name, s.label) for s in f.states] == [(0, "S2", "Two"),
                                                             (1, "Start", "Start")]
    assert [(r.from_state, r.to_state, r.trigger_index, r.priority) for r in f.rules] == [
        ("Start", "S2", 0, 0), ("Start", "S2", 1, 1), ("S2", "Start", 2, 0)]
    assert f.states[1].triggers == (f.rules[0].trigger, f.rules[1].trigger)
    assert f.states[1].task == "Go" and f.states[0].task == "Stop"


def test_one_network_per_robot_with_modules(lib: Path, tmp_path: Path) -> None:
    nets, d = run(lib, tmp_path, mission(fsa("society[Start]|Start| = [ Stop ]"), robots=2))
    assert not d.errors
    assert [(n.module, n.modules) for n in nets] == [("Bot1", ("Bot2",)), ("Bot2", ("Bot1",))]
    # the library's shared Stop is emitted in each robot's file
    assert all(sum(1 for x in n.nodes if x.proc == "NOOP") == 1 for n in nets)


def test_fragment_without_robot_gives_no_network(lib: Path, tmp_path: Path) -> None:
    nets, d = run(lib, tmp_path, "bindArch AuRA;\nSub:[ " + fsa(
        "society[Start]|Start| = [ Stop ]") + " ]")
    assert nets == [] and not d.errors


def test_anonymous_robot_gets_an_AN_name(lib: Path, tmp_path: Path) -> None:
    text = mission(fsa("society[Start]|Start| = [ Stop ]")).replace("Bot1:BOT(Bot1:[", "BOT([")
    nets, d = run(lib, tmp_path, text)
    assert not d.errors
    assert nets[0].module.startswith("$AN_")


def test_private_names_are_per_file(lib: Path, tmp_path: Path) -> None:
    """``$Move`` exists only inside the library files; a mission cannot use it."""
    nets, d = run(lib, tmp_path, mission(fsa("society[Start]|Start| = [ Move ]")))
    assert nets == []
    assert [e.code for e in d.errors] == ["ML202"]
    nets, d = run(lib, tmp_path, mission(fsa("society[Start]|Start| = [ $Move ]")))
    assert nets == [] and [e.code for e in d.errors] == ["ML201"]


def test_group_source_is_its_single_non_void_member(lib: Path, tmp_path: Path) -> None:
    nets, d = run(lib, tmp_path, mission("[ [ [ Stop ] ] ]"))
    assert not d.errors
    (net,) = nets
    assert [n.proc for n in net.nodes] == ["DRIVE", "NOOP"]
    assert net.inputs_of(net.nodes[0].name)[0].source.node == net.nodes[1].name


def test_library_cache_unwritable_or_corrupt(lib: Path, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """The library cache is an optimisation only: a bad cache folder changes nothing."""
    from metah_py.translate.cdl import library

    text = mission(fsa("society[Start]|Start| = [ Go ]"))
    blocker = tmp_path / "not-a-dir"
    blocker.write_text("x", encoding="utf-8")
    monkeypatch.setenv("XDG_CACHE_HOME", str(blocker))
    monkeypatch.setattr(library, "_memory", {})
    nets, d = run(lib, tmp_path, text)
    assert len(nets) == 1 and not d.items
    cache = tmp_path / "cache"
    monkeypatch.setenv("XDG_CACHE_HOME", str(cache))
    monkeypatch.setattr(library, "_memory", {})
    run(lib, tmp_path, text)
    (written,) = (cache / "metah-py").glob("*.pickle")
    written.write_bytes(b"not a pickle")
    monkeypatch.setattr(library, "_memory", {})
    nets2, d2 = run(lib, tmp_path, text)
    assert len(nets2) == 1 and not d2.items
    assert [n.proc for n in nets2[0].nodes] == [n.proc for n in nets[0].nodes]
