"""Model classes of the synthesis constructs (``docs/language.md``, ``docs/synthesis.md``).

* :class:`PeriodDomain`: a free period, ``one of (50 ms, 100 ms)`` or
  ``50 ms .. 200 ms [step 10 ms]``;
* expressions over physical quantities (:class:`Num`, :class:`Name`, :class:`Attr`,
  :class:`Neg`, :class:`BinOp`, :class:`Pow`): exact rationals in SI base units with a
  dimension (powers of metre and second);
* application items: :class:`Constant`, :class:`Parameter`, :class:`Constraint`,
  :class:`Harmonic`, :class:`Choice` (with its :class:`Option` s).

Spans are excluded from equality (as everywhere in the model), so a printed and re-parsed
model compares equal.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from fractions import Fraction

from metah_py.diagnostics import NO_SPAN, Span

Dim = tuple[int, int]
"""Exponents of (metre, second): ``(1, -1)`` is a speed, ``(0, 1)`` a time."""
DIMENSIONLESS: Dim = (0, 0)
TIME: Dim = (0, 1)


@dataclass(frozen=True, slots=True)
class PeriodDomain:
    """The values a free period may take (integer ns).

    ``values`` for ``one of (...)`` (as written, no duplicates); otherwise the range
    ``low .. high`` with an optional ``step`` (values ``low + k * step <= high``).
    """

    values: tuple[int, ...] = ()
    low: int | None = None
    high: int | None = None
    step: int | None = None
    span: Span = field(default=NO_SPAN, compare=False)

    @property
    def is_set(self) -> bool:
        return bool(self.values)

    @property
    def finite(self) -> bool:
        """A choice set or a stepped range (a plain range is every ns in between)."""
        return self.is_set or self.step is not None

    @property
    def minimum(self) -> int:
        return min(self.values) if self.values else int(self.low or 0)

    @property
    def maximum(self) -> int:
        return max(self.values) if self.values else int(self.high or 0)

    def enumerate(self) -> tuple[int, ...]:
        """Every value, increasing (only for finite domains)."""
        if self.values:
            return tuple(sorted(self.values))
        assert self.low is not None and self.high is not None and self.step is not None
        return tuple(range(self.low, self.high + 1, self.step))

    def size(self) -> int:
        """Number of values (ns resolution for a plain range)."""
        if self.values:
            return len(self.values)
        assert self.low is not None and self.high is not None
        if self.step is None:
            return self.high - self.low + 1
        return (self.high - self.low) // self.step + 1

    def contains(self, value: int) -> bool:
        if self.values:
            return value in self.values
        assert self.low is not None and self.high is not None
        if not self.low <= value <= self.high:
            return False
        return self.step is None or (value - self.low) % self.step == 0


# --- expressions ------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Num:
    """A number with its unit: ``value`` in SI base units (m, s), exact; ``text`` as
    written (``"3 m"``, ``"2"``, ``"0.5 m/s^2"``), which the printer reproduces."""

    value: Fraction
    dim: Dim
    text: str
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Name:
    """A constant, a parameter or a bare unit (``s`` means one second)."""

    name: str
    span: Span = field(default=NO_SPAN, compare=False)


ATTRIBUTES = ("period", "deadline", "response")
"""Process attributes an expression may use (``steer.period``)."""


@dataclass(frozen=True, slots=True)
class Attr:
    """``process.period``, ``process.deadline`` or ``process.response`` (a time)."""

    process: str
    attr: str
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Neg:
    operand: Expr
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class BinOp:
    """``left op right`` with ``op`` in ``+ - * /``."""

    op: str
    left: Expr
    right: Expr
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Pow:
    """``base ^ exponent`` with a whole (possibly negative) exponent."""

    base: Expr
    exponent: int
    span: Span = field(default=NO_SPAN, compare=False)


Expr = Num | Name | Attr | Neg | BinOp | Pow

COMPARISONS = (">=", "<=", "==", ">", "<")
"""Relations of a constraint (``=`` is read as ``==``)."""


def walk(e: Expr) -> list[Expr]:
    """``e`` and all its sub-expressions, pre-order."""
    out: list[Expr] = [e]
    if isinstance(e, Neg):
        out += walk(e.operand)
    elif isinstance(e, BinOp):
        out += walk(e.left) + walk(e.right)
    elif isinstance(e, Pow):
        out += walk(e.base)
    return out


# --- application items ------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Constant:
    """``constant NAME => EXPR;`` (an expression of numbers and other constants)."""

    name: str
    value: Expr
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Parameter:
    """``parameter NAME => LOW .. HIGH [step STEP];``: a free, bounded quantity."""

    name: str
    low: Expr
    high: Expr
    step: Expr | None = None
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Constraint:
    """``constraint NAME: LEFT op RIGHT;``."""

    name: str
    left: Expr
    op: str
    right: Expr
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Harmonic:
    """``harmonic;`` (every process of the application) or ``harmonic (a, b);``: every
    two of these periods divide one another."""

    processes: tuple[str, ...] | None = None
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Option:
    """One implementation of a :class:`Choice`: the processes it adds to the application
    and the nodes it activates, with its quality (larger is better)."""

    name: str
    processes: tuple[str, ...] = ()
    nodes: tuple[tuple[str, str], ...] = ()
    quality: Fraction = Fraction(0)
    quality_text: str = "0"
    span: Span = field(default=NO_SPAN, compare=False)
    ref_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True, slots=True)
class Choice:
    """``choice NAME is option ... end NAME;``: exactly one option is chosen."""

    name: str
    options: tuple[Option, ...]
    span: Span = field(default=NO_SPAN, compare=False)


__all__ = [
    "ATTRIBUTES",
    "COMPARISONS",
    "DIMENSIONLESS",
    "TIME",
    "Attr",
    "BinOp",
    "Choice",
    "Constant",
    "Constraint",
    "Dim",
    "Expr",
    "Harmonic",
    "Name",
    "Neg",
    "Num",
    "Option",
    "Parameter",
    "PeriodDomain",
    "Pow",
    "walk",
]
