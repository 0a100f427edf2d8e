"""The runtime's Python API: run an application with devices and node configuration.

::

    from metah_py.runtime import RunOptions, load_application, run

    app = load_application("models/goto_xy.mh")            # generated + imported
    result = run(app, devices={"robot": robot}, node_config={"steer.avoid": {"gain": 2}},
                 options=RunOptions(duration_ns=5_000_000_000))
    print(result.render_text()); sys.exit(result.exit_status)

``metah run`` is this call plus argument parsing and printing. Stable for the robot
simulator and calibration (``docs/runtime.md``, "Python API").
"""

from __future__ import annotations

import time
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from typing import Any

from metah_py import codes, exit_status
from metah_py.runtime import realtime
from metah_py.runtime.changes import ChangeRun, measure_changes
from metah_py.runtime.clock import (
    WAITS,
    Clock,
    RealClock,
    VirtualClock,
    latency_qos,
    new_event_loop,
)
from metah_py.runtime.executive import ExecOptions, Executive
from metah_py.runtime.loader import ImplementationError, NodeFunction, resolve
from metah_py.runtime.modes import ModeRequestError
from metah_py.runtime.monitor import Finding, RunStats, fmt_ns, summarise
from metah_py.runtime.plan import plan_memory
from metah_py.runtime.records import Flag, JobRecord
from metah_py.runtime.spec import ApplicationSpec
from metah_py.runtime.zenoh_link import (
    JOIN_MARGIN_NS,
    Epoch,
    ZenohLink,
    ZenohOptions,
    local_processes,
)

__all__ = ["DEFAULT_SPIN_NS", "Progress", "RunError", "RunHandle", "RunOptions", "RunResult",
           "current_run", "measure_overhead", "run"]

DEFAULT_SPIN_NS = 0
"""Final busy-wait before each release (see ``bench/bench_runtime.py``)."""
EXIT_FINDINGS = exit_status.RUN_FAILED


class RunError(Exception):
    """A run that cannot start: unknown mode, missing implementation, too few cores...
    ``exit_status`` is what ``metah run`` returns (1 input, 2 usage)."""

    def __init__(self, message: str, code: str, exit_status: int = 1,
                 located: tuple[str, ...] = ()) -> None:
        super().__init__(message)
        self.code = code
        self.exit_status = exit_status
        self.located = located
        """Complete ``path:line:col: error: message [CODE]`` lines, one per problem."""


@dataclass(frozen=True, slots=True)
class Progress:
    now_ns: int
    duration_ns: int
    jobs: int
    misses: int


@dataclass(frozen=True)
class RunOptions:
    duration_ns: int
    """Jobs released in ``[0, duration)`` run; the run then waits for them to complete."""
    mode: str | None = None
    """Initial mode (default: the application's initial mode)."""
    isolation: str | None = None
    """``process`` (one OS process per rate group, fully preemptive) or ``none`` (one
    interpreter, preemption between nodes). Default: ``process`` when the application
    has more than one rate group."""
    synthetic: str | None = None
    """``worst`` or ``random``: every node busy-waits its declared time (no user code)."""
    seed: int = 0
    impl: str | None = None
    """Module giving node functions that the model does not name."""
    processor: str | None = None
    """Run only this processor's processes (one interpreter), the connections with the
    other processors over Zenoh (``docs/distribution.md``)."""
    zenoh: ZenohOptions | None = None
    """Zenoh session of a ``processor`` run (default: peer mode, no endpoint)."""
    epoch_ns: int | None = None
    """``time.monotonic_ns()`` of the run's time 0 (``processor`` runs on one machine
    share it); default: now + ``startup_ns``."""
    ready: Callable[[], int] | None = None
    """``processor`` runs: called once the Zenoh session is up and the peers are alive;
    returns the epoch (a launcher's rendezvous, ``metah run --zenoh``)."""
    clock: str = "real"
    """``real``, or ``virtual``: time advances by the declared execution times,
    instantly and deterministically (one processor; with ``isolation="process"`` the
    jobs are fully preemptive, as the kernel runs rate groups, else preempted between
    nodes only)."""
    unproven_changes: bool = False
    """Run a model whose declared mode transitions are not all proven (verdict other
    than feasible for the way of running chosen); every such change that executes is a
    finding. Default: refused at the start (``MH567``)."""
    spin_ns: int = DEFAULT_SPIN_NS
    wait: str = "sleep"
    """How the dispatcher waits for a release: ``sleep`` (clock_nanosleep), ``select``
    (asyncio, microsecond timeouts) or ``epoll`` (asyncio's default; comparison only)."""
    latency_qos: bool = True
    """Hold ``/dev/cpu_dma_latency`` at 0 during the run where permitted."""
    realtime: bool = True
    """Ask for SCHED_FIFO, CPU affinity and the RLIMIT_RTTIME backstop."""
    share_cores: bool = False
    message_bytes: int = 1 << 16
    """Largest pickled value or event a port carries."""
    startup_ns: int = 30_000_000
    """Time between the call and the run's epoch (set-up, forks)."""
    progress: Callable[[Progress], None] | None = None
    progress_interval_ns: int = 1_000_000_000
    until: Callable[[], bool] | None = None
    """Polled between jobs (host side): stop releasing jobs once it returns True."""
    on_start: Callable[[RunHandle], None] | None = None
    """Called with the run's handle just before its epoch (e.g. to give devices the
    clock)."""
    trace: bool = False


@dataclass(frozen=True)
class RunResult:
    app: ApplicationSpec
    isolation: str
    clock: str
    mode: str
    duration_ns: int
    synthetic: str | None
    records: tuple[JobRecord, ...]
    stats: RunStats
    warnings: tuple[str, ...]
    notices: tuple[str, ...]
    """Node exceptions and other events worth showing (first few)."""
    mode_changes: tuple[tuple[int, str], ...]
    cores: tuple[tuple[str, int], ...]
    """``(processor, core)``."""
    scheduling: str
    """``SCHED_FIFO`` or ``SCHED_OTHER`` (the OS policy the groups ran under)."""
    wall_ns: int = 0
    slices: tuple[tuple[int, int, int, int, int], ...] = ()
    """With ``trace``: ``(process, job, node, start, end)`` per node run (isolation none)."""
    extra: dict[str, Any] = field(default_factory=dict)
    """Further JSON members (e.g. the robot simulator's results)."""
    changes: tuple[ChangeRun, ...] = ()
    """Every executed mode change, measured against its analysis (:mod:`.changes`)."""

    @property
    def exit_status(self) -> int:
        """0 when every figure is within the analysis, 5 otherwise."""
        return 0 if self.stats.ok else EXIT_FINDINGS

    def to_json(self) -> dict[str, Any]:
        from metah_py.runtime.report import result_json

        return result_json(self)

    def render_text(self) -> str:
        from metah_py.runtime.report import render_text

        return render_text(self)

    def chrome_trace(self) -> dict[str, Any]:
        from metah_py.runtime.trace import chrome_trace

        return chrome_trace(self)


class RunHandle:
    """The running run, for the host: request a mode, stop, read the clock."""

    def __init__(self, clock: Clock, request: Callable[[str], int],
                 stop: Callable[[], None]) -> None:
        self.clock = clock
        self._request = request
        self._stop = stop

    def now_ns(self) -> int:
        return self.clock.now()

    def request_mode(self, name: str) -> int:
        """Ask for mode ``name`` from the last scheduled mode (request instant: now, plus
        the guard with process isolation); returns the instant it takes effect, ``-1``
        if nothing was scheduled (already there, or refused: no declared transition)."""
        return self._request(name)

    def stop(self) -> None:
        self._stop()


_runs: list[RunHandle] = []


def current_run() -> RunHandle | None:
    """The run in progress in this process (host side), if any."""
    return _runs[-1] if _runs else None


def _check(app: ApplicationSpec, opts: RunOptions) -> tuple[str, int]:
    if opts.duration_ns <= 0:
        raise RunError("the duration must be positive", codes.USAGE.code, 2)
    isolation = opts.isolation or ("process" if len(app.processes) > 1
                                   and opts.clock != "virtual" else "none")
    if isolation not in ("process", "none"):
        raise RunError(f"unknown isolation {isolation!r}", codes.USAGE.code, 2)
    if opts.wait not in WAITS:
        raise RunError(f"unknown wait {opts.wait!r} ({', '.join(WAITS)})", codes.USAGE.code, 2)
    if opts.clock not in ("real", "virtual"):
        raise RunError(f"unknown clock {opts.clock!r}", codes.USAGE.code, 2)
    if opts.clock == "virtual" and isolation == "process":
        if len(app.processors) > 1:
            raise RunError("the virtual clock runs one processor; "
                           f"{app.name} has {len(app.processors)}", codes.USAGE.code, 2)
        if any(p.locks for p in app.processes):
            raise RunError("the virtual clock does not run shared data locking with "
                           "--isolation process (use --isolation none)",
                           codes.USAGE.code, 2)
    if opts.processor is not None:
        if opts.processor not in [p.name for p in app.processors]:
            raise RunError(f"no processor {opts.processor} in {app.name} (processors: "
                           f"{', '.join(p.name for p in app.processors)})",
                           codes.USAGE.code, 2)
        if opts.clock == "virtual":
            raise RunError("--processor runs on the real clock", codes.USAGE.code, 2)
        isolation = "none"
    elif isolation == "none" and len(app.processors) > 1:
        raise RunError(f"--isolation none runs one processor; {app.name} has "
                       f"{len(app.processors)} (use --isolation process)",
                       codes.ISOLATION_NONE_PROCESSORS.code, 2)
    if isolation == "process":
        for cpu in app.processors:
            members = [p for p in app.processes if p.processor == cpu.name]
            if cpu.edf and any(p.locks or not p.preemptible
                               or not all(x.preemptible for x in p.nodes) for p in members):
                raise RunError(f"processor {cpu.name} (edf) has shared data or "
                               f"non-preemptive code, which process isolation cannot run "
                               f"under EDF (use --isolation none)",
                               codes.RUN_EDF_PROTOCOLS.code, 2)
    # a synthetic run without a host hook cannot change modes (no node code asks, and
    # synthetic outputs never fire an event): nothing unproven can execute
    _proven(app, isolation, opts.unproven_changes or (
        opts.synthetic is not None and opts.on_start is None and opts.until is None
        and opts.progress is None))
    names = [m.name for m in app.modes]
    mode = opts.mode or app.initial_mode.name
    if mode not in names:
        raise RunError(f"no mode {mode} in {app.name} (modes: {', '.join(names)})",
                       codes.UNKNOWN_MODE.code, 2)
    return isolation, names.index(mode)


def _proven(app: ApplicationSpec, isolation: str, allowed: bool) -> None:
    """Refuse (``MH567``) a run whose declared transitions are not all proven for
    ``isolation`` (the run would execute a change nothing guarantees), unless
    ``allowed``: then each executed one is a finding (:mod:`.changes`)."""
    if allowed:
        return
    lines = []
    for t in app.transitions:
        verdict = t.verdict(isolation)
        if verdict == "feasible":
            continue
        why = next((c.reason for c in t.analysis
                    if c.isolation == isolation and c.verdict != "feasible"), "")
        other = "process" if isolation == "none" else "none"
        hint = (f"it is proven for --isolation {other}; "
                if t.verdict(other) == "feasible" else "")
        lines.append(f"{app.model}:{t.line}:{t.col}: error: mode transition {t.label} is "
                     f"{verdict.replace('_', ' ')} for --isolation {isolation}"
                     + (f" ({why})" if why else "")
                     + f"; {hint}run it anyway with --unproven-changes "
                     f"[{codes.RUN_UNPROVEN_CHANGE.code}]")
    if lines:
        raise RunError(f"{len(lines)} declared mode transition"
                       f"{'s are' if len(lines) != 1 else ' is'} not proven for "
                       f"--isolation {isolation}", codes.RUN_UNPROVEN_CHANGE.code, 2,
                       tuple(lines))


def hard_end(app: ApplicationSpec, duration: int, isolation: str) -> int:
    """When a run stops waiting for its last jobs: the longest analysed response (or
    twice the longest deadline when unbounded) after the last release."""
    drain = 0
    for p in app.processes:
        worst = p.deadline_ns
        for a in app.analysis:
            ap = a.of(p.name) if a.isolation == isolation else None
            if ap is not None:
                worst = max(worst, 2 * p.deadline_ns if ap.response_ns is None
                            else ap.response_ns)
        drain = max(drain, worst)
    return duration + drain + 10_000_000


def run(app: ApplicationSpec | str, devices: Mapping[str, object] | None = None,
        node_config: Mapping[str, Mapping[str, object]] | None = None,
        options: RunOptions | None = None, *, app_name: str | None = None) -> RunResult:
    """Run ``app`` (a spec, or the path of a ``.mh`` model) and measure it.

    ``devices``: name -> object, reached by nodes through ``ctx.device(name)``; with
    process isolation they stay in this (the host) process and calls are forwarded.
    ``node_config``: ``"process.node"`` (or ``"process"``) -> mapping, given to the node
    as ``ctx.config``. Raises :class:`RunError` when the run cannot start.
    """
    if isinstance(app, str):
        from metah_py.runtime.generated import load_application

        app = load_application(app, app_name)
    opts = options or RunOptions(duration_ns=1_000_000_000)
    isolation, mode = _check(app, opts)
    try:
        impls = resolve(app, opts.impl, opts.synthetic is not None)
    except ImplementationError as exc:
        raise RunError(str(exc), exc.code, 1) from None
    devs = dict(devices or {})
    config = {k: dict(v) for k, v in (node_config or {}).items()}
    if isolation == "process" and opts.clock != "virtual":
        from metah_py.runtime.isolation import run_isolated

        return run_isolated(app, impls, devs, config, opts, mode)
    return _run_inline(app, impls, devs, config, opts, mode, isolation)


def _run_inline(app: ApplicationSpec, impls: Mapping[tuple[str, str], NodeFunction | None],
                devices: dict[str, object], config: dict[str, dict[str, object]],
                opts: RunOptions, mode: int, isolation: str = "none") -> RunResult:
    """``--isolation none``: one executive, one event loop, this thread; also the virtual
    clock's ``--isolation process`` (fully preemptive, :attr:`ExecOptions.preempt`)."""
    warnings: list[str] = []
    notices: list[str] = []
    records: list[JobRecord] = []
    plan = plan_memory(app, isolation, opts.message_bytes)
    mem = memoryview(bytearray(plan.size))
    log = plan.bind(mem)
    plan.clear(log, mode)
    virtual = opts.clock == "virtual"
    saved = realtime.Scheduling()
    scheduling = "SCHED_OTHER"
    cores: list[int] = []
    if not virtual and opts.realtime:
        got = realtime.cores_for(1, opts.share_cores)
        if isinstance(got, str):
            raise RunError(got, codes.TOO_FEW_CORES.code, 2)
        cores = got[0]
        if not realtime.pin({cores[0]}):
            warnings.append("CPU affinity not permitted: the run may use several cores")
        if realtime.set_fifo(realtime.FIFO_BASE + 1):
            scheduling = "SCHED_FIFO"
        else:
            warnings.append("SCHED_FIFO not permitted: the executive runs as SCHED_OTHER "
                            "and other programs can delay its releases")
    was_frozen = realtime.frozen()
    if not virtual:
        realtime.freeze_gc()
    t0 = time.monotonic_ns()
    epoch = opts.epoch_ns if opts.epoch_ns is not None else t0 + opts.startup_ns
    procs = (local_processes(app, opts.processor) if opts.processor is not None
             else range(len(app.processes)))
    link = None
    start_ns = 0
    if opts.processor is not None:
        zo = opts.zenoh or ZenohOptions()
        link = ZenohLink(app, opts.processor, plan, zo)
        wait = zo.wait_peers_ns if opts.ready is not None or opts.epoch_ns is None \
            else max(0, min(zo.wait_peers_ns, epoch - time.monotonic_ns()))
        missing = link.wait_for_peers(wait)
        if missing:
            warnings.append(f"processors not alive at the start: {', '.join(missing)} "
                            f"(their values will be stale)")
        if opts.ready is not None:
            epoch = opts.ready()
        elif opts.epoch_ns is None:
            leader = app.processors[0].name == opts.processor
            try:
                agreed = link.agree_epoch(leader, zo.wait_peers_ns)
            except TimeoutError as exc:
                link.close()
                raise RunError(f"{exc} ({app.processors[0].name}) within "
                               f"{fmt_ns(zo.wait_peers_ns)}: start it, or give --epoch",
                               codes.USAGE.code, 2) from None
            epoch = agreed.monotonic_ns
            notices.append(_epoch_note(agreed, zo.clock_skew_ns))
            if (agreed.offset_ns is not None and agreed.uncertainty_ns is not None
                    and abs(agreed.offset_ns) - agreed.uncertainty_ns > zo.clock_skew_ns):
                warnings.append(f"clock offset to {agreed.source} is at least "
                                f"{fmt_ns(abs(agreed.offset_ns) - agreed.uncertainty_ns)}, "
                                f"more than the model's clock_skew "
                                f"{fmt_ns(zo.clock_skew_ns)}: the analysed ages do not hold")
        if opts.ready is not None or opts.epoch_ns is not None:
            link.announce_epoch(epoch)
        link.epoch_ns = epoch
        late = time.monotonic_ns() + JOIN_MARGIN_NS - epoch
        if late > 0:  # the run is in progress (a restart): join at the next releases
            start_ns = late
            notices.append(f"joined the run in progress at {fmt_ns(late)} (the jobs "
                           "released before are not run here)")
    clock: Clock = VirtualClock() if virtual else RealClock(epoch, opts.spin_ns, opts.wait)
    end = hard_end(app, opts.duration_ns, isolation)
    slices: list[tuple[int, int, int, int, int]] | None = [] if opts.trace else None
    ex = Executive(app, procs, clock=clock, plan=plan, log=log,
                   impls=impls, devices=devices, node_config=config,
                   options=ExecOptions(opts.duration_ns, end, isolation, opts.synthetic,
                                       opts.seed, slices=slices, start_ns=start_ns,
                                       preempt=virtual and isolation == "process",
                                       analysis_isolation=isolation),
                   sink=records.append,
                   notice=lambda m: notices.append(m) if len(notices) < 20 else None)
    ex.remote = link
    handle = RunHandle(clock, lambda name: ex.request_mode(name), ex.stop)
    ex.warm_up()
    last = [0]

    def idle(now: int) -> None:
        if opts.until is not None and opts.until():
            ex.stop()
        if opts.progress is not None and now - last[0] >= opts.progress_interval_ns:
            last[0] = now
            opts.progress(Progress(now, opts.duration_ns, len(records),
                                   sum(1 for r in records if r.flags & Flag.MISSED)))

    _runs.append(handle)
    loop = new_event_loop(opts.wait)
    qos = latency_qos(opts.latency_qos and not virtual and opts.realtime)
    try:
        if opts.on_start is not None:
            opts.on_start(handle)
        with qos:
            loop.run_until_complete(ex.run(idle))
    except ModeRequestError as exc:
        raise RunError(str(exc), codes.UNKNOWN_MODE.code, 2) from None
    finally:
        loop.close()
        _runs.pop()
        if link is not None:
            link.close()
        saved.restore()
        if not virtual:
            realtime.unfreeze_gc(was_frozen)
    wall = time.monotonic_ns() - t0
    changes = tuple((t, app.modes[m].name) for t, m in log.entries()[1:])
    modes_run = sorted({mode} | {m for _, m in log.entries()[1:]})
    measured = measure_changes(app, records, log.raw(), isolation)
    stats = summarise(app, records, isolation, modes_run,
                      synthetic=frozenset(p.spec.name for p in ex.procs if p.synthetic),
                      transient=measured.transient,
                      extra=[Finding(*f) for f in measured.findings])
    if link is not None:
        stats = _local(stats, {p.spec.name for p in ex.procs})
        for name, at in link.stats.departed:
            if at < opts.duration_ns:
                warnings.append(f"processor {name} disappeared during the run (its values "
                                f"went stale, flagged)")
        for name, at in link.stats.rejoined:
            if at < opts.duration_ns:
                notices.append(f"processor {name} rejoined at {fmt_ns(max(0, at))} (its "
                               "values flow again)")
        lat = sorted(link.stats.latencies_ns)
        note = (f"zenoh ({opts.processor}): {link.stats.sent} values sent, "
                f"{link.stats.received} received")
        if lat:
            note += (f"; from publication to use p50 {fmt_ns(lat[len(lat) // 2])}, max "
                     f"{fmt_ns(lat[-1])}")
        notices.append(note)
    return RunResult(app, isolation, opts.clock, app.modes[mode].name, opts.duration_ns,
                     opts.synthetic, tuple(records), stats, tuple(warnings), tuple(notices),
                     changes, tuple((p.name, c) for p, c in zip(
                         [x for x in app.processors if opts.processor in (None, x.name)],
                         cores, strict=False)),
                     scheduling if not virtual else "virtual", wall, tuple(slices or ()),
                     changes=measured.changes)


def _epoch_note(e: Epoch, skew_ns: int) -> str:
    """The agreed epoch, and the measured clock offset against the model's epsilon."""
    head = f"epoch {e.wall_ns} ns (CLOCK_REALTIME)"
    if e.offset_ns is None or e.uncertainty_ns is None:
        return f"{head} proposed here (leader processor)"
    return (f"{head} from {e.source}; clock offset to it {fmt_ns(e.offset_ns)} +- "
            f"{fmt_ns(e.uncertainty_ns)} (model clock_skew {fmt_ns(skew_ns)})")


def _local(stats: RunStats, names: set[str]) -> RunStats:
    """The statistics of the processes this runtime ran (and the connections into them)."""
    from dataclasses import replace

    local_conns = tuple(c for c in stats.connections
                        if c.label.split(" -> ")[1].split(".")[0] in names)
    return replace(stats, processes=tuple(p for p in stats.processes if p.name in names),
                   connections=local_conns)


def describe_load() -> str:
    """The machine's load when the run ended (for reports of measurements)."""
    try:
        with open("/proc/loadavg", encoding="ascii") as f:
            parts = f.read().split()
        return f"load average {parts[0]} {parts[1]} {parts[2]}"
    except OSError:
        return "load average unknown"


_PROBE = """type T;
processor cpu is end cpu;
process fast is o : out data T; attributes period => 2 ms; execution_time => 50 us; end fast;
process mid is i : in data T; o : out data T; e : out event data T;
attributes period => 10 ms; execution_time => 200 us; end mid;
process slow is i : in data T; j : in data T; e : in event data T;
attributes period => 40 ms; execution_time => 500 us; end slow;
application probe is processes fast, mid, slow;
  connections fast.o -> mid.i; fast.o -> slow.i; mid.o -> slow.j; mid.e -> slow.e;
  on cpu; end probe;
"""


def measure_overhead(duration_ns: int = 1_000_000_000, isolation: str = "process") -> int:
    """A measured per-job charge for a model's ``dispatch_overhead`` on this machine (ns):
    the runtime's largest CPU work per job outside the nodes (inputs resolved by stamp,
    outputs published, records) plus the p99 release lateness of the top-priority group
    (its maximum is dominated by rare spikes of a shared machine), from a synthetic run of
    a small three-rate model (``duration_ns``), rounded up to 10 us. ``metah calibrate``
    puts it in the timing profile. Takes about ``duration_ns`` plus a second."""
    from metah_py.diagnostics import Diagnostics
    from metah_py.lang import load_text
    from metah_py.runtime.build import build_application
    from metah_py.validate import validate

    diags = Diagnostics()
    system = load_text(_PROBE, "<overhead probe>", diags)
    assert system is not None and not diags.has_errors
    assert not [d for d in validate(system) if d.severity.value == "error"]
    app = build_application(system)
    res = run(app, options=RunOptions(duration_ns=duration_ns, isolation=isolation,
                                      synthetic="worst"))
    done = [r for r in res.records if r.end_ns >= 0]
    from metah_py.runtime.monitor import quantile

    ovh = max((r.overhead_ns for r in done), default=0)
    top = app.index("fast")
    late = quantile(sorted(r.lateness_ns for r in done if r.process == top), 99) or 0
    return -(-(ovh + late) // 10_000) * 10_000
