"""Flow cuts are sound: on random small models with flows, every assignment a learnt
flow cut excludes is infeasible by brute force (the exact analysis of the determined
model), and the lower bounds behind the interval cuts (:mod:`metah_py.synth.flowcuts`)
never exceed the analysis' figures.

Models: 2-3 processes in a chain ``p0 -> p1 [-> p2]`` (delayed or sampled hops; a
multi-hop flow), 1-2 processors (RM, DM or EDF), periods from choice sets, small
stepped ranges or fixed, some explicit deadlines and offsets, a latency and/or age
requirement. Every assignment is judged (cuts collected), then every assignment is
checked against every cut.
"""

from __future__ import annotations

import os
from math import gcd

import z3
from hypothesis import HealthCheck, event, given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.model import System
from metah_py.synth.encode import Encoding
from metah_py.synth.flowcuts import (
    FlowShape,
    divisors,
    least_gap,
    least_gap_over_producer,
    reaction_bound,
)
from metah_py.synth.oracle import Oracle
from metah_py.synth.problem import Problem
from metah_py.synth.synthesize import fresh_z3_context, synthesize
from metah_py.validate import validate
from tests.synth.brute import assignments, count, feasible

POOL = [4, 5, 6, 8, 10, 12, 15, 20]
EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "8"))
"""Light by default (the suite's time); ``METAH_HYPOTHESIS_EXAMPLES=300`` for a deep run."""


@st.composite
def flow_models(draw: st.DrawFn) -> str:
    n = draw(st.integers(2, 3))
    n_cpu = draw(st.integers(1, 2))
    lines = ["type T;"]
    for k in range(n_cpu):
        pol = draw(st.sampled_from(["rate_monotonic", "deadline_monotonic", "edf"]))
        lines += [f"processor cpu{k} is", f"  scheduling => {pol};", f"end cpu{k};"]
    cpu_of = {}
    for i in range(n):
        kind = draw(st.sampled_from(["choice", "choice", "range", "fixed"]))
        if kind == "choice":
            vals = sorted(draw(st.sets(st.sampled_from(POOL), min_size=2, max_size=4)))
            period = f"one of ({', '.join(f'{v} ms' for v in vals)})"
        elif kind == "range":
            lo = draw(st.sampled_from([4, 5, 6, 8]))
            hi = lo + draw(st.integers(1, 5))
            step = draw(st.sampled_from(["1 ms", "0.5 ms"]))
            period = f"{lo} ms .. {hi} ms step {step}"
        else:
            period = f"{draw(st.sampled_from(POOL))} ms"
        cpu_of[i] = draw(st.integers(0, n_cpu - 1))
        attrs = [f"  period => {period};",
                 f"  execution_time => {draw(st.sampled_from([200, 500, 1000, 1500]))} us;"]
        if draw(st.integers(0, 3)) == 0:
            attrs.append(f"  deadline => {draw(st.sampled_from([3, 4, 6, 9]))} ms;")
        if draw(st.integers(0, 4)) == 0:
            attrs.append(f"  offset => {draw(st.sampled_from([1, 2]))} ms;")
        ports = []
        if i > 0:
            ports.append("  i : in data T;")
        if i < n - 1:
            ports.append("  o : out data T;")
        lines += [f"process p{i} is", *ports, "attributes", *attrs, f"end p{i};"]
    names = [f"p{i}" for i in range(n)]
    app = ["application app is", f"  processes {', '.join(names)};", "  connections"]
    for i in range(n - 1):
        timing = draw(st.sampled_from(["", "", " { timing => sampled; }"]))
        app.append(f"    p{i}.o -> p{i + 1}.i{timing};")
    for k in range(n_cpu):
        on = [f"p{i}" for i in range(n) if cpu_of[i] == k]
        if on:
            app.append(f"  on cpu{k} ({', '.join(on)});")
    reqs = []
    if draw(st.integers(0, 3)) > 0:
        reqs.append(f"latency => {draw(st.integers(10, 45))} ms;")
    if not reqs or draw(st.booleans()):
        reqs.append(f"age => {draw(st.integers(6, 35))} ms;")
    hops = ", ".join(f"p{i}.o -> p{i + 1}.i" for i in range(n - 1))
    app += ["  flows", f"    flow f : {hops} {{ {' '.join(reqs)} }};", "end app;"]
    return "\n".join(lines + app) + "\n"


def _load(text: str) -> System | None:
    diags = Diagnostics()
    system = load_text(text, "<random>", diags)
    assert system is not None and not diags.has_errors, diags.items
    if any(d.severity.value == "error" for d in validate(system)):
        return None
    return system


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(flow_models())
def test_flow_cuts_exclude_only_infeasible_assignments(text: str) -> None:
    system = _load(text)
    if system is None or count(system, "app") > 60:
        event("skipped: invalid or large")
        return
    with fresh_z3_context():
        prob = Problem.build(system, "app")
        enc = Encoding(prob, responses=True)
        oracle = Oracle(prob, enc)
        judged = []
        cuts = []
        for a in assignments(system, "app"):
            chk = oracle.check(None, a)
            judged.append(chk)
            cuts += [c for c in chk.cuts if c.kind == "flow"]
        cuts = list({c.expr.sexpr(): c for c in cuts}.values())  # the same cut once
        event(f"flow cuts: {'some' if cuts else 'none'}")
        event(f"interval cuts: {'some' if any(c.box for c in cuts) else 'none'}")
        event(f"gcd cuts (divisors excepted): "
              f"{'some' if any('not dividing' in c.text for c in cuts) else 'none'}")
        for chk in judged:
            subst = [(enc.T[p], z3.IntVal(chk.system.process_map()[p].period_ns or 0))
                     for p in prob.members]
            for (p, m), r in enc.R.items():
                rv = chk.responses.get((p, m))
                subst.append((enc.inf[(p, m)], z3.BoolVal(rv is None)))
                subst.append((r, z3.IntVal(rv if rv is not None else 0)))
            for (c, o), v in enc.sel.items():
                subst.append((v, z3.BoolVal(chk.assignment.options.get(c) == o)))
            ok = feasible(system, "app", chk.assignment)
            assert ok == chk.ok
            for cut in cuts:
                kept = z3.simplify(z3.substitute(cut.expr, *subst))
                assert z3.is_true(kept) or z3.is_false(kept), kept
                if z3.is_false(kept):
                    assert not ok, (cut.text, chk.assignment)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 400), st.integers(1, 400), st.integers(0, 60))
def test_least_gap_is_the_least_over_the_interval(p: int, lo: int, width: int) -> None:
    hi = lo + width
    brute = [t - gcd(p, t) for t in range(lo, hi + 1) if p % t]
    assert least_gap(p, lo, hi) == (min(brute) if brute else None)
    assert list(divisors(p)) == [d for d in range(1, p + 1) if p % d == 0]


def test_reaction_bound_on_the_gcd_counterexample() -> None:
    # T_p = 10 against T_c = 10, 11, 20: forward terms 10, 20, 20 (harmonic is better)
    shape = FlowShape(("a", "b"), (True,))
    assert reaction_bound(shape, {"a": (10, 10), "b": (11, 19)}, {}, 1, gap=True) == \
        10 + 10 + least_gap(10, 11, 19) + 1  # type: ignore[operator]
    assert reaction_bound(shape, {"a": (10, 10), "b": (10, 10)}, {}, 1, gap=True) is None
    assert reaction_bound(shape, {"a": (10, 40)}, {}, 1, gap=False) == 21


def test_an_unstepped_consumer_range_is_cut_by_intervals() -> None:
    """The explorer's shape: a 200 ms producer, its consumer's period free over an
    unstepped range. Only 200 ms (it divides the producer's period: forward term 200 ms)
    meets the requirement; every other period has a forward term of at least
    200 ms + T - gcd(200 ms, T) >= 280 ms. A refutation used to exclude one nanosecond
    (about 10^9 proposals); the interval cuts need a handful."""
    text = "\n".join([
        "type T;", "processor cpu is", "  scheduling => rate_monotonic;", "end cpu;",
        "process src is", "  o : out data T;", "attributes", "  period => 200 ms;",
        "  execution_time => 20 ms;", "end src;",
        "process dst is", "  i : in data T;", "attributes", "  period => 101 ms .. 1000 ms;",
        "  execution_time => 30 ms;", "end dst;",
        "application app is", "  processes src, dst;", "  connections", "    src.o -> dst.i;",
        "  on cpu;", "  flows", "    flow f : src.o -> dst.i { latency => 460 ms; };",
        "end app;"]) + "\n"
    system = _load(text)
    assert system is not None
    r = synthesize(system, timeout_s=None, work=50_000_000, explain=False)
    assert r.status == "optimal" and r.assignment is not None
    assert r.assignment.periods["dst"] == 200_000_000
    assert r.iterations < 20 and r.work < 5_000_000
    assert feasible(system, "app", r.assignment)


@settings(max_examples=200, deadline=None)
@given(st.integers(1, 400), st.integers(1, 400), st.integers(0, 60))
def test_least_gap_over_the_producer_is_the_least_over_the_interval(q: int, lo: int,
                                                                     width: int) -> None:
    hi = lo + width
    brute = [q - gcd(t, q) for t in range(lo, hi + 1) if t % q]
    assert least_gap_over_producer(q, lo, hi) == (min(brute) if brute else None)


def test_an_unstepped_producer_range_is_cut_by_intervals() -> None:
    """The producer's period free over an unstepped range, the consumer's fixed at
    100 ms: every producer period p has a reaction of at least 2p + (100 ms - gcd) +
    10 ms, above 240 ms unless p is a multiple of 100 ms (and those are slower still):
    infeasible, proved in a handful of proposals instead of one per nanosecond."""
    text = "\n".join([
        "type T;", "processor cpu is", "  scheduling => rate_monotonic;", "end cpu;",
        "process src is", "  o : out data T;", "attributes", "  period => 101 ms .. 1000 ms;",
        "  execution_time => 20 ms;", "end src;",
        "process dst is", "  i : in data T;", "attributes", "  period => 100 ms;",
        "  execution_time => 10 ms;", "end dst;",
        "application app is", "  processes src, dst;", "  connections", "    src.o -> dst.i;",
        "  on cpu;", "  flows", "    flow f : src.o -> dst.i { latency => 240 ms; };",
        "end app;"]) + "\n"
    system = _load(text)
    assert system is not None
    r = synthesize(system, timeout_s=None, work=50_000_000, explain=False)
    assert r.status == "infeasible"
    assert r.iterations < 20 and r.work < 5_000_000
