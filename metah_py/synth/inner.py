"""The parameter sub-problem: constraints with parameters (or non-linear in periods),
decided exactly for one proposal of the main search.

The main encoding (:mod:`metah_py.synth.encode`) stays linear over integers, where Z3 is
complete. For a proposal (periods, options, and the response times the analysis
computed), what remains is a conjunction of polynomial constraints over the real
parameters: non-linear real arithmetic, which Z3 decides completely (nlsat, Jovanović &
de Moura 2012) and in which it represents irrational optima exactly, as algebraic numbers.

When the sub-problem fails for a proposal, the search learns a *no-good*: the proposal's
values of the periods, responses and options the constraints use cannot work. Periods
are generalised to intervals proved hopeless at once: the constraint system is solved
with the period as a real variable ranging over the interval (a real relaxation of the
integer periods, so "unsatisfiable" is a proof for every integer in it).
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import z3

from metah_py.lang.quantities import UNITS
from metah_py.model.synth import Attr, BinOp, Constraint, Expr, Name, Neg, Num, Pow
from metah_py.synth.budget import Budget
from metah_py.synth.encode import q
from metah_py.synth.expr import NS_PER_S, attrs_used
from metah_py.synth.problem import Problem, cond_holds

__all__ = ["Inner", "Query"]


@dataclass(frozen=True, slots=True)
class Query:
    """One proposal's data for the sub-problem."""

    periods: Mapping[str, int]
    options: Mapping[str, str]
    responses: Mapping[tuple[str, str], int | None]
    intervals: Mapping[str, tuple[int, int]] | None = None
    """Periods to treat as real variables over ``[lo, hi]`` ns (generalisation)."""


class Inner:
    def __init__(self, prob: Problem) -> None:
        self.prob = prob
        self.params = {p.name: z3.Real(f"par|{p.name}") for p in prob.parameters}
        self.steps: dict[str, Any] = {}
        for p in prob.parameters:
            if prob.parameter_bounds[p.name][2] is not None:
                self.steps[p.name] = z3.Int(f"parstep|{p.name}")
        self.uses = {p for c in prob.inner for p, _ in attrs_used(c.left) | attrs_used(c.right)}
        self.budget = Budget()
        """What Z3 may spend here (the search's budget, set by the search)."""

    @property
    def active(self) -> bool:
        return bool(self.prob.inner) or bool(self.prob.parameters)

    def periods_used(self) -> set[str]:
        return {p for c in self.prob.inner for p, a in attrs_used(c.left) | attrs_used(c.right)
                if a in ("period", "deadline")}

    def responses_used(self) -> set[str]:
        return {p for c in self.prob.inner for p, a in attrs_used(c.left) | attrs_used(c.right)
                if a == "response"}

    def bounds(self) -> list[Any]:
        out = []
        for p in self.prob.parameters:
            v = self.params[p.name]
            lo, hi, st = self.prob.parameter_bounds[p.name]
            out += [v >= q(lo), v <= q(hi)]
            if st is not None:
                k = self.steps[p.name]
                out += [k >= 0, v == q(lo) + q(st) * z3.ToReal(k)]
        return out

    def formula(self, query: Query, *, bounds: bool = True) -> tuple[Any, dict[str, Any]]:
        """The sub-problem of ``query`` and the real variables of its interval periods
        (``bounds=False``: the constraints only, without the parameters' bounds and
        steps)."""
        prob = self.prob
        tvars: dict[str, Any] = {}
        parts = list(self.bounds()) if bounds else []
        for name, (lo, hi) in (query.intervals or {}).items():
            t = z3.Real(f"Treal|{name}")
            tvars[name] = t
            parts += [t >= q(Fraction(lo, NS_PER_S)), t <= q(Fraction(hi, NS_PER_S))]
        for c in prob.inner:
            used = attrs_used(c.left) | attrs_used(c.right)
            if not all(prob.is_present(p, query.options) for p, _ in used):
                continue  # the constraint leaves with an unchosen option
            resp = sorted({p for p, a in used if a == "response"})
            modes: list[str | None] = [None]
            if resp:
                modes = [m.name for m in prob.modes
                         if all(cond_holds(prob.presence[(p, m.name)], query.options)
                                for p in resp)]
            for mode in modes:
                parts.append(self._constraint(c, mode, query, tvars))
        return z3.And(parts), tvars

    def _constraint(self, c: Constraint, mode: str | None, query: Query,
                    tvars: dict[str, Any]) -> Any:
        prob = self.prob
        side: list[Any] = []

        def period(p: str) -> Any:
            if p in tvars:
                return tvars[p]
            return q(Fraction(query.periods[p], NS_PER_S))

        def go(x: Expr) -> Any:
            if isinstance(x, Num):
                return q(x.value)
            if isinstance(x, Name):
                if x.name in prob.constants:
                    return q(prob.constants[x.name])
                if x.name in self.params:
                    return self.params[x.name]
                return q(UNITS[x.name][0])
            if isinstance(x, Attr):
                if x.attr == "period":
                    return period(x.process)
                if x.attr == "deadline":
                    d = prob.explicit_deadline(x.process)
                    return period(x.process) if d is None else q(Fraction(d, NS_PER_S))
                assert mode is not None
                r = query.responses.get((x.process, mode))
                if r is None:
                    side.append(z3.BoolVal(False))  # unbounded: the constraint fails
                    return q(0)
                return q(Fraction(r, NS_PER_S))
            if isinstance(x, Neg):
                return -go(x.operand)
            if isinstance(x, Pow):
                b = go(x.base)
                out = q(1)
                for _ in range(abs(x.exponent)):
                    out = out * b
                if x.exponent < 0:
                    side.append(b != 0)
                    return 1 / out
                return out
            assert isinstance(x, BinOp)
            a, b = go(x.left), go(x.right)
            if x.op == "+":
                return a + b
            if x.op == "-":
                return a - b
            if x.op == "*":
                return a * b
            side.append(b != 0)
            return a / b

        left, right = go(c.left), go(c.right)
        rel = {">=": left >= right, "<=": left <= right, ">": left > right,
               "<": left < right, "==": left == right}[c.op]
        return z3.And(*side, rel)

    def solver(self) -> Any:
        if self.steps:
            return z3.Solver()
        return z3.SolverFor("QF_NRA")

    def check(self, query: Query, extra: list[Any] | None = None) -> tuple[Any, Any]:
        """``(sat | unsat | unknown, model)``."""
        f, _ = self.formula(query)
        s = self.solver()
        s.add(f)
        for e in extra or ():
            s.add(e)
        r = self.budget.check(s)
        return r, (s.model() if r == z3.sat else None)

    def group(self, param: str) -> set[str]:
        """The parameters that share a constraint with ``param`` (transitively)."""
        from metah_py.synth.expr import names_used

        sets = [names_used(c.left) | names_used(c.right) for c in self.prob.inner]
        out = {param}
        changed = True
        while changed:
            changed = False
            for used in sets:
                ps = {x for x in used if x in self.params}
                if ps & out and not ps <= out:
                    out |= ps
                    changed = True
        return out

    def _boundaries(self, query: Query, param: str) -> list[Any]:
        """``left - right`` of every constraint instance, as Z3 terms in the parameter
        (not of the bounds: they are candidates anyway, and a step's equation
        ``v == lo + k * step`` has a root at every real ``v``)."""
        f, _ = self.formula(query, bounds=False)
        out = []
        stack = [f]
        while stack:
            e = stack.pop()
            if z3.is_and(e) or z3.is_or(e) or z3.is_not(e):
                stack.extend(e.children())
            elif z3.is_app(e) and e.num_args() == 2 and (
                    z3.is_le(e) or z3.is_lt(e) or z3.is_ge(e) or z3.is_gt(e) or z3.is_eq(e)):
                a, b = e.children()
                if z3.is_arith(a):
                    out.append(a - b)
        return out

    def sup(self, query: Query, param: str, maximise: bool) -> tuple[Any, Any]:
        """The exact supremum (infimum) of ``param`` when no other parameter shares its
        constraints: the feasible set is a finite union of intervals whose ends are the
        bounds or real roots of the constraints' sides, so the optimum is the best such
        point that is feasible (or the end of a feasible open interval). ``(value, model)``,
        ``(None, None)`` if infeasible, ``("unknown", None)`` otherwise."""
        v = self.params[param]
        f, _ = self.formula(query)
        feas = self.solver()
        feas.add(f)
        r0 = self.budget.check(feas)
        if r0 != z3.sat:
            return (None, None) if r0 == z3.unsat else ("unknown", None)
        lo, hi, _ = self.prob.parameter_bounds[param]
        cands: list[Any] = [q(lo), q(hi)]
        roots = z3.SolverFor("QF_NRA")
        sides = [d for d in self._boundaries(query, param)]
        roots.add(v >= q(lo), v <= q(hi), z3.Or([d == 0 for d in sides]) if sides
                  else z3.BoolVal(False))
        for _ in range(256):
            rr = self.budget.check(roots)
            if rr == z3.unknown:
                return "unknown", None
            if rr != z3.sat:
                break
            r = roots.model().eval(v, model_completion=True)
            cands.append(r)
            roots.add(v != r)
        else:
            return "unknown", None
        step = self.prob.parameter_bounds[param][2]
        if step is not None:
            return self._best_step(cands, lo, hi, step, maximise, feas, v)
        ordered = _sort(cands)

        def feasible_at(x: Any) -> Any:
            feas.push()
            feas.add(v == x)
            r = self.budget.check(feas)
            m = feas.model() if r == z3.sat else None
            feas.pop()
            return m

        order = ordered if not maximise else list(reversed(ordered))
        for i, c in enumerate(order):
            if self.budget.expired():
                return "unknown", None
            m = feasible_at(c)
            if m is not None:
                return c, m
            if i + 1 < len(order):
                mid = _between(c, order[i + 1])
                m = feasible_at(mid)
                if m is not None:
                    return c, m  # the optimum is this end, not attained
        return None, None

    def _best_step(self, ends: list[Any], lo: Fraction, hi: Fraction, step: Fraction,
                   maximise: bool, feas: Any, v: Any) -> tuple[Any, Any]:
        """The best feasible value ``lo + k * step`` of a stepped parameter. The feasible
        set is a union of intervals whose ends are among ``ends``; the best step value
        of an interval is the last one before its upper end (first after its lower
        end), or the one next to it when the end itself is excluded: so the best step
        values next to every end, tried from the best down, contain the optimum."""
        count = int((hi - lo) // step)
        ks: set[int] = set()
        for c in ends:
            approx = c.approx(30) if hasattr(c, "approx") else c
            x = Fraction(approx.numerator_as_long(), approx.denominator_as_long()) \
                if z3.is_rational_value(approx) else Fraction(approx.as_long())
            k = int((x - lo) // step)
            ks.update(kk for kk in (k - 1, k, k + 1, k + 2) if 0 <= kk <= count)
        for k in sorted(ks, reverse=maximise):
            if self.budget.expired():
                return "unknown", None
            val = q(lo + k * step)
            feas.push()
            feas.add(v == val)
            r = self.budget.check(feas)
            m = feas.model() if r == z3.sat else None
            feas.pop()
            if r == z3.unknown:
                return "unknown", None
            if m is not None:
                return val, m
        return None, None

    def maximise(self, query: Query, param: str, maximise: bool) -> tuple[Any, Any]:
        if self.group(param) == {param}:
            return self.sup(query, param, maximise)
        return self._climb(query, param, maximise)

    def _climb(self, query: Query, param: str, maximise: bool) -> tuple[Any, Any]:
        """The exact optimum of ``param`` for ``query`` (``(value, model)``; ``value`` a Z3
        numeral, possibly algebraic), proved by "nothing beyond it"; ``(None, None)`` if
        infeasible, ``("unknown", None)`` if Z3 cannot decide."""
        f, _ = self.formula(query)
        v = self.params[param]
        opt = z3.Optimize()
        opt.add(f)
        if maximise:
            opt.maximize(v)
        else:
            opt.minimize(v)
        r = self.budget.check(opt)
        model = opt.model() if r == z3.sat else None
        if r == z3.unsat:
            return None, None
        s = self.solver()
        s.add(f)
        if model is None:  # Optimize gave up: take any feasible point
            if self.budget.expired():
                return "unknown", None
            r1 = self.budget.check(s)
            if r1 != z3.sat:
                return (None, None) if r1 == z3.unsat else ("unknown", None)
            model = s.model()
        best = model.eval(v, model_completion=True)
        for _ in range(64):  # climb until nothing is better (usually at once)
            s.push()
            s.add(v > best if maximise else v < best)
            r = self.budget.check(s)
            better = s.model() if r == z3.sat else None
            s.pop()
            if r == z3.unsat:
                return best, model
            if better is None:
                return "unknown", None
            model = better
            best = model.eval(v, model_completion=True)
        return "unknown", None


def _sort(xs: list[Any]) -> list[Any]:
    """Z3 numerals (rational or algebraic) in increasing order, duplicates removed."""
    import functools

    def cmp(a: Any, b: Any) -> int:
        if z3.is_true(z3.simplify(a < b)):
            return -1
        if z3.is_true(z3.simplify(a > b)):
            return 1
        return 0

    out: list[Any] = []
    for x in sorted(xs, key=functools.cmp_to_key(cmp)):
        if not out or cmp(out[-1], x) != 0:
            out.append(x)
    return out


def _between(a: Any, b: Any) -> Any:
    """A rational strictly between two Z3 numerals."""
    lo, hi = (a, b) if z3.is_true(z3.simplify(a < b)) else (b, a)
    for digits in range(2, 60):
        x = lo.approx(digits) if hasattr(lo, "approx") else lo
        y = hi.approx(digits) if hasattr(hi, "approx") else hi
        mid = z3.simplify((x + y) / 2)
        if z3.is_true(z3.simplify(z3.And(lo < mid, mid < hi))):
            return mid
    return z3.simplify((lo + hi) / 2)
