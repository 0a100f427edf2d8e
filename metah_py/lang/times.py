"""Exact time literals: ``3.25 ms`` is held as the integer 3_250_000 (ns).

Shared by the ``.mh`` lowering and every other reader of times (profiles, the CLI).
"""

from __future__ import annotations

import re
from fractions import Fraction

from metah_py import codes

UNIT_NS: dict[str, int] = {"ns": 1, "us": 1_000, "ms": 1_000_000, "s": 1_000_000_000}
_UNITS_DESC = (("s", 1_000_000_000), ("ms", 1_000_000), ("us", 1_000), ("ns", 1))
_TIME_RE = re.compile(r"\s*(-?[0-9]+(?:\.[0-9]+)?)\s*(ns|us|ms|s)\s*\Z")


class TimeError(ValueError):
    """A time literal that is malformed, negative or not a whole number of ns."""

    def __init__(self, message: str, code: str) -> None:
        super().__init__(message)
        self.code = code


def to_ns(amount: str, unit: str) -> Fraction:
    """Exact value of ``amount unit`` in ns (may be fractional or negative)."""
    return Fraction(amount) * UNIT_NS[unit]


def parse_time(text: str, *, allow_negative: bool = False) -> int:
    """Parse ``"12 ms"`` into integer ns; raise :class:`TimeError` with a diagnostic code."""
    m = _TIME_RE.match(text)
    if m is None:
        raise TimeError(
            f"'{text.strip()}' is not a time; write a number and a unit (ns, us, ms, s)",
            codes.BAD_VALUE.code,
        )
    return checked_ns(m.group(1), m.group(2), allow_negative=allow_negative)


def checked_ns(amount: str, unit: str, *, allow_negative: bool = False) -> int:
    """Integer ns of ``amount unit``, exactly; :class:`TimeError` when negative (unless
    allowed) or not a whole number of ns."""
    whole, _, frac = amount.partition(".")
    size = UNIT_NS[unit]
    digits = len(str(size)) - 1
    if len(frac.rstrip("0")) <= digits and not whole.startswith("-"):
        # fast path, integers only: "3.25" ms -> 3 * 10^6 + 25 * 10^4
        return int(whole) * size + (int(frac.ljust(digits, "0")[:digits]) if frac else 0)
    value = to_ns(amount, unit)
    if value < 0 and not allow_negative:
        raise TimeError(f"time {amount} {unit} is negative", codes.NEGATIVE_TIME.code)
    if value.denominator != 1:
        raise TimeError(
            f"time {amount} {unit} is not a whole number of nanoseconds ({value} ns)",
            codes.SUB_NS_TIME.code,
        )
    return int(value)


def format_time(ns: int) -> str:
    """Canonical text of a time: the largest unit not above the value, exact decimals."""
    if ns == 0:
        return "0 ns"
    sign = "-" if ns < 0 else ""
    mag = abs(ns)
    for unit, size in _UNITS_DESC:
        if mag >= size:
            whole, rest = divmod(mag, size)
            if rest == 0:
                return f"{sign}{whole} {unit}"
            digits = len(str(size)) - 1
            frac = str(rest).rjust(digits, "0").rstrip("0")
            return f"{sign}{whole}.{frac} {unit}"
    raise AssertionError("unreachable")
