"""Brute force is the judge: on random small models the synthesized optimum equals the
optimum found by enumerating every assignment with the exact analysis, and
``infeasible`` is returned only when enumeration finds nothing.

Models: 3-6 processes, choice sets of 3-5 periods (some fixed), 1-2 processors under
RM, DM, fixed priorities (some priorities free) or EDF, with and without explicit
deadlines, constraints (on periods and on response times), ``harmonic`` and a choice
between alternatives. Objectives: every kind (``max-rate`` with and without weights,
``min-utilization``, ``max-slack``, ``max-quality``, ``max:PARAM``, ``min:PARAM``) and
lexicographic pairs; each optimum is the enumeration's, objective by objective.
``METAH_HYPOTHESIS_EXAMPLES=400`` for a deep run.
"""

from __future__ import annotations

import os
from fractions import Fraction

from hypothesis import HealthCheck, assume, event, example, given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.model import System
from metah_py.synth.synthesize import synthesize
from metah_py.validate import validate
from tests.synth.brute import assignments, count, feasible, lexicographic_best

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "20"))
WORK = 500_000_000
"""Counted limit (Z3 resource units): far above what these small models need."""
POOL = [4, 5, 6, 8, 10, 12, 15, 20, 25, 30, 40]
POLICIES = ["rate_monotonic", "deadline_monotonic", "fixed_priority", "edf"]


Case = tuple[str, int, str | None, dict[str, Fraction]]


@st.composite
def models(draw: st.DrawFn) -> Case:
    n = draw(st.integers(3, 6))
    n_cpu = draw(st.integers(1, 2))
    cpus = [draw(st.sampled_from(POLICIES)) for _ in range(n_cpu)]
    lines = ["type T;"]
    for k, pol in enumerate(cpus):
        lines += [f"processor cpu{k} is", f"  scheduling => {pol};", f"end cpu{k};"]
    size = 1
    names = []
    bound: dict[str, int] = {}
    for i in range(n):
        name = f"p{i}"
        names.append(name)
        cpu = draw(st.integers(0, n_cpu - 1))
        bound[name] = cpu
        fixed = draw(st.booleans()) and draw(st.booleans())
        if fixed:
            vals = [draw(st.sampled_from(POOL))]
            period = f"{vals[0]} ms"
        else:
            vals = sorted(draw(st.sets(st.sampled_from(POOL), min_size=3, max_size=5)))
            size *= len(vals)
            period = f"one of ({', '.join(f'{v} ms' for v in vals)})"
        # at the shortest periods the processes load their processor 60 % .. 160 %:
        # schedulability is at stake where max-rate pushes
        share = draw(st.integers(60, 160)) / (100 * max(1, n // n_cpu))
        cost = f"{max(100, round(share * vals[0] * 1000))} us"
        nodal = i == 2 and draw(st.booleans())  # node alternatives in p2
        if nodal:
            cost_ex = f"nodes => (base => {cost}, heavy => {cost}, light => 100 us)"
        else:
            cost_ex = f"execution_time => {cost}"
        attrs = [f"  period => {period};", f"  {cost_ex};"]
        if draw(st.integers(0, 4)) == 0:
            attrs.append(f"  deadline => {draw(st.sampled_from(POOL))} ms;")
        if cpus[cpu] == "fixed_priority":
            attrs.append("  priority => free;" if draw(st.booleans())
                         else f"  priority => {10 * (i + 1) + draw(st.integers(0, 5))};")
        port = ["  o : out data T;"] if i == 0 else ["  i : in data T;"] if i == 1 else []
        lines += [f"process {name} is", *port, "attributes", *attrs, f"end {name};"]
    node_choice = "nodes => (base" in "\n".join(lines)
    alt = draw(st.booleans())
    app = ["application app is"]
    members = list(names)
    if alt:
        # two alternatives for one more process: expensive and good, or cheap
        for nm, cost in (("fancy", draw(st.integers(2, 8))), ("plain", 1)):
            per = f"one of ({', '.join(f'{v} ms' for v in (10, 20, 40))})"
            lines += [f"process {nm} is", "attributes", f"  period => {per};",
                      f"  execution_time => {cost} ms;"]
            if cpus[0] == "fixed_priority":
                lines.append("  priority => free;")
            lines.append(f"end {nm};")
        size *= 3
    app.append(f"  processes {', '.join(members)};")
    if alt:
        app += ["  choice pick is", "    option fancy_opt is", "      processes fancy;",
                "      quality => 10;", "    end fancy_opt;", "    option plain_opt is",
                "      processes plain;", "      quality => 3;", "    end plain_opt;",
                "  end pick;"]
    if node_choice:
        app += ["  choice weight is", "    option heavy_opt is", "      nodes p2.heavy;",
                "      quality => 4;", "    end heavy_opt;", "    option light_opt is",
                "      nodes p2.light;", "      quality => 1;", "    end light_opt;",
                "  end weight;"]
    app += ["  connections", "    p0.o -> p1.i;"]
    for k in range(n_cpu):
        on = [nm for nm in names if bound[nm] == k] + (["fancy", "plain"] if alt and k == 0
                                                        else [])
        if on:
            app.append(f"  on cpu{k} ({', '.join(on)});")
    extra = draw(st.integers(0, 6))
    if extra == 1:
        a, b = draw(st.sampled_from(names)), draw(st.sampled_from(names))
        app.append(f"  constraint sum: {a}.period + {b}.period >= "
                   f"{draw(st.sampled_from([20, 30, 45]))} ms;")
    elif extra == 2:
        a = draw(st.sampled_from(names))
        app.append(f"  constraint quick: {a}.response <= {draw(st.sampled_from([3, 6, 9]))} ms;")
    elif extra == 3:
        app.append("  harmonic;")
    elif extra == 4:
        app += ["  flows", f"    flow f : p0.o -> p1.i {{ latency => "
                f"{draw(st.sampled_from([30, 50, 80]))} ms; }};"]
    elif extra == 5:
        app += ["  parameter g => 1 .. 3 step 1;",
                f"  constraint par: g * p0.period >= {draw(st.sampled_from([15, 30, 60]))} ms;"]
    elif extra == 6:
        app += ["  modes", f"    initial mode full is processes {', '.join(names)}; end full;",
                "    mode short is processes p0, p1; end short;"]
    app.append("end app;")
    # the objective: the default, or one (or two, lexicographically) of every kind
    objectives: list[str | None] = [None, "max-rate", "min-utilization", "max-slack",
                                    "min-utilization,max-rate", "max-slack,max-rate"]
    if extra == 5:
        objectives += ["max:g", "min:g", "max:g,max-rate", "min:g,max-slack"]
    if alt or node_choice:
        objectives += ["max-quality,min-utilization", "max-slack,max-quality"]
    objective = draw(st.sampled_from(objectives))
    weights: dict[str, Fraction] = {}
    if objective is not None and "max-rate" in objective and draw(st.booleans()):
        weights = {draw(st.sampled_from(names)): Fraction(draw(st.integers(2, 5)))}
    return "\n".join(lines + app) + "\n", size, objective, weights


def _load(text: str) -> System:
    diags = Diagnostics()
    system = load_text(text, "<random>", diags)
    assert system is not None and not diags.has_errors, diags.items
    errors = [d for d in validate(system) if d.severity.value == "error"]
    assert not errors, errors
    return system


_PARAM_THEN_SLACK = """type T;
processor cpu0 is
  scheduling => fixed_priority;
end cpu0;
process p0 is
  o : out data T;
attributes
  period => one of (4 ms, 5 ms, 6 ms);
  execution_time => 1000 us;
  priority => free;
end p0;
process p1 is
  i : in data T;
attributes
  period => one of (4 ms, 5 ms, 6 ms);
  execution_time => 1000 us;
  priority => free;
end p1;
process p2 is
attributes
  period => one of (4 ms, 5 ms, 6 ms);
  execution_time => 1000 us;
  priority => free;
end p2;
application app is
  processes p0, p1, p2;
  parameter g => 1 .. 3 step 1;
  constraint par: g * p0.period >= 15 ms;
  connections
    p0.o -> p1.i;
  on cpu0 (p0, p1, p2);
end app;
"""
"""Found by a random draw: the parameter stage's bound cuts ("nothing in this box beats
g = 3") leaked into the max-slack stage, which then found no assignment with g = 3."""


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(models())
@example((_PARAM_THEN_SLACK, 27, "min:g,max-slack", {}))
def test_synthesis_equals_enumeration(case: Case) -> None:
    text, _, objective, weights = case
    system = _load(text)
    assume(count(system, "app") <= 400)
    good = [a for a in assignments(system, "app") if feasible(system, "app", a)]
    has_choice = bool(system.applications[0].choices)
    if objective is None:
        objective = "max-quality,max-rate" if has_choice else "max-rate"
    free_weights = {p: w for p, w in weights.items()
                    if system.process_map()[p].period_domain is not None}
    # no wall clock: the outcome must not depend on the machine's load
    result = synthesize(system, objectives=objective, weights=free_weights,
                        timeout_s=None, work=WORK, explain=False)
    assert result.stopped_by is None, (result.work, text)
    event(f"objective {objective}")
    event(f"status {result.status}, {'with' if result.cuts else 'no'} cuts")
    if not good:
        assert result.status == "infeasible", text
        return
    assert result.status == "optimal", (result.status, objective, text)
    assert result.assignment is not None
    assert feasible(system, "app", result.assignment), text
    order = objective.split(",")
    best, _ = lexicographic_best(system, "app", good, order, free_weights)
    got, _ = lexicographic_best(system, "app", [result.assignment], order, free_weights)
    assert got == best, (objective, got, best, text)
    for ov, b in zip(result.objectives, best, strict=True):
        assert ov.optimal and ov.value == b, (ov, b, objective, text)
