"""Utilization and the two classic sufficient utilization tests, as information.

* Liu & Layland (1973), Theorem 5: ``n`` implicit-deadline periodic tasks are schedulable by
  rate monotonic if ``U <= n (2^(1/n) - 1)``.
* Bini, Buttazzo & Buttazzo (2003), "Rate monotonic analysis: the hyperbolic bound",
  IEEE ToC 52(7): schedulable by RM if ``prod (U_i + 1) <= 2`` (tighter, same assumptions).

Both are *sufficient* only and only meaningful for implicit deadlines under RM; the exact
verdict is the response-time analysis (:mod:`metah_py.analysis.rta`).  ``2^(1/n)`` is
irrational, so the Liu & Layland test is decided exactly in integers:
``U <= n (2^(1/n) - 1)  <=>  (U/n + 1)^n <= 2``.
"""

from __future__ import annotations

from dataclasses import dataclass
from fractions import Fraction
from functools import lru_cache

from metah_py.analysis.taskset import Task, TaskSet, exact_ratio_sum

__all__ = ["UtilizationInfo", "exact_ratio_sum", "total_utilization", "utilization_info"]


def total_utilization(tasks: tuple[Task, ...] | list[Task]) -> Fraction:
    """``sum (wcet + overhead) / period`` as an exact fraction."""
    return exact_ratio_sum([(t.cost_ns, t.period_ns) for t in tasks])


@lru_cache(maxsize=32)
def _root2_bracket(n: int, bits: int = 48) -> tuple[Fraction, Fraction]:
    """Dyadic ``lo < 2^(1/n) <= hi`` with ``hi - lo = 2^-bits`` (``lo`` the largest
    multiple of ``2^-bits`` below 2 whose ``n``-th power is at most 2; exact integers).
    Remembered: the test and the displayed bound ask for the same ``n``.

    ``lo`` is the integer ``n``-th root of ``2^(bits n + 1)`` by Newton's iteration from
    above (``x -> ((n - 1) x + A // x^(n-1)) // n`` decreases to ``floor(A^(1/n))``):
    about ten powers of a ``bits n``-bit number instead of the bisection's ``bits``
    (5,000 processes: 240,000-bit numbers, 0.3 s -> 0.05 s)."""
    unit = 1 << bits
    big = 2 << (bits * n)  # 2 * (2^bits)^n
    x = -(-unit * (n + 1) // n)  # (1 + 1/n)^n >= 2: at least the root
    while True:
        y = ((n - 1) * x + big // x ** (n - 1)) // n
        if y >= x:
            break
        x = y
    lo_num = min(x, 2 * unit - 1)  # n = 1: the root 2 itself is the upper end
    return Fraction(lo_num, unit), Fraction(lo_num + 1, unit)


def _liu_layland_ok(u: Fraction, n: int) -> bool:
    # U <= n(2^(1/n) - 1)  <=>  U/n + 1 <= 2^(1/n)  <=>  (U/n + 1)^n <= 2.
    # Decide with a dyadic bracket of 2^(1/n) first; only a U inside the bracket needs the
    # (expensive for large n) exact power.
    lo, hi = _root2_bracket(n)
    x = u / n + 1
    if x <= lo:
        return True
    if x > hi:
        return False
    return x**n <= 2


def _liu_layland_bound_lower(n: int) -> Fraction:
    """A rational lower approximation of ``n (2^(1/n) - 1)`` (for display only)."""
    lo, _ = _root2_bracket(n)
    return n * (lo - 1)


@dataclass(frozen=True, slots=True)
class UtilizationInfo:
    """Utilization of a task set and the sufficient RM tests (information only)."""

    utilization: Fraction
    """Total utilization including overheads."""
    wcet_utilization: Fraction
    """Part of :attr:`utilization` due to ``wcet_ns`` (the part breakdown scales)."""
    overhead_utilization: Fraction
    """Part due to ``overhead_ns`` (fixed)."""
    n: int
    liu_layland_bound: Fraction
    """``n (2^(1/n) - 1)`` rounded *down* to 48 bits (display; the verdict
    :attr:`liu_layland_ok` is decided exactly)."""
    liu_layland_ok: bool
    """``U <= n (2^(1/n) - 1)`` decided exactly (Liu & Layland 1973)."""
    hyperbolic_product: Fraction
    """``prod (U_i + 1)`` (Bini, Buttazzo & Buttazzo 2003)."""
    hyperbolic_ok: bool
    """``prod (U_i + 1) <= 2``."""
    at_most_one: bool
    """``U <= 1``: necessary for any policy, sufficient for EDF with implicit deadlines."""
    implicit_deadlines: bool
    """All deadlines equal periods (the bounds above assume it)."""


def utilization_info(ts: TaskSet) -> UtilizationInfo:
    """Utilization, Liu & Layland and hyperbolic bounds of ``ts`` (exact fractions)."""
    tasks = ts.tasks
    n = len(tasks)
    uw = exact_ratio_sum([(t.wcet_ns, t.period_ns) for t in tasks])
    uo = exact_ratio_sum([(t.overhead_ns, t.period_ns) for t in tasks])
    u = uw + uo
    pnum, pden = 1, 1
    for t in tasks:
        pnum *= t.cost_ns + t.period_ns
        pden *= t.period_ns
    prod = Fraction(pnum, pden)
    return UtilizationInfo(
        utilization=u,
        wcet_utilization=uw,
        overhead_utilization=uo,
        n=n,
        liu_layland_bound=_liu_layland_bound_lower(n) if n else Fraction(0),
        liu_layland_ok=_liu_layland_ok(u, n) if n else True,
        hyperbolic_product=prod,
        hyperbolic_ok=prod <= 2,
        at_most_one=u <= 1,
        implicit_deadlines=all(t.deadline_ns == t.period_ns for t in tasks),
    )
