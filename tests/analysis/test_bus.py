"""Message response times on a bus (``metah_py.analysis.bus``): hand-worked CAN figures
and, for both policies, safety against the exhaustive brute force of
:mod:`tests.analysis._jitter_bf` (non-preemptive fixed priority; FIFO with every order of
simultaneous releases), which explores every queuing instant within the jitter."""

from __future__ import annotations

import os
from fractions import Fraction

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis.bus import MessageStream, analyse_bus, transmission_ns
from tests.analysis._jitter_bf import BfTask, explore

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "60"))
SETTINGS = settings(max_examples=EXAMPLES, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


def test_transmission_time_rounds_up() -> None:
    # 8 bytes + 71 bits (CAN 2.0A worst case with stuffing: 135 bits) at 500 kbit/s
    assert transmission_ns(8, 71, 500_000) == 270_000
    # 1 byte + 0 overhead at 3 Mbit/s: 8 / 3e6 s = 2666.67 ns -> 2667
    assert transmission_ns(1, 0, 3_000_000) == 2667


def test_can_hand_example() -> None:
    # 1 Mbit/s (tau = 1000 ns): a (hi) C=100 us T=1 ms J=0; b C=200 us T=2 ms J=300 us;
    # c (lo) C=150 us T=5 ms J=0.
    a = MessageStream("a", 1_000_000, 0, 100_000, 3)
    b = MessageStream("b", 2_000_000, 300_000, 200_000, 2)
    c = MessageStream("c", 5_000_000, 0, 150_000, 1)
    res = analyse_bus("can", "fixed_priority", [a, b, c], 1_000_000, 10_000)
    ra, rb, rc = res.messages
    # a: B = 200 us (b's frame), w = 200 us -> R = 0 + 200 + 100 = 300 us
    assert (ra.blocking_ns, ra.response_ns, ra.delivery_ns) == (200_000, 300_000, 310_000)
    # b: B = 150, w = 150 + ceil((w + 0 + 1 us) / 1 ms) 100 -> 250 -> R = 300 + 250 + 200
    assert rb.response_ns == 750_000
    # c: B = 0, w = ceil((w+1us)/1ms)100 + ceil((w+300us+1us)/2ms)200 -> 300 -> R = 450 us
    assert rc.response_ns == 450_000
    assert res.feasible


def test_overloaded_bus_is_unbounded() -> None:
    s = [MessageStream("a", 10, 0, 6, 2), MessageStream("b", 10, 1, 5, 1)]
    for policy in ("fixed_priority", "fifo"):
        res = analyse_bus("b", policy, s, 1_000_000_000, 0)
        assert not res.feasible and all(m.response_ns is None for m in res.messages)


@st.composite
def streams(draw: st.DrawFn) -> list[MessageStream]:
    n = draw(st.integers(1, 3))
    out = []
    prios = draw(st.permutations(list(range(n))))
    for i in range(n):
        t = draw(st.integers(2, 8))
        out.append(MessageStream(f"m{i}", t, draw(st.integers(0, t)),
                                 draw(st.integers(1, min(3, t))), prios[i]))
    while sum(Fraction(s.cost_ns, s.period_ns) for s in out) >= 1:
        out.pop()
    return out or [MessageStream("m0", 4, 0, 1, 0)]


def _brute(ss: list[MessageStream], policy: str) -> tuple[int, ...]:
    order = sorted(range(len(ss)), key=lambda i: -ss[i].priority)
    rank = [0] * len(ss)
    for r, i in enumerate(order):
        rank[i] = r
    cap = 6 * max(s.period_ns + (s.jitter_ns or 0) for s in ss)
    res = explore([BfTask(s.period_ns, cap, s.cost_ns, s.jitter_ns or 0) for s in ss],
                  False, rank, cap, policy=policy)
    assert not any(res.over_cap)
    return res.max_response


@SETTINGS
@given(streams())
def test_fixed_priority_bus_is_safe(ss: list[MessageStream]) -> None:
    # bandwidth 1 Gbit/s: tau_bit = 1 ns = the brute force's tick
    res = analyse_bus("b", "fixed_priority", ss, 1_000_000_000, 0)
    seen = _brute(ss, "npfp")
    for m, s in zip(res.messages, seen, strict=True):
        assert m.response_ns is not None and s <= m.response_ns, (m, s)


@SETTINGS
@given(streams())
def test_fifo_bus_bound_is_safe(ss: list[MessageStream]) -> None:
    res = analyse_bus("b", "fifo", ss, 1_000_000_000, 0)
    seen = _brute(ss, "fifo")
    for m, s in zip(res.messages, seen, strict=True):
        assert m.response_ns is not None and s <= m.response_ns, (m, s)
