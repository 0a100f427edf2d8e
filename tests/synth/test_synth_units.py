"""Synthesis details: minimal relaxations are minimal, disagreements fail loudly, the
heuristic's answers are verified, cores are proved, worst-case determinations."""

from __future__ import annotations

from fractions import Fraction
from typing import Any

import pytest
import z3

from metah_py.analysis import Policy, Task, TaskSet, fp_schedulable
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.model import System
from metah_py.synth import encode
from metah_py.synth.cores import fp_core
from metah_py.synth.oracle import Disagreement
from metah_py.synth.synthesize import synthesize
from tests.synth.brute import feasible

WORK = 200_000_000
"""No clock decides here: a counted limit (Z3 resource units) far above the need."""

BASE = """
processor cpu is
  scheduling => rate_monotonic;
end cpu;
process a is
attributes
  period => {pa};
  execution_time => 3 ms;
end a;
process b is
attributes
  period => {pb};
  execution_time => 3.25 ms;
end b;
application app is
  processes a, b;
  on cpu;
{extra}end app;
"""


def load(pa: str = "5 ms", pb: str = "7 ms .. 9 ms step 0.25 ms", extra: str = "") -> System:
    diags = Diagnostics()
    system = load_text(BASE.format(pa=pa, pb=pb, extra=extra), "<m>", diags)
    assert system is not None and not diags.has_errors, diags.items
    return system


def test_period_relaxation_is_the_smallest() -> None:
    r = synthesize(load(), timeout_s=None, work=WORK)
    assert r.status == "infeasible" and r.explanation is not None
    best = r.explanation.relaxations[0]
    # b needs 3.25 + 2 * 3 = 9.25 ms with a (5 ms) above it: one step beyond the range
    assert best.change == "allow b.period up to 9.25 ms (now at most 9 ms)"
    assert synthesize(load(pb="7 ms .. 9.25 ms step 0.25 ms"), timeout_s=None,
                      work=WORK).status == "optimal"
    kinds = {c.kind for c in r.explanation.conflicts}
    assert {"period", "processor"} <= kinds


def test_constant_relaxation_is_rounded_towards_feasible() -> None:
    extra = "  constant lim => 6 ms;\n  constraint fast: a.period <= lim;\n"
    r = synthesize(load(pa="one of (5 ms, 10 ms)", pb="7 ms", extra=extra), timeout_s=None,
                   work=WORK)
    assert r.status == "infeasible" and r.explanation is not None
    changes = [x.change for x in r.explanation.relaxations]
    assert "raise constant lim to 10 ms (now 6 ms)" in changes
    assert "relax constraint fast by 4 ms" in changes


def test_encoding_and_analysis_disagreeing_fails_loudly(monkeypatch: pytest.MonkeyPatch
                                                         ) -> None:
    real = encode.Encoding._cost

    def wrong(self: Any, p: str, mode: str) -> Any:
        return real(self, p, mode) + 1  # one ns more than the analysis charges

    monkeypatch.setattr(encode.Encoding, "_cost", wrong)
    with pytest.raises(Disagreement, match="cost of"):
        synthesize(load(pb="one of (10 ms, 20 ms)"), timeout_s=None, work=WORK)


def test_heuristic_answer_is_verified_when_the_work_limit_stops_the_proof() -> None:
    text = ["processor cpu is", "  scheduling => rate_monotonic;", "end cpu;"]
    for i in range(12):
        text += [f"process p{i} is", "attributes",
                 f"  period => one of ({10 + i} ms, {20 + 2 * i} ms, {40 + 3 * i} ms);",
                 f"  execution_time => {1 + (i % 3) * 0.5} ms;", f"end p{i};"]
    text += ["application app is",
             f"  processes {', '.join(f'p{i}' for i in range(12))};", "  on cpu;", "end app;"]
    diags = Diagnostics()
    system = load_text("\n".join(text) + "\n", "<big>", diags)
    assert system is not None
    # The proof of optimality takes ~60 million units of work here; a counted limit of
    # 1.2 million stops it deterministically (no clock), after the heuristic (a quarter
    # of the budget; it needs ~0.08 million) gave its verified assignment.
    r = synthesize(system, timeout_s=None, work=1_200_000)
    assert r.status == "feasible" and r.stopped_by == "work" and r.assignment is not None
    assert r.search.heuristic and not r.objectives[0].optimal
    assert r.work >= 1_200_000
    assert feasible(system, "app", r.assignment)
    assert r.objectives[0].value == sum(r.assignment.periods.values())
    # Reproducible, even where the limit cuts the search short and even after other Z3
    # work in this process (each synthesis has a fresh Z3 context)
    junk = [z3.Int(f"junk{i}") + i for i in range(2000)]
    again = synthesize(system, timeout_s=None, work=1_200_000)
    del junk
    assert again.assignment == r.assignment and again.iterations == r.iterations


def test_cores_are_proved_at_their_corner() -> None:
    # a: 2/5 above b: 3.25/7 -> b misses; the core raises b's period as far as it misses
    ts = TaskSet((Task("a", 5_000_000, 5_000_000, 2_000_000),
                  Task("b", 7_000_000, 7_000_000, 3_250_000)), Policy.RATE_MONOTONIC)
    assert not fp_schedulable(ts)

    def raise_(name: str, period: int, still: Any) -> int:
        lo, hi = period, 20_000_000
        while lo < hi:
            mid = (lo + hi + 1) // 2
            lo, hi = (mid, hi) if still(mid) else (lo, mid - 1)
        return lo

    core = fp_core(ts, 1, ts.order, {"a", "b"}, raise_)
    assert core.victim == "b" and core.tasks == ("a",)
    # b misses up to 7.25 ms - 1 ns with a at 5 ms: 3.25 + 2 * 2 = 7.25
    assert core.corner["b"] == 7_249_999
    at_corner = TaskSet((Task("a", 5_000_000, 5_000_000, 2_000_000),
                         Task("b", 7_249_999, 7_249_999, 3_250_000)), Policy.RATE_MONOTONIC)
    beyond = TaskSet((Task("a", 5_000_000, 5_000_000, 2_000_000),
                      Task("b", 7_250_000, 7_250_000, 3_250_000)), Policy.RATE_MONOTONIC)
    assert not fp_schedulable(at_corner) and fp_schedulable(beyond)
    assert Fraction(core.costs["b"]) == Fraction(3_250_000)
