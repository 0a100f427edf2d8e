"""Brute force judges the explanations' relaxations: on random small infeasible models,

* "allow P.period up to X" for a stepped period range is the *smallest* extension of the
  range (in steps) that makes the model feasible, found by enumerating the model with
  the range extended one step at a time;
* "relax constraint C by M" is at least the smallest margin that works (the least
  violation of C over the assignments that meet everything else, enumerated) and within
  the documented four significant digits of it, and the relaxed model is feasible.

No clock: every search runs on a counted work limit far above the need.
"""

from __future__ import annotations

import os
from dataclasses import replace
from fractions import Fraction
from typing import Any

from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from metah_py.lang.times import format_time
from metah_py.model import System
from metah_py.synth import explain
from metah_py.synth.budget import Budget
from metah_py.synth.expr import evaluate
from metah_py.synth.problem import Problem
from metah_py.synth.search import SearchOptions, parse_objectives, run_search
from metah_py.synth.synthesize import fresh_z3_context
from tests.synth.brute import assignments, count, feasible
from tests.synth.test_synth_vs_brute_force import _load

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "6"))
WORK = 50_000_000
POLICIES = ["rate_monotonic", "deadline_monotonic", "edf"]


@st.composite
def infeasible_models(draw: st.DrawFn) -> tuple[str, str, bool]:
    """A model whose process ``p0`` has a stepped period range, maybe a constraint."""
    pol = draw(st.sampled_from(POLICIES))
    n = draw(st.integers(2, 3))
    lines = ["processor cpu is", f"  scheduling => {pol};", "end cpu;"]
    for i in range(n):
        if i == 0:
            lo = draw(st.integers(4, 10))
            span = draw(st.integers(1, 4))
            step = draw(st.sampled_from([Fraction(1, 4), Fraction(1, 2), Fraction(1)]))
            period = f"{lo} ms .. {_ms(lo + span * step)} step {_ms(step)}"
        else:
            vals = sorted(draw(st.sets(st.sampled_from([3, 4, 5, 6, 8, 10]), min_size=1,
                                       max_size=3)))
            period = f"one of ({', '.join(f'{v} ms' for v in vals)})" if len(vals) > 1 \
                else f"{vals[0]} ms"
        cost = draw(st.integers(5, 40)) * 100
        lines += [f"process p{i} is", "attributes", f"  period => {period};",
                  f"  execution_time => {cost} us;", f"end p{i};"]
    names = [f"p{i}" for i in range(n)]
    app = ["application app is", f"  processes {', '.join(names)};", "  on cpu;"]
    constrained = draw(st.booleans())
    if constrained:
        app.append(f"  constraint quick: p0.period + p1.period <= "
                   f"{draw(st.integers(6, 16))} ms;")
    app.append("end app;")
    return "\n".join(lines + app) + "\n", pol, constrained


def _ms(x: Fraction | int) -> str:
    us = Fraction(x) * 1000
    assert us.denominator == 1
    return f"{us.numerator} us"


def _search(system: System) -> tuple[str, Any]:
    prob = Problem.build(system, "app")
    opts = SearchOptions(parse_objectives(None, prob), None, work=WORK)
    outcome, search = run_search(prob, opts)
    assert outcome.stopped_by is None
    return outcome.status, search


def _with_high(system: System, name: str, high: int) -> System:
    procs = tuple(replace(p, period_domain=replace(p.period_domain, high=high))
                  if p.name == name and p.period_domain is not None else p
                  for p in system.processes)
    return replace(system, processes=procs)


def _any_feasible(system: System) -> bool:
    return any(feasible(system, "app", a) for a in assignments(system, "app"))


def _least_violation(system: System) -> Fraction | None:
    """Over the assignments that meet everything but ``quick``: the least amount by
    which ``p0.period + p1.period`` exceeds its bound (ms), 0 if one meets it."""
    app = system.applications[0]
    con = next(c for c in app.constraints if c.name == "quick")
    free = replace(system, applications=(replace(app, constraints=()),))
    bound = evaluate(con.right, {}, lambda p, a: None)
    assert bound is not None
    best: Fraction | None = None
    procs = system.process_map()
    for a in assignments(free, "app"):
        if not feasible(free, "app", a):
            continue
        total = sum((Fraction(a.periods.get(p, procs[p].period_ns or 0), 10**9)
                     for p in ("p0", "p1")), Fraction(0))
        excess = max(Fraction(0), total - bound)
        best = excess if best is None else min(best, excess)
    return best


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(infeasible_models())
def test_relaxations_are_the_smallest(case: tuple[str, str, bool]) -> None:
    text, _, constrained = case
    system = _load(text)
    assume(count(system, "app") <= 200)
    assume(not _any_feasible(system))
    with fresh_z3_context():
        status, search = _search(system)
        assert status == "infeasible", text
        p0 = system.process_map()["p0"]
        dom = p0.period_domain
        assert dom is not None and dom.high is not None and dom.step is not None
        r = explain._relax_period(system, search, "p0", True, Budget(WORK))
        # brute force: a wider range keeps every assignment, so the smallest extension
        # X is the one where the model extended to X is feasible and to X - step is not;
        # none repairs when even the widest extension the explanation tries (16 times
        # the end) is infeasible
        if r is None:
            widest = dom.high + (15 * dom.high) // dom.step * dom.step
            event("period: none repairs")
            assert not _any_feasible(_with_high(system, "p0", widest)), text
        else:
            event("period: repaired")
            assert r.change.startswith("allow p0.period up to "), (r.change, text)
            x = dom.high + round(r.relative * dom.high)
            assert r.change.startswith(f"allow p0.period up to {format_time(x)} "), r.change
            assert (x - dom.high) % dom.step == 0
            assert _any_feasible(_with_high(system, "p0", x)), (r.change, text)
            assert x == dom.high + dom.step or not _any_feasible(
                _with_high(system, "p0", x - dom.step)), (r.change, text)
        if constrained:
            exact = _least_violation(system)
            rq = explain._relax_quantity(system, search, "constraint", "quick",
                                         Budget(WORK))
            event(f"constraint: {'none repairs' if exact is None else 'margin'}")
            if exact is None:
                assert rq is None, (rq, text)
            elif exact > 0:
                assert rq is not None, text
                con = system.applications[0].constraints[0]
                bound = evaluate(con.right, {}, lambda p, a: None)
                assert bound is not None
                margin = rq.relative * bound  # seconds, like ``exact``
                # verified (so at least the least violation), to four significant digits
                assert exact <= margin <= exact * (1 + Fraction(1, 1000)), (rq.change, exact)
