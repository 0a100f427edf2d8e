"""``metah run --trace FILE``: the run as a Chrome trace, in the same form as ``metah
simulate --trace`` (:mod:`metah_py.generate.chrome`), so the real run and the simulated
schedule open side by side in Perfetto.

With ``--isolation none`` each node run is a slice (the executive knows when it ran
each one); with process isolation the kernel preempts invisibly, so a job is one slice
from its start to its completion (preemptions inside it are not shown). Releases and
deadline misses are instants; a missed job's slices are in the ``late`` category. Mode
changes are process-wide ``mode_change`` instants: the request, the first new releases and
the completion on each processor.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

from metah_py.generate.chrome import instant, slice_event, tracks, us
from metah_py.runtime.records import Flag

if TYPE_CHECKING:
    from metah_py.runtime.api import RunResult

__all__ = ["chrome_trace"]


def chrome_trace(r: RunResult) -> dict[str, Any]:
    app = r.app
    events: list[dict[str, Any]] = []
    tid: dict[int, tuple[int, int]] = {}
    for pid, cpu in enumerate(app.processors, start=1):
        members = sorted((i for i, p in enumerate(app.processes) if p.processor == cpu.name),
                         key=lambda i: app.processes[i].rank)
        label = (f"{cpu.name} ({cpu.scheduling.replace('_', ' ')}) - {app.name}, mode "
                 f"{r.mode} (metah run, --isolation {r.isolation})")
        meta, tid_of = tracks(pid, label, [app.processes[i].name for i in members])
        events += meta
        for i in members:
            tid[i] = (pid, tid_of[app.processes[i].name])
    missed = {(x.process, x.job) for x in r.records if x.flags & Flag.MISSED}
    if r.slices:
        for proc, job, node, start, end in r.slices:
            pid, t = tid[proc]
            spec = app.processes[proc]
            events.append(slice_event(pid, t, spec.name, job, start, end,
                                      (proc, job) in missed, node=spec.nodes[node].name))
    else:
        for x in r.records:
            if x.start_ns >= 0 and x.end_ns >= 0:
                pid, t = tid[x.process]
                events.append(slice_event(pid, t, app.processes[x.process].name, x.job,
                                          x.start_ns, x.end_ns, (x.process, x.job) in missed))
    for x in r.records:
        pid, t = tid[x.process]
        name = app.processes[x.process].name
        events.append(instant(pid, t, "release", name, x.job, x.release_ns))
        if x.flags & Flag.MISSED:
            deadline = x.release_ns + app.processes[x.process].deadline_ns
            events.append(instant(pid, t, "miss", name, x.job, deadline))
    marks: list[tuple[int, str]] = []
    for c in r.changes:  # mode changes: process-wide instants, as metah simulate --modes
        if c.protocol == "synchronous":
            marks.append((c.request_ns, f"mode change to {c.dst}"))
            continue
        marks.append((c.request_ns, f"mode change {c.transition} requested"))
        for p in c.processors:
            marks.append((c.request_ns + p.offset_ns,
                          f"first new releases on {p.processor} (+{p.offset_ns} ns)"))
            if p.latency_ns is not None:
                marks.append((c.request_ns + p.latency_ns, f"change complete on "
                              f"{p.processor} (latency {p.latency_ns} ns)"))
    for pid, _cpu in enumerate(app.processors, start=1):
        for t, text in marks:
            events.append({"name": text, "cat": "mode_change", "ph": "i", "s": "p",
                           "pid": pid, "tid": 0, "ts": us(t), "args": {"time_ns": t}})
    return {"traceEvents": events, "displayTimeUnit": "ns",
            "otherData": {"generator": "metah run", "time_unit": "us"}}
