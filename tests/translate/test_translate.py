"""Network -> System: grouping, connections, modes, names; emitted .mh checks clean."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.lang.printer import format_system
from metah_py.model import ExecTime, Scheduling
from metah_py.translate import cnl
from metah_py.translate.emit import Namer, Options, Translation, translate_network
from metah_py.translate.network import Network
from metah_py.translate.profile import ProcessorSpec, Profile, parse_profile
from metah_py.validate import validate

DATA = Path(__file__).parent / "data"
MS = 1_000_000

GOTO_PROFILE = """
[processor]
name = "robot_cpu"
context_switch = "20 us"
[execution.procedures]
EXTRACT_GOAL = "1 ms"
GET_POSITION = "12 ms"
SONAR_OBSTACLES = "25 ms"
AT_GOAL = "2 ms"
HALT_IF = "1 ms"
AVOID = "5 ms"
STEER = "3 ms"
WHEELS = "3.25 ms"
[periods.nodes]
extract_goal = "500 ms"
get_location = "250 ms"
detect_obstacle = "100 ms"
"""


def goto() -> tuple[Network, Profile, cnl.ProcedureIndex]:
    d = Diagnostics()
    net = cnl.read_network(DATA / "goto_xy.cnl", d)
    prof = parse_profile(GOTO_PROFILE, "goto.toml", d)
    idx = cnl.read_library([DATA / "lib" / "sensors.cnl"], d)
    assert net is not None and prof is not None and not d.errors
    return net, prof, idx


def checked(tr: Translation) -> str:
    text = format_system(tr.system)
    d = Diagnostics()
    system = load_text(text, "out.mh", d)
    assert system is not None, [x.render() for x in d]
    assert system == tr.system
    errors = [x.render() for x in validate(system) if x.severity.value == "error"]
    assert errors == []
    return text


def test_paper_goto_three_processes() -> None:
    net, prof, idx = goto()
    d = Diagnostics()
    tr = translate_network(net, prof, idx, Options(), d)
    assert tr is not None, [x.render() for x in d]
    procs = {p.name: p for p in tr.system.processes}
    assert list(procs) == ["rate_100ms", "rate_250ms", "rate_500ms"]
    members = {name: [n.name for n in p.nodes or ()] for name, p in procs.items()}
    assert members == {
        "rate_500ms": ["extract_goal"],
        "rate_250ms": ["get_location", "nav_at_goal", "stop_robot"],
        "rate_100ms": ["detect_obstacle", "avoid_obstacle", "navigate", "move_robot"],
    }
    assert {n: p.period_ns for n, p in procs.items()} == {
        "rate_100ms": 100 * MS, "rate_250ms": 250 * MS, "rate_500ms": 500 * MS}
    # execution time = sum of the nodes (12 + 2 + 1 ms; 25 + 5 + 3 + 3.25 ms)
    assert procs["rate_250ms"].declared_time() == ExecTime(15 * MS)
    assert procs["rate_100ms"].declared_time() == ExecTime(36_250_000)
    (app,) = tr.system.applications
    conns = [(c.src_process, c.src_port, c.dst_process, c.dst_port) for c in app.connections]
    assert conns == [
        ("rate_250ms", "get_location", "rate_100ms", "get_location"),
        ("rate_250ms", "stop_robot", "rate_100ms", "stop_robot"),
        ("rate_500ms", "extract_goal", "rate_100ms", "extract_goal"),
        ("rate_500ms", "extract_goal", "rate_250ms", "extract_goal"),
    ]
    # port types are the producer procedures' output types (unknown -> cnl_value)
    loc = procs["rate_250ms"].port("get_location")
    assert loc is not None and loc.type == "robot_position"
    assert app.modes == ()
    assert tr.system.processors[0].context_switch_ns == 20_000
    checked(tr)


def test_modes_one_per_fsa_state() -> None:
    d = Diagnostics()
    net = cnl.read_network(DATA / "fsa_patrol.cnl", d)
    assert net is not None
    prof = Profile(
        exec_procs={}, fsa_exec=ExecTime(100_000),
        period_procs={"GET_LOCATION": 100 * MS, "DETECT_OBSTACLES": 50 * MS,
                      "CONSTANT": 1000 * MS, "NOOP": 1000 * MS},
    )
    tr = translate_network(net, prof, cnl.ProcedureIndex(),
                           Options(default_exec=ExecTime(MS)), d)
    assert tr is not None, [x.render() for x in d]
    (app,) = tr.system.applications
    assert [(m.name, m.initial) for m in app.modes] == [
        ("Patrol_starFSA_Start", True), ("Patrol_starFSA_Go_out", False),
        ("Patrol_starFSA_Come_home", False)]
    start = app.modes[0]
    # the FSA and the wheels run as fast as the obstacle sensor behind the behaviours
    assert start.processes == ("rate_50ms", "rate_1s")
    assert set(start.nodes) == {("rate_50ms", "wheels"), ("rate_50ms", "Patrol_starFSA")}
    go_b = app.modes[2]
    assert set(go_b.processes or ()) == {"rate_50ms", "rate_100ms"}
    assert tr.mode_origin["Patrol_starFSA_Come_home"] == (
        "Patrol*FSA", "$S_9", 'Come "home"')
    checked(tr)


def test_fixed_priority_gets_rate_monotonic_priorities() -> None:
    net, prof, idx = goto()
    prof = Profile(ProcessorSpec("cpu", Scheduling.FIXED_PRIORITY), None, prof.exec_procs,
                   {}, {}, prof.period_nodes)
    tr = translate_network(net, prof, idx, Options(), Diagnostics())
    assert tr is not None
    assert [(p.name, p.priority) for p in tr.system.processes] == [
        ("rate_100ms", 3), ("rate_250ms", 2), ("rate_500ms", 1)]
    checked(tr)


def test_missing_exec_lists_every_procedure() -> None:
    net, prof, idx = goto()
    prof = Profile(period_nodes=prof.period_nodes,
                   exec_procs={"AT_GOAL": MS, "WHEELS": MS})
    d = Diagnostics()
    assert translate_network(net, prof, idx, Options(), d) is None
    (err,) = d.errors
    assert err.code == "ML403"
    for p in ("AVOID", "EXTRACT_GOAL", "GET_POSITION", "HALT_IF", "SONAR_OBSTACLES", "STEER"):
        assert p in err.message
    assert "AT_GOAL" not in err.message
    tr = translate_network(net, prof, idx, Options(default_exec=ExecTime(MS)), Diagnostics())
    assert tr is not None


NAMES = [
    # originals -> identifiers
    (["$AN_3163", "FSA1", "Standby*", "sample-type-I", "AuRA.urban"],
     {"$AN_3163": "AN_3163", "FSA1": "FSA1", "Standby*": "Standby_star",
      "sample-type-I": "sample_type_I", "AuRA.urban": "AuRA_urban"}),
    (["$AN_1", "AN_1", "AN-1"], {"AN_1": "AN_1", "$AN_1": "AN_1_2", "AN-1": "AN_1_3"}),
    (["1st", "_x", "end", "$"], {"1st": "n1st", "_x": "n_x", "end": "end_", "$": "n"}),
    (["a_2", "a-2", "a.2"], {"a_2": "a_2", "a-2": "a_2_2", "a.2": "a_2_3"}),
]


@pytest.mark.parametrize(("originals", "expected"), NAMES)
def test_name_mapping(originals: list[str], expected: dict[str, str]) -> None:
    table = Namer().assign(originals)
    assert table == expected
    assert len(set(table.values())) == len(table)
    # deterministic: input order does not matter
    assert Namer().assign(reversed(originals)) == expected


def test_name_map_document() -> None:
    net, prof, idx = goto()
    tr = translate_network(net, prof, idx, Options(), Diagnostics())
    assert tr is not None
    doc = tr.name_map()
    assert doc["module"] == "goto_robot"
    assert doc["processes"]["rate_250ms"] == {
        "period": "250 ms", "nodes": ["get_location", "nav_at_goal", "stop_robot"]}
    assert doc["nodes"]["move_robot"] == "move_robot"
