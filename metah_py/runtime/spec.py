"""What the runtime executes: an application as plain, frozen data.

``metah gen runtime`` writes these constructors into the generated package (readable
wiring), and :func:`metah_py.runtime.build.build_application` builds the same objects
from a validated model and its analysis. Everything the runtime needs to match the
proof is here, computed by :mod:`metah_py.analysis` and never recomputed by the runtime:
priority order, buffer slots and queue capacities of every connection, and per mode and
isolation the analysed worst-case response times and verdicts.

Times are integer nanoseconds. Names are the model's identifiers.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from math import gcd

__all__ = [
    "AnalysedMode",
    "AnalysedProcess",
    "ApplicationSpec",
    "ChangeProcess",
    "ChangeProcessor",
    "ConnectionSpec",
    "LockSpec",
    "ModeSpec",
    "NodeSpec",
    "PortSpec",
    "ProcessSpec",
    "ProcessorSpec",
    "TransitionSpec",
]


@dataclass(frozen=True, slots=True)
class ProcessorSpec:
    name: str
    scheduling: str
    """``rate_monotonic`` | ``deadline_monotonic`` | ``fixed_priority`` | ``edf``."""
    context_switch_ns: int = 0
    dispatch_overhead_ns: int = 0
    protocol: str = "none"
    """``priority_ceiling`` | ``immediate_ceiling`` | ``none``: both ceilings run as the
    immediate ceiling protocol at node granularity."""

    @property
    def edf(self) -> bool:
        return self.scheduling == "edf"


@dataclass(frozen=True, slots=True)
class NodeSpec:
    """One node of a process (a process with ``execution_time`` has one node named after
    the process)."""

    name: str
    worst_ns: int
    best_ns: int | None = None
    implementation: str | None = None
    preemptible: bool = True
    """``preemptible => false`` on the node: once started it runs to its end (with
    process isolation: at the top priority of its processor)."""


@dataclass(frozen=True, slots=True)
class LockSpec:
    """A shared data object a process locks (``shared data``): its declared worst-case
    critical section per job and the object's ceiling, the rank of its highest-priority
    user on the processor (immediate ceiling: a node holding it runs at that rank)."""

    name: str
    critical_ns: int
    ceiling_rank: int


@dataclass(frozen=True, slots=True)
class PortSpec:
    name: str
    direction: str
    """``in`` | ``out``."""
    kind: str
    """``data`` | ``event data``."""
    type: str

    @property
    def is_event(self) -> bool:
        return self.kind == "event data"


@dataclass(frozen=True, slots=True)
class ProcessSpec:
    """One process (a rate group): its timing, nodes, ports and fault policies."""

    name: str
    processor: str
    period_ns: int
    deadline_ns: int
    offset_ns: int
    rank: int
    """Position in the processor's priority order (0 = highest) as the analysis orders it:
    rate/deadline monotonic or declared priorities; under EDF the tie-break order."""
    nodes: tuple[NodeSpec, ...]
    ports: tuple[PortSpec, ...] = ()
    has_nodes: bool = True
    """False for a process declared with ``execution_time`` (one node, its own name)."""
    overhead_ns: int = 0
    """Per-job overhead the analysis charges (2 context switches + dispatch + input
    transfer times)."""
    on_overrun: str = "log"
    on_miss: str = "log"
    preemptible: bool = True
    """``preemptible => false`` on the process: a started job is not preempted at node
    boundaries (with process isolation: it runs at the top priority of its processor)."""
    locks: tuple[LockSpec, ...] = ()
    """The shared data objects it locks (``docs/runtime.md``, "Shared data and
    non-preemptive code")."""

    def port(self, name: str) -> PortSpec | None:
        for p in self.ports:
            if p.name == name:
                return p
        return None


@dataclass(frozen=True, slots=True)
class ConnectionSpec:
    src_process: str
    src_port: str
    dst_process: str
    dst_port: str
    timing: str
    """``delayed`` | ``immediate`` | ``sampled``."""
    kind: str
    """``data`` | ``event data``."""
    slots: int
    """Analysed buffer slots (data) that never overwrite a live value (0: the analysis
    found no bound; the runtime then sizes the buffer by its own rule, see
    :mod:`metah_py.runtime.plan`)."""
    queue_capacity: int | None = None
    """Event data: the declared queue size, else the analysed capacity that loses nothing
    (``None``: unbounded by the analysis; the runtime uses its per-window bound)."""
    overflow: str = "drop_oldest"
    overflow_expected: bool = False
    """The analysis says the declared queue is too small (events will be dropped)."""
    min_age_ns: int = 0
    max_age_ns: int | None = None
    age_step_ns: int | None = None
    """Delayed: ages take exactly the values ``min, min + step, ..., max`` (gcd of the
    periods); ``None`` when only the bounds are known."""
    publish_ns: int | None = None
    """Delayed, between processors, when the analysed network delivery (plus clock skew)
    outlasts the producer's deadline: a value is taken from ``release + publish_ns`` on
    (``D_eff``, ``docs/distribution.md``); ``None``: from the producer's deadline."""

    @property
    def label(self) -> str:
        return f"{self.src_process}.{self.src_port} -> {self.dst_process}.{self.dst_port}"

    @property
    def is_event(self) -> bool:
        return self.kind == "event data"


@dataclass(frozen=True, slots=True)
class ModeSpec:
    name: str
    initial: bool
    processes: tuple[str, ...]
    """Active processes."""
    nodes: tuple[tuple[str, str], ...] = ()
    """``(process, node)`` restrictions: a process listed here runs only those nodes."""

    def active_nodes(self, process: ProcessSpec) -> tuple[int, ...]:
        """Indices of the nodes of ``process`` that run in this mode."""
        listed = {n for p, n in self.nodes if p == process.name}
        if not listed:
            return tuple(range(len(process.nodes)))
        return tuple(i for i, n in enumerate(process.nodes) if n.name in listed)


@dataclass(frozen=True, slots=True)
class AnalysedProcess:
    process: str
    response_ns: int | None
    """Analysed worst-case response (``None``: unbounded)."""
    execution_ns: int
    """Declared worst-case execution time of a job in this mode (active nodes)."""
    blocking_ns: int = 0
    schedulable: bool = True


@dataclass(frozen=True, slots=True)
class AnalysedMode:
    """The analysis of one mode for one way of running it."""

    mode: str
    isolation: str
    """``process`` (fully preemptive FP or EDF: one OS process per rate group) or
    ``none`` (one interpreter, preemption between nodes only)."""
    processors: tuple[tuple[str, bool], ...]
    """``(processor, feasible)``."""
    processes: tuple[AnalysedProcess, ...]

    def of(self, process: str) -> AnalysedProcess | None:
        for p in self.processes:
            if p.process == process:
                return p
        return None

    @property
    def feasible(self) -> bool:
        return all(ok for _, ok in self.processors)


@dataclass(frozen=True, slots=True)
class ChangeProcess:
    """One process of an analysed mode change on one processor: its role
    (``unchanged`` | ``old`` | ``new``; a process whose cost differs appears twice, as
    ``old`` and as ``new``) and its analysed worst transient response."""

    process: str
    role: str
    response_ns: int | None


@dataclass(frozen=True, slots=True)
class ChangeProcessor:
    """The analysis of one transition on one processor for one way of running it
    (``docs/analysis.md``, "Mode changes"): verdict, the offset after the request at
    which new processes are first released, the latency, the roles."""

    processor: str
    isolation: str
    verdict: str
    """``feasible`` | ``infeasible`` | ``not_analysed``."""
    offset_ns: int | None
    latency_ns: int | None
    processes: tuple[ChangeProcess, ...] = ()
    reason: str = ""
    settle_ns: int | None = None
    """An upper bound on any busy period of this processor that contains an instant
    after the request (:func:`~metah_py.runtime.build.settle_bound`: the old mode's
    busy period plus the new mode's work in the window; ``None`` when a mode's
    utilization is at least 1). So the processor is idle at least once in ``[done, done
    + settle_ns]`` for any ``done`` after the request: a request made before the
    change's completion plus this is deferred to it (``docs/runtime.md``, "Modes")."""

    def role(self, process: str) -> str | None:
        """``unchanged`` | ``old`` | ``new`` | ``changed`` (old and new) | ``None``."""
        roles = {x.role for x in self.processes if x.process == process}
        if not roles:
            return None
        if roles == {"old", "new"}:
            return "changed"
        return next(iter(roles))


@dataclass(frozen=True, slots=True)
class TransitionSpec:
    """A declared ``mode SRC -> DST when PROCESS.PORT;`` with its analysis per processor
    and isolation, and where the model declares it (for located diagnostics)."""

    src: str
    dst: str
    process: str
    port: str
    line: int = 0
    col: int = 0
    analysis: tuple[ChangeProcessor, ...] = ()

    @property
    def label(self) -> str:
        return f"{self.src} -> {self.dst} when {self.process}.{self.port}"

    def on(self, processor: str, isolation: str) -> ChangeProcessor | None:
        for c in self.analysis:
            if c.processor == processor and c.isolation == isolation:
                return c
        return None

    def verdict(self, isolation: str) -> str:
        """``feasible`` only when every processor's change is feasible."""
        vs = {c.verdict for c in self.analysis if c.isolation == isolation}
        if "infeasible" in vs:
            return "infeasible"
        if "not_analysed" in vs or not vs:
            return "not_analysed"
        return "feasible"

    def latency_ns(self, isolation: str) -> int | None:
        if self.verdict(isolation) != "feasible":
            return None
        return max((c.latency_ns or 0 for c in self.analysis if c.isolation == isolation),
                   default=0)


@dataclass(frozen=True, slots=True)
class ApplicationSpec:
    name: str
    model: str
    """Path of the model it was generated from (for messages only)."""
    processors: tuple[ProcessorSpec, ...]
    processes: tuple[ProcessSpec, ...]
    connections: tuple[ConnectionSpec, ...] = ()
    modes: tuple[ModeSpec, ...] = ()
    analysis: tuple[AnalysedMode, ...] = ()
    transitions: tuple[TransitionSpec, ...] = ()
    """Declared transitions (empty: a model without ``mode a -> b when P.PORT;``)."""
    _index: dict[str, int] = field(default_factory=dict, compare=False, repr=False)

    def __post_init__(self) -> None:
        self._index.update({p.name: i for i, p in enumerate(self.processes)})

    def process(self, name: str) -> ProcessSpec:
        return self.processes[self._index[name]]

    def index(self, name: str) -> int:
        return self._index[name]

    def processor(self, name: str) -> ProcessorSpec:
        for p in self.processors:
            if p.name == name:
                return p
        raise KeyError(name)

    def mode(self, name: str) -> ModeSpec:
        for m in self.modes:
            if m.name == name:
                return m
        raise KeyError(name)

    @property
    def initial_mode(self) -> ModeSpec:
        for m in self.modes:
            if m.initial:
                return m
        return self.modes[0]

    def transition(self, src: str, dst: str) -> int | None:
        """Index of the first declared transition ``src -> dst`` (``None``: none)."""
        for i, t in enumerate(self.transitions):
            if t.src == src and t.dst == dst:
                return i
        return None

    def analysed(self, mode: str, isolation: str) -> AnalysedMode | None:
        for a in self.analysis:
            if a.mode == mode and a.isolation == isolation:
                return a
        return None

    def hyperperiod(self, processes: set[str] | None = None) -> int:
        """Least common multiple of the periods (of ``processes``, default all)."""
        h = 1
        for p in self.processes:
            if processes is None or p.name in processes:
                h = h * p.period_ns // gcd(h, p.period_ns)
        return h
