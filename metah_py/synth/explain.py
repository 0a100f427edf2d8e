"""Why no assignment works, in source terms, and the smallest single relaxation that fixes it.

The conflict is an unsatisfiable core of the search's final relaxation (every base
assertion and every learnt cut is tracked), minimised by deletion, so every item in it is
needed: the period domains, constants, parameter bounds and constraints of the model, and
the processors' refutations (each proved by the exact analysis). Each item is located at
its line.

Relaxations are tried for every relaxable item of the conflict, one bound at a time: a
period domain extended up or down, a parameter bound widened, a constant moved, a flow's
latency requirement or a constraint loosened. The smallest change that makes the model
feasible is found by search (exact to the nanosecond for times; for other quantities to
four significant digits, rounded towards the relaxation), and each one reported is
verified by a complete synthesis of the relaxed model. The one with the smallest relative
change is "the minimal relaxation".
"""

from __future__ import annotations

import time
from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Any

import z3

from metah_py.diagnostics import Span
from metah_py.lang.printer_synth import period_domain as domain_text
from metah_py.lang.times import format_time
from metah_py.model import Flow, System
from metah_py.model.synth import BinOp, Constant, Num, Parameter, PeriodDomain
from metah_py.synth.determine import quantity_expr
from metah_py.synth.problem import Problem
from metah_py.synth.render import format_value

__all__ = ["Conflict", "Explanation", "Relaxation", "explain_infeasible"]


@dataclass(frozen=True, slots=True)
class Conflict:
    tag: str
    kind: str
    """``period``, ``constant``, ``parameter``, ``constraint``, ``harmonic``,
    ``immediate``, ``processor`` (a load bound or an analysis refutation), ``flow``,
    ``queue``."""
    text: str
    span: Span


@dataclass(frozen=True, slots=True)
class Relaxation:
    target: str
    """What changes: ``home.period``, ``sonar_range``, ``flow enemy_to_hide``..."""
    change: str
    """Plain words: ``allow home.period up to 420 ms (now at most 250 ms)``."""
    relative: Fraction
    """Size of the change relative to the current bound."""
    span: Span


@dataclass(frozen=True, slots=True)
class Explanation:
    conflicts: tuple[Conflict, ...]
    relaxations: tuple[Relaxation, ...]
    """Smallest relative change first; the first one is the minimal relaxation."""
    untried: tuple[str, ...] = ()
    """Relaxations tried without success: no change of that one bound (within 16 times
    the current value) repairs the model, or the time ran out."""


def explain_infeasible(search: Any, budget_s: float) -> Explanation:
    deadline = time.monotonic() + budget_s
    conflicts = _core(search, deadline)
    relax, untried = _relaxations(search, conflicts, deadline)
    relax.sort(key=lambda r: (r.relative, r.target))
    return Explanation(tuple(conflicts), tuple(relax), tuple(untried))


# --- the core -----------------------------------------------------------------------------


def _core(search: Any, deadline: float) -> list[Conflict]:
    prob: Problem = search.prob
    groups: dict[str, list[Any]] = {}
    untracked: list[Any] = []
    for t in search.base:
        if t.tag is None:
            untracked.append(t.expr)
        else:
            groups.setdefault(t.tag, []).append(t.expr)
    cut_of = {}
    for c in search.cuts:
        groups.setdefault(c.tag, []).append(c.expr)
        cut_of[c.tag] = c
    s = z3.Solver()
    s.add(untracked)
    for lemma in search.lemmas:
        s.add(lemma)
    ind = {tag: z3.Bool(f"track|{tag}") for tag in groups}
    for tag, exprs in groups.items():
        s.add(z3.Implies(ind[tag], z3.And(exprs)))
    s.set("timeout", max(1, int((deadline - time.monotonic()) * 1000)))
    if s.check(list(ind.values())) != z3.unsat:
        return []
    core = [str(x).removeprefix("track|") for x in s.unsat_core()]
    # deletion: keep only what the conflict needs (cuts last, so that model items stay)
    order = sorted(core, key=lambda t: (t.startswith("cut:"), t))
    keep = list(order)
    for tag in order:
        if time.monotonic() > deadline:
            break
        trial = [ind[t] for t in keep if t != tag]
        s.set("timeout", max(1, int((deadline - time.monotonic()) * 1000)))
        if s.check(trial) == z3.unsat:
            keep = [t for t in keep if t != tag]
    return [_conflict(prob, tag, cut_of) for tag in sorted(keep, key=_tag_order)]


def _tag_order(tag: str) -> tuple[int, str]:
    rank = {"period": 0, "constant": 1, "parameter-low": 2, "parameter-high": 2,
            "constraint": 3, "harmonic": 4, "immediate": 5, "util": 6, "cut": 7}
    return rank.get(tag.split(":", 1)[0], 9), tag


def _conflict(prob: Problem, tag: str, cut_of: dict[str, Any]) -> Conflict:
    kind, _, name = tag.partition(":")
    app = prob.app
    if kind == "period":
        p = prob.procs[name]
        dom = p.period_domain
        if dom is None:
            return Conflict(tag, "period", f"{name}.period = {format_time(p.period_ns or 0)}",
                            p.attr_spans.get("period", p.span))
        return Conflict(tag, "period", f"{name}.period in {domain_text(dom)}", dom.span)
    if kind == "constant":
        c = next(x for x in app.constants if x.name == name)
        value = format_value(prob.constants[name], prob.dims.get(name, (0, 0)))
        return Conflict(tag, "constant", f"constant {name} = {value}", c.span)
    if kind in ("parameter-low", "parameter-high"):
        par = next(x for x in app.parameters if x.name == name)
        lo, hi, _ = prob.parameter_bounds[name]
        dim = prob.dims.get(name, (0, 0))
        text = (f"parameter {name} >= {format_value(lo, dim)}" if kind == "parameter-low"
                else f"parameter {name} <= {format_value(hi, dim)}")
        return Conflict(tag, "parameter", text, par.span)
    if kind == "constraint":
        c = next(x for x in app.constraints if x.name == name)
        from metah_py.lang.printer_synth import expr

        return Conflict(tag, "constraint",
                        f"constraint {name}: {expr(c.left)} {c.op} {expr(c.right)}", c.span)
    if kind == "harmonic":
        _, h = prob.harmonic_sets[int(name)]
        return Conflict(tag, "harmonic", "harmonic periods", h.span)  # type: ignore[attr-defined]
    if kind == "immediate":
        src, dst, conn = prob.immediate[int(name)]
        return Conflict(tag, "immediate",
                        f"immediate connection {conn.label}: {src} and {dst} need one "  # type: ignore[attr-defined]
                        f"period and {src} first", conn.span)  # type: ignore[attr-defined]
    if kind == "util":
        mode, _, cpu = name.partition(":")
        where = "" if not app.modes else f" in mode {mode}"
        return Conflict(tag, "processor",
                        f"processor {cpu}{where} cannot be loaded above 100 % nor run a job "
                        f"longer than its deadline", prob.cpus[cpu].span)
    cut = cut_of[tag]
    return Conflict(tag, "processor" if cut.kind in ("processor", "any-order") else cut.kind,
                    cut.text, cut.span)


# --- relaxations --------------------------------------------------------------------------


def _feasible(system: System, search: Any, deadline: float) -> bool | None:
    """Whether ``system`` has a feasible assignment (``None``: out of time)."""
    from metah_py.synth.search import Objective, SearchOptions, _Search

    remaining = deadline - time.monotonic()
    if remaining <= 0.05:
        return None
    prob = Problem.build(system, search.prob.app.name)
    s = _Search(prob, SearchOptions([Objective("feasibility")], remaining))
    # processor refutations are facts about the analysis, true whatever the bounds; a
    # flow or queue cut depends on the requirement being relaxed
    s.cuts = [c for c in search.cuts if c.kind in ("processor", "any-order")]
    s.lemmas = list(search.lemmas)
    out = s.run()
    if out.status == "infeasible":
        return False
    if out.check is None:
        return None
    return True


def _relaxations(search: Any, conflicts: list[Conflict], deadline: float
                 ) -> tuple[list[Relaxation], list[str]]:
    prob: Problem = search.prob
    system = prob.system
    out: list[Relaxation] = []
    untried: list[str] = []
    flows: dict[str, Flow] = {f.name: f for f in prob.app.flows}
    seen: set[str] = set()
    for c in conflicts:
        kind, _, name = c.tag.partition(":")
        tries: list[tuple[str, Any]] = []
        if kind == "period":
            tries = [("up", name), ("down", name)]
        elif kind in ("parameter-low", "parameter-high", "constant", "constraint"):
            tries = [(kind, name)]
        elif c.kind == "flow":
            fname = c.text.split()[1]
            if fname in flows:
                tries = [("latency", fname)]
        for how, target in tries:
            key = f"{how}:{target}"
            if key in seen:
                continue
            seen.add(key)
            if time.monotonic() > deadline:
                untried.append(key)
                continue
            r = _relax_one(system, search, how, target, deadline)
            if r is None:
                untried.append(key)
            else:
                out.append(r)
    return out, untried


def _relax_one(system: System, search: Any, how: str, target: str, deadline: float
               ) -> Relaxation | None:
    prob: Problem = search.prob
    app = prob.app
    if how in ("up", "down"):
        p = prob.procs[target]
        dom = p.period_domain
        cur = dom.maximum if how == "up" and dom else dom.minimum if dom else p.period_ns or 0

        def make(v: int) -> System:
            return _with_process(system, target, _extend(p.period_domain, p.period_ns, v))

        step = dom.step if dom is not None and dom.step is not None else None
        found = _int_search(lambda v: _feasible(make(v), search, deadline), cur, how == "up",
                            step)
        if found is None:
            return None
        span = dom.span if dom is not None else p.attr_spans.get("period", p.span)
        now = (f"now at most {format_time(cur)}" if how == "up"
               else f"now at least {format_time(cur)}")
        verb = "up to" if how == "up" else "down to"
        return Relaxation(f"{target}.period",
                          f"allow {target}.period {verb} {format_time(found)} ({now})",
                          Fraction(abs(found - cur), cur), span)
    if how == "latency":
        f = next(x for x in app.flows if x.name == target)
        assert f.latency_ns is not None

        def make_l(v: int) -> System:
            return _with_flow(system, app.name, target, v)

        found = _int_search(lambda v: _feasible(make_l(v), search, deadline), f.latency_ns,
                            True, None)
        if found is None:
            return None
        return Relaxation(f"flow {target}",
                          f"require flow {target} within {format_time(found)} (now "
                          f"{format_time(f.latency_ns)})",
                          Fraction(found - f.latency_ns, f.latency_ns), f.span)
    return _relax_quantity(system, search, how, target, deadline)


def _extend(dom: PeriodDomain | None, fixed: int | None, v: int) -> PeriodDomain:
    if dom is None:
        assert fixed is not None
        return PeriodDomain(tuple(sorted({fixed, v})))
    if dom.values:
        return replace(dom, values=tuple(sorted(set(dom.values) | {v})))
    assert dom.low is not None and dom.high is not None
    return replace(dom, low=min(dom.low, v), high=max(dom.high, v))


def _int_search(ok: Any, cur: int, up: bool, step: int | None) -> int | None:
    """Smallest change of ``cur`` (up or down, in multiples of ``step``) that ``ok``."""
    unit = step or 1
    lo = cur  # known bad
    hi = None
    delta = max(unit, cur // 8 // unit * unit)
    for _ in range(12):
        cand = cur + delta if up else cur - delta
        if cand <= 0:
            cand = unit
        verdict = ok(cand)
        if verdict is None:
            return None
        if verdict:
            hi = cand
            break
        lo = cand
        if cand == unit and not up:
            return None
        delta *= 2
    if hi is None:
        return None
    # bisection on multiples of unit between lo (bad) and hi (good)
    while abs(hi - lo) > unit:
        mid = lo + (hi - lo) // 2
        mid = cur + round((mid - cur) / unit) * unit
        if mid in (lo, hi):
            break
        verdict = ok(mid)
        if verdict is None:
            break
        if verdict:
            hi = mid
        else:
            lo = mid
    return hi


def _relax_quantity(system: System, search: Any, how: str, name: str, deadline: float
                    ) -> Relaxation | None:
    prob: Problem = search.prob
    app = prob.app
    if how == "constant":
        cur = prob.constants[name]
        dim = prob.dims.get(name, (0, 0))
        span = next(c.span for c in app.constants if c.name == name)
        best = None
        for up in (True, False):
            v = _frac_search(lambda x: _feasible(_with_constant(system, app.name, name, x, dim),
                                                 search, deadline), cur, up)
            if v is not None and (best is None or abs(v - cur) < abs(best - cur)):
                best = v
        if best is None:
            return None
        word = "raise" if best > cur else "lower"
        return Relaxation(name, f"{word} constant {name} to {format_value(best, dim)} (now "
                                f"{format_value(cur, dim)})",
                          _rel(best, cur), span)
    if how in ("parameter-low", "parameter-high"):
        lo, hi, _ = prob.parameter_bounds[name]
        dim = prob.dims.get(name, (0, 0))
        par = next(p for p in app.parameters if p.name == name)
        up = how == "parameter-high"
        cur = hi if up else lo
        v = _frac_search(lambda x: _feasible(_with_bound(system, app.name, par, up, x, dim),
                                             search, deadline), cur, up)
        if v is None:
            return None
        word = "at most" if up else "at least"
        return Relaxation(name, f"let parameter {name} be {word} {format_value(v, dim)} (now "
                                f"{format_value(cur, dim)})", _rel(v, cur), par.span)
    if how == "constraint":
        c = next(x for x in app.constraints if x.name == name)
        if c.op == "==":
            return None
        from metah_py.synth.expr import dim_of

        dim = dim_of(c.left, prob.dims)
        v = _frac_search(lambda x: _feasible(_with_slack(system, app.name, name, x, dim),
                                             search, deadline), Fraction(0), True)
        if v is None:
            return None
        from metah_py.synth.expr import evaluate

        scale = evaluate(c.right, prob.constants, lambda p, a: None)
        rel = v / abs(scale) if scale else Fraction(1)
        return Relaxation(f"constraint {name}",
                          f"relax constraint {name} by {format_value(v, dim)}", rel, c.span)
    return None


def _rel(v: Fraction, cur: Fraction) -> Fraction:
    return abs(v - cur) / abs(cur) if cur else abs(v - cur)


def _frac_search(ok: Any, cur: Fraction, up: bool) -> Fraction | None:
    """Smallest change of ``cur`` that ``ok``, to 4 significant digits (rounded towards
    the relaxation) and verified."""
    scale = abs(cur) if cur else Fraction(1)
    bad, good = cur, None
    delta = scale / 16
    for _ in range(14):
        cand = cur + delta if up else cur - delta
        verdict = ok(cand)
        if verdict is None:
            return None
        if verdict:
            good = cand
            break
        bad = cand
        delta *= 2
    if good is None:
        return None
    for _ in range(24):
        if abs(good - bad) <= abs(good) / 10**5 + Fraction(1, 10**12):
            break
        mid = (good + bad) / 2
        verdict = ok(mid)
        if verdict is None:
            break
        if verdict:
            good = mid
        else:
            bad = mid
    # a round value: towards the current one if it still works, else away from it
    for towards in (True, False):
        nice = _round(good, up != towards)
        if nice != good and (up and nice > bad or not up and nice < bad) and ok(nice):
            return nice
    return good


def _round(x: Fraction, up: bool) -> Fraction:
    """``x`` to 4 significant digits, rounded up (``up``) or down."""
    if x == 0:
        return x
    import math

    digits = 4 - 1 - math.floor(math.log10(abs(float(x))))
    scale = Fraction(10) ** digits
    y = x * scale
    r = math.ceil(y) if up else math.floor(y)
    return Fraction(r) / scale


# --- modified models ----------------------------------------------------------------------


def _with_process(system: System, name: str, dom: PeriodDomain) -> System:
    procs = tuple(replace(p, period_domain=dom, period_ns=None) if p.name == name else p
                  for p in system.processes)
    return replace(system, processes=procs)


def _with_app(system: System, app_name: str, **changes: Any) -> System:
    apps = tuple(replace(a, **changes) if a.name == app_name else a
                 for a in system.applications)
    return replace(system, applications=apps)


def _app(system: System, name: str) -> Any:
    return next(a for a in system.applications if a.name == name)


def _with_flow(system: System, app_name: str, flow: str, latency: int) -> System:
    app = _app(system, app_name)
    flows = tuple(replace(f, latency_ns=latency) if f.name == flow else f for f in app.flows)
    return _with_app(system, app_name, flows=flows)


def _with_constant(system: System, app_name: str, name: str, value: Fraction,
                   dim: tuple[int, int]) -> System:
    app = _app(system, app_name)
    consts = tuple(Constant(c.name, quantity_expr(value, dim, ""), c.span) if c.name == name
                   else c for c in app.constants)
    return _with_app(system, app_name, constants=consts)


def _with_bound(system: System, app_name: str, par: Parameter, up: bool, value: Fraction,
                dim: tuple[int, int]) -> System:
    app = _app(system, app_name)
    e = quantity_expr(value, dim, "")
    new = replace(par, high=e) if up else replace(par, low=e)
    params = tuple(new if p.name == par.name else p for p in app.parameters)
    return _with_app(system, app_name, parameters=params)


def _with_slack(system: System, app_name: str, name: str, slack: Fraction,
                dim: tuple[int, int]) -> System:
    app = _app(system, app_name)
    out = []
    for c in app.constraints:
        if c.name == name:
            delta = Num(slack, dim, "slack")
            if c.op in (">=", ">"):
                c = replace(c, left=BinOp("+", c.left, delta))
            else:
                c = replace(c, left=BinOp("-", c.left, delta))
        out.append(c)
    return _with_app(system, app_name, constraints=tuple(out))
