"""The mode-change protocol the runtime executes (``docs/runtime.md``, "Modes"): when each
process is released, given the switches of the mode log.

The protocol is the one ``metah analyze`` proves (``docs/analysis.md``, "Mode changes":
asynchronous with periodicity). For a switch at request instant ``Y`` following a
declared transition, on each processor with the analysed offset ``delta`` of that
processor:

* an **unchanged** process keeps its release pattern (the switch does not touch it);
* an **old** process (only in the old mode) is not released at or after ``Y``; its jobs
  released before complete in the old mode;
* a **new** process (only in the new mode) is first released at ``Y + delta``, then
  every period;
* a **changed** process (in both, other cost) is both: its old version stops at ``Y``,
  its new version starts at ``Y + delta``.

Roles and offsets are the analysis' (carried in the generated spec,
:class:`~metah_py.runtime.spec.TransitionSpec`); the runtime never recomputes them. A
transition the analysis did not give an offset for (run with ``--unproven-changes``)
uses offset 0 and roles from the modes' process and node sets. A switch with tag ``-1``
(a model that declares no transitions) is synchronous: at its instant every process of
the old mode stops and every process of the new mode resumes on its own grid
``offset + k * period``.

A release sequence is a list of :class:`Segment`\\ s, each a periodic run ``first + k *
period`` below ``stop``, exactly as the protocol says (a new version is released at
``Y + delta`` even if its old version was released less than a period before: the
analysis counts the two versions as two processes). Job indices stay distinct and
increasing: a segment's first job takes ``ceil((first - offset) / period)`` or the
index after the previous segment's last job, whichever is larger (the new version of a
changed process: the index after its old version's last job, since the process never
stopped); on the grid these are the usual indices ``(release - offset) / period``, and
consumers find a producer job by its stamp as before.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass

from metah_py.runtime.spec import ApplicationSpec, ProcessSpec, TransitionSpec

__all__ = ["ModeRequestError", "Outcome", "Segment", "SegmentBuilder", "change_offset",
           "completion_ns", "job_index", "last_release", "next_release", "request_switch",
           "role_of", "segments", "settled_ns"]


@dataclass(frozen=True, slots=True)
class Segment:
    first: int
    """First release."""
    stop: int | None = None
    """Releases are ``< stop`` (``None``: open)."""
    k0: int = 0
    """Job index of the first release."""

    def index(self, release: int, period: int) -> int:
        return self.k0 + (release - self.first) // period

    def last(self, period: int) -> int | None:
        """The last release (``None``: open or empty)."""
        if self.stop is None:
            return None
        if self.stop <= self.first:
            return None
        return self.first + (self.stop - 1 - self.first) // period * period


def job_index(segs: Sequence[Segment], p: ProcessSpec, release: int) -> int:
    """The job index of a release (of the segment that holds it; on the grid
    ``(release - offset) / period``)."""
    for s in reversed(segs):
        if s.first <= release:
            return s.index(release, p.period_ns)
    return -(-(release - p.offset_ns) // p.period_ns)


def role_of(app: ApplicationSpec, tr: TransitionSpec, p: ProcessSpec,
            isolation: str) -> str | None:
    """``unchanged`` | ``old`` | ``new`` | ``changed`` | ``None`` (in neither mode): the
    analysis' role, else (not analysed) from the modes' process and node sets."""
    c = tr.on(p.processor, isolation)
    if c is not None and c.processes:
        return c.role(p.name)
    src, dst = app.mode(tr.src), app.mode(tr.dst)
    a, b = p.name in src.processes, p.name in dst.processes
    if a and b:
        return "unchanged" if src.active_nodes(p) == dst.active_nodes(p) else "changed"
    return "old" if a else ("new" if b else None)


def change_offset(tr: TransitionSpec, processor: str, isolation: str) -> int:
    """The analysed offset of ``processor`` for this transition (0 when none)."""
    c = tr.on(processor, isolation)
    return c.offset_ns if c is not None and c.offset_ns is not None else 0


def completion_ns(app: ApplicationSpec, t: int, mode_from: int, tag: int,
                  isolation: str) -> int:
    """When a switch at ``t`` is complete (every old job finished and every new process
    released): ``t + latency`` with the analysed latency; for an unproven change, the
    offset or the latest deadline of an old-mode job, whichever is later; a synchronous
    switch is complete at ``t``."""
    if tag < 0:
        return t
    tr = app.transitions[tag]
    lat = tr.latency_ns(isolation)
    if lat is not None:
        return t + lat
    old = app.modes[mode_from].processes
    worst = max((app.process(n).deadline_ns for n in old), default=0)
    offs = max((change_offset(tr, c.name, isolation) for c in app.processors), default=0)
    return t + max(worst, offs)


def settled_ns(app: ApplicationSpec, t: int, mode_from: int, tag: int,
               isolation: str) -> int:
    """When a request after a switch at ``t`` may take effect: the change complete
    (:func:`completion_ns`) and the processors idle once after it, which the bound
    :attr:`~metah_py.runtime.spec.ChangeProcessor.settle_ns` of every processor
    guarantees (the analysis of the next transition assumes busy periods that start
    after the previous change). A processor without that bound adds nothing (the
    completion only; said in ``docs/runtime.md``)."""
    done = completion_ns(app, t, mode_from, tag, isolation)
    if tag < 0:
        return done
    tr = app.transitions[tag]
    return done + max((c.settle_ns or 0 for c in tr.analysis if c.isolation == isolation),
                      default=0)


class SegmentBuilder:
    """The release segments of one process, extended as switches are appended to the
    mode log (the log only grows: earlier segments never change)."""

    def __init__(self, app: ApplicationSpec, index: int, isolation: str) -> None:
        self.app = app
        self.p = app.processes[index]
        self.isolation = isolation
        self.done = 0
        self.out: list[Segment] = []
        self.cur: Segment | None = None
        self.last_k = -1
        self._view: list[Segment] = []

    def _close(self, at: int) -> None:
        if self.cur is None:
            return
        period = self.p.period_ns
        seg = Segment(self.cur.first, at, self.cur.k0)
        self.out.append(seg)
        lr = seg.last(period)
        if lr is not None:
            self.last_k = seg.index(lr, period)
        self.cur = None

    def _open(self, first: int, consecutive: bool = False) -> None:
        """A segment from ``first``; ``consecutive``: its jobs continue the previous
        indices (the new version of a changed process: the process never stopped, so a
        node's per-activation state must not see a gap, ``behaviors.node``)."""
        first = max(first, 0)
        p = self.p
        k0 = self.last_k + 1
        if not consecutive or self.last_k < 0:
            k0 = max(-(-(first - p.offset_ns) // p.period_ns), k0)
        self.cur = Segment(first, None, k0)

    def update(self, switches: Sequence[tuple[int, int, int]]) -> list[Segment]:
        """The segments under ``switches`` (entry 0: the initial mode), which extend
        the ones seen before."""
        if self.done >= len(switches):
            return self._view
        app, p = self.app, self.p
        if self.done == 0:
            if p.name in app.modes[switches[0][1]].processes:
                self.cur = Segment(p.offset_ns)
            self.done = 1
        for t, mode, tag in switches[self.done:]:
            if tag < 0:
                self._close(t)
                if p.name in app.modes[mode].processes:
                    k = -(-(max(t, p.offset_ns) - p.offset_ns) // p.period_ns)
                    self._open(p.offset_ns + max(k, self.last_k + 1) * p.period_ns)
                continue
            tr = app.transitions[tag]
            role = role_of(app, tr, p, self.isolation)
            if role in ("old", "changed"):
                self._close(t)
            if role in ("new", "changed"):
                self._open(t + change_offset(tr, p.processor, self.isolation),
                           consecutive=role == "changed")
        self.done = len(switches)
        self._view = self.out + ([self.cur] if self.cur is not None else [])
        return self._view


def segments(app: ApplicationSpec, index: int, switches: Sequence[tuple[int, int, int]],
             isolation: str) -> list[Segment]:
    """The release segments of process ``index`` under the switches ``(t, mode, tag)``
    (entry 0: the initial mode)."""
    return SegmentBuilder(app, index, isolation).update(switches)


def next_release(segs: Sequence[Segment], period: int, after: int) -> int | None:
    """The first release ``> after``."""
    for s in segs:
        if s.stop is not None and s.stop <= after + 1:
            continue
        t = s.first if s.first > after else s.first + ((after - s.first) // period + 1) * period
        if s.stop is None or t < s.stop:
            return t
    return None


def last_release(segs: Sequence[Segment], period: int, upto: int
                 ) -> tuple[int, int] | None:
    """The last release ``<= upto`` and its job index (searched from the newest
    segment: reads want recent values)."""
    for s in reversed(segs):
        if s.first > upto:
            continue
        hi = upto if s.stop is None else min(upto, s.stop - 1)
        if hi < s.first:
            continue
        r = s.first + (hi - s.first) // period * period
        return (r, s.index(r, period))
    return None


class ModeRequestError(ValueError):
    """A mode request names no mode of the application."""


@dataclass(frozen=True, slots=True)
class Outcome:
    """What became of a request: ``scheduled`` (at ``at_ns``; ``deferred`` when later
    than asked because a change was in progress), ``already`` (the last scheduled mode
    is the target), ``stale`` (asked from a mode that is no longer the last scheduled:
    another request won; coalesced, not executed), ``undeclared`` (no declared
    transition from the last scheduled mode: refused, a finding) or ``full``."""

    kind: str
    at_ns: int | None = None
    asked_ns: int | None = None
    tag: int = -1

    @property
    def deferred(self) -> bool:
        return self.kind == "scheduled" and self.at_ns != self.asked_ns


def request_switch(app: ApplicationSpec, entries: Sequence[tuple[int, int, int]],
                   name: str, request_ns: int, source: int | None, isolation: str,
                   write: Callable[[int, int, int], bool]) -> Outcome:
    """Decide a request for mode ``name`` made at request instant ``request_ns`` by a job
    of mode ``source`` (``None``: the host, from the last scheduled mode), given the
    switches ``entries`` (:meth:`ModeLog.switches`), and write what it schedules with
    ``write(t, mode, tag)``. Run it under the mode log's lock: decision and write are one
    step, so two requests never both act on the same mode (``docs/runtime.md``)."""
    names = [m.name for m in app.modes]
    if name not in names:
        raise ModeRequestError(f"no mode {name!r} (modes: {', '.join(names)})")
    target = names.index(name)
    last_t, cur, last_tag = entries[-1]
    prev = entries[-2][1] if len(entries) > 1 else cur
    if source is not None and source != cur:
        return Outcome("stale", None, request_ns)
    if target == cur:
        return Outcome("already", last_t, request_ns)
    if app.transitions:
        tag = app.transition(names[cur], name)
        if tag is None:
            write(request_ns, -1 - target, cur)
            return Outcome("undeclared", None, request_ns)
        done = settled_ns(app, last_t, prev, last_tag, isolation) if len(entries) > 1 \
            else last_t
        at = max(request_ns, done, last_t + 1)
    else:
        tag = -1
        involved = set(app.modes[cur].processes) | set(app.modes[target].processes)
        h = app.hyperperiod(involved)
        earliest = max(request_ns, last_t + 1)
        at = -(-earliest // h) * h
    if not write(at, target, tag):
        return Outcome("full", None, request_ns)
    return Outcome("scheduled", at, request_ns, tag)
