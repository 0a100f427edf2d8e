"""The EDF ranker of a process-isolated run (one per EDF processor): a process above every
rate group that re-ranks the groups' ``SCHED_FIFO`` priorities by the absolute deadline of
their current job just before every release instant, so that the kernel runs
earliest-deadline-first (``docs/runtime.md``, "Isolation and preemption")."""

from __future__ import annotations

import contextlib
import os
import select
import signal

from metah_py.runtime import realtime
from metah_py.runtime.api import RunOptions
from metah_py.runtime.clock import RealClock
from metah_py.runtime.shared import RANK_LEAD_NS, Shared, St
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["ranker"]


def ranker(app: ApplicationSpec, k: int, core: int | None, shared: Shared, end: int,
           wake_fd: int, fifo_ok: bool,
           opts: RunOptions) -> None:  # pragma: no cover - child process
    """Main of the ranker process of processor ``k`` (never returns)."""
    code = 0
    try:
        signal.signal(signal.SIGINT, signal.SIG_IGN)
        _rank_loop(app, k, core, shared, shared.wait_epoch(), end, wake_fd, fifo_ok, opts)
    except BaseException:
        code = 70
    os._exit(code)


def _rank_loop(app: ApplicationSpec, k: int, core: int | None, shared: Shared, epoch: int,
               end: int, wake_fd: int, fifo_ok: bool,
               opts: RunOptions) -> None:  # pragma: no cover - child process
    """Re-rank the FIFO priorities of processor ``k``'s groups by absolute deadline just
    before each release instant (earliest deadline = highest priority; ties by the
    analysed order), and whenever a group asks (its job changed)."""
    cpu = app.processors[k]
    members = [g for g, p in enumerate(app.processes) if p.processor == cpu.name]
    if core is not None:
        realtime.pin({core})
    if fifo_ok:
        realtime.set_fifo(realtime.RANKER_PRIORITY)
    lead = RANK_LEAD_NS
    clock = RealClock(epoch)
    current: dict[int, int] = {}

    def next_release(after: int) -> int | None:
        best = None
        for g in members:
            p = app.processes[g]
            j = max(0, -(-(after - p.offset_ns) // p.period_ns))
            t = p.offset_ns + j * p.period_ns
            if t < opts.duration_ns and (best is None or t < best):
                best = t
        return best

    def rank(at: int) -> None:
        keys = []
        for g in members:
            p = app.processes[g]
            st = shared.status(g)
            if st[St.DEMOTED]:  # demoted (over budget): leave it in the background
                continue
            busy = st[St.DEADLINE]
            released = (at - p.offset_ns) >= 0 and (at - p.offset_ns) % p.period_ns == 0
            if busy >= 0:
                key = busy
            elif released:
                key = at + p.deadline_ns
            else:
                j = max(0, -(-(at - p.offset_ns) // p.period_ns))
                key = p.offset_ns + j * p.period_ns + p.deadline_ns
            keys.append((key, p.rank, g))
            shared.set_status(g, St.RANKED_BY, key)
        keys.sort()
        n = len(members)
        for pos, (_, _, g) in enumerate(keys):
            prio = realtime.FIFO_BASE + (n - pos)
            pid = shared.status(g)[St.PID]
            if (pid > 0 and fifo_ok and current.get(pid) != prio
                    and realtime.set_fifo(prio, pid)):
                current[pid] = prio
        shared.set_ranked(k, at)

    def latest_release(at: int) -> int:
        best = -1
        for g in members:
            p = app.processes[g]
            if at >= p.offset_ns:
                best = max(best, p.offset_ns + (at - p.offset_ns) // p.period_ns * p.period_ns)
        return best

    t = next_release(0)
    while True:
        now = clock.now()
        if now > end or (shared.stopped() and (t is None or t >= now)):
            break
        target = None if t is None else t - lead
        timeout = 0.05 if target is None else max(0.0, (target - now) / 1e9)
        ready, _, _ = select.select([wake_fd], [], [], min(timeout, 0.05))
        if ready:
            with contextlib.suppress(OSError):
                os.read(wake_fd, 4096)
            rank(max(shared.ranked(k), latest_release(clock.now())))
            continue
        if t is not None and clock.now() >= t - lead:
            rank(t)
            t = next_release(t + 1)
        elif (t is None and clock.now() > opts.duration_ns
              and all(shared.status(g)[St.DEADLINE] < 0 for g in members)):
            break  # no releases left and every group idle (until then: serve requests)
