"""Measured versus predicted: per-process and per-connection statistics of a run, the
findings (every figure that exceeded the model, and by how much), JSON and text.

Quantiles are nearest-rank over integer nanoseconds (p99 of 100 jobs is the 99th
smallest). A figure is *within the analysis* when:

* no job missed its deadline, overran its declared execution time, or was aborted;
* no node's measured execution time exceeded its declared worst case;
* the worst measured response is at most the analysed worst-case response (for the
  isolation that ran: fully preemptive for ``process``, limited-preemptive for ``none``);
* when the model charges a per-job overhead (``context_switch``/``dispatch_overhead``),
  the measured runtime overhead per job is at most that charge;
* every value a consumer read is one the analysis allows (delayed: its age is one of the
  analysed ages), no input was stale or overwritten, and no event queue overflowed
  beyond what the analysis predicts.

Anything else is a finding; ``metah run`` exits 5 when there is one.
"""

from __future__ import annotations

import bisect
import itertools
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

from metah_py.runtime.records import Flag, JobRecord
from metah_py.runtime.spec import ApplicationSpec
from metah_py.runtime.synthetic import tolerance_ns

__all__ = ["ConnectionStats", "Finding", "NodeStats", "ProcessStats", "RunStats",
           "fmt_ns", "quantile", "summarise"]


def quantile(sorted_values: Sequence[int], q: int) -> int | None:
    """Nearest-rank ``q``-th percentile of sorted integers (``None`` if empty)."""
    if not sorted_values:
        return None
    k = max(1, -(-q * len(sorted_values) // 100))
    return sorted_values[k - 1]


def fmt_ns(ns: int | None) -> str:
    """A measured time for people: three significant digits (``41.2 ms``, ``87 us``)."""
    if ns is None:
        return "-"
    sign = "-" if ns < 0 else ""
    v = abs(ns)
    for unit, size in (("s", 10**9), ("ms", 10**6), ("us", 10**3)):
        if v >= size:
            x = v / size
            text = f"{x:.3g}" if x < 1000 else f"{x:.0f}"
            return f"{sign}{text} {unit}"
    return f"{sign}{v} ns"


@dataclass(frozen=True, slots=True)
class NodeStats:
    name: str
    declared_ns: int
    runs: int
    max_ns: int | None
    p99_ns: int | None


@dataclass(frozen=True, slots=True)
class ProcessStats:
    name: str
    processor: str
    period_ns: int
    deadline_ns: int
    priority: int | None
    """Rank + 1 (1 = highest) under fixed priority; ``None`` under EDF."""
    jobs: int
    """Jobs released and run (skipped releases excluded)."""
    completed: int
    misses: int
    overruns: int
    skipped: int
    aborted: int
    restarts: int
    exceptions: int
    stale_jobs: int
    overwritten_jobs: int
    declared_exec_ns: int
    exec_max_ns: int | None
    exec_p99_ns: int | None
    lateness_p50_ns: int | None
    lateness_p99_ns: int | None
    lateness_max_ns: int | None
    response_max_ns: int | None
    response_p99_ns: int | None
    analysed_response_ns: int | None
    analysed_known: bool
    """False when the analysis had no figure for this process and isolation."""
    overhead_max_ns: int | None
    overhead_p99_ns: int | None
    charged_overhead_ns: int
    nodes: tuple[NodeStats, ...]


@dataclass(frozen=True, slots=True)
class ConnectionStats:
    label: str
    timing: str
    kind: str
    reads: int
    """Consumer jobs that read it (data) / events delivered (event data)."""
    min_age_ns: int | None
    max_age_ns: int | None
    analysed_min_age_ns: int
    analysed_max_age_ns: int | None
    violations: int
    """Reads the analysis does not allow (a bug in metah-py if ever non-zero)."""
    stale: int
    dropped: int


@dataclass(frozen=True, slots=True)
class Finding:
    kind: str
    """``miss``, ``overrun``, ``execution``, ``response``, ``overhead``, ``abort``,
    ``exception``, ``stale``, ``overwritten``, ``semantics``, ``overflow``, ``events``,
    ``records``."""
    subject: str
    message: str
    measured_ns: int | None = None
    model_ns: int | None = None


@dataclass(frozen=True, slots=True)
class RunStats:
    processes: tuple[ProcessStats, ...]
    connections: tuple[ConnectionStats, ...]
    findings: tuple[Finding, ...]
    notes: tuple[str, ...] = field(default=())
    """Information that is not a finding (e.g. measured overhead to declare)."""

    @property
    def ok(self) -> bool:
        return not self.findings


def summarise(app: ApplicationSpec, records: Sequence[JobRecord], isolation: str,
              modes_run: Sequence[int], lost_records: int = 0,
              restarts: Sequence[int] | None = None,
              synthetic: frozenset[str] = frozenset(),
              transient: Mapping[int, int] | None = None,
              extra: Sequence[Finding] = ()) -> RunStats:
    """Statistics and findings of one run (see the module docstring). ``synthetic``:
    processes whose nodes were synthetic load (their execution figures are compared with
    :func:`~metah_py.runtime.synthetic.tolerance_ns`). ``transient``: process index ->
    the largest analysed transient response of the mode changes it took part in: its
    analysed figure is at least that (a transient bound covers both modes' steady
    states; the per-change comparison is :mod:`.changes`, whose findings come in
    ``extra``)."""
    by_proc: list[list[JobRecord]] = [[] for _ in app.processes]
    for r in records:
        by_proc[r.process].append(r)
    findings: list[Finding] = []
    notes: list[str] = []
    stats = []
    for i, spec in enumerate(app.processes):
        rs = by_proc[i]
        run = [r for r in rs if not r.flags & Flag.SKIPPED]
        done = [r for r in run if r.end_ns >= 0]
        proc = app.processor(spec.processor)
        analysed: int | None = None
        known = False
        declared = 0
        for m in modes_run:
            a = app.analysed(app.modes[m].name, isolation)
            ap = a.of(spec.name) if a is not None else None
            if ap is None:
                continue
            declared = max(declared, ap.execution_ns)
            if ap.response_ns is None:
                analysed, known = None, True
                break
            analysed = ap.response_ns if analysed is None else max(analysed, ap.response_ns)
            known = True
        if not declared:
            declared = sum(n.worst_ns for n in spec.nodes)
        execs = sorted(r.exec_ns for r in done)
        late = sorted(r.lateness_ns for r in run)
        if transient and i in transient and known and analysed is not None:
            analysed = max(analysed, transient[i])
        resp = sorted(r.end_ns - r.release_ns for r in done)
        ovh = sorted(r.overhead_ns for r in done)
        nodes = []
        for n_i, n in enumerate(spec.nodes):
            times = sorted(r.nodes_ns[n_i] for r in run if r.nodes_ns[n_i] >= 0)
            nodes.append(NodeStats(n.name, n.worst_ns, len(times),
                                   times[-1] if times else None, quantile(times, 99)))
        count = _counter(run)
        ps = ProcessStats(
            name=spec.name, processor=spec.processor, period_ns=spec.period_ns,
            deadline_ns=spec.deadline_ns, priority=None if proc.edf else spec.rank + 1,
            jobs=len(run), completed=len(done), misses=count(Flag.MISSED),
            overruns=count(Flag.OVERRUN), skipped=len(rs) - len(run),
            aborted=count(Flag.ABORTED),
            restarts=(restarts[i] if restarts is not None else count(Flag.RESTARTED)),
            exceptions=count(Flag.EXCEPTION), stale_jobs=count(Flag.STALE),
            overwritten_jobs=count(Flag.OVERWRITTEN), declared_exec_ns=declared,
            exec_max_ns=execs[-1] if execs else None, exec_p99_ns=quantile(execs, 99),
            lateness_p50_ns=quantile(late, 50), lateness_p99_ns=quantile(late, 99),
            lateness_max_ns=late[-1] if late else None,
            response_max_ns=resp[-1] if resp else None, response_p99_ns=quantile(resp, 99),
            analysed_response_ns=analysed, analysed_known=known,
            overhead_max_ns=ovh[-1] if ovh else None, overhead_p99_ns=quantile(ovh, 99),
            charged_overhead_ns=spec.overhead_ns, nodes=tuple(nodes))
        stats.append(ps)
        findings += _process_findings(ps, proc.context_switch_ns + proc.dispatch_overhead_ns
                                      > 0, notes, run, spec.name in synthetic)
    findings += extra
    conns = _connections(app, by_proc, findings)
    if lost_records:
        findings.append(Finding("records", "run", f"{lost_records} job records were lost "
                                "(the host did not drain them in time): statistics are "
                                "incomplete"))
    return RunStats(tuple(stats), tuple(conns), tuple(findings), tuple(notes))


def _counter(rs: list[JobRecord]) -> Any:
    def count(bit: int) -> int:
        return sum(1 for r in rs if r.flags & bit)
    return count


def _process_findings(ps: ProcessStats, charges_overhead: bool, notes: list[str],
                      run: list[JobRecord], synthetic: bool) -> list[Finding]:
    out: list[Finding] = []
    name = ps.name

    def tol(ns: int) -> int:
        return tolerance_ns(ns) if synthetic else 0

    if ps.misses:
        out.append(Finding("miss", name, f"{name} missed {ps.misses} of {ps.jobs} deadlines "
                           f"(worst response {fmt_ns(ps.response_max_ns)}, deadline "
                           f"{fmt_ns(ps.deadline_ns)})", ps.response_max_ns, ps.deadline_ns))
    if ps.overruns:
        out.append(Finding("overrun", name, f"{name} overran its declared execution time "
                           f"{ps.overruns} times (max {fmt_ns(ps.exec_max_ns)} > declared "
                           f"{fmt_ns(ps.declared_exec_ns)})", ps.exec_max_ns,
                           ps.declared_exec_ns))
    for n in ps.nodes:
        if n.max_ns is not None and n.max_ns > n.declared_ns + tol(n.declared_ns):
            label = name if len(ps.nodes) == 1 and n.name == name else f"{name}.{n.name}"
            out.append(Finding("execution", label,
                               f"execution time of {label} {fmt_ns(n.max_ns)} > declared "
                               f"{fmt_ns(n.declared_ns)}: the model is optimistic; calibrate",
                               n.max_ns, n.declared_ns))
    if ps.exceptions:
        out.append(Finding("exception", name, f"{name}: a node raised in {ps.exceptions} "
                           "jobs (first traceback above)"))
    aborted = ps.aborted - ps.exceptions
    if aborted > 0 and ps.restarts:
        out.append(Finding("abort", name, f"{name} was restarted {ps.restarts} times "
                           f"(on_overrun => restart)"))
    if ps.stale_jobs:
        out.append(Finding("stale", name, f"{name}: {ps.stale_jobs} jobs found an input "
                           "that should have been visible not yet published (its producer "
                           "was late); they read the previous value, flagged stale"))
    if ps.overwritten_jobs:
        out.append(Finding("overwritten", name, f"{name}: {ps.overwritten_jobs} jobs started "
                           "so late that an input value had been overwritten"))
    r, a = ps.response_max_ns, ps.analysed_response_ns
    if r is not None and ps.analysed_known and (a is None or r > a) and not ps.misses:
        late = ps.lateness_max_ns or 0
        why = (f"; release lateness up to {fmt_ns(late)} and runtime overhead up to "
               f"{fmt_ns(ps.overhead_max_ns)} per job are not (all) in the model: declare "
               "them (dispatch_overhead) or reduce them (SCHED_FIFO, --spin)")
        out.append(Finding("response", name,
                           f"response time of {name} {fmt_ns(r)} > analysed "
                           f"{'unbounded' if a is None else fmt_ns(a)}"
                           + ("" if a is None else f" by {fmt_ns(r - a)}") + why, r, a))
    o = ps.overhead_max_ns
    if o is not None and o > ps.charged_overhead_ns:
        if charges_overhead:
            out.append(Finding("overhead", name,
                               f"runtime overhead per job of {name} {fmt_ns(o)} > charged "
                               f"{fmt_ns(ps.charged_overhead_ns)}: set dispatch_overhead "
                               "from this measurement", o, ps.charged_overhead_ns))
        else:
            notes.append(f"{name}: the model charges no runtime overhead; measured up to "
                         f"{fmt_ns(o)} per job (p99 {fmt_ns(ps.overhead_p99_ns)}): "
                         "consider dispatch_overhead")
    extra = sum(1 for x in run if x.flags & (Flag.EXTRA_EVENTS | Flag.LOST_EVENTS))
    if extra:
        out.append(Finding("events", name, f"{name}: {extra} jobs emitted more than one "
                           "event per port or lost events (the analysis assumes one per job)"))
    return out


def _connections(app: ApplicationSpec, by_proc: list[list[JobRecord]],
                 findings: list[Finding]) -> list[ConnectionStats]:
    out = []
    data_idx: dict[str, int] = {}
    event_idx: dict[str, int] = {}
    # Mode changes (instants whose jobs run in another mode than the jobs before them). A
    # value read across a mode change may be older than the one-mode bound: its producer
    # (or the producing node) need not run in every mode, and the last value is held.
    by_release = sorted((r.release_ns, r.mode) for rs in by_proc for r in rs)
    changes: list[int] = []
    for (_, m0), (t1, m1) in itertools.pairwise(by_release):
        if m1 != m0 and (not changes or changes[-1] != t1):
            changes.append(t1)

    def across_change(a: int, b: int) -> bool:
        i = bisect.bisect_right(changes, a)
        return i < len(changes) and changes[i] <= b

    releases = {(r.process, r.job): r.release_ns for rs in by_proc for r in rs}
    for c in app.connections:
        ci = app.index(c.dst_process)
        key = c.dst_process
        prod = app.process(c.src_process)
        pi = app.index(c.src_process)
        cons = app.processes[ci]
        if c.is_event:
            k = event_idx.get(key, 0)
            event_idx[key] = k + 1
            delivered = sum(r.events[k] for r in by_proc[ci] if len(r.events) > k)
            dropped = sum(r.dropped for r in by_proc[ci] if len(r.events) > k)
            overflowed = sum(1 for r in by_proc[ci] if r.flags & Flag.DROPPED)
            if overflowed and (not c.overflow_expected or c.overflow == "error"):
                findings.append(Finding(
                    "overflow", c.label, f"event queue {c.label} (capacity "
                    f"{c.queue_capacity}) overflowed in {overflowed} jobs, {dropped} events "
                    f"dropped ({c.overflow})" + ("" if c.overflow_expected
                                                 else ": the analysis predicts no overflow")))
            out.append(ConnectionStats(c.label, c.timing, c.kind, delivered, None, None,
                                       c.min_age_ns, c.max_age_ns, 0, 0, dropped))
            continue
        k = data_idx.get(key, 0)
        data_idx[key] = k + 1
        ages: list[int] = []
        violations = stale = 0
        for r in by_proc[ci]:
            if r.flags & Flag.SKIPPED or len(r.inputs) <= k:
                continue
            if r.stale >> k & 1:
                stale += 1
                continue
            j = r.inputs[k]
            if j < 0:
                continue
            grid = prod.offset_ns + j * prod.period_ns
            released = releases.get((pi, j), grid)
            age = r.release_ns - released
            ages.append(age)
            if c.timing == "sampled":
                continue
            if released != grid or r.release_ns != cons.offset_ns + r.job * cons.period_ns:
                # released off the grid after an asynchronous mode change: the new phase
                # is not the declared offsets the ages were analysed for
                violations += age < 0
                continue
            if c.timing == "immediate":
                bad = age != 0
            else:
                bad = age < c.min_age_ns or (c.max_age_ns is not None and age > c.max_age_ns)
                if not bad and c.age_step_ns:
                    bad = (age - c.min_age_ns) % c.age_step_ns != 0
                if bad and c.max_age_ns is not None and age > c.max_age_ns and changes:
                    bad = not across_change(r.release_ns - age, r.release_ns)
            violations += bad
        if violations:
            findings.append(Finding("semantics", c.label, f"{c.label}: {violations} reads "
                                    "saw a value the analysis does not allow (a bug in "
                                    "metah-py; please report it)"))
        out.append(ConnectionStats(c.label, c.timing, c.kind, len(ages),
                                   min(ages) if ages else None, max(ages) if ages else None,
                                   c.min_age_ns, c.max_age_ns, violations, stale, 0))
    return out
