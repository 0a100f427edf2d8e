"""Printing of the synthesis constructs (used by :mod:`metah_py.lang.printer`).

Expressions are printed with the fewest parentheses that give back the same tree when
parsed (left-associative ``+ - * /``, unary minus below ``^``), and a number keeps the
text it was written with. An operand whose text ends with a number's unit is
parenthesised where the next token would otherwise continue that unit (``(2 m) * s`` is
not ``2 m*s``, ``(-3 m) * s`` not ``-(3 m*s)``, ``(x * 2 m) / s`` not ``x * (2 m/s)``).
"""

from __future__ import annotations

import re

from metah_py.lang.quantities import UNITS
from metah_py.lang.times import format_time
from metah_py.model.synth import (
    Attr,
    BinOp,
    Constant,
    Constraint,
    Expr,
    Harmonic,
    Name,
    Neg,
    Num,
    Parameter,
    PeriodDomain,
    Pow,
)

_PREC = {"+": 1, "-": 1, "*": 2, "/": 2}
_UNIT_START = re.compile(r"(?:" + "|".join(sorted(UNITS, key=len, reverse=True)) + r")\b")


def _prec(e: Expr) -> int:
    if isinstance(e, BinOp):
        return _PREC[e.op]
    if isinstance(e, Neg):
        return 3
    if isinstance(e, Pow):
        return 4
    return 5


def _has_unit(e: Expr) -> bool:
    return isinstance(e, Num) and not re.fullmatch(r"[0-9.]+", e.text)


def _ends_with_unit(e: Expr) -> bool:
    """Does the printed text of ``e`` end with a number's unit (so that a following
    ``* s`` would continue that unit)? The rightmost leaf decides, unless parentheses
    close the text first."""
    if isinstance(e, Num):
        return _has_unit(e)
    if isinstance(e, Neg):
        return _prec(e.operand) >= 4 and _ends_with_unit(e.operand)
    if isinstance(e, BinOp):
        return _prec(e.right) > _PREC[e.op] and _ends_with_unit(e.right)
    return False


def expr(e: Expr) -> str:
    """The canonical text of an expression."""
    if isinstance(e, Num):
        return e.text
    if isinstance(e, Name):
        return e.name
    if isinstance(e, Attr):
        return f"{e.process}.{e.attr}"
    if isinstance(e, Neg):
        inner = expr(e.operand)
        return f"-{inner}" if _prec(e.operand) >= 4 else f"-({inner})"
    if isinstance(e, Pow):
        base = expr(e.base)
        if _prec(e.base) < 5 or _has_unit(e.base):
            base = f"({base})"
        return f"{base}^{e.exponent}"
    left, right = expr(e.left), expr(e.right)
    p = _PREC[e.op]
    if _prec(e.left) < p:
        left = f"({left})"
    if _prec(e.right) <= p:
        right = f"({right})"
    if (e.op in "*/" and _prec(e.left) >= p and _ends_with_unit(e.left)
            and _UNIT_START.match(right)):
        left = f"({left})"  # '-3 m * s' would read as -(3 m*s)
    return f"{left} {e.op} {right}"


def period_domain(d: PeriodDomain) -> str:
    if d.values:
        return f"one of ({', '.join(format_time(v) for v in d.values)})"
    assert d.low is not None and d.high is not None
    text = f"{format_time(d.low)} .. {format_time(d.high)}"
    return text if d.step is None else f"{text} step {format_time(d.step)}"


def constant(c: Constant) -> str:
    return f"constant {c.name} => {expr(c.value)};"


def parameter(p: Parameter) -> str:
    step = f" step {expr(p.step)}" if p.step is not None else ""
    return f"parameter {p.name} => {expr(p.low)} .. {expr(p.high)}{step};"


def constraint(c: Constraint) -> str:
    return f"constraint {c.name}: {expr(c.left)} {c.op} {expr(c.right)};"


def harmonic(h: Harmonic) -> str:
    return "harmonic;" if h.processes is None else f"harmonic ({', '.join(h.processes)});"
