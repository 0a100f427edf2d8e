"""Measured mode changes against the analysed ones (``docs/runtime.md``, "Modes").

For every switch a run executed (the mode log, :mod:`.modes`), from the job records:

* the **measured latency**: from the request instant ``Y`` until the change is complete,
  i.e. every new process (and new version of a changed one) has been released and
  every old job (released before ``Y`` by an old process or old version) has finished;
  per processor, compared with the analysed latency of that processor
  (``docs/analysis.md``: ``max(delta, max R_old - 1)``);
* the **transient responses**: the jobs from the change until the next one (released
  before the next switch, and finished at or after ``Y`` or not at all), per process and
  role (``unchanged``, ``old``, ``new``; a changed process's jobs released before ``Y``
  are its old version, the others its new one), compared with the analysed worst
  transient response of that role. The transient bound also covers the new mode's
  steady state after the change (its synchronous bound: the change shifts the new
  processes against the unchanged ones, so a declared offset pattern of the new mode,
  and an exact-offset steady-state result, no longer holds).

Either above its analysed figure is an "exceeded the model" finding, like a steady-state
response; so is an executed change the analysis did not prove (``--unproven-changes``)
and a refused request (no declared transition from the current mode). A process that
took part in a proven change has, as its analysed worst response over the run, at least
its transient bound (which is at least the steady-state bound of both modes).
"""

from __future__ import annotations

import bisect
from collections.abc import Sequence
from dataclasses import dataclass

from metah_py.runtime.modes import role_of
from metah_py.runtime.records import Flag, JobRecord
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["ChangeRun", "Measured", "ProcessTransient", "ProcessorLatency",
           "measure_changes"]


@dataclass(frozen=True, slots=True)
class ProcessTransient:
    process: str
    processor: str
    role: str
    jobs: int
    response_max_ns: int | None
    """Worst measured response of the role's transient jobs (``None``: none finished)."""
    analysed_ns: int | None
    """Analysed worst transient response (``None``: not analysed / unbounded)."""
    unfinished: int = 0


@dataclass(frozen=True, slots=True)
class ProcessorLatency:
    processor: str
    offset_ns: int
    """The offset the run used: new processes first released at ``Y + offset_ns``."""
    latency_ns: int | None
    """Measured (``None``: not complete within the run)."""
    analysed_latency_ns: int | None
    verdict: str


@dataclass(frozen=True, slots=True)
class ChangeRun:
    src: str
    dst: str
    request_ns: int
    """The request instant ``Y`` (asynchronous) or the switch instant (synchronous)."""
    protocol: str
    """``asynchronous_periodic`` (a declared transition) or ``synchronous`` (a model
    without declared transitions: the switch at a hyperperiod boundary)."""
    transition: str | None
    verdict: str | None
    """The analysed verdict for the way of running (``None``: synchronous)."""
    latency_ns: int | None
    analysed_latency_ns: int | None
    processors: tuple[ProcessorLatency, ...] = ()
    processes: tuple[ProcessTransient, ...] = ()


@dataclass(frozen=True, slots=True)
class Measured:
    changes: tuple[ChangeRun, ...]
    refused: tuple[tuple[int, str, str], ...]
    """``(request instant, from, to)`` of requests with no declared transition."""
    transient: dict[int, int]
    """Process index -> the largest analysed transient response of the executed
    (proven) changes it took part in."""
    findings: tuple[tuple[str, str, str, int | None, int | None], ...]
    """``(kind, subject, message, measured, model)``."""


def _fmt(ns: int | None) -> str:
    from metah_py.runtime.monitor import fmt_ns

    return fmt_ns(ns)


def measure_changes(app: ApplicationSpec, records: Sequence[JobRecord],
                    raw: Sequence[tuple[int, int, int]], isolation: str) -> Measured:
    """The executed switches of ``raw`` (:meth:`ModeLog.raw`) measured from ``records``
    against the analysis for ``isolation``."""
    by_proc: list[list[JobRecord]] = [[] for _ in app.processes]
    for r in records:
        if not r.flags & Flag.SKIPPED:
            by_proc[r.process].append(r)
    for rs in by_proc:
        rs.sort(key=lambda r: r.release_ns)
    starts = [[r.release_ns for r in rs] for rs in by_proc]

    def window(i: int, lo: int, hi: int | None) -> list[JobRecord]:
        """Jobs of process ``i`` released in ``[lo, hi)``."""
        a = bisect.bisect_left(starts[i], lo)
        b = len(starts[i]) if hi is None else bisect.bisect_left(starts[i], hi)
        return by_proc[i][a:b]

    switches = [e for e in raw if e[1] >= 0]
    refused = tuple((t, app.modes[tag].name if 0 <= tag < len(app.modes) else "?",
                     app.modes[-1 - m].name) for t, m, tag in raw if m < 0)
    findings: list[tuple[str, str, str, int | None, int | None]] = []
    for t, src, dst in refused:
        findings.append(("mode_change", f"{src} -> {dst}",
                         f"mode request {src} -> {dst} at {_fmt(t)} refused: the model "
                         f"declares no transition {src} -> {dst}", None, None))
    out: list[ChangeRun] = []
    transient: dict[int, int] = {}
    for n in range(1, len(switches)):
        y, m_new, tag = switches[n]
        m_old = switches[n - 1][1]
        src, dst = app.modes[m_old].name, app.modes[m_new].name
        if tag < 0:
            out.append(ChangeRun(src, dst, y, "synchronous", None, None, None, None))
            continue
        tr = app.transitions[tag]
        verdict = tr.verdict(isolation)
        nxt = switches[n + 1][0] if n + 1 < len(switches) else None
        lats: list[ProcessorLatency] = []
        rows: list[ProcessTransient] = []
        complete = True
        for cpu in app.processors:
            c = tr.on(cpu.name, isolation)
            offset = c.offset_ns if c is not None and c.offset_ns is not None else 0
            done = y
            cpu_complete = True
            members = [i for i, p in enumerate(app.processes) if p.processor == cpu.name]
            roles = {i: role_of(app, tr, app.processes[i], isolation) for i in members}
            for i in members:
                role = roles[i]
                rs = window(i, switches[n - 1][0], nxt)
                if role in ("new", "changed"):
                    first = next((r.release_ns for r in rs if r.release_ns >= y
                                  and r.mode == m_new), None)
                    if first is None or (nxt is not None and first >= nxt):
                        cpu_complete = False
                    else:
                        done = max(done, first)
                if role in ("old", "changed"):
                    for r in rs:
                        if r.release_ns < y and r.mode == m_old and r.end_ns < 0 \
                                and r.start_ns >= 0:
                            cpu_complete = False
                        if r.release_ns < y and r.mode == m_old and r.end_ns >= y:
                            done = max(done, r.end_ns)
            lat = done - y if cpu_complete else None
            complete = complete and cpu_complete
            lats.append(ProcessorLatency(cpu.name, offset, lat,
                                         c.latency_ns if c is not None else None,
                                         c.verdict if c is not None else "not_analysed"))
            for i in members:
                role = roles[i]
                if role is None:
                    continue
                p = app.processes[i]
                groups: dict[str, list[JobRecord]] = {}
                for r in window(i, switches[n - 1][0], nxt):
                    if 0 <= r.end_ns < y:
                        continue
                    key = role
                    if role == "changed":
                        key = "old" if r.release_ns < y else "new"
                    groups.setdefault(key, []).append(r)
                for key, rs in groups.items():
                    fin = [r.end_ns - r.release_ns for r in rs if r.end_ns >= 0]
                    analysed = None
                    if c is not None:
                        analysed = next((x.response_ns for x in c.processes
                                         if x.process == p.name and x.role == key), None)
                    rows.append(ProcessTransient(p.name, cpu.name, key, len(rs),
                                                 max(fin) if fin else None, analysed,
                                                 len(rs) - len(fin)))
                    if analysed is not None and verdict == "feasible":
                        transient[i] = max(transient.get(i, 0), analysed)
        lat_all = max((x.latency_ns or 0 for x in lats), default=0) if complete else None
        run = ChangeRun(src, dst, y, "asynchronous_periodic", tr.label, verdict, lat_all,
                        tr.latency_ns(isolation), tuple(lats), tuple(rows))
        out.append(run)
        findings += _findings(run)
    return Measured(tuple(out), refused, transient, tuple(findings))


def _findings(c: ChangeRun) -> list[tuple[str, str, str, int | None, int | None]]:
    subject = f"{c.src} -> {c.dst}"
    out: list[tuple[str, str, str, int | None, int | None]] = []
    if c.verdict != "feasible":
        out.append(("mode_change", subject,
                    f"mode change {c.transition} at {_fmt(c.request_ns)} executed although "
                    f"the analysis did not prove it ({(c.verdict or '').replace('_', ' ')}; "
                    "--unproven-changes)", c.latency_ns, None))
        return out
    for p in c.processors:
        if p.latency_ns is not None and p.analysed_latency_ns is not None \
                and p.latency_ns > p.analysed_latency_ns:
            out.append(("mode_change", subject,
                        f"mode change {c.transition} at {_fmt(c.request_ns)} on "
                        f"{p.processor} completed after {_fmt(p.latency_ns)} > analysed "
                        f"latency {_fmt(p.analysed_latency_ns)} by "
                        f"{_fmt(p.latency_ns - p.analysed_latency_ns)}",
                        p.latency_ns, p.analysed_latency_ns))
    for x in c.processes:
        a = x.analysed_ns
        if x.response_max_ns is None or a is None:
            continue
        if x.response_max_ns > a:
            out.append(("mode_change", x.process,
                        f"transient response of {x.process} ({x.role}) in mode change "
                        f"{c.transition} at {_fmt(c.request_ns)}: {_fmt(x.response_max_ns)} "
                        f"> analysed {_fmt(a)} by {_fmt(x.response_max_ns - a)}",
                        x.response_max_ns, a))
    return out
