"""Synthesis syntax: free periods, quantities with units, constraints, choices.

Parse -> print -> parse gives an equal model; printing is idempotent; random expression
trees survive the round trip (the printer's parentheses are exactly enough); quantities
are exact.
"""

from __future__ import annotations

from fractions import Fraction

from hypothesis import example, given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.lang.printer import format_system
from metah_py.lang.printer_synth import expr as expr_text
from metah_py.lang.quantities import QuantityError, parse_quantity
from metah_py.model import Constraint, PeriodDomain
from metah_py.model.synth import Attr, BinOp, Expr, Name, Neg, Num, Pow
from metah_py.synth.expr import dim_of, evaluate

MODEL = """
type Flag;
processor cpu is
  scheduling => fixed_priority;
end cpu;
process steer is
  go : out data Flag;
attributes
  period => one of (50 ms, 100 ms, 200 ms);
  execution_time => 5 ms;
  priority => free;
end steer;
process sonar is
attributes
  period => 50 ms .. 200 ms step 10 ms;
  execution_time => 5 ms;
  priority => 3;
end sonar;
process near is
  go : out data Flag;
attributes
  period => 10 ms .. 1 s;
  nodes => (a => 1 ms, b => 2 ms);
  priority => 1;
end near;
process listen is
  go : in data Flag;
attributes
  period => 100 ms;
  nodes => (x => 1 ms, y => 2 ms);
  priority => 2;
end listen;
application robot is
  processes sonar, listen;
  choice behaviour is
    option precise is
      processes near;
      quality => 10;
    end precise;
    option cheap is
      processes steer;
      nodes listen.y;
      quality => 2.5;
    end cheap;
  end behaviour;
  connections
    near.go -> listen.go;
    steer.go -> listen.go;
  on cpu;
  harmonic (sonar, listen);
  constant sonar_range => 3 m;
  constant decel => 0.5 m/s^2;
  constant g => 9.81 m/s/s;
  constant f => 10 Hz;
  constant third => 1 m/s / 3;
  parameter speed => 0 m/s .. 2 m/s step 0.1 m/s;
  parameter gain => 0 .. 1;
  constraint stopping: sonar_range >= speed * 2 * listen.period + speed^2 / (2 * decel);
  constraint fresh: -listen.response * f >= -(1 - gain) + 0 * (sonar.deadline - 1 s) / s;
  constraint fast: 1 / listen.period = 10 Hz;
end robot;
"""


def _load(text: str) -> tuple[object, Diagnostics]:
    diags = Diagnostics()
    system = load_text(text, "<model>", diags)
    return system, diags


def test_synthesis_constructs_round_trip() -> None:
    from metah_py.validate import validate

    system, diags = _load(MODEL)
    assert system is not None and not diags.items, diags.items
    assert [d for d in validate(system) if d.severity.value == "error"] == []  # type: ignore[arg-type]
    text = format_system(system)  # type: ignore[arg-type]
    again, d2 = _load(text)
    assert not d2.items and again == system
    assert format_system(again) == text  # type: ignore[arg-type]
    procs = system.process_map()  # type: ignore[attr-defined]
    assert procs["steer"].period_domain == PeriodDomain((50_000_000, 100_000_000, 200_000_000))
    assert procs["steer"].period_ns is None and procs["steer"].priority_free
    assert procs["sonar"].period_domain.enumerate()[:3] == (50_000_000, 60_000_000, 70_000_000)
    assert procs["near"].period_domain.size() == 990_000_001
    app = system.applications[0]  # type: ignore[attr-defined]
    assert app.members == ("sonar", "listen", "near", "steer")
    assert [o.quality for o in app.choices[0].options] == [Fraction(10), Fraction(5, 2)]
    assert app.constraints[2].op == "=="
    consts = {c.name: c.value for c in app.constants}
    assert consts["decel"] == Num(Fraction(1, 2), (1, -2), "0.5 m/s^2")
    assert consts["g"].value == Fraction(981, 100) and consts["g"].dim == (1, -2)
    assert consts["f"].dim == (0, -1)


def test_quantities_are_exact_and_units_known() -> None:
    assert parse_quantity("3.25 ms") == (Fraction(13, 4000), (0, 1))
    assert parse_quantity("36 km/h") == (Fraction(10), (1, -1))
    assert parse_quantity("1 m*s^-2") == (Fraction(1), (1, -2))
    for bad in ("3 meters", "1 m/sec", "2 MS"):
        try:
            parse_quantity(bad)
        except QuantityError as exc:
            assert str(exc.code) == "MH601"
        else:
            raise AssertionError(bad)


def test_stopping_constraint_means_the_papers_formula() -> None:
    system, _ = _load(MODEL)
    app = system.applications[0]  # type: ignore[attr-defined]
    c: Constraint = app.constraints[0]
    values = {"sonar_range": Fraction(3), "decel": Fraction(1, 2), "speed": Fraction(1)}
    # d >= v*2p + v^2/(2a) at p = 100 ms: 0.2 + 1 = 1.2 m
    right = evaluate(c.right, values, lambda p, a: Fraction(1, 10))
    assert right == Fraction(6, 5)
    assert dim_of(c.right, {"decel": (1, -2), "speed": (1, -1), "sonar_range": (1, 0)}) == (1, 0)


# --- random expressions survive printing ----------------------------------------------

_leaf = st.one_of(
    st.sampled_from([Num(Fraction(2), (0, 0), "2"), Num(Fraction(3), (1, 0), "3 m"),
                     Num(Fraction(1, 2), (1, -1), "0.5 m/s"), Num(Fraction(1), (0, 1), "1 s")]),
    st.sampled_from([Name("speed"), Name("s"), Name("decel")]),
    st.sampled_from([Attr("steer", "period"), Attr("sonar", "response")]),
)


def _extend(children: st.SearchStrategy[Expr]) -> st.SearchStrategy[Expr]:
    return st.one_of(
        st.builds(BinOp, st.sampled_from("+-*/"), children, children),
        st.builds(Neg, children),
        st.builds(Pow, children, st.integers(-3, 3)),
    )


@settings(max_examples=150, deadline=None)
@given(st.recursive(_leaf, _extend, max_leaves=8))
# found by random seeds: a unit at the end of a negation or product swallowed '* s'
@example(BinOp("*", Neg(Num(Fraction(3), (1, 0), "3 m")), Name("s")))
@example(BinOp("/", BinOp("*", Name("speed"), Num(Fraction(3), (1, 0), "3 m")), Name("s")))
def test_expression_printing_round_trips(e: Expr) -> None:
    text = f"""
processor cpu is
  scheduling => edf;
end cpu;
process steer is
attributes
  period => 10 ms;
  execution_time => 1 ms;
end steer;
process sonar is
attributes
  period => 10 ms;
  execution_time => 1 ms;
end sonar;
application a is
  processes steer, sonar;
  on cpu;
  constant decel => 1 m/s^2;
  parameter speed => 0 m/s .. 1 m/s;
  constraint c: {expr_text(e)} == 0;
end a;
"""
    system, diags = _load(text)
    assert system is not None, (expr_text(e), diags.items)
    got = system.applications[0].constraints[0].left  # type: ignore[attr-defined]
    assert got == e, (expr_text(e), got)
