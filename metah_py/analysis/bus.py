"""Response times of messages on a bus (network): the transmission side of an
end-to-end analysis over several processors (``docs/distribution.md``).

A *message stream* is what one out port of one process sends over one bus: a frame per
producer job (broadcast: every consumer of the port on that bus receives the same
frame). Frame ``k`` *arrives* with producer job ``k`` (on the producer's period grid) and
is *queued* when the job completes, so its release jitter is the producer's worst-case
response ``J_m = R_p`` (measured from the producer's arrival, producer jitter included).

Transmission time of one frame of ``s`` bytes on a bus of ``bandwidth`` bit/s with
``frame_overhead`` bits per frame: ``C_m = ceil((frame_overhead + 8 s) 10^9 / bandwidth)``
ns (rounded up: never optimistic). A message is one frame. Times are integer ns.

Policies:

* ``fixed_priority`` -- non-preemptive fixed-priority arbitration, CAN-like. Davis,
  Burns, Bril & Lukkien (2007), "Controller Area Network (CAN) schedulability analysis:
  refuted, revisited and revised", Real-Time Systems 35(3), eqs. (13)-(16) with jitter:
  blocking ``B_m = max_{k in lp(m)} C_k``; busy period ``t_m = B_m + sum_{k in hep(m)}
  ceil((t_m + J_k) / T_k) C_k``; ``Q_m = ceil((t_m + J_m) / T_m)`` instances; for
  ``q < Q_m`` the queuing delay ``w(q) = B_m + q C_m + sum_{k in hp(m)} ceil((w(q) + J_k +
  tau_bit) / T_k) C_k`` and ``R_m = max_q (J_m + w(q) - q T_m + C_m)``. A safe upper
  bound (the paper's sufficient test). ``tau_bit = ceil(10^9 / bandwidth)``.
* ``fifo`` -- a first-in first-out queue in front of the medium (Ethernet-like, one
  output queue; any work-conserving order). Documented bound: a frame released inside a
  busy period is sent before the busy period ends, and a busy period lasts at most the
  least fixed point ``L`` of ``L = sum_k ceil((L + J_k) / T_k) C_k`` (every stream released
  as early as its jitter allows), so ``R_m <= J_m + L``. Safe, not exact.

Both need the bus utilization ``sum C_k / T_k < 1`` (with jitter; ``<= 1`` without):
otherwise the responses are unbounded (``None``). The ``latency`` of the bus (propagation
and protocol stack) is added once per frame: ``delivery = R_m + latency``.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from fractions import Fraction

__all__ = ["BusResult", "MessageResponse", "MessageStream", "analyse_bus",
           "transmission_ns"]

MAX_ITERATIONS = 1_000_000
"""Cap on fixed-point steps (reached: unbounded, pessimistic)."""


def transmission_ns(size_bytes: int, frame_overhead_bits: int, bandwidth_bps: int) -> int:
    """``ceil((frame_overhead + 8 size) 10^9 / bandwidth)``: one frame's time on the wire."""
    bits = frame_overhead_bits + 8 * size_bytes
    return -(-bits * 1_000_000_000 // bandwidth_bps)


@dataclass(frozen=True, slots=True)
class MessageStream:
    """One stream of frames: ``period_ns`` (producer period), ``jitter_ns`` (queuing
    jitter: the producer's worst response, ``None`` if unbounded), ``cost_ns`` (one
    frame's transmission time), ``priority`` (larger = higher; fixed-priority buses)."""

    name: str
    period_ns: int
    jitter_ns: int | None
    cost_ns: int
    priority: int


@dataclass(frozen=True, slots=True)
class MessageResponse:
    name: str
    rank: int | None
    """Arbitration rank, 0 = highest (``None`` on a FIFO bus)."""
    cost_ns: int
    jitter_ns: int | None
    blocking_ns: int
    """Non-preemptive blocking by a lower-priority frame (fixed priority)."""
    response_ns: int | None
    """From the producer job's arrival to the end of the frame's transmission (``None``:
    unbounded)."""
    delivery_ns: int | None
    """``response + latency``: when the value is at the consumer, from the producer's
    arrival (in the producer's clock)."""
    busy_period_ns: int | None


@dataclass(frozen=True, slots=True)
class BusResult:
    name: str
    policy: str
    utilization: Fraction
    latency_ns: int
    messages: tuple[MessageResponse, ...]
    """In the order given."""

    @property
    def feasible(self) -> bool:
        """Every frame's response is bounded."""
        return all(m.response_ns is not None for m in self.messages)


def _lfp(base: int, terms: Sequence[tuple[int, int, int]], extra: int, start: int
         ) -> int | None:
    """Least fixed point ``>= start`` of ``x = base + sum ceil((x + J + extra) / T) C``."""
    x = start
    for _ in range(MAX_ITERATIONS):
        nxt = base + sum(-(-(x + j + extra) // t) * c for t, j, c in terms)
        if nxt == x:
            return x
        x = nxt
    return None


def _bounded(utilization: Fraction, jitter: bool) -> bool:
    return utilization < 1 or (utilization == 1 and not jitter)


def analyse_bus(name: str, policy: str, streams: Sequence[MessageStream],
                bandwidth_bps: int, latency_ns: int) -> BusResult:
    """Worst-case response and delivery of every stream (see the module docstring)."""
    u = sum((Fraction(s.cost_ns, s.period_ns) for s in streams), Fraction(0))
    jittery = any(s.jitter_ns for s in streams)
    unknown = any(s.jitter_ns is None for s in streams)
    ok = _bounded(u, jittery) and not unknown

    def none(s: MessageStream, rank: int | None, b: int = 0) -> MessageResponse:
        return MessageResponse(s.name, rank, s.cost_ns, s.jitter_ns, b, None, None, None)

    if policy == "fifo":
        if not ok:
            return BusResult(name, policy, u, latency_ns, tuple(none(s, None) for s in streams))
        terms = [(s.period_ns, s.jitter_ns or 0, s.cost_ns) for s in streams]
        busy = _lfp(0, terms, 0, sum(s.cost_ns for s in streams))
        out = []
        for s in streams:
            if busy is None:
                out.append(none(s, None))
                continue
            r = (s.jitter_ns or 0) + busy
            out.append(MessageResponse(s.name, None, s.cost_ns, s.jitter_ns, 0, r,
                                       r + latency_ns, busy))
        return BusResult(name, policy, u, latency_ns, tuple(out))
    tau = -(-1_000_000_000 // bandwidth_bps)
    order = sorted(range(len(streams)), key=lambda i: (-streams[i].priority, i))
    rank_of = {i: r for r, i in enumerate(order)}
    res: list[MessageResponse] = []
    for i, s in enumerate(streams):
        rank = rank_of[i]
        # an equal priority counts as higher (interference) and never as lower: safe
        hp = [x for k, x in enumerate(streams) if k != i and x.priority >= s.priority]
        lp = [x for x in streams if x.priority < s.priority]
        b = max((x.cost_ns for x in lp), default=0)
        if not ok:
            res.append(none(s, rank, b))
            continue
        hep = [*hp, s]
        busy = _lfp(b, [(x.period_ns, x.jitter_ns or 0, x.cost_ns) for x in hep], 0,
                    b + sum(x.cost_ns for x in hep))
        if busy is None:
            res.append(none(s, rank, b))
            continue
        j = s.jitter_ns or 0
        jobs = -(-(busy + j) // s.period_ns)
        hp_terms = [(x.period_ns, x.jitter_ns or 0, x.cost_ns) for x in hp]
        worst = -1
        prev = b
        for q in range(jobs):
            w = _lfp(b + q * s.cost_ns, hp_terms, tau, max(prev, b + q * s.cost_ns))
            if w is None:
                worst = -1
                break
            prev = w
            worst = max(worst, j + w - q * s.period_ns + s.cost_ns)
        if worst < 0:
            res.append(none(s, rank, b))
            continue
        res.append(MessageResponse(s.name, rank, s.cost_ns, s.jitter_ns, b, worst,
                                   worst + latency_ns, busy))
    return BusResult(name, policy, u, latency_ns, tuple(res))
