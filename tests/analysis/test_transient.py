"""Mode-change transients (``metah_py.analysis.transient``) against an independent tick
simulator that tries every request instant over two old hyperperiods and varied phasings
of the old and unchanged tasks: no simulated response or latency may exceed the analysis,
and when the analysis says feasible no simulated job misses."""

from __future__ import annotations

import os
from math import lcm

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis.transient import ChangeTask, Role, minimal_offset, transient
from tests.analysis._mode_sim import SimTask, run

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 3)
FAST = settings(max_examples=EXAMPLES, deadline=None,
                suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])

PERIODS = (4, 5, 6, 8, 10, 12, 15, 20)


@st.composite
def change_sets(draw: st.DrawFn) -> tuple[list[ChangeTask], list[int]]:
    n = draw(st.integers(2, 5))
    tasks = []
    phases = []
    for k in range(n):
        role = draw(st.sampled_from(list(Role)))
        period = draw(st.sampled_from(PERIODS))
        cost = draw(st.integers(1, max(1, period // 2)))
        deadline = draw(st.integers(cost, period))
        tasks.append((role, cost, period, deadline, k))
        phases.append(draw(st.integers(0, period - 1)))
    # ranks: a random total order (explicit priorities); sometimes a changed pair
    order = draw(st.permutations(range(n)))
    out = [ChangeTask(f"t{k}", f"t{k}", role, cost, period, deadline, order[k])
           for role, cost, period, deadline, k in tasks]
    if n >= 3 and draw(st.booleans()):
        a = out[0]
        b = out[1]
        # the old and new version of one process share a priority
        out[0] = ChangeTask("p@old", "p", Role.OLD, a.cost_ns, a.period_ns, a.deadline_ns,
                            a.rank)
        out[1] = ChangeTask("p@new", "p", Role.NEW, b.cost_ns, b.period_ns, b.deadline_ns,
                            a.rank)
    return out, phases


def _check(tasks: list[ChangeTask], phases: list[int], delta: int, draw_exec: bool,
           seed: int) -> None:
    tr = transient(tasks, delta)
    old = [t for t in tasks if t.role is not Role.NEW] or tasks
    h_old = lcm(*(t.period_ns for t in old))
    h_all = lcm(*(t.period_ns for t in tasks))
    sim = [SimTask(t.role.value, t.cost_ns, t.period_ns, t.deadline_ns, t.rank, ph)
           for t, ph in zip(tasks, phases, strict=True)]
    for y in range(0, 2 * h_old):
        stop = y + delta + 2 * h_all + max(t.period_ns for t in tasks)

        def ex(i: int, k: int, y: int = y) -> int:
            return 1 + (i * 7 + k * 13 + y + seed) % tasks[i].cost_ns if draw_exec \
                else tasks[i].cost_ns

        res = run(sim, y, delta, stop, ex, drain=4 * h_all + sum(t.cost_ns for t in tasks))
        for row, seen, miss in zip(tr.tasks, res.worst, res.missed, strict=True):
            if row.meets:
                assert not miss, (row, y, res)
            if row.response_ns is not None and row.meets:
                assert seen is not None and seen <= row.response_ns, (row, y, seen)
        if tr.feasible:
            lat = tr.latency_ns
            assert lat is not None and res.latency is not None
            assert res.latency <= lat, (y, res.latency, lat)


@FAST
@given(change_sets(), st.integers(0, 12), st.booleans(), st.integers(0, 99))
def test_transient_bounds_every_request_instant(data: tuple[list[ChangeTask], list[int]],
                                                delta: int, draw_exec: bool,
                                                seed: int) -> None:
    tasks, phases = data
    _check(tasks, phases, delta, draw_exec, seed)


@FAST
@given(change_sets())
def test_minimal_offset_is_safe(data: tuple[list[ChangeTask], list[int]]) -> None:
    """At the offset the analysis chooses, simulation finds no miss and no longer
    latency; one nanosecond less is not proven safe (the offset is the smallest)."""
    tasks, phases = data
    tr, ok = minimal_offset(tasks)
    if not ok:
        return
    assert tr.feasible
    _check(tasks, phases, tr.delta_ns, False, 0)
    if tr.delta_ns > 0:
        assert not transient(tasks, tr.delta_ns - 1).feasible


def _brute_worst(tasks: list[ChangeTask], delta: int) -> tuple[list[int | None], int | None]:
    """Worst simulated responses and latency over every request instant and every
    phasing of the old and unchanged tasks (small sets only)."""
    from itertools import product

    old = [t for t in tasks if t.role is not Role.NEW]
    h_old = lcm(*(t.period_ns for t in old))
    h_all = lcm(*(t.period_ns for t in tasks))
    worst: list[int | None] = [0] * len(tasks)
    lat: int | None = 0
    ranges = [range(t.period_ns) if t.role is not Role.NEW else range(1) for t in tasks]
    for phases in product(*ranges):
        sim = [SimTask(t.role.value, t.cost_ns, t.period_ns, t.deadline_ns, t.rank, ph)
               for t, ph in zip(tasks, phases, strict=True)]
        for y in range(h_old):
            res = run(sim, y + h_old, delta, y + h_old + delta + 2 * h_all)
            for k, r in enumerate(res.worst):
                w = worst[k]
                worst[k] = None if r is None or w is None else max(w, r)
            lat = None if res.latency is None or lat is None else max(lat, res.latency)
    return worst, lat


def test_old_jobs_before_the_request_then_the_new_release() -> None:
    """Hand-worked: old ``j`` (1 every 4, highest), new ``n`` (4 every 40), unchanged
    ``i`` (10 every 40, lowest). With ``j`` released at s, s+4, s+8, s+12, the request
    at s+13 and ``n`` released at once (delta 0), ``i`` (released at s) needs
    10 + 4 + 4 = 18: neither steady state (old mode 14, new mode 14) nor a request right
    after the busy period starts (15) shows it. The analysis gives 18 and brute force
    attains it; ``n`` waits for nothing (the old ``j`` job before the request is done)."""
    tasks = [ChangeTask("j", "j", Role.OLD, 1, 4, 4, 0),
             ChangeTask("n", "n", Role.NEW, 4, 40, 40, 1),
             ChangeTask("i", "i", Role.UNCHANGED, 10, 40, 40, 2)]
    tr = transient(tasks, 0)
    assert [r.response_ns for r in tr.tasks] == [1, 4, 18]
    assert tr.tasks[2].request_offset_ns == 13
    worst, lat = _brute_worst(tasks, 0)
    assert worst == [1, 4, 18]
    assert tr.latency_ns == 0 and lat == 0


def test_minimal_offset_and_latency_hand_worked() -> None:
    """New ``b`` (3 every 6, D 3, highest), old ``a`` (3 every 6, D 6), unchanged ``c``
    (2 every 12, lowest). The analysis equals brute force (every phasing, every request
    instant) at every offset 0..7: responses (3, 6, 11) at offset 0, (3, 6, 8) at 1,
    (3, 3, 8) at 2 and 3, (3, 3, 5) from 4 on; latency 5 at offset 0 and 1 (an old ``a``
    job still running), then the offset itself. The minimal offset is 0."""
    tasks = [ChangeTask("b", "b", Role.NEW, 3, 6, 3, 0),
             ChangeTask("a", "a", Role.OLD, 3, 6, 6, 1),
             ChangeTask("c", "c", Role.UNCHANGED, 2, 12, 12, 2)]
    tr, ok = minimal_offset(tasks)
    assert ok and tr.delta_ns == 0
    expected = {0: ([3, 6, 11], 5), 1: ([3, 6, 8], 5), 2: ([3, 3, 8], 2),
                3: ([3, 3, 8], 3), 4: ([3, 3, 5], 4), 7: ([3, 3, 5], 7)}
    for delta, (resp, lat) in expected.items():
        t = transient(tasks, delta)
        assert [r.response_ns for r in t.tasks] == resp and t.latency_ns == lat
        assert _brute_worst(tasks, delta) == (resp, lat)


def test_minimal_offset_is_tight() -> None:
    """New ``b`` (2 every 10, highest), old ``a`` (2 every 10), unchanged ``c`` (2 every
    20, D 4, lowest). Released at once, ``b`` lands between an old ``a`` job and ``c``:
    ``c`` released at Y-1 waits for ``a`` (to Y+1), runs 1, is preempted by ``b`` at
    Y+2 and ends at Y+5 (6 > 4). The analysis' minimal offset is 3 (``c`` responds in 4,
    latency 3), and brute force confirms both: offset 3 is safe, offset 2 misses."""
    tasks = [ChangeTask("b", "b", Role.NEW, 2, 10, 10, 0),
             ChangeTask("a", "a", Role.OLD, 2, 10, 10, 1),
             ChangeTask("c", "c", Role.UNCHANGED, 2, 20, 4, 2)]
    tr, ok = minimal_offset(tasks)
    assert ok and tr.delta_ns == 3 and tr.latency_ns == 3
    assert [r.response_ns for r in tr.tasks] == [2, 2, 4]
    assert _brute_worst(tasks, 3) == ([2, 2, 4], 3)
    assert _brute_worst(tasks, 2)[0] == [2, 2, 6]
    assert not transient(tasks, 2).feasible


# --- EDF ---------------------------------------------------------------------------------


def _check_edf(tasks: list[ChangeTask], phases: list[int], delta: int, draw_exec: bool,
               seed: int) -> bool:
    from metah_py.analysis.transient import edf_transient

    tr = edf_transient(tasks, delta)
    if not tr.feasible:
        return False
    old = [t for t in tasks if t.role is not Role.NEW] or tasks
    h_old = lcm(*(t.period_ns for t in old))
    h_all = lcm(*(t.period_ns for t in tasks))
    sim = [SimTask(t.role.value, t.cost_ns, t.period_ns, t.deadline_ns, t.rank, ph)
           for t, ph in zip(tasks, phases, strict=True)]
    lat = tr.latency_ns
    assert lat is not None
    for y in range(0, 2 * h_old):
        stop = y + delta + 2 * h_all + max(t.period_ns for t in tasks)

        def ex(i: int, k: int, y: int = y) -> int:
            return 1 + (i * 7 + k * 13 + y + seed) % tasks[i].cost_ns if draw_exec \
                else tasks[i].cost_ns

        res = run(sim, y, delta, stop, ex, drain=4 * h_all + sum(t.cost_ns for t in tasks),
                  edf=True)
        assert not any(res.missed), (tasks, y, res)
        assert res.latency is not None and res.latency <= lat, (y, res.latency, lat)
    return True


@FAST
@given(change_sets(), st.integers(0, 12), st.booleans(), st.integers(0, 99))
def test_edf_transient_feasible_means_no_simulated_miss(
        data: tuple[list[ChangeTask], list[int]], delta: int, draw_exec: bool,
        seed: int) -> None:
    tasks, phases = data
    _check_edf(tasks, phases, delta, draw_exec, seed)


@FAST
@given(change_sets())
def test_edf_minimal_offset_is_safe(data: tuple[list[ChangeTask], list[int]]) -> None:
    from metah_py.analysis.transient import edf_minimal_offset, edf_transient

    tasks, phases = data
    tr = edf_minimal_offset(tasks)
    if not tr.feasible:
        return
    assert _check_edf(tasks, phases, tr.delta_ns, False, 0)
    if tr.delta_ns > 0:
        assert not edf_transient(tasks, tr.delta_ns - 1).feasible


def test_edf_minimal_offset_hand_worked() -> None:
    """The FP example of ``test_minimal_offset_is_tight`` under EDF: ``c`` (D 4) is
    released just before the request with an old ``a`` job (D 10); EDF runs ``c``
    first, so the new ``b`` can start at once (offset 0): every phasing and request
    instant is simulated; the latency is an old job's deadline minus 1 ns."""
    from metah_py.analysis.transient import edf_minimal_offset

    tasks = [ChangeTask("b", "b", Role.NEW, 2, 10, 10, 0),
             ChangeTask("a", "a", Role.OLD, 2, 10, 10, 1),
             ChangeTask("c", "c", Role.UNCHANGED, 2, 20, 4, 2)]
    tr = edf_minimal_offset(tasks)
    assert tr.feasible and tr.delta_ns == 0 and tr.latency_ns == 9
    assert _check_edf(tasks, [0, 0, 0], 0, False, 0)


def test_edf_old_jobs_before_the_request_then_the_new_release() -> None:
    """Under EDF: old ``j`` (1 every 3, D 3), new ``n`` (2, D 3), unchanged ``i`` (6 every
    20, D 10). With ``j`` released at 0, 3, 6, the request at 7 and ``n`` at once, the
    window [0, 10) holds 3 + 2 + 6 = 11 > 10: ``i`` misses (brute force shows it), though
    each steady state (9 and 8 in that window) and a request right after 0 (9) fit. The
    analysis finds it and delays ``n``."""
    from metah_py.analysis.transient import edf_minimal_offset, edf_transient

    tasks = [ChangeTask("j", "j", Role.OLD, 1, 3, 3, 0),
             ChangeTask("n", "n", Role.NEW, 2, 20, 3, 1),
             ChangeTask("i", "i", Role.UNCHANGED, 6, 20, 10, 2)]
    at0 = edf_transient(tasks, 0)
    assert at0.feasible is False and at0.window_ns == 10 and at0.demand_ns == 11
    sim = [SimTask(t.role.value, t.cost_ns, t.period_ns, t.deadline_ns, t.rank)
           for t in tasks]
    assert run(sim, 7, 0, 60, edf=True).missed[2]
    best = edf_minimal_offset(tasks)
    assert best.feasible and best.delta_ns > 0
    assert _check_edf(tasks, [0, 0, 0], best.delta_ns, False, 0)
