"""Brute force: every assignment of a small model, judged by the exact analysis."""

from __future__ import annotations

import itertools
import math
from collections.abc import Iterator
from fractions import Fraction

from metah_py.analysis import Policy, edf_feasible, fp_schedulable
from metah_py.analysis.system import DEFAULT_MODE, AnalysisConfig, analyse_system, mode_tasksets
from metah_py.model import Scheduling, System
from metah_py.synth.determine import Assignment, determine
from metah_py.synth.requirements import check_requirements


def count(system: System, app_name: str) -> int:
    """Number of assignments :func:`assignments` enumerates."""
    app = next(a for a in system.applications if a.name == app_name)
    procs = system.process_map()
    n = 1
    for p in app.members:
        if procs[p].period_domain is not None:
            n *= procs[p].period_domain.size()  # type: ignore[union-attr]
    for c in app.choices:
        n *= len(c.options)
    n *= len(list(_param_values(system, app_name)))
    cpus = system.processor_map()
    for cpu in {app.processor_of(p) for p in app.members if procs[p].priority_free}:
        if cpus[cpu or ""].scheduling is Scheduling.FIXED_PRIORITY:
            n *= math.factorial(sum(1 for p in app.members if app.processor_of(p) == cpu))
    return n


def assignments(system: System, app_name: str) -> Iterator[Assignment]:
    app = next(a for a in system.applications if a.name == app_name)
    procs = system.process_map()
    free = [p for p in app.members if procs[p].period_domain is not None]
    doms = [procs[p].period_domain.enumerate() for p in free]  # type: ignore[union-attr]
    choices = [[(c.name, o.name) for o in c.options] for c in app.choices]
    cpus = system.processor_map()
    fp_cpus = sorted({app.processor_of(p) or "" for p in app.members if procs[p].priority_free
                      and cpus[app.processor_of(p) or ""].scheduling
                      is Scheduling.FIXED_PRIORITY})
    orders = []
    for cpu in fp_cpus:
        on = [p for p in app.members if app.processor_of(p) == cpu]
        fixed = [p for p in on if not procs[p].priority_free]
        perms = []
        for perm in itertools.permutations(on):
            # fixed priorities keep their relative order
            ranks = {p: len(on) - i for i, p in enumerate(perm)}
            if all((ranks[a] > ranks[b]) == ((procs[a].priority or 0) > (procs[b].priority or 0))
                   for a in fixed for b in fixed if a != b):
                perms.append(ranks)
        orders.append(perms)
    params = list(_param_values(system, app_name))
    for periods in itertools.product(*doms):
        for opts in itertools.product(*choices):
            for ords, par in itertools.product(itertools.product(*orders), params):
                prio: dict[str, int] = {}
                for o in ords:
                    prio.update(o)
                options = dict(opts)
                present = {p for p in app.processes} | {
                    p for c in app.choices for o in c.options if options[c.name] == o.name
                    for p in o.processes}
                yield Assignment({p: v for p, v in zip(free, periods, strict=True)
                                  if p in present}, prio, par, options)


def _param_values(system: System, app_name: str) -> Iterator[dict[str, Fraction]]:
    """Every combination of the (stepped) parameters' values."""
    from metah_py.synth.expr import evaluate
    from metah_py.validate.synth import constant_values

    app = next(a for a in system.applications if a.name == app_name)
    consts = constant_values(app)
    axes = []
    for par in app.parameters:
        lo = evaluate(par.low, consts, lambda p, a: None)
        hi = evaluate(par.high, consts, lambda p, a: None)
        assert par.step is not None and lo is not None and hi is not None, "stepped only"
        st = evaluate(par.step, consts, lambda p, a: None)
        assert st is not None
        vals, v = [], lo
        while v <= hi:
            vals.append(v)
            v += st
        axes.append([(par.name, x) for x in vals])
    for combo in itertools.product(*axes):
        yield dict(combo)


def feasible(system: System, app_name: str, a: Assignment) -> bool:
    sysd = determine(system, app_name, a)
    app = next(x for x in sysd.applications if x.name == app_name)
    for mode in app.modes or (DEFAULT_MODE,):  # quick rejection by the same exact tests
        for ts, _ in mode_tasksets(sysd, app, mode).values():
            ok = edf_feasible(ts) if ts.policy is Policy.EDF else fp_schedulable(ts)
            if not ok:
                return False
    report = analyse_system(sysd, AnalysisConfig(sensitivity=False, advice=False))
    if any(f.application == app_name for f in report.verdict.reasons):
        return False
    return all(r.holds for r in check_requirements(sysd, report) if r.application == app_name)


def max_rate(system: System, app_name: str, a: Assignment,
             weights: dict[str, Fraction] | None = None) -> Fraction:
    w = weights or {}
    return sum((w.get(p, Fraction(1)) * v for p, v in a.periods.items()), Fraction(0))


def objective_value(system: System, app_name: str, a: Assignment, objective: str,
                    weights: dict[str, Fraction] | None = None) -> Fraction:
    """The value of one objective for a feasible assignment, computed from the exact
    analysis of the determined model (independently of the search's encoding)."""
    if objective == "max-rate":
        return max_rate(system, app_name, a, weights)
    if objective == "max-quality":
        return quality(system, app_name, a)
    if objective.startswith(("max:", "min:")):
        return a.parameters[objective[4:]]
    sysd = determine(system, app_name, a)
    report = analyse_system(sysd, AnalysisConfig(sensitivity=False, advice=False))
    app = next(x for x in report.applications if x.name == app_name)
    if objective == "min-utilization":
        return max((cpu.utilization.utilization for m in app.modes for cpu in m.processors),
                   default=Fraction(0))
    assert objective == "max-slack", objective
    slack = Fraction(1)
    for m in app.modes:
        for cpu in m.processors:
            for pr in cpu.processes:
                assert pr.response_time_ns is not None
                slack = min(slack, Fraction(pr.deadline_ns - pr.response_time_ns,
                                            pr.deadline_ns))
    return slack


MAXIMISED = ("max-quality", "max-slack", "max:")


def lexicographic_best(system: System, app_name: str, good: list[Assignment],
                       objectives: list[str], weights: dict[str, Fraction] | None = None
                       ) -> tuple[list[Fraction], list[Assignment]]:
    """The optimum of each objective in turn over the feasible ``good`` assignments,
    and the assignments that reach all of them."""
    best: list[Fraction] = []
    for o in objectives:
        vals = [objective_value(system, app_name, a, o, weights) for a in good]
        top = max(vals) if o.startswith(MAXIMISED) else min(vals)
        best.append(top)
        good = [a for a, v in zip(good, vals, strict=True) if v == top]
    return best, good


def quality(system: System, app_name: str, a: Assignment) -> Fraction:
    app = next(x for x in system.applications if x.name == app_name)
    return sum((o.quality for c in app.choices for o in c.options
                if a.options.get(c.name) == o.name), Fraction(0))
