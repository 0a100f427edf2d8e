"""What is free in a model, and the fully determined model of an assignment.

:func:`determine` is the one place that turns choices into a model: the search's oracle
analyses exactly what ``metah synthesize -o`` writes and what ``metah analyze`` then
reads back.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from fractions import Fraction

from metah_py.diagnostics import NO_SPAN, Span
from metah_py.lang.printer_synth import expr as expr_text
from metah_py.lang.printer_synth import period_domain as domain_text
from metah_py.lang.quantities import dim_unit, format_quantity, parse_unit, unit_of
from metah_py.model import Application, Mode, Node, Process, Scheduling, System, Timing
from metah_py.model.synth import DIMENSIONLESS, BinOp, Constant, Dim, Expr, Num, Parameter
from metah_py.synth.expr import attrs_used
from metah_py.validate.synth import quantity_dims

__all__ = ["Assignment", "FreeItem", "determine", "free_items", "quantity_expr", "worst_case"]


@dataclass(frozen=True, slots=True)
class FreeItem:
    """One free choice of an application."""

    kind: str
    """``period``, ``priority``, ``parameter`` or ``choice``."""
    name: str
    """``steer.period``, ``steer.priority``, ``speed``, ``perception``."""
    domain: str
    """What it may be: ``one of (50 ms, 100 ms)``, ``0 m/s .. 2 m/s``, ``a | b``."""
    span: Span = NO_SPAN


def free_items(system: System, app: Application) -> list[FreeItem]:
    """Every free choice of ``app``, in declaration order."""
    procs = system.process_map()
    out: list[FreeItem] = []
    for name in app.members:
        p = procs.get(name)
        if p is None:
            continue
        if p.period_domain is not None:
            out.append(FreeItem("period", f"{name}.period", domain_text(p.period_domain),
                                p.period_domain.span))
        if p.priority_free:
            out.append(FreeItem("priority", f"{name}.priority", "free",
                                p.attr_spans.get("priority", p.span)))
    for par in app.parameters:
        step = f" step {expr_text(par.step)}" if par.step is not None else ""
        out.append(FreeItem("parameter", par.name,
                            f"{expr_text(par.low)} .. {expr_text(par.high)}{step}", par.span))
    for c in app.choices:
        out.append(FreeItem("choice", c.name, " | ".join(o.name for o in c.options), c.span))
    return out


@dataclass(frozen=True, slots=True)
class Assignment:
    """Values for the free choices of one application (missing keys: not free)."""

    periods: Mapping[str, int] = field(default_factory=dict)
    """Process -> period (ns)."""
    priorities: Mapping[str, int] = field(default_factory=dict)
    """Process -> priority (larger = higher), for processors with free priorities."""
    parameters: Mapping[str, Fraction] = field(default_factory=dict)
    """Parameter -> value in SI units."""
    options: Mapping[str, str] = field(default_factory=dict)
    """Choice -> chosen option."""


def quantity_expr(value: Fraction, dim: Dim, unit: str) -> Expr:
    """``value`` (SI units, dimension ``dim``) written in ``unit`` (``""``: SI base
    units): a decimal when it is one (``1.25 m/s``), else ``num unit / den``."""
    if not unit and dim != DIMENSIONLESS:
        unit = dim_unit(dim)
    text = format_quantity(value, unit)
    if text is not None:
        return Num(value, dim, text)
    size = parse_unit(unit)[0] if unit else Fraction(1)
    amount = value / size
    top = Num(amount.numerator * size, dim, f"{amount.numerator} {unit}".strip())
    return BinOp("/", top, Num(Fraction(amount.denominator), DIMENSIONLESS,
                                str(amount.denominator)))


def determine(system: System, app_name: str, a: Assignment) -> System:
    """The model with ``a`` applied to application ``app_name``: free periods and
    priorities set, parameters turned into constants, each choice replaced by its chosen
    option (the processes of the other options leave the application with their
    connections, mode entries and flows; their nodes leave their processes)."""
    app = next(x for x in system.applications if x.name == app_name)
    chosen = {c.name: a.options.get(c.name, c.options[0].name) for c in app.choices}
    dropped_procs: set[str] = set()
    kept_procs: list[str] = []
    dropped_nodes: set[tuple[str, str]] = set()
    for c in app.choices:
        for o in c.options:
            if o.name == chosen[c.name]:
                kept_procs.extend(o.processes)
            else:
                dropped_procs.update(o.processes)
                dropped_nodes.update(o.nodes)
    processes = []
    for p in system.processes:
        processes.append(_process(p, a, dropped_nodes))
    members = tuple(app.processes) + tuple(kept_procs)
    connections = tuple(c for c in app.connections
                        if c.src_process not in dropped_procs
                        and c.dst_process not in dropped_procs)
    flows = tuple(f for f in app.flows
                  if not any(s.src_process in dropped_procs or s.dst_process in dropped_procs
                             for s in f.steps))
    modes = tuple(_mode(m, members, dropped_procs, dropped_nodes) for m in app.modes)
    constants = list(app.constants)
    dims = quantity_dims(app) if app.parameters else {}
    for par in app.parameters:
        if par.name in a.parameters:
            constants.append(Constant(par.name, quantity_expr(
                a.parameters[par.name], dims[par.name], parameter_unit(par)), par.span))
    params = tuple(par for par in app.parameters if par.name not in a.parameters)
    constraints = tuple(c for c in app.constraints
                        if not {p for p, _ in attrs_used(c.left) | attrs_used(c.right)}
                        & dropped_procs)
    harmonic = tuple(replace(h, processes=tuple(x for x in h.processes
                                                if x not in dropped_procs))
                     if h.processes is not None else h for h in app.harmonic)
    bindings = tuple(
        replace(b, processes=tuple(x for x in b.processes if x not in dropped_procs))
        if b.processes is not None else b
        for b in app.bindings
        if b.processes is None or any(x not in dropped_procs for x in b.processes))
    new_app = replace(
        app,
        processes=members,
        bindings=bindings,
        connections=connections,
        flows=flows,
        modes=modes,
        choices=(),
        constants=tuple(constants),
        parameters=params,
        constraints=constraints,
        harmonic=harmonic,
        process_spans={**app.process_spans},
    )
    apps = tuple(new_app if x.name == app_name else x for x in system.applications)
    return replace(system, processes=tuple(processes), applications=apps)


def _process(p: Process, a: Assignment, dropped_nodes: set[tuple[str, str]]) -> Process:
    changes: dict[str, object] = {}
    if p.name in a.periods:
        changes["period_ns"] = a.periods[p.name]
        changes["period_domain"] = None
    if p.name in a.priorities:
        changes["priority"] = a.priorities[p.name]
        changes["priority_free"] = False
    if p.nodes is not None and any((p.name, n.name) in dropped_nodes for n in p.nodes):
        nodes: tuple[Node, ...] = tuple(n for n in p.nodes
                                        if (p.name, n.name) not in dropped_nodes)
        changes["nodes"] = nodes
    return replace(p, **changes) if changes else p  # type: ignore[arg-type]


def _mode(m: Mode, members: tuple[str, ...], dropped_procs: set[str],
          dropped_nodes: set[tuple[str, str]]) -> Mode:
    nodes = tuple(pn for pn in m.nodes if pn not in dropped_nodes and pn[0] not in dropped_procs)
    # A process whose listed nodes all left with an unchosen option runs none of them:
    # it leaves the mode (listing no node would mean "all of its nodes").
    emptied = {p for p, _ in m.nodes} - {p for p, _ in nodes}
    if m.processes is not None:
        procs: tuple[str, ...] | None = tuple(x for x in m.processes
                                              if x not in dropped_procs and x not in emptied)
    elif emptied:
        procs = tuple(x for x in members if x not in emptied)
    else:
        procs = None
    if procs == m.processes and nodes == m.nodes:
        return m
    return replace(m, processes=procs, nodes=nodes)


def parameter_unit(par: Parameter) -> str:
    """The unit a parameter's bounds are written in (``m/s``), or ``""``."""
    return unit_of(par.low.text) if isinstance(par.low, Num) else ""


def worst_case(system: System) -> tuple[System | None, list[str]]:
    """The model with every free period at its shortest, when that is the worst case of
    every verdict (then "feasible there" means "feasible for every choice"); otherwise
    ``None`` and why no single worst case exists.

    Shorter periods are the worst case when the analysis is sustainable in the period
    (Baruah & Burns 2006) and the priority order cannot change for the worse: EDF, fixed
    priorities, and rate/deadline monotonic with implicit deadlines (an optimal order,
    Liu & Layland 1973). Flow latencies, constraints on periods or responses, free
    priorities, parameters and choices have no single worst case.
    """
    reasons: list[str] = []
    procs = system.process_map()
    cpus = system.processor_map()
    periods: dict[str, int] = {}
    for app in system.applications:
        free = {n for n in app.members if n in procs and procs[n].period_domain is not None}
        for item in free_items(system, app):
            if item.kind != "period":
                reasons.append(f"{item.kind} {item.name} is free")
        for n in sorted(free):
            dom = procs[n].period_domain
            assert dom is not None
            periods[n] = dom.minimum
            cpu = cpus.get(app.processor_of(n) or "")
            sched = getattr(cpu, "scheduling", None)
            if sched in (Scheduling.RATE_MONOTONIC, Scheduling.DEADLINE_MONOTONIC):
                explicit = [m for m in app.members if m in procs
                            and app.processor_of(m) == app.processor_of(n)
                            and procs[m].deadline_ns is not None]
                if explicit:
                    reasons.append(f"{sched.value} processor '{app.processor_of(n)}' has "
                                   f"explicit deadlines ({', '.join(explicit)}): the priority "
                                   f"order may change with the free periods")
        for f in app.flows:
            if f.latency_ns is not None and any(s.src_process in free or s.dst_process in free
                                                for s in f.steps):
                reasons.append(f"flow '{f.name}' has a latency requirement and longer "
                               f"periods make it longer")
        for c in app.constraints:
            used = attrs_used(c.left) | attrs_used(c.right)
            if any(a == "response" or p in free for p, a in used):
                reasons.append(f"constraint '{c.name}' depends on the free periods")
        for conn in app.connections:
            if conn.timing is Timing.IMMEDIATE and (conn.src_process in free
                                                    or conn.dst_process in free):
                reasons.append(f"immediate connection {conn.label} joins free periods")
    if reasons:
        return None, sorted(set(reasons))
    out = system
    for app in system.applications:
        out = determine(out, app.name, Assignment(periods={n: v for n, v in periods.items()
                                                          if n in app.members}))
    apps = tuple(replace(a, harmonic=()) for a in out.applications)
    return replace(out, applications=apps), []
