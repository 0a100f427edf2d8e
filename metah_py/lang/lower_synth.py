"""Lowering of the synthesis constructs (free periods, quantities, constraints, choices).

Called from :mod:`metah_py.lang.lower`; checks what can be judged locally (units, value
kinds, ranges, ``end NAME``). Names, dimensions and structure are checked by
:mod:`metah_py.validate.synth`, which sees the whole model.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import TYPE_CHECKING, Any

from metah_py import codes
from metah_py.diagnostics import Span
from metah_py.lang.quantities import QuantityError, parse_quantity
from metah_py.lang.textx_boundary import RuleTable
from metah_py.model.synth import (
    Attr,
    BinOp,
    Choice,
    Constant,
    Constraint,
    Expr,
    Harmonic,
    Name,
    Neg,
    Num,
    Option,
    Parameter,
    PeriodDomain,
    Pow,
)

if TYPE_CHECKING:
    from metah_py.lang.lower import _Lowerer, _Prop

_SPACES = re.compile(r"\s+")


@dataclass
class AppSynth:
    """The synthesis items of one application, in declaration order."""

    harmonic: list[Harmonic] = field(default_factory=list)
    constants: list[Constant] = field(default_factory=list)
    parameters: list[Parameter] = field(default_factory=list)
    constraints: list[Constraint] = field(default_factory=list)
    choices: list[Choice] = field(default_factory=list)

    def fields(self) -> dict[str, Any]:
        return {
            "harmonic": tuple(self.harmonic),
            "constants": tuple(self.constants),
            "parameters": tuple(self.parameters),
            "constraints": tuple(self.constraints),
            "choices": tuple(self.choices),
        }


def period(lw: _Lowerer, prop: _Prop | None) -> tuple[int | None, PeriodDomain | None]:
    """``(period_ns, None)`` for a fixed period, ``(None, domain)`` for a free one."""
    if prop is None:
        return None, None
    v = prop.value
    if v.kind == "OneOf":
        values: list[int] = []
        ok = True
        for _, item, _ in v.items:
            t = lw.time_value(item, prop, "a time such as '50 ms'")
            if t is None:
                ok = False
            elif t in values:
                lw.diags.error(v.span, codes.BAD_PERIOD_DOMAIN,
                               f"'period': the value {item.amount} {item.unit} is listed twice")
                ok = False
            elif t <= 0:
                lw.diags.error(v.span, codes.NON_POSITIVE_PERIOD,
                               "'period': every value must be positive")
                ok = False
            else:
                values.append(t)
        if prop.step is not None:
            lw.diags.error(prop.span, codes.BAD_PERIOD_DOMAIN,
                           "'step' applies to a range 'low .. high', not to 'one of'")
            ok = False
        return None, PeriodDomain(tuple(values), span=prop.span) if ok and values else None
    if v.kind == "RangeValue":
        assert v.low is not None and v.high is not None
        low = lw.time_value(v.low, prop)
        high = lw.time_value(v.high, prop)
        step = lw.time_value(prop.step, prop) if prop.step is not None else None
        if low is None or high is None or (prop.step is not None and step is None):
            return None, None
        if low <= 0:
            lw.diags.error(v.span, codes.NON_POSITIVE_PERIOD,
                           "'period': the range must start above 0")
            return None, None
        if low > high:
            lw.diags.error(v.span, codes.BAD_PERIOD_DOMAIN,
                           f"'period': the range starts at {v.low.amount} {v.low.unit}, "
                           f"after its end {v.high.amount} {v.high.unit}")
            return None, None
        if step is not None and step <= 0:
            lw.diags.error(prop.span, codes.BAD_PERIOD_DOMAIN,
                           "'period': the step must be positive")
            return None, None
        return None, PeriodDomain(low=low, high=high, step=step, span=prop.span)
    if prop.step is not None:
        lw.diags.error(prop.span, codes.BAD_PERIOD_DOMAIN,
                       "'step' applies to a range 'low .. high'")
    return lw.time_value(v, prop), None


def priority_is_free(prop: _Prop | None) -> bool:
    return prop is not None and prop.value.kind == "NameValue" and prop.value.value == "free"


# --- expressions --------------------------------------------------------------------------


def expr(lw: _Lowerer, tx: Any) -> Expr | None:
    """The model expression of a textX ``Expr`` (``None`` after a reported error)."""
    kind = type(tx).__name__
    if kind == "Expr":
        return _chain(lw, tx.first, tx.rest or (), "term")
    if kind == "Term":
        return _chain(lw, tx.first, tx.rest or (), "factor")
    if kind == "Factor":
        base = expr(lw, tx.base)
        if base is None:
            return None
        out: Expr = base
        if tx.exp is not None:
            n = int(tx.exp)
            out = Pow(base, -n if tx.expneg else n, lw.span(tx))
        if tx.neg:
            out = Neg(out, lw.span(tx))
        return out
    return _PRIMARIES[tx](lw, tx)


def _quantity(lw: _Lowerer, tx: Any) -> Expr | None:
    text = _SPACES.sub(" ", tx.text.strip())
    text = re.sub(r"\s*([*/])\s*", r"\1", text)
    try:
        value, dim = parse_quantity(text)
    except QuantityError as exc:
        lw.diags.error(lw.span(tx), exc.code, str(exc))
        return None
    return Num(value, dim, text, lw.span(tx))


def _attr_ref(lw: _Lowerer, tx: Any) -> Expr:
    proc, attr = (s.strip() for s in tx.ref.split(".", 1))
    return Attr(proc, attr, lw.span(tx))


_PRIMARIES: RuleTable[Callable[[_Lowerer, Any], Expr | None]] = RuleTable(
    "metah.tx", "Primary", {
        "Group": lambda lw, tx: expr(lw, tx.expr),
        "Quantity": _quantity,
        "AttrRef": _attr_ref,
        "VarRef": lambda lw, tx: Name(tx.name, lw.span(tx)),
    })


def _chain(lw: _Lowerer, first: Any, tails: Any, attr: str) -> Expr | None:
    """Left-associative chain ``first op x op y ...``; each operation is located at its
    operator."""
    out = expr(lw, first)
    ok = out is not None
    for tail in tails:
        nxt = expr(lw, getattr(tail, attr))
        if out is None or nxt is None:
            ok = False
            continue
        out = BinOp(tail.op, out, nxt, lw.span(tail))
    return out if ok else None


# --- application items --------------------------------------------------------------------


def app_item(lw: _Lowerer, item: Any, acc: AppSynth) -> None:
    _SYNTH_ITEMS[item](lw, item, acc, lw.span(item))


def _harmonic(lw: _Lowerer, item: Any, acc: AppSynth, span: Span) -> None:
    names = tuple(r.name for r in item.names) if item.names else None
    acc.harmonic.append(Harmonic(names, span))


def _constant(lw: _Lowerer, item: Any, acc: AppSynth, span: Span) -> None:
    lw.reserved(item, "constant")
    e = expr(lw, item.value)
    if e is not None:
        acc.constants.append(Constant(item.name, e, span))


def _parameter(lw: _Lowerer, item: Any, acc: AppSynth, span: Span) -> None:
    lw.reserved(item, "parameter")
    low, high = expr(lw, item.low), expr(lw, item.high)
    step = expr(lw, item.step) if item.step is not None else None
    if low is not None and high is not None and (item.step is None or step is not None):
        acc.parameters.append(Parameter(item.name, low, high, step, span))


def _constraint(lw: _Lowerer, item: Any, acc: AppSynth, span: Span) -> None:
    lw.reserved(item, "constraint")
    left, right = expr(lw, item.left), expr(lw, item.right)
    if left is not None and right is not None:
        op = "==" if item.op == "=" else item.op
        acc.constraints.append(Constraint(item.name, left, op, right, span))


def _choice(lw: _Lowerer, item: Any, acc: AppSynth, span: Span) -> None:
    lw.check_end(item, "choice")
    acc.choices.append(Choice(item.name, tuple(_option(lw, o) for o in item.options), span))


_SYNTH_ITEMS: RuleTable[Callable[[_Lowerer, Any, AppSynth, Span], None]] = RuleTable(
    "metah.tx", "SynthItem", {
        "HarmonicClause": _harmonic,
        "ConstantDecl": _constant,
        "ParameterDecl": _parameter,
        "ConstraintDecl": _constraint,
        "ChoiceDecl": _choice,
    })
SYNTH_ITEMS = frozenset(_SYNTH_ITEMS.handlers)
"""The application items this module lowers."""


def _option(lw: _Lowerer, o: Any) -> Option:
    lw.check_end(o, "option")
    processes: list[str] = []
    nodes: list[tuple[str, str]] = []
    refs: dict[str, Span] = {}
    props = []
    for it in o.items:
        kind = type(it).__name__
        if kind == "OptionProcesses":
            for r in it.names:
                processes.append(r.name)
                refs.setdefault(r.name, lw.span(r))
        elif kind == "OptionNodes":
            for r in it.nodes:
                pname, nname = (s.strip() for s in r.split(".", 1))
                nodes.append((pname, nname))
                refs.setdefault(f"{pname}.{nname}", lw.span(it))
        else:
            props.append(it)
    p = lw.props(props, {"quality"}, "an option")
    quality, text = Fraction(0), "0"
    q = p.get("quality")
    if q is not None:
        if q.value.kind != "NumberValue":
            lw.kind_error(q, "a number such as '10'")
        else:
            quality, text = Fraction(q.value.amount), q.value.amount
    return Option(o.name, tuple(processes), tuple(nodes), quality, text, lw.span(o), refs)
