"""Dataflow between processes: sampling relation, buffer slots, queue capacities, data
age and end-to-end flow latency, under each connection's timing semantics.

Semantics (ENGINEERING.md §5, ``docs/analysis.md``):

* **delayed** (LET, MetaH single-sample delay, the default): a consumer job freezes its
  inputs at its dispatch ``a = O_c + k T_c``; a producer job released at ``r = O_p + j T_p``
  publishes its output at its deadline ``r + D_p``. Deterministic whatever the jitter.
* **immediate**: the consumer reads after the producer's job completes; the value is
  published at completion, between ``r + C_p^best`` and ``r + R_p``.
* **sampled**: the consumer reads whatever was last completed when it starts; as
  immediate for ages, and non-deterministic.

*Data age* is the time from the release of the producer job that computed a value (the
instant it sampled its own inputs) to the dispatch of the consumer job that reads it.
For delayed connections it is exact and closed form: with ``g = gcd(T_p, T_c)`` and
``x = (O_c - O_p - D_p) mod g``, the age takes exactly the values
``D_p + x, D_p + x + g, ..., D_p + x + T_p - g`` (the residues of ``O_c + k T_c`` modulo
``T_p`` step through a coset of ``g``; CRT). For immediate/sampled connections the
bounds ``[C_p^best, T_p + R_p]`` are safe (not always attained).

*Queues* (event data ports): the producer emits one event per job; the consumer drains
its queue at dispatch (delayed: events become visible at producer deadlines). The
capacity that loses nothing is the largest number of publication instants in one
half-open window ``(a_{k-1}, a_k]`` between consumer dispatches. For delayed connections
it is exact (the coset argument again, :func:`_delayed_queue`); for immediate/sampled
connections publication jitter ``J = R_p - C_p^best`` widens the window:
``ceil((T_c + J) / T_p)`` (safe bound).

*Flow latency* (upper bound, sound): for a chain ``P_1 -> P_2 -> ... -> P_n`` it is the sum
of the per-hop maximum data ages plus the worst-case response time of ``P_n`` (the
time from the sampling instant of ``P_1`` to the completion of the ``P_n`` job that first
acts on the data). Maxima of different hops need not align, so the bound can be
pessimistic but never optimistic.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from math import gcd

from metah_py.model import Connection, Flow, Overflow, PortKind, Timing

__all__ = [
    "BufferReport",
    "FlowReport",
    "ProcTiming",
    "Sampling",
    "analyse_connection",
    "analyse_flow",
]


@dataclass(frozen=True, slots=True)
class ProcTiming:
    """What dataflow analysis needs to know of one process in one mode."""

    period_ns: int
    deadline_ns: int
    offset_ns: int
    best_exec_ns: int
    response_ns: int | None
    """Worst-case response time; ``None`` if unbounded (latency then unbounded too)."""


class Sampling(enum.StrEnum):
    SAME_RATE = "same rate"
    OVER_SAMPLING = "over-sampling"
    """The consumer is faster: it reads the same value several times."""
    UNDER_SAMPLING = "under-sampling"
    """The consumer is slower: values it never reads are overwritten (or queued)."""


@dataclass(frozen=True, slots=True)
class BufferReport:
    connection: Connection
    sampling: Sampling
    ratio_num: int
    ratio_den: int
    """``T_p / T_c`` as a reduced fraction (>1: over-sampling)."""
    port_kind: PortKind
    slots: int
    """Buffer slots a data connection needs (2: LET double buffer; 1: immediate,
    producer and consumer never overlap; 3: sampled, lock-free triple buffer)."""
    queue_needed: int | None
    """Event data: capacity that loses no event; ``None`` for data ports."""
    queue_declared: int | None
    overflow_policy: Overflow | None
    overflow: bool
    """Declared queue smaller than needed: events will be dropped (or raise an error)."""
    min_age_ns: int
    max_age_ns: int | None
    """``None`` when the producer's response is unbounded (immediate/sampled)."""
    exact_age: bool
    """Ages are exact (delayed) rather than bounds."""
    deterministic: bool


@dataclass(frozen=True, slots=True)
class FlowReport:
    flow: Flow
    latency_ns: int | None
    """Upper bound on the end-to-end latency; ``None`` if some response is unbounded."""
    min_latency_ns: int
    required_ns: int | None
    met: bool | None
    """``None`` when no requirement is declared."""
    hops: tuple[tuple[str, int, int | None], ...]
    """(connection label, min age, max age) per step."""
    last_response_ns: int | None


def _ceil(a: int, b: int) -> int:
    return -(-a // b)


def _delayed_ages(p: ProcTiming, c: ProcTiming) -> tuple[int, int]:
    g = gcd(p.period_ns, c.period_ns)
    x = (c.offset_ns - p.offset_ns - p.deadline_ns) % g
    return p.deadline_ns + x, p.deadline_ns + x + p.period_ns - g


def _delayed_queue(p: ProcTiming, c: ProcTiming) -> int:
    """Most publications ``O_p + D_p + j T_p`` in one window ``(a - T_c, a]``, exactly.

    Publications in the window ending at ``a``: ``#{j : a - T_c < v_j <= a}``. With
    ``y = (a - v_0) mod T_p`` the latest one is ``y`` before ``a`` and the count is
    ``1 + floor((T_c - 1 - y) / T_p)`` when ``y < T_c`` (else 0). ``y`` ranges over the
    coset ``x, x + g, ...``, so the smallest ``y`` gives the maximum.
    """
    g = gcd(p.period_ns, c.period_ns)
    y = (c.offset_ns - p.offset_ns - p.deadline_ns) % g
    if y >= c.period_ns:
        return 0
    return 1 + (c.period_ns - 1 - y) // p.period_ns


def analyse_connection(conn: Connection, kind: PortKind, declared_queue: int | None,
                       declared_overflow: Overflow | None, p: ProcTiming,
                       c: ProcTiming) -> BufferReport:
    """Sampling relation, buffer and ages of one connection (see module docstring)."""
    g = gcd(p.period_ns, c.period_ns)
    num, den = p.period_ns // g, c.period_ns // g
    if num == den:
        sampling = Sampling.SAME_RATE
    elif num > den:
        sampling = Sampling.OVER_SAMPLING
    else:
        sampling = Sampling.UNDER_SAMPLING
    delayed = conn.timing is Timing.DELAYED
    if delayed:
        min_age, max_age = _delayed_ages(p, c)
        max_age_opt: int | None = max_age
        queue = _delayed_queue(p, c)
    else:
        min_age = p.best_exec_ns
        max_age_opt = None if p.response_ns is None else p.period_ns + p.response_ns
        if p.response_ns is None:
            queue = 0
        else:
            jitter = max(0, p.response_ns - p.best_exec_ns)
            queue = _ceil(c.period_ns + jitter, p.period_ns)
    slots = {Timing.DELAYED: 2, Timing.IMMEDIATE: 1, Timing.SAMPLED: 3}[conn.timing]
    is_event = kind is PortKind.EVENT_DATA
    declared = conn.queue_size if conn.queue_size is not None else declared_queue
    policy = conn.overflow if conn.overflow is not None else declared_overflow
    needed = max(queue, 1) if is_event else None
    if is_event and p.response_ns is None and not delayed:
        needed = None  # unbounded jitter: no finite capacity is safe
    overflow = bool(is_event and (needed is None or (declared is not None and declared < needed)))
    return BufferReport(
        connection=conn,
        sampling=sampling,
        ratio_num=num,
        ratio_den=den,
        port_kind=kind,
        slots=slots if not is_event else (needed or 0),
        queue_needed=needed,
        queue_declared=declared if is_event else None,
        overflow_policy=policy if is_event else None,
        overflow=overflow,
        min_age_ns=min_age,
        max_age_ns=max_age_opt,
        exact_age=delayed,
        deterministic=conn.timing is not Timing.SAMPLED,
    )


def analyse_flow(flow: Flow, hops: list[BufferReport], last: ProcTiming) -> FlowReport:
    """Latency bound of a flow from its hops' ages and the last process's response."""
    total: int | None = 0
    low = 0
    rows = []
    for h in hops:
        rows.append((h.connection.label, h.min_age_ns, h.max_age_ns))
        low += h.min_age_ns
        if total is not None:
            total = None if h.max_age_ns is None else total + h.max_age_ns
    if total is not None:
        total = None if last.response_ns is None else total + last.response_ns
    low += last.best_exec_ns
    met = None
    if flow.latency_ns is not None:
        met = total is not None and total <= flow.latency_ns
    return FlowReport(flow, total, low, flow.latency_ns, met, tuple(rows), last.response_ns)
