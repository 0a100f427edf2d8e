"""The shortcuts that make ``metah analyze`` of thousands of processes interactive change
no answer and no byte of output (issue 15, "analyze <= 2x check at 5,000 processes").

* ``Demand``: over a prefix sorted by period, the entries with ``T_j >= w`` add their
  costs from prefix sums (against a plain integer sum);
* ``exact_ratio_sum``: a balanced tree of exact sums (against ``Fraction`` summation);
* the Liu & Layland bracket: Newton's integer root (against the bisection it replaced);
* ``ResponseTime``: one shared priority-order tuple per result instead of a prefix copy
  per response (against the prefixes, recomputed);
* end to end: ``metah analyze`` text and JSON with every shortcut switched off are the
  same bytes.
"""

from __future__ import annotations

import json
import random
from fractions import Fraction
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import metah_py.analysis._kernel as kernel
import metah_py.analysis.taskset as taskset
import metah_py.analysis.utilization as utilization
from metah_py.analysis._kernel import Demand
from metah_py.analysis.rta import response_times
from metah_py.analysis.taskset import Policy, Task, TaskSet, exact_ratio_sum
from metah_py.cli import main
from tests.analysis._strategies import tasksets


def _plain_demand(pairs: list[tuple[int, int]], w: int, k: int) -> int:
    return sum(-(-w // t) * c for t, c in pairs[:k])


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 10**7), st.integers(0, 10**5)), min_size=0,
                max_size=80),
       st.booleans(), st.integers(0, 3 * 10**7), st.data())
def test_demand_equals_the_plain_sum(pairs: list[tuple[int, int]], sort: bool, w: int,
                                     data: st.DataObject) -> None:
    if sort:
        pairs = sorted(pairs)
    k = data.draw(st.integers(0, len(pairs)))
    assert Demand(pairs)(w, k) == _plain_demand(pairs, w, k)


@settings(max_examples=150, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 2000), st.integers(0, 1000)), min_size=24,
                max_size=150),
       st.integers(0, 20000), st.data())
def test_demand_over_long_sorted_prefixes(pairs: list[tuple[int, int]], w: int,
                                          data: st.DataObject) -> None:
    """Long enough for the shortcuts (>= 24 entries), with job counts from 1 to
    thousands: the runs of 1..8 jobs, the divided rest, and unsorted tails."""
    pairs = sorted(pairs)
    if data.draw(st.booleans()):  # break the order somewhere: shortcuts only before it
        i = data.draw(st.integers(1, len(pairs) - 1))
        pairs[i:] = sorted(pairs[i:], reverse=True)
    k = data.draw(st.integers(0, len(pairs)))
    assert Demand(pairs)(w, k) == _plain_demand(pairs, w, k)


def _bisect_root2(n: int, bits: int) -> tuple[Fraction, Fraction]:
    """The bracket as it was computed before (bisection), the reference."""
    lo_num, hi_num = 1 << bits, 2 << bits
    two = 2 << (bits * n)
    while hi_num - lo_num > 1:
        mid = (lo_num + hi_num) // 2
        if mid**n <= two:
            lo_num = mid
        else:
            hi_num = mid
    return Fraction(lo_num, 1 << bits), Fraction(hi_num, 1 << bits)


@pytest.mark.parametrize("bits", [1, 2, 7, 48])
def test_liu_layland_bracket_equals_the_bisection(bits: int) -> None:
    for n in [*range(1, 130), 255, 256, 1000, 1023]:
        assert utilization._root2_bracket.__wrapped__(n, bits) == _bisect_root2(n, bits)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(0, 10**9), st.integers(1, 10**9)), max_size=120))
def test_ratio_sum_equals_fraction_sum(pairs: list[tuple[int, int]]) -> None:
    assert exact_ratio_sum(pairs) == sum((Fraction(a, b) for a, b in pairs), Fraction(0))


@settings(max_examples=80, deadline=None)
@given(tasksets(max_n=8, deadlines="arbitrary", overhead=True, max_u=Fraction(3, 2)))
def test_responses_explain_with_their_own_higher_priority_tasks(ts: TaskSet) -> None:
    res = response_times(ts)
    order = ts.order
    for r in res.responses:
        hp = [ts.tasks[i] for i in order[:r.rank]]
        assert r.hp_tasks == tuple(t.name for t in hp)
        assert r.hp_periods == tuple(t.period_ns for t in hp)
        assert r.hp_costs == tuple(t.cost_ns for t in hp)
        assert r.hp_jitters == ()
        if r.completion_ns is not None:
            w = r.completion_ns
            assert [(i.task, i.jobs, i.cost_ns) for i in r.interference] == [
                (t.name, -(-w // t.period_ns), t.cost_ns) for t in hp]


def test_equal_responses_need_equal_higher_priority_tasks() -> None:
    """The shared tuples hold lower-priority tasks too: they must not enter equality,
    while the higher-priority ones must."""
    a = response_times(TaskSet((Task("x", 10, 10, 1), Task("y", 20, 20, 2)),
                               Policy.RATE_MONOTONIC))
    b = response_times(TaskSet((Task("x", 10, 10, 1), Task("z", 40, 40, 2)),
                               Policy.RATE_MONOTONIC))
    c = response_times(TaskSet((Task("w", 10, 10, 1), Task("y", 20, 20, 2)),
                               Policy.RATE_MONOTONIC))
    assert a.of("x") == b.of("x") and hash(a.of("x")) == hash(b.of("x"))
    assert a.of("y") != c.of("y")
    assert "hp_tasks=('x',)" in repr(a.of("y")) and "level_names" not in repr(a.of("y"))


def _model(n: int, seed: int) -> str:
    rng = random.Random(seed)
    lines = ["processor cpu is", "  scheduling => rate_monotonic;", "end cpu;"]
    for i in range(n):
        period = rng.choice([1, 2, 3, 5, 7, 10, 20, 50, 100, 1000]) * 1000
        lines += [f"process p{i} is", "attributes", f"  period => {period} us;",
                  f"  execution_time => {rng.randint(1, period * 6 // n)} us;",
                  f"end p{i};"]
    lines += ["application big is", "  processes " + ", ".join(f"p{i}" for i in range(n))
              + ";", "  on cpu;", "end big;"]
    return "\n".join(lines) + "\n"


def _outputs(capsys: pytest.CaptureFixture[str], path: Path) -> list[tuple[int, str]]:
    out = []
    for args in (["--format", "json"], ["-v"]):
        rc = main(["analyze", *args, str(path)])
        out.append((rc, capsys.readouterr().out))
    return out


@pytest.mark.parametrize("seed", [1, 2])
def test_analyze_output_is_the_same_without_the_shortcuts(
        tmp_path: Path, capsys: pytest.CaptureFixture[str], seed: int) -> None:
    path = tmp_path / "big.mh"
    path.write_text(_model(60, seed), encoding="utf-8")
    fast = _outputs(capsys, path)
    json.loads(fast[0][1])  # a real report
    with pytest.MonkeyPatch.context() as mp:
        mp.setattr(kernel, "_sorted_prefix", lambda periods: 0)
        mp.setattr(taskset, "_tree_sum", _sequential_sum)
        utilization._root2_bracket.cache_clear()
        mp.setattr(utilization, "_root2_bracket", _bisect_root2_default)
        taskset._ratio_sum.cache_clear()
        slow = _outputs(capsys, path)
    taskset._ratio_sum.cache_clear()
    assert fast == slow


def _sequential_sum(pairs: list[tuple[int, int]]) -> tuple[int, int]:
    den = 1
    for _, b in pairs:
        den = den * b // taskset.gcd(den, b)
    return sum(a * (den // b) for a, b in pairs), den


def _bisect_root2_default(n: int, bits: int = 48) -> tuple[Fraction, Fraction]:
    return _bisect_root2(n, bits)


@settings(max_examples=100, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 10**6), st.integers(0, 10**4)), min_size=1,
                max_size=60),
       st.booleans(), st.data())
def test_demand_copies_with_one_cost_changed(pairs: list[tuple[int, int]], sort: bool,
                                             data: st.DataObject) -> None:
    """``with_cost`` shares the prefix sums of the original (corrected by the one changed
    cost); a copy of a copy rebuilds its own. Both against the plain sum."""
    if sort:
        pairs = sorted(pairs)
    base = Demand(pairs)
    k1 = data.draw(st.integers(0, len(pairs) - 1))
    c1 = data.draw(st.integers(0, 10**5))
    one = base.with_cost(k1, c1)
    p1 = list(pairs)
    p1[k1] = (p1[k1][0], c1)
    k2 = data.draw(st.integers(0, len(pairs) - 1))
    c2 = data.draw(st.integers(0, 10**5))
    two = one.with_cost(k2, c2)
    p2 = list(p1)
    p2[k2] = (p2[k2][0], c2)
    for _ in range(4):
        w = data.draw(st.integers(0, 3 * 10**6))
        k = data.draw(st.integers(0, len(pairs)))
        assert base(w, k) == _plain_demand(pairs, w, k)
        assert one(w, k) == _plain_demand(p1, w, k)
        assert two(w, k) == _plain_demand(p2, w, k)
        assert one.cost_sum(k) == sum(c for _, c in p1[:k])
        assert two.cost_sum(k) == sum(c for _, c in p2[:k])
