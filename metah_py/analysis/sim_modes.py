"""Simulation across modes (``metah simulate --modes a,b,c --at T1,T2``): one run per
processor through a sequence of mode-change requests, with the protocol the transient
analysis assumes (:mod:`.transient`, ``docs/analysis.md`` "Mode changes"), cross-checked
against it.

Per processor the simulated tasks are the *versions* of the processes over the
sequence (a process whose cost differs between modes has one version per cost; its old
version finishes, its new one starts like a new process). Each version's releases are
laid out from the protocol: an unchanged process keeps its pattern across a request; an
old one is not released at or after the request; a new one is released from the request
plus the processor's offset (the one the analysis computed; 0 where the transient is not
analysed), periodically. The engine is :func:`~metah_py.analysis.simulate.simulate`
(fixed priority or EDF over the union, priorities of the processor's policy).

A request is **deferred** while the previous change is in progress: request ``k`` takes
effect at ``max(T_k, r)`` where ``r`` is the first instant at which the previous change is
complete on every processor (its new processes released, its old jobs finished) and
every processor has been idle once since. The transient analysis of a change assumes the
old mode's work alone before the request's busy periods; the deferral keeps each
request's busy periods clear of the previous change, so each simulated job is covered by
the analysis of the change around it.

Cross-check: every version's observed worst response is at most the largest analysed
transient response of the changes it takes part in (the transient bound includes both
modes' steady states); no job misses where the analysis says the change is feasible;
each change's observed latency (request to completion) is at most the analysed one.
"""

from __future__ import annotations

from dataclasses import dataclass
from itertools import pairwise

from metah_py.analysis.mode_changes import ChangeStatus, ModeChangeReport, transient_rows
from metah_py.analysis.report import ProcessorReport
from metah_py.analysis.simulate import JobRecord, SimulationResult, simulate
from metah_py.analysis.system import AnalysisConfig, analyse_system, mode_tasksets
from metah_py.analysis.taskset import Task, TaskSet, hyperperiod, priority_order
from metah_py.analysis.transient import Role
from metah_py.model import Application, System

__all__ = ["ChangeRun", "SequenceRun", "VersionRow", "simulate_sequence"]


@dataclass(frozen=True, slots=True)
class ChangeRun:
    """One request of the sequence, as simulated."""

    src: str
    dst: str
    when: str
    requested_ns: int
    effective_ns: int
    """The request after deferral (the previous change in progress)."""
    offsets_ns: tuple[tuple[str, int], ...]
    """Per processor the offset used for the new processes."""
    complete_ns: tuple[tuple[str, int | None], ...]
    """Per processor: when the change completed (``None``: after the run)."""
    analysed_latency_ns: tuple[tuple[str, int | None], ...]
    status: tuple[tuple[str, ChangeStatus], ...]


@dataclass(frozen=True, slots=True)
class VersionRow:
    task: str
    process: str
    modes: tuple[str, ...]
    jobs: int
    observed_ns: int | None
    analysed_ns: int | None
    """The largest analysed transient response over the changes it takes part in
    (``None``: not analysed, or a possible miss)."""
    deadline_ns: int
    misses: int


@dataclass(frozen=True, slots=True)
class SequenceRun:
    app: str
    processor: str
    taskset: TaskSet
    result: SimulationResult
    rows: tuple[VersionRow, ...]
    problems: tuple[str, ...]
    not_compared: tuple[str, ...]
    analysis: ProcessorReport
    """The first mode's analysis of this processor (for renderers that want one)."""

    @property
    def ok(self) -> bool:
        return not self.problems


def _find(changes: tuple[ModeChangeReport, ...], src: str, dst: str) -> ModeChangeReport:
    for c in changes:
        if c.transition.src == src and c.transition.dst == dst:
            return c
    raise ValueError(f"no transition {src} -> {dst}")


def _key(t: Task) -> tuple[str, int, int, int, int, int | None]:
    return (t.name, t.cost_ns, t.period_ns, t.deadline_ns, t.offset_ns, t.priority)


def _idle_after(jobs: list[JobRecord], t0: int) -> int | None:
    """The first instant ``>= t0`` at which every job released before it has completed
    (``None``: not within the run)."""
    spans = sorted(((j.release_ns, j.completion_ns) for j in jobs), key=lambda s: s[0])
    t = t0
    changed = True
    while changed:
        changed = False
        for rel, done in spans:
            if rel < t and (done is None or done > t):
                if done is None:
                    return None
                t = done
                changed = True
    return t


def simulate_sequence(system: System, app: Application, modes: list[str], at: list[int],
                      horizon_ns: int | None = None
                      ) -> tuple[list[SequenceRun], list[ChangeRun]]:
    """Simulate ``modes[0]`` from 0, then a request to ``modes[k+1]`` at ``at[k]``
    (each a declared transition ``modes[k] -> modes[k+1]``)."""
    assert len(at) == len(modes) - 1 and len(modes) >= 2
    report = analyse_system(system, AnalysisConfig(modes=tuple(dict.fromkeys(modes)),
                                                   sensitivity=False, advice=False,
                                                   breakdown=False))
    (app_rep,) = [a for a in report.applications if a.name == app.name]
    changes = [_find(app_rep.mode_changes, a, b) for a, b in pairwise(modes)]
    mode_of = {m.name: m for m in app.modes}
    sets = [{cpu: ts for cpu, (ts, _) in mode_tasksets(system, app, mode_of[m]).items()}
            for m in modes]
    cpus = [p.name for p in system.processors if any(p.name in s for s in sets)]
    first_report = {p.name: p for m in app_rep.modes for p in m.processors
                    if m.name == modes[0]}
    any_report = {p.name: p for m in app_rep.modes for p in m.processors}
    offsets = [{p.processor: (p.offset_ns if p.status is ChangeStatus.FEASIBLE
                              and p.offset_ns is not None else 0)
                for p in c.processors} for c in changes]
    hyper = max(hyperperiod([t for s in sets for ts in s.values() for t in ts.tasks]), 1)
    eff: list[int] = []

    def span() -> int:
        if horizon_ns is not None:
            return horizon_ns
        return max([*at, *eff]) + 2 * hyper

    sims = {cpu: _run(cpu, sets, modes, eff, offsets, span()) for cpu in cpus}
    for k in range(len(at)):
        if k == 0:
            eff.append(at[0])
        else:
            done = _completion(sims, sets, modes, eff, offsets, k - 1)
            ready = span() if done is None else done
            for cpu in cpus:
                if done is None:
                    break
                idle = _idle_after(list(sims[cpu][1].jobs), done + 1)
                ready = max(ready, idle if idle is not None else span())
            eff.append(max(at[k], ready))
        sims = {cpu: _run(cpu, sets, modes, eff, offsets, span()) for cpu in cpus}
    runs: list[SequenceRun] = []
    for cpu in cpus:
        ts, res, _rels, labels = sims[cpu]
        runs.append(_check(app.name, cpu, ts, res, labels, sets, modes, changes,
                           first_report.get(cpu) or any_report[cpu]))
    change_runs = []
    for k, c in enumerate(changes):
        comp = {cpu: _cpu_completion(sims[cpu], sets, modes, eff, offsets, k, cpu)
                for cpu in cpus}
        change_runs.append(ChangeRun(
            c.transition.src, c.transition.dst, c.transition.event, at[k], eff[k],
            tuple((cpu, offsets[k].get(cpu, 0)) for cpu in cpus),
            tuple((cpu, comp[cpu]) for cpu in cpus),
            tuple((p.processor, p.latency_ns) for p in c.processors),
            tuple((p.processor, p.status) for p in c.processors)))
    _check_latency(runs, change_runs)
    return runs, change_runs


def _versions(cpu: str, sets: list[dict[str, TaskSet]], modes: list[str]
              ) -> tuple[list[tuple[str, int, int, int, int, int | None]], list[str],
                         list[list[bool]]]:
    keys: list[tuple[str, int, int, int, int, int | None]] = []
    active: list[list[bool]] = []
    for i, s in enumerate(sets):
        ts = s.get(cpu)
        for t in ts.tasks if ts else ():
            key = _key(t)
            if key not in keys:
                keys.append(key)
                active.append([False] * len(modes))
            active[keys.index(key)][i] = True
    count: dict[str, int] = {}
    for key in keys:
        count[key[0]] = count.get(key[0], 0) + 1
    labels = []
    for key, act in zip(keys, active, strict=True):
        first = modes[act.index(True)]
        labels.append(key[0] if count[key[0]] == 1 else f"{key[0]} [{first}]")
    return keys, labels, active


def _run(cpu: str, sets: list[dict[str, TaskSet]], modes: list[str], eff: list[int],
         offsets: list[dict[str, int]], horizon: int
         ) -> tuple[TaskSet, SimulationResult, list[tuple[int, ...]], list[str]]:
    keys, labels, active = _versions(cpu, sets, modes)
    policy = next(s[cpu].policy for s in sets if cpu in s)
    stop = 2 * horizon
    rels = [tuple(_release_plan(key, act, eff, offsets, cpu, stop))
            for key, act in zip(keys, active, strict=True)]
    tasks = []
    kept: list[int] = []
    for i, (key, r) in enumerate(zip(keys, rels, strict=True)):
        if not r:
            continue
        _name, cost, period, deadline, _offset, prio = key
        tasks.append(Task(labels[i], period, deadline, cost, 0, None, r[0], prio))
        kept.append(i)
    order = priority_order([Task(keys[i][0], keys[i][2], keys[i][3], 1, priority=keys[i][5])
                            for i in kept], policy)
    ts = TaskSet(tuple(tasks), policy, order)
    plan = [rels[i] for i in kept]
    far = 4 * stop + 1

    def gap(i: int, job: int) -> int:
        r = plan[i]
        return r[job + 1] - r[job] if job + 1 < len(r) else far

    res = simulate(ts, horizon, inter_arrival=gap)
    return ts, res, plan, [labels[i] for i in kept]


def _release_plan(key: tuple[str, int, int, int, int, int | None], act: list[bool],
                  eff: list[int], offsets: list[dict[str, int]], cpu: str, stop: int
                  ) -> list[int]:
    """Release instants of one version: eras of the sequence (era ``k`` is mode ``k``,
    from request ``k-1`` to request ``k``) in which it is active; within a run of
    consecutive active eras the pattern continues (unchanged), a run that starts at
    request ``k-1`` starts at its effective instant plus the offset."""
    period, offset = key[2], key[4]
    out: list[int] = []
    n = len(act)
    k = 0
    while k < n:
        if not act[k]:
            k += 1
            continue
        j = k
        while j + 1 < n and act[j + 1]:
            j += 1
        if k == 0:
            start = offset
        elif k - 1 < len(eff):
            start = eff[k - 1] + offsets[k - 1].get(cpu, 0)
        else:
            break  # this era has not started (request not placed yet)
        end = eff[j] if j < len(eff) else stop
        if out and start < out[-1] + period:
            start = out[-1] + period  # keep the minimum inter-arrival
        r = start
        while r < min(end, stop):
            out.append(r)
            r += period
        k = j + 1
    return out


def _cpu_completion(sim: tuple[TaskSet, SimulationResult, list[tuple[int, ...]], list[str]],
                    sets: list[dict[str, TaskSet]], modes: list[str], eff: list[int],
                    offsets: list[dict[str, int]], k: int, cpu: str) -> int | None:
    """When change ``k`` completed on ``cpu``: new versions released and old jobs done."""
    if k >= len(eff):
        return None
    _keys, labels, active = _versions(cpu, sets, modes)
    old = {labels[i] for i, act in enumerate(active) if act[k] and not act[k + 1]}
    done = eff[k] + offsets[k].get(cpu, 0)
    for j in sim[1].jobs:
        if j.task in old and j.release_ns < eff[k]:
            if j.completion_ns is None:
                return None
            done = max(done, j.completion_ns)
    return done


def _completion(sims: dict[str, tuple[TaskSet, SimulationResult, list[tuple[int, ...]],
                                      list[str]]],
                sets: list[dict[str, TaskSet]], modes: list[str], eff: list[int],
                offsets: list[dict[str, int]], k: int) -> int | None:
    out = 0
    for cpu, sim in sims.items():
        c = _cpu_completion(sim, sets, modes, eff, offsets, k, cpu)
        if c is None:
            return None
        out = max(out, c)
    return out


def _check(app: str, cpu: str, ts: TaskSet, res: SimulationResult, labels: list[str],
           sets: list[dict[str, TaskSet]], modes: list[str],
           changes: list[ModeChangeReport], analysis: ProcessorReport) -> SequenceRun:
    keys, all_labels, active = _versions(cpu, sets, modes)
    stats = {s.task: s for s in res.stats}
    rows: list[VersionRow] = []
    problems: list[str] = []
    not_compared: list[str] = []
    for key, label, act in zip(keys, all_labels, active, strict=True):
        if label not in stats:
            continue
        st = stats[label]
        bound: int | None = 0
        covered = True
        for k, c in enumerate(changes):
            if not (act[k] or act[k + 1]):
                continue
            row = next((p for p in c.processors if p.processor == cpu), None)
            if row is None or row.status is not ChangeStatus.FEASIBLE:
                covered = False
                continue
            role = (Role.UNCHANGED if act[k] and act[k + 1] else
                    Role.OLD if act[k] else Role.NEW)
            match = [r for r in transient_rows(row) if r.task.process == key[0]
                     and r.task.role is role]
            if not match or match[0].response_ns is None:
                covered = False
                continue
            bound = max(bound or 0, match[0].response_ns)
        if not covered:
            bound = None
            not_compared.append(label)
        rows.append(VersionRow(label, key[0], tuple(m for m, a in zip(modes, act,
                                                                       strict=True) if a),
                               st.jobs, st.max_response_ns, bound, key[3], st.misses))
        if bound is not None:
            if st.max_response_ns is not None and st.max_response_ns > bound:
                problems.append(f"{label}: observed response {st.max_response_ns} ns above "
                                f"the analysed transient bound {bound} ns")
            if st.misses:
                problems.append(f"{label}: {st.misses} deadline misses where the analysis "
                                f"proves the changes feasible")
    return SequenceRun(app, cpu, ts, res, tuple(rows), tuple(problems),
                       tuple(not_compared), analysis)


def _check_latency(runs: list[SequenceRun], changes: list[ChangeRun]) -> None:
    """Observed latency (effective request to completion) within the analysed one:
    problems are appended to the run of the processor concerned."""
    by_cpu = {r.processor: i for i, r in enumerate(runs)}
    for c in changes:
        status = dict(c.status)
        analysed = dict(c.analysed_latency_ns)
        for cpu, done in c.complete_ns:
            if status.get(cpu) is not ChangeStatus.FEASIBLE or done is None:
                continue
            bound = analysed.get(cpu)
            if bound is not None and done - c.effective_ns > bound:
                i = by_cpu[cpu]
                r = runs[i]
                runs[i] = SequenceRun(r.app, r.processor, r.taskset, r.result, r.rows,
                                      (*r.problems, f"change {c.src} -> {c.dst}: observed "
                                       f"latency {done - c.effective_ns} ns above the "
                                       f"analysed {bound} ns"), r.not_compared, r.analysis)
