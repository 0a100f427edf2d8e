"""Flow latency and data age *observed* in a simulated schedule, to compare with the
analysed bounds of :mod:`metah_py.analysis.dataflow` (which must never be exceeded).

The simulator (:mod:`metah_py.analysis.simulate`) schedules jobs only; this module
replays the dataflow on the recorded jobs with the same semantics as the analysis
(``docs/analysis.md``, "Dataflow semantics"):

* a producer job *publishes* at ``arrival + D_p`` over a delayed (LET) connection (or at
  ``arrival + publication_ns`` when the network delivers later than the deadline) and at
  its completion over immediate and sampled connections;
* a consumer job *reads* at its arrival over a delayed connection and when it first
  starts otherwise; a publication at the instant of a read is seen by it;
* a data port holds the latest value; an event data connection queues one event per
  producer job, a read drains the queue, and a declared capacity drops the oldest
  (``drop_oldest``) or the newest events (``drop_newest``, ``error``) beyond it.

Per flow ``P_1 -> ... -> P_n``:

* *reaction* (forward, what ``latency =>`` bounds): for each job ``j`` of ``P_1``, the
  stimulus comes just after the previous dispatch of ``P_1`` (time 0 for the first job);
  hop by hop the first consumer job that takes job ``j``'s value or a newer one; the
  figure is the completion of the ``P_n`` job reached minus the stimulus (the supremum
  the analysis bounds).
* *data age* (backward, what ``age =>`` bounds): for each ``P_n`` job, every lineage back
  to the ``P_1`` jobs whose samples it consumed; completion minus the oldest such
  ``P_1`` arrival.

Only what the simulation fully observed is counted: reads at or after the horizon (where
later, unrecorded jobs could have published) end a chain. All times integer ns.
"""

from __future__ import annotations

from bisect import bisect_left, bisect_right
from collections.abc import Sequence
from dataclasses import dataclass

from metah_py.analysis.dataflow import BufferReport, FlowReport
from metah_py.analysis.simulate import JobRecord, SimulationResult
from metah_py.model import Overflow, PortKind, Timing

__all__ = ["FlowObservation", "JobTimes", "job_times", "observe_flow"]


@dataclass(frozen=True, slots=True)
class JobTimes:
    """One job of one process as simulated."""

    arrival_ns: int
    start_ns: int
    completion_ns: int | None


@dataclass(frozen=True, slots=True)
class FlowObservation:
    """What the simulation saw of one flow, beside the analysed bounds."""

    name: str
    processor: str
    """The processor of the flow's last process (where the analysis reports it)."""
    chains: int
    """Reaction chains observed (``P_1`` jobs whose effect reached a completed ``P_n``
    job inside the horizon)."""
    observed_latency_max_ns: int | None
    """``None``: no chain observed."""
    analysed_latency_ns: int | None
    """The analysed reaction bound (``None``: unbounded)."""
    observed_age_max_ns: int | None
    analysed_age_ns: int | None
    compared: bool
    """The bounds apply to this run (false with sporadic releases: the flow analysis
    assumes periodic dispatches)."""
    note: str = ""
    """Why not compared, when not."""

    @property
    def problems(self) -> tuple[str, ...]:
        """Observed figures above the analysed bounds (only when compared)."""
        from metah_py.lang.times import format_time

        if not self.compared:
            return ()
        out = []
        for what, obs, bound in (("latency", self.observed_latency_max_ns,
                                  self.analysed_latency_ns),
                                 ("data age", self.observed_age_max_ns,
                                  self.analysed_age_ns)):
            if obs is not None and bound is not None and obs > bound:
                out.append(f"flow {self.name}: observed {what} {format_time(obs)} exceeds "
                           f"the analysed bound {format_time(bound)}")
        return tuple(out)


def job_times(result: SimulationResult) -> dict[str, dict[int, JobTimes]]:
    """Per process, per job index: arrival, first start and completion of the measured
    jobs (needs a simulation run with ``record=True``)."""
    starts: dict[tuple[str, int], int] = {}
    for s in result.slices:
        key = (s.task, s.job)
        if key not in starts:
            starts[key] = s.start_ns
    out: dict[str, dict[int, JobTimes]] = {}
    for j in result.jobs:
        out.setdefault(j.task, {})[j.job] = _times(j, starts)
    return out


def _times(j: JobRecord, starts: dict[tuple[str, int], int]) -> JobTimes:
    arrival = j.release_ns if j.arrival_ns is None else j.arrival_ns
    start = starts.get((j.task, j.job))
    if start is None:  # a job that needed no processor time (or never started)
        start = j.release_ns if j.completion_ns is not None else 1 << 62
    return JobTimes(arrival, start, j.completion_ns)


_NEVER = 1 << 62


def _consumed(hop: BufferReport, prod: dict[int, JobTimes], cons: dict[int, JobTimes],
              deadline_ns: int, cutoff: int) -> dict[int, tuple[int, ...]]:
    """Per consumer job reading before ``cutoff``: the producer jobs whose value (data) or
    events (event data) it takes, in job order."""
    delayed = hop.connection.timing is Timing.DELAYED
    lag = hop.publication_ns if hop.publication_ns is not None else deadline_ns
    pubs: list[tuple[int, int]] = []
    for j, t in prod.items():
        if delayed:
            pubs.append((t.arrival_ns + lag, j))
        elif t.completion_ns is not None:
            pubs.append((t.completion_ns, j))
    pubs.sort()
    times = [p for p, _ in pubs]
    reads = sorted((t.arrival_ns if delayed else t.start_ns, k) for k, t in cons.items())
    out: dict[int, tuple[int, ...]] = {}
    event = hop.port_kind is PortKind.EVENT_DATA
    cap = hop.queue_declared
    taken = 0
    for at, k in reads:
        if at >= cutoff:
            break
        upto = bisect_right(times, at)
        if not event:
            out[k] = (pubs[upto - 1][1],) if upto else ()
            continue
        batch = [j for _, j in pubs[taken:upto]]
        taken = max(taken, upto)
        if cap is not None and len(batch) > cap:
            batch = batch[-cap:] if hop.overflow_policy is Overflow.DROP_OLDEST \
                else batch[:cap]
        out[k] = tuple(sorted(batch))
    return out


def observe_flow(report: FlowReport, processor: str, hops: Sequence[BufferReport],
                 deadlines: Sequence[int], jobs: dict[str, dict[int, JobTimes]],
                 cutoff: int, compared: bool = True, note: str = "") -> FlowObservation:
    """Observed reaction and age of the flow of ``report``.

    ``hops[i]`` is the connection report of the flow's step ``i`` (from the analysis),
    ``deadlines[i]`` the relative deadline of its producer, ``jobs`` the simulated jobs of
    every process of the mode (:func:`job_times`), ``cutoff`` the earliest horizon of the
    processors involved."""
    steps = report.flow.steps
    names = [steps[0].src_process] + [s.dst_process for s in steps]
    tables = [jobs.get(n, {}) for n in names]
    taken = [_consumed(h, tables[i], tables[i + 1], deadlines[i], cutoff)
             for i, h in enumerate(hops)]
    # forward maps: first consumer job (in read order = job order) taking j or newer;
    # the newest job taken so far only grows with the consumer job, so bisect on it
    maps: list[tuple[list[int], list[int]]] = []
    for tk in taken:
        ks, newest, best = [], [], -1
        for k in sorted(tk):
            if tk[k]:
                best = max(best, tk[k][-1])
            ks.append(k)
            newest.append(best)
        maps.append((ks, newest))
    lat: int | None = None
    chains = 0
    firsts = tables[0]
    order = sorted(firsts)
    for pos, j in enumerate(order):
        stim = 0 if pos == 0 else firsts[order[pos - 1]].arrival_ns
        at: int | None = j
        for ks, newest in maps:
            assert at is not None
            x = bisect_left(newest, at)
            at = ks[x] if x < len(ks) else None
            if at is None:
                break
        if at is None:
            continue
        done = tables[-1][at].completion_ns
        if done is None:
            continue
        chains += 1
        v = done - stim
        lat = v if lat is None else max(lat, v)
    # backward: every lineage of each last job
    age: int | None = None
    for m, t in tables[-1].items():
        if t.completion_ns is None:
            continue
        frontier: set[int] | None = {m}
        for i in range(len(taken) - 1, -1, -1):
            assert frontier is not None
            nxt_set: set[int] = set()
            for k in frontier:
                if k not in taken[i]:
                    nxt_set = set()
                    frontier = None
                    break
                nxt_set.update(taken[i][k])
            if frontier is None or not nxt_set:
                frontier = None
                break
            frontier = nxt_set
        if not frontier:
            continue
        oldest = min(tables[0][j].arrival_ns for j in frontier)
        v = t.completion_ns - oldest
        age = v if age is None else max(age, v)
    return FlowObservation(report.flow.name, processor, chains, lat, report.latency_ns,
                           age, report.max_age_ns, compared, note)
