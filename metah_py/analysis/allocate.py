"""Allocation: place the processes an application leaves unbound onto its processors
(``metah allocate``, ``docs/distribution.md``).

Constraints: every processor schedulable in every mode (the exact analyses of
:mod:`.system`, jitter and overheads included); processes already bound (``on CPU (p);``)
stay where they are (pinned); processes joined by an ``immediate`` connection share a
processor (the language requires it); processes listed together in an ``apart (...)``
clause go to pairwise different processors (redundancy); and the whole allocated model must pass
:func:`.system.analyse_system` -- buses, flow latencies and ages, queues -- so every
answer is re-proved by the full analysis before it is returned.

Search:

* ``heuristic``: first-fit decreasing (objective ``processors``: fewest processors, the
  classic bin-packing heuristic) or worst-fit decreasing (objective ``balance``: lowest
  peak load), processes taken by decreasing utilization, processors in declaration
  order; each tentative placement is checked with the exact test of that processor.
* ``optimal``: depth-first branch and bound over every assignment (pinned processes fixed,
  empty identical processors tried once: symmetry), pruning a branch as soon as one
  processor is unschedulable (adding work never makes a processor schedulable again) or
  cannot beat the incumbent. Exact: it proves the optimum, or that no allocation exists,
  unless its node budget runs out (``gave_up``).

Objectives: ``processors`` minimises the number of processors used (ties: lower peak
utilization); ``balance`` minimises the highest processor utilization (ties: fewer
processors) -- the most slack on the busiest processor. Utilizations are exact fractions.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, replace
from fractions import Fraction

from metah_py.analysis.edf import edf_demand_test
from metah_py.analysis.rta import fp_schedulable
from metah_py.analysis.system import DEFAULT_MODE, AnalysisConfig, analyse_system, mode_tasksets
from metah_py.analysis.taskset import Policy, TaskSet
from metah_py.analysis.verdict import combine, mode_verdict
from metah_py.model import Application, Binding, System, Timing

__all__ = ["AllocationResult", "allocate", "bind"]

DEFAULT_NODES = 200_000
"""Search nodes the optimal mode may visit before giving up (deterministic)."""


@dataclass(frozen=True, slots=True)
class AllocationResult:
    status: str
    """``allocated``, ``infeasible`` (proved: no allocation satisfies the constraints),
    ``not_found`` (the heuristic found none: no proof) or ``gave_up`` (budget reached)."""
    method: str
    objective: str
    placement: tuple[tuple[str, str], ...]
    """(process, processor) for every process that was unbound, in application order."""
    system: System | None
    """The allocated model (bindings added), verified by the full analysis."""
    processors_used: int | None
    peak_utilization: Fraction | None
    nodes: int
    """Search nodes visited (placements tried)."""
    reason: str = ""


def bind(system: System, app: Application, placement: dict[str, str]) -> System:
    """``system`` with ``on CPU (p, ...);`` lines for ``placement`` added to ``app``."""
    by_cpu: dict[str, list[str]] = {}
    for p in app.processes:
        if p in placement:
            by_cpu.setdefault(placement[p], []).append(p)
    extra = tuple(Binding(cpu, tuple(ps)) for cpu in (c.name for c in system.processors)
                  if (ps := by_cpu.get(cpu)))
    new_app = replace(app, bindings=app.bindings + extra)
    return replace(system, applications=tuple(new_app if a is app else a
                                              for a in system.applications))


class _Checker:
    """Exact schedulability of one processor holding a set of processes, every mode;
    memoised."""

    def __init__(self, system: System, app: Application) -> None:
        self.system = system
        self.app = app
        self.modes = app.modes or (DEFAULT_MODE,)
        self.cache: dict[tuple[str, frozenset[str]], bool] = {}

    def ok(self, cpu: str, procs: frozenset[str]) -> bool:
        key = (cpu, procs)
        hit = self.cache.get(key)
        if hit is not None:
            return hit
        probe = replace(self.app, bindings=(Binding(cpu, tuple(sorted(procs))),))
        good = True
        for mode in self.modes:
            sets = mode_tasksets(self.system, probe, mode)
            if cpu in sets and not _feasible(sets[cpu][0]):
                good = False
                break
        self.cache[key] = good
        return good


def _feasible(ts: TaskSet) -> bool:
    if ts.policy is Policy.EDF:
        return edf_demand_test(ts).feasible
    return fp_schedulable(ts)


def _groups(app: Application, free: list[str]) -> list[list[str]]:
    """Processes that must share a processor (joined by immediate connections), as
    groups; every process is in exactly one group."""
    parent = {p: p for p in app.processes}

    def find(x: str) -> str:
        while parent[x] != x:
            parent[x] = parent[parent[x]]
            x = parent[x]
        return x

    for c in app.connections:
        if c.timing is Timing.IMMEDIATE and c.src_process in parent and c.dst_process in parent:
            parent[find(c.src_process)] = find(c.dst_process)
    out: dict[str, list[str]] = {}
    for p in app.processes:
        out.setdefault(find(p), []).append(p)
    return list(out.values())


def allocate(system: System, app_name: str | None = None, *, optimal: bool = False,
             objective: str = "processors", max_nodes: int = DEFAULT_NODES
             ) -> AllocationResult:
    """Place the unbound processes of the application (the first, or ``app_name``)."""
    app = next(a for a in system.applications if app_name is None or a.name == app_name)
    method = "optimal" if optimal else ("first-fit decreasing" if objective == "processors"
                                        else "worst-fit decreasing")
    procs = system.process_map()
    cpus = [c.name for c in system.processors]
    pinned = {p: cpu for p in app.processes if (cpu := app.processor_of(p)) is not None}
    free = [p for p in app.processes if p not in pinned]
    util: dict[str, Fraction] = {}
    for p in app.processes:
        t = procs[p].declared_time()
        period = procs[p].period_ns
        util[p] = Fraction(t.worst if t else 0, period or 1)
    # a group containing a pinned process goes with it; the others are placed whole
    units: list[tuple[list[str], str | None]] = []
    for g in _groups(app, free):
        homes = {pinned[p] for p in g if p in pinned}
        if len(homes) > 1:
            return AllocationResult("infeasible", method, objective, (), None, None, None, 0,
                                    "processes joined by immediate connections are pinned "
                                    "to different processors")
        todo = [p for p in g if p not in pinned]
        if todo:
            units.append((todo, next(iter(homes)) if homes else None))
    units.sort(key=lambda u: (-sum(util[p] for p in u[0]), app.processes.index(u[0][0])))
    mates: dict[str, set[str]] = {p: set() for p in app.processes}
    for ap in app.apart:
        for p in ap.processes:
            if p in mates:
                mates[p] |= {q for q in ap.processes if q != p and q in mates}
    for names, _home in units:
        inside = [(p, q) for p in names for q in names if q in mates[p]]
        if inside:
            return AllocationResult("infeasible", method, objective, (), None, None, None, 0,
                                    f"processes {inside[0][0]} and {inside[0][1]} must be "
                                    "apart but are joined by immediate connections")
    for p, cpu in pinned.items():
        clash = sorted(q for q in mates[p] if pinned.get(q) == cpu)
        if clash:
            return AllocationResult("infeasible", method, objective, (), None, None, None, 0,
                                    f"processes {p} and {clash[0]} must be apart but are "
                                    f"pinned to {cpu}")
    chk = _Checker(system, app)
    base: dict[str, set[str]] = {c: set() for c in cpus}
    for p, cpu in pinned.items():
        base.setdefault(cpu, set()).add(p)
    for cpu, ps in base.items():
        if ps and not chk.ok(cpu, frozenset(ps)):
            return AllocationResult("infeasible", method, objective, (), None, None, None, 0,
                                    f"processor {cpu} is infeasible with its pinned "
                                    f"processes alone")
    search = _Search(system, app, chk, cpus, units, base, util, objective, max_nodes, mates)
    if optimal:
        search.branch(0)
    else:
        search.greedy()
    if search.best is None:
        status = ("gave_up" if search.exhausted else "infeasible") if optimal else "not_found"
        reason = {"gave_up": f"the search stopped after {search.nodes} nodes",
                  "infeasible": "no allocation satisfies every constraint",
                  "not_found": f"{method} found no allocation (try --optimal)"}[status]
        return AllocationResult(status, method, objective, (), None, None, None,
                                search.nodes, reason)
    placement, sys_out = search.best
    loads = _loads(placement, pinned, util, cpus)
    return AllocationResult(
        "allocated", method, objective,
        tuple((p, placement[p]) for p in app.processes if p in placement), sys_out,
        sum(1 for v in loads.values() if v[1]), max((v[0] for v in loads.values()),
                                                   default=Fraction(0)),
        search.nodes)


def _loads(placement: dict[str, str], pinned: dict[str, str], util: dict[str, Fraction],
           cpus: Sequence[str]) -> dict[str, tuple[Fraction, int]]:
    out = {c: (Fraction(0), 0) for c in cpus}
    for p, c in [*pinned.items(), *placement.items()]:
        u, n = out[c]
        out[c] = (u + util[p], n + 1)
    return out


class _Search:
    def __init__(self, system: System, app: Application, chk: _Checker, cpus: list[str],
                 units: list[tuple[list[str], str | None]], base: dict[str, set[str]],
                 util: dict[str, Fraction], objective: str, max_nodes: int,
                 mates: dict[str, set[str]]) -> None:
        self.system, self.app, self.chk, self.cpus = system, app, chk, cpus
        self.mates = mates
        self.units, self.util, self.objective = units, util, objective
        self.max_nodes = max_nodes
        self.on: dict[str, set[str]] = {c: set(ps) for c, ps in base.items()}
        self.load = {c: sum((util[p] for p in ps), Fraction(0)) for c, ps in base.items()}
        self.placement: dict[str, str] = {}
        self.best: tuple[dict[str, str], System] | None = None
        self.best_key: tuple[Fraction | int, Fraction | int] | None = None
        self.nodes = 0
        self.exhausted = False
        procs = system.processor_map()
        self.signature = {c: (procs[c].scheduling, procs[c].context_switch_ns,
                              procs[c].dispatch_overhead_ns) for c in cpus}

    def key(self) -> tuple[Fraction | int, Fraction | int]:
        used = sum(1 for c in self.cpus if self.on[c])
        peak = max(self.load.values(), default=Fraction(0))
        return (used, peak) if self.objective == "processors" else (peak, used)

    def place(self, u: int, cpu: str) -> bool:
        names, _ = self.units[u]
        self.nodes += 1
        if any(self.mates[p] & self.on[cpu] for p in names):
            return False  # a replica of one of them is there already (apart)
        new = frozenset(self.on[cpu] | set(names))
        if not self.chk.ok(cpu, new):
            return False
        self.on[cpu] |= set(names)
        self.load[cpu] += sum(self.util[p] for p in names)
        for p in names:
            self.placement[p] = cpu
        return True

    def unplace(self, u: int, cpu: str) -> None:
        names, _ = self.units[u]
        self.on[cpu] -= set(names)
        self.load[cpu] -= sum(self.util[p] for p in names)
        for p in names:
            del self.placement[p]

    def candidates(self, u: int) -> list[str]:
        home = self.units[u][1]
        if home is not None:
            return [home]
        out: list[str] = []
        seen_empty: set[object] = set()
        for c in self.cpus:
            if not self.on[c]:  # identical empty processors are interchangeable
                sig = self.signature[c]
                if sig in seen_empty:
                    continue
                seen_empty.add(sig)
            out.append(c)
        return out

    def verified(self) -> System | None:
        """The allocated system if the full analysis accepts it."""
        out = bind(self.system, self.app, self.placement)
        report = analyse_system(out, AnalysisConfig(sensitivity=False, advice=False,
                                                    breakdown=False))
        verdict = combine([mode_verdict(a.name, m) for a in report.applications
                           for m in a.modes])
        return out if verdict.ok else None

    def greedy(self) -> None:
        for u in range(len(self.units)):
            order = self.candidates(u)
            if self.objective == "balance":
                order.sort(key=lambda c: (self.load[c], self.cpus.index(c)))
            if not any(self.place(u, c) for c in order):
                return
        out = self.verified()
        if out is not None:
            self.best = (dict(self.placement), out)

    def branch(self, u: int) -> None:
        if self.nodes >= self.max_nodes:
            self.exhausted = True
            return
        if self.best_key is not None and self._bound() >= self.best_key:
            return
        if u == len(self.units):
            out = self.verified()
            if out is not None:
                self.best = (dict(self.placement), out)
                self.best_key = self.key()
            return
        for c in self.candidates(u):
            if self.place(u, c):
                self.branch(u + 1)
                self.unplace(u, c)
            if self.exhausted:
                return

    def _bound(self) -> tuple[Fraction | int, Fraction | int]:
        """A lower bound of the key of every completion of the current partial placement
        (used processors and peak load only grow)."""
        return self.key()
