"""The synthesis problem of one application, without Z3: what is free, and how presence
and cost of every process in every mode depend on the choices.

Everything here mirrors :func:`metah_py.synth.determine.determine` followed by
:func:`metah_py.analysis.system.mode_tasksets` (the analysis' own wiring): the search
checks, at every proposal, that the costs and orders it reasoned with are those of the
task sets the analysis builds, and fails loudly when they are not.

Conditions over options are in disjunctive normal form: a tuple of conjunctions, each a
tuple of ``(choice, option)`` literals; ``TRUE = ((),)`` and ``FALSE = ()``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from fractions import Fraction

from metah_py.analysis.system import DEFAULT_MODE
from metah_py.analysis.taskset import Policy
from metah_py.model import Application, Mode, Process, Processor, Scheduling, System, Timing
from metah_py.model.synth import (
    Attr,
    BinOp,
    Constraint,
    Expr,
    Name,
    Parameter,
    PeriodDomain,
    Pow,
    walk,
)
from metah_py.synth.expr import attrs_used, evaluate
from metah_py.validate.synth import constant_values, quantity_dims

__all__ = ["FALSE", "TRUE", "Cond", "Cost", "Problem", "SynthesisError", "cond_and",
           "cond_holds"]

Lit = tuple[str, str]
Cond = tuple[tuple[Lit, ...], ...]
TRUE: Cond = ((),)
FALSE: Cond = ()


def cond_and(a: Cond, b: Cond) -> Cond:
    out = {tuple(sorted(set(x) | set(y))) for x in a for y in b}
    return tuple(sorted(c for c in out if _consistent(c)))


def _consistent(conj: tuple[Lit, ...]) -> bool:
    chosen: dict[str, str] = {}
    return all(chosen.setdefault(c, o) == o for c, o in conj)


def cond_or(a: Cond, b: Cond) -> Cond:
    return tuple(sorted(set(a) | set(b)))


def cond_holds(c: Cond, options: Mapping[str, str]) -> bool:
    return any(all(options.get(ch) == o for ch, o in conj) for conj in c)


class SynthesisError(ValueError):
    """A model or objective that synthesis cannot handle (a usage-level problem)."""


@dataclass(frozen=True, slots=True)
class Cost:
    """Processor time of one job of a process in one mode: ``base`` plus each ``delta``
    whose condition holds (nodes of options, transfers from optional producers)."""

    base: int
    terms: tuple[tuple[Cond, int], ...] = ()

    def value(self, options: Mapping[str, str]) -> int:
        return self.base + sum(d for c, d in self.terms if cond_holds(c, options))

    @property
    def minimum(self) -> int:
        return self.base + sum(d for _, d in self.terms if d < 0)


@dataclass
class Problem:
    """The free choices of one application and the static data the search needs."""

    system: System
    app: Application
    members: list[str]
    procs: dict[str, Process]
    cpu_of: dict[str, str]
    cpus: dict[str, Processor]
    modes: tuple[Mode, ...]
    free_period: dict[str, PeriodDomain]
    free_priority_cpus: set[str]
    option_of: dict[str, Lit]
    node_option: dict[tuple[str, str], Lit]
    presence: dict[tuple[str, str], Cond]
    """(process, mode) -> when the process is active in the mode."""
    cost: dict[tuple[str, str], Cost]
    constants: dict[str, Fraction]
    dims: dict[str, tuple[int, int]]
    parameters: list[Parameter]
    parameter_bounds: dict[str, tuple[Fraction, Fraction, Fraction | None]]
    constraints: list[Constraint]
    response_constraints: list[Constraint]
    """Constraints that use ``P.response`` (judged per mode with the analysed responses)."""
    harmonic_sets: list[tuple[tuple[str, ...], object]]
    immediate: list[tuple[str, str, object]]
    """(producer, consumer, connection) of immediate connections."""
    latency_flows: list[object] = field(default_factory=list)
    """Flows with a requirement (``latency =>`` or ``age =>``): judged by the analysis."""
    inner: list[Constraint] = field(default_factory=list)
    """Constraints with a parameter, or non-linear in periods and responses: judged per
    proposal by the parameter sub-problem (:mod:`metah_py.synth.inner`), not by the main
    (linear) encoding."""

    # --- construction -------------------------------------------------------------------

    @classmethod
    def build(cls, system: System, app_name: str) -> Problem:
        app = next(a for a in system.applications if a.name == app_name)
        procs = system.process_map()
        members = [m for m in app.members if m in procs]
        cpus = system.processor_map()
        cpu_of = {m: app.processor_of(m) or "" for m in members}
        option_of: dict[str, Lit] = {}
        node_option: dict[tuple[str, str], Lit] = {}
        for c in app.choices:
            for o in c.options:
                for p in o.processes:
                    option_of[p] = (c.name, o.name)
                for pn in o.nodes:
                    node_option[pn] = (c.name, o.name)
        free_period = {m: procs[m].period_domain for m in members
                       if procs[m].period_domain is not None}
        free_prio = {cpu_of[m] for m in members if procs[m].priority_free
                     and cpus[cpu_of[m]].scheduling is Scheduling.FIXED_PRIORITY}
        modes = app.modes or (DEFAULT_MODE,)
        prob = cls(system=system, app=app, members=members, procs=procs, cpu_of=cpu_of,
                   cpus=cpus, modes=modes,
                   free_period={k: v for k, v in free_period.items() if v is not None},
                   free_priority_cpus=free_prio, option_of=option_of, node_option=node_option,
                   presence={}, cost={}, constants=constant_values(app),
                   dims=quantity_dims(app), parameters=list(app.parameters),
                   parameter_bounds={}, constraints=[], response_constraints=[],
                   harmonic_sets=[], immediate=[])
        for m in modes:
            for p in members:
                prob.presence[(p, m.name)] = prob._presence(p, m)
                prob.cost[(p, m.name)] = prob._cost(p, m)
        for par in app.parameters:
            lo = evaluate(par.low, prob.constants, _no_attr)
            hi = evaluate(par.high, prob.constants, _no_attr)
            st = evaluate(par.step, prob.constants, _no_attr) if par.step is not None else None
            assert lo is not None and hi is not None
            prob.parameter_bounds[par.name] = (lo, hi, st)
        params = {par.name for par in app.parameters}
        for con in app.constraints:
            uses = {a for _, a in attrs_used(con.left) | attrs_used(con.right)}
            if not (linear(con.left, params) and linear(con.right, params)):
                prob.inner.append(con)
            elif "response" in uses:
                prob.response_constraints.append(con)
            else:
                prob.constraints.append(con)
        for h in app.harmonic:
            names = h.processes if h.processes is not None else tuple(members)
            prob.harmonic_sets.append((tuple(n for n in names if n in procs), h))
        for conn in app.connections:
            if conn.timing is Timing.IMMEDIATE and conn.src_process in procs \
                    and conn.dst_process in procs:
                prob.immediate.append((conn.src_process, conn.dst_process, conn))
        prob.latency_flows = [f for f in app.flows
                             if f.latency_ns is not None or f.age_ns is not None]
        return prob

    def _presence(self, p: str, m: Mode) -> Cond:
        static = m.processes is None or p in m.processes
        if not static:
            return FALSE
        cond = ((self.option_of[p],),) if p in self.option_of else TRUE
        listed = [n for q, n in m.nodes if q == p]
        if listed:
            if any((p, n) not in self.node_option for n in listed):
                survive = TRUE
            else:
                survive = tuple(sorted({(self.node_option[(p, n)],) for n in listed}))
            cond = cond_and(cond, survive)
        return cond

    def _cost(self, p: str, m: Mode) -> Cost:
        proc = self.procs[p]
        cpu = self.cpus[self.cpu_of[p]]
        base = 2 * cpu.context_switch_ns + cpu.dispatch_overhead_ns
        terms: list[tuple[Cond, int]] = []
        if proc.nodes is None:
            assert proc.execution_time is not None
            base += proc.execution_time.worst
        else:
            listed = {n for q, n in m.nodes if q == p}
            for n in proc.nodes:
                if listed and n.name not in listed:
                    continue
                lit = self.node_option.get((p, n.name))
                if lit is None:
                    base += n.time.worst
                else:
                    terms.append((((lit,),), n.time.worst))
        for c in self.app.connections:
            if c.dst_process != p or not c.transfer_ns or c.src_process not in self.procs:
                continue
            src = self.presence.get((c.src_process, m.name)) or self._presence(c.src_process, m)
            if src == TRUE:
                base += c.transfer_ns
            elif src != FALSE:
                terms.append((src, c.transfer_ns))
        return Cost(base, tuple(terms))

    # --- queries ------------------------------------------------------------------------

    def policy(self, cpu: str) -> Policy:
        return self.cpus[cpu].scheduling

    def on_cpu(self, cpu: str, mode: str) -> list[str]:
        """Members that may be active on ``cpu`` in ``mode``, declaration order."""
        return [p for p in self.members
                if self.cpu_of[p] == cpu and self.presence[(p, mode)] != FALSE]

    def cpu_names(self) -> list[str]:
        seen: list[str] = []
        for p in self.members:
            if self.cpu_of[p] not in seen:
                seen.append(self.cpu_of[p])
        return [c.name for c in self.system.processors if c.name in seen]

    def is_present(self, p: str, options: Mapping[str, str]) -> bool:
        return p not in self.option_of or options.get(self.option_of[p][0]) == \
            self.option_of[p][1]

    def explicit_deadline(self, p: str) -> int | None:
        return self.procs[p].deadline_ns

    def period_domain(self, p: str) -> PeriodDomain | None:
        return self.free_period.get(p)

    def fixed_period(self, p: str) -> int | None:
        return self.procs[p].period_ns

    def uses_responses(self) -> set[str]:
        """Processes whose response time the constraints or flows use."""
        out = {p for c in (*self.response_constraints, *self.inner)
               for p, a in attrs_used(c.left) | attrs_used(c.right) if a == "response"}
        timing = {(c.src_process, c.src_port, c.dst_process, c.dst_port): c.timing
                  for c in self.app.connections}
        for f in self.latency_flows:
            steps = f.steps  # type: ignore[attr-defined]
            out.add(steps[-1].dst_process)
            for s in steps:
                if timing.get((s.src_process, s.src_port, s.dst_process, s.dst_port),
                              Timing.DELAYED) is not Timing.DELAYED:
                    out.add(s.src_process)
                    out.add(s.dst_process)
        for c in self.app.connections:  # event queues of immediate/sampled connections
            if c.timing is not Timing.DELAYED:
                out.add(c.src_process)
                out.add(c.dst_process)
        return out

    def needs_responses(self) -> bool:
        """Whether Z3 must carry response times: constraints use them, or flows and event
        queues (judged by the analysis) depend on them."""
        from metah_py.model import PortKind

        if self.response_constraints or self.latency_flows:
            return True
        if any(a == "response" for c in self.inner
               for _, a in attrs_used(c.left) | attrs_used(c.right)):
            return True
        for c in self.app.connections:
            port = self.procs[c.dst_process].port(c.dst_port) \
                if c.dst_process in self.procs else None
            if port is not None and port.kind is PortKind.EVENT_DATA:
                return True
        return False

    @property
    def is_free(self) -> bool:
        return bool(self.free_period or self.free_priority_cpus or self.parameters
                    or self.app.choices)


def _constant(e: Expr, params: set[str]) -> bool:
    return not any(isinstance(x, Attr) or (isinstance(x, Name) and x.name in params)
                   for x in walk(e))


def linear(e: Expr, params: set[str]) -> bool:
    """``e`` uses no parameter and is linear in the process attributes (every product
    has a constant factor, every divisor and power base is constant)."""
    for x in walk(e):
        if isinstance(x, Name) and x.name in params:
            return False
        if isinstance(x, BinOp) and x.op == "*" and not (_constant(x.left, params)
                                                         or _constant(x.right, params)):
            return False
        if isinstance(x, BinOp) and x.op == "/" and not _constant(x.right, params):
            return False
        if isinstance(x, Pow) and x.exponent != 1 and not _constant(x.base, params):
            return False
    return True


def _no_attr(process: str, attr: str) -> Fraction | None:
    raise AssertionError("bounds are constant")
