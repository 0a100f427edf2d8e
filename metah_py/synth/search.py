"""The search: Z3 proposes, the exact analysis decides (counterexample-guided).

Each objective (lexicographically, in the order given) is a *stage*. A stage asks Z3 for
the best assignment of its *relaxation* (everything Z3 knows: domains, constraints,
choices, and every cut learnt so far). The oracle (:mod:`metah_py.synth.oracle`) judges
the proposal with the exact analysis; a refuted proposal adds its cuts and lemmas and Z3
is asked again. Because every cut excludes only assignments the analysis proved
infeasible, the relaxation always contains every feasible assignment, so:

* a verified proposal that is optimal for the relaxation is optimal (status
  ``optimal``), and Z3's answer "unsatisfiable" proves there is no feasible assignment
  (status ``infeasible``);
* when the budget (:mod:`metah_py.synth.budget`: counted work, and the wall clock as
  the outer limit) runs out, the best verified assignment is returned as ``feasible``
  (or ``unknown`` without one); a heuristic (:mod:`metah_py.synth.heuristic`) provides
  an early incumbent and the bound Z3 must beat.

The stage's optimum is pinned (``objective == value``) before the next stage starts. A
parameter objective (``max:speed``) may have an irrational optimum: Z3 returns it as an
algebraic number; optimality is proved by "no relaxed assignment exceeds it" and the
assignment carries a verified rational just below it.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass, field
from fractions import Fraction
from typing import Any

import z3

from metah_py.synth.budget import Budget
from metah_py.synth.determine import Assignment
from metah_py.synth.encode import Encoding, Tagged, q
from metah_py.synth.oracle import Check, Cut, Disagreement, Oracle
from metah_py.synth.problem import Problem, SynthesisError

__all__ = [
    "Objective",
    "Progress",
    "SearchOptions",
    "SearchOutcome",
    "Stage",
    "parse_objectives",
    "run_search",
]

LINEAR = ("max-rate", "min-utilization", "max-slack", "max-quality")


@dataclass(frozen=True, slots=True)
class Objective:
    kind: str
    """``max-rate``, ``min-utilization``, ``max-slack``, ``max-quality``, ``max`` or
    ``min`` (a parameter)."""
    param: str | None = None

    @property
    def text(self) -> str:
        return f"{self.kind}:{self.param}" if self.param else self.kind

    @property
    def maximise(self) -> bool:
        return self.kind in ("max-slack", "max-quality", "max")


def parse_objectives(text: str | None, prob: Problem) -> list[Objective]:
    """``max-quality,max-rate`` -> objectives; the default is ``max-quality,max-rate``
    with choices and ``max-rate`` without. :class:`SynthesisError` for unknown ones."""
    if not text:
        out = [Objective("max-quality")] if prob.app.choices else []
        if prob.free_period or not out:
            out.append(Objective("max-rate"))
        return out
    out = []
    params = {p.name for p in prob.parameters}
    for part in (x.strip() for x in text.split(",")):
        if part in LINEAR:
            out.append(Objective(part))
        elif part.startswith(("max:", "min:")):
            name = part[4:]
            if name not in params:
                known = ", ".join(sorted(params)) or "none"
                raise SynthesisError(f"objective '{part}': '{name}' is not a parameter of "
                                     f"application '{prob.app.name}' (parameters: {known})")
            out.append(Objective(part[:3], name))
        else:
            raise SynthesisError(f"unknown objective '{part}' (max-rate, min-utilization, "
                                 f"max-slack, max-quality, max:PARAM, min:PARAM, or several "
                                 f"separated by commas)")
    for o in out:
        if o.kind in ("min-utilization", "max-slack"):
            bad = [p for p, d in prob.free_period.items() if not d.finite
                   and (o.kind == "min-utilization" or prob.explicit_deadline(p) is None)]
            if bad:
                raise SynthesisError(
                    f"objective '{o.kind}' needs finite period choices (the objective is "
                    f"not linear in a period that ranges over every ns): give "
                    f"{', '.join(bad)} a 'step' or 'one of (...)'")
    return out


@dataclass(frozen=True, slots=True)
class Progress:
    stage: str
    iterations: int
    cuts: int
    elapsed_s: float
    best: str | None


@dataclass
class SearchOptions:
    objectives: list[Objective]
    timeout_s: float | None = 60.0
    """Wall-clock limit (``None``: none); the outcome then depends on the machine."""
    weights: dict[str, Fraction] = field(default_factory=dict)
    progress: Callable[[Progress], None] | None = None
    incumbent: Assignment | None = None
    """A verified assignment found by the heuristic (the bound Z3 must beat)."""
    work: int | None = None
    """Counted work limit (Z3 resource units, :mod:`metah_py.synth.budget`)."""
    budget: Budget | None = None
    """The budget to spend (a share of an enclosing one); overrides the two limits."""


@dataclass
class Stage:
    objective: Objective
    value: Any = None
    """Z3 numeral of the optimum (rational or algebraic); ``None`` if not reached."""
    optimal: bool = False


@dataclass
class SearchOutcome:
    status: str
    check: Check | None
    model: Any
    stages: list[Stage]
    cuts: list[Cut]
    base: list[Tagged]
    iterations: int
    elapsed_s: float
    parameters: dict[str, Fraction] = field(default_factory=dict)
    exact_parameters: dict[str, Any] = field(default_factory=dict)
    message: str = ""
    heuristic: bool = False
    """The sensitivity-guided descent gave the first verified assignment."""
    work: int = 0
    """Work spent (Z3 resource units plus the exact analysis' charge)."""
    stopped_by: str | None = None
    """``work`` or ``time`` when a limit ended the search before its proof."""


class _Search:
    def __init__(self, prob: Problem, opts: SearchOptions) -> None:
        self.prob = prob
        self.opts = opts
        needs_r = prob.needs_responses() or any(o.kind == "max-slack" for o in opts.objectives)
        self.enc = Encoding(prob, responses=needs_r)
        self.oracle = Oracle(prob, self.enc)
        if not any(o.kind == "max-slack" for o in opts.objectives):
            self.oracle.used_responses = prob.uses_responses()
        self.base = self.enc.base() + self._facts()
        self.cuts: list[Cut] = []
        self.bound_cuts = 0  # bound cuts of parameter stages (stage-local, not in cuts)
        self.lemmas: list[Any] = []
        self.pins: list[Any] = []
        self.start = time.monotonic()
        self.budget = opts.budget if opts.budget is not None else Budget(opts.work,
                                                                          opts.timeout_s)
        self.oracle.use(self.budget)
        self.iterations = 0
        self.best: Check | None = None
        self.best_model: Any = None
        self.last_progress = 0.0
        self.heuristic_used = False

    # --- helpers ------------------------------------------------------------------------

    def _facts(self) -> list[Tagged]:
        """Necessary conditions, tracked per processor: utilization at most 1 and no job
        longer than its deadline (they only speed the search up)."""
        prob, enc = self.prob, self.enc
        out = []
        for m in prob.modes:
            for cpu in prob.cpu_names():
                on = prob.on_cpu(cpu, m.name)
                terms = []
                finite = True
                for p in on:
                    out.append(Tagged(f"util:{m.name}:{cpu}",
                                      z3.Implies(enc.pres(p, m.name),
                                                 enc.cost(p, m.name) <= enc.deadline(p))))
                    vals = self._values(p)
                    if vals is None:
                        finite = False
                        continue
                    cost = prob.cost[(p, m.name)]
                    for v in vals:
                        u = q(Fraction(cost.base, v)) + z3.Sum(
                            [z3.If(enc.cond(c), q(Fraction(d, v)), q(0)) for c, d in cost.terms]
                        ) if cost.terms else q(Fraction(cost.base, v))
                        terms.append(z3.If(z3.And(enc.pres(p, m.name), enc.T[p] == v), u, q(0)))
                if finite and terms:
                    out.append(Tagged(f"util:{m.name}:{cpu}", z3.Sum(terms) <= 1))
                if prob.policy(cpu).is_fixed_priority:
                    # a job completes no earlier than its cost plus one job of every
                    # higher-priority process (the first step of the response iteration)
                    for i in on:
                        busy = [z3.If(z3.And(enc.pres(j, m.name), enc.hp(j, i)),
                                      enc.cost(j, m.name), z3.IntVal(0))
                                for j in on if j != i]
                        out.append(Tagged(f"util:{m.name}:{cpu}", z3.Implies(
                            enc.pres(i, m.name),
                            enc.cost(i, m.name) + z3.Sum(busy) <= enc.deadline(i))))
        return out

    def _values(self, p: str) -> tuple[int, ...] | None:
        dom = self.prob.period_domain(p)
        if dom is None:
            return (self.prob.fixed_period(p) or 1,)
        if not dom.finite or dom.size() > 2000:
            return None
        return dom.enumerate()

    def expired(self) -> bool:
        return self.budget.expired()

    def progress(self, stage: str) -> None:
        if self.opts.progress is None:
            return
        now = time.monotonic()
        if now - self.last_progress < 0.5:
            return
        self.last_progress = now
        best = None
        self.opts.progress(Progress(stage, self.iterations, len(self.cuts) + self.bound_cuts,
                                    now - self.start, best))

    def solver(self, kind: str) -> Any:
        s = z3.Optimize() if kind == "opt" else z3.Solver()
        for t in self.base:
            s.add(t.expr)
        for c in self.cuts:
            s.add(c.expr)
        for lemma in self.lemmas:
            s.add(lemma)
        for p in self.pins:
            s.add(p)
        return s

    def learn(self, chk: Check, *solvers: Any) -> None:
        self.cuts.extend(chk.cuts)
        self.lemmas.extend(chk.lemmas)
        for s in solvers:
            for c in chk.cuts:
                s.add(c.expr)
            for lemma in chk.lemmas:
                s.add(lemma)
        if chk.ok is False and not chk.cuts and not chk.lemmas:
            raise Disagreement(f"a refuted proposal taught the search nothing: "
                               f"{'; '.join(chk.failures)}")

    # --- objectives ---------------------------------------------------------------------

    def term(self, o: Objective) -> Any:
        prob, enc = self.prob, self.enc
        if o.kind == "feasibility":
            return q(0)
        if o.kind == "max-rate":
            parts = [z3.If(enc.present(p), q(self.opts.weights.get(p, Fraction(1)))
                           * z3.ToReal(enc.T[p]), q(0)) for p in prob.free_period]
            return z3.Sum(parts) if parts else q(0)
        if o.kind == "max-quality":
            parts = [z3.If(enc.sel[(c.name, opt.name)], q(opt.quality), q(0))
                     for c in prob.app.choices for opt in c.options]
            return z3.Sum(parts) if parts else q(0)
        if o.kind == "min-utilization":
            u = z3.Real("objective|utilization")
            for m in prob.modes:
                for cpu in prob.cpu_names():
                    terms = []
                    for p in prob.on_cpu(cpu, m.name):
                        vals = self._values(p)
                        assert vals is not None
                        cost = prob.cost[(p, m.name)]
                        for v in vals:
                            x = q(Fraction(cost.base, v)) + z3.Sum(
                                [z3.If(enc.cond(c), q(Fraction(d, v)), q(0))
                                 for c, d in cost.terms]) if cost.terms \
                                else q(Fraction(cost.base, v))
                            terms.append(z3.If(z3.And(enc.pres(p, m.name), enc.T[p] == v),
                                               x, q(0)))
                    if terms:
                        self.pins.append(u >= z3.Sum(terms))
            return u
        assert o.kind == "max-slack"
        s = z3.Real("objective|slack")
        for (p, mode), r in enc.R.items():
            d_fixed = prob.explicit_deadline(p)
            pres = enc.pres(p, mode)
            if d_fixed is not None:
                self.pins.append(z3.Implies(pres, s * d_fixed <= d_fixed - z3.ToReal(r)))
                continue
            vals = self._values(p)
            assert vals is not None
            for v in vals:
                self.pins.append(z3.Implies(z3.And(pres, enc.T[p] == v),
                                            s * v <= v - z3.ToReal(r)))
        self.pins.append(s <= 1)
        return s

    # --- stages -------------------------------------------------------------------------

    def run(self) -> SearchOutcome:
        stages = [Stage(o) for o in self.opts.objectives]
        status = "optimal"
        incumbent = self.incumbent()
        for k, st in enumerate(stages):
            if st.objective.param is not None:
                result = self.param_stage(st, first=k == 0)
            else:
                start = None
                if k == 0 and incumbent is not None:
                    start = q(self.max_rate_value(incumbent))
                    self.best, self.best_model = incumbent, None
                result = self.stage(st, self.term(st.objective), first=k == 0, start=start)
            if result == "infeasible":
                return self.outcome("infeasible", stages)
            if result != "optimal":
                status = result
                break
        if self.best is None:
            return self.outcome("unknown", stages)
        return self.outcome(status, stages)

    def outcome(self, status: str, stages: list[Stage]) -> SearchOutcome:
        return SearchOutcome(status, self.best, self.best_model, stages, self.cuts, self.base,
                             self.iterations, time.monotonic() - self.start,
                             heuristic=self.heuristic_used, work=self.budget.used,
                             stopped_by=self.budget.stopped_by
                             if status in ("feasible", "unknown") else None)

    # --- the heuristic incumbent ------------------------------------------------------

    HEURISTIC_FROM = 10
    """Free periods from which the descent runs first (below it Z3 alone is faster)."""

    def incumbent(self) -> Check | None:
        """For ``max-rate`` on larger problems: a verified assignment from the
        sensitivity-guided descent (:mod:`metah_py.synth.heuristic`), within a quarter of
        the budget."""
        objs = self.opts.objectives
        if not objs or objs[0].kind != "max-rate" \
                or len(self.prob.free_period) < self.HEURISTIC_FROM \
                or self.prob.free_priority_cpus:
            return None
        from metah_py.synth.heuristic import descend

        part = self.budget.share(0.25)
        old = self.oracle.use(part)
        try:
            chk = descend(self.prob, self.oracle, self.opts.weights, part,
                          lambda: self.progress(f"{objs[0].text} (heuristic start)"))
        finally:
            self.oracle.use(old)
        self.heuristic_used = chk is not None
        if chk is not None:
            self.lemmas.extend(chk.lemmas)
        return chk

    def max_rate_value(self, chk: Check) -> Fraction:
        return sum((self.opts.weights.get(p, Fraction(1)) * v
                    for p, v in chk.assignment.periods.items()
                    if p in self.prob.free_period), Fraction(0))

    def stage(self, st: Stage, term: Any, *, first: bool, start: Any = None) -> str:
        """``optimal``, ``feasible`` (time ran out with a verified assignment),
        ``unknown`` or ``infeasible``.

        Z3's ``Optimize`` proposes the relaxation's optimum; after a verified proposal a
        plain ``Solver`` is asked for any relaxed assignment strictly better: "unsat"
        proves optimality, a model is the next proposal."""
        feasibility = st.objective.kind == "feasibility"
        opt = self.solver("plain" if feasibility else "opt")
        proof = self.solver("plain")
        maximise = st.objective.maximise
        best_value: Any = start  # a verified incumbent's value, if any
        if feasibility:
            pass
        elif maximise:
            opt.maximize(term)
        else:
            opt.minimize(term)
        model: Any = None
        # With a verified incumbent (the heuristic's), the loop goes top-down at once: a
        # plain Solver asked for anything strictly better (cheap, where Optimize over many
        # cuts gets slow); without one, Optimize proposes the relaxation's optimum.
        while True:
            if self.expired():
                return self._give_up(st, term, best_value)
            if best_value is None:
                r = self.budget.check(opt)
                if r == z3.unknown and not self.expired():
                    r = self.budget.check(proof)  # Optimize gave up (non-linear): any
                    model = proof.model() if r == z3.sat else None
                else:
                    model = opt.model() if r == z3.sat else None
            else:
                proof.push()
                proof.add(term > best_value if maximise else term < best_value)
                r = self.budget.check(proof)
                model = proof.model() if r == z3.sat else None
                proof.pop()
            self.iterations += 1
            self.progress(st.objective.text)
            if r == z3.unsat:
                if best_value is None:
                    if first:
                        return "infeasible"
                    raise Disagreement(f"stage {st.objective.text}: no assignment although "
                                       f"the previous stage verified one")
                st.value, st.optimal = best_value, True
                self.pins.append(term == best_value)
                return "optimal"
            if r != z3.sat:
                return self._give_up(st, term, best_value)
            chk = self.oracle.check(model)
            if chk.undecided:
                return self._give_up(st, term, best_value)
            if not chk.ok:
                self.learn(chk, opt, proof)
                continue
            value = model.eval(term, model_completion=True)
            if best_value is not None and not _better(value, best_value, maximise):
                raise Disagreement(f"stage {st.objective.text}: a strictly better proposal "
                                   f"is not better ({value} vs {best_value})")
            self.best, self.best_model = chk, model
            best_value = value
            if feasibility:
                st.value, st.optimal = value, True
                return "optimal"

    def param_stage(self, st: Stage, *, first: bool) -> str:
        """Optimise a parameter: the parameter lives in the sub-problem
        (:mod:`metah_py.synth.inner`), so every verified proposal gets its exact optimum
        there, and then a *bound cut* excludes every proposal (a box around it) whose
        optimum cannot beat the best one. "No proposal left" proves the best optimal."""
        assert st.objective.param is not None
        param = st.objective.param
        maximise = st.objective.maximise
        inner = self.oracle.inner
        var = inner.params[param]
        s = self.solver("plain")
        best: Any = None
        # Guidance only (correctness comes from the cuts): once a bound cut shows that
        # longer (shorter) values of a period cannot beat the best, ask Z3 for the
        # shortest (longest) such period first.
        prefer: dict[str, int] = {}
        guided: Any = None
        # Bound cuts say "nothing in this box beats the best value": true for this stage
        # only. They also exclude the boxes that attain the best value, which the next
        # stage (the parameter pinned to it) must still reach, so they stay out of
        # self.cuts (every later solver's constraints) and live in this stage's solvers.
        bounds: list[Cut] = []
        while True:
            if self.expired():
                return self._give_up_param(st, best, var)
            solver = guided if guided is not None else s
            r = self.budget.check(solver)
            self.iterations += 1
            self.progress(st.objective.text)
            if r == z3.unsat:
                if best is None:
                    if first:
                        return "infeasible"
                    raise Disagreement(f"stage {st.objective.text}: no assignment although "
                                       f"the previous stage verified one")
                st.value, st.optimal = best, True
                self.oracle.inner_extra.append(var == best)
                return "optimal"
            if r != z3.sat:
                return self._give_up_param(st, best, var)
            model = solver.model()
            chk = self.oracle.check(model)
            if chk.undecided:
                return self._give_up_param(st, best, var)
            if not chk.ok:
                self.learn(chk, s, *([guided] if guided is not None else []))
                continue
            periods = {p: model.eval(self.enc.T[p], model_completion=True).as_long()
                       for p in self.prob.members}
            query = self.oracle.query(chk, periods)
            value, imodel = inner.maximise(query, param, maximise)
            if isinstance(value, str) or value is None:
                return self._give_up_param(st, best, var)
            if best is None or _better(value, best, maximise):
                best = value
                chk.inner_model = imodel
                self.best, self.best_model = chk, model
            bound = [var > best if maximise else var < best, *self.oracle.inner_extra]
            cut = self.oracle.nogood(chk, periods, bound, "bound")
            bounds.append(cut)
            self.bound_cuts += 1
            s.add(cut.expr)
            if guided is not None:
                guided.add(cut.expr)
            changed = False
            for p, (lo, hi) in (cut.box or {}).items():
                dom = self.prob.period_domain(p)
                if dom is None or p in prefer:
                    continue
                if hi >= dom.maximum and lo > dom.minimum:
                    prefer[p], changed = -1, True
                elif lo <= dom.minimum and hi < dom.maximum:
                    prefer[p], changed = 1, True
            if changed:
                guided = self.solver("opt")
                for b in bounds:
                    guided.add(b.expr)
                guided.minimize(z3.Sum([-z3.ToReal(self.enc.T[p]) if d > 0
                                        else z3.ToReal(self.enc.T[p])
                                        for p, d in prefer.items()]))

    def _give_up_param(self, st: Stage, best: Any, var: Any) -> str:
        self.budget.gave_up = True
        if best is not None:
            st.value = best
            self.oracle.inner_extra.append(var == best)
        return "feasible" if self.best is not None else "unknown"

    def _give_up(self, st: Stage, term: Any, best_value: Any) -> str:
        self.budget.gave_up = True
        if best_value is not None:
            st.value = best_value
            self.pins.append(term == best_value)
        return "feasible" if self.best is not None else "unknown"


def _better(a: Any, b: Any, maximise: bool) -> bool:
    return bool(z3.is_true(z3.simplify(a > b if maximise else a < b)))


def run_search(prob: Problem, opts: SearchOptions) -> tuple[SearchOutcome, _Search]:
    search = _Search(prob, opts)
    return search.run(), search
