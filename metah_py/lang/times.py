"""Exact time literals: ``3.25 ms`` is held as the integer 3_250_000 (ns).

Shared by the ``.mh`` lowering and every other reader of times (profiles, the CLI).
"""

from __future__ import annotations

import re
from fractions import Fraction

from metah_py import codes

UNIT_NS: dict[str, int] = {"ns": 1, "us": 1_000, "ms": 1_000_000, "s": 1_000_000_000}
UNITS_HINT = "use ns, us, ms, s"
_UNITS_DESC = (("s", 1_000_000_000), ("ms", 1_000_000), ("us", 1_000), ("ns", 1))
_DECIMAL = re.compile(r"-?[0-9]+(?:\.[0-9]+)?\Z")
# Any spelling of a number followed by any word: what the grammar's value token reads.
NUMBER_WORD = re.compile(
    r"\s*([-+]?(?:[0-9]+\.?[0-9]*|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)"
    r"\s*([A-Za-z_\u00b5\u03bc][A-Za-z0-9_]*)?\s*\Z")
# Spellings of the units people try first (and frequencies, which are not times).
_ALIASES = {
    "sec": "s", "secs": "s", "second": "s", "seconds": "s",
    "msec": "ms", "msecs": "ms", "millisecond": "ms", "milliseconds": "ms",
    "usec": "us", "usecs": "us", "microsecond": "us", "microseconds": "us",
    "\u00b5s": "us", "\u03bcs": "us",
    "nsec": "ns", "nsecs": "ns", "nanosecond": "ns", "nanoseconds": "ns",
}
_FREQUENCY = {"hz": 1, "khz": 1_000, "mhz": 1_000_000}
_SECONDS = {"min": 60, "mins": 60, "minute": 60, "minutes": 60,
            "h": 3600, "hr": 3600, "hour": 3600, "hours": 3600}
_MAX_EXPONENT = 30  # `1e999999` is refused before anything computes 10**999999


class TimeError(ValueError):
    """A time literal that is malformed, negative or not a whole number of ns."""

    def __init__(self, message: str, code: codes.Code) -> None:
        super().__init__(message)
        self.code = code


def to_ns(amount: str, unit: str) -> Fraction:
    """Exact value of ``amount unit`` in ns (may be fractional or negative)."""
    return Fraction(amount) * UNIT_NS[unit]


def parse_time(text: str, *, allow_negative: bool = False) -> int:
    """Parse ``"12 ms"`` into integer ns; raise :class:`TimeError` with a diagnostic code."""
    m = NUMBER_WORD.match(text)
    if m is None or m.group(2) is None:
        raise TimeError(
            f"'{text.strip()}' is not a time; write a number and a unit ({UNITS_HINT[4:]})",
            codes.BAD_VALUE,
        )
    problem = spelling_problem(m.group(1), m.group(2))
    if problem:
        raise TimeError(problem, codes.BAD_VALUE)
    return checked_ns(m.group(1), m.group(2), allow_negative=allow_negative)


def checked_ns(amount: str, unit: str, *, allow_negative: bool = False) -> int:
    """Integer ns of ``amount unit`` (a decimal number and a unit of :data:`UNIT_NS`),
    exactly; :class:`TimeError` when negative (unless allowed) or not a whole number of
    ns."""
    whole, _, frac = amount.partition(".")
    size = UNIT_NS[unit]
    digits = len(str(size)) - 1
    if len(frac.rstrip("0")) <= digits and not whole.startswith("-"):
        # fast path, integers only: "3.25" ms -> 3 * 10^6 + 25 * 10^4; "5.0" ns -> 5
        tail = frac.ljust(digits, "0")[:digits]
        return int(whole) * size + (int(tail) if tail else 0)
    value = to_ns(amount, unit)
    if value < 0 and not allow_negative:
        raise TimeError(f"time {amount} {unit} is negative", codes.NEGATIVE_TIME)
    if value.denominator != 1:
        raise TimeError(
            f"time {amount} {unit} is not a whole number of nanoseconds ({value} ns)",
            codes.SUB_NS_TIME,
        )
    return int(value)


def spelling_problem(amount: str, unit: str | None) -> str | None:
    """What is wrong with the spelling of ``amount [unit]`` (a number and an optional word,
    as the grammar reads them), with the spelling to use instead; ``None`` if nothing.

    Numbers are plain decimals (``100``, ``-2``, ``0.25``): no exponent, no ``+``, no
    bare leading or trailing point. Units are ``ns``, ``us``, ``ms``, ``s``."""
    plain = _DECIMAL.match(amount) is not None
    shown = amount if plain else (decimal_text(amount) or "")
    if unit is not None and unit not in UNIT_NS:
        hint = _unit_hint(shown, unit)
        return f"unknown unit '{unit}' ({UNITS_HINT}){': ' + hint if hint else ''}"
    if plain:
        return None
    written = f"{amount} {unit}" if unit else amount
    if not shown:
        return f"'{written}' is not a decimal number; write it in digits, e.g. '250 ms'"
    better = f"{shown} {unit}" if unit else shown
    return f"'{written}' is not written as a decimal number: write '{better}'"



def _unit_hint(amount: str, unit: str) -> str:
    low = unit.lower()
    if low in UNIT_NS:
        return f"units are lower case: write '{amount} {low}'" if amount else ""
    if unit in _ALIASES or low in _ALIASES:
        target = _ALIASES.get(unit) or _ALIASES[low]
        return f"write '{amount} {target}'" if amount else f"write '{target}'"
    if low in _SECONDS:
        return f"write '{decimal_text(str(Fraction(amount) * _SECONDS[low]))} s'" if amount else ""
    if low in _FREQUENCY:
        text = f"{amount} {unit} is a frequency; write its period"
        if amount and Fraction(amount) > 0:
            period = Fraction(10**9, _FREQUENCY[low]) / Fraction(amount)
            if period.denominator == 1:
                return f"{text}, '{format_time(int(period))}'"
        return text
    return ""


def decimal_text(amount: str) -> str | None:
    """The plain decimal spelling of a number written otherwise (``1e2`` -> ``100``,
    ``.5`` -> ``0.5``, ``+3`` -> ``3``), or ``None`` when there is none (a huge exponent)."""
    exponent = amount.lower().partition("e")[2]
    if exponent and abs(int(exponent)) > _MAX_EXPONENT:
        return None
    try:
        value = Fraction(amount)
    except (ValueError, ZeroDivisionError):
        return None
    den, twos, fives = value.denominator, 0, 0
    while den % 2 == 0:
        den, twos = den // 2, twos + 1
    while den % 5 == 0:
        den, fives = den // 5, fives + 1
    if den != 1:
        return None
    k = max(twos, fives)
    scaled = abs(value) * 10**k
    digits = str(scaled.numerator).rjust(k + 1, "0")
    whole, frac = (digits[:-k], digits[-k:].rstrip("0")) if k else (digits, "")
    sign = "-" if value < 0 else ""
    return f"{sign}{whole}.{frac}" if frac else f"{sign}{whole}"


def format_time_or(ns: int | None, none: str = "unbounded") -> str:
    """:func:`format_time`, or ``none`` when there is no value (an unbounded response, a
    bound not computed): the one formatter of optional times in every rendering."""
    return none if ns is None else format_time(ns)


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
