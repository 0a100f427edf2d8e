"""Timing profiles: exact times, located errors, round trip, name checks."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.model import ExecTime, Scheduling
from metah_py.translate.profile import (
    Profile,
    TimeSyntaxError,
    check_names,
    dump_profile,
    format_time,
    load_profile,
    parse_profile,
    parse_time,
)

ROOT = Path(__file__).resolve().parents[2]

TIMES = [("12 ms", 12_000_000), ("3.25 ms", 3_250_000), ("1.5 s", 1_500_000_000),
         ("20 us", 20_000), ("7 ns", 7), ("0.001 us", 1), ("0 ms", 0), (" 2ms ", 2_000_000)]


@pytest.mark.parametrize(("text", "ns"), TIMES)
def test_parse_time_exact(text: str, ns: int) -> None:
    assert parse_time(text) == ns
    assert parse_time(format_time(ns)) == ns


@pytest.mark.parametrize("text", ["12", "ms", "-1 ms", "1.5 ns", "0.0001 us", "1 min",
                                  "1e3 ms", "1,5 ms"])
def test_parse_time_rejects(text: str) -> None:
    with pytest.raises(TimeSyntaxError):
        parse_time(text)


def test_illustrative_profile_loads() -> None:
    d = Diagnostics()
    prof = load_profile(ROOT / "models" / "profiles" / "pioneer.toml", d)
    assert prof is not None, [x.render() for x in d]
    assert prof.processor.name == "pioneer_cpu"
    assert prof.processor.scheduling is Scheduling.RATE_MONOTONIC
    assert prof.period_procs["DETECT_OBSTACLES"] == 100_000_000
    assert prof.fsa_exec == ExecTime(100_000)
    assert "ILLUSTRATIVE" in (ROOT / "models" / "profiles" / "pioneer.toml").read_text()


def test_round_trip() -> None:
    text = """
[processor]
name = "cpu"
scheduling = "edf"
context_switch = "1.5 us"
[execution]
fsa = "0.1 ms .. 0.2 ms"
[execution.procedures]
GET_LOCATION = "3.25 ms"
[execution.nodes]
"$AN_1" = "7 us"
[periods.procedures]
DETECT_OBSTACLES = "100 ms"
[periods.nodes]
"odd \\"name\\"" = "1 s"
"""
    d = Diagnostics()
    prof = parse_profile(text, "p.toml", d)
    assert prof is not None, [x.render() for x in d]
    assert prof.fsa_exec == ExecTime(200_000, 100_000)
    assert prof.period_nodes == {'odd "name"': 1_000_000_000}
    again = parse_profile(dump_profile(prof, header="written by a test"), "q.toml", d)
    assert again == prof
    assert dump_profile(again) == dump_profile(prof)


BAD = [
    # what, text, code, line, col
    ("bad TOML", "[periods.nodes]\na = \n", "ML320", 2, 5),
    ("unknown top-level key", "\nperiod = \"1 ms\"\n", "ML321", 2, 1),
    ("unknown table key", "[execution]\nprocs = {}\n", "ML321", 2, 1),
    ("time without unit", "[periods.procedures]\nX = \"100\"\n", "ML322", 2, 1),
    ("number instead of string", "[execution.procedures]\n\n  X = 5\n", "ML325", 3, 3),
    ("sub-ns time", "[execution.procedures]\nX = \"0.5 ns\"\n", "ML322", 2, 1),
    ("zero period", "[periods.nodes]\n\"$AN_1\" = \"0 ms\"\n", "ML322", 2, 1),
    ("best above worst", "[execution]\nfsa = \"2 ms .. 1 ms\"\n", "ML322", 2, 1),
    ("bad scheduling", "[processor]\nscheduling = \"round_robin\"\n", "ML325", 2, 1),
    ("bad processor name", "[processor]\nname = \"my cpu\"\n", "ML325", 2, 1),
    ("bad schema", "schema = \"other/2\"\n", "ML325", 1, 1),
    ("table is a string", "periods = \"x\"\n", "ML325", 1, 1),
]


@pytest.mark.parametrize(("what", "text", "code", "line", "col"), BAD,
                         ids=[b[0] for b in BAD])
def test_bad_profile(what: str, text: str, code: str, line: int, col: int) -> None:
    d = Diagnostics()
    assert parse_profile(text, "p.toml", d) is None, what
    assert [(x.code, x.span.line, x.span.col) for x in d.errors] == [(code, line, col)], [
        x.render() for x in d]


def test_all_errors_at_once() -> None:
    d = Diagnostics()
    text = '[periods.procedures]\nA = "1"\nB = "2 ms"\nC = "x"\n'
    assert parse_profile(text, "p.toml", d) is None
    assert [(x.code, x.span.line) for x in d.errors] == [("ML322", 2), ("ML322", 4)]


def test_non_utf8_profile(tmp_path: Path) -> None:
    p = tmp_path / "p.toml"
    p.write_bytes(b"# caf\xe9\n")
    d = Diagnostics()
    assert load_profile(p, d) is None
    assert [(x.code, x.span.line) for x in d.errors] == [("ML320", 1)]


def test_unknown_names() -> None:
    text = ('[execution.procedures]\nGET_LOCATION = "1 ms"\nGET_LOCATOIN = "1 ms"\n'
            '[periods.nodes]\nghost = "1 s"\n')
    d = Diagnostics()
    prof = parse_profile(text, "p.toml", d)
    assert prof is not None
    check_names(prof, {"GET_LOCATION"}, {"a", "b"}, d)
    assert [(x.severity.value, x.code, x.span.line) for x in d] == [
        ("error", "ML323", 3), ("warning", "ML324", 5)]
    # no procedure index: procedure names are not checked
    d2 = Diagnostics()
    check_names(prof, None, {"ghost"}, d2)
    assert list(d2) == []


def test_empty_profile_defaults() -> None:
    prof = parse_profile("", "p.toml", Diagnostics())
    assert prof == Profile()
