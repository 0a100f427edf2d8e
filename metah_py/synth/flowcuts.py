"""Interval cuts for flow latencies: sound lower bounds over boxes of periods.

A proposal refuted by a flow's ``latency =>`` (or ``age =>``) requirement used to teach
the search one point: the exact timing of the flow's processes. Over an unstepped period
range that is one nanosecond at a time, and a search there never finished. This module
generalises the refutation to a *box* of periods, soundly: the cut excludes a box only
when a lower bound of the analysis' figure over the whole box exceeds the requirement.

The figure is **not** monotone in the periods (so "every period at least as long" is not
a valid generalisation by itself): a delayed (LET) hop's forward term is
``D_p + x + T_c - gcd(T_p, T_c)`` (``analysis/dataflow.py``), and ``T_c = 10, 11, 20``
against ``T_p = 10`` gives ``10, 20, 20``: harmonic periods are better than their
neighbours. The bounds below follow the analysis' formulas (module docstring of
:mod:`metah_py.analysis.dataflow`):

* **reaction** (what ``latency =>`` constrains) is the smaller of ``max(T_1, O_1) +
  sum(forward_max) + R_n`` and the job-by-job enumeration ``max_j (a^n_j - r^1_{j-1}) +
  R_n``. Every delayed hop's forward term is at least the producer's deadline ``D_p``
  (``x >= 0``, ``g <= T_c``), immediate and sampled ones at least 0; the enumeration
  follows maps ``r -> first consumer release >= r + delta`` (``delta = D_p`` for delayed
  hops, ``>= 0`` otherwise) and, over its two hyperperiods, passes every steady-state
  residue of ``P_1``'s releases modulo ``T_2``, so its first hop alone reaches the first
  hop's forward maximum. Hence, with ``S_1 = T_2 - gcd(T_1, T_2)`` when the first hop
  is delayed (else 0)::

      reaction >= T_1 + S_1 + sum over delayed hops of D_p + R_n

* **data age** (``age =>``) is ``sum(backward_max) + R_n`` and a delayed hop's backward
  term is at least ``D_p``: ``age >= sum over delayed hops of D_p + R_n``.

``S_1`` is 0 exactly when ``T_2`` divides ``T_1``; otherwise ``gcd(T_1, T_2)`` is a
proper divisor ``d`` of ``T_2`` that divides ``T_1``, so ``S_1 = (k - 1) d`` with
``T_2 = k d``, ``k >= 2``. With ``T_1`` fixed at ``P``, the least ``S_1`` over an
interval of ``T_2`` (its divisors of ``P`` excluded) is found by enumerating the
divisors of ``P`` (:func:`least_gap`); with ``T_2`` fixed at ``Q``, over an interval of
``T_1`` (its multiples of ``Q`` excluded), from the divisors of ``Q``
(:func:`least_gap_over_producer`). Everything else in the bounds is non-decreasing
in each period, so a box's bound takes each period at its lower end.

``R_n`` enters as the response the search's encoding carries (``R >= r`` in the cut),
``D_p`` as the period for implicit deadlines. Soundness is checked against brute-force
enumeration in ``tests/synth/test_flow_cuts.py``.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from functools import cache
from math import isqrt

__all__ = ["Box", "FlowShape", "age_bound", "divisors", "excluded_divisors", "least_gap",
           "least_gap_over_producer", "reaction_bound"]

Box = dict[str, tuple[int, int]]
"""Per process, the interval of its period (both ends included)."""


@dataclass(frozen=True, slots=True)
class FlowShape:
    """What the bounds need of a flow: its processes in order and which hops are
    delayed (LET)."""

    chain: tuple[str, ...]
    delayed: tuple[bool, ...]
    """Per hop ``chain[i] -> chain[i + 1]``."""

    @property
    def first(self) -> str:
        return self.chain[0]

    @property
    def last(self) -> str:
        return self.chain[-1]

    def producers(self) -> list[str]:
        """Producers of the delayed hops (with repetition: each hop adds a deadline)."""
        return [self.chain[i] for i, d in enumerate(self.delayed) if d]


@cache
def divisors(n: int) -> tuple[int, ...]:
    """Every positive divisor of ``n`` (ascending)."""
    small, large = [], []
    for d in range(1, isqrt(n) + 1):
        if n % d == 0:
            small.append(d)
            if d != n // d:
                large.append(n // d)
    return tuple(small + large[::-1])


def least_gap(p: int, lo: int, hi: int) -> int | None:
    """The least ``t - gcd(p, t)`` over the integers ``t`` in ``[lo, hi]`` that do not
    divide ``p`` (``None``: there is none). See the module docstring."""
    best: int | None = None
    for d in divisors(p):
        if d > hi // 2:
            break
        k = max(2, -(-lo // d))
        while k * d <= hi and p % (k * d) == 0:
            k += 1  # k d divides p: an excluded point
        if k * d <= hi:
            gap = (k - 1) * d
            if best is None or gap < best:
                best = gap
    return best


def least_gap_over_producer(q: int, lo: int, hi: int) -> int | None:
    """The least ``q - gcd(t, q)`` over the integers ``t`` in ``[lo, hi]`` that are not
    multiples of ``q`` (``None``: there is none): ``q`` minus the largest proper divisor
    of ``q`` with such a multiple in the interval (``gcd(t, q)`` is a proper divisor of
    ``q`` that divides ``t``, and a multiple ``t`` of ``d`` has ``gcd(t, q) >= d``)."""
    for d in reversed(divisors(q)):
        if d == q:
            continue
        m = -(-lo // d) * d
        while m <= hi and m % q == 0:
            m += d
        if m <= hi:
            return q - d
    return None


def _deadline(p: str, box: Box, explicit: dict[str, int]) -> int:
    return explicit[p] if p in explicit else box[p][0]


def reaction_bound(shape: FlowShape, box: Box, explicit: dict[str, int], response: int,
                   *, gap: bool = False) -> int | None:
    """A lower bound of the analysis' reaction time over every assignment whose periods
    lie in ``box`` (every process of ``shape`` that enters the bound must be in it;
    explicit deadlines in ``explicit``) and whose last process's response is at least
    ``response``. With ``gap`` (the first hop delayed; ``T_1`` or ``T_2`` a single value,
    the other in ``box``) the bound adds the least ``S_1`` and holds for the box without
    the points where ``T_2`` divides ``T_1`` (``None``: the box holds nothing else)."""
    total = box[shape.first][0] + response
    total += sum(_deadline(p, box, explicit) for p in shape.producers())
    if gap:
        lo1, hi1 = box[shape.first]
        lo2, hi2 = box[shape.chain[1]]
        assert shape.delayed[0] and (lo1 == hi1 or lo2 == hi2)
        least = least_gap(lo1, lo2, hi2) if lo1 == hi1 \
            else least_gap_over_producer(lo2, lo1, hi1)
        if least is None:
            return None
        total += least
    return total


def age_bound(shape: FlowShape, box: Box, explicit: dict[str, int], response: int) -> int:
    """A lower bound of the analysis' data age over ``box`` (as :func:`reaction_bound`)."""
    return response + sum(_deadline(p, box, explicit) for p in shape.producers())


def excluded_divisors(p: int, lo: int, hi: int) -> Iterable[int]:
    """The divisors of ``p`` in ``[lo, hi]`` (the points a gap bound leaves out)."""
    return (d for d in divisors(p) if lo <= d <= hi)
