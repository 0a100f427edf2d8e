"""The Z3 encoding of a :class:`~metah_py.synth.problem.Problem`.

What Z3 knows exactly: period domains, choices, priorities, parameter bounds, constants,
``harmonic``, immediate connections, and every constraint (``P.response`` through one
integer variable per process and mode whose value only the analysis fixes, by lemmas).
What Z3 does *not* know is schedulability and flow latency: those are learnt from the
exact analysis as cuts (:mod:`metah_py.synth.cores`), each of which excludes only
assignments the analysis proved infeasible.

Every base assertion carries a *tag* naming what it encodes in the model (``period:P``,
``constraint:NAME``...), so that an unsatisfiable core can be told in source terms.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from fractions import Fraction
from typing import Any

import z3

from metah_py.lang.quantities import UNITS
from metah_py.model import Process, Scheduling
from metah_py.model.synth import Attr, BinOp, Constraint, Expr, Name, Neg, Num, Pow
from metah_py.synth.expr import NS_PER_S, attrs_used
from metah_py.synth.problem import FALSE, TRUE, Cond, Cost, Problem

__all__ = ["Encoding", "Tagged", "q"]


def q(x: Fraction | int) -> Any:
    """Exact Z3 rational."""
    f = Fraction(x)
    return z3.RealVal(f"{f.numerator}/{f.denominator}")


@dataclass(frozen=True, slots=True)
class Tagged:
    """A base assertion and what it stands for (``None``: structural, never in a core)."""

    tag: str | None
    expr: Any


class Encoding:
    """Z3 variables and base assertions of one problem."""

    def __init__(self, prob: Problem, *, responses: bool = False) -> None:
        self.prob = prob
        self.T: dict[str, Any] = {p: z3.Int(f"T|{p}") for p in prob.members}
        self.sel: dict[tuple[str, str], Any] = {
            (c.name, o.name): z3.Bool(f"opt|{c.name}|{o.name}")
            for c in prob.app.choices for o in c.options}
        self.prio: dict[str, Any] = {}
        for p in prob.members:
            cpu = prob.cpu_of[p]
            if cpu in prob.free_priority_cpus:
                proc = prob.procs[p]
                self.prio[p] = (z3.Int(f"prio|{p}") if proc.priority_free
                                else z3.IntVal(proc.priority or 0))
        self.params: dict[str, Any] = {}
        self.param_steps: dict[str, Any] = {}
        for par in prob.parameters:
            self.params[par.name] = z3.Real(f"par|{par.name}")
            if prob.parameter_bounds[par.name][2] is not None:
                self.param_steps[par.name] = z3.Int(f"parstep|{par.name}")
        self.consts = {name: z3.Real(f"const|{name}") for name in prob.constants}
        self.with_responses = responses or bool(prob.response_constraints) \
            or bool(prob.latency_flows)
        self._memo: dict[tuple[str, str, str], Any] = {}
        self.R: dict[tuple[str, str], Any] = {}
        self.inf: dict[tuple[str, str], Any] = {}
        if self.with_responses:
            for m in prob.modes:
                for p in prob.members:
                    if prob.presence[(p, m.name)] != FALSE:
                        self.R[(p, m.name)] = z3.Int(f"R|{p}|{m.name}")
                        self.inf[(p, m.name)] = z3.Bool(f"inf|{p}|{m.name}")

    # --- terms --------------------------------------------------------------------------

    def cond(self, c: Cond) -> Any:
        if c == TRUE:
            return z3.BoolVal(True)
        if c == FALSE:
            return z3.BoolVal(False)
        return z3.Or([z3.And([self.sel[lit] for lit in conj]) for conj in c])

    def pres(self, p: str, mode: str) -> Any:
        key = ("pres", p, mode)
        if key not in self._memo:
            self._memo[key] = self.cond(self.prob.presence[(p, mode)])
        return self._memo[key]

    def present(self, p: str) -> Any:
        """The process belongs to the application (its option, if any, is chosen)."""
        lit = self.prob.option_of.get(p)
        return z3.BoolVal(True) if lit is None else self.sel[lit]

    def cost(self, p: str, mode: str) -> Any:
        key = ("cost", p, mode)
        if key not in self._memo:
            self._memo[key] = self._cost(p, mode)
        return self._memo[key]

    def _cost(self, p: str, mode: str) -> Any:
        c: Cost = self.prob.cost[(p, mode)]
        return z3.IntVal(c.base) + z3.Sum([z3.If(self.cond(k), z3.IntVal(d), z3.IntVal(0))
                                           for k, d in c.terms]) if c.terms \
            else z3.IntVal(c.base)

    def deadline(self, p: str) -> Any:
        d = self.prob.explicit_deadline(p)
        return self.T[p] if d is None else z3.IntVal(d)

    def hp(self, j: str, i: str) -> Any:
        """``j`` has a higher priority than ``i`` (same processor, fixed priorities), with
        the tie rules of :func:`metah_py.analysis.taskset.priority_order`."""
        key = ("hp", j, i)
        if key not in self._memo:
            self._memo[key] = self._hp(j, i)
        return self._memo[key]

    def _hp(self, j: str, i: str) -> Any:
        prob = self.prob
        sched = prob.cpus[prob.cpu_of[i]].scheduling
        before = prob.members.index(j) < prob.members.index(i)
        tie = z3.BoolVal(before)
        if sched in (Scheduling.RATE_MONOTONIC, Scheduling.DEADLINE_MONOTONIC) and \
                prob.explicit_deadline(j) is None and prob.explicit_deadline(i) is None:
            # implicit deadlines: both rules order by period, ties by declaration (the
            # same relation as below, one term instead of six: 100 processes build
            # ~10 000 of these)
            tj, ti = self.T[j], self.T[i]
            return tj <= ti if before else tj < ti
        if sched is Scheduling.RATE_MONOTONIC:
            tj, ti, dj, di = self.T[j], self.T[i], self.deadline(j), self.deadline(i)
            return z3.Or(tj < ti, z3.And(tj == ti, z3.Or(dj < di, z3.And(dj == di, tie))))
        if sched is Scheduling.DEADLINE_MONOTONIC:
            tj, ti, dj, di = self.T[j], self.T[i], self.deadline(j), self.deadline(i)
            return z3.Or(dj < di, z3.And(dj == di, z3.Or(tj < ti, z3.And(tj == ti, tie))))
        if sched is Scheduling.FIXED_PRIORITY:
            if j in self.prio:
                return self.prio[j] > self.prio[i]
            pj, pi = prob.procs[j].priority or 0, prob.procs[i].priority or 0
            return z3.BoolVal(pj > pi or (pj == pi and before))
        raise ValueError("EDF has no fixed priorities")

    def seconds(self, ns: Any) -> Any:
        return z3.ToReal(ns) / NS_PER_S

    def expr(self, e: Expr, mode: str | None) -> tuple[Any, list[Any]]:
        """Z3 value of ``e`` (SI units) and the side conditions that make it defined
        (non-zero divisors, bounded responses)."""
        side: list[Any] = []

        def go(x: Expr) -> Any:
            if isinstance(x, Num):
                return q(x.value)
            if isinstance(x, Name):
                if x.name in self.consts:
                    return self.consts[x.name]
                if x.name in self.params:
                    return self.params[x.name]
                return q(UNITS[x.name][0])
            if isinstance(x, Attr):
                if x.attr == "period":
                    return self.seconds(self.T[x.process])
                if x.attr == "deadline":
                    return self.seconds(self.deadline(x.process))
                assert mode is not None
                side.append(z3.Not(self.inf[(x.process, mode)]))
                return self.seconds(self.R[(x.process, mode)])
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

        return go(e), side

    def constraint(self, c: Constraint, mode: str | None) -> Any:
        left, s1 = self.expr(c.left, mode)
        right, s2 = self.expr(c.right, mode)
        rel = {">=": left >= right, "<=": left <= right, ">": left > right, "<": left < right,
               "==": left == right}[c.op]
        return z3.And(*s1, *s2, rel)

    # --- base assertions ----------------------------------------------------------------

    def base(self) -> list[Tagged]:
        prob = self.prob
        out: list[Tagged] = []
        for p in prob.members:
            t = self.T[p]
            dom = prob.period_domain(p)
            out.append(Tagged(None, t > 0))
            if dom is None:
                out.append(Tagged(f"period:{p}", t == (prob.fixed_period(p) or 1)))
            elif dom.values:
                out.append(Tagged(f"period:{p}", z3.Or([t == v for v in dom.values])))
            else:
                assert dom.low is not None and dom.high is not None
                rng = [t >= dom.low, t <= dom.high]
                if dom.step is not None:
                    rng.append((t - dom.low) % dom.step == 0)
                out.append(Tagged(f"period:{p}", z3.And(rng)))
        for c in prob.app.choices:
            lits = [self.sel[(c.name, o.name)] for o in c.options]
            out.append(Tagged(None, z3.PbEq([(x, 1) for x in lits], 1)))
        for cpu in prob.free_priority_cpus:
            on = [p for p in prob.members if prob.cpu_of[p] == cpu]
            if len(on) > 1:
                out.append(Tagged(None, z3.Distinct([self.prio[p] for p in on])))
        for name, value in prob.constants.items():
            out.append(Tagged(f"constant:{name}", self.consts[name] == q(value)))
        for idx, (names, _) in enumerate(prob.harmonic_sets):
            out.append(Tagged(f"harmonic:{idx}", self._harmonic(names)))
        for idx, (src, dst, _) in enumerate(prob.immediate):
            out.append(Tagged(f"immediate:{idx}", self._immediate(src, dst)))
        for con in prob.constraints:
            procs = sorted({p for p, _ in attrs_used(con.left) | attrs_used(con.right)})
            guard = z3.And([self.present(p) for p in procs]) if procs else z3.BoolVal(True)
            out.append(Tagged(f"constraint:{con.name}",
                              z3.Implies(guard, self.constraint(con, None))))
        for con in prob.response_constraints:
            used = attrs_used(con.left) | attrs_used(con.right)
            resp = sorted({p for p, a in used if a == "response"})
            others = sorted({p for p, a in used if a != "response"})
            parts = []
            for m in prob.modes:
                if any(prob.presence[(p, m.name)] == FALSE for p in resp):
                    continue
                guard = z3.And([self.pres(p, m.name) for p in resp]
                               + [self.present(p) for p in others])
                parts.append(z3.Implies(guard, self.constraint(con, m.name)))
            out.append(Tagged(f"constraint:{con.name}", z3.And(parts)))
        if self.with_responses:
            for (p, mode), r in self.R.items():
                out.append(Tagged(None, r >= self.cost(p, mode)))
        return out

    def _harmonic(self, names: Iterable[str]) -> Any:
        prob = self.prob
        names = list(names)
        parts = []
        for i, a in enumerate(names):
            for b in names[i + 1:]:
                da, db = self._values(a), self._values(b)
                ok = [z3.And(self.T[a] == x, self.T[b] == y) for x in da for y in db
                      if max(x, y) % min(x, y) == 0]
                both = z3.And(self.present(a), self.present(b))
                parts.append(z3.Implies(both, z3.Or(ok) if ok else z3.BoolVal(False)))
        del prob
        return z3.And(parts) if parts else z3.BoolVal(True)

    def _values(self, p: str) -> tuple[int, ...]:
        dom = self.prob.period_domain(p)
        if dom is None:
            return (self.prob.fixed_period(p) or 1,)
        return dom.enumerate()

    def _immediate(self, src: str, dst: str) -> Any:
        """MH418/MH419 for chosen periods: same period, producer first."""
        prob = self.prob
        sched = prob.cpus[prob.cpu_of[src]].scheduling
        same = self.T[src] == self.T[dst]
        both = z3.And(self.present(src), self.present(dst))
        if sched is Scheduling.EDF:
            return z3.Implies(both, z3.And(same, self.deadline(src) < self.deadline(dst)))
        return z3.Implies(both, z3.And(same, self.hp(src, dst)))

    # --- reading a model ----------------------------------------------------------------

    def options_of(self, model: Any) -> dict[str, str]:
        out = {}
        for (c, o), b in self.sel.items():
            if z3.is_true(model.eval(b, model_completion=True)):
                out[c] = o
        return out

    def periods_of(self, model: Any) -> dict[str, int]:
        return {p: model.eval(self.T[p], model_completion=True).as_long()
                for p in self.prob.members}

    def priorities_of(self, model: Any) -> dict[str, int]:
        """Priorities 1..n per free-priority processor (n highest), in Z3's order."""
        out: dict[str, int] = {}
        for cpu in self.prob.free_priority_cpus:
            on = [p for p in self.prob.members if self.prob.cpu_of[p] == cpu]
            vals = {p: model.eval(self.prio[p], model_completion=True).as_long() for p in on}
            for rank, p in enumerate(sorted(on, key=lambda x: vals[x]), start=1):
                out[p] = rank
        return out


def process_of(prob: Problem, name: str) -> Process:
    return prob.procs[name]
