"""CNL front end: network files, procedure library files, FSA recovery, bad input."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics, Severity
from metah_py.translate import cnl

DATA = Path(__file__).parent / "data"


def read(text: str, tmp_path: Path, name: str = "net.cnl") -> tuple[object, Diagnostics]:
    p = tmp_path / name
    p.write_text(text, encoding="utf-8")
    d = Diagnostics()
    return cnl.read_network(p, d), d


# ------------------------------------------------------------------ good files, by table

GOOD = [
    # file, module, nodes, links, node links, fsas
    ("goto_xy.cnl", "goto_robot", 8, 15, 9, 0),
    ("fsa_patrol.cnl", "patrol-Robot.1", 14, 31, 18, 1),
]


@pytest.mark.parametrize(("name", "module", "nodes", "links", "node_links", "fsas"), GOOD)
def test_network_files(name: str, module: str, nodes: int, links: int, node_links: int,
                       fsas: int) -> None:
    d = Diagnostics()
    net = cnl.read_network(DATA / name, d)
    assert net is not None, [x.render() for x in d]
    assert not d.errors
    assert net.module == module
    assert len(net.nodes) == nodes
    assert len(net.links) == links
    assert sum(1 for lk in net.links if lk.source.node is not None) == node_links
    assert len(net.fsas) == fsas


def test_constants_and_descriptions_kept_verbatim() -> None:
    net = cnl.read_network(DATA / "goto_xy.cnl", Diagnostics())
    assert net is not None
    consts = {(lk.node, lk.input): lk.source.const for lk in net.links if lk.source.const}
    assert consts[("extract_goal", "console")] == "{1}"
    assert consts[("detect_obstacle", "max_range")] == "2.5"
    assert consts[("move_robot", "name")] == '"pioneer"'
    assert consts[("move_robot", "mode")] == "'f'"
    assert net.node("move_robot").desc == "The Wheels Binding Point"
    assert net.node("nav_at_goal").desc is None
    assert net.includes == ("cnl.inc",)
    assert net.node("nav_at_goal").span.line == 17


def test_list_inputs_keep_order_and_modules() -> None:
    net = cnl.read_network(DATA / "fsa_patrol.cnl", Diagnostics())
    assert net is not None
    assert net.modules == ("patrol-Robot.2",)
    assert [lk.source.node for lk in net.inputs_of("$go_a") if lk.input == "members"] == [
        "$to_a", "$avoid"]
    remote = [lk for lk in net.inputs_of("$stuck") if lk.input == "partner"]
    assert remote[0].source.const == "patrol-Robot.2:$loc"


def test_fsa_recovered_from_generated_code() -> None:
    net = cnl.read_network(DATA / "fsa_patrol.cnl", Diagnostics())
    assert net is not None
    (fsa,) = net.fsas
    assert fsa.node == "Patrol*FSA"
    assert [s.name for s in fsa.states] == ["Start", "$S_7", "$S_9"]
    assert [s.label for s in fsa.states] == ["Start", "Go out", 'Come "home"']
    assert [s.task for s in fsa.states] == ["Stop", "GoTo", "GoTo"]
    assert [s.behaviour for s in fsa.states] == ["$stop", "$go_a", "$go_b"]
    rules = [(r.from_state, r.to_state, r.trigger, r.trigger_index, r.priority)
             for r in fsa.rules]
    assert rules == [
        ("Start", "$S_7", "$always", 0, 0),
        ("$S_7", "Start", "$stuck", 1, 1),
        ("$S_7", "$S_9", "$at_a", 2, 0),
        ("$S_9", "$S_7", "$at_b", 3, 0),
    ]
    # a state's triggers in priority order
    assert fsa.states[1].triggers == ("$at_a", "$stuck")
    (proc,) = net.procedures
    assert proc.name == "Patrol*FSA_proc"
    assert proc.sections == ("once", "header", "body")
    assert [(i.name, i.type, i.list) for i in proc.inputs] == [
        ("society", "Vector", True), ("triggers", "boolean", True)]


def test_library_index_several_procedures_per_file() -> None:
    d = Diagnostics()
    idx = cnl.read_library([DATA / "lib" / "sensors.cnl"], d)
    assert not d.errors
    assert list(idx.procedures) == ["GET_POSITION", "SONAR_OBSTACLES", "COMBINE", "WHEELS"]
    assert idx.output_type("SONAR_OBSTACLES") == "obs_array"
    assert idx.output_type("WHEELS") == "void"
    combine = idx.procedures["COMBINE"]
    assert combine.kind == "nprocedure"
    assert [(i.name, i.type, i.list) for i in combine.inputs] == [
        ("members", "Vector", True), ("weight", "double", True)]
    wheels = idx.procedures["WHEELS"]
    assert [(i.name, i.type) for i in wheels.inputs][-1] == ("mode", "unsigned int")
    assert idx.spans["COMBINE"].line == 23


def test_prescan_keeps_line_numbers_and_raw_code() -> None:
    text = (DATA / "lib" / "sensors.cnl").read_text()
    masked, raw = cnl.prescan(text, "x", Diagnostics())
    assert masked.count("\n") == text.count("\n")
    assert "read_encoders" not in masked
    assert raw[0].sections["body"][1].strip() == "if (calls > 0) {"
    assert raw[1].sections["once"] == ("  init_sonar();",)


def test_section_code_on_keyword_line_and_commented_procedure(tmp_path: Path) -> None:
    text = (
        "/* procedure void NOT_ONE with\n"
        "   this is a comment */\n"
        "procedure int P with int a;\n"
        "body return a + 1;\n"
        "pend\n"
    )
    p = tmp_path / "lib.cnl"
    p.write_text(text)
    d = Diagnostics()
    idx = cnl.read_library([p], d)
    assert not d.errors, [x.render() for x in d]
    assert list(idx.procedures) == ["P"]


def test_unrecognised_fsa_code_is_plain_node(tmp_path: Path) -> None:
    text = (DATA / "fsa_patrol.cnl").read_text().replace("const int $S_9 = 2;", "")
    net, d = read(text, tmp_path)
    assert net is not None
    assert net.fsas == ()
    assert [(x.severity, x.code, x.span.line) for x in d] == [
        (Severity.WARNING, "ML308", 38)]


# ------------------------------------------------------------------ bad input, by table

BAD = [
    # description, text, code, line, col
    ("truncated procedure",
     "modulename = r;\nnprocedure Vector F_proc with\n  list Vector society;\nbody\n  x = 1;\n",
     "ML304", 2, 1),
    ("truncated node", "modulename = r;\nnode a is P with\n  x = {1};\n", "ML301", 4, 1),
    ("syntax error", "modulename = r;\nnode a is P with\n  x = ;\nnend\n", "ML301", 3, 7),
    ("unknown source", "modulename = r;\nnode a is P with\n  x = b;\nnend\n", "ML306", 3, 7),
    ("NO_SOURCE", "modulename = r;\nnode a is P with\n  x = NO_SOURCE;\nnend\n", "ML306", 3, 7),
    ("duplicate node", "modulename = r;\nnode a is P\nnend\nnode a is Q\nnend\n", "ML305", 4, 1),
    ("no modulename", "node a is P\nnend\n", "ML309", 1, 1),
    ("duplicate procedure",
     "modulename = r;\nprocedure int P with int a;\nbody\npend\n"
     "procedure int P with int a;\nbody\npend\n", "ML307", 5, 1),
]


@pytest.mark.parametrize(("what", "text", "code", "line", "col"), BAD,
                         ids=[b[0] for b in BAD])
def test_bad_network(what: str, text: str, code: str, line: int, col: int,
                     tmp_path: Path) -> None:
    net, d = read(text, tmp_path)
    assert net is None, what
    errs = [(x.code, x.span.line, x.span.col) for x in d.errors]
    assert errs == [(code, line, col)], [x.render() for x in d]
    assert d.errors[0].span.path == str(tmp_path / "net.cnl")


def test_non_utf8(tmp_path: Path) -> None:
    p = tmp_path / "net.cnl"
    p.write_bytes(b"modulename = r;\nnode a is P |caf\xe9|\nnend\n")
    d = Diagnostics()
    assert cnl.read_network(p, d) is None
    assert [(x.code, x.span.line, x.span.col) for x in d.errors] == [("ML302", 2, 17)]


def test_missing_file(tmp_path: Path) -> None:
    d = Diagnostics()
    assert cnl.read_network(tmp_path / "nope.cnl", d) is None
    assert [x.code for x in d.errors] == ["ML303"]
