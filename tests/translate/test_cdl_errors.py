"""Bad CDL input: every problem is a located ``path:line:col: error: ... [MLnnn]``.

Nothing raises: ``expand_mission`` reports and returns ``[]``. Tests key on codes and
positions, never on message wording (ENGINEERING.md §3).
"""

from __future__ import annotations

import re
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.translate.cdl import expand_mission

LIB_DEFAULT = """
defType displacement;
defIBP number sense_range(number range);
defIBP number sense_none();
defOBP void movement(displacement v);
defRBP vehicle();
defSensor binds sense_range number RANGER (number range);
defActuator binds movement void DRIVE (displacement v, number max_vel = {0.2});
defRobot binds vehicle BOT(actuator base:DRIVE, sensor eye:RANGER);
defOp displacement FSA FSAstyle(list [boolean triggers, expression rules, member society]);
defAgent displacement NOOP();
defAgent boolean CONSTANT(const boolean value);
defAgent displacement SCALE(displacement v, number k);
defAgent boolean NEAR(number reading, number dist);
"""
LIB_AGENTS = """
Stop:[ NOOP() ]
Immediate:[ CONSTANT(value = {true}) ]
"""

HEAD = """bindArch free;
instBP $W from movement(v = , bound_to = base:DRIVE(v = FSA(
"""
TAIL = """)));
instBP $R from vehicle(bound_to = Bot:BOT(Bot:[ $W ]));
[ [ $R ] ]
"""
GOOD_STATES = "society[Start]|Start| = [ Stop ]"
_RENDER = re.compile(r"^(?P<path>.+):(?P<line>\d+):(?P<col>\d+): error: .+ \[(?P<code>ML\d{3})\]$")


@pytest.fixture(scope="module")
def lib(tmp_path_factory: pytest.TempPathFactory) -> Path:
    d = tmp_path_factory.mktemp("errlib")
    (d / "default.gen").write_text(LIB_DEFAULT, encoding="utf-8")
    (d / "agents.gen").write_text(LIB_AGENTS, encoding="utf-8")
    return d


def expand(lib: Path, tmp_path: Path, data: str | bytes) -> tuple[list[object], Diagnostics]:
    p = tmp_path / "bad.cdl"
    if isinstance(data, str):
        p.write_text(data, encoding="utf-8")
    else:
        p.write_bytes(data)
    d = Diagnostics()
    return list(expand_mission(p, lib, d)), d


def located(d: Diagnostics) -> list[tuple[int, int, str]]:
    out = []
    for e in d.errors:
        m = _RENDER.match(e.render())
        assert m is not None, e.render()
        out.append((int(m["line"]), int(m["col"]), m["code"]))
    return out


def states(body: str) -> str:
    return HEAD + body + TAIL


# (case, mission text, expected first error (line, col, code))
CASES = [
    ("unknown agent class", states("society[Start]|Start| = [ FOO(x = {1}) ]"), (3, 27, "ML201")),
    ("unknown assemblage", states("society[Start]|Start| = [ Wander ]"), (3, 27, "ML201")),
    ("unresolved pushed-up parameter",
     states("society[Start]|Start| = [ SCALE(v = Stop, k = {^ %gain}) ]"), (3, 27, "ML203")),
    ("unbound binding point",
     "instBP $N from sense_none();\n"
     + states("society[Start]|Start| = [ NEAR(reading = $N, dist = {1}) ]"), (1, 1, "ML204")),
    ("FSA without a Start state", states("society[S1]|One| = [ Stop ]"), (2, 57, "ML205")),
    ("rule to an unknown state",
     states(GOOD_STATES + ",\nrules[Start]|Start| = if [ Immediate ] goto Nowhere"),
     (4, 1, "ML206")),
    ("unconnected input", states(GOOD_STATES).replace("base:DRIVE(v = FSA(", "base:DRIVE(v = ,"
                                                        " w = FSA("), (2, 42, "ML207")),
    ("instantiation cycle", "instGroup $G from [ $G ];\n" + states("society[Start] = $G"),
     (1, 1, "ML211")),
    ("cycle through a copied sub-tree",
     "instGroup $G from [ %k = {1}, [ $G ] ];\n"
     + states("society[Start] = [ %k = {2}, $G ], society[S2] = [ %k = {3}, $G ]"),
     (1, 1, "ML211")),
    ("broken nesting", states("society[Start]|Start| = [ [ Stop ]"), (3, 35, "ML101")),
    ("truncated file", states(GOOD_STATES)[:70], (2, 56, "ML101")),
    ("unknown statement keyword", "defWidget number X();\n" + states(GOOD_STATES),
     (1, 1, "ML106")),
    ("no configuration", "bindArch free;\ndefType foo;\n", (1, 1, "ML212")),
]


@pytest.mark.parametrize(("case", "text", "first"), CASES, ids=[c[0] for c in CASES])
def test_bad_mission(lib: Path, tmp_path: Path, case: str, text: str,
                     first: tuple[int, int, str]) -> None:
    nets, d = expand(lib, tmp_path, text)
    assert nets == []
    got = located(d)
    assert got, case
    assert got[0] == first, (case, [e.render() for e in d.errors])


def test_non_utf8(lib: Path, tmp_path: Path) -> None:
    nets, d = expand(lib, tmp_path, b"bindArch free;\n[ Stop ]|caf\xe9|\n")
    assert nets == [] and located(d) == [(2, 13, "ML102")]


def test_binary_junk(lib: Path, tmp_path: Path) -> None:
    nets, d = expand(lib, tmp_path, b"\x7fELF\x02\x01\x01\x00\x00\x00junk")
    assert nets == [] and [c for _l, _c, c in located(d)] == ["ML105"]


def test_missing_mission_file(lib: Path, tmp_path: Path) -> None:
    d = Diagnostics()
    assert expand_mission(tmp_path / "nope.cdl", lib, d) == []
    assert located(d) == [(1, 1, "ML103")]


def test_missing_library_dir(tmp_path: Path) -> None:
    p = tmp_path / "m.cdl"
    p.write_text(states(GOOD_STATES), encoding="utf-8")
    d = Diagnostics()
    assert expand_mission(p, tmp_path / "no-library", d) == []
    assert located(d) == [(1, 1, "ML104")]
    assert str(tmp_path / "no-library") in d.errors[0].render()


def test_library_without_gen_file(tmp_path: Path) -> None:
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "agents.gen").write_text(LIB_AGENTS, encoding="utf-8")
    p = tmp_path / "m.cdl"
    p.write_text(states(GOOD_STATES), encoding="utf-8")
    d = Diagnostics()
    assert expand_mission(p, tmp_path / "lib", d) == []
    assert [e.code for e in d.errors] == ["ML104"]


def test_absurd_nesting(lib: Path, tmp_path: Path) -> None:
    nets, d = expand(lib, tmp_path, "[" * 5000 + "Stop" + "]" * 5000)
    assert nets == [] and located(d) == [(1, 1, "ML101")]


def test_good_mission_is_clean(lib: Path, tmp_path: Path) -> None:
    nets, d = expand(lib, tmp_path, states(GOOD_STATES))
    assert not d.items and len(nets) == 1


@settings(max_examples=60, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(cut=st.integers(min_value=0, max_value=len(states(GOOD_STATES))),
       junk=st.binary(max_size=6))
def test_mangled_input_never_raises(lib: Path, tmp_path: Path, cut: int, junk: bytes) -> None:
    text = states(GOOD_STATES).encode()
    nets, d = expand(lib, tmp_path, text[:cut] + junk + text[cut:][len(junk):])
    for e in d.errors:
        assert _RENDER.match(e.render()), e.render()
    assert nets == [] or not d.errors


def test_misspelled_input_is_a_warning(lib: Path, tmp_path: Path) -> None:
    text = states("society[Start]|Start| = [ SCALE(v = Stop, k = {2}, kk = {3}) ]")
    nets, d = expand(lib, tmp_path, text)
    assert len(nets) == 1 and not d.errors
    assert [(w.span.line, w.code) for w in d.warnings] == [(3, "ML210")]
