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

from dataclasses import dataclass, replace
from fractions import Fraction
from typing import Any

import z3

from metah_py.diagnostics import Span
from metah_py.lang.printer_synth import period_domain as domain_text
from metah_py.lang.times import format_time
from metah_py.model import Flow, System
from metah_py.model.synth import BinOp, Constant, Num, Parameter, PeriodDomain
from metah_py.synth.budget import Budget
from metah_py.synth.determine import quantity_expr
from metah_py.synth.problem import Problem
from metah_py.synth.render import format_value

__all__ = ["Conflict", "Explanation", "Relaxation", "explain_infeasible"]

EXPLAIN_WORK = 12_000_000
"""Most work (Z3 resource units, :mod:`metah_py.synth.budget`) the conflict and the
relaxations take; they are reported as far as done. Counted, so an explanation is the
same on a quiet and on a loaded machine."""
EXPLAIN_BUDGET_S = 12.0
"""And most wall-clock time, only when the synthesis has a ``--timeout`` (without one,
nothing here depends on the clock)."""
PER_CANDIDATE_WORK = 2_000_000
PER_CANDIDATE_S = 2.0
"""Each relaxation candidate gets at least this (or a quarter of what is left): one slow
bound must not hide the rest."""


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
    the current value) repairs the model, or the budget ran out (then also in
    ``undecided``)."""
    undecided: tuple[str, ...] = ()
    """The part of ``untried`` that the work budget (or the clock) cut short: not proved
    hopeless. The others are proved: no change of that bound alone repairs the model."""


def explain_infeasible(search: Any, budget: Budget) -> Explanation:
    """The conflict and the relaxations of the infeasible ``search``, within ``budget``
    (capped by :data:`EXPLAIN_WORK` and :data:`EXPLAIN_BUDGET_S`)."""
    timed = budget.remaining_s() is not None
    part = budget.share(1.0, work=EXPLAIN_WORK, seconds=EXPLAIN_BUDGET_S if timed else None)
    conflicts = _core(search, part)
    relax, untried, undecided = _relaxations(search, conflicts, part)
    relax.sort(key=lambda r: (r.relative, r.target))
    return Explanation(tuple(conflicts), tuple(relax), tuple(untried), tuple(undecided))


# --- the core -----------------------------------------------------------------------------


def _core(search: Any, budget: Budget) -> list[Conflict]:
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
    if budget.check(s, list(ind.values())) != z3.unsat:
        return []
    core = [str(x).removeprefix("track|") for x in s.unsat_core()]
    # deletion: keep only what the conflict needs (cuts last, so that model items stay)
    order = sorted(core, key=lambda t: (t.startswith("cut:"), t))
    keep = list(order)
    for tag in order:
        if budget.expired():
            break
        trial = [ind[t] for t in keep if t != tag]
        if budget.check(s, trial) == z3.unsat:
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
        con = next(x for x in app.constraints if x.name == name)
        from metah_py.lang.printer_synth import expr

        return Conflict(tag, "constraint",
                        f"constraint {name}: {expr(con.left)} {con.op} {expr(con.right)}",
                        con.span)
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


def _feasible(system: System, search: Any, budget: Budget) -> bool | None:
    """Whether ``system`` has a feasible assignment (``None``: out of time).

    The processor refutations and response lemmas learnt so far (by the search and by
    earlier probes) are facts about the analysis, true whatever the bounds being relaxed,
    so every probe starts with all of them; a flow or queue cut depends on the
    requirements, and is not carried over."""
    from metah_py.synth.search import _Search

    if budget.expired():
        return None
    prob = Problem.build(system, search.prob.app.name)
    s = _Search(prob, _options(search, budget))
    _seed(s, search)
    out = s.run()
    _harvest(s, search)
    if out.status == "infeasible":
        return False
    if out.check is None:
        return None
    return True


def _relaxations(search: Any, conflicts: list[Conflict], budget: Budget
                 ) -> tuple[list[Relaxation], list[str], list[str]]:
    prob: Problem = search.prob
    system = prob.system
    out: list[Relaxation] = []
    untried: list[str] = []
    undecided: list[str] = []
    flows: dict[str, Flow] = {f.name: f for f in prob.app.flows}
    seen: set[str] = set()
    victims = {name for c in conflicts if c.tag.startswith("cut:")
               for name in _core_names(search, c.tag)}
    ordered: list[tuple[int, str, str]] = []
    for c in conflicts:
        kind, _, name = c.tag.partition(":")
        if kind == "period":
            ordered.append((1 if name in victims else 3, "up", name))
            ordered.append((4, "down", name))
        elif kind in ("parameter-low", "parameter-high", "constant", "constraint"):
            ordered.append((2, kind, name))
        elif c.kind == "flow":
            fname = c.text.split()[1]
            if fname in flows and flows[fname].latency_ns is not None:
                ordered.append((0, "latency", fname))
        elif c.kind == "constraints":  # the parameter sub-problem: its quantities
            from metah_py.synth.expr import names_used

            used = {n for x in prob.inner for n in names_used(x.left) | names_used(x.right)}
            ordered += [(2, "constant", n) for n in sorted(used & set(prob.constants))]
            for par in prob.parameters:
                if par.name in used:
                    ordered += [(2, "parameter-high", par.name), (2, "parameter-low", par.name)]
            ordered += [(2, "constraint", x.name) for x in prob.inner]
    # the likely repairs first: a flow's requirement, the periods of the processes the
    # analysis refuted, then the model's quantities, then the rest
    for _, how, target in sorted(ordered):
        key = f"{how}:{target}"
        if key in seen:
            continue
        seen.add(key)
        if budget.expired():
            untried.append(key)
            undecided.append(key)
            continue
        # each candidate gets a share: one slow bound must not hide the rest
        w, t = budget.remaining_work(), budget.remaining_s()
        share = budget.share(1.0, work=None if w is None else max(PER_CANDIDATE_WORK, w // 4),
                             seconds=None if t is None else max(PER_CANDIDATE_S, t / 4))
        search.progress_label = f"explaining: relaxation {key}"
        r = _relax_one(system, search, how, target, share)
        if r is None:
            untried.append(key)
            if share.expired() or share.stopped_by is not None or share.gave_up:
                undecided.append(key)
        else:
            out.append(r)
    return out, untried, undecided


def _options(search: Any, budget: Budget) -> Any:
    """A probe's search options: feasibility within ``budget``, its progress reported
    under the candidate being decided."""
    from metah_py.synth.search import Objective, Progress, SearchOptions

    report = search.opts.progress
    label = getattr(search, "progress_label", "explaining")

    def relay(p: Progress) -> None:
        report(Progress(f"{label} ({p.stage})", p.iterations, p.cuts, p.elapsed_s, p.best))

    return SearchOptions([Objective("feasibility")], budget=budget,
                         progress=None if report is None else relay)


def _core_names(search: Any, tag: str) -> set[str]:
    cut = next((c for c in search.cuts if c.tag == tag), None)
    if cut is None or cut.core is None:
        return set()
    return set(cut.core.tasks) | ({cut.core.victim} if cut.core.victim else set())


def _relax_one(system: System, search: Any, how: str, target: str, budget: Budget
               ) -> Relaxation | None:
    if how in ("up", "down"):
        return _relax_period(system, search, target, how == "up", budget)
    if how == "latency":
        return _relax_latency(system, search, target, budget)
    return _relax_quantity(system, search, how, target, budget)


def _relax_latency(system: System, search: Any, flow: str, budget: Budget
                   ) -> Relaxation | None:
    """The smallest latency requirement the flow can meet: the least latency over the
    assignments that meet everything else, by search (each assignment found excludes
    every other with the same timing of the flow's processes, until none is left)."""
    from metah_py.analysis.system import AnalysisConfig, analyse_system
    from metah_py.synth.search import Objective, Stage, _Search

    prob: Problem = search.prob
    f = next(x for x in prob.app.flows if x.name == flow)
    assert f.latency_ns is not None
    free = _with_flow(system, prob.app.name, flow, None)
    rprob = Problem.build(free, prob.app.name)
    s = _Search(rprob, _options(search, budget))
    _seed(s, search)
    best: int | None = None
    while not budget.expired():
        st = Stage(Objective("feasibility"))
        s.best = None
        found = s.stage(st, z3.RealVal(0), first=True)
        if found != "optimal" or s.best is None:
            if found != "infeasible":  # not every assignment seen: the least is unproved
                budget.gave_up = True
                return None
            break
        chk = s.best
        report = analyse_system(chk.system, AnalysisConfig(sensitivity=False, advice=False))
        lat = None
        mode = None
        for app in report.applications:
            for m in app.modes:
                for cpu in m.processors:
                    for fr in cpu.flows:
                        if fr.flow.name == flow and fr.latency_ns is not None and (
                                lat is None or fr.latency_ns > lat):
                            lat, mode = fr.latency_ns, m.name
        if lat is not None and (best is None or lat < best):
            best = lat
        names, timed = s.oracle.flow_names(f)
        key = s.oracle.timing_key(chk, names, timed, mode or prob.modes[0].name)
        s.base.append(type(search.base[0])(None, z3.Not(z3.And(key))))
    else:
        return None  # out of time: the least latency is not proved
    _harvest(s, search)
    if best is None or best <= f.latency_ns:
        return None
    return Relaxation(f"flow {flow}",
                      f"require flow {flow} within {format_time(best)} (now "
                      f"{format_time(f.latency_ns)})",
                      Fraction(best - f.latency_ns, f.latency_ns), f.span)


def _relax_period(system: System, search: Any, target: str, up: bool, budget: Budget
                  ) -> Relaxation | None:
    """The smallest extension of one period domain that makes the model feasible, as
    one exact search: the domain gets the values beyond its end up to a new variable
    ``H`` (down to ``L``), and the search minimises ``H`` (maximises ``L``)."""
    from metah_py.synth.search import Objective, Stage, _Search

    prob: Problem = search.prob
    p = prob.procs[target]
    dom = p.period_domain
    values = (dom.enumerate() if dom.finite else None) if dom is not None \
        else (p.period_ns or 1,)
    lo_now = dom.minimum if dom is not None else p.period_ns or 1
    hi_now = dom.maximum if dom is not None else p.period_ns or 1
    cur = hi_now if up else lo_now
    step = dom.step if dom is not None and dom.values == () else None
    limit = 16 * cur if up else max(1, cur // 16)
    if (not up and cur <= 1) or budget.expired():
        return None
    # the relaxed model: the domain widened to the search range (cores generalise there)
    wide = PeriodDomain(low=min(lo_now, limit), high=max(hi_now, limit), step=step,
                        span=dom.span if dom is not None else p.span)
    relaxed = _with_process(system, target, wide)
    rprob = Problem.build(relaxed, prob.app.name)
    s = _Search(rprob, _options(search, budget))
    _seed(s, search)
    t = s.enc.T[target]
    bound = z3.Int(f"relax|{target}|{'up' if up else 'down'}")
    if values is not None:
        original = z3.Or([t == v for v in values])
    else:
        assert dom is not None and dom.low is not None and dom.high is not None
        original = z3.And(t >= dom.low, t <= dom.high)
    beyond = z3.And(t > cur, t <= bound) if up else z3.And(t < cur, t >= bound)
    if step is not None:
        beyond = z3.And(beyond, (t - wide.low) % step == 0)
    tag = f"period:{target}"
    s.base = [b for b in s.base if b.tag != tag]
    s.base.append(type(search.base[0])(tag, z3.Or(original, beyond)))
    s.base.append(type(search.base[0])(None, bound > cur if up else bound < cur))
    st = Stage(Objective("relax"))  # minimise the new end of the domain
    result = s.stage(st, bound if up else -bound, first=True)
    _harvest(s, search)
    if result != "optimal" or s.best is None:
        return None
    found = s.best.assignment.periods.get(target)
    if found is None:
        return None
    span = dom.span if dom is not None else p.attr_spans.get("period", p.span)
    now = f"now at most {format_time(cur)}" if up else f"now at least {format_time(cur)}"
    verb = "up to" if up else "down to"
    return Relaxation(f"{target}.period",
                      f"allow {target}.period {verb} {format_time(found)} ({now})",
                      Fraction(abs(found - cur), cur), span)


def _seed(s: Any, search: Any) -> None:
    """Start a probe with every fact learnt so far (see :func:`_feasible`)."""
    facts = getattr(search, "facts", None)
    if facts is None:
        facts = search.facts = ([c for c in search.cuts if c.kind in ("processor",
                                                                      "any-order")],
                                list(search.lemmas))
    s.cuts = list(facts[0])
    s.lemmas = list(facts[1])


def _harvest(s: Any, search: Any) -> None:
    facts = search.facts
    n = len(facts[0])
    known = {c.expr.get_id() for c in facts[0]}
    facts[0].extend(c for c in s.cuts[n:] if c.kind in ("processor", "any-order")
                    and c.expr.get_id() not in known)
    facts[1].extend(s.lemmas[len(facts[1]):])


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


def _relax_quantity(system: System, search: Any, how: str, name: str, budget: Budget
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
                                                 search, budget), cur, up)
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
                                             search, budget), cur, up)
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
                                             search, budget), Fraction(0), True)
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
        if nice != good and ((up and nice > bad) or (not up and nice < bad)) and ok(nice):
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


def _with_flow(system: System, app_name: str, flow: str, latency: int | None) -> System:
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
