"""``synthesize(system, ...)``: the library entry point of ``metah synthesize``.

Runs the search (:mod:`metah_py.synth.search`), turns Z3's parameter values into exact
rationals, and **re-proves** the answer from scratch: the determined model is printed,
parsed back, validated and analysed by :func:`~metah_py.analysis.system.analyse_system`
with its constraints judged exactly; the objective values are recomputed from that
model. Any difference with what the search believed raises
:class:`~metah_py.synth.oracle.Disagreement` (a bug, never a silent answer).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass, field, replace
from fractions import Fraction
from typing import Any

import z3

from metah_py.analysis.report import SystemReport
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.lang.printer import format_system
from metah_py.model import System
from metah_py.synth.budget import Budget
from metah_py.synth.determine import Assignment, determine, free_items
from metah_py.synth.oracle import Cut, Disagreement
from metah_py.synth.problem import Problem, SynthesisError
from metah_py.synth.requirements import Requirements, check_requirements
from metah_py.synth.search import (
    Objective,
    Progress,
    SearchOptions,
    SearchOutcome,
    parse_objectives,
    run_search,
)
from metah_py.validate import validate

__all__ = ["ObjectiveValue", "Result", "SynthesisError", "synthesize"]


@dataclass(frozen=True, slots=True)
class ObjectiveValue:
    objective: Objective
    value: Fraction | None
    """Exact value when rational (the optimum, or the best verified)."""
    exact: str | None
    """The exact value as Z3 gives it: a rational ``num/den`` or an algebraic number
    ``(root-obj POLY K)`` (the K-th real root of POLY)."""
    decimal: str | None
    optimal: bool
    achieved: Fraction | None
    """The value of the returned assignment (below an irrational optimum)."""
    polynomial: tuple[int, ...] | None = None
    """An irrational optimum is the ``root_index``-th real root (1 = smallest) of the
    polynomial with these integer coefficients (constant term first)."""
    root_index: int | None = None

    @property
    def algebraic_text(self) -> str | None:
        if self.polynomial is None or self.root_index is None:
            return None
        return f"real root #{self.root_index} of {polynomial_text(self.polynomial)}"


def polynomial_text(coeffs: tuple[int, ...]) -> str:
    """``250000000 x^2 + 19822917 x - 750000000`` from ascending coefficients."""
    terms = []
    for k in range(len(coeffs) - 1, -1, -1):
        c = coeffs[k]
        if c == 0:
            continue
        mag = abs(c)
        body = "x" if k == 1 else f"x^{k}" if k else ""
        text = (str(mag) if mag != 1 or not body else "") + (" " if body and mag != 1 else "")
        text += body
        sign = "-" if c < 0 else "+"
        terms.append((sign, text))
    if not terms:
        return "0"
    first_sign, first = terms[0]
    out = ("-" if first_sign == "-" else "") + first
    for sign, text in terms[1:]:
        out += f" {sign} {text}"
    return out


@dataclass(frozen=True)
class Result:
    status: str
    """``optimal``, ``feasible``, ``infeasible`` or ``unknown``."""
    application: str
    assignment: Assignment | None
    system: System | None
    """The determined model (what ``-o`` writes), re-analysed."""
    report: SystemReport | None
    requirements: list[Requirements]
    objectives: list[ObjectiveValue]
    iterations: int
    cuts: int
    elapsed_s: float
    search: SearchOutcome
    problem: Problem
    explanation: Any = None
    notes: list[str] = field(default_factory=list)
    work: int = 0
    """Work spent (Z3 resource units and the exact analysis' charge; the search and the
    explanation): deterministic for a given model and options."""
    stopped_by: str | None = None
    """``work`` (the counted budget) or ``time`` (the wall clock) when a limit stopped
    the search before its proof (status ``feasible`` or ``unknown``)."""


def synthesize(system: System, app_name: str | None = None, *, objectives: str | None = None,
               timeout_s: float | None = 60.0, weights: dict[str, Fraction] | None = None,
               progress: Callable[[Progress], None] | None = None,
               explain: bool = True, work: int | None = None) -> Result:
    """Choose the free values of one application (see the module docstring).

    ``work`` bounds the counted work (Z3 resource units, :mod:`metah_py.synth.budget`):
    deterministic, the same on any machine and load. ``timeout_s`` is a wall-clock
    limit on top (``None``: none); only when it, not the work, stops the search does the
    outcome depend on the machine (``Result.stopped_by == "time"``).

    The synthesis runs in a fresh Z3 context: Z3's heuristics depend on the numbering
    of the terms it has seen, so a context shared with earlier work (other syntheses in
    the same process) could steer a search that a limit cuts short to another answer.
    The Z3 objects the result holds belong to that context."""
    with fresh_z3_context():
        return _synthesize(system, app_name, objectives=objectives, timeout_s=timeout_s,
                           weights=weights, progress=progress, explain=explain, work=work)


@contextmanager
def fresh_z3_context() -> Iterator[None]:
    """Make Z3's default context a new one for the duration (the caller's is restored:
    its terms stay valid and usable afterwards)."""
    saved = z3.z3._main_ctx
    z3.z3._main_ctx = None  # z3.main_ctx() creates a new context on first use
    try:
        yield
    finally:
        z3.z3._main_ctx = saved


def _synthesize(system: System, app_name: str | None, *, objectives: str | None,
                timeout_s: float | None, weights: dict[str, Fraction] | None,
                progress: Callable[[Progress], None] | None, explain: bool,
                work: int | None) -> Result:
    app = _app(system, app_name)
    prob = Problem.build(system, app.name)
    for name in weights or {}:
        if name not in prob.free_period:
            raise SynthesisError(f"--weight {name}: '{name}' is not a process with a free "
                                 f"period in application '{app.name}'")
    objs = parse_objectives(objectives, prob)
    top = Budget(work, timeout_s)
    opts = SearchOptions(objs, timeout_s, dict(weights or {}), progress, budget=top)
    outcome, search = run_search(prob, opts)
    notes: list[str] = []
    if outcome.status == "infeasible" or outcome.check is None:
        expl = None
        spent = top.used
        if outcome.status == "infeasible" and explain:
            from metah_py.synth.explain import explain_infeasible

            part = _explanation_budget(top)
            search.oracle.use(part)
            expl = explain_infeasible(search, part)
            spent += part.used
        return Result(outcome.status, app.name, None, None, None, [], _values(outcome, None),
                      outcome.iterations, len(outcome.cuts), outcome.elapsed_s, outcome,
                      prob, expl, notes, spent, outcome.stopped_by)
    params, _, extra = _parameters(search, outcome)
    notes += extra
    a = outcome.check.assignment
    a = Assignment(a.periods, a.priorities, params, a.options)
    sysd, report, reqs = verify(system, app.name, a)
    values = _values(outcome, params)
    _check_objectives(prob, sysd, report, values, a, opts)
    return Result(outcome.status, app.name, a, sysd, report, reqs, values, outcome.iterations,
                  len(outcome.cuts), outcome.elapsed_s, outcome, prob, None, notes,
                  top.used, outcome.stopped_by)


EXPLAIN_FLOOR_WORK = 2_000_000
"""An infeasible verdict is explained with at least this much work (and one second of
wall clock when there is a ``--timeout``), even when the search used up the budget."""


def _explanation_budget(top: Budget) -> Budget:
    w, t = top.remaining_work(), top.remaining_s()
    return Budget(None if w is None else max(w, EXPLAIN_FLOOR_WORK),
                  None if t is None else max(1.0, t))


def _app(system: System, name: str | None) -> Any:
    if name is None:
        if len(system.applications) != 1:
            names = ", ".join(a.name for a in system.applications)
            raise SynthesisError(f"the model has {len(system.applications)} applications "
                                 f"({names}); choose one with --app")
        return system.applications[0]
    for a in system.applications:
        if a.name == name:
            return a
    raise SynthesisError(f"no application '{name}' (applications: "
                         f"{', '.join(a.name for a in system.applications)})")


def verify(system: System, app_name: str, a: Assignment
           ) -> tuple[System, SystemReport, list[Requirements]]:
    """Determine, print, parse back, validate and analyse: the independent proof."""
    sysd = replace(determine(system, app_name, a), imports=())
    text = format_system(sysd)
    diags = Diagnostics()
    again = load_text(text, "<synthesized>", diags)
    if again is None or diags.has_errors:
        raise Disagreement("the synthesized model does not parse back: "
                           + "; ".join(d.render() for d in diags.items))
    if again != sysd:
        raise Disagreement("the synthesized model changes when printed and parsed back")
    errors = [d for d in validate(again) if d.severity.value == "error"]
    if errors:
        raise Disagreement("the synthesized model does not validate: "
                           + "; ".join(d.render() for d in errors))
    app = next(x for x in again.applications if x.name == app_name)
    left = free_items(again, app)
    if left:
        raise Disagreement(f"the synthesized model still has free choices: "
                           f"{', '.join(i.name for i in left)}")
    report = analyse_system(again, AnalysisConfig(sensitivity=False, advice=False))
    reqs = check_requirements(again, report)
    app_rep = next(x for x in report.applications if x.name == app_name)
    bad = [f for f in report.verdict.reasons if f.application == app_name]
    req = next(r for r in reqs if r.application == app_name)
    if bad or not req.holds:
        raise Disagreement(f"the exact analysis rejects the synthesized model: "
                           f"{len(bad)} verdict reason(s), constraints hold: {req.holds}")
    del app_rep
    return again, report, reqs


# --- parameters ---------------------------------------------------------------------------


def _is_rational(v: Any) -> bool:
    return bool(z3.is_rational_value(v) or z3.is_int_value(v))


def _frac(v: Any) -> Fraction:
    if z3.is_int_value(v):
        return Fraction(v.as_long())
    return Fraction(v.numerator_as_long(), v.denominator_as_long())


def _parameters(search: Any, outcome: SearchOutcome
                ) -> tuple[dict[str, Fraction], dict[str, Any], list[str]]:
    """Exact rational values of the parameters for the verified proposal: the
    sub-problem's values when rational, else the simplest verified rational near them
    (just below an irrational maximum, just above an irrational minimum)."""
    prob: Problem = search.prob
    if not prob.parameters:
        return {}, {}, []
    oracle = search.oracle
    inner = oracle.inner
    chk = outcome.check
    assert chk is not None
    periods = {p: chk.assignment.periods.get(p) or prob.fixed_period(p) or 0
               for p in prob.members}
    f, _ = inner.formula(oracle.query(chk, periods))
    s = inner.solver()
    s.add(f)
    imodel = chk.inner_model
    if imodel is None:
        s.add(oracle.inner_extra)
        if s.check() != z3.sat:
            raise Disagreement("the verified proposal's parameter constraints fail")
        imodel = s.model()
    direction = {o.param: o.kind for o in search.opts.objectives if o.param}
    pinned = {o.param: st.value for o, st in zip(search.opts.objectives, outcome.stages,
                                                    strict=True) if o.param}
    params: dict[str, Fraction] = {}
    exact: dict[str, Any] = {}
    notes: list[str] = []
    for par in prob.parameters:
        var = inner.params[par.name]
        v = pinned.get(par.name)
        if v is None:
            v = imodel.eval(var, model_completion=True)
        exact[par.name] = v
        step = prob.parameter_bounds[par.name][2]
        if _is_rational(v):
            params[par.name] = _frac(v)
        else:
            r = _rational_near(s, var, v, direction.get(par.name), step)
            if r is None:
                raise SynthesisError(f"parameter '{par.name}': no rational value satisfies "
                                     f"the constraints (only the irrational {v.sexpr()})")
            params[par.name] = r
            notes.append(f"{par.name}: the exact value is irrational "
                         f"({v.as_decimal(12)}); the model uses the rational {r} "
                         f"({float(r):.9g}), verified")
        s.add(var == _q(params[par.name]))
        if s.check() != z3.sat:
            raise Disagreement(f"parameter '{par.name}' = {params[par.name]}: the constraints "
                               f"do not hold although they were verified")
    return params, exact, notes


def _q(f: Fraction) -> Any:
    return z3.RealVal(f"{f.numerator}/{f.denominator}")


def _rational_near(s: Any, var: Any, v: Any, direction: str | None,
                   step: Fraction | None) -> Fraction | None:
    """A decimal near the algebraic ``v`` that keeps ``s`` satisfiable: the simplest one
    for a free parameter, one within 10^-6 (relative) below a maximum or above a minimum."""
    approx0 = v.approx(3)
    size = abs(Fraction(approx0.numerator_as_long(), approx0.denominator_as_long()))
    first = 1 if direction is None else 6 + max(0, len(str(int(size))) - 1)
    for digits in range(first, 40):
        approx = v.approx(digits + 2)
        a = Fraction(approx.numerator_as_long(), approx.denominator_as_long())
        scale = Fraction(10) ** digits
        lower = Fraction(int((a * scale).__floor__()) - 1, 1) / scale
        cands = [lower + Fraction(k) / scale for k in range(0, 4)]
        if direction == "max":
            cands = [c for c in cands if z3.is_true(z3.simplify(_q(c) < v))]
            cands.sort(reverse=True)
        elif direction == "min":
            cands = [c for c in cands if z3.is_true(z3.simplify(_q(c) > v))]
            cands.sort()
        for c in cands:
            s.push()
            s.add(var == _q(c))
            ok = s.check() == z3.sat
            s.pop()
            if ok:
                return c
    return None


# --- objective values ---------------------------------------------------------------------


def _values(outcome: SearchOutcome, params: dict[str, Fraction] | None) -> list[ObjectiveValue]:
    out = []
    for st in outcome.stages:
        v = st.value
        value = _frac(v) if v is not None and _is_rational(v) else None
        exact = None if v is None else (str(value) if value is not None else v.sexpr())
        dec = None
        if v is not None:
            dec = v.as_decimal(15).rstrip("?") + "..." if not _is_rational(v) \
                else _decimal(value)
        achieved = value
        if st.objective.param and params is not None:
            achieved = params.get(st.objective.param)
        poly = index = None
        if v is not None and not _is_rational(v) and hasattr(v, "poly"):
            poly = tuple(int(str(c).split(".")[0]) for c in v.poly())
            index = int(v.index())
        out.append(ObjectiveValue(st.objective, value, exact, dec, st.optimal, achieved,
                                  poly, index))
    return out


def _decimal(f: Fraction | None) -> str | None:
    if f is None:
        return None
    from metah_py.lang.quantities import exact_decimal

    d = exact_decimal(f)
    return d if d is not None else f"{float(f):.15g}"


def _check_objectives(prob: Problem, sysd: System, report: SystemReport,
                      values: list[ObjectiveValue], a: Assignment, opts: SearchOptions) -> None:
    """Recompute each objective from the determined model and compare."""
    procs = sysd.process_map()
    app = next(x for x in sysd.applications if x.name == prob.app.name)
    app_rep = next(x for x in report.applications if x.name == prob.app.name)
    for ov in values:
        if ov.value is None:
            continue
        kind = ov.objective.kind
        if kind == "max-rate":
            got = sum((opts.weights.get(p, Fraction(1)) * (procs[p].period_ns or 0)
                       for p in prob.free_period if p in app.processes), Fraction(0))
        elif kind == "max-quality":
            got = sum((o.quality for c in prob.app.choices for o in c.options
                       if a.options.get(c.name) == o.name), Fraction(0))
        elif kind == "min-utilization":
            got = max((p.utilization.utilization for m in app_rep.modes
                       for p in m.processors), default=Fraction(0))
        elif kind == "max-slack":
            got = min((Fraction(pr.deadline_ns - (pr.response_time_ns or 0), pr.deadline_ns)
                       for m in app_rep.modes for cpu in m.processors
                       for pr in cpu.processes), default=Fraction(1))
        else:
            continue
        if got != ov.value:
            raise Disagreement(f"objective {ov.objective.text}: the search believes "
                               f"{ov.value}, the synthesized model has {got}")


def cuts_of(result: Result) -> list[Cut]:
    return result.search.cuts
