"""Runtime clocks: the real one (``CLOCK_MONOTONIC``) and a virtual one for exact,
deterministic runs.

Waiting for a release (chosen by measurement, ``bench/bench_runtime.py`` and
``docs/runtime.md``): ``wait="sleep"`` (the default) blocks in ``clock_nanosleep`` (what
``time.sleep`` uses on Linux) -- the dispatcher coroutine has nothing else to let run
while it waits, and this wakes closest to the release; ``wait="select"`` awaits an
asyncio timer on a ``select``-based loop (microsecond timeouts; for a loop shared with
other coroutines); ``wait="epoll"`` is asyncio's default loop, for comparison only (it
rounds timeouts up to whole milliseconds and wakes 0.5-1.3 ms late). An optional final
busy-wait of ``spin_ns`` before the release absorbs the remaining wake-up latency.

Execution time is CPU time of the calling thread (``CLOCK_THREAD_CPUTIME_ID``), so time
spent preempted is not charged to a job.
"""

from __future__ import annotations

import asyncio
import selectors
import time

__all__ = ["WAITS", "Clock", "RealClock", "VirtualClock", "latency_qos", "new_event_loop"]


def new_event_loop(wait: str = "select") -> asyncio.AbstractEventLoop:
    """An asyncio loop whose timeouts have microsecond resolution (``wait="epoll"``:
    asyncio's default, millisecond timeouts)."""
    if wait == "epoll":
        return asyncio.new_event_loop()
    return asyncio.SelectorEventLoop(selectors.SelectSelector())


class Clock:
    """Interface of the runtime clocks (ns since the run's epoch)."""

    virtual = False

    def now(self) -> int:
        raise NotImplementedError

    def cpu(self) -> int:
        raise NotImplementedError

    async def sleep_until(self, t_ns: int) -> None:
        raise NotImplementedError

    def advance(self, ns: int) -> None:
        """Virtual clock only: charge ``ns`` of execution."""


WAITS = ("sleep", "select", "epoll")


class RealClock(Clock):
    def __init__(self, epoch_ns: int, spin_ns: int = 0, wait: str = "sleep") -> None:
        self.epoch_ns = epoch_ns
        """``time.monotonic_ns()`` at the run's time 0."""
        self.spin_ns = spin_ns
        self.wait = wait

    def now(self) -> int:
        return time.monotonic_ns() - self.epoch_ns

    def cpu(self) -> int:
        return time.thread_time_ns()

    async def sleep_until(self, t_ns: int) -> None:
        if self.wait == "sleep":
            self.sleep_until_blocking(t_ns)
            return
        target = t_ns + self.epoch_ns
        delay = target - self.spin_ns - time.monotonic_ns()
        if delay > 0:
            await asyncio.sleep(delay / 1e9)
        if self.spin_ns:
            while time.monotonic_ns() < target:
                pass

    def sleep_until_blocking(self, t_ns: int) -> None:
        """Same wait without an event loop (``clock_nanosleep`` + spin)."""
        target = t_ns + self.epoch_ns
        delay = target - self.spin_ns - time.monotonic_ns()
        if delay > 0:
            time.sleep(delay / 1e9)
        if self.spin_ns:
            while time.monotonic_ns() < target:
                pass


class VirtualClock(Clock):
    """Time advances only by waiting and by the execution charged to nodes."""

    virtual = True

    def __init__(self) -> None:
        self._now = 0

    def now(self) -> int:
        return self._now

    def cpu(self) -> int:
        return self._now

    async def sleep_until(self, t_ns: int) -> None:
        if t_ns > self._now:
            self._now = t_ns

    def advance(self, ns: int) -> None:
        self._now += ns


class latency_qos:
    """Hold ``/dev/cpu_dma_latency`` at 0 while running (as ``cyclictest`` does): the CPU
    idle governor then polls instead of halting, so an idle CPU wakes for a release in
    tens of microseconds instead of hundreds (on a virtual machine, waking a halted
    virtual CPU is the largest part of release lateness). Released on exit; a no-op
    without the permission."""

    def __init__(self, enabled: bool = True) -> None:
        self.enabled = enabled
        self.fd: int | None = None

    def __enter__(self) -> bool:
        if not self.enabled:
            return False
        import os
        import struct

        try:
            self.fd = os.open("/dev/cpu_dma_latency", os.O_WRONLY)
            os.write(self.fd, struct.pack("i", 0))
            return True
        except OSError:
            self.fd = None
            return False

    def __exit__(self, *exc: object) -> None:
        if self.fd is not None:
            import os

            os.close(self.fd)
            self.fd = None
