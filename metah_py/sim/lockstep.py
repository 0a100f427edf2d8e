"""A virtual-time executor: a model's node functions against the simulated robot, fast.

``metah run --world`` executes a model in real time with the runtime. This executor runs
the same node functions with the same data semantics in *virtual* time, as fast as
Python computes them and bit-for-bit reproducibly. ``metah calibrate`` uses it to drive
a mission through its world while timing every node on the inputs it really gets; tests
and the corpus mission table use it to check what a mission does without waiting for it
in real time.

Semantics (those of the analysis, ``docs/runtime.md``):

- Releases on the grid ``offset + k * period``. Scheduling is preemptive at node
  boundaries (a running node is never interrupted, as in one interpreter), by the
  processor's policy: fixed priority (rate or deadline monotonic, or explicit), or EDF.
  A node occupies the virtual CPU for its declared worst-case time (``exec="worst"``) or
  for nothing (``exec="zero"``); device calls happen at the node's start time.
- Connections are delayed (LET) unless declared otherwise: a job's inputs are the values
  of the producer jobs whose outputs were visible at its release; outputs become visible
  at the producer's deadline (or its completion, if later: a miss). Immediate
  connections deliver the producer's value of the same frame; sampled ones the latest.
- Modes: a requested mode is entered at the next instant at which every process whose
  node set differs between the two modes is released together (the end of their
  hyperperiod), before the jobs of that instant are released. Only the active mode's
  processes are released, and only its nodes of a partly active process run.
"""

from __future__ import annotations

import heapq
import importlib
import math
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from metah_py.model import Application, Scheduling, System, Timing

NodeFn = Callable[[Any], None]


class ExecutorError(RuntimeError):
    """The model cannot be executed (a node without implementation, a failing node)."""


@dataclass
class VirtualContext:
    """The node context (TEAM.md contract) of the virtual-time executor."""

    now_ns: int
    job: int
    process: str
    node: str
    mode: str | None
    inputs: Mapping[str, object]
    fresh: Mapping[str, bool]
    outputs: dict[str, object]
    local: dict[str, object]
    state: dict[str, object]
    config: Mapping[str, object]
    devices: Mapping[str, object]
    requests: list[str]

    def emit(self, port: str, value: object) -> None:
        self.outputs.setdefault(port, [])
        out = self.outputs[port]
        assert isinstance(out, list)
        out.append(value)

    def request_mode(self, name: str) -> None:
        self.requests.append(name)

    def device(self, name: str) -> object:
        try:
            return self.devices[name]
        except KeyError:
            raise KeyError(f"no device '{name}' in this run") from None


@dataclass
class JobRecord:
    process: str
    job: int
    release_ns: int
    start_ns: int
    finish_ns: int
    deadline_ns: int
    mode: str | None

    @property
    def missed(self) -> bool:
        return self.finish_ns > self.deadline_ns


@dataclass
class ProcessStats:
    jobs: int = 0
    misses: int = 0
    max_response_ns: int = 0


@dataclass
class VirtualResult:
    end_ns: int
    stats: dict[str, ProcessStats]
    modes: list[tuple[int, str]]  # (time, mode entered)
    jobs: list[JobRecord] = field(default_factory=list)
    stopped: bool = False  # the stop condition ended the run

    @property
    def misses(self) -> int:
        return sum(s.misses for s in self.stats.values())


def load_function(spec: str) -> NodeFn:
    """``"package.module:function"`` -> the function."""
    mod, _, name = spec.partition(":")
    try:
        fn = getattr(importlib.import_module(mod), name)
    except (ImportError, AttributeError) as exc:
        raise ExecutorError(f"cannot load implementation '{spec}': {exc}") from None
    if not callable(fn):
        raise ExecutorError(f"implementation '{spec}' is not a function")
    return fn  # type: ignore[no-any-return]


@dataclass
class _Job:
    key: tuple[Any, ...]
    process: str
    index: int
    release: int
    deadline: int
    nodes: list[str]
    inputs: dict[str, object]
    fresh: dict[str, bool]
    mode: str | None
    local: dict[str, object] = field(default_factory=dict)
    outputs: dict[str, object] = field(default_factory=dict)
    next_node: int = 0
    start: int | None = None


NodeHook = Callable[[VirtualContext, NodeFn], None]


class VirtualExecutor:
    """Execute one application of ``system`` in virtual time."""

    def __init__(self, system: System, node_config: Mapping[str, Mapping[str, Any]],
                 devices: Mapping[str, object], clock: list[int] | None = None,
                 app: str | None = None, exec_model: str = "worst",
                 seed: int = 0, record_jobs: bool = False,
                 call_node: NodeHook | None = None) -> None:
        apps = system.applications
        if not apps:
            raise ExecutorError("the model has no application")
        chosen: Application | None = apps[0] if app is None else next(
            (a for a in apps if a.name == app), None)
        if chosen is None:
            raise ExecutorError(f"no application '{app}'")
        self.app = chosen
        self.system = system
        self.procs = {p.name: p for p in system.processes if p.name in chosen.processes}
        cpu_name = chosen.processor_of(next(iter(self.procs))) if self.procs else None
        cpu = system.processor(cpu_name) if cpu_name else None
        self.scheduling = cpu.scheduling if cpu is not None else Scheduling.RATE_MONOTONIC
        self.devices = devices
        self.clock = clock if clock is not None else [0]
        self.exec_model = exec_model
        self.record_jobs = record_jobs
        self.call_node = call_node
        self.node_config = node_config
        self.functions: dict[tuple[str, str], NodeFn] = {}
        self.node_time: dict[tuple[str, str], int] = {}
        self.state: dict[tuple[str, str], dict[str, object]] = {}
        self.config: dict[tuple[str, str], dict[str, object]] = {}
        missing = []
        cache: dict[str, NodeFn] = {}
        for p in self.procs.values():
            if p.period_ns is None:
                raise ExecutorError(f"process {p.name} has no period")
            for n in p.nodes or ():
                impl = getattr(n, "implementation", None) or (node_config.get(n.name) or {}).get(
                    "implementation")
                if not impl:
                    missing.append(f"{p.name}.{n.name} "
                                   f"({(node_config.get(n.name) or {}).get('procedure', '?')})")
                    continue
                if impl not in cache:
                    cache[impl] = load_function(str(impl))
                self.functions[(p.name, n.name)] = cache[impl]
                self.node_time[(p.name, n.name)] = n.time.worst
                self.state[(p.name, n.name)] = {}
                cfg = dict(node_config.get(n.name) or {})
                cfg.setdefault("seed", seed)
                self.config[(p.name, n.name)] = cfg
            if p.nodes is None:
                raise ExecutorError(f"process {p.name} has no nodes (execution_time processes "
                                    "are run by metah run --synthetic)")
        if missing:
            raise ExecutorError("nodes without implementation: " + ", ".join(missing))
        # connections into each (process, port)
        self.conns: dict[tuple[str, str], list[tuple[str, str, Timing]]] = {}
        for c in chosen.connections:
            self.conns.setdefault((c.src_process, c.src_port), []).append(
                (c.dst_process, c.dst_port, c.timing))
        self.timeline: dict[tuple[str, str], list[tuple[int, int, object]]] = {}
        self.last_seen: dict[tuple[str, str], int] = {}
        modes = {m.name: m for m in chosen.modes}
        self.modes = modes
        init = chosen.initial_mode
        self.mode: str | None = init.name if init is not None else None
        self.pending: str | None = None

    # ---------------------------------------------------------------- modes
    def active(self, mode: str | None) -> dict[str, list[str]]:
        """process -> nodes that run in ``mode`` (all processes without modes)."""
        out: dict[str, list[str]] = {}
        m = self.modes.get(mode) if mode is not None else None
        for name, p in self.procs.items():
            nodes = [n.name for n in p.nodes or ()]
            if m is None:
                out[name] = nodes
                continue
            if m.processes is not None and name not in m.processes:
                continue
            chosen = {n for pr, n in m.nodes if pr == name}
            out[name] = [n for n in nodes if n in chosen] if chosen else nodes
        return out

    def _change_period(self, old: str | None, new: str) -> int:
        a, b = self.active(old), self.active(new)
        involved = [p for p in self.procs if a.get(p) != b.get(p)]
        h = 1
        for p in involved or list(self.procs):
            per = self.procs[p].period_ns or 1
            h = h * per // math.gcd(h, per)
        return h

    # ---------------------------------------------------------------- scheduling
    def _key(self, proc: str, release: int, deadline: int) -> tuple[Any, ...]:
        p = self.procs[proc]
        if self.scheduling is Scheduling.EDF:
            return (deadline, release, proc)
        if self.scheduling is Scheduling.FIXED_PRIORITY and p.priority is not None:
            return (-p.priority, release, proc)
        if self.scheduling is Scheduling.DEADLINE_MONOTONIC:
            return (p.effective_deadline_ns or p.period_ns or 0, release, proc)
        return (p.period_ns or 0, release, proc)

    def _freeze(self, proc: str, release: int) -> tuple[dict[str, object], dict[str, bool]]:
        inputs: dict[str, object] = {}
        fresh: dict[str, bool] = {}
        p = self.procs[proc]
        for port in p.ports:
            if port.direction.value != "in":
                continue
            tl = self.timeline.get((proc, port.name), [])
            value: object = None
            seq = -1
            for visible, s, v in reversed(tl):
                if visible <= release:
                    value, seq = v, s
                    break
            inputs[port.name] = value
            fresh[port.name] = seq != self.last_seen.get((proc, port.name), -1) and seq >= 0
            self.last_seen[(proc, port.name)] = seq
            if len(tl) > 64:  # keep the timeline short (values visible before now suffice)
                del tl[:len(tl) - 32]
        return inputs, fresh

    def _publish(self, job: _Job, finish: int) -> None:
        for port, value in job.outputs.items():
            for dst_proc, dst_port, timing in self.conns.get((job.process, port), ()):
                visible = finish if timing is not Timing.DELAYED else max(job.deadline, finish)
                self.timeline.setdefault((dst_proc, dst_port), []).append(
                    (visible, job.index, value))

    # ---------------------------------------------------------------- run
    def run(self, until_ns: int, stop: Callable[[], bool] | None = None,
            progress: Callable[[int], None] | None = None) -> VirtualResult:
        stats = {p: ProcessStats() for p in self.procs}
        modes_log: list[tuple[int, str]] = []
        if self.mode is not None:
            modes_log.append((0, self.mode))
        jobs_log: list[JobRecord] = []
        next_release = {p: self.procs[p].offset_ns for p in self.procs}
        job_index = dict.fromkeys(self.procs, 0)
        ready: list[tuple[tuple[Any, ...], int, _Job]] = []
        seq = 0
        t = 0
        change_at: int | None = None
        stopped = False
        last_progress = 0
        while True:
            nxt = min(next_release.values()) if next_release else until_ns
            if not ready:
                t = max(t, nxt)
            if t >= until_ns:
                break
            while next_release and min(next_release.values()) <= t:
                r = min(next_release.values())
                # mode change point, then the releases of instant r
                if self.pending is not None and change_at is not None and r >= change_at:
                    self.mode, self.pending, change_at = self.pending, None, None
                    modes_log.append((r, self.mode))
                act = self.active(self.mode)
                for p in sorted(self.procs):
                    if next_release[p] != r:
                        continue
                    per = self.procs[p].period_ns or 1
                    next_release[p] = r + per
                    k = job_index[p]
                    job_index[p] = k + 1
                    if p not in act:
                        continue
                    deadline = r + (self.procs[p].effective_deadline_ns or per)
                    inputs, fresh = self._freeze(p, r)
                    job = _Job(self._key(p, r, deadline), p, k, r, deadline, list(act[p]),
                               inputs, fresh, self.mode)
                    heapq.heappush(ready, (job.key, seq, job))
                    seq += 1
            if not ready:
                continue
            # run the next node of the highest-priority ready job
            _, _, job = ready[0]
            if job.start is None:
                job.start = t
            if job.next_node < len(job.nodes):
                name = job.nodes[job.next_node]
                job.next_node += 1
                key = (job.process, name)
                self.clock[0] = t
                requests: list[str] = []
                ctx = VirtualContext(
                    now_ns=job.release, job=job.index, process=job.process, node=name,
                    mode=job.mode, inputs=job.inputs, fresh=job.fresh, outputs=job.outputs,
                    local=job.local, state=self.state[key], config=self.config[key],
                    devices=self.devices, requests=requests)
                fn = self.functions[key]
                try:
                    if self.call_node is not None:
                        self.call_node(ctx, fn)
                    else:
                        fn(ctx)
                except ExecutorError:
                    raise
                except Exception as exc:
                    raise ExecutorError(f"node {job.process}.{name} failed at "
                                        f"t={t} ns: {type(exc).__name__}: {exc}") from exc
                for req in requests:
                    if req not in self.modes:
                        raise ExecutorError(f"node {job.process}.{name} requested unknown "
                                            f"mode '{req}'")
                    if req != self.mode or self.pending is not None:
                        self.pending = req if req != self.mode else None
                        if self.pending is not None:
                            hyper = self._change_period(self.mode, req)
                            change_at = (t // hyper + 1) * hyper
                        else:
                            change_at = None
                if self.exec_model == "worst":
                    t += self.node_time[key]
                if job.next_node < len(job.nodes):
                    continue
            # job complete
            heapq.heappop(ready)
            st = stats[job.process]
            st.jobs += 1
            if t > job.deadline:
                st.misses += 1
            st.max_response_ns = max(st.max_response_ns, t - job.release)
            self._publish(job, t)
            if self.record_jobs:
                jobs_log.append(JobRecord(job.process, job.index, job.release, job.start or t,
                                          t, job.deadline, job.mode))
            if progress is not None and t - last_progress >= 1_000_000_000:
                last_progress = t
                progress(t)
            if stop is not None and stop():
                stopped = True
                break
        return VirtualResult(min(t, until_ns) if not stopped else t, stats, modes_log,
                             jobs_log, stopped)
