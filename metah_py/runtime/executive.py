"""The executive: releases jobs on the absolute grid and runs them node by node.

One :class:`Executive` runs a set of processes of one processor in one interpreter.
With ``--isolation none`` that set is the whole processor and the executive is a
limited-preemptive scheduler: at every node boundary it takes the releases that are due
and runs the next node of the highest-priority ready job (fixed priority: the analysed
order; EDF: the earliest absolute deadline, ties by that order, then by release). With
``--isolation process`` every rate group runs its own executive over its one process in
its own OS process and the kernel preempts (``SCHED_FIFO``), see :mod:`.isolation`.

Per job (``docs/runtime.md``): release at ``offset + k * period`` (never drifting; a
late job does not move later releases); at its first node the job's inputs are resolved
*by their stamps* against its release instant ``a`` -- delayed: the value of the latest
producer job whose visibility instant (release + deadline) is ``<= a``; immediate: the
producer job of the same frame; sampled: the newest value -- and event inputs take the
events visible by ``a`` (queue capacity and overflow policy applied); the nodes run in
declaration order (only the mode's active ones); at completion every data out port is
published (a port the job did not assign republishes the previous value) and events are
queued, each stamped ``(job, release, release + deadline)``. Misses, overruns, stale or
overwritten inputs, queue overflows and exceptions are recorded per job
(:class:`~metah_py.runtime.records.JobRecord`) and the process's policies applied.
"""

from __future__ import annotations

import contextlib
import heapq
import pickle
import signal
import threading
import traceback
from collections.abc import Callable, Iterator, Mapping, Sequence
from dataclasses import dataclass
from types import MappingProxyType
from typing import Any, Protocol

from metah_py.runtime.channels import EventQueue, ModeLog, Slot
from metah_py.runtime.clock import Clock
from metah_py.runtime.context import JobFrame, NodeContext
from metah_py.runtime.devices import DeviceCall, LocalDevice
from metah_py.runtime.loader import NodeFunction
from metah_py.runtime.modes import (
    ModeRequestError,
    Outcome,
    Segment,
    SegmentBuilder,
    job_index,
    last_release,
    next_release,
    request_switch,
)
from metah_py.runtime.plan import DataInput, EventInput, EventOutput, MemoryPlan, OutPort
from metah_py.runtime.protocols import keeps_processor, running_rank, synthetic_sections
from metah_py.runtime.records import Flag, JobRecord
from metah_py.runtime.spec import ApplicationSpec, ProcessSpec
from metah_py.runtime.synthetic import burn_ns, draw_ns, tolerance_ns

__all__ = ["ExecOptions", "Executive", "ModeRequestError", "request_instant"]

_NONE = pickle.dumps(None)


def enforcement_grace_ns(budget_ns: int) -> int:
    """How far past its budget a job runs before the budget is *enforced* (demotion,
    restart): ``max(2 ms, 25 %)``. The overrun is recorded from the first nanosecond past
    the budget; enforcement waits this long because the thread's CPU clock also counts
    time interrupts or the hypervisor took from it (seen here: over 1 ms under heavy
    load), and demoting an innocent job would make it miss. Other groups therefore see at
    most ``budget + grace`` of a job at its priority."""
    return max(2_000_000, budget_ns // 4)


class _Abort(BaseException):
    """Raised into a running node by the budget timer (restart policy)."""


@dataclass(frozen=True)
class ExecOptions:
    duration_ns: int
    """Releases at ``t < duration_ns`` are run."""
    end_ns: int
    """Hard end: jobs still unfinished then are recorded as such."""
    isolation: str = "none"
    synthetic: str | None = None
    """``worst`` | ``random`` | ``None``."""
    seed: int = 0
    budget_timer: bool = True
    """Arm a budget timer per node to catch overruns while they run: a high-resolution
    wall-clock timer (``ITIMER_REAL``, ``SIGALRM``) set to the job's remaining budget; when
    it fires, the thread's CPU time decides (wall time is never less than CPU time, so
    it never fires early: it re-arms for what is left when the job was preempted)."""
    demote: Callable[[bool], None] | None = None
    """Process isolation: ``demote(True)`` drops the group to background priority when
    its job exhausts its budget, ``demote(False)`` restores it."""
    mode_guard_ns: int = 0
    """A mode switch is placed at least this far after the request (process isolation:
    other groups must see it before it takes effect)."""
    slices: list[tuple[int, int, int, int, int]] | None = None
    """When a list: every node run is appended as ``(process, job, node, start, end)``."""
    start_ns: int = 0
    """First release considered (a restarted rate group resumes on the grid)."""
    on_job_start: Callable[[int, int], None] | None = None
    """Called before a job's first node with its release and absolute deadline."""
    on_job_end: Callable[[], None] | None = None
    on_restart: Callable[[], None] | None = None
    """Process isolation: replaces the in-process reset by a real restart of the OS
    process (called after the aborted job is recorded; does not return)."""
    preempt: bool = False
    """Virtual clock only: full preemption at every release instant (the fully
    preemptive semantics of ``--isolation process``, simulated deterministically);
    otherwise preemption happens between nodes only."""
    mode_poll_ns: int = 0
    """Process isolation with several modes: wake at least this often to see switches
    other groups wrote (a new process must be released at its instant)."""
    analysis_isolation: str = "none"
    """Which analysis the run follows (roles and offsets of mode changes)."""
    boost: Callable[[int], None] | None = None
    """Process isolation (fixed priority): ``boost(rank)`` runs the group at the
    priority of ``rank`` (0 = the processor's highest) from now on: non-preemptive code
    and held shared data (:mod:`.protocols`)."""


def request_instant(now: int, guard: int, last_seen: int, deadline: int | None) -> int:
    """The instant a mode request takes as its request instant ``Y`` (``docs/runtime.md``,
    "Modes"): the requesting job's deadline (its LET visibility instant, when its outputs
    become visible too); never before ``now + guard`` (process isolation: the time the
    other groups need to see it; a job past its deadline requests at ``now + guard``)
    nor at or before the last release already handled. The host (no job) requests at
    ``now + guard``."""
    y = max(now + guard, last_seen + 1)
    return y if deadline is None else max(y, deadline)


class _Proc:
    __slots__ = ("after", "contexts", "data_in", "ev_in", "ev_out", "ev_ports", "fns", "index",
                 "k", "last", "lost", "out_ports", "outs", "rank", "restarts", "seen", "skip_next",
                 "spec", "synthetic", "unconnected")

    def __init__(self, spec: ProcessSpec, index: int) -> None:
        self.spec = spec
        self.index = index
        self.rank = spec.rank
        self.contexts: list[NodeContext] = []
        self.fns: list[NodeFunction | None] = []
        self.data_in: list[DataInput] = []
        self.ev_in: list[EventInput] = []
        self.outs: dict[str, OutPort] = {}
        self.ev_out: dict[str, EventOutput] = {}
        self.out_ports = frozenset(p.name for p in spec.ports
                                   if p.direction == "out" and not p.is_event)
        self.ev_ports = frozenset(p.name for p in spec.ports
                                  if p.direction == "out" and p.is_event)
        self.last: dict[str, tuple[bytes, int]] = {}
        self.seen: list[int] = []
        self.lost: list[int] = []
        self.skip_next = False
        self.k = 0
        self.after = -1
        """The last release handled (``-1``: none yet)."""
        self.restarts = 0
        self.synthetic = False
        """Every node of this process is synthetic load (measured with a tolerance)."""
        self.unconnected: dict[str, object] = {}


class _Job:
    __slots__ = (
        "budget",
        "deadline",
        "dropped",
        "events",
        "exec",
        "flags",
        "frame",
        "inputs",
        "k",
        "mode",
        "node_ns",
        "nodes",
        "ovh",
        "pos",
        "proc",
        "release",
        "rem",
        "seen",
        "stale",
        "start",
    )

    def __init__(self, proc: _Proc, k: int, release: int, mode: int, nodes: tuple[int, ...],
                 seen: int) -> None:
        self.proc = proc
        self.k = k
        self.release = release
        self.deadline = release + proc.spec.deadline_ns
        self.mode = mode
        self.nodes = nodes
        self.pos = 0
        self.rem = -1
        """Virtual preemptive: work left of the running node (``-1``: not started)."""
        self.seen = seen
        self.start = -1
        self.exec = 0
        self.ovh = 0
        self.node_ns = [-1] * len(proc.spec.nodes)
        self.flags = 0
        self.stale = 0
        self.inputs: list[int] = []
        self.events: list[int] = []
        self.dropped = 0
        self.frame: JobFrame | None = None
        self.budget = sum(proc.spec.nodes[i].worst_ns for i in nodes)
        if proc.synthetic:
            self.budget += tolerance_ns(self.budget)


class RemoteLink(Protocol):
    """Forwards what a local producer publishes to other processors (Zenoh,
    :mod:`metah_py.runtime.zenoh_link`)."""

    def data(self, process: str, port: str, job: int, release: int, visible: int,
             origin: int, payload: bytes) -> None: ...

    def event(self, process: str, port: str, job: int, release: int, visible: int,
              payload: bytes) -> None: ...

    def poll(self) -> None: ...


class Executive:
    """Runs ``procs`` (indices into ``app.processes``; all on one processor)."""

    def __init__(self, app: ApplicationSpec, procs: Sequence[int], *, clock: Clock,
                 plan: MemoryPlan, log: ModeLog,
                 impls: Mapping[tuple[str, str], NodeFunction | None],
                 devices: Callable[[str, NodeContext], object] | Mapping[str, object],
                 node_config: Mapping[str, Mapping[str, object]], options: ExecOptions,
                 sink: Callable[[JobRecord], None], notice: Callable[[str], None],
                 mode_writer: Callable[[int, int, int], bool] | None = None,
                 mode_lock: contextlib.AbstractContextManager[Any] | None = None) -> None:
        self.app = app
        self.clock = clock
        self.log = log
        self.opts = options
        self.sink = sink
        self.notice = notice
        self.mode_writer = mode_writer or log.append
        self._mode_lock = mode_lock if mode_lock is not None else contextlib.nullcontext()
        """Held while a request is decided and written (process isolation: the lock all
        groups and the host share)."""
        self._segs: dict[int, list[Segment]] = {}
        self._segs_version = -1
        self._builders: dict[int, SegmentBuilder] = {}
        self._refused: set[tuple[int, int]] = set()
        self.outcomes: list[Outcome] = []
        """What became of the requests made here (in order)."""
        self.impls = impls
        self.node_config = node_config
        self.procs: list[_Proc] = []
        self._devices = devices
        self._proxies: dict[tuple[int, str], object] = {}
        self._current: _Job | None = None
        self._overrun_signalled = False
        self._demoted = False
        self._node_cpu0 = 0
        self._stop = False
        self._last_seen = -1
        self._held: list[str] = []
        """Shared objects the running node holds (immediate ceiling)."""
        self._rank_now: int | None = None
        """The rank last applied through ``opts.boost`` (``None``: the group's own)."""
        self._keep: _Job | None = None
        """A started non-preemptive job that keeps the processor (isolation none)."""
        self._current_job: _Job | None = None
        """The job whose node is running (either clock)."""
        self._long_sections: set[tuple[str, str]] = set()
        """``(process, object)`` pairs already reported holding longer than declared."""
        self._active: dict[tuple[int, int], tuple[int, ...] | None] = {}
        self.remote: RemoteLink | None = None
        """Set by a runtime that runs one processor of several (``--processor``)."""
        self._local = set(procs)
        self.edf = app.processor(app.processes[procs[0]].processor).edf if procs else False
        for i in procs:
            p = _Proc(app.processes[i], i)
            p.data_in = [d for d in plan.data_inputs if d.process == i]
            p.ev_in = [e for e in plan.event_inputs if e.process == i]
            p.outs = {o.port: o for o in plan.outs if o.process == i}
            p.ev_out = {e.port: e for e in plan.event_outputs if e.process == i}
            p.seen = [-2] * len(p.data_in)
            fed = {d.port for d in p.data_in} | {e.port for e in p.ev_in}
            p.unconnected = {x.name: (() if x.is_event else None) for x in p.spec.ports
                             if x.direction == "in" and x.name not in fed}
            p.lost = [0] * len(p.ev_in)
            p.fns = [impls[(p.spec.name, n.name)] for n in p.spec.nodes]
            p.synthetic = options.synthetic is not None or all(f is None for f in p.fns)
            self._fresh_contexts(p)
            self.procs.append(p)
        if len(self.procs) == 1:  # a rate group (process isolation) starts at its rank
            self._rank_now = self.procs[0].rank
        self._use_timer = (options.budget_timer and not clock.virtual
                           and threading.current_thread() is threading.main_thread()
                           and hasattr(signal, "setitimer"))

    # --- contexts, devices, modes -----------------------------------------------------

    def _fresh_contexts(self, p: _Proc) -> None:
        spec = p.spec
        p.contexts = []
        for n in spec.nodes:
            key = spec.name if not spec.has_nodes else f"{spec.name}.{n.name}"
            p.contexts.append(NodeContext(spec.name, n.name, n.worst_ns, self,
                                          self.node_config.get(key)))
        p.last = {}

    def _stamp(self, ctx: NodeContext) -> Callable[[str, str], DeviceCall]:
        def stamp(device: str, method: str) -> DeviceCall:
            return DeviceCall(device, method, self.clock.now(), ctx.process, ctx.node, ctx.job)
        return stamp

    def device(self, name: str, ctx: NodeContext) -> object:
        key = (id(ctx), name)
        proxy = self._proxies.get(key)
        if proxy is None:
            if callable(self._devices):
                proxy = self._devices(name, ctx)
            else:
                if name not in self._devices:
                    raise KeyError(f"no device {name!r}; the host provides: "
                                   f"{', '.join(sorted(self._devices)) or 'none'}")
                proxy = LocalDevice(name, self._devices, self._stamp(ctx))
            self._proxies[key] = proxy
        return proxy

    def request_mode(self, name: str, ctx: NodeContext | None = None,
                     not_before: int | None = None) -> int:
        """A request for mode ``name`` (by the job of ``ctx``, or the host); returns the
        instant the switch is scheduled at (``-1``: not scheduled: already there,
        coalesced with a change already scheduled, or refused)."""
        deadline = source = None
        if ctx is not None:
            deadline = ctx.deadline_ns
            source = self._mode_index(ctx.mode)
        if not_before is not None:
            deadline = not_before if deadline is None else max(deadline, not_before)
        return self._request(name, deadline, source)

    def _mode_index(self, name: str | None) -> int | None:
        for i, m in enumerate(self.app.modes):
            if m.name == name:
                return i
        return None

    def _request(self, name: str, deadline: int | None, source: int | None) -> int:
        y = request_instant(self.clock.now(), self.opts.mode_guard_ns, self._last_seen,
                            deadline)

        def write(t: int, mode: int, tag: int) -> bool:
            if mode < 0:  # a refused request: recorded once per (from, to)
                if (tag, mode) in self._refused:
                    return True
                self._refused.add((tag, mode))
            return self.mode_writer(t, mode, tag)

        with self._mode_lock:
            out = request_switch(self.app, self.log.switches(), name, y, source,
                                 self.opts.analysis_isolation, write)
        self.outcomes.append(out)
        if out.kind == "full":
            raise ModeRequestError("too many mode changes in one run (mode log full)")
        if out.kind == "undeclared":
            cur = self.app.modes[self.log.switches()[-1][1]].name
            key = (-2, self._mode_index(name) or 0)
            if key not in self._refused:
                self._refused.add(key)
                self.notice(f"mode request {cur} -> {name} refused: the model declares no "
                            f"transition {cur} -> {name} (not executed)")
            return -1
        if out.kind != "scheduled" or out.at_ns is None:
            return -1
        if out.deferred:
            self.notice(f"mode change to {name} requested for {out.asked_ns} ns was "
                        f"deferred to {out.at_ns} ns: the previous change was still in "
                        "progress (or its processors not yet idle once after it)")
        return out.at_ns

    def _segments(self, index: int) -> list[Segment]:
        """The release segments of process ``index`` (:mod:`.modes`) under the current
        mode log."""
        v = self.log.version()
        if v != self._segs_version:
            self._segs = {}
            self._segs_version = v
        segs = self._segs.get(index)
        if segs is None:
            b = self._builders.get(index)
            if b is None:
                b = self._builders[index] = SegmentBuilder(self.app, index,
                                                           self.opts.analysis_isolation)
            segs = self._segs[index] = b.update(self.log.switches())
        return segs

    def lock(self, name: str, ctx: NodeContext) -> contextlib.AbstractContextManager[None]:
        """``ctx.lock(name)``: hold shared object ``name`` (immediate ceiling, at node
        granularity: :mod:`.protocols`)."""
        job = self._current_job
        spec = self.app.process(ctx.process)
        if not any(lk.name == name for lk in spec.locks):
            users = ", ".join(lk.name for lk in spec.locks) or "none"
            raise KeyError(f"{ctx.process} does not lock shared data {name!r} (declared: "
                           f"{users})")
        return self._holding(name, spec, job)

    @contextlib.contextmanager
    def _holding(self, name: str, spec: ProcessSpec, job: _Job | None) -> Iterator[None]:
        node = None if job is None or job.pos >= len(job.nodes) else job.nodes[job.pos]
        self._held.append(name)
        self._apply_rank(running_rank(spec, node, self._held))
        t0 = self.clock.cpu() if not self.clock.virtual else self.clock.now()
        try:
            yield
        finally:
            with contextlib.suppress(ValueError):
                self._held.remove(name)
            self._apply_rank(running_rank(spec, node, self._held))
            held = (self.clock.cpu() if not self.clock.virtual else self.clock.now()) - t0
            declared = next(lk.critical_ns for lk in spec.locks if lk.name == name)
            if held > declared + tolerance_ns(declared) and \
                    (spec.name, name) not in self._long_sections:
                self._long_sections.add((spec.name, name))
                self.notice(f"{spec.name} held shared data {name} for {held} ns, more than "
                            f"its declared critical section {declared} ns: the analysed "
                            f"blocking is optimistic (declare the longer section)")

    def _apply_rank(self, rank: int) -> None:
        """Run at ``rank`` (process isolation; not while demoted: over budget, the group
        stays in the background)."""
        if self.opts.boost is None or self._demoted or rank == self._rank_now:
            return
        self._rank_now = rank
        self.opts.boost(rank)

    def stop(self) -> None:
        """Release no more jobs (those running or ready still complete)."""
        self._stop = True

    def warm_up(self) -> None:
        """Run the dispatch paths once without effect, before the epoch: the first job of
        a freshly forked process otherwise pays for copy-on-write faults on every
        inherited page it touches and for first calls (measured: a few hundred
        microseconds). Reads buffers (no write), unpickles and pickles a value, builds a
        frame and a job, arms and disarms the budget timer; no node runs."""
        clock = self.clock
        entries = self.log.entries()
        for p in self.procs:
            for d in p.data_in:
                self._expected(self.app.processes[d.producer], -1, True, entries)
                if d.out.channel is not None:
                    d.out.channel.newest()
            for e in p.ev_in:
                if e.queue is not None:
                    e.queue.lost()
            nodes = self._nodes(p, self.log.mode_at(0)) or ()
            job = _Job(p, -1, 0, 0, nodes, 0)
            frame = JobFrame(-1, 0, 0, "", MappingProxyType({}), MappingProxyType({}),
                             MappingProxyType({}), MappingProxyType({}))
            for ctx in p.contexts:
                ctx._frame = frame
                ctx._frame = None
            pickle.loads(pickle.dumps(job.k, protocol=pickle.HIGHEST_PROTOCOL))
            del job
        if self._use_timer:
            signal.setitimer(signal.ITIMER_REAL, 0)
        clock.cpu()
        clock.now()
        burn_ns(0)

    def _nodes(self, p: _Proc, mode: int) -> tuple[int, ...] | None:
        key = (p.index, mode)
        if key not in self._active:
            m = self.app.modes[mode]
            self._active[key] = m.active_nodes(p.spec) if p.spec.name in m.processes else None
        return self._active[key]

    # --- input resolution --------------------------------------------------------------

    def _expected(self, prod: ProcessSpec, a: int, delayed: bool,
                  entries: list[tuple[int, int]], publish: int | None = None) -> int | None:
        """Index of the producer job whose value must be visible at ``a`` (its latest
        release, + deadline, or ``publish`` across a network, if delayed, ``<= a``, under
        the mode log's release pattern), ``None`` if no job qualifies yet."""
        lag = (prod.deadline_ns if publish is None else publish) if delayed else 0
        base = a - lag
        if base < 0:
            return None
        r = last_release(self._segments(self.app.index(prod.name)), prod.period_ns, base)
        return None if r is None else r[1]

    def _resolve(self, job: _Job) -> JobFrame:
        if self.remote is not None:
            self.remote.poll()  # values from other processors, into the local buffers
        p = job.proc
        a = job.release
        entries = self.log.entries()
        # every in port is there: an unconnected data port reads None, an event port ()
        values: dict[str, object] = dict(p.unconnected)
        data = [k for k, v in p.unconnected.items() if v is None]
        fresh: dict[str, bool] = dict.fromkeys(data, False)
        stale: dict[str, bool] = dict.fromkeys(data, False)
        jobs: dict[str, int | None] = dict.fromkeys(data)
        for i, d in enumerate(p.data_in):
            ch = d.out.channel
            assert ch is not None
            timing = d.connection.timing
            slot: Slot | None
            is_stale = False
            if timing == "sampled":
                slot = ch.newest()
            else:
                want = self._expected(self.app.processes[d.producer], a,
                                      timing == "delayed", entries,
                                      d.connection.publish_ns)
                if want is None:
                    slot = None
                else:
                    status, slot = ch.get(want)
                    if status != "ok":
                        is_stale = True
                        job.flags |= Flag.STALE
                        if status == "overwritten":
                            job.flags |= Flag.OVERWRITTEN
                        slot = ch.newest(below=want)
            if is_stale:
                job.stale |= 1 << i
            if slot is None:
                values[d.port] = None
                jobs[d.port] = None
                fresh[d.port] = False
                job.inputs.append(-1)
            else:
                values[d.port] = pickle.loads(slot.payload)
                jobs[d.port] = slot.job
                fresh[d.port] = slot.origin >= 0 and slot.origin != p.seen[i]
                p.seen[i] = slot.origin
                job.inputs.append(slot.job)
            stale[d.port] = is_stale
        for i, e in enumerate(p.ev_in):
            q = e.queue
            assert q is not None
            timing = e.connection.timing
            if timing == "delayed":
                got = q.take(a)
            elif timing == "immediate":
                got = q.take(None, released_by=a)
            else:
                got = q.take(None)
            lost = q.lost()
            if lost != p.lost[i]:
                p.lost[i] = lost
                job.flags |= Flag.LOST_EVENTS
            excess = len(got) - e.capacity
            if excess > 0:
                policy = e.connection.overflow
                job.dropped += excess
                job.flags |= Flag.DROPPED
                if policy == "error":
                    job.flags |= Flag.OVERFLOW_ERROR
                got = got[excess:] if policy == "drop_oldest" else got[:e.capacity]
            events = tuple(pickle.loads(s.payload) for s in got)
            # several connections may feed one event in-port: merged in stamp order
            prev = values.get(e.port)
            if isinstance(prev, tuple):
                events = prev + events
            values[e.port] = events
            job.events.append(len(got))
        mode = self.app.modes[job.mode].name
        return JobFrame(job.k, a, job.deadline, mode, MappingProxyType(values),
                        MappingProxyType(fresh), MappingProxyType(stale),
                        MappingProxyType(jobs))

    # --- publication ---------------------------------------------------------------------

    def _publish(self, job: _Job) -> None:
        p = job.proc
        f = job.frame
        assert f is not None
        if self.opts.synthetic is not None:
            for port in p.out_ports:
                f.outputs.setdefault(port, job.k)
            for port in p.ev_ports:
                f.events.setdefault(port, [job.k])
        unknown = [k for k in f.outputs if k not in p.out_ports] + \
                  [k for k in f.events if k not in p.ev_ports]
        if unknown:
            raise KeyError(f"process {p.spec.name} has no data/event out port "
                           f"{', '.join(sorted(set(unknown)))}")
        visible = job.release + p.spec.deadline_ns
        for port, out in p.outs.items():
            if port in f.outputs:
                item = (pickle.dumps(f.outputs[port], protocol=pickle.HIGHEST_PROTOCOL),
                        job.k)
                p.last[port] = item
            else:
                item = p.last.get(port, (_NONE, -1))
            assert out.channel is not None
            out.channel.publish(job.k, job.release, visible, item[1], item[0])
            if self.remote is not None:
                self.remote.data(p.spec.name, port, job.k, job.release, visible, item[1],
                                 item[0])
        for port, evs in f.events.items():
            if len(evs) > 1:
                job.flags |= Flag.EXTRA_EVENTS
            eo = p.ev_out.get(port)
            if eo is None:
                continue
            for ev in evs:
                payload = pickle.dumps(ev, protocol=pickle.HIGHEST_PROTOCOL)
                if self.remote is not None:
                    self.remote.event(p.spec.name, port, job.k, job.release, visible,
                                      payload)
                for q in eo.queues:
                    if self.remote is not None and q.process not in self._local:
                        continue  # a consumer on another processor: sent above
                    queue: EventQueue | None = q.queue
                    assert queue is not None
                    shown = visible if q.connection.publish_ns is None \
                        else job.release + q.connection.publish_ns
                    if not queue.push(job.k, job.release, shown, payload):
                        job.flags |= Flag.LOST_EVENTS
        if self.app.transitions:
            self._fire(job, f)

    def _fire(self, job: _Job, f: JobFrame) -> None:
        """The declared transitions whose event this job fired (``docs/runtime.md``,
        "Modes"): ``mode A -> B when P.PORT;`` fires when a job of ``P`` that ran in mode
        ``A`` publishes ``True`` on ``PORT`` (a data port it assigned, or an event), or,
        for a node name, when that node left ``True`` in ``ctx.local``. The runtime then
        requests ``B`` itself, with this job's deadline as the request instant; the first
        transition that fires wins (later ones are coalesced)."""
        mode = self.app.modes[job.mode].name
        name = job.proc.spec.name
        for tr in self.app.transitions:
            if tr.process != name or tr.src != mode:
                continue
            if tr.port in f.outputs:
                fired = f.outputs[tr.port] is True
            elif tr.port in f.events:
                fired = any(e is True for e in f.events[tr.port])
            else:
                fired = f.local.get(tr.port) is True
            if fired:
                self._request(tr.dst, job.deadline, job.mode)

    # --- running -------------------------------------------------------------------------

    def _on_budget(self, signum: int, frame: Any) -> None:
        job = self._current
        if job is None:
            return
        left = (job.budget + enforcement_grace_ns(job.budget) - job.exec
                - (self.clock.cpu() - self._node_cpu0))
        if left > 0:
            signal.setitimer(signal.ITIMER_REAL, left / 1e9)
            return
        self._overrun_signalled = True
        if job.proc.spec.on_overrun == "restart":
            raise _Abort()
        if self.opts.demote is not None and not self._demoted:
            self._demoted = True
            self.opts.demote(True)
            job.flags |= Flag.DEMOTED

    def _cost(self, p: _Proc, n: int, k: int) -> int:
        node = p.spec.nodes[n]
        if self.opts.synthetic == "random" and node.best_ns is not None:
            return draw_ns(self.opts.seed, p.spec.name, node.name, k, node.best_ns,
                           node.worst_ns)
        return node.worst_ns

    def _run_node(self, job: _Job, limit: int | None = None) -> bool:
        """Run the job's next node at the rank the protocols give it (:mod:`.protocols`:
        the top of the processor for non-preemptive code, a ceiling while holding shared
        data); ``True`` if the job is over (completed or aborted)."""
        spec = job.proc.spec
        if job.pos == 0 and self._demoted and self.opts.demote is not None:
            self._demoted = False
            self.opts.demote(False)  # back at the group's own priority
            self._rank_now = spec.rank
        self._current_job = job
        self._apply_rank(running_rank(spec, job.nodes[job.pos]))
        try:
            over = self._node(job, limit)
        finally:
            self._held.clear()
            self._current_job = None
        self._apply_rank(spec.rank if over else running_rank(spec, None))
        return over

    def _burn(self, p: _Proc, job: _Job, n: int, cost: int, c0: int | None) -> None:
        """Synthetic load of node ``n``: ``cost`` of CPU time from ``c0`` (``None``: the
        virtual clock advances instead), holding the process's shared objects for their
        critical sections first where :func:`.protocols.synthetic_sections` places them."""
        at, locks = synthetic_sections(p.spec, job.nodes)
        spent = 0
        if at == n:
            for lk in locks:
                cs = min(lk.critical_ns, cost - spent)
                with self._holding(lk.name, p.spec, job):
                    if c0 is None:
                        self.clock.advance(cs)
                    else:
                        burn_ns(cs)
                spent += cs
        if c0 is None:
            self.clock.advance(cost - spent)
        else:
            burn_ns(cost, c0)

    def _node(self, job: _Job, limit: int | None = None) -> bool:
        """Run the job's next node; ``True`` if the job is over (completed or aborted).
        Virtual preemptive (``limit``: the next release): the node's work stops at
        ``limit`` and resumes when the job runs again (``False``, same node).

        Everything this call does besides the node itself (the job's start, its inputs,
        the node's wrapper and budget timer, its outputs and record) is charged to the
        job's runtime overhead (CPU time)."""
        p = job.proc
        clock = self.clock
        entry = clock.cpu()
        took = 0

        def charged() -> None:
            if not clock.virtual:
                job.ovh += clock.cpu() - entry - took

        if job.pos == 0 and job.rem < 0 and job.frame is None:
            if self.opts.on_job_start is not None:
                self.opts.on_job_start(job.release, job.deadline)
            job.start = clock.now()
            try:
                job.frame = self._resolve(job)
            except Exception as exc:
                charged()
                self._fault(job, f"inputs of {p.spec.name} job {job.k}: "
                            f"{type(exc).__name__}: {exc}")
                return True
            if clock.virtual and not self.opts.preempt:
                clock.advance(p.spec.overhead_ns)
        n = job.nodes[job.pos]
        ctx = p.contexts[n]
        ctx._frame = job.frame
        ctx._remote_ns = 0
        fn = p.fns[n]
        cost = self._cost(p, n, job.k)
        aborted = False
        started = clock.now() if self.opts.slices is not None else 0
        if clock.virtual and self.opts.preempt:
            if job.rem < 0:  # the node starts: its function runs at its start instant
                if (fn is not None and self.opts.synthetic is None
                        and self._raised(p, n, job, fn, ctx)):
                    return True
                job.rem = cost + (p.spec.overhead_ns if job.pos == 0 else 0)
            if not p.spec.preemptible or not p.spec.nodes[n].preemptible:
                limit = None
            step = job.rem if limit is None else max(0, min(job.rem, limit - clock.now()))
            clock.advance(step)
            job.rem -= step
            if job.rem > 0:  # preempted by a release: the same node resumes later
                if self.opts.slices is not None:
                    self.opts.slices.append((p.index, job.k, n, started, clock.now()))
                ctx._frame = None
                return False
            job.rem = -1
            took = cost
        elif clock.virtual:
            if fn is not None and self.opts.synthetic is None:
                if self._raised(p, n, job, fn, ctx):
                    return True
                clock.advance(cost)
            else:
                self._burn(p, job, n, cost, None)
            took = cost
        else:
            used = job.exec
            c0 = clock.cpu()
            ctx._cpu0 = c0
            self._node_cpu0 = c0
            self._current = job
            if self._use_timer:
                left = job.budget + enforcement_grace_ns(job.budget) - used
                signal.setitimer(signal.ITIMER_REAL, max(left, 1_000) / 1e9)
            try:
                if fn is None or self.opts.synthetic is not None:
                    self._burn(p, job, n, cost, c0)
                else:
                    fn(ctx)
            except _Abort:
                aborted = True
            except Exception:
                took = clock.cpu() - c0 + ctx._remote_ns
                self._disarm()
                job.exec += took
                job.node_ns[n] = took
                charged()
                self._fault(job, self._trace(p, n, job))
                ctx._frame = None
                return True
            took = clock.cpu() - c0 + ctx._remote_ns
            self._disarm()
        ctx._frame = None
        if self.opts.slices is not None:
            self.opts.slices.append((p.index, job.k, n, started, clock.now()))
        job.node_ns[n] = took
        job.exec += took
        worst = p.spec.nodes[n].worst_ns
        if took > worst + (tolerance_ns(worst) if p.synthetic else 0):
            job.flags |= Flag.NODE_OVER
        if job.exec > job.budget:
            job.flags |= Flag.OVERRUN
        enforce = job.exec > job.budget + enforcement_grace_ns(job.budget)
        if aborted or (enforce and p.spec.on_overrun == "restart"):
            job.flags |= Flag.OVERRUN | Flag.ABORTED | Flag.RESTARTED
            charged()
            self._finish(job, completed=False)
            if self.opts.on_restart is not None:
                self.opts.on_restart()
            self._restart(p)
            return True
        job.pos += 1
        if job.pos < len(job.nodes):
            charged()
            return False
        try:
            self._publish(job)
        except Exception as exc:
            charged()
            self._fault(job, f"outputs of {p.spec.name} job {job.k}: "
                        f"{type(exc).__name__}: {exc}")
            return True
        charged()
        self._finish(job, completed=True)
        return True

    def _disarm(self) -> None:
        self._current = None
        if self._use_timer:
            signal.setitimer(signal.ITIMER_REAL, 0)

    def _raised(self, p: _Proc, n: int, job: _Job, fn: NodeFunction,
                ctx: NodeContext) -> bool:
        """Runs a node's function on the virtual clock (its time is the declared one); an
        exception is the job's fault (``True``: the job ended)."""
        try:
            fn(ctx)
        except Exception:
            self._fault(job, self._trace(p, n, job))
            ctx._frame = None
            return True
        return False

    def _trace(self, p: _Proc, n: int, job: _Job) -> str:
        tb = traceback.format_exc(limit=6)
        return f"node {p.spec.name}.{p.spec.nodes[n].name} raised in job {job.k}:\n{tb}"

    def _fault(self, job: _Job, message: str) -> None:
        job.flags |= Flag.EXCEPTION | Flag.ABORTED
        self.notice(message)
        self._finish(job, completed=False)

    def _restart(self, p: _Proc) -> None:
        p.restarts += 1
        self._fresh_contexts(p)
        self._proxies = {k: v for k, v in self._proxies.items()
                         if not any(id(c) == k[0] for c in p.contexts)}

    def _finish(self, job: _Job, completed: bool) -> None:
        p = job.proc
        end = self.clock.now() if completed else -1
        if not completed or end > job.deadline:
            job.flags |= Flag.MISSED
        self.sink(JobRecord(p.index, job.k, job.release, job.seen, job.start, end, job.exec,
                            job.ovh, job.mode, job.flags, tuple(job.node_ns),
                            tuple(job.inputs), job.stale, tuple(job.events), job.dropped))
        if job.flags & Flag.OVERRUN and p.spec.on_overrun == "skip_next":
            p.skip_next = True
        if job.flags & Flag.MISSED and p.spec.on_miss == "skip_next":
            p.skip_next = True
        if self.opts.on_job_end is not None:
            self.opts.on_job_end()

    def _skip(self, p: _Proc, k: int, release: int, mode: int) -> None:
        self.sink(JobRecord(p.index, k, release, self.clock.now(), -1, -1, 0, 0, mode,
                            Flag.SKIPPED, tuple(-1 for _ in p.spec.nodes),
                            tuple(-1 for _ in p.data_in), 0, tuple(0 for _ in p.ev_in), 0))

    async def run(self, idle: Callable[[int], None] | None = None) -> None:
        """Run until the duration's releases are done (or :meth:`stop`), then until the
        ready jobs complete or the hard end."""
        previous = None
        if self._use_timer:
            previous = signal.signal(signal.SIGALRM, self._on_budget)
        try:
            await self._run(idle)
        finally:
            if self._use_timer:
                signal.setitimer(signal.ITIMER_REAL, 0)
                signal.signal(signal.SIGALRM, previous or signal.SIG_DFL)

    async def _run(self, idle: Callable[[int], None] | None) -> None:
        clock = self.clock
        opts = self.opts
        for p in self.procs:
            p.after = max(p.after, opts.start_ns - 1)
        releases: list[tuple[int, int, int]] = []
        version = -1

        def schedule(i: int) -> None:
            p = self.procs[i]
            t = next_release(self._segments(p.index), p.spec.period_ns, p.after)
            if t is not None:
                heapq.heappush(releases, (t, p.rank, i))

        ready: list[tuple[tuple[int, ...], int, _Job]] = []
        seq = 0
        now = clock.now()
        while True:
            if self._stop:
                releases = []
            elif self.log.version() != version:
                # a switch was written: the release pattern after it follows the protocol
                # (old processes stop, new ones start at the request + offset)
                version = self.log.version()
                releases = []
                for i in range(len(self.procs)):
                    schedule(i)
            while releases and releases[0][0] <= now:
                t, rank, i = heapq.heappop(releases)
                p = self.procs[i]
                p.after = t
                schedule(i)
                if t >= opts.duration_ns:
                    continue
                k = job_index(self._segments(p.index), p.spec, t)
                p.k = k + 1
                self._last_seen = max(self._last_seen, t)
                mode = self.log.mode_at(t)
                nodes = self._nodes(p, mode)
                if nodes is None:
                    continue
                if p.skip_next:
                    p.skip_next = False
                    self._skip(p, k, t, mode)
                    continue
                c0 = clock.cpu()
                job = _Job(p, k, t, mode, nodes, now)
                key = ((t + p.spec.deadline_ns, rank, t) if self.edf else (rank, t))
                heapq.heappush(ready, (key, seq, job))
                seq += 1
                if not clock.virtual:
                    job.ovh += clock.cpu() - c0
            if ready:
                if now >= opts.end_ns:
                    for _, _, job in ready:
                        job.flags |= Flag.UNFINISHED | Flag.ABORTED
                        self._finish(job, completed=False)
                    ready.clear()
                    break
                # a started non-preemptive job keeps the processor at node boundaries
                job = self._keep if self._keep is not None else ready[0][2]
                limit = releases[0][0] if opts.preempt and releases else None
                if self._run_node(job, limit):
                    self._keep = None
                    if ready[0][2] is job:
                        heapq.heappop(ready)
                    else:
                        ready = [e for e in ready if e[2] is not job]
                        heapq.heapify(ready)
                elif keeps_processor(job.proc.spec, job.pos > 0 or job.rem >= 0):
                    self._keep = job
                now = clock.now()
                continue
            polling = opts.mode_poll_ns > 0 and now < opts.duration_ns
            if not releases and not polling:
                break
            nxt = releases[0][0] if releases else opts.duration_ns
            if nxt >= opts.duration_ns and all(r[0] >= opts.duration_ns for r in releases) \
                    and not polling:
                break
            if idle is not None:
                idle(now)
                if self._stop:
                    continue
            if polling:
                nxt = min(nxt, now + opts.mode_poll_ns)
            await clock.sleep_until(nxt)
            now = clock.now()
