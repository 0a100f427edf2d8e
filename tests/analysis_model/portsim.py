"""A brute-force simulator of the port semantics, written independently of
:mod:`metah_py.analysis.dataflow` (it must not import it): the judge of the dataflow
property tests.

Every job's release, start and completion come from the event-driven schedule simulator
(:func:`metah_py.analysis.simulate.simulate`, one run per processor, FP or EDF, with
worst, best or drawn execution times per job), so immediate and sampled connections see
real schedules, start-up transient included. Then the port semantics are played out job
by job (``docs/analysis.md``, "Dataflow semantics"):

* a producer job *publishes* at its deadline ``r + D`` (delayed, LET) or at its completion
  (immediate, sampled); a consumer job *reads* at its dispatch ``a`` (delayed) or when it
  starts (immediate, sampled); a publication at the instant of a read is seen by it;
* a data port holds the latest value; a read takes the latest publication at or before it;
* an event data port keeps one queue per connection; every producer job emits one event;
  a read drains the queue; a full queue drops its oldest or the arriving event
  (``drop_oldest`` / ``drop_newest``); ``error`` is recorded as an error (and the event
  dropped, like ``drop_newest``); no capacity: unbounded;
* a data buffer slot is *live* while a value is written (delayed: from the producer's
  release to its publication; sampled/immediate: while the producer job executes), while
  it is the latest publication (until the next one; immediate writes in place, so only
  until the next producer job starts), and while a reader that read it has not completed.

Per connection it records data ages (read minus the release of the producer job read),
per event its age or its drop, the events that arrive between two reads (the first
window is everything before the first read: the start-up backlog), the most live slots,
and per producer job the first consumer read that reflects it (reads it or a newer
value). Per flow it traces chains job by job: the *reaction* to a stimulus at time ``t``
is caught by the first job of the first process released at or after ``t`` and ends at
the completion of the first job of the last process that reflects it (the supremum over
``t`` in ``(r_{j-1}, r_j]`` is ``f - r_{j-1}``; the minimum, at ``t = r_j``, is ``f - r_j``);
the *data age* of a job of the last process is its completion minus the release of a
job of the first process it descends from (through the value read, or every event drained).

Only reads before ``horizon`` are measured; the schedule is simulated far enough past it
that every measured job is complete.
"""

from __future__ import annotations

import bisect
import random
from dataclasses import dataclass, field
from itertools import pairwise
from math import lcm

from metah_py.analysis.simulate import simulate
from metah_py.analysis.taskset import Policy, Task, TaskSet

__all__ = ["ConnObs", "FlowObs", "Observation", "SimConn", "SimFlow", "SimProc", "Unfinished",
           "run"]


@dataclass(frozen=True)
class SimProc:
    name: str
    cpu: str
    period: int
    deadline: int
    offset: int
    wcet: int
    """Processor time of a job in the worst case, overheads included."""
    bcet: int
    priority: int | None = None


@dataclass(frozen=True)
class SimConn:
    src: str
    dst: str
    timing: str
    """``delayed``, ``immediate`` or ``sampled``."""
    event: bool
    capacity: int | None = None
    policy: str | None = None


@dataclass(frozen=True)
class SimFlow:
    name: str
    conns: tuple[int, ...]
    """Indices into the connection list, in chain order."""


@dataclass
class ConnObs:
    ages: list[int] = field(default_factory=list)
    """Data: one per read of a value; events: one per delivered event."""
    reactions: list[int] = field(default_factory=list)
    """Per producer job: first reflecting read minus its release."""
    max_window: int = 0
    """Most events arriving between two reads (start-up window included)."""
    startup: int | None = None
    """Events waiting at the first read."""
    dropped: int = 0
    errors: int = 0
    max_live: int = 0
    """Data ports: most live buffer slots."""
    max_reads_per_value: int = 0
    """Data ports: most reads that took one value."""
    max_skipped: int = 0
    """Data ports: most values published between two reads that neither took."""
    reads: int = 0


@dataclass
class FlowObs:
    reaction_min: int | None = None
    reaction_sup: int | None = None
    age_min: int | None = None
    age_max: int | None = None
    chains: int = 0


@dataclass
class Observation:
    conns: list[ConnObs]
    flows: list[FlowObs]
    horizon: int
    missed: bool
    """Some job missed its deadline (LET semantics then undefined)."""


class Unfinished(Exception):
    """Some measured job never completed (an overloaded processor)."""


@dataclass
class _Jobs:
    release: list[int]
    start: list[int]
    finish: list[int]


def _schedule(procs: list[SimProc], policies: dict[str, Policy], horizon: int,
              execution: str | int) -> tuple[dict[str, _Jobs], bool]:
    rng = random.Random(execution) if isinstance(execution, int) else None
    out: dict[str, _Jobs] = {}
    missed = False
    for cpu in sorted({p.cpu for p in procs}):
        mine = [p for p in procs if p.cpu == cpu]
        tasks = tuple(Task(p.name, p.period, p.deadline, p.wcet, 0, p.bcet, p.offset,
                           p.priority) for p in mine)
        ts = TaskSet(tasks, policies[cpu])
        drawn: dict[tuple[int, int], int] = {}

        def cost(i: int, k: int, mine: list[SimProc] = mine,
                 drawn: dict[tuple[int, int], int] = drawn) -> int:
            if rng is None:
                return mine[i].wcet if execution == "wcet" else mine[i].bcet
            if (i, k) not in drawn:
                drawn[(i, k)] = rng.choice((mine[i].bcet, mine[i].wcet,
                                            rng.randint(mine[i].bcet, mine[i].wcet)))
            return drawn[(i, k)]

        res = simulate(ts, horizon, drain_ns=64 * horizon, job_cost=cost)
        if not res.complete:
            raise Unfinished(cpu)
        starts: dict[tuple[str, int], int] = {}
        for s in res.slices:
            starts.setdefault((s.task, s.job), s.start_ns)
        for p in mine:
            recs = sorted((r for r in res.jobs if r.task == p.name), key=lambda r: r.job)
            assert [r.job for r in recs] == list(range(len(recs)))
            rel = [r.release_ns for r in recs]
            fin = [r.completion_ns for r in recs]
            assert all(f is not None for f in fin)
            st = [starts.get((p.name, r.job), r.release_ns) for r in recs]
            out[p.name] = _Jobs(rel, st, [f for f in fin if f is not None])
            missed = missed or any(r.missed for r in recs)
    return out, missed


def _pub(c: SimConn, p: SimProc, jobs: _Jobs) -> list[int]:
    if c.timing == "delayed":
        return [r + p.deadline for r in jobs.release]
    return list(jobs.finish)


def _read(c: SimConn, jobs: _Jobs) -> list[int]:
    return list(jobs.release) if c.timing == "delayed" else list(jobs.start)


@dataclass
class _Link:
    """Per consumer read: the producer jobs it takes (data: one or none; events: the
    delivered ones), and per producer job the first read reflecting it."""

    taken: list[list[int]]
    first: list[int | None]


def _data(c: SimConn, p: SimProc, pj: _Jobs, cj: _Jobs, horizon: int,
          obs: ConnObs) -> _Link:
    pubs = _pub(c, p, pj)
    reads = _read(c, cj)
    assert pubs == sorted(pubs) and reads == sorted(reads)
    taken: list[list[int]] = []
    for t in reads:
        if t >= horizon:
            break
        j = bisect.bisect_right(pubs, t) - 1
        taken.append([j] if j >= 0 else [])
        obs.reads += 1
        if j >= 0:
            obs.ages.append(t - pj.release[j])
    first: list[int | None] = []
    for j, v in enumerate(pubs):
        k = bisect.bisect_left(reads, v)
        ok = k < len(taken)
        first.append(k if ok else None)
        if ok:
            obs.reactions.append(reads[k] - pj.release[j])
    obs.max_live = _live_slots(c, p, pj, cj, pubs, reads, taken, horizon)
    got = [v[0] for v in taken if v]
    counts: dict[int, int] = {}
    for j in got:
        counts[j] = counts.get(j, 0) + 1
    last_read = got[-1] if got else -1
    # a value's read count is final only once a later value has been read
    obs.max_reads_per_value = max((n for j, n in counts.items() if j < last_read),
                                  default=0)
    obs.max_skipped = max((b - a - 1 for a, b in pairwise(got)),
                          default=0)
    return _Link(taken, first)


def _live_slots(c: SimConn, p: SimProc, pj: _Jobs, cj: _Jobs, pubs: list[int],
                reads: list[int], taken: list[list[int]], horizon: int) -> int:
    """Most values live at once (module docstring), evaluated at every instant where the
    live set can change."""
    spans: list[tuple[int, int, int]] = []  # (value, from, to), half open
    n = len(pubs)
    for j in range(n):
        begin = pj.release[j] if c.timing == "delayed" else pj.start[j]
        if c.timing == "immediate":
            end = pj.start[j + 1] if j + 1 < n else 10 * horizon
        else:
            end = pubs[j + 1] if j + 1 < n else 10 * horizon
        spans.append((j, begin, max(begin, end)))
    for k, vals in enumerate(taken):
        for j in vals:
            spans.append((j, reads[k], cj.finish[k]))
    per: dict[int, list[tuple[int, int]]] = {}
    for v, b, e in spans:
        if e > b:
            per.setdefault(v, []).append((b, e))
    marks: list[tuple[int, int]] = []
    for ivs in per.values():
        ivs.sort()
        cb, ce = ivs[0]
        for b, e in ivs[1:]:
            if b <= ce:
                ce = max(ce, e)
            else:
                marks += [(cb, 1), (ce, -1)]
                cb, ce = b, e
        marks += [(cb, 1), (ce, -1)]
    marks.sort()  # at one instant, ends (-1) before starts (+1): half-open spans
    best = cur = 0
    for t, d in marks:
        cur += d
        if t < horizon:
            best = max(best, cur)
    return best


def _events(c: SimConn, p: SimProc, pj: _Jobs, cj: _Jobs, horizon: int,
            obs: ConnObs) -> _Link:
    pubs = _pub(c, p, pj)
    reads = _read(c, cj)
    arrivals = sorted(range(len(pubs)), key=lambda j: (pubs[j], j))
    queue: list[int] = []
    taken: list[list[int]] = []
    since = 0
    a = 0
    for k, t in enumerate(reads):
        if t >= horizon:
            break
        while a < len(arrivals) and pubs[arrivals[a]] <= t:
            j = arrivals[a]
            a += 1
            since += 1
            if c.capacity is not None and len(queue) >= c.capacity:
                obs.dropped += 1
                if c.policy == "drop_oldest":
                    queue.pop(0)
                    queue.append(j)
                elif c.policy == "error":
                    obs.errors += 1
                # drop_newest, error (and no policy): the arriving event is lost
            else:
                queue.append(j)
        if k == 0:
            obs.startup = since
        obs.max_window = max(obs.max_window, since)
        since = 0
        obs.reads += 1
        taken.append(queue)
        for j in queue:
            obs.ages.append(t - pj.release[j])
        queue = []
    # first read delivering an event of job >= j
    best_upto: list[int] = []
    m = -1
    for vals in taken:
        m = max([m, *vals])
        best_upto.append(m)
    first: list[int | None] = []
    for j in range(len(pubs)):
        k = bisect.bisect_left(best_upto, j)
        ok = k < len(taken)
        first.append(k if ok else None)
        if ok:
            obs.reactions.append(reads[k] - pj.release[j])
    return _Link(taken, first)


def default_horizon(procs: list[SimProc], hops: int = 1) -> int:
    """Offsets and a deadline, then three hyperperiods plus two per hop of the longest
    chain (so the job chains that start in the measured steady state end before it)."""
    h = lcm(*(p.period for p in procs))
    o = max(p.offset for p in procs)
    d = max(p.deadline for p in procs)
    return o + d + (3 + 2 * hops) * h


def run(procs: list[SimProc], conns: list[SimConn], flows: list[SimFlow],
        policies: dict[str, Policy], horizon: int | None = None,
        execution: str | int = "wcet") -> Observation:
    """Simulate everything up to ``horizon`` (default: :func:`default_horizon`).

    ``execution``: ``"wcet"``, ``"bcet"`` or an integer seed drawing every job's time
    from {best, worst, uniform in between}.
    """
    longest = max((len(f.conns) for f in flows), default=1)
    hz = default_horizon(procs, longest) if horizon is None else horizon
    by = {p.name: p for p in procs}
    jobs, missed = _schedule(procs, policies, hz, execution)
    cobs: list[ConnObs] = []
    links: list[_Link] = []
    for c in conns:
        o = ConnObs()
        f = _events if c.event else _data
        links.append(f(c, by[c.src], jobs[c.src], jobs[c.dst], hz, o))
        cobs.append(o)
    fobs = [_flow(fl, conns, links, jobs) for fl in flows]
    return Observation(cobs, fobs, hz, missed)


def _flow(fl: SimFlow, conns: list[SimConn], links: list[_Link],
          jobs: dict[str, _Jobs]) -> FlowObs:
    out = FlowObs()
    first = conns[fl.conns[0]].src
    last = conns[fl.conns[-1]].dst
    rel1 = jobs[first].release
    # forward: reactions
    for j in range(len(rel1)):
        k: int | None = j
        for ci in fl.conns:
            assert k is not None
            lk = links[ci]
            k = lk.first[k] if k < len(lk.first) else None
            if k is None:
                break
        if k is None:
            continue
        f = jobs[last].finish[k]
        prev = rel1[j - 1] if j > 0 else 0
        sup, low = f - prev, f - rel1[j]
        out.reaction_sup = sup if out.reaction_sup is None else max(out.reaction_sup, sup)
        out.reaction_min = low if out.reaction_min is None else min(out.reaction_min, low)
        out.chains += 1
    # backward: ages (earliest and latest release of a first-process ancestor)
    anc: list[tuple[int, int] | None] = [(r, r) for r in rel1]
    for ci in fl.conns:
        lk = links[ci]
        nxt: list[tuple[int, int] | None] = []
        for vals in lk.taken:
            got = [anc[j] for j in vals if j < len(anc) and anc[j] is not None]
            if not got:
                nxt.append(None)
                continue
            nxt.append((min(g[0] for g in got if g is not None),
                        max(g[1] for g in got if g is not None)))
        anc = nxt
    fin = jobs[last].finish
    for k, a in enumerate(anc):
        if a is None:
            continue
        hi, lo = fin[k] - a[0], fin[k] - a[1]
        out.age_max = hi if out.age_max is None else max(out.age_max, hi)
        out.age_min = lo if out.age_min is None else min(out.age_min, lo)
    return out
