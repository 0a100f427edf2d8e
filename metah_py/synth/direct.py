"""The direct exact encoding of fixed-priority schedulability, for comparison.

Zeng & Di Natale's formulation ("An efficient formulation of the real-time feasibility
region for design optimization", IEEE ToC 2013, after Lehoczky, Sha & Ding 1989): with
constrained deadlines a task ``i`` is schedulable iff some instant ``t`` in ``(0, D_i]``
has ``C_i + sum_{j in hp(i)} ceil(t / T_j) C_j <= t``; it suffices to test the multiples
of the higher-priority periods and ``D_i``. With free periods from finite domains the
test points are the multiples of every possible period (a superset of the points keeps
the test exact: any such ``t <= D_i`` proves the level's work done by ``D_i``), and
``ceil(t / T_j)`` is a sum over the domain's values, so the whole feasibility region is
one linear formula over the period choices, optimised by Z3 at once.

It covers less than the counterexample-guided search (one mode, no alternatives, free
periods from finite domains, constrained deadlines, fixed priorities, no flows or
constraints), which is why it is not the engine; ``bench/bench_synthesis.py`` measures
both on the problems it covers. Its answers are verified by the same oracle.
"""

from __future__ import annotations

import time
from dataclasses import dataclass
from typing import Any

import z3

from metah_py.synth.determine import Assignment
from metah_py.synth.encode import Encoding, q
from metah_py.synth.problem import Problem, SynthesisError

__all__ = ["DirectResult", "direct_max_rate"]


@dataclass(frozen=True, slots=True)
class DirectResult:
    status: str
    assignment: Assignment | None
    value: int | None
    seconds: float
    points: int
    """Scheduling points encoded (size of the formula)."""


def _values(prob: Problem, p: str) -> tuple[int, ...]:
    dom = prob.period_domain(p)
    if dom is None:
        return (prob.fixed_period(p) or 1,)
    if not dom.finite:
        raise SynthesisError(f"direct encoding: {p} needs a finite period domain")
    return dom.enumerate()


def direct_max_rate(prob: Problem, timeout_s: float | None, work: int | None = None
                    ) -> DirectResult:
    """Minimise the sum of the free periods with the direct exact encoding, within
    ``work`` Z3 resource units and ``timeout_s`` seconds (either ``None``: no limit)."""
    if len(prob.modes) != 1 or prob.app.choices or prob.inner or prob.constraints \
            or prob.response_constraints or prob.latency_flows:
        raise SynthesisError("direct encoding: one mode, no choices, flows or constraints")
    t0 = time.monotonic()
    enc = Encoding(prob)
    mode = prob.modes[0].name
    opt = z3.Optimize()
    if timeout_s is not None:
        opt.set("timeout", max(1, int(timeout_s * 1000)))
    if work is not None:
        opt.set("rlimit", work)
    for tagged in enc.base():
        opt.add(tagged.expr)
    points = 0
    for cpu in prob.cpu_names():
        on = prob.on_cpu(cpu, mode)
        if prob.policy(cpu).value == "edf":
            raise SynthesisError("direct encoding: fixed priorities only")
        for i in on:
            vals_i = _values(prob, i)
            d_i = prob.explicit_deadline(i)
            if d_i is not None and d_i > min(vals_i):
                raise SynthesisError("direct encoding: constrained deadlines only")
            d_max = d_i if d_i is not None else max(vals_i)
            cands = {d_max} if d_i is not None else set(vals_i)
            for j in on:
                if j != i:
                    for v in _values(prob, j):
                        cands.update(range(v, d_max + 1, v))
            c_i = prob.cost[(i, mode)].base
            ok = []
            for t in sorted(cands):
                demand = [q(c_i)]
                for j in on:
                    if j == i:
                        continue
                    c_j = prob.cost[(j, mode)].base
                    ceil_t = z3.Sum([z3.If(enc.T[j] == v, q(-(-t // v) * c_j), q(0))
                                     for v in _values(prob, j)])
                    demand.append(z3.If(enc.hp(j, i), ceil_t, q(0)))
                ok.append(z3.And(z3.Sum(demand) <= t, t <= enc.deadline(i)))
                points += 1
            opt.add(z3.Or(ok))
    term = z3.Sum([z3.ToReal(enc.T[p]) for p in prob.free_period]) if prob.free_period \
        else q(0)
    opt.minimize(term)
    r = opt.check()
    secs = time.monotonic() - t0
    if r == z3.unsat:
        return DirectResult("infeasible", None, None, secs, points)
    if r != z3.sat:
        return DirectResult("unknown", None, None, secs, points)
    m: Any = opt.model()
    periods = {p: m.eval(enc.T[p], model_completion=True).as_long() for p in prob.free_period}
    return DirectResult("optimal", Assignment(periods, {}, {}, {}), sum(periods.values()),
                        secs, points)
