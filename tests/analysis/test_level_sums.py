"""The vectorised level sums of the reduced scheduling-point set equal the pure-Python
ones exactly (numpy ``int64`` only where every sum provably fits), and the production
breakdown path gives the sweep's answer on many interferers (where numpy is used)."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.scaling import fp_level_limit, level_sums


@settings(max_examples=200, deadline=None)
@given(st.lists(st.tuples(st.integers(1, 10**9), st.integers(0, 10**9),
                          st.integers(0, 10**6)), min_size=1, max_size=40),
       st.lists(st.integers(0, 10**12), min_size=1, max_size=50),
       st.integers(0, 10**9), st.integers(0, 10**6))
def test_numpy_and_python_sums_agree(tasks: list[tuple[int, int, int]], points: list[int],
                                     ar: int, br: int) -> None:
    periods = [t for t, _, _ in tasks] + [10**9]
    a = [x for _, x, _ in tasks] + [ar]
    b = [y for _, _, y in tasks] + [br]
    r = len(tasks)
    hp = list(range(r))
    pts = sorted(points)
    exact = level_sums(pts, a, b, periods, r, hp, use_numpy=False)
    fast = level_sums(pts, a, b, periods, r, hp, use_numpy=True)
    assert fast == exact
    for t, big_a in zip(pts, exact[0], strict=True):
        assert big_a == ar + sum(-(-t // periods[j]) * a[j] for j in hp)


@settings(max_examples=30, deadline=None)
@given(st.lists(st.integers(5, 2_000), min_size=30, max_size=40), st.data())
def test_production_limit_is_the_sweep_with_many_interferers(
        periods: list[int], data: st.DataObject) -> None:
    periods = sorted(periods)
    a = [data.draw(st.integers(0, max(1, p // 200))) for p in periods]
    b = [data.draw(st.integers(0, 2)) for _ in periods]
    r = len(periods) - 1
    a[r] = max(1, a[r])
    deadline = data.draw(st.integers(1, periods[r]))
    sweep = fp_level_limit(a, b, periods, deadline, r, prune_above=10**12)
    prod = fp_level_limit(a, b, periods, deadline, r, prune_above=0)
    assert (prod.status, prod.value) == (sweep.status, sweep.value)
