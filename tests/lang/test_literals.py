"""Time and number literals: every spelling in every time position gives the exact value or
one located MH311 that says what to write; none crashes (``period => 5.0 ns`` did)."""

from __future__ import annotations

import os
import re
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.cli import main
from metah_py.commands.common import load_checked
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.lang.times import checked_ns, decimal_text, parse_time, spelling_problem

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))

# One model with a marker in every position that takes a time.
TEMPLATE = """\
type T;
processor cpu is
  scheduling => rate_monotonic;
  context_switch => {context_switch};
  dispatch_overhead => {dispatch_overhead};
end cpu;
process a is
  o : out data T;
attributes
  period => {period};
  deadline => {deadline};
  offset => {offset};
  execution_time => {low} .. {high};
end a;
process b is
  i : in data T;
attributes
  period => one of ({one_of}, 100 ms);
  nodes => (n => {node});
end b;
process c is
attributes
  period => 10 ms .. 20 ms step {step};
  execution_time => 1 ns;
end c;
application app is
  processes a, b, c;
  connections
    a.o -> b.i {{ transfer_time => {transfer_time}; }};
  on cpu;
  flows
    flow f : a.o -> b.i {{ latency => {latency}; }};
end app;
"""
POSITIONS = ("context_switch", "dispatch_overhead", "period", "deadline", "offset", "low",
             "high", "one_of", "node", "step", "transfer_time", "latency")
DEFAULTS = {"context_switch": "0 ns", "dispatch_overhead": "0 ns", "period": "100 ms",
            "deadline": "100 ms", "offset": "0 ms", "low": "1 ms", "high": "2 ms",
            "one_of": "50 ms", "node": "1 ms", "step": "1 ms", "transfer_time": "0 ns",
            "latency": "1 s"}

_DIGITS = st.text("0123456789", min_size=0, max_size=4)
_NUMBER = st.builds(
    lambda sign, whole, dot, frac, exp: f"{sign}{whole}{dot}{frac}{exp}",
    st.sampled_from(["", "-", "+"]), _DIGITS, st.sampled_from(["", "."]), _DIGITS,
    st.sampled_from(["", "e2", "E-3", "e+1", "e999999999", "e"]),
).filter(lambda s: any(ch.isdigit() for ch in s))
_UNIT = st.sampled_from(["ns", "us", "ms", "s", "NS", "Ms", "msec", "sec", "Hz", "kHz",
                         "min", "h", "µs", "furlong", ""])
_SPACE = st.sampled_from(["", " ", "  "])


def _check(text: str) -> list[tuple[int, int, str]]:
    d = Diagnostics()
    load_text(text, "<lit>", d)
    assert all(x.span.line >= 1 and x.span.col >= 1 for x in d.items), d.items
    return [(x.span.line, x.span.col, x.code) for x in d.items]


@settings(max_examples=EXAMPLES, deadline=None)
@given(st.sampled_from(POSITIONS), _NUMBER, _SPACE, _UNIT)
def test_every_time_position_takes_every_spelling(where: str, number: str, space: str,
                                                  unit: str) -> None:
    literal = f"{number}{space}{unit}" if unit else number
    text = TEMPLATE.format(**{**DEFAULTS, where: literal})
    line = next(i for i, ln in enumerate(TEMPLATE.splitlines(), 1) if "{" + where + "}" in ln)
    found = _check(text)  # never raises
    on_line = [c for ln, _, c in found if ln == line]
    plain = re.fullmatch(r"-?[0-9]+(\.[0-9]+)?", number) is not None
    if plain and unit in ("ns", "us", "ms", "s"):
        assert "MH311" not in on_line and "MH101" not in on_line, (literal, found)
    else:
        # no unit, a misspelt number or an unknown unit: one MH311 on its line, or, for a
        # token the value reader cannot take at all ("5e ms"), a syntax error there
        assert on_line.count("MH311") == 1 or on_line == ["MH101"], (literal, found)


@pytest.mark.parametrize(("literal", "col", "ns"), [
    ("5.0 ns", None, 5), ("5.00 ms", None, 5_000_000), ("100ms", None, 100_000_000),
    ("0.000001 ms", None, 1), ("10 msec", 16, None), ("1 sec", 15, None),
    ("100 MS", 17, None), ("10 Hz", 16, None), ("1e2 ms", 13, None), (".1 s", 13, None),
    ("1 ms .. 2 msec", 23, None),
])
def test_period_literal(literal: str, col: int | None, ns: int | None) -> None:
    text = f"process p is\nattributes\n  period => {literal};\n  execution_time => 1 ns;\nend p;\n"
    d = Diagnostics()
    system = load_text(text, "<p>", d)
    if ns is not None:
        assert system is not None and not d.has_errors, d.items
        assert system.processes[0].period_ns == ns
    else:
        assert [(x.span.line, x.span.col, x.code) for x in d.errors] == [(3, col, "MH311")]


def test_messages_say_what_to_write() -> None:
    assert spelling_problem("10", "msec") == \
        "unknown unit 'msec' (use ns, us, ms, s): write '10 ms'"
    assert "write its period, '100 ms'" in (spelling_problem("10", "Hz") or "")
    assert "units are lower case" in (spelling_problem("100", "MS") or "")
    assert spelling_problem("1e2", "ms") == \
        "'1e2 ms' is not written as a decimal number: write '100 ms'"
    assert spelling_problem("3.25", "ms") is None
    assert decimal_text("-.5") == "-0.5" and decimal_text("1e-9") == "0.000000001"
    assert decimal_text("1e999999999") is None  # refused before computing 10**999999999


def test_fast_path_equals_exact_arithmetic() -> None:
    for amount in ("5", "5.0", "5.000", "0.5", "3.25", "12.000001", "0"):
        for unit, size in (("ns", 1), ("us", 1000), ("ms", 10**6), ("s", 10**9)):
            from fractions import Fraction

            exact = Fraction(amount) * size
            if exact.denominator == 1:
                assert checked_ns(amount, unit) == exact
    assert parse_time("5.0 ns") == 5


def test_cli_period_five_point_zero_ns(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                       ) -> None:
    f = tmp_path / "m.mh"
    f.write_text("processor c is end c;\nprocess p is\nattributes\n  period => 5.0 ns;\n"
                 "  execution_time => 1 ns;\nend p;\napplication a is\n  processes p;\n"
                 "  on c;\nend a;\n", encoding="utf-8")
    assert main(["check", str(f)]) == 0
    assert main(["analyze", str(f)]) == 0
    assert "internal error" not in capsys.readouterr().err


def test_reserved_words_come_from_the_grammar() -> None:
    from metah_py.lang.parser import keywords
    from metah_py.translate.emit import KEYWORDS

    grammar = (Path(__file__).resolve().parents[2] / "metamodel" / "metah.tx").read_text()
    assert {"process", "modes", "in", "out", "event", "data", "is", "end"} <= keywords()
    assert all(re.search(rf"'{k}'|[/(|]{k}\b", grammar) for k in keywords())
    assert keywords() <= KEYWORDS  # the translator never emits a keyword as a name
    for k in sorted(keywords()):
        found = load_checked_text(f"type {k};\n")
        assert ("MH207", 1, 6) in found, (k, found)


def load_checked_text(text: str) -> list[tuple[str, int, int]]:
    d = Diagnostics()
    load_text(text, "<k>", d)
    return [(x.code, x.span.line, x.span.col) for x in d.items]


def test_load_checked_is_the_same_front_end(tmp_path: Path) -> None:
    f = tmp_path / "m.mh"
    f.write_text("type in;\n", encoding="utf-8")
    assert [d.code for d in load_checked(str(f)).diagnostics] == ["MH207"]
