"""Dataflow between processes: sampling relation, buffer slots, queue capacities, data
ages, reaction times and end-to-end flow bounds, under each connection's timing.

Semantics (``docs/analysis.md``, "Dataflow semantics"; ENGINEERING.md §5). Producer jobs
are released at ``r_j = O_p + j T_p``, consumer jobs at ``a_k = O_c + k T_c`` (``j, k >= 0``);
``R`` is a worst-case response time, ``C`` a best-case execution time (overheads included)
and ``S_c = R_c - C_c`` bounds how long after its release a consumer job can start.

* **delayed** (LET: MetaH's single-sample delay, AADL ``Delayed``, Giotto's logical
  execution time; Kirsch & Sokolova 2012): a producer job *publishes* at its deadline
  ``r_j + D_p``; a consumer job *reads* (freezes its inputs, drains its queues) at its
  dispatch ``a_k``. Every instant is time-triggered, so the figures below are exact.
* **immediate**: a producer job publishes at its completion; the consumer job reads when
  it starts. Validation guarantees same-frame precedence (same processor, period and
  offset, producer first), so consumer job ``k`` reads producer job ``k`` or a later one.
* **sampled**: publication at completion, read at start, no precedence: bounds only.

A publication at the instant of a read is seen by it. A data port holds the latest value.
An event data connection has its own queue; every producer job emits one event, every
read drains the queue, so every event is consumed by the first read at or after its
publication (unless a full queue drops it).

Per connection (all exact for delayed connections whose producer meets its deadline and
whose queue does not overflow; safe bounds otherwise):

* *data age*: read instant minus the release of the producer job read (for events: of the
  event's job). Delayed data: with ``g = gcd(T_p, T_c)`` and ``x = (O_c - O_p - D_p) mod g``
  the ages are exactly ``D_p + x, D_p + x + g, ..., D_p + x + T_p - g`` (the residues of
  ``a_k`` modulo ``T_p`` step through a coset of ``g``: CRT).
* *reaction*: from a producer job's release to the first read that reflects it (reads it
  or a newer value). Delayed: exactly ``D_p + x .. D_p + x + T_c - g``, and at start-up
  ``O_c - O_p`` when the first publication precedes the first dispatch. Events: the same
  figure is the event age, so a queue's *oldest* event bounds it.
* *queue*: most events published between two reads, the start-up window (everything
  before the first read) included.
* *slots* of a data buffer: values live at once (being written, latest, held by a reader
  that has not completed); for LET ``ceil(D_p / T_p) + 1`` plus the stale values readers
  can still hold.

Flows (cause-effect chains ``P_1 -> ... -> P_n``) get two figures (Feiertag et al. 2008;
Becker et al. 2016; Dürr et al. 2019):

* **reaction time** (forward): from a change of what ``P_1`` samples (at its dispatch) to
  the completion of the first ``P_n`` job that reflects it. The stimulus may come just
  after a dispatch of ``P_1``, so it includes one period of ``P_1`` (the paper's Fig. 11:
  ``2p``). This is what ``latency =>`` constrains.
* **data age** (backward): from the dispatch of the ``P_1`` job whose sample an output of
  ``P_n`` is based on, to that output (the completion of the ``P_n`` job). ``age =>``
  constrains it.

Both are bounded by telescoping over job chains: release-to-release terms per hop (exact
sets for delayed hops, ``[-m T, 0]`` for immediate hops, CRT bounds for sampled ones)
plus the last process's response; for chains whose terms follow from release times, the
chain is also enumerated job by job over its hyperperiod (start-up included) so maxima of
different hops are aligned rather than added.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass
from math import gcd, lcm
from typing import NamedTuple

from metah_py.model import Connection, Flow, Overflow, PortKind, Timing

__all__ = [
    "BufferReport",
    "FlowHop",
    "FlowReport",
    "HopTerms",
    "ProcTiming",
    "Sampling",
    "analyse_connection",
    "analyse_flow",
]

ENUMERATION_BUDGET = 20_000
"""Most jobs a flow's chain enumeration visits; beyond it, per-hop sums (still sound)."""


@dataclass(frozen=True, slots=True)
class ProcTiming:
    """What dataflow analysis needs to know of one process in one mode."""

    period_ns: int
    deadline_ns: int
    offset_ns: int
    best_exec_ns: int
    """Best-case processor time of a job (overheads included): a lower bound on its
    response."""
    response_ns: int | None
    """Worst-case response time; ``None`` if unbounded."""

    @property
    def start_delay_ns(self) -> int | None:
        """Latest start of a job after its release: ``R - C_best`` (``None``: unbounded)."""
        return None if self.response_ns is None else max(0, self.response_ns
                                                         - self.best_exec_ns)

    @property
    def meets_deadline(self) -> bool:
        return self.response_ns is not None and self.response_ns <= self.deadline_ns


class Sampling(enum.StrEnum):
    SAME_RATE = "same rate"
    OVER_SAMPLING = "over-sampling"
    """The consumer is faster: it reads the same value several times."""
    UNDER_SAMPLING = "under-sampling"
    """The consumer is slower: values it never reads are overwritten (or queued)."""


@dataclass(frozen=True, slots=True)
class HopTerms:
    """Release-to-release terms of one connection, for flows: ``a_k - r_j`` between a
    consumer job and the producer job it is linked to (``None``: unbounded)."""

    forward_min_ns: int | None
    """``None``: unbounded below (a consumer start that is not bounded)."""
    forward_max_ns: int | None
    """First consumer job that reflects producer job ``j`` (reads it, a newer value, or
    one of its events)."""
    backward_min_ns: int | None
    backward_max_ns: int | None
    """Producer job whose value a consumer job reads (events: every event it drains)."""
    publish_min_ns: int
    """Least time from a producer job's release to its publication (``D_p`` or ``C_p``)."""
    exact: bool
    """The four terms are attained (a delayed connection without losses)."""
    delta_min_ns: int | None
    """Forward map ``k(j) >= first a_k >= r_j + delta_min`` (for chain enumeration)."""
    delta_max_ns: int | None
    """Forward map ``k(j) <= first a_k >= r_j + delta_max``."""
    monotone: bool
    """The maps above describe the hop (false for losing queues: per-hop sums only)."""


@dataclass(frozen=True, slots=True)
class BufferReport:
    connection: Connection
    sampling: Sampling
    ratio_num: int
    ratio_den: int
    """``T_p / T_c`` as a reduced fraction (>1: over-sampling)."""
    port_kind: PortKind
    slots: int | None
    """Data: buffer slots that never overwrite a live value (``None``: unbounded, a reader
    may never complete); event data: the queue needed."""
    queue_needed: int | None
    """Event data: capacity that loses no event; ``None`` for data ports, or unbounded."""
    queue_declared: int | None
    overflow_policy: Overflow | None
    overflow: bool
    """Declared queue smaller than needed: events will be dropped (or raise an error)."""
    min_age_ns: int
    max_age_ns: int | None
    """``None`` when unbounded (a response is unbounded, or a LET producer can miss its
    deadline)."""
    exact_age: bool
    """Both ages are attained (not just bounds)."""
    deterministic: bool
    min_reaction_ns: int = 0
    max_reaction_ns: int | None = None
    """From a producer job's release to the first read reflecting it (events: the event
    age)."""
    reaction_exact: bool = False
    queue_exact: bool = False
    """``queue_needed`` is attained (delayed connections)."""
    startup_backlog: int | None = None
    """Event data: most events waiting at the consumer's first read (bound; exact when
    ``queue_exact``)."""
    events_lost: int = 0
    """Most events one read can lose when the queue overflows (0: none)."""
    slots_exact: bool = False
    terms: HopTerms | None = None
    max_reads_per_value: int | None = None
    """Data: most consumer reads that take one value (over-sampling; ``fresh`` is false
    for all but the first). ``None``: event data, or unbounded."""
    max_values_skipped: int | None = None
    """Data: most values published between two reads that no read takes (under-sampling).
    """
    freshness_exact: bool = False
    """Both figures above are attained."""
    publication_ns: int | None = None
    """Delayed connection between processors whose network delivery (or clock skew)
    outlasts the producer's deadline: producer job ``j``'s value is taken from
    ``r_j + publication_ns`` on (``D_eff``, docs/distribution.md); ``None``: at the
    producer's deadline."""


class FlowHop(NamedTuple):
    """One step of a flow: the connection's ages and reactions (as in its report)."""

    connection: str
    min_age_ns: int
    max_age_ns: int | None
    min_reaction_ns: int
    max_reaction_ns: int | None


@dataclass(frozen=True, slots=True)
class FlowReport:
    flow: Flow
    latency_ns: int | None
    """Upper bound on the reaction time (what ``latency =>`` constrains); ``None``:
    unbounded."""
    min_latency_ns: int
    """Lower bound on the reaction time."""
    required_ns: int | None
    met: bool | None
    """Every requirement of the flow holds (``None`` when none is declared)."""
    hops: tuple[FlowHop, ...]
    last_response_ns: int | None
    reaction_exact: bool = False
    """Both reaction figures are attained (as a supremum for the maximum)."""
    min_age_ns: int = 0
    max_age_ns: int | None = None
    """Data age bounds (what ``age =>`` constrains)."""
    age_exact: bool = False
    required_age_ns: int | None = None
    latency_met: bool | None = None
    age_met: bool | None = None
    loses_events: bool = False
    """Some hop's queue can drop events: a dropped event gets no reaction of its own (the
    figures follow the next event that gets through)."""

    @property
    def reaction_ns(self) -> int | None:
        return self.latency_ns

    @property
    def min_reaction_ns(self) -> int:
        return self.min_latency_ns


# --- CRT helpers ----------------------------------------------------------------------


def _first_after(p: ProcTiming, c: ProcTiming, delta: int) -> tuple[int, int]:
    """Min and max over producer jobs ``j >= 0`` of ``a_k - r_j`` where ``k`` is the first
    consumer job with ``a_k >= r_j + delta``. Both attained.

    Steady state: ``delta + ((a_0 - r_j - delta) mod T_c)``; its residue modulo ``g`` is
    fixed and, as ``j`` runs, it takes every value of that coset below ``T_c``. Start-up:
    jobs with ``r_j + delta <= a_0`` wait for ``a_0``, the longest ``a_0 - r_0``.
    """
    g = gcd(p.period_ns, c.period_ns)
    x = (c.offset_ns - p.offset_ns - delta) % g
    lo, hi = delta + x, delta + x + c.period_ns - g
    if c.offset_ns - p.offset_ns >= delta:
        hi = max(hi, c.offset_ns - p.offset_ns)
    return lo, hi


def _latest_before(p: ProcTiming, c: ProcTiming, delta: int) -> tuple[int, int]:
    """Min and max over consumer jobs of ``a_k - r_j`` where ``j`` is the latest producer
    job with ``r_j + delta <= a_k`` (jobs finding none excluded). Both attained."""
    g = gcd(p.period_ns, c.period_ns)
    x = (c.offset_ns - p.offset_ns - delta) % g
    return delta + x, delta + x + p.period_ns - g


def _window(p: ProcTiming, c: ProcTiming, lo: int, hi: int) -> int:
    """Most producer releases ``r_j`` with ``a_k + lo < r_j <= a_k + hi`` over all ``k``
    (steady state, attained): the earliest admissible difference ``r_j - a_k > lo`` in the
    coset ``(O_p - O_c) mod g`` starts the fullest window."""
    if hi <= lo:
        return 0
    g = gcd(p.period_ns, c.period_ns)
    q = lo + 1 + ((p.offset_ns - c.offset_ns - lo - 1) % g)
    return 0 if q > hi else 1 + (hi - q) // p.period_ns


def _backlog(p: ProcTiming, c: ProcTiming, hi: int) -> int:
    """Producer releases ``r_j <= a_0 + hi`` (``j >= 0``): the start-up window."""
    lim = c.offset_ns + hi - p.offset_ns
    return 0 if lim < 0 else 1 + lim // p.period_ns


def _ceil(a: int, b: int) -> int:
    return -(-a // b)


# --- one connection -------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class _Raw:
    """Figures of one connection before queue losses are accounted for."""

    age: tuple[int, int | None]
    reaction: tuple[int, int | None]
    forward: tuple[int | None, int | None]
    """``None`` as a minimum: unbounded below."""
    backward_data: tuple[int | None, int | None]
    delta: tuple[int | None, int | None]
    queue: int | None
    backlog: int | None
    publish_min: int
    read_jitter: int | None
    exact: bool
    queue_exact: bool = False


def _delayed(p: ProcTiming, c: ProcTiming) -> _Raw:
    ok = p.meets_deadline  # the value exists at the producer's deadline
    d = p.deadline_ns
    a_lo, a_hi = _latest_before(p, c, d)
    f_lo, f_hi = _first_after(p, c, d)
    queue = max(_window(p, c, -c.period_ns - d, -d), _backlog(p, c, -d))
    return _Raw(age=(a_lo, a_hi if ok else None), reaction=(f_lo, f_hi if ok else None),
                forward=(f_lo, f_hi if ok else None),
                backward_data=(a_lo, a_hi if ok else None), delta=(d, d if ok else None),
                queue=queue, backlog=_backlog(p, c, -d), publish_min=d, read_jitter=0,
                exact=ok, queue_exact=ok)


def _immediate(p: ProcTiming, c: ProcTiming) -> _Raw:
    """Same frame: consumer job ``k`` starts after producer job ``k`` completed, and can
    take a later job ``k + i`` only if that one completed before it started:
    ``i T + C_p <= S_c``, so ``i <= m = (S_c - C_p) // T``."""
    s = c.start_delay_ns
    m = None if s is None else max(0, (s - p.best_exec_ns) // p.period_ns)
    low = None if m is None else -m * p.period_ns
    return _Raw(age=(p.best_exec_ns, s), reaction=(p.best_exec_ns, s),
                forward=(low, 0), backward_data=(low, 0), delta=(low, 0),
                queue=None if m is None else 1 + m, backlog=None if m is None else 1 + m,
                publish_min=p.best_exec_ns, read_jitter=s, exact=False, queue_exact=m == 0)


def _sampled(p: ProcTiming, c: ProcTiming) -> _Raw:
    """Publication in ``[r_j + C_p, r_j + R_p]``, read in ``[a_k, a_k + S_c]``: the delayed
    formulas with the publication delay at either end of its range, widened by the
    consumer's start delay."""
    s = c.start_delay_ns
    r = p.response_ns
    cp = p.best_exec_ns
    lo_delta = None if s is None else cp - s
    f_lo = None if lo_delta is None else _first_after(p, c, lo_delta)[0]
    b_lo = None if lo_delta is None else _latest_before(p, c, lo_delta)[0]
    if r is None or s is None:
        return _Raw(age=(cp, None), reaction=(cp, None), forward=(f_lo, None),
                    backward_data=(b_lo, None), delta=(lo_delta, None), queue=None,
                    backlog=None, publish_min=cp, read_jitter=s, exact=False)
    f_hi = _first_after(p, c, r)[1]
    b_hi = _latest_before(p, c, r)[1]
    age_hi = min(r + p.period_ns - 1, s + b_hi)
    queue = max(_window(p, c, -c.period_ns - r, s - cp), _backlog(p, c, s - cp))
    return _Raw(age=(cp, age_hi), reaction=(cp, s + f_hi), forward=(f_lo, f_hi),
                backward_data=(b_lo, b_hi), delta=(lo_delta, r), queue=queue,
                backlog=_backlog(p, c, s - cp), publish_min=cp, read_jitter=s, exact=False)


def analyse_connection(conn: Connection, kind: PortKind, declared_queue: int | None,
                       declared_overflow: Overflow | None, p: ProcTiming,
                       c: ProcTiming) -> BufferReport:
    """Sampling relation, buffer, ages and reactions of one connection (module docstring).
    """
    g = gcd(p.period_ns, c.period_ns)
    num, den = p.period_ns // g, c.period_ns // g
    if num == den:
        sampling = Sampling.SAME_RATE
    elif num > den:
        sampling = Sampling.OVER_SAMPLING
    else:
        sampling = Sampling.UNDER_SAMPLING
    raw = {Timing.DELAYED: _delayed, Timing.IMMEDIATE: _immediate,
           Timing.SAMPLED: _sampled}[conn.timing](p, c)
    is_event = kind is PortKind.EVENT_DATA
    declared = conn.queue_size if conn.queue_size is not None else declared_queue
    policy = conn.overflow if conn.overflow is not None else declared_overflow
    needed = max(raw.queue, 1) if is_event and raw.queue is not None else None
    overflow = bool(is_event and (needed is None or (declared is not None
                                                      and declared < needed)))
    lost = 0 if not overflow or needed is None or declared is None else needed - declared
    exact = raw.exact and not overflow
    age = raw.reaction if is_event else raw.age
    reaction = raw.reaction
    forward = raw.forward
    backward = raw.forward if is_event else raw.backward_data
    monotone = True
    if overflow and policy is not Overflow.DROP_OLDEST:
        # A dropped event is followed by the first event published after the read that
        # dropped it, which is the first of its window and gets through: the reaction
        # grows by the time to that event (docs/analysis.md).
        monotone = False
        if reaction[1] is None or raw.read_jitter is None:
            reaction = (reaction[0], None)
            forward = (forward[0], None)
        else:
            extra = reaction[1] - raw.publish_min + p.period_ns
            reaction = (reaction[0], reaction[1] + extra)
            forward = (forward[0], None if forward[1] is None else forward[1] + extra)
    terms = HopTerms(forward[0], forward[1], backward[0], backward[1], raw.publish_min,
                     exact, raw.delta[0], raw.delta[1], monotone)
    slots, slots_exact = _slots(conn.timing, p, c) if not is_event else (needed, exact)
    reads, skipped, fresh_exact = (None, None, False) if is_event else _freshness(
        conn.timing, p, c)
    return BufferReport(
        connection=conn,
        sampling=sampling,
        ratio_num=num,
        ratio_den=den,
        port_kind=kind,
        slots=slots,
        queue_needed=needed,
        queue_declared=declared if is_event else None,
        overflow_policy=policy if is_event else None,
        overflow=overflow,
        min_age_ns=age[0],
        max_age_ns=age[1],
        exact_age=exact,
        deterministic=conn.timing is not Timing.SAMPLED,
        min_reaction_ns=reaction[0],
        max_reaction_ns=reaction[1],
        reaction_exact=exact,
        queue_exact=is_event and raw.queue_exact,
        startup_backlog=raw.backlog if is_event else None,
        events_lost=lost,
        slots_exact=slots_exact,
        terms=terms,
        max_reads_per_value=reads,
        max_values_skipped=skipped,
        freshness_exact=fresh_exact,
    )


def _freshness(timing: Timing, p: ProcTiming, c: ProcTiming
               ) -> tuple[int | None, int | None, bool]:
    """Most reads of one value and most values no read takes between two reads.

    Delayed (exact): value ``j`` is read by the dispatches in ``[r_j + D_p, r_j + D_p +
    T_p)``; values skipped are the publications in ``(a_{k-1}, a_k]`` but the last.
    Sampled: reads at ``[a_k, a_k + S_c]`` of values published at ``[r_j + C_p, r_j +
    R_p]`` (bounds: even at the same rate a value can be read twice or skipped).
    Immediate: the same frame, ``m + 1`` reads and ``m`` skips at most (exact when
    ``m = 0``: every value read once).
    """
    s = c.start_delay_ns
    if timing is Timing.DELAYED:
        d = p.deadline_ns
        reads = _window(c, p, d - 1, d + p.period_ns - 1)
        pubs = _window(p, c, -c.period_ns - d, -d)
        return reads, max(0, pubs - 1), p.meets_deadline
    if s is None:
        return None, None, False
    cp = p.best_exec_ns
    if timing is Timing.IMMEDIATE:
        m = max(0, (s - cp) // p.period_ns)
        return m + 1, m, m == 0
    r = p.response_ns
    if r is None:
        return None, None, False
    reads = _window(c, p, cp - s - 1, p.period_ns + r - 1)
    pubs = _window(p, c, -c.period_ns - r, s - cp)
    return reads, max(0, pubs - 1), False


def _slots(timing: Timing, p: ProcTiming, c: ProcTiming) -> tuple[int | None, bool]:
    """Data buffer slots that never overwrite a live value, and whether that many are
    needed.

    * delayed: ``ceil(D_p / T_p)`` jobs write at once (released, not yet published), the
      latest publication stays for readers, and readers dispatched before a later
      publication may still hold theirs until they complete: at most as many as consumer
      jobs run at once (``ceil(R_c / T_c)``) and as publications fall within ``R_c`` after
      a dispatch. With no such stale holder the count is exact (the LET double buffer
      when ``D_p <= T_p``).
    * immediate: one slot written in place, plus one when a consumer job can still hold
      it as the next producer job starts (``R_c > T_c``; jobs of one consumer never
      overlap, so never more).
    * sampled: a triple buffer (one written, the latest, one held by the single running
      reader).
    """
    if timing is Timing.IMMEDIATE:
        return (1, True) if (c.response_ns is not None
                             and c.response_ns <= c.period_ns) else (2, False)
    if timing is Timing.SAMPLED:
        return 3, False
    writing = _ceil(p.deadline_ns, p.period_ns)
    r = c.response_ns
    if r is None:
        return None, False
    stale = min(_ceil(r, c.period_ns),
                _window(p, c, -p.deadline_ns, r - 1 - p.deadline_ns))
    return writing + 1 + stale, stale == 0


# --- flows ----------------------------------------------------------------------------


def _sum(xs: list[int | None]) -> int | None:
    total = 0
    for x in xs:
        if x is None:
            return None
        total += x
    return total


def _ceil_release(t: ProcTiming, at: int) -> int:
    """First release ``>= at``."""
    if at <= t.offset_ns:
        return t.offset_ns
    return t.offset_ns + _ceil(at - t.offset_ns, t.period_ns) * t.period_ns


def _enumerate_forward(terms: list[HopTerms], chain: list[ProcTiming], upper: bool
                       ) -> int | None:
    """Max (``upper``) of ``a^n - prev(r^1_j)``, or min of ``a^n - r^1_j``, over the jobs
    ``j`` of ``P_1``, following every hop's monotone forward map (first consumer release at
    or after ``r + delta``) job by job, start-up included, over two hyperperiods of the
    chain past its offsets (the maps are periodic from there). ``prev(r_j) = r_{j-1}``
    (0 for the first job): the stimulus just after the previous dispatch. ``None``: too
    many jobs (:data:`ENUMERATION_BUDGET`)."""
    deltas = [t.delta_max_ns if upper else t.delta_min_ns for t in terms]
    first = chain[0]
    h = lcm(*(t.period_ns for t in chain))
    spread = sum(abs(d or 0) for d in deltas)
    end = max(t.offset_ns for t in chain) + spread + 2 * h
    jobs = max(1, (end - first.offset_ns) // first.period_ns + 1)
    if jobs * len(terms) > ENUMERATION_BUDGET:
        return None
    best: int | None = None
    for j in range(jobs):
        r = first.offset_ns + j * first.period_ns
        at = r
        for d, cons in zip(deltas, chain[1:], strict=True):
            assert d is not None
            at = _ceil_release(cons, at + d)
        if upper:
            v = at - (r - first.period_ns if j > 0 else 0)
            best = v if best is None else max(best, v)
        else:
            v = at - r
            best = v if best is None else min(best, v)
    return best


def _trivial_floor(hops: list[BufferReport], chain: list[ProcTiming]) -> int:
    """A lower bound for any lineage: publications follow reads along the chain, so the
    first process's publication delay, each intermediate process's read-to-publication
    time and the last process's best execution add up."""
    total = hops[0].terms.publish_min_ns if hops[0].terms is not None else 0
    for i in range(1, len(chain) - 1):
        t = chain[i]
        into, out = hops[i - 1].connection.timing, hops[i].connection.timing
        if into is Timing.DELAYED and out is Timing.DELAYED:
            total += t.deadline_ns
        elif out is Timing.DELAYED and not t.meets_deadline:
            pass
        else:
            total += t.best_exec_ns
    return total + chain[-1].best_exec_ns


def analyse_flow(flow: Flow, hops: list[BufferReport], chain: list[ProcTiming]
                 ) -> FlowReport:
    """Reaction time and data age bounds of a flow (module docstring).

    ``hops[i]`` is the report of the connection from ``chain[i]`` to ``chain[i + 1]``.
    Upper bounds: the smaller of the per-hop sum and the job-by-job enumeration; lower
    bounds: the larger of those and of :func:`_trivial_floor`.
    """
    assert len(chain) == len(hops) + 1
    ts = [h.terms for h in hops if h.terms is not None]
    assert len(ts) == len(hops)
    first, last = chain[0], chain[-1]
    r_n, c_n = last.response_ns, last.best_exec_ns
    floor = _trivial_floor(hops, chain)
    monotone = all(t.monotone for t in ts)
    # reaction: a stimulus up to max(T_1, O_1) before P_1's dispatch, the hops' forward
    # terms, the last process's response
    fw_max = _sum([t.forward_max_ns for t in ts])
    react_hi = None if fw_max is None or r_n is None else (
        max(first.period_ns, first.offset_ns) + fw_max + r_n)
    enumerated = False
    if react_hi is not None and monotone and all(t.delta_max_ns is not None for t in ts):
        e = _enumerate_forward(ts, chain, upper=True)
        if e is not None:
            react_hi, enumerated = min(react_hi, e + (r_n or 0)), True
    fw_min = _sum([t.forward_min_ns for t in ts])
    react_lo = floor if fw_min is None else max(floor, fw_min + c_n)
    if monotone and all(t.delta_min_ns is not None for t in ts):
        e = _enumerate_forward(ts, chain, upper=False)
        if e is not None:
            react_lo = max(react_lo, e + c_n)
    # data age: the hops' backward terms and the last process's response
    bw_max = _sum([t.backward_max_ns for t in ts])
    age_hi = None if bw_max is None or r_n is None else bw_max + r_n
    bw_min = _sum([t.backward_min_ns for t in ts])
    age_lo = floor if bw_min is None else max(floor, bw_min + c_n)
    # exact only when every instant is time-triggered and the last response constant
    exact = r_n is not None and r_n == c_n and all(t.exact for t in ts)
    react_exact = exact and enumerated
    age_exact = exact and len(ts) == 1
    latency_met = None if flow.latency_ns is None else (
        react_hi is not None and react_hi <= flow.latency_ns)
    age_met = None if flow.age_ns is None else (
        age_hi is not None and age_hi <= flow.age_ns)
    checks = [x for x in (latency_met, age_met) if x is not None]
    rows = tuple(FlowHop(h.connection.label, h.min_age_ns, h.max_age_ns,
                         h.min_reaction_ns, h.max_reaction_ns) for h in hops)
    return FlowReport(
        flow=flow,
        latency_ns=react_hi,
        min_latency_ns=react_lo,
        required_ns=flow.latency_ns,
        met=None if not checks else all(checks),
        hops=rows,
        last_response_ns=r_n,
        reaction_exact=react_exact,
        min_age_ns=age_lo,
        max_age_ns=age_hi,
        age_exact=age_exact,
        required_age_ns=flow.age_ns,
        latency_met=latency_met,
        age_met=age_met,
        loses_events=any(h.overflow and h.overflow_policy is not Overflow.ERROR
                         for h in hops),
    )
