"""What the runtime records per job, and the ring that carries records out of a rate
group's OS process to the host.

One :class:`JobRecord` per released job (and per skipped release). Times are integer ns
since the run's epoch on the runtime clock (``CLOCK_MONOTONIC``, or the virtual clock).
"""

from __future__ import annotations

import struct
from typing import NamedTuple

__all__ = ["Flag", "JobRecord", "RecordRing"]


class Flag:
    """Bits of :attr:`JobRecord.flags`."""

    MISSED = 1
    """Completed after its absolute deadline (or never completed before the run ended)."""
    OVERRUN = 2
    """Ran past its declared execution time (sum of its active nodes' worst cases)."""
    SKIPPED = 4
    """Not run: ``skip_next`` after an overrun or a miss of the previous job."""
    ABORTED = 8
    """Stopped before its last node (restart policy, exception, or the run's end)."""
    EXCEPTION = 16
    """A node raised."""
    STALE = 32
    """Some input that should have been visible had not arrived (its producer was late)."""
    OVERWRITTEN = 64
    """Some input value was overwritten before this job read it (buffer too small for how
    late this job started)."""
    UNFINISHED = 128
    """Still unfinished when the run ended."""
    RESTARTED = 256
    """The process was restarted after this job (``on_overrun => restart``)."""
    DEMOTED = 512
    """Ran out of budget and finished at background priority (process isolation)."""
    LOST_EVENTS = 1024
    """Some event of this job did not fit the consumer's buffer ring and was lost."""
    EXTRA_EVENTS = 2048
    """Emitted more than one event on a port (the analysis assumes one per job)."""
    NODE_OVER = 4096
    """Some node ran past its own declared time."""
    DROPPED = 8192
    """Some event queue overflowed when this job took its events (overflow policy
    applied)."""
    OVERFLOW_ERROR = 16384
    """A queue with ``overflow => error`` overflowed."""


class JobRecord(NamedTuple):
    process: int
    """Index in the application's processes."""
    job: int
    release_ns: int
    seen_ns: int
    """When the runtime handled the release (woke for it, or reached a node boundary)."""
    start_ns: int
    """Start of the first node (-1: never started)."""
    end_ns: int
    """Completion, after the outputs were published (-1: never completed)."""
    exec_ns: int
    """Sum of the nodes' execution times (CPU time, plus remote device call time)."""
    overhead_ns: int
    """Runtime work of this job outside the nodes (inputs, outputs, bookkeeping; CPU)."""
    mode: int
    flags: int
    nodes_ns: tuple[int, ...]
    """Per node of the process (declaration order); -1 for a node that did not run."""
    inputs: tuple[int, ...]
    """Per data input (the process's connections in declaration order): the producer job
    whose value was read, -1 for none."""
    stale: int
    """Bit ``i``: data input ``i`` was stale."""
    events: tuple[int, ...]
    """Per event input: events delivered to this job."""
    dropped: int
    """Events dropped by overflow policies when this job took its events."""

    @property
    def response_ns(self) -> int | None:
        return None if self.end_ns < 0 else self.end_ns - self.release_ns

    @property
    def lateness_ns(self) -> int:
        return self.seen_ns - self.release_ns


class RecordRing:
    """A single-producer single-consumer ring of fixed-size records in shared memory.

    Layout: ``written u64, read u64, lost u64`` then ``capacity`` records. The producer
    never overwrites an unread record: when full it counts the record as lost (the
    host's statistics then say so)."""

    _HDR = struct.Struct("<qqq")
    _FIXED = struct.Struct("<qqqqqqqqqqq")  # job .. dropped: see pack()

    def __init__(self, mem: memoryview, base: int, capacity: int, n_nodes: int,
                 n_inputs: int, n_events: int) -> None:
        self.mem = mem
        self.base = base
        self.capacity = capacity
        self.var = struct.Struct(f"<{n_nodes + n_inputs + n_events}q")
        self.n = (n_nodes, n_inputs, n_events)
        self.stride = self._FIXED.size + self.var.size

    @classmethod
    def size(cls, capacity: int, n_nodes: int, n_inputs: int, n_events: int) -> int:
        return 64 + capacity * (cls._FIXED.size + 8 * (n_nodes + n_inputs + n_events))

    def clear(self) -> None:
        self._HDR.pack_into(self.mem, self.base, 0, 0, 0)

    def push(self, r: JobRecord) -> None:
        w, rd, lost = self._HDR.unpack_from(self.mem, self.base)
        if w - rd >= self.capacity:
            struct.pack_into("<q", self.mem, self.base + 16, lost + 1)
            return
        off = self.base + 64 + (w % self.capacity) * self.stride
        self._FIXED.pack_into(self.mem, off, r.job, r.release_ns, r.seen_ns, r.start_ns,
                              r.end_ns, r.exec_ns, r.overhead_ns, r.mode, r.flags, r.stale,
                              r.dropped)
        self.var.pack_into(self.mem, off + self._FIXED.size, *r.nodes_ns, *r.inputs,
                           *r.events)
        struct.pack_into("<q", self.mem, self.base, w + 1)

    def drain(self, process: int) -> list[JobRecord]:
        w, rd, _ = self._HDR.unpack_from(self.mem, self.base)
        out = []
        nn, ni, _ = self.n
        while rd < w:
            off = self.base + 64 + (rd % self.capacity) * self.stride
            (job, release, seen, start, end, exe, ovh, mode, flags, stale,
             dropped) = self._FIXED.unpack_from(self.mem, off)
            var = self.var.unpack_from(self.mem, off + self._FIXED.size)
            out.append(JobRecord(process, job, release, seen, start, end, exe, ovh, mode,
                                 flags, tuple(var[:nn]), tuple(var[nn:nn + ni]), stale,
                                 tuple(var[nn + ni:]), dropped))
            rd += 1
        struct.pack_into("<q", self.mem, self.base + 8, rd)
        return out

    def lost(self) -> int:
        return int(self._HDR.unpack_from(self.mem, self.base)[2])
