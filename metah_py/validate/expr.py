"""Meaning of constraint expressions: dimensions and exact values.

Values are exact :class:`~fractions.Fraction` s in SI base units (metre, second); a
process attribute (``steer.period``) is a time in seconds. A name is a constant, a
parameter, or a bare unit (``s`` is one second). Division by zero and an unbounded
response time make a value undefined (``None``), and a constraint with an undefined side
does not hold.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from fractions import Fraction

from metah_py import codes
from metah_py.diagnostics import Span
from metah_py.lang.quantities import UNITS, describe_dim, dim_div, dim_mul, dim_pow
from metah_py.model.synth import (
    DIMENSIONLESS,
    TIME,
    Attr,
    Dim,
    Expr,
    Name,
    Neg,
    Num,
    Pow,
    walk,
)

__all__ = ["DimensionError", "attrs_used", "compare", "dim_of", "evaluate", "names_used"]

NS_PER_S = 10**9


class DimensionError(ValueError):
    """A located dimension (or name) problem in an expression."""

    def __init__(self, span: Span, code: codes.Code, message: str) -> None:
        super().__init__(message)
        self.span = span
        self.code = code


def dim_of(e: Expr, dims: Mapping[str, Dim]) -> Dim:
    """Dimension of ``e``; ``dims`` gives those of constants and parameters.

    :class:`DimensionError` for unknown names and for sums or comparisons of different
    dimensions."""
    if isinstance(e, Num):
        return e.dim
    if isinstance(e, Name):
        if e.name in dims:
            return dims[e.name]
        if e.name in UNITS:
            return UNITS[e.name][1]
        raise DimensionError(e.span, codes.UNKNOWN_QUANTITY,
                             f"unknown constant or parameter '{e.name}'")
    if isinstance(e, Attr):
        return TIME
    if isinstance(e, Neg):
        return dim_of(e.operand, dims)
    if isinstance(e, Pow):
        return dim_pow(dim_of(e.base, dims), e.exponent)
    left, right = dim_of(e.left, dims), dim_of(e.right, dims)
    if e.op == "*":
        return dim_mul(left, right)
    if e.op == "/":
        return dim_div(left, right)
    if left != right:
        verb = "add" if e.op == "+" else "subtract"
        raise DimensionError(e.span, codes.DIMENSION,
                             f"cannot {verb} {describe_dim(right)} "
                             f"{'to' if e.op == '+' else 'from'} {describe_dim(left)}")
    return left


def evaluate(e: Expr, values: Mapping[str, Fraction],
             attr: Callable[[str, str], Fraction | None]) -> Fraction | None:
    """Exact value of ``e`` (SI units); ``None`` when undefined (division by zero, an
    unbounded response time)."""
    if isinstance(e, Num):
        return e.value
    if isinstance(e, Name):
        if e.name in values:
            return values[e.name]
        return UNITS[e.name][0]
    if isinstance(e, Attr):
        return attr(e.process, e.attr)
    if isinstance(e, Neg):
        v = evaluate(e.operand, values, attr)
        return None if v is None else -v
    if isinstance(e, Pow):
        b = evaluate(e.base, values, attr)
        if b is None or (b == 0 and e.exponent < 0):
            return None
        return b**e.exponent
    a = evaluate(e.left, values, attr)
    b = evaluate(e.right, values, attr)
    if a is None or b is None:
        return None
    if e.op == "+":
        return a + b
    if e.op == "-":
        return a - b
    if e.op == "*":
        return a * b
    if b == 0:
        return None
    return a / b


def compare(op: str, a: Fraction | None, b: Fraction | None) -> bool:
    """``a op b``; false when a side is undefined."""
    if a is None or b is None:
        return False
    if op == ">=":
        return a >= b
    if op == "<=":
        return a <= b
    if op == ">":
        return a > b
    if op == "<":
        return a < b
    return a == b


def names_used(e: Expr) -> set[str]:
    return {x.name for x in walk(e) if isinstance(x, Name)}


def attrs_used(e: Expr) -> set[tuple[str, str]]:
    return {(x.process, x.attr) for x in walk(e) if isinstance(x, Attr)}


def is_dimensionless(d: Dim) -> bool:
    return d == DIMENSIONLESS
