"""Synthetic node implementations: CPU load of a declared size.

``metah run --synthetic`` replaces every node by a busy-wait of its declared execution
time (the worst case; with ``--synthetic random`` a seeded draw in ``best .. worst``), so
any model can run and be measured without user code. The busy-wait counts CPU time of
the thread (time spent preempted does not count, as in the analysis) and stops
``min(10 us, 10 %)`` short of the target so that the runtime's own measuring does not
push a synthetic node above its declaration.

Fault injection for models (use them as ``implementation =>``):
``metah_py.runtime.synthetic:burn`` burns the node's declared time, ``:overrun`` three
times it, ``:runaway`` forever (until the runtime's budget or backstop stops it).
"""

from __future__ import annotations

import time
import zlib

from metah_py.runtime.context import NodeContext

__all__ = ["burn", "burn_ns", "draw_ns", "overrun", "runaway", "slack_ns", "tolerance_ns"]


def slack_ns(ns: int) -> int:
    return min(10_000, ns // 10)


def tolerance_ns(ns: int) -> int:
    """How far a synthetic busy-wait of ``ns`` may measure above ``ns`` and still count as
    ``ns``: ``max(200 us, 2 %)``. On a virtual machine the thread's CPU clock also runs
    while the hypervisor holds the virtual CPU, so the read that ends the wait can come
    late (measured here over 1 ms waits under load: p99 42 us, seen up to 140 us). User
    code gets no tolerance: what it measures is what it took."""
    return max(200_000, ns // 50)


def burn_ns(ns: int, cpu0: int | None = None) -> None:
    """Busy-wait ``ns`` of this thread's CPU time, counted from ``cpu0`` (default now)."""
    start = time.thread_time_ns() if cpu0 is None else cpu0
    target = start + ns - slack_ns(ns)
    while time.thread_time_ns() < target:
        pass


def draw_ns(seed: int, process: str, node: str, job: int, best: int, worst: int) -> int:
    """A deterministic draw in ``[best, worst]`` (the same in every OS process and run)."""
    if worst <= best:
        return worst
    h = zlib.crc32(f"{seed}/{process}/{node}/{job}".encode())
    h = (h * 0x9E3779B97F4A7C15 + seed) & ((1 << 64) - 1)
    return best + h % (worst - best + 1)


def burn(ctx: NodeContext) -> None:
    """Burn this node's declared worst-case execution time."""
    burn_ns(ctx.budget_ns, ctx._cpu0 or None)


def overrun(ctx: NodeContext) -> None:
    """Burn three times this node's declared execution time (an overrun to contain)."""
    burn_ns(3 * ctx.budget_ns, ctx._cpu0 or None)


def runaway(ctx: NodeContext) -> None:
    """Never return (a runaway node: only a budget, a restart or the backstop ends it)."""
    while True:
        pass
