"""Model classes (see the package docstring)."""

from __future__ import annotations

from dataclasses import dataclass, field
from enum import StrEnum

from metah_py.diagnostics import NO_SPAN, Span
from metah_py.model.policy import LockProtocol, Policy
from metah_py.model.synth import Choice, Constant, Constraint, Harmonic, Parameter, PeriodDomain


class BusPolicy(StrEnum):
    """Arbitration of a bus (``docs/distribution.md``): ``fixed_priority`` non-preemptive
    frames (CAN-like), ``fifo`` one first-in first-out queue (Ethernet-like)."""

    FIXED_PRIORITY = "fixed_priority"
    FIFO = "fifo"


class PortDirection(StrEnum):
    IN = "in"
    OUT = "out"


class PortKind(StrEnum):
    DATA = "data"
    EVENT_DATA = "event data"


class Overflow(StrEnum):
    DROP_OLDEST = "drop_oldest"
    DROP_NEWEST = "drop_newest"
    ERROR = "error"


class OverrunPolicy(StrEnum):
    """What the runtime does when a job runs past its declared execution time
    (``docs/runtime.md``): ``log`` records it and lets the job finish (with process
    isolation, at background priority), ``skip_next`` also skips the next release,
    ``restart`` aborts the job and restarts the process with fresh node state."""

    LOG = "log"
    SKIP_NEXT = "skip_next"
    RESTART = "restart"


class MissPolicy(StrEnum):
    """What the runtime does when a job misses its deadline: ``log`` records it,
    ``skip_next`` also skips the next release (to catch up)."""

    LOG = "log"
    SKIP_NEXT = "skip_next"


class Timing(StrEnum):
    """Connection timing semantics (ENGINEERING.md §5).

    ``delayed``: LET / MetaH single-sample delay, the default; ``immediate``: the consumer
    runs after the producer in the same frame; ``sampled``: whatever value is there when
    the consumer reads (non-deterministic).
    """

    DELAYED = "delayed"
    IMMEDIATE = "immediate"
    SAMPLED = "sampled"


@dataclass(frozen=True, slots=True)
class ExecTime:
    """An execution time: ``worst`` always, ``best`` when a range ``best .. worst`` is given."""

    worst: int
    best: int | None = None

    @property
    def best_or_worst(self) -> int:
        return self.worst if self.best is None else self.best


@dataclass(frozen=True, slots=True)
class TypeDef:
    name: str
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Processor:
    name: str
    scheduling: Policy = Policy.RATE_MONOTONIC
    context_switch_ns: int = 0
    dispatch_overhead_ns: int = 0
    span: Span = field(default=NO_SPAN, compare=False)
    protocol: LockProtocol = LockProtocol.NONE
    """How shared data is locked on this processor (``protocol => ...;``; default
    ``none``, which validation rejects for data shared between its processes)."""
    # Where each attribute was written (as for Process.attr_spans).
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True, slots=True)
class Bus:
    """A network between processors: ``bandwidth`` in bit/s, ``latency`` added to every
    frame (propagation, protocol stack), ``frame_overhead`` bits per frame, arbitration
    ``policy``."""

    name: str
    bandwidth_bps: int | None = None
    latency_ns: int = 0
    policy: BusPolicy = BusPolicy.FIXED_PRIORITY
    frame_overhead_bits: int = 0
    span: Span = field(default=NO_SPAN, compare=False)
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True, slots=True)
class Port:
    name: str
    direction: PortDirection
    kind: PortKind
    type: str
    queue_size: int | None = None
    overflow: Overflow | None = None
    span: Span = field(default=NO_SPAN, compare=False)
    type_span: Span = field(default=NO_SPAN, compare=False)
    message_size: int | None = None
    """Bytes one message of this (out) port occupies on a bus (``message_size => N;``)."""
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True, slots=True)
class Node:
    """A node (MissionLab CNL node) inside a process, with its own execution time."""

    name: str
    time: ExecTime
    implementation: str | None = None
    """``"package.module:function"`` that implements the node (``None``: not given)."""
    span: Span = field(default=NO_SPAN, compare=False)
    implementation_span: Span = field(default=NO_SPAN, compare=False)
    preemptible: bool = True
    """``preemptible => false`` in the node's properties: the node runs to its end once
    started (a non-preemptive region)."""


@dataclass(frozen=True, slots=True)
class Process:
    name: str
    ports: tuple[Port, ...] = ()
    period_ns: int | None = None
    deadline_ns: int | None = None  # as declared; see effective_deadline_ns
    offset_ns: int = 0
    jitter_ns: int = 0
    """Release jitter (``jitter => T;``): a job arriving on the period grid may be released
    up to this much later; deadline and response are measured from the arrival."""
    execution_time: ExecTime | None = None
    nodes: tuple[Node, ...] | None = None
    priority: int | None = None
    criticality: int | None = None
    implementation: str | None = None
    """``"package.module:function"`` of a process with ``execution_time`` (no nodes)."""
    on_overrun: OverrunPolicy | None = None
    """Runtime policy for overruns (``None``: not declared; the runtime's default is log)."""
    on_miss: MissPolicy | None = None
    """Runtime policy for deadline misses (``None``: not declared; default log)."""
    span: Span = field(default=NO_SPAN, compare=False)
    # Where each attribute was written: attribute name -> span of ``name => value;``.
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)
    period_domain: PeriodDomain | None = None
    """A free period (``one of (...)`` or a range): ``period_ns`` is then ``None`` and
    ``metah synthesize`` chooses it."""
    priority_free: bool = False
    """``priority => free;``: ``metah synthesize`` chooses the priority."""
    preemptible: bool = True
    """``preemptible => false;``: a job runs to its end once started (one non-preemptive
    region)."""
    released_by: str | None = None
    """``released_by => PORT;``: an event-triggered process, one job released by each
    message arriving on that in port (``docs/distribution.md``, "Event-triggered
    chains"); its release jitter is computed by the holistic analysis."""

    @property
    def is_free(self) -> bool:
        """The period or the priority is left to ``metah synthesize``."""
        return self.period_domain is not None or self.priority_free

    @property
    def effective_deadline_ns(self) -> int | None:
        return self.deadline_ns if self.deadline_ns is not None else self.period_ns

    def port(self, name: str) -> Port | None:
        for p in self.ports:
            if p.name == name:
                return p
        return None

    def node(self, name: str) -> Node | None:
        for n in self.nodes or ():
            if n.name == name:
                return n
        return None

    def declared_time(self, active_nodes: frozenset[str] | None = None) -> ExecTime | None:
        """Worst (and best) execution time: ``execution_time``, or the sum over its nodes.

        ``active_nodes`` restricts the sum to the nodes active in a mode (``None``: all).
        """
        if self.nodes is None:
            return self.execution_time
        nodes = [n for n in self.nodes if active_nodes is None or n.name in active_nodes]
        return ExecTime(
            worst=sum(n.time.worst for n in nodes),
            best=sum(n.time.best_or_worst for n in nodes)
            if any(n.time.best is not None for n in nodes)
            else None,
        )


@dataclass(frozen=True, slots=True)
class Connection:
    src_process: str
    src_port: str
    dst_process: str
    dst_port: str
    timing: Timing = Timing.DELAYED
    queue_size: int | None = None
    overflow: Overflow | None = None
    transfer_ns: int = 0
    span: Span = field(default=NO_SPAN, compare=False)
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)
    bus: str | None = None
    """The bus a connection between processors travels on (``bus => NAME;``)."""
    priority: int | None = None
    """Frame priority on a fixed-priority bus (larger = higher; default: by the
    producer's period, shorter first)."""

    @property
    def label(self) -> str:
        return f"{self.src_process}.{self.src_port} -> {self.dst_process}.{self.dst_port}"


@dataclass(frozen=True, slots=True)
class Binding:
    """``on CPU;`` (all processes not bound otherwise) or ``on CPU (p, q);``."""

    processor: str
    processes: tuple[str, ...] | None = None  # None: every process not bound explicitly
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Apart:
    """``apart (p, q, ...);``: these processes run on pairwise different processors
    (redundancy: replicas must not share a point of failure)."""

    processes: tuple[str, ...]
    span: Span = field(default=NO_SPAN, compare=False)
    ref_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True, slots=True)
class Mode:
    """A named operating mode: the processes active in it (``None``: all) and, optionally,
    the nodes active in it (``(process, node)`` pairs; a process with none listed runs all
    of its nodes)."""

    name: str
    initial: bool = False
    processes: tuple[str, ...] | None = None
    nodes: tuple[tuple[str, str], ...] = ()
    span: Span = field(default=NO_SPAN, compare=False)
    # Where each reference was written: key "process" or "process.node".
    ref_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)


@dataclass(frozen=True, slots=True)
class ModeTransition:
    """``mode SRC -> DST when PROCESS.PORT;``: a change from mode ``src`` to mode ``dst``,
    requested when ``process`` signals on ``port`` (an out port of the process, or the
    name of one of its nodes: the node's output) while ``src`` is the current mode. The
    change follows the protocol of ``docs/analysis.md`` ("Mode changes")."""

    src: str
    dst: str
    process: str
    port: str
    span: Span = field(default=NO_SPAN, compare=False)
    # Where each reference was written: keys "src", "dst", "event".
    ref_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)

    @property
    def event(self) -> str:
        return f"{self.process}.{self.port}"

    @property
    def label(self) -> str:
        return f"{self.src} -> {self.dst} when {self.event}"


@dataclass(frozen=True, slots=True)
class FlowStep:
    src_process: str
    src_port: str
    dst_process: str
    dst_port: str
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class Flow:
    """A named end-to-end chain of connections with optional requirements: ``latency``
    bounds the reaction time (stimulus at the first process to the last one's response),
    ``age`` the data age of the last process's outputs (``docs/analysis.md``)."""

    name: str
    steps: tuple[FlowStep, ...]
    latency_ns: int | None = None
    span: Span = field(default=NO_SPAN, compare=False)
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)
    age_ns: int | None = None


@dataclass(frozen=True, slots=True)
class Application:
    name: str
    processes: tuple[str, ...] = ()
    connections: tuple[Connection, ...] = ()
    bindings: tuple[Binding, ...] = ()
    modes: tuple[Mode, ...] = ()
    flows: tuple[Flow, ...] = ()
    span: Span = field(default=NO_SPAN, compare=False)
    process_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)
    # Synthesis (docs/synthesis.md): all empty in a fully determined model.
    harmonic: tuple[Harmonic, ...] = ()
    constants: tuple[Constant, ...] = ()
    parameters: tuple[Parameter, ...] = ()
    constraints: tuple[Constraint, ...] = ()
    choices: tuple[Choice, ...] = ()
    apart: tuple[Apart, ...] = ()
    """Redundancy constraints (``apart (p, q);``), honoured by ``metah allocate``."""
    clock_skew_ns: int = 0
    """Bound on the difference between any two processors' clocks (``clock_skew => T;``):
    the clocks are assumed synchronised to within it (docs/distribution.md)."""
    attr_spans: dict[str, Span] = field(default_factory=dict, compare=False, hash=False)
    transitions: tuple[ModeTransition, ...] = ()
    """Mode transitions (``mode a -> b when P.PORT;`` inside ``modes``)."""

    @property
    def members(self) -> tuple[str, ...]:
        """Every process that may belong to the application: ``processes``, then the
        processes of the choices' options in declaration order."""
        extra = tuple(p for c in self.choices for o in c.options for p in o.processes)
        return self.processes + extra

    def processor_of(self, process: str) -> str | None:
        """The processor a process is bound to: an explicit ``on CPU (p)`` wins over a
        blanket ``on CPU;``."""
        blanket: str | None = None
        for b in self.bindings:
            if b.processes is None:
                blanket = blanket or b.processor
            elif process in b.processes:
                return b.processor
        return blanket

    def mode(self, name: str) -> Mode | None:
        for m in self.modes:
            if m.name == name:
                return m
        return None

    @property
    def initial_mode(self) -> Mode | None:
        for m in self.modes:
            if m.initial:
                return m
        return self.modes[0] if self.modes else None


@dataclass(frozen=True, slots=True)
class SharedAccess:
    """One process's access to a shared data object: the worst-case length of its
    critical section (per job)."""

    process: str
    critical_ns: int
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class SharedData:
    """``shared data NAME is access => (p => 2 ms, q => 500 us); end NAME;``: a data
    object (MetaH's monitor) that the listed processes lock, each for at most its
    critical section per job (``docs/language.md``)."""

    name: str
    accesses: tuple[SharedAccess, ...] = ()
    span: Span = field(default=NO_SPAN, compare=False)


@dataclass(frozen=True, slots=True)
class System:
    """Everything one root ``.mh`` file (with its imports) declares."""

    types: tuple[TypeDef, ...] = ()
    processors: tuple[Processor, ...] = ()
    processes: tuple[Process, ...] = ()
    applications: tuple[Application, ...] = ()
    imports: tuple[str, ...] = ()
    buses: tuple[Bus, ...] = ()
    shared: tuple[SharedData, ...] = ()
    """Shared data objects (``shared data NAME is ... end NAME;``)."""
    path: str = field(default="<model>", compare=False)
    import_spans: tuple[Span, ...] = field(default=(), compare=False)

    def process(self, name: str) -> Process | None:
        for p in self.processes:
            if p.name == name:
                return p
        return None

    def processor(self, name: str) -> Processor | None:
        for p in self.processors:
            if p.name == name:
                return p
        return None

    def process_map(self) -> dict[str, Process]:
        """Name -> process (first declaration wins; duplicates are a validation error)."""
        out: dict[str, Process] = {}
        for p in self.processes:
            out.setdefault(p.name, p)
        return out

    def bus_map(self) -> dict[str, Bus]:
        out: dict[str, Bus] = {}
        for b in self.buses:
            out.setdefault(b.name, b)
        return out

    def processor_map(self) -> dict[str, Processor]:
        out: dict[str, Processor] = {}
        for p in self.processors:
            out.setdefault(p.name, p)
        return out
