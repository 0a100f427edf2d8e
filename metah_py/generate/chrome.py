"""The Chrome trace event form shared by ``metah simulate --trace`` and ``metah run
--trace`` (so a simulated schedule and a real run open side by side in Perfetto): one
process track (``pid``) per processor, one thread track (``tid``) per model process in
priority order, ``X`` events for execution slices, instants for releases and misses."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

__all__ = ["instant", "slice_event", "tracks", "us"]


def us(ns: int) -> int | float:
    """ns -> µs for the trace format (a number; integral when exact)."""
    return ns // 1000 if ns % 1000 == 0 else ns / 1000


def tracks(pid: int, label: str, names: Sequence[str]) -> tuple[list[dict[str, Any]],
                                                                   dict[str, int]]:
    """Metadata events naming the processor track and its process tracks (``names``
    highest priority first); the ``tid`` of each process."""
    events: list[dict[str, Any]] = [
        {"name": "process_name", "ph": "M", "pid": pid, "tid": 0, "args": {"name": label}},
        {"name": "process_sort_index", "ph": "M", "pid": pid, "tid": 0,
         "args": {"sort_index": pid}}]
    tid_of: dict[str, int] = {}
    for rank, name in enumerate(names, start=1):
        tid_of[name] = rank
        events.append({"name": "thread_name", "ph": "M", "pid": pid, "tid": rank,
                       "args": {"name": name}})
        events.append({"name": "thread_sort_index", "ph": "M", "pid": pid, "tid": rank,
                       "args": {"sort_index": rank}})
    return events, tid_of


def slice_event(pid: int, tid: int, task: str, job: int, start_ns: int, end_ns: int,
                late: bool, **args: Any) -> dict[str, Any]:
    return {"name": f"{task} #{job}", "cat": "late" if late else "job", "ph": "X",
            "pid": pid, "tid": tid, "ts": us(start_ns), "dur": us(end_ns - start_ns),
            "args": {"job": job, "start_ns": start_ns, "end_ns": end_ns, **args}}


def instant(pid: int, tid: int, kind: str, task: str, job: int, time_ns: int
            ) -> dict[str, Any]:
    """``kind``: ``release`` or ``miss`` (named "deadline miss")."""
    label = "deadline miss" if kind == "miss" else kind
    return {"name": f"{label} {task} #{job}", "cat": kind, "ph": "i", "s": "t", "pid": pid,
            "tid": tid, "ts": us(time_ns), "args": {"job": job, "time_ns": time_ns}}
