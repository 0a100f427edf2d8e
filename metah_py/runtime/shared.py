"""The memory the rate groups of a process-isolated run share (one anonymous ``mmap``
made before the forks): the buffers of :mod:`.plan`, the mode log, and per group a
status record and a job-record ring; per processor the EDF ranker's progress."""

from __future__ import annotations

import struct
import time
from dataclasses import dataclass

from metah_py.runtime.channels import ModeLog
from metah_py.runtime.plan import MemoryPlan, plan_memory
from metah_py.runtime.records import RecordRing
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["DRAIN_NS", "EXIT_RESTART", "MODE_GUARD_NS", "RANK_LEAD_NS", "Shared", "St", "layout"]

EXIT_RESTART = 75
_STATUS = struct.Struct("<qqqqqqqqqq")
"""Per group: pid, restarts, last job index, current job deadline (or -1 idle), demoted,
kills by the backstop, crashes, ready, deadline the EDF ranker last ranked it by, unused."""
_CTRL = struct.Struct("<qq")  # stop, epoch (CLOCK_MONOTONIC ns; 0 until every group is ready)
_RANK = struct.Struct("<qq")  # per processor: ranked through (ns), requests
class St:
    """Fields of a group's status record (``Shared.status(g)[St.X]``)."""

    PID = 0
    RESTARTS = 1
    LAST_JOB = 2
    """Index of the last job started."""
    DEADLINE = 3
    """Absolute deadline of the job in progress, -1 when idle."""
    DEMOTED = 4
    KILLS = 5
    """Kills by the RLIMIT_RTTIME backstop."""
    CRASHES = 6
    READY = 7
    """Built and waiting for the epoch."""
    RANKED_BY = 8
    """The deadline the EDF ranker last ranked the group by."""


DRAIN_NS = 50_000_000
MODE_GUARD_NS = 2_000_000
RANK_LEAD_NS = 200_000
"""The EDF ranker ranks each release instant this long before it."""


def _ring_capacity(period_ns: int) -> int:
    per_drain = -(-4 * DRAIN_NS // period_ns)
    return max(256, min(65_536, 8 * per_drain))


@dataclass
class Shared:
    mem: memoryview
    plan: MemoryPlan
    log: ModeLog
    rings: list[RecordRing]

    def status(self, g: int) -> tuple[int, ...]:
        base, _ = self.plan.extra[f"status{g}"]
        return tuple(int(x) for x in _STATUS.unpack_from(self.mem, base))

    def set_status(self, g: int, field: int, value: int) -> None:
        base, _ = self.plan.extra[f"status{g}"]
        struct.pack_into("<q", self.mem, base + 8 * field, value)

    def stopped(self) -> bool:
        base, _ = self.plan.extra["ctrl"]
        return bool(_CTRL.unpack_from(self.mem, base)[0])

    def stop(self) -> None:
        base, _ = self.plan.extra["ctrl"]
        struct.pack_into("<q", self.mem, base, 1)

    def epoch(self) -> int:
        base, _ = self.plan.extra["ctrl"]
        return int(_CTRL.unpack_from(self.mem, base)[1])

    def set_epoch(self, t: int) -> None:
        base, _ = self.plan.extra["ctrl"]
        struct.pack_into("<q", self.mem, base + 8, t)

    def wait_epoch(self) -> int:
        while True:
            e = self.epoch()
            if e:
                return e
            time.sleep(0.001)

    def ranked(self, cpu: int) -> int:
        base, _ = self.plan.extra[f"rank{cpu}"]
        return int(_RANK.unpack_from(self.mem, base)[0])

    def set_ranked(self, cpu: int, t: int) -> None:
        base, _ = self.plan.extra[f"rank{cpu}"]
        struct.pack_into("<q", self.mem, base, t)


def layout(app: ApplicationSpec, message_bytes: int) -> tuple[MemoryPlan, list[int]]:
    caps = [_ring_capacity(p.period_ns) for p in app.processes]
    extra: dict[str, int] = {"ctrl": _CTRL.size}
    for g, p in enumerate(app.processes):
        n_in = sum(1 for c in app.connections if c.dst_process == p.name and not c.is_event)
        n_ev = sum(1 for c in app.connections if c.dst_process == p.name and c.is_event)
        extra[f"ring{g}"] = RecordRing.size(caps[g], len(p.nodes), n_in, n_ev)
        extra[f"status{g}"] = _STATUS.size
    for k in range(len(app.processors)):
        extra[f"rank{k}"] = _RANK.size
    return plan_memory(app, "process", message_bytes, extra), caps
