"""Operating-system real-time settings, each one optional and reported when refused.

``SCHED_FIFO`` priorities, CPU affinity (a model processor is one core), the
``RLIMIT_RTTIME`` backstop, ``gc.freeze()``, and demotion to ``SCHED_OTHER`` of a job that
ran out of budget. Without the privilege (an unprivileged CI runner) every call returns
``False`` and the caller warns: the run goes on, but no longer matches the analysis.
"""

from __future__ import annotations

import contextlib
import gc
import os
import resource

__all__ = ["Scheduling", "cores_for", "demote", "freeze_gc", "pin", "rt_backstop",
           "set_fifo", "set_other", "unfreeze_gc"]

FIFO_BASE = 10
"""FIFO priority of the lowest-priority rate group; groups count up from here."""
HOST_PRIORITY = 80
"""The host process (device server) runs above every group."""
RANKER_PRIORITY = 90
"""The EDF ranker runs above everything (it decides the others' priorities)."""


class Scheduling:
    """What the calling thread had before a run changed it (to restore it)."""

    def __init__(self) -> None:
        self.policy = os.sched_getscheduler(0)
        self.param = os.sched_getparam(0)
        self.affinity = os.sched_getaffinity(0)

    def restore(self) -> None:
        with contextlib.suppress(OSError):
            os.sched_setscheduler(0, self.policy, self.param)
        with contextlib.suppress(OSError):
            os.sched_setaffinity(0, self.affinity)


def set_fifo(priority: int, pid: int = 0) -> bool:
    try:
        os.sched_setscheduler(pid, os.SCHED_FIFO, os.sched_param(priority))
        return True
    except (OSError, AttributeError):
        return False


def set_other(nice: int | None = None, pid: int = 0) -> bool:
    try:
        os.sched_setscheduler(pid, os.SCHED_OTHER, os.sched_param(0))
        if nice is not None:
            os.setpriority(os.PRIO_PROCESS, pid, nice)
        return True
    except (OSError, AttributeError):
        return False


def demote(on: bool, priority: int) -> None:
    """Budget enforcement: background priority while over budget, back at the next job."""
    if on:
        set_other()
    else:
        set_fifo(priority)


def pin(cores: set[int], pid: int = 0) -> bool:
    try:
        os.sched_setaffinity(pid, cores)
        return True
    except (OSError, AttributeError):
        return False


def cores_for(n_processors: int, share: bool) -> tuple[list[int], list[int]] | str:
    """``(core per processor, cores left for the host)`` or an error message.

    Processor ``k`` gets the ``k``-th highest allowed CPU (the lowest ones are where the
    rest of the system usually runs); the host gets the rest (all of them if none is left).
    """
    allowed = sorted(os.sched_getaffinity(0))
    if n_processors > len(allowed) and not share:
        return (f"the model has {n_processors} processors but only {len(allowed)} cores "
                f"are available; each processor needs its own core to match the analysis "
                f"(--share-cores runs them anyway)")
    cores = [allowed[-1 - (k % len(allowed))] for k in range(n_processors)]
    rest = [c for c in allowed if c not in cores] or allowed
    return cores, rest


def rt_backstop(limit_ns: int) -> bool:
    """``RLIMIT_RTTIME``: the kernel stops a real-time process that runs ``limit_ns``
    without blocking (SIGXCPU at the soft limit, SIGKILL 100 ms later)."""
    us = max(1, limit_ns // 1000)
    try:
        resource.setrlimit(resource.RLIMIT_RTTIME, (us, us + 100_000))
        return True
    except (OSError, ValueError, AttributeError):
        return False


def unfreeze_gc(was_frozen: int = 0) -> None:
    """Undo :func:`freeze_gc` in the caller's process, unless the caller had frozen
    objects itself (``was_frozen``: ``gc.get_freeze_count()`` before)."""
    if not was_frozen:
        gc.unfreeze()


def frozen() -> int:
    return gc.get_freeze_count()


def freeze_gc() -> None:
    """Move every object alive after start-up out of the collector's reach: later
    collections only scan what the run allocates (no full-GC pauses). No collection
    first: on a large heap it costs seconds, and in a forked child it would touch (and
    so copy) every inherited page."""
    gc.freeze()
