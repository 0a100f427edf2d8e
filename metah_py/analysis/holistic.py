"""Event-triggered chains: the pieces of the holistic analysis (Tindell & Clark 1994,
"Holistic schedulability analysis for distributed hard real-time systems").

A process with ``released_by => PORT;`` has one job released by every message arriving on
that in port. Its job ``k`` *arrives* with job ``k`` of the chain's time-triggered head
(same period, the head's offset), and is released when the message of its trigger's job
``k`` is delivered: at most ``J = R_p + delivery`` after that arrival, ``R_p`` the
trigger's worst-case response from the same arrival (its own release jitter included)
and ``delivery`` the message's worst-case bus response plus latency (0 without a bus or
on one processor). It is analysed as a periodic process with release jitter ``J`` (RTA
with jitter, Tindell, Burns & Wellings 1994; EDF demand with jitter, Spuri 1996), its
response measured from the arrival, so it includes the whole chain before it. Each step
of :func:`metah_py.analysis.system._mode` recomputes every ``J`` from the responses of
the previous one until nothing changes.

Safe, not exact: the per-processor analysis is exact for the given jitters, but the
holistic bound ignores that the jobs of one chain are correlated (a job released late
because its trigger was late does not meet the worst interference everywhere);
offset-based analysis (Palencia & González Harbour 1998) would be tighter. Clock skew
does not enter: a release by message arrival happens in physical time.
"""

from __future__ import annotations

from dataclasses import replace

from metah_py.analysis.dataflow import ProcTiming
from metah_py.analysis.network import Delivery, stream_key
from metah_py.analysis.report import ProcessorReport, ResponseKind
from metah_py.model import Application, Connection, Mode, System

__all__ = ["event_triggered", "next_jitter", "unbounded", "with_releases"]


def event_triggered(system: System, app: Application, mode: Mode
                    ) -> dict[str, tuple[Connection, str]]:
    """Event-triggered processes active in ``mode`` whose trigger is active too: name ->
    (trigger connection, the chain's time-triggered head). Validation guarantees one
    trigger connection and an acyclic chain."""
    procs = system.process_map()
    names = set(mode.processes if mode.processes is not None else app.processes)
    trig: dict[str, Connection] = {}
    for n in names:
        p = procs.get(n)
        if p is None or p.released_by is None:
            continue
        for c in app.connections:
            if c.dst_process == n and c.dst_port == p.released_by and c.src_process in names:
                trig[n] = c
                break
    out: dict[str, tuple[Connection, str]] = {}
    for n, c in trig.items():
        head, hops = c.src_process, 0
        while head in trig and hops <= len(trig):
            head, hops = trig[head].src_process, hops + 1
        if head not in trig:
            out[n] = (c, head)
    return out


def with_releases(system: System, heads: dict[str, tuple[Connection, str]],
                  jitter: dict[str, int]) -> System:
    """``system`` with every event-triggered process given its current release jitter and
    its head's offset (its arrivals are the head's)."""
    procs = system.process_map()
    changed = {n: replace(procs[n], jitter_ns=jitter[n], offset_ns=procs[h].offset_ns)
               for n, (_c, h) in heads.items()}
    return replace(system, processes=tuple(changed.get(p.name, p) for p in system.processes))


def next_jitter(app: Application, heads: dict[str, tuple[Connection, str]],
                timing: dict[str, ProcTiming], delivery: dict[tuple[str, str, str], Delivery]
                ) -> dict[str, int] | None:
    """Each event-triggered process's release jitter from this step's responses: its
    trigger's response plus the message's delivery (``None``: some bound is unbounded)."""
    out: dict[str, int] = {}
    for n, (c, _h) in heads.items():
        prod = timing.get(c.src_process)
        if prod is None or prod.response_ns is None:
            return None
        remote = app.processor_of(c.src_process) != app.processor_of(c.dst_process)
        if remote and c.bus is not None and stream_key(c) in delivery:
            d = delivery[stream_key(c)]
            if d.max_ns is None:
                return None
            out[n] = d.max_ns  # R_m (queued at the producer's completion: J_m = R_p) + latency
        else:
            out[n] = prod.response_ns
    return out


def unbounded(rep: ProcessorReport) -> ProcessorReport:
    """``rep`` with every response unknown: the holistic iteration did not converge."""
    procs = tuple(replace(p, response_time_ns=None, slack_ns=None, schedulable=False,
                          response_kind=ResponseKind.NOT_COMPUTED) for p in rep.processes)
    return replace(rep, processes=procs, feasible=False)
