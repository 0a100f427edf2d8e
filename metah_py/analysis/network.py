"""The network side of a mode's analysis: message streams on buses, their delivery
bounds, and how a connection between processors sees its producer
(``docs/distribution.md``).

* A stream is one source port on one bus (a broadcast frame per producer job); frames are
  queued when the producer job completes: release jitter ``J = R_p`` (Tindell & Clark
  1994: a message inherits its sender's response jitter).
* Delivery of producer job ``j`` (arrival ``r_j``) at every consumer on the bus, in the
  consumer's clock: at most ``r_j + R_m + latency + eps``, ``R_m`` the frame's response
  (:mod:`.bus`) and ``eps`` the application's ``clock_skew``.
* A **delayed** (LET) connection between processors publishes producer job ``j`` at
  ``r_j + D_eff`` with ``D_eff = max(D_p, delivery bound)``: the documented rule the
  runtime applies (a value stamped with its producer release is taken by the first
  consumer dispatch at or after ``r_j + D_eff``), so the dataflow figures stay exact and
  deterministic. Without a bus the delivery bound is ``R_p + eps`` (instant network).
* A **sampled** connection between processors: the value is visible at the consumer from
  ``best + C_m + latency - eps`` to ``delivery bound`` after the producer's release.

With no bus and ``clock_skew`` 0 nothing changes (the one-time-base model of
``docs/analysis.md``).
"""

from __future__ import annotations

from dataclasses import dataclass

from metah_py.analysis.bus import BusResult, MessageStream, analyse_bus, transmission_ns
from metah_py.analysis.dataflow import ProcTiming
from metah_py.model import Application, Connection, System, Timing

__all__ = ["Delivery", "analyse_buses", "producer_timing", "stream_key"]


@dataclass(frozen=True, slots=True)
class Delivery:
    """Of one connection's stream: the latest delivery after the producer's arrival
    (``None``: unbounded) and the earliest (transmission + latency), clock skew excluded."""

    max_ns: int | None
    min_ns: int
    bus: str


def stream_key(c: Connection) -> tuple[str, str, str]:
    assert c.bus is not None
    return (c.src_process, c.src_port, c.bus)


def analyse_buses(system: System, app: Application, timing: dict[str, ProcTiming]
                  ) -> tuple[tuple[BusResult, ...], dict[tuple[str, str, str], Delivery]]:
    """Every bus used by an active connection between two processors, in declaration
    order; and the delivery bound of every stream."""
    procs = system.process_map()
    streams: dict[str, dict[tuple[str, str, str], list[Connection]]] = {}
    for c in app.connections:
        if (c.bus is None or c.src_process not in timing or c.dst_process not in timing
                or app.processor_of(c.src_process) == app.processor_of(c.dst_process)):
            continue
        streams.setdefault(c.bus, {}).setdefault(stream_key(c), []).append(c)
    results: list[BusResult] = []
    delivery: dict[tuple[str, str, str], Delivery] = {}
    for bus in system.buses:
        if bus.name not in streams or not bus.bandwidth_bps:
            continue
        keys = list(streams[bus.name])
        explicit = {k: max(c.priority for c in cs if c.priority is not None)
                    for k, cs in streams[bus.name].items()
                    if any(c.priority is not None for c in cs)}
        # default: rate monotonic (shorter producer period first, then declaration order),
        # below every explicit priority
        floor = min(explicit.values(), default=0)
        rm = sorted((k for k in keys if k not in explicit),
                    key=lambda k: (timing[k[0]].period_ns, keys.index(k)))
        prio = dict(explicit)
        for i, k in enumerate(rm):
            prio[k] = floor - 1 - i if explicit else len(rm) - i
        ms = []
        for k in keys:
            proc = procs[k[0]]
            port = proc.port(k[1])
            size = port.message_size if port is not None and port.message_size else 0
            cost = transmission_ns(size, bus.frame_overhead_bits, bus.bandwidth_bps)
            ms.append(MessageStream(f"{k[0]}.{k[1]}", timing[k[0]].period_ns,
                                    timing[k[0]].response_ns, cost, prio[k]))
        res = analyse_bus(bus.name, bus.policy.value, ms, bus.bandwidth_bps, bus.latency_ns)
        results.append(res)
        for k, m in zip(keys, res.messages, strict=True):
            delivery[k] = Delivery(m.delivery_ns, m.cost_ns + bus.latency_ns, bus.name)
    return tuple(results), delivery


def producer_timing(app: Application, c: Connection, timing: dict[str, ProcTiming],
                    delivery: dict[tuple[str, str, str], Delivery]) -> dict[str, ProcTiming]:
    """``timing`` with the producer of ``c`` as the consumer sees it across the network
    (unchanged for a connection within one processor, or without bus and skew)."""
    eps = app.clock_skew_ns
    if app.processor_of(c.src_process) == app.processor_of(c.dst_process):
        return timing
    d = delivery.get(stream_key(c)) if c.bus is not None else None
    if d is None and eps == 0:
        return timing
    prod = timing[c.src_process]
    if d is not None:
        latest = None if d.max_ns is None else d.max_ns + eps
        earliest = max(0, prod.best_exec_ns + d.min_ns - eps)
    else:
        latest = None if prod.response_ns is None else prod.response_ns + eps
        earliest = max(0, prod.best_exec_ns - eps)
    if latest is None:
        seen = ProcTiming(prod.period_ns, prod.deadline_ns, prod.offset_ns, prod.best_exec_ns,
                          None)
    elif c.timing is Timing.DELAYED:
        seen = ProcTiming(prod.period_ns, max(prod.deadline_ns, latest), prod.offset_ns,
                          prod.best_exec_ns, prod.response_ns)
    else:
        seen = ProcTiming(prod.period_ns, prod.deadline_ns, prod.offset_ns,
                          min(earliest, latest), latest)
    return {**timing, c.src_process: seen}
