"""The memory plan of a run: which buffers exist, how many slots each has, where they
live in the one block that the rate groups share (``docs/runtime.md``, "Buffers").

Sizes come from the analysis (:class:`~metah_py.runtime.spec.ConnectionSpec`): ``slots``
is what a copy taken at the consumer's dispatch instant needs (MetaH's executive copies
at dispatch). Here each consumer resolves its inputs by their stamps when its job
*starts*, which can be up to ``delay = max(D_c, R_c)`` after its release (``R_c``: the
consumer's analysed worst-case response for this isolation; ``2 D_c`` if unbounded). By
then the producer may have written every job released up to that instant, so a data port
keeps ``max(slots, ceil((D_p + delay) / T_p) + 1)`` values (job ``j`` in slot
``j mod K``: the value due at the consumer's release, ``floor((a - O_p - D_p) / T_p)``,
is overwritten only by job ``j + K``, released after ``a + delay``).
A value that was nevertheless overwritten before a late consumer read it is detected
(stamped slots) and reported, never replaced silently.
"""

from __future__ import annotations

from dataclasses import dataclass, field

from metah_py.runtime.channels import Arena, DataChannel, EventQueue, ModeLog
from metah_py.runtime.spec import ApplicationSpec, ConnectionSpec, ProcessSpec

__all__ = ["DataInput", "EventInput", "EventOutput", "MemoryPlan", "OutPort", "plan_memory"]


def _ceil(a: int, b: int) -> int:
    return -(-a // b)


@dataclass
class OutPort:
    process: int
    port: str
    slots: int
    base: int = 0
    channel: DataChannel | None = None


@dataclass
class DataInput:
    process: int
    port: str
    connection: ConnectionSpec
    producer: int
    out: OutPort


@dataclass
class EventInput:
    process: int
    port: str
    connection: ConnectionSpec
    producer: int
    ring: int
    capacity: int
    base: int = 0
    queue: EventQueue | None = None


@dataclass
class EventOutput:
    process: int
    port: str
    queues: list[EventInput] = field(default_factory=list)


@dataclass
class MemoryPlan:
    size: int
    message_bytes: int
    outs: list[OutPort]
    data_inputs: list[DataInput]
    event_inputs: list[EventInput]
    event_outputs: list[EventOutput]
    mode_log_base: int
    extra: dict[str, tuple[int, int]] = field(default_factory=dict)
    """Named regions for the isolation layer (records, group status)."""

    def bind(self, mem: memoryview) -> ModeLog:
        """Create the channel objects over ``mem``; the mode log."""
        for o in self.outs:
            o.channel = DataChannel(mem, o.base, o.slots, self.message_bytes)
        for e in self.event_inputs:
            e.queue = EventQueue(mem, e.base, e.ring, self.message_bytes)
        return ModeLog(mem, self.mode_log_base)

    def clear(self, log: ModeLog, initial_mode: int) -> None:
        for o in self.outs:
            assert o.channel is not None
            o.channel.clear()
        for e in self.event_inputs:
            assert e.queue is not None
            e.queue.clear()
        log.clear(initial_mode)


def _delay(app: ApplicationSpec, consumer: ProcessSpec, isolation: str) -> int:
    worst = consumer.deadline_ns
    for a in app.analysis:
        if a.isolation != isolation:
            continue
        ap = a.of(consumer.name)
        if ap is None:
            continue
        worst = max(worst, 2 * consumer.deadline_ns if ap.response_ns is None
                    else ap.response_ns)
    return worst


def plan_memory(app: ApplicationSpec, isolation: str, message_bytes: int,
                extra: dict[str, int] | None = None) -> MemoryPlan:
    """Lay out every buffer of ``app`` (see the module docstring)."""
    arena = Arena(0)
    outs: dict[tuple[int, str], OutPort] = {}
    data_inputs: list[DataInput] = []
    event_inputs: list[EventInput] = []
    event_outputs: dict[tuple[int, str], EventOutput] = {}
    for c in app.connections:
        pi, ci = app.index(c.src_process), app.index(c.dst_process)
        prod, cons = app.processes[pi], app.processes[ci]
        delay = _delay(app, cons, isolation)
        if c.is_event:
            per_window = _ceil(prod.deadline_ns + delay, prod.period_ns) + 1
            capacity = c.queue_capacity or per_window
            ring = max(8, 2 * (capacity + per_window))
            ev = EventInput(ci, c.dst_port, c, pi, ring, capacity)
            event_inputs.append(ev)
            event_outputs.setdefault((pi, c.src_port), EventOutput(pi, c.src_port)).queues \
                .append(ev)
            continue
        need = max(c.slots, _ceil(prod.deadline_ns + delay, prod.period_ns) + 1)
        out = outs.get((pi, c.src_port))
        if out is None:
            out = outs[(pi, c.src_port)] = OutPort(pi, c.src_port, need)
        out.slots = max(out.slots, need)
        data_inputs.append(DataInput(ci, c.dst_port, c, pi, out))
    for o in outs.values():
        o.base, _ = arena.take(DataChannel.size(o.slots, message_bytes))
    for e in event_inputs:
        e.base, _ = arena.take(EventQueue.size(e.ring, message_bytes))
    log_base, _ = arena.take(ModeLog.size())
    regions = {name: arena.take(n) for name, n in (extra or {}).items()}
    return MemoryPlan(max(arena.used, 64), message_bytes, list(outs.values()), data_inputs,
                      event_inputs, list(event_outputs.values()), log_base, regions)
