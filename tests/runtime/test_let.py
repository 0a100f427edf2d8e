"""LET by stamps: the producer job each consumer job saw equals the analysed data-age
model, on harmonic and non-harmonic periods, with offsets and deadlines (D < T, D > T),
in one interpreter (virtual clock: exact) and across OS processes (real time)."""

from __future__ import annotations

import os
from math import gcd

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.runtime import RunOptions, run
from metah_py.runtime.records import Flag
from tests.runtime.helpers import let_expected, need_realtime, spec_of, virtual

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))


def _model(tp: int, op: int, dp: int, tc: int, oc: int, cp: int = 100, cc: int = 100,
           timing: str = "delayed") -> str:
    """A producer P and a consumer C (periods, offsets, deadlines in ms; execution times
    in us)."""
    return f"""
type T;
processor cpu is scheduling => rate_monotonic; end cpu;
process P is
  o : out data T;
attributes
  period => {tp} ms; offset => {op} ms; deadline => {dp} ms; execution_time => {cp} us;
end P;
process C is
  i : in data T;
attributes
  period => {tc} ms; offset => {oc} ms; execution_time => {cc} us;
end C;
application a is
  processes P, C;
  connections P.o -> C.i {{ timing => {timing}; }};
  on cpu;
end a;
"""


def _check(tp: int, op: int, dp: int, tc: int, oc: int) -> None:
    ms = 1_000_000
    app = spec_of(_model(tp, op, dp, tc, oc))
    conn = app.connections[0]
    h = app.hyperperiod()
    res = virtual(app, (max(op, oc) + dp) * ms + 3 * h)
    c = app.index("C")
    ages = set()
    for r in res.records:
        if r.process != c:
            continue
        want = let_expected(r.release_ns, tp * ms, op * ms, dp * ms)
        assert r.inputs[0] == (-1 if want is None else want), (r.job, r.inputs, want)
        assert not r.flags & Flag.STALE
        if want is not None:
            ages.add(r.release_ns - (op * ms + want * tp * ms))
    # Exactly the analysed ages (the coset D_p + x + k g, Chinese remainder theorem),
    # every one of them observed within a few hyperperiods.
    g = gcd(tp, tc) * ms
    assert conn.age_step_ns == g
    assert conn.max_age_ns is not None
    analysed = set(range(conn.min_age_ns, conn.max_age_ns + 1, g))
    assert ages == analysed
    assert res.stats.ok, [f.message for f in res.stats.findings]


def test_over_sampling_harmonic() -> None:
    _check(tp=40, op=0, dp=40, tc=10, oc=0)


def test_under_sampling_harmonic() -> None:
    _check(tp=10, op=0, dp=10, tc=40, oc=0)


def test_non_harmonic_with_offsets() -> None:
    _check(tp=6, op=1, dp=6, tc=4, oc=3)


def test_constrained_producer_deadline() -> None:
    _check(tp=10, op=0, dp=3, tc=7, oc=2)


def test_producer_deadline_beyond_its_period() -> None:
    """D > T: several producer jobs are in flight; the buffer keeps them all."""
    _check(tp=5, op=0, dp=12, tc=3, oc=1)


@settings(max_examples=max(20, EXAMPLES // 3), deadline=None,
          suppress_health_check=[HealthCheck.too_slow])
@given(st.sampled_from((2, 3, 4, 5, 6, 8, 10, 12)), st.sampled_from((2, 3, 4, 5, 6, 8, 12)),
       st.integers(0, 7), st.integers(0, 7), st.integers(1, 20))
def test_let_matches_the_analysis(tp: int, tc: int, op: int, oc: int, dp: int) -> None:
    _check(tp, op % tp, max(dp, 1), tc, oc % tc)


def test_immediate_reads_the_same_frame() -> None:
    ms = 1_000_000
    app = spec_of(_model(10, 0, 10, 10, 0, timing="immediate"))
    res = virtual(app, 100 * ms)
    c = app.index("C")
    seen = [r.inputs[0] for r in res.records if r.process == c]
    assert seen == list(range(10))


def test_fresh_and_values_seen_by_node_code(tmp_path, monkeypatch) -> None:  # type: ignore[no-untyped-def]
    """Node code sees the values (not just the stamps): P publishes its job index * 10;
    C over-samples (4:1) and records inputs, freshness and producer jobs."""
    mod = tmp_path / "letnodes.py"
    mod.write_text(
        "seen = []\n"
        "def P(ctx):\n"
        "    ctx.outputs['o'] = ctx.job * 10\n"
        "def C(ctx):\n"
        "    seen.append((ctx.job, ctx.inputs['i'], ctx.fresh['i'], ctx.input_jobs['i'],"
        " ctx.stale['i']))\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    ms = 1_000_000
    app = spec_of(_model(40, 0, 40, 10, 0))
    res = run(app, options=RunOptions(duration_ns=200 * ms, isolation="none",
                                      clock="virtual", impl="letnodes"))
    import letnodes  # type: ignore[import-not-found]

    assert res.stats.ok
    got = letnodes.seen
    # jobs 0-3 see nothing (P's first value is visible at 40 ms), 4-7 see P job 0 ...
    assert got[0] == (0, None, False, None, False)
    assert got[4] == (4, 0, True, 0, False)
    assert got[5] == (5, 0, False, 0, False)
    assert got[8] == (8, 10, True, 1, False)


def test_across_processes_in_real_time() -> None:
    """Process isolation: the same stamps select the same producer jobs, whatever the
    arrival order (timing is not asserted; a stale read is flagged, never silent)."""
    ms = 1_000_000
    app = spec_of(_model(6, 1, 6, 4, 3, cp=1000, cc=1000))
    res = run(app, options=RunOptions(duration_ns=240 * ms, isolation="process",
                                      synthetic="worst"))
    c = app.index("C")
    checked = 0
    for r in res.records:
        if r.process != c or r.flags & Flag.SKIPPED or r.start_ns < 0:
            continue
        if r.stale & 1:
            assert r.flags & Flag.STALE
            continue
        want = let_expected(r.release_ns, 6 * ms, 1 * ms, 6 * ms)
        assert r.inputs[0] == (-1 if want is None else want)
        checked += 1
    assert checked >= 10  # not vacuous (a loaded machine may make many reads stale)
    assert not any(f.kind == "semantics" for f in res.stats.findings)


def test_a_late_producer_makes_a_stale_read_never_a_silent_old_one() -> None:
    """P (10 ms, deadline 3 ms) overruns to 6 ms; C (5 ms, offset 4 ms, higher priority)
    preempts it at 4 ms + 10 k, when P's job k should be visible (since 3 ms) but is not
    published yet: the read is flagged stale (the previous value is given, marked), and
    the report says so; every read that is not flagged is exact."""
    need_realtime()  # C must preempt P: that takes SCHED_FIFO priorities
    ms = 1_000_000
    text = """
type T;
processor cpu is end cpu;
process P is
  o : out data T;
attributes
  period => 10 ms; deadline => 3 ms;
  nodes => (work => 2 ms { implementation => "metah_py.runtime.synthetic:overrun"; });
end P;
process C is
  i : in data T;
attributes
  period => 5 ms; offset => 4 ms;
  nodes => (use => 100 us { implementation => "metah_py.runtime.synthetic:burn"; });
end C;
application a is processes P, C; connections P.o -> C.i; on cpu; end a;
"""
    app = spec_of(text)
    res = run(app, options=RunOptions(duration_ns=100 * ms, isolation="process"))
    c = app.index("C")
    reads = [r for r in res.records if r.process == c and r.start_ns >= 0]
    stale = [r for r in reads if r.stale & 1]
    assert stale and all(r.flags & Flag.STALE for r in stale)
    # at 4 ms + 10 k at least (P, demoted once past its budget, may finish later still)
    assert any((r.release_ns - 4 * ms) % (10 * ms) == 0 for r in stale)
    for r in reads:
        if not r.stale & 1:
            want = let_expected(r.release_ns, 10 * ms, 0, 3 * ms)
            assert r.inputs[0] == (-1 if want is None else want)
        else:  # the newest older value, never a value the analysis does not allow
            want = let_expected(r.release_ns, 10 * ms, 0, 3 * ms)
            assert want is not None and r.inputs[0] < want
    assert any(f.kind == "stale" for f in res.stats.findings)
