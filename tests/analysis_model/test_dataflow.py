"""Closed-form data ages and queue capacities against a brute-force enumeration."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.dataflow import ProcTiming, Sampling, analyse_connection
from metah_py.model import Connection, PortKind, Timing

MS = 1_000_000


def brute(p: ProcTiming, c: ProcTiming) -> tuple[set[int], int]:
    """Ages read and max events per consumer window, by enumerating instants in steady
    state (two hyperperiods after everything has started)."""
    from math import lcm

    h = lcm(p.period_ns, c.period_ns)
    start = max(p.offset_ns, c.offset_ns) + p.deadline_ns + 2 * h
    count = (start + 3 * h) // p.period_ns + 2
    pubs = [p.offset_ns + j * p.period_ns + p.deadline_ns for j in range(count)]
    ages: set[int] = set()
    most = 0
    k0 = (start - c.offset_ns) // c.period_ns + 1
    for k in range(k0, k0 + h // c.period_ns + 1):
        a = c.offset_ns + k * c.period_ns
        latest = max(v for v in pubs if v <= a)
        ages.add(a - (latest - p.deadline_ns))
        most = max(most, sum(1 for v in pubs if a - c.period_ns < v <= a))
    return ages, most


periods = st.sampled_from([1, 2, 3, 4, 5, 6, 7, 10, 12, 15, 20, 25]).map(lambda x: x * MS)


@settings(max_examples=200, deadline=None)
@given(periods, periods, st.integers(0, 30), st.integers(0, 30), st.integers(1, 100))
def test_delayed_ages_and_queue_match_enumeration(tp: int, tc: int, op: int, oc: int,
                                                   dfrac: int) -> None:
    dp = max(1, tp * dfrac // 100)
    p = ProcTiming(tp, dp, op * MS // 3, 0, dp)
    c = ProcTiming(tc, tc, oc * MS // 7, 0, tc)
    conn = Connection("p", "o", "c", "i")
    r = analyse_connection(conn, PortKind.DATA, None, None, p, c)
    ages, most = brute(p, c)
    assert r.min_age_ns == min(ages)
    assert r.max_age_ns == max(ages)
    assert r.exact_age
    q = analyse_connection(conn, PortKind.EVENT_DATA, None, None, p, c)
    assert q.queue_needed is not None and q.queue_needed >= max(most, 1)
    if p.offset_ns + p.deadline_ns + p.period_ns > c.offset_ns:  # no start-up backlog
        assert q.queue_needed == max(most, 1)


def test_paper_goal_data_age() -> None:
    """RT-MLab: navigate (100 ms) may act on 500 ms old goal data (500 ms producer)."""
    goal = ProcTiming(500 * MS, 500 * MS, 0, 1 * MS, 2 * MS)
    steer = ProcTiming(100 * MS, 100 * MS, 0, 37 * MS, 40 * MS)
    r = analyse_connection(Connection("goal_input", "goal", "steer", "goal"), PortKind.DATA,
                           None, None, goal, steer)
    assert r.sampling is Sampling.OVER_SAMPLING and (r.ratio_num, r.ratio_den) == (5, 1)
    assert r.slots == 2
    assert (r.min_age_ns, r.max_age_ns) == (500 * MS, 900 * MS)


def test_under_sampling_queue_overflow() -> None:
    fast = ProcTiming(10 * MS, 10 * MS, 0, 1 * MS, 2 * MS)
    slow = ProcTiming(35 * MS, 35 * MS, 0, 1 * MS, 2 * MS)
    conn = Connection("fast", "e", "slow", "e", queue_size=3)
    r = analyse_connection(conn, PortKind.EVENT_DATA, None, None, fast, slow)
    assert r.sampling is Sampling.UNDER_SAMPLING
    assert r.queue_needed == 4 and r.overflow


def test_immediate_same_frame() -> None:
    """Validation guarantees same-frame precedence: the consumer job starts after the
    producer job of its frame, at most ``R_c - C_c`` after the release; it takes a later
    producer job only if that one completed before it started."""
    p = ProcTiming(10 * MS, 10 * MS, 0, 2 * MS, 6 * MS)
    c = ProcTiming(10 * MS, 10 * MS, 0, 1 * MS, 8 * MS)
    conn = Connection("p", "o", "c", "i", timing=Timing.IMMEDIATE)
    r = analyse_connection(conn, PortKind.EVENT_DATA, 1, None, p, c)
    assert (r.min_age_ns, r.max_age_ns) == (2 * MS, 7 * MS)
    assert r.queue_needed == 1 and not r.overflow and r.queue_exact is True
    assert r.terms is not None and (r.terms.forward_min_ns, r.terms.forward_max_ns) == (0, 0)
    late = ProcTiming(10 * MS, 30 * MS, 0, 1 * MS, 25 * MS)  # starts up to 24 ms late
    r = analyse_connection(conn, PortKind.EVENT_DATA, 1, None, p, late)
    assert r.queue_needed == 3 and r.overflow and r.events_lost == 2
    d = analyse_connection(conn, PortKind.DATA, None, None, p, late)
    assert d.slots == 2 and d.terms is not None and d.terms.backward_min_ns == -20 * MS


def _one_cpu(procs: list[tuple[str, int, int, int, int]], conn: tuple[str, str, str],
             ) -> tuple[int | None, bool, int]:
    """Analyse one data connection on one RM processor (``(name, period, deadline,
    wcet, priority)``, all ms) and simulate it: (slots, slots exact, observed)."""
    from metah_py.analysis.rta import response_times
    from metah_py.analysis.taskset import Policy, Task, TaskSet
    from tests.analysis_model.portsim import SimConn, SimProc, run

    tasks = tuple(Task(n, t * MS, d * MS, c * MS, priority=pr) for n, t, d, c, pr in procs)
    ts = TaskSet(tasks, Policy.FIXED_PRIORITY)
    resp = {r.task: r.response_ns for r in response_times(ts).responses}
    timing = {n: ProcTiming(t * MS, d * MS, 0, c * MS, resp[n]) for n, t, d, c, _ in procs}
    src, dst, kind = conn
    r = analyse_connection(Connection(src, "o", dst, "i", timing=Timing(kind)),
                           PortKind.DATA, None, None, timing[src], timing[dst])
    sim = run([SimProc(n, "cpu", t * MS, d * MS, 0, c * MS, c * MS, pr)
               for n, t, d, c, pr in procs], [SimConn(src, dst, kind, False)], [],
              {"cpu": Policy.FIXED_PRIORITY})
    return r.slots, r.slots_exact, sim.conns[0].max_live


SPAN = [("p", 8, 8, 1, 3), ("x", 16, 16, 5, 2), ("c", 8, 16, 4, 1)]


def test_let_readers_that_outlive_a_publication_hold_a_slot() -> None:
    """The reader (8 ms period, 16 ms deadline) runs up to 11 ms: the value it read is
    superseded at its next dispatch while it still uses it."""
    slots, exact, seen = _one_cpu(SPAN, ("p", "c", "delayed"))
    assert seen == 3 and slots is not None and slots >= seen and not exact


def test_immediate_reader_past_its_period_needs_a_second_slot() -> None:
    slots, exact, seen = _one_cpu(SPAN, ("p", "c", "immediate"))
    assert (slots, exact, seen) == (2, False, 2)
    slots, exact, seen = _one_cpu([("p", 4, 4, 1, 3), ("c", 4, 4, 2, 1)],
                                  ("p", "c", "immediate"))
    assert (slots, exact, seen) == (1, True, 1)
