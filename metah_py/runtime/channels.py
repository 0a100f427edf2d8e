"""Stamped port buffers: data slots, event queues and the mode log, over one memory block.

The same code runs in one interpreter (the block is a ``bytearray``) and across OS
processes (the block is an anonymous shared ``mmap`` made before the rate groups fork),
so the semantics cannot differ between the two.

Every published value or event carries the producer's job index, its release time and
its *visibility* instant (release + deadline for delayed connections); consumers select
by these stamps, never by arrival order (``docs/runtime.md``). Each slot is guarded by a
sequence lock: the writer makes the sequence odd, writes, makes it even; a reader that
sees an odd sequence treats the slot as *not available* rather than spinning (on one
core a spinning high-priority reader would starve the writer it waits for), and retries
only when the sequence changed under it (the writer finished in between).

Layout of a data slot (little endian): ``seq u64, job i64, release i64, visible i64,
origin i64, length u32, pad u32``, then the pickled value. ``origin`` is the job that
last assigned the port (a job that does not assign republishes the previous value).
"""

from __future__ import annotations

import struct
from collections.abc import Iterator
from dataclasses import dataclass

__all__ = ["Arena", "DataChannel", "EventQueue", "MessageTooLarge", "ModeLog", "Slot"]

_SEQ = struct.Struct("<Q")
_HEAD = struct.Struct("<qqqqI4x")  # job, release, visible, origin, length
_SLOT_HEAD = _SEQ.size + _HEAD.size  # 48
_Q = struct.Struct("<q")


def _align(n: int, a: int = 64) -> int:
    return -(-n // a) * a


class MessageTooLarge(Exception):
    """A value pickles to more bytes than a slot holds."""


class Arena:
    """Hands out aligned, non-overlapping regions of one memory block."""

    def __init__(self, size: int) -> None:
        self.size = size
        self.used = 0

    def take(self, n: int) -> tuple[int, int]:
        start = _align(self.used)
        self.used = start + n
        return start, n


@dataclass(frozen=True, slots=True)
class Slot:
    job: int
    release_ns: int
    visible_ns: int
    origin: int
    payload: bytes


class _Slots:
    """``count`` seqlocked slots of ``capacity`` payload bytes at ``base``."""

    def __init__(self, mem: memoryview, base: int, count: int, capacity: int) -> None:
        self.mem = mem
        self.base = base
        self.count = count
        self.capacity = capacity
        self.stride = _align(_SLOT_HEAD + capacity, 8)

    @staticmethod
    def size(count: int, capacity: int) -> int:
        return count * _align(_SLOT_HEAD + capacity, 8)

    def clear(self) -> None:
        for i in range(self.count):
            off = self.base + i * self.stride
            _SEQ.pack_into(self.mem, off, 0)
            _HEAD.pack_into(self.mem, off + _SEQ.size, -1, 0, 0, -1, 0)

    def write(self, i: int, job: int, release: int, visible: int, origin: int,
              payload: bytes) -> None:
        if len(payload) > self.capacity:
            raise MessageTooLarge(f"{len(payload)} bytes > {self.capacity} per message")
        mem, off = self.mem, self.base + i * self.stride
        (seq,) = _SEQ.unpack_from(mem, off)
        _SEQ.pack_into(mem, off, seq + 1)  # odd: being written
        _HEAD.pack_into(mem, off + _SEQ.size, job, release, visible, origin, len(payload))
        start = off + _SLOT_HEAD
        mem[start:start + len(payload)] = payload
        _SEQ.pack_into(mem, off, seq + 2)

    def read(self, i: int) -> Slot | None:
        """The slot's content, or ``None`` if empty or being written."""
        mem, off = self.mem, self.base + i * self.stride
        for _ in range(8):
            (s1,) = _SEQ.unpack_from(mem, off)
            if s1 & 1:
                return None
            job, release, visible, origin, n = _HEAD.unpack_from(mem, off + _SEQ.size)
            if job < 0:
                return None
            start = off + _SLOT_HEAD
            payload = bytes(mem[start:start + min(n, self.capacity)])
            (s2,) = _SEQ.unpack_from(mem, off)
            if s1 == s2:
                return Slot(job, release, visible, origin, payload)
        return None

    def job_at(self, i: int) -> int | None:
        """Just the job stamp of slot ``i`` (``None``: empty or being written)."""
        mem, off = self.mem, self.base + i * self.stride
        (s1,) = _SEQ.unpack_from(mem, off)
        if s1 & 1:
            return None
        (job,) = _Q.unpack_from(mem, off + _SEQ.size)
        return None if job < 0 else int(job)


class DataChannel:
    """The values of one data out port: a ring of ``slots`` in publication order, one
    writer (the producer), any number of readers (its consumers).

    The writer overwrites the slot holding the *oldest* job (an empty one first), so the
    ring keeps the last ``slots`` publications whatever their job indices; readers find
    a job by its stamp. (Placing job ``j`` in slot ``j mod slots`` is the same ring while
    the producer runs every period, but breaks when it does not: after a mode in which
    the producer did not run, its first job can land on the slot of the value that is
    still the visible one, and consumers read an older value, flagged stale and
    overwritten, although nobody was late.) The buffer analysis sizes ``slots`` for a
    producer that runs every period; skipped jobs only mean fewer publications since
    any value a consumer may still want, so that size stays enough.
    """

    def __init__(self, mem: memoryview, base: int, slots: int, capacity: int) -> None:
        self.slots = _Slots(mem, base, slots, capacity)

    @staticmethod
    def size(slots: int, capacity: int) -> int:
        return _Slots.size(slots, capacity)

    def clear(self) -> None:
        self.slots.clear()

    def publish(self, job: int, release: int, visible: int, origin: int,
                payload: bytes) -> None:
        """Write job ``job``'s value over the oldest slot (an empty one first, the same
        job's slot if it is there); a job older than every kept one is dropped (a late
        duplicate from a network link)."""
        slots = self.slots
        target: int | None = None
        oldest, oldest_i = None, 0
        for i in range(slots.count):
            stamp = slots.job_at(i)  # only this writer writes: None means empty
            if stamp is None or stamp == job:
                target = i
                break
            if oldest is None or stamp < oldest:
                oldest, oldest_i = stamp, i
        if target is None:
            if oldest is not None and job < oldest:
                return
            target = oldest_i
        slots.write(target, job, release, visible, origin, payload)

    def get(self, job: int) -> tuple[str, Slot | None]:
        """``("ok", slot)`` if job ``job`` is there; ``("overwritten", None)`` if every
        slot holds a newer job (it was published and replaced); ``("missing", None)``
        otherwise (not published yet, or being written)."""
        slots = self.slots
        newer = 0
        for i in range(slots.count):
            stamp = slots.job_at(i)
            if stamp == job:
                slot = slots.read(i)
                if slot is not None and slot.job == job:
                    return "ok", slot
                return "missing", None  # being rewritten under us
            if stamp is not None and stamp > job:
                newer += 1
        return ("overwritten", None) if newer == slots.count else ("missing", None)

    def newest(self, below: int | None = None) -> Slot | None:
        """The slot with the largest job (``< below`` if given)."""
        best: Slot | None = None
        for i in range(self.slots.count):
            stamp = self.slots.job_at(i)
            if stamp is None or (below is not None and stamp >= below):
                continue
            if best is not None and stamp <= best.job:
                continue
            slot = self.slots.read(i)
            if (slot is not None and (below is None or slot.job < below)
                    and (best is None or slot.job > best.job)):
                best = slot
        return best


class EventQueue:
    """Events of one connection: a ring of ``ring`` entries plus two counters (written
    by the producer, consumed by the consumer). Entry ``n`` (0, 1, ...) lives in slot
    ``n mod ring`` and carries its own ``n`` (in the ``origin`` field), so a reader
    detects a lapped or not-yet-written entry without trusting the counters' timing.
    A full ring refuses new events (counted as lost, never silently)."""

    _COUNTERS = struct.Struct("<qqq")  # written, consumed, lost

    def __init__(self, mem: memoryview, base: int, ring: int, capacity: int) -> None:
        self.mem = mem
        self.base = base
        self.ring = ring
        self.entries = _Slots(mem, base + 64, ring, capacity)

    @staticmethod
    def size(ring: int, capacity: int) -> int:
        return 64 + _Slots.size(ring, capacity)

    def clear(self) -> None:
        self._COUNTERS.pack_into(self.mem, self.base, 0, 0, 0)
        self.entries.clear()

    def _counters(self) -> tuple[int, int, int]:
        w, r, lost = self._COUNTERS.unpack_from(self.mem, self.base)
        return int(w), int(r), int(lost)

    def push(self, job: int, release: int, visible: int, payload: bytes) -> bool:
        """Append one event; ``False`` (and counted) if the ring is full."""
        w, r, lost = self._counters()
        if w - r >= self.ring:
            _Q.pack_into(self.mem, self.base + 16, lost + 1)
            return False
        self.entries.write(w % self.ring, job, release, visible, w, payload)
        _Q.pack_into(self.mem, self.base, w + 1)
        return True

    def take(self, visible_by: int | None, released_by: int | None = None) -> list[Slot]:
        """Remove and return, oldest first, the leading events with ``visible <=
        visible_by`` (and ``release <= released_by`` when given); ``None`` bounds take
        every event written."""
        w, r, _ = self._counters()
        out: list[Slot] = []
        while r < w:
            slot = self.entries.read(r % self.ring)
            if slot is None or slot.origin != r:
                break
            if visible_by is not None and slot.visible_ns > visible_by:
                break
            if released_by is not None and slot.release_ns > released_by:
                break
            out.append(slot)
            r += 1
        _Q.pack_into(self.mem, self.base + 8, r)
        return out

    def lost(self) -> int:
        return self._counters()[2]


class ModeLog:
    """Mode switches in time order, with a sequence lock. Entry 0 is the initial mode at
    time ``-inf``; :meth:`mode_at` is what every dispatcher asks.

    Each raw entry is ``(t_ns, mode, tag)``: a switch (``mode >= 0``) at its request
    instant ``t_ns`` following declared transition ``tag`` (the asynchronous protocol
    with periodicity, ``docs/runtime.md`` "Modes"), or ``tag == -1``: a synchronous
    switch at ``t_ns`` (a model without declared transitions). ``mode < 0`` records a
    refused request (``-1 - target``; ``tag``: the mode it was asked from), which no
    dispatcher sees: it is reported."""

    _ENTRY = struct.Struct("<qqq")
    MAX = 4096
    """Entries (switches and refused requests): a long mission that loops through its
    states changes modes often (4096 x 24 bytes of shared memory)."""

    def __init__(self, mem: memoryview, base: int) -> None:
        self.mem = mem
        self.base = base
        self._seq = -1
        self._cache: list[tuple[int, int]] = []
        self._raw: list[tuple[int, int, int]] = []

    @classmethod
    def size(cls) -> int:
        return 16 + cls.MAX * cls._ENTRY.size

    def clear(self, initial: int) -> None:
        _SEQ.pack_into(self.mem, self.base, 0)
        _Q.pack_into(self.mem, self.base + 8, 1)
        self._ENTRY.pack_into(self.mem, self.base + 16, -(1 << 62), initial, -1)

    def version(self) -> int:
        """Changes whenever a writer adds an entry."""
        (s0,) = _SEQ.unpack_from(self.mem, self.base)
        return int(s0)

    def raw(self) -> list[tuple[int, int, int]]:
        """Every entry ``(t_ns, mode, tag)``, refused requests included."""
        self.entries()
        return self._raw

    def entries(self) -> list[tuple[int, int]]:
        """The switches ``(t_ns, mode)``, oldest first (cached until a writer changes the
        log)."""
        (s0,) = _SEQ.unpack_from(self.mem, self.base)
        if s0 == self._seq:
            return self._cache
        for _ in range(64):
            (s1,) = _SEQ.unpack_from(self.mem, self.base)
            if s1 & 1:
                continue
            (n,) = _Q.unpack_from(self.mem, self.base + 8)
            out = [self._ENTRY.unpack_from(self.mem, self.base + 16 + k * self._ENTRY.size)
                   for k in range(min(n, self.MAX))]
            (s2,) = _SEQ.unpack_from(self.mem, self.base)
            if s1 == s2:
                self._raw = [(int(t), int(m), int(g)) for t, m, g in out]
                self._cache = [(t, m) for t, m, _ in self._raw if m >= 0]
                self._seq = s1
                return self._cache
        raise RuntimeError("mode log kept changing while read")

    def switches(self) -> list[tuple[int, int, int]]:
        """The switches ``(t_ns, mode, tag)`` (no refused requests)."""
        self.entries()
        return [e for e in self._raw if e[1] >= 0]

    def append(self, t_ns: int, mode: int, tag: int = -1) -> bool:
        """Add an entry (a switch: ``t_ns`` not before the last one); ``False`` if the log
        is full."""
        (n,) = _Q.unpack_from(self.mem, self.base + 8)
        if n >= self.MAX:
            return False
        (seq,) = _SEQ.unpack_from(self.mem, self.base)
        _SEQ.pack_into(self.mem, self.base, seq + 1)
        self._ENTRY.pack_into(self.mem, self.base + 16 + n * self._ENTRY.size, t_ns, mode,
                              tag)
        _Q.pack_into(self.mem, self.base + 8, n + 1)
        _SEQ.pack_into(self.mem, self.base, seq + 2)
        return True

    def mode_at(self, t_ns: int) -> int:
        entries = self.entries()
        if len(entries) == 1:
            return entries[0][1]
        mode = 0
        for t, m in entries:
            if t <= t_ns:
                mode = m
            else:
                break
        return mode

    def segments(self) -> Iterator[tuple[int, int]]:
        """``(start, mode)`` pairs, the last one open-ended."""
        yield from self.entries()
