"""``--isolation process``: one OS process per rate group, preempted by the kernel.

Layout of a run (``docs/runtime.md``, "Process isolation")::

    host (the caller)          devices, record draining, progress, stop, mode requests
     |- keeper g  (one per group, SCHED_OTHER, sleeps in waitpid)
     |    '- worker g          the group's executive: SCHED_FIFO, pinned, budgeted
     '- ranker p  (EDF processors only, SCHED_FIFO above every group)

* Priorities: fixed priority -> ``SCHED_FIFO`` ``FIFO_BASE + (n - rank)`` (the analysed
  order); EDF -> the ranker re-ranks the groups' FIFO priorities by the absolute deadline
  of their current job just before every release (and when a backlogged group moves to
  its next job), so the kernel runs earliest-deadline-first; a group waits at its
  release until the ranker has ranked that instant.
* A model processor is one core: every group (and the ranker) of a processor is pinned
  to the same CPU; the host runs on the other CPUs when there are any.
* Budgets: a job that exhausts its declared execution time (budget timer, ``SIGALRM``) drops to
  ``SCHED_OTHER`` until its next job, so an overrun can delay no other group and never
  feeds the kernel's RT throttling; ``on_overrun => restart`` kills the group's process
  and its keeper forks a fresh one (fresh memory), which resumes at its next release;
  ``RLIMIT_RTTIME`` is the backstop for code the timer cannot interrupt (a long C call).
* Buffers, the mode log, per-group status and the job-record rings live in one
  anonymous shared ``mmap`` created before the forks.
* Without the privileges (no ``SCHED_FIFO``/affinity) the run goes on with a warning.
"""

from __future__ import annotations

import asyncio
import contextlib
import mmap
import multiprocessing
import os
import pickle
import signal
import socket
import sys
import time
import traceback
from collections.abc import Callable, Mapping
from typing import Any

from metah_py import codes
from metah_py.runtime import realtime
from metah_py.runtime.api import (
    Progress,
    RunError,
    RunHandle,
    RunOptions,
    RunResult,
    _runs,
    hard_end,
)
from metah_py.runtime.changes import measure_changes
from metah_py.runtime.clock import RealClock, latency_qos, new_event_loop
from metah_py.runtime.context import NodeContext
from metah_py.runtime.devices import DeviceCall, RemoteDevice, serve_call
from metah_py.runtime.executive import ExecOptions, Executive, request_instant
from metah_py.runtime.loader import NodeFunction
from metah_py.runtime.modes import ModeRequestError, request_switch
from metah_py.runtime.monitor import Finding, summarise
from metah_py.runtime.ranker import ranker
from metah_py.runtime.records import Flag, JobRecord, RecordRing
from metah_py.runtime.shared import (
    DRAIN_NS,
    EXIT_RESTART,
    MODE_GUARD_NS,
    Shared,
    St,
    layout,
)
from metah_py.runtime.spec import ApplicationSpec

__all__ = ["run_isolated"]

def _fifo_priority(app: ApplicationSpec, g: int) -> int:
    p = app.processes[g]
    n = sum(1 for q in app.processes if q.processor == p.processor)
    return realtime.FIFO_BASE + (n - p.rank)


class _Group:
    """What a worker needs to run rate group ``g`` (built in the host before forking)."""

    def __init__(self, g: int, cpu_index: int, core: int | None, sock: socket.socket,
                 wake: int | None, devices: frozenset[str]) -> None:
        self.g = g
        self.devices = devices
        """Names of the host's devices."""
        self.cpu_index = cpu_index
        self.core = core
        self.sock = sock
        self.wake = wake
        """Write end of the EDF ranker's pipe (EDF processors only)."""


def run_isolated(app: ApplicationSpec, impls: Mapping[tuple[str, str], NodeFunction | None],
                 devices: dict[str, object], config: dict[str, dict[str, object]],
                 opts: RunOptions, mode: int) -> RunResult:
    warnings: list[str] = []
    cores: list[int] = []
    host_cores: list[int] = []
    if opts.realtime:
        got = realtime.cores_for(len(app.processors), opts.share_cores)
        if isinstance(got, str):
            raise RunError(got, codes.TOO_FEW_CORES.code, 2)
        cores, host_cores = got
    plan, caps = layout(app, opts.message_bytes)
    raw = mmap.mmap(-1, plan.size)
    mem = memoryview(raw)
    log = plan.bind(mem)
    plan.clear(log, mode)
    rings = []
    for g, p in enumerate(app.processes):
        base, _ = plan.extra[f"ring{g}"]
        n_in = sum(1 for c in app.connections if c.dst_process == p.name and not c.is_event)
        n_ev = sum(1 for c in app.connections if c.dst_process == p.name and c.is_event)
        ring = RecordRing(mem, base, caps[g], len(p.nodes), n_in, n_ev)
        ring.clear()
        rings.append(ring)
    shared = Shared(mem, plan, log, rings)
    for g in range(len(app.processes)):
        shared.set_status(g, St.LAST_JOB, -1)
        shared.set_status(g, St.DEADLINE, -1)
    lock = multiprocessing.get_context("fork").Lock()
    cpu_index = {c.name: k for k, c in enumerate(app.processors)}
    wakes: dict[int, tuple[int, int]] = {}
    for k, c in enumerate(app.processors):
        if c.edf:
            wakes[k] = os.pipe()
    groups: list[_Group] = []
    host_socks: list[socket.socket] = []
    for g, p in enumerate(app.processes):
        a, b = socket.socketpair(socket.AF_UNIX, socket.SOCK_SEQPACKET)
        k = cpu_index[p.processor]
        groups.append(_Group(g, k, cores[k] if cores else None, b,
                             wakes[k][1] if k in wakes else None, frozenset(devices)))
        host_socks.append(a)
    t0 = time.monotonic_ns()
    end = hard_end(app, opts.duration_ns, "process")
    saved = realtime.Scheduling()
    fifo_ok = realtime.set_fifo(realtime.FIFO_BASE)  # probe; children set their own
    with contextlib.suppress(OSError):
        os.sched_setscheduler(0, os.SCHED_OTHER, os.sched_param(0))
    if not opts.realtime:
        fifo_ok = False
    elif not fifo_ok:
        warnings.append("SCHED_FIFO not permitted: the rate groups run as SCHED_OTHER with "
                        "nice values by priority; the run does not match the analysis "
                        "(misses may appear or vanish)")
    sys.stdout.flush()
    sys.stderr.flush()
    keepers: dict[int, int] = {}
    rankers: list[int] = []
    # Freeze the host's objects across the forks: no collection in a child ever touches
    # (and so copies) the inherited heap.
    was_frozen = realtime.frozen()
    realtime.freeze_gc()
    for grp in groups:
        pid = os.fork()
        if pid == 0:  # pragma: no cover - runs in the child
            _keeper(app, grp, shared, lock, impls, config, opts, end, fifo_ok,
                    host_socks, groups)
        keepers[pid] = grp.g
    for k, (r_fd, _) in wakes.items():
        pid = os.fork()
        if pid == 0:  # pragma: no cover - runs in the child
            ranker(app, k, cores[k] if cores else None, shared, end, r_fd, fifo_ok, opts)
        rankers.append(pid)
    realtime.unfreeze_gc(was_frozen)
    for grp in groups:
        grp.sock.close()
    for r_fd, w_fd in wakes.values():
        os.close(r_fd)
        os.close(w_fd)
    if opts.realtime:
        if host_cores:
            realtime.pin(set(host_cores))
        if fifo_ok:
            realtime.set_fifo(realtime.HOST_PRIORITY)
    # Start barrier: the epoch is set once every group is built and waiting for it.
    limit = time.monotonic_ns() + 60_000_000_000
    start_failure: str | None = None
    while not all(shared.status(g)[St.READY] for g in range(len(app.processes))):
        dead = [keepers[pid] for pid in keepers if os.waitpid(pid, os.WNOHANG)[0]]
        if dead or time.monotonic_ns() > limit:
            names = ", ".join(app.processes[g].name for g in dead) or "some group"
            start_failure = (f"rate group {names} failed during start-up"
                             if dead else "the rate groups did not start within 60 s")
            shared.stop()
            shared.set_epoch(time.monotonic_ns())
            break
        time.sleep(0.001)
    epoch = max(time.monotonic_ns() + 20_000_000, t0 + opts.startup_ns)
    shared.set_epoch(epoch)
    clock = RealClock(epoch)
    host = _Host(app, shared, lock, devices, host_socks, keepers, rankers, clock, opts, end,
                 mode)
    if start_failure is not None:
        host.warnings.append(start_failure + ": nothing ran")
    try:
        host.serve()
    finally:
        saved.restore()
        for s in host_socks:
            s.close()
    records = host.records
    for g, ring in enumerate(rings):
        records += ring.drain(g)
    lost = sum(r.lost() for r in rings)
    restarts = [shared.status(g)[St.RESTARTS] for g in range(len(app.processes))]
    for g, st in enumerate(shared.status(g) for g in range(len(app.processes))):
        if st[St.KILLS]:
            host.notices.append(f"{app.processes[g].name}: killed {st[St.KILLS]} times by the "
                                "RLIMIT_RTTIME backstop (a runaway the budget timer could "
                                "not stop) and restarted")
        if st[St.CRASHES]:
            host.notices.append(f"{app.processes[g].name}: its OS process died {st[St.CRASHES]} "
                                "times and was restarted")
    records.sort(key=lambda r: (r.release_ns, r.process, r.job))
    entries = log.entries()
    changes = tuple((t, app.modes[m].name) for t, m in entries[1:])
    modes_run = sorted({mode} | {m for _, m in entries[1:]})
    synthetic = frozenset(p.name for p in app.processes
                          if opts.synthetic is not None
                          or all(impls[(p.name, n.name)] is None for n in p.nodes))
    measured = measure_changes(app, records, log.raw(), "process")
    stats = summarise(app, records, "process", modes_run, lost, restarts, synthetic,
                      measured.transient, [Finding(*f) for f in measured.findings])
    warnings += host.warnings
    with contextlib.suppress(BufferError):
        mem.release()
        raw.close()
    wall = time.monotonic_ns() - t0
    return RunResult(app, "process", "real", app.modes[mode].name, opts.duration_ns,
                     opts.synthetic, tuple(records), stats, tuple(warnings),
                     tuple(host.notices), changes,
                     tuple((c.name, cores[k]) for k, c in enumerate(app.processors)
                           if cores),
                     "SCHED_FIFO" if fifo_ok else "SCHED_OTHER", wall,
                     changes=measured.changes)


# --- host -------------------------------------------------------------------------------


class _Host:
    def __init__(self, app: ApplicationSpec, shared: Shared, lock: Any,
                 devices: dict[str, object], socks: list[socket.socket],
                 keepers: dict[int, int], rankers: list[int], clock: RealClock,
                 opts: RunOptions, end: int, mode: int) -> None:
        self.app = app
        self.shared = shared
        self.lock = lock
        self.devices = devices
        self.socks = socks
        self.keepers = dict(keepers)
        self.rankers = list(rankers)
        self.clock = clock
        self.opts = opts
        self.end = end
        self.records: list[JobRecord] = []
        self.notices: list[str] = []
        self.warnings: list[str] = []
        self._last_progress = 0
        self.mode = mode

    def _write_mode(self, t_s: int, target: int, tag: int) -> bool:
        ok = self.shared.log.append(t_s, target, tag)
        if ok and target >= 0 and self.clock.now() >= t_s:
            self.notices.append(f"mode change to {self.app.modes[target].name} was written "
                                f"after its switch instant {t_s} ns (some groups may have "
                                "switched late)")
        return ok

    def request_mode(self, name: str) -> int:
        """A host request: from the last scheduled mode, at now + the guard (decided and
        written under the mode log's lock, like the groups' requests)."""
        y = request_instant(self.clock.now(), MODE_GUARD_NS, -1, None)
        with self.lock:
            out = request_switch(self.app, self.shared.log.switches(), name, y, None,
                                 "process", self._write_mode)
        if out.kind == "full":
            raise ModeRequestError("too many mode changes in one run (mode log full)")
        if out.kind == "undeclared":
            self.notices.append(f"mode request -> {name} refused: no declared transition "
                                "from the current mode (not executed)")
        return out.at_ns if out.kind == "scheduled" and out.at_ns is not None else -1

    def _on_message(self, g: int) -> None:
        sock = self.socks[g]
        try:
            data = sock.recv(1 << 20, socket.MSG_DONTWAIT)
        except (BlockingIOError, InterruptedError):
            return
        except OSError:
            return
        if not data:
            return
        kind, ident, *rest = pickle.loads(data)
        if kind == "notice":
            if len(self.notices) < 50:
                self.notices.append(str(rest[0]))
            return
        call, args, kwargs = rest
        assert isinstance(call, DeviceCall)
        try:
            reply: tuple[str, int, object] = ("ok", ident, serve_call(self.devices, call,
                                                                      args, kwargs))
        except Exception:
            reply = ("error", ident, traceback.format_exc(limit=8))
        try:
            sock.send(pickle.dumps(reply, protocol=pickle.HIGHEST_PROTOCOL))
        except (pickle.PicklingError, TypeError, AttributeError) as exc:
            sock.send(pickle.dumps(("error", ident, f"result does not pickle: {exc}")))
        except OSError:
            pass

    def _tick(self) -> bool:
        """Drain records, report progress, reap keepers; ``True`` when all are done."""
        for g, ring in enumerate(self.shared.rings):
            self.records += ring.drain(g)
        now = self.clock.now()
        opts = self.opts
        if opts.until is not None and not self.shared.stopped() and opts.until():
            self.shared.stop()
        if opts.progress is not None and now - self._last_progress >= \
                opts.progress_interval_ns and now >= 0:
            self._last_progress = now
            opts.progress(Progress(now, opts.duration_ns, len(self.records),
                                   sum(1 for r in self.records if r.flags & Flag.MISSED)))
        for pid in list(self.keepers) + list(self.rankers):
            try:
                done, _ = os.waitpid(pid, os.WNOHANG)
            except ChildProcessError:
                done = pid
            if done:
                self.keepers.pop(pid, None)
                if pid in self.rankers:
                    self.rankers.remove(pid)
        if now > self.end + 2_000_000_000 and (self.keepers or self.rankers):
            self._kill_all("did not finish 2 s after the run's end")
        return not self.keepers and not self.rankers

    def _kill_all(self, why: str) -> None:
        for g in range(len(self.app.processes)):
            pid = self.shared.status(g)[St.PID]
            if pid > 0:
                with contextlib.suppress(OSError):
                    os.kill(pid, signal.SIGKILL)
        for pid in list(self.keepers) + list(self.rankers):
            with contextlib.suppress(OSError):
                os.kill(pid, signal.SIGKILL)
            with contextlib.suppress(ChildProcessError):
                os.waitpid(pid, 0)
        names = ", ".join(self.app.processes[g].name for g in self.keepers.values())
        self.warnings.append(f"rate groups {names or '(ranker)'} {why}: killed")
        self.keepers.clear()
        self.rankers.clear()

    def serve(self) -> None:
        loop = new_event_loop()
        handle = RunHandle(self.clock, self.request_mode, self.shared.stop)
        _runs.append(handle)
        try:
            for g, s in enumerate(self.socks):
                s.setblocking(False)
                loop.add_reader(s.fileno(), self._on_message, g)
            if self.opts.on_start is not None:
                self.opts.on_start(handle)

            async def main() -> None:
                while not self._tick():
                    await asyncio.sleep(DRAIN_NS / 1e9)

            try:
                loop.run_until_complete(main())
            except KeyboardInterrupt:
                self.shared.stop()
                self._kill_all("were interrupted")
                raise
        except ModeRequestError as exc:
            self.shared.stop()
            self._kill_all("stopped")
            raise RunError(str(exc), codes.UNKNOWN_MODE.code, 2) from None
        finally:
            for s in self.socks:
                with contextlib.suppress(Exception):
                    loop.remove_reader(s.fileno())
            loop.close()
            _runs.pop()


# --- keeper and worker (children) -------------------------------------------------------


def _child_setup(keep: socket.socket | None, socks: list[socket.socket]) -> None:
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    for s in socks:
        if s is not keep:
            with contextlib.suppress(OSError):
                s.close()


def _keeper(app: ApplicationSpec, grp: _Group, shared: Shared, lock: Any,
            impls: Mapping[tuple[str, str], NodeFunction | None],
            config: dict[str, dict[str, object]], opts: RunOptions, end: int,
            fifo_ok: bool, host_socks: list[socket.socket],
            groups: list[_Group]) -> None:  # pragma: no cover - child process
    code = 0
    try:
        _child_setup(grp.sock, host_socks + [x.sock for x in groups])
        incarnation = 0
        restarted = False
        while True:
            pid = os.fork()
            if pid == 0:
                _worker(app, grp, shared, lock, impls, config, opts, end, fifo_ok,
                        incarnation, restarted)
            shared.set_status(grp.g, St.PID, pid)
            _, status = os.waitpid(pid, 0)
            if os.WIFEXITED(status) and os.WEXITSTATUS(status) == 0:
                break
            if time.monotonic_ns() - shared.epoch() >= opts.duration_ns or shared.stopped():
                break
            st = shared.status(grp.g)
            shared.set_status(grp.g, St.RESTARTS, st[St.RESTARTS] + 1)
            if os.WIFSIGNALED(status) and os.WTERMSIG(status) in (signal.SIGXCPU,
                                                                  signal.SIGKILL):
                shared.set_status(grp.g, St.KILLS, st[St.KILLS] + 1)
            elif not (os.WIFEXITED(status) and os.WEXITSTATUS(status) == EXIT_RESTART):
                shared.set_status(grp.g, St.CRASHES, st[St.CRASHES] + 1)
            # a restart the worker asked for recorded its aborted job itself
            restarted = os.WIFEXITED(status) and os.WEXITSTATUS(status) == EXIT_RESTART
            incarnation += 1
    except BaseException:
        code = 70
    os._exit(code)


def _worker(app: ApplicationSpec, grp: _Group, shared: Shared, lock: Any,
            impls: Mapping[tuple[str, str], NodeFunction | None],
            config: dict[str, dict[str, object]], opts: RunOptions, end: int,
            fifo_ok: bool, incarnation: int,
            restarted: bool = False) -> None:  # pragma: no cover - child process
    code = 0
    try:
        code = _work(app, grp, shared, lock, impls, config, opts, end, fifo_ok,
                     incarnation, restarted)
    except BaseException:
        with contextlib.suppress(Exception):
            grp.sock.send(pickle.dumps(("notice", 0, "rate group "
                                        f"{app.processes[grp.g].name} failed:\n"
                                        + traceback.format_exc(limit=8))))
        code = 70
    os._exit(code)


def _work(app: ApplicationSpec, grp: _Group, shared: Shared, lock: Any,
          impls: Mapping[tuple[str, str], NodeFunction | None],
          config: dict[str, dict[str, object]], opts: RunOptions, end: int,
          fifo_ok: bool, incarnation: int,
          killed_after_record: bool = False) -> int:  # pragma: no cover - child process
    g = grp.g
    spec = app.processes[g]
    cpu = app.processor(spec.processor)
    device_names = grp.devices
    prio = _fifo_priority(app, g)
    if grp.core is not None:
        realtime.pin({grp.core})
    if not fifo_ok:
        realtime.set_other(nice=min(19, spec.rank))
    clock = RealClock(shared.epoch(), opts.spin_ns, opts.wait)
    ring = shared.rings[g]
    ids = [incarnation << 32]

    def charge_for(ctx: NodeContext) -> Callable[[int], None]:
        def charge(ns: int) -> None:
            ctx._remote_ns += ns
        return charge

    def device(name: str, ctx: NodeContext) -> object:
        if name not in device_names:
            raise KeyError(f"no device {name!r}; the host provides: "
                           f"{', '.join(sorted(device_names)) or 'none'}")

        def stamp(dev: str, method: str) -> DeviceCall:
            return DeviceCall(dev, method, clock.now(), ctx.process, ctx.node, ctx.job)
        return RemoteDevice(name, grp.sock, stamp, charge_for(ctx), ids)

    def notice(text: str) -> None:
        with contextlib.suppress(OSError):
            grp.sock.send(pickle.dumps(("notice", 0, text)), socket.MSG_DONTWAIT)

    def write_mode(t_s: int, target: int, tag: int) -> bool:
        ok = shared.log.append(t_s, target, tag)  # under the lock (Executive.mode_lock)
        if ok and target >= 0 and clock.now() >= t_s:
            notice(f"mode change to {app.modes[target].name} was written after its switch "
                   "instant (some groups may have switched late)")
        return ok

    def demote(on: bool) -> None:
        shared.set_status(g, St.DEMOTED, 1 if on else 0)
        if not fifo_ok:
            return
        if on:
            realtime.set_other()
        elif not cpu.edf:
            realtime.set_fifo(prio)
        elif grp.wake is not None:
            os.write(grp.wake, b"d")

    def job_start(release: int, deadline: int) -> None:
        shared.set_status(g, St.LAST_JOB, (release - spec.offset_ns) // spec.period_ns)
        shared.set_status(g, St.DEADLINE, deadline)
        if grp.wake is None or not fifo_ok:
            return
        # EDF: run only once the ranker has ranked this release; a job that starts late
        # (backlog) asks for a re-rank with its own deadline. The ranker runs above every
        # group, so it has done so when the write returns.
        if shared.ranked(grp.cpu_index) >= release and shared.status(g)[St.RANKED_BY] != deadline:
            os.write(grp.wake, b"r")  # ranked by an older job's deadline: re-rank now
        limit = time.monotonic_ns() + 5_000_000
        while (shared.ranked(grp.cpu_index) < release
               or shared.status(g)[St.RANKED_BY] != deadline) and time.monotonic_ns() < limit:
            os.write(grp.wake, b"r")
            time.sleep(0)

    def job_end() -> None:
        shared.set_status(g, St.DEADLINE, -1)

    def boost(rank: int) -> None:
        # non-preemptive code / a held shared object (fixed priority): the priority of
        # ``rank`` on this processor (docs/runtime.md, "Shared data and non-preemptive
        # code")
        realtime.set_fifo(prio + spec.rank - rank)

    def restart() -> None:
        os._exit(EXIT_RESTART)

    st = shared.status(g)
    last, running = st[St.LAST_JOB], st[St.DEADLINE] >= 0
    if incarnation:
        now = clock.now()
        start = max(now + 2_000_000, 0)
    else:
        now = start = 0
    ex = Executive(app, [g], clock=clock, plan=shared.plan, log=shared.log, impls=impls,
                   devices=device, node_config=config,
                   options=ExecOptions(opts.duration_ns, end, "process", opts.synthetic,
                                       opts.seed, demote=demote,
                                       mode_guard_ns=MODE_GUARD_NS, start_ns=start,
                                       mode_poll_ns=(MODE_GUARD_NS // 2
                                                     if len(app.modes) > 1 else 0),
                                       analysis_isolation="process",
                                       on_job_start=job_start, on_job_end=job_end,
                                       on_restart=restart,
                                       boost=boost if fifo_ok and not cpu.edf and (
                                           spec.locks or not spec.preemptible
                                           or not all(x.preemptible for x in spec.nodes))
                                       else None),
                   sink=ring.push, notice=notice, mode_writer=write_mode, mode_lock=lock)
    if incarnation:
        # record the releases the restart swallowed, then resume on the grid
        p = ex.procs[0]
        k0 = max(0, -(-(start - spec.offset_ns) // spec.period_ns))
        first = max(0, last + 1)
        blank = (tuple(-1 for _ in spec.nodes), tuple(-1 for _ in p.data_in), 0,
                 tuple(0 for _ in p.ev_in), 0)
        if running and last >= 0 and not killed_after_record:
            t = spec.offset_ns + last * spec.period_ns
            ring.push(JobRecord(g, last, t, t, -1, -1, 0, 0, shared.log.mode_at(t),
                                Flag.ABORTED | Flag.MISSED | Flag.RESTARTED, *blank))
        for k in range(first, k0):
            t = spec.offset_ns + k * spec.period_ns
            if t < opts.duration_ns:
                ring.push(JobRecord(g, k, t, now, -1, -1, 0, 0, shared.log.mode_at(t),
                                    Flag.SKIPPED, *blank))
        p.k = k0
        shared.set_status(g, St.DEADLINE, -1)
    ex_k = ex.procs[0]

    def idle(_now: int) -> None:
        shared.set_status(g, St.LAST_JOB, ex_k.k - 1)
        if shared.stopped():
            ex.stop()

    loop = new_event_loop(opts.wait)
    ex.warm_up()
    # Set-up (a collection of everything inherited from the host can take a while) runs
    # before the real-time class and its backstop, which counts CPU time without blocking.
    realtime.freeze_gc()
    if fifo_ok:
        realtime.set_fifo(realtime.FIFO_BASE if cpu.edf else prio)
        budget = sum(n.worst_ns for n in spec.nodes)
        realtime.rt_backstop(max(4 * budget + 20_000_000, 2 * spec.deadline_ns, 100_000_000))
    shared.set_status(g, St.READY, 1)
    clock.epoch_ns = shared.wait_epoch()
    try:
        with latency_qos(opts.latency_qos and opts.realtime):
            loop.run_until_complete(ex.run(idle))
    finally:
        # Leave the real-time class before tearing down: an exiting group must not
        # preempt the groups that still finish their last jobs.
        realtime.set_other()
        loop.close()
    return 0
