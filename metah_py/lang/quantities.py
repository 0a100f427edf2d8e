"""Physical quantities: units, dimensions and exact values (``3 m``, ``2 m/s``, ``10 Hz``).

A quantity is held as an exact :class:`~fractions.Fraction` in SI base units (metre,
second) and a dimension: the exponents of metre and second (:data:`~metah_py.model.synth.Dim`).
Units multiply (``*``), divide (``/``) and take whole powers (``s^2``); every unit name is
listed in :data:`UNITS`, so ``10 msec`` is reported as an unknown unit, never guessed.
"""

from __future__ import annotations

import re
from fractions import Fraction

from metah_py import codes
from metah_py.model.synth import DIMENSIONLESS, Dim

UNITS: dict[str, tuple[Fraction, Dim]] = {
    "m": (Fraction(1), (1, 0)),
    "km": (Fraction(1000), (1, 0)),
    "cm": (Fraction(1, 100), (1, 0)),
    "mm": (Fraction(1, 1000), (1, 0)),
    "s": (Fraction(1), (0, 1)),
    "ms": (Fraction(1, 10**3), (0, 1)),
    "us": (Fraction(1, 10**6), (0, 1)),
    "ns": (Fraction(1, 10**9), (0, 1)),
    "min": (Fraction(60), (0, 1)),
    "h": (Fraction(3600), (0, 1)),
    "Hz": (Fraction(1), (0, -1)),
    "kHz": (Fraction(1000), (0, -1)),
    "MHz": (Fraction(10**6), (0, -1)),
}
"""Unit name -> (size in SI base units, dimension)."""

_NUMBER = re.compile(r"\s*([0-9]+(?:\.[0-9]+)?)")
_UNIT_PART = re.compile(r"\s*([*/])?\s*([A-Za-z_][A-Za-z0-9_]*)(?:\^(-?[0-9]+))?")

_DIM_NAMES = {
    (0, 0): "a number without unit",
    (1, 0): "a length",
    (0, 1): "a time",
    (0, -1): "a frequency",
    (1, -1): "a speed",
    (1, -2): "an acceleration",
    (2, 0): "an area",
    (2, -2): "a squared speed",
    (0, 2): "a squared time",
}


class QuantityError(ValueError):
    """A quantity literal that cannot be read (unknown unit); carries its code."""

    def __init__(self, message: str, code: codes.Code) -> None:
        super().__init__(message)
        self.code = code


def dim_mul(a: Dim, b: Dim) -> Dim:
    return (a[0] + b[0], a[1] + b[1])


def dim_div(a: Dim, b: Dim) -> Dim:
    return (a[0] - b[0], a[1] - b[1])


def dim_pow(a: Dim, n: int) -> Dim:
    return (a[0] * n, a[1] * n)


def dim_unit(d: Dim) -> str:
    """The dimension written with base units: ``m/s^2``, ``s``, ``1/s``, ``1``."""
    if d == DIMENSIONLESS:
        return "1"
    num_txt = "*".join(f"{u}^{e}" if e > 1 else u
                       for u, e in (("m", d[0]), ("s", d[1])) if e > 0) or "1"
    den = [(u, -e) for u, e in (("m", d[0]), ("s", d[1])) if e < 0]
    if not den:
        return num_txt
    den_txt = "/".join(f"{u}^{e}" if e > 1 else u for u, e in den)
    return f"{num_txt}/{den_txt}"


def describe_dim(d: Dim) -> str:
    """``a speed (m/s)``, ``a time (s)``..."""
    name = _DIM_NAMES.get(d)
    unit = dim_unit(d)
    if name is None:
        return f"a quantity in {unit}"
    return name if d == DIMENSIONLESS else f"{name} ({unit})"


def parse_unit(text: str) -> tuple[Fraction, Dim]:
    """Size and dimension of a unit expression such as ``m/s^2`` or ``m*s^-1``.

    :class:`QuantityError` (MH601) for an unknown unit name."""
    size = Fraction(1)
    dim = DIMENSIONLESS
    pos = 0
    text = text.strip()
    first = True
    while pos < len(text):
        m = _UNIT_PART.match(text, pos)
        if m is None or (first and m.group(1)) or (not first and not m.group(1)):
            raise QuantityError(f"cannot read the unit '{text}'", codes.UNKNOWN_UNIT)
        op, name, exp = m.group(1), m.group(2), int(m.group(3) or 1)
        if name not in UNITS:
            raise QuantityError(
                f"unknown unit '{name}' (units: {', '.join(UNITS)}; to multiply by a "
                f"name write '*')", codes.UNKNOWN_UNIT)
        usize, udim = UNITS[name]
        usize, udim = usize**exp, dim_pow(udim, exp)
        if op == "/":
            size, dim = size / usize, dim_div(dim, udim)
        else:
            size, dim = size * usize, dim_mul(dim, udim)
        pos = m.end()
        first = False
    return size, dim


def parse_quantity(text: str) -> tuple[Fraction, Dim]:
    """Exact SI value and dimension of ``3.25 m/s``; :class:`QuantityError` if the unit
    is unknown."""
    m = _NUMBER.match(text)
    if m is None:
        raise QuantityError(f"'{text}' is not a number", codes.BAD_VALUE)
    amount = Fraction(m.group(1))
    rest = text[m.end():]
    if not rest.strip():
        return amount, DIMENSIONLESS
    size, dim = parse_unit(rest)
    return amount * size, dim


def format_quantity(value: Fraction, unit: str) -> str | None:
    """``value`` (SI) written in ``unit`` as an exact decimal (``"1.25 m/s"``), or
    ``None`` when it is not a terminating decimal in that unit."""
    size = parse_unit(unit)[0] if unit else Fraction(1)
    amount = value / size
    text = exact_decimal(amount)
    if text is None:
        return None
    return f"{text} {unit}" if unit else text


def exact_decimal(x: Fraction) -> str | None:
    """``x`` as a terminating decimal (``"-0.125"``), or ``None`` if it has none."""
    den = x.denominator
    twos = fives = 0
    while den % 2 == 0:
        den //= 2
        twos += 1
    while den % 5 == 0:
        den //= 5
        fives += 1
    if den != 1:
        return None
    digits = max(twos, fives)
    scaled = abs(x.numerator) * 10**digits // x.denominator
    sign = "-" if x < 0 else ""
    if digits == 0:
        return f"{sign}{scaled}"
    whole, frac = divmod(scaled, 10**digits)
    return f"{sign}{whole}.{str(frac).rjust(digits, '0').rstrip('0')}"


def unit_of(text: str) -> str:
    """The unit part of a quantity literal (``"2 m/s"`` -> ``"m/s"``; ``"2"`` -> ``""``)."""
    m = _NUMBER.match(text)
    return text[m.end():].strip() if m else ""


__all__ = [
    "UNITS",
    "QuantityError",
    "describe_dim",
    "dim_div",
    "dim_mul",
    "dim_pow",
    "dim_unit",
    "exact_decimal",
    "format_quantity",
    "parse_quantity",
    "parse_unit",
    "unit_of",
]
