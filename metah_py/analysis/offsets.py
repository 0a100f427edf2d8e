"""Exact worst-case responses of periodic processes with offsets, by simulating the offset
pattern (``docs/analysis.md``, "Offsets").

The response-time analysis assumes the synchronous release (every process released at
0): the critical instant of independent tasks, so with offsets it is a safe but
possibly pessimistic bound. With offsets the release times are fixed (periodic
processes: job ``k`` of ``j`` at ``O_j + k T_j``), and under preemptive fixed priority
on one processor with ``U <= 1`` the schedule is periodic with period ``H`` (the
hyperperiod) from ``O_max + H`` on (Leung & Whitehead 1982, "On the complexity of
fixed-priority scheduling of periodic, real-time tasks", Performance Evaluation 2).
Simulating every job released in ``[0, O_max + 2H)`` at its worst-case execution time
therefore observes the worst response of every job of the infinite schedule: the
transient and one whole steady-state period. That is not taken on trust: the
simulation checks that the pending work at ``O_max + 2H`` is the pending work at
``O_max + H`` shifted by ``H`` (the same jobs, as old and with as much left), so the
schedule provably repeats from ``O_max + H`` (the simulator is deterministic and the
releases repeat); otherwise the synchronous bound stands. It is the exact worst case for any
execution times up to the declared ones, because preemptive fixed priority on one
processor is sustainable in execution times (a job completes when the work of its
priority level released before it is done, and that work only shrinks with shorter
executions).

Used when it is exact and affordable: fixed priority (EDF ties between equal absolute
deadlines would make the simulated schedule one of several), no release jitter, no
shared data and no non-preemptive code (their worst case is not one fixed schedule),
``U <= 1`` and at most :data:`MAX_JOBS` jobs in the window. With release jitter, a
pattern too long to simulate or one that did not repeat, the offset-transaction analysis
(:mod:`.transactions`, Tindell 1994; Palencia & González Harbour 1998) gives safe bounds
that are kept when none exceeds the synchronous analysis (else, or under EDF, shared
data, non-preemptive code or ``U > 1``, the synchronous analysis stands: safe).
:class:`OffsetAnalysis` says which was used and why.
"""

from __future__ import annotations

import enum
from dataclasses import dataclass

from metah_py.analysis.simulate import SimulationResult, default_horizon, simulate
from metah_py.analysis.taskset import TaskSet
from metah_py.analysis.transactions import Transaction, transaction_responses, transactions_of

__all__ = [
    "ADVISORY_JOBS",
    "MAX_JOBS",
    "OffsetAnalysis",
    "OffsetJudge",
    "OffsetMethod",
    "offset_responses",
]

MAX_JOBS = 200_000
"""Jobs the exact offset simulation may release (beyond: the synchronous bound)."""


ADVISORY_JOBS = 2_000
"""Jobs per simulation up to which breakdown and sensitivity are searched on the exact
offset verdict (each search runs dozens of simulations); beyond, they stay the
synchronous ones, reported as lower bounds."""


class OffsetMethod(enum.StrEnum):
    """How the responses of a processor treat release offsets (JSON
    ``offset_analysis.method``)."""

    SYNCHRONOUS = "synchronous"
    """No offsets: the synchronous analysis is exact."""
    EXACT_SIMULATION = "exact_simulation"
    """The offset pattern simulated over ``O_max + 2H``: exact worst-case responses."""
    SYNCHRONOUS_BOUND = "synchronous_bound"
    """Offsets ignored (synchronous release assumed): a safe upper bound."""
    OFFSET_TRANSACTIONS = "offset_transactions"
    """Processes of one period grouped into transactions, the offset-based analysis
    (:mod:`.transactions`): safe upper bounds, at most the synchronous ones."""


@dataclass(frozen=True, slots=True)
class OffsetAnalysis:
    """Which treatment of the offsets gave the responses of one processor."""

    method: OffsetMethod
    reason: str | None = None
    """Why the synchronous bound or the offset transactions were used, not the exact
    simulation (``None`` otherwise)."""
    horizon_ns: int | None = None
    """The simulated window ``O_max + 2H`` (exact simulation)."""
    jobs: int | None = None
    """The jobs released in that window (or needed, when too many)."""
    responses: tuple[tuple[str, int, int], ...] = ()
    """Exact simulation: per task ``(name, worst response, arrival of the job attaining
    it)``, declaration order. Offset transactions: ``(name, bound, 0)``."""
    transactions: tuple[Transaction, ...] = ()
    """Offset transactions: the groups (one per period)."""
    initiators: tuple[tuple[str, str], ...] = ()
    """Offset transactions: per task with work, the process of its own transaction whose
    release (after its largest jitter) starts the worst busy period."""

    def response_of(self, name: str) -> int | None:
        for n, r, _ in self.responses:
            if n == name:
                return r
        return None


class OffsetJudge:
    """The exact verdict with offsets, for the searches of breakdown and sensitivity
    (:func:`.jitter_search.jitter_breakdown`, ``judge=``): feasible iff the simulated
    offset pattern meets every deadline. A set it cannot simulate exactly counts as
    infeasible (pessimistic) and clears :attr:`exact`."""

    def __init__(self) -> None:
        self.exact = True

    def __call__(self, ts: TaskSet) -> bool:
        res = offset_responses(ts)
        if res.method is not OffsetMethod.EXACT_SIMULATION:
            self.exact = False
            return False
        deadline = {t.name: t.deadline_ns for t in ts.tasks}
        return all(r <= deadline[n] for n, r, _ in res.responses)


def _pending(res: SimulationResult, at: int) -> list[tuple[str, int, int]]:
    """The jobs released before ``at`` and unfinished at ``at``: ``(task, age, work
    left)``, sorted -- the state of the simulated processor at ``at``."""
    done: dict[tuple[str, int], int] = {}
    for sl in res.slices:
        if sl.start_ns < at:
            key = (sl.task, sl.job)
            done[key] = done.get(key, 0) + min(sl.end_ns, at) - sl.start_ns
    out = []
    for j in res.jobs:
        if j.release_ns < at and (j.completion_ns is None or j.completion_ns > at):
            total = sum(sl.end_ns - sl.start_ns for sl in res.slices
                        if (sl.task, sl.job) == (j.task, j.job))
            out.append((j.task, at - j.release_ns, total - done.get((j.task, j.job), 0)))
    return sorted(out)


def _jobs(ts: TaskSet, horizon: int) -> int:
    return sum(-(-max(0, horizon - t.offset_ns) // t.period_ns) for t in ts.tasks)


def offset_responses(ts: TaskSet, *, max_jobs: int = MAX_JOBS,
                     nonpreemptive: bool = False) -> OffsetAnalysis:
    """The exact responses of ``ts`` with its offsets when they can be had (module
    docstring), else which bound stands and why. ``nonpreemptive``: the processor runs
    non-preemptive code (then the synchronous bound)."""
    if not any(t.offset_ns for t in ts.tasks):
        return OffsetAnalysis(OffsetMethod.SYNCHRONOUS)

    def bound(reason: str, jobs: int | None = None) -> OffsetAnalysis:
        return OffsetAnalysis(OffsetMethod.SYNCHRONOUS_BOUND, reason, None, jobs)

    if not ts.policy.is_fixed_priority:
        return bound("EDF: equal absolute deadlines may be ordered either way")
    if ts.has_blocking or nonpreemptive:
        return bound("shared data or non-preemptive code: no single worst schedule")
    if ts.utilization > 1:
        return bound("utilization above 100%")
    if ts.has_jitter:
        return _transactions(ts, "release jitter: the release times are not fixed", None)
    horizon = default_horizon(ts)
    jobs = _jobs(ts, horizon)
    if jobs > max_jobs:
        return _transactions(ts, f"the offset pattern needs {jobs} jobs (more than "
                             f"{max_jobs})", jobs)
    res = simulate(ts, horizon, record=True)
    if not res.complete:  # never claim what was not seen
        return _transactions(ts, "the simulation did not complete every job", jobs)
    h = ts.hyperperiod_ns
    if _pending(res, horizon - h) != _pending(res, horizon):
        return _transactions(ts, "the offset pattern did not repeat within O_max + 2H",
                             jobs)
    worst: dict[str, tuple[int, int]] = {}
    for j in res.jobs:
        r = j.response_ns
        arrival = j.release_ns if j.arrival_ns is None else j.arrival_ns
        if r is not None and (j.task not in worst or r > worst[j.task][0]):
            worst[j.task] = (r, arrival)
    out = tuple((t.name, *worst.get(t.name, (0, t.offset_ns))) for t in ts.tasks)
    return OffsetAnalysis(OffsetMethod.EXACT_SIMULATION, None, horizon, jobs, out)


def _transactions(ts: TaskSet, why: str, jobs: int | None) -> OffsetAnalysis:
    """The offset-transaction bounds when the exact simulation is not available
    (``why``), kept only if none exceeds the synchronous analysis (it never should:
    every term is at most its synchronous one; if one did, the synchronous bound stands
    and the reason says so)."""
    from metah_py.analysis.rta import response_times

    bounds = transaction_responses(ts)
    sync = response_times(ts)
    for b, s in zip(bounds, sync.responses, strict=True):
        if s.response_ns is not None and (b.response_ns is None
                                          or b.response_ns > s.response_ns):
            return OffsetAnalysis(
                OffsetMethod.SYNCHRONOUS_BOUND,
                f"{why}; the offset transactions were not tighter for {b.task}", None, jobs)
    if any(b.response_ns is None for b in bounds):
        return OffsetAnalysis(OffsetMethod.SYNCHRONOUS_BOUND,
                              f"{why}; the offset transactions did not bound every "
                              f"process", None, jobs)
    return OffsetAnalysis(
        OffsetMethod.OFFSET_TRANSACTIONS, why, None, jobs,
        tuple((b.task, b.response_ns or 0, 0) for b in bounds),
        transactions_of(ts),
        tuple((b.task, b.initiator) for b in bounds if b.initiator is not None))
