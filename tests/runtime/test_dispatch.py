"""The one-interpreter executive (``--isolation none``) is the limited-preemptive
scheduler the analysis describes: on the virtual clock, every observed response is at most
the analysed worst case (``metah analyze --isolation none``), the lowest-priority process
attains it, and EDF misses nothing when the limited-preemption test says feasible. The
paper's Figure 8 misses under RM exactly where each analysis says."""

from __future__ import annotations

import os

from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.runtime.records import Flag
from tests.runtime.helpers import ROOT, spec_of, virtual

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))
PERIODS = (4, 5, 6, 8, 10, 12, 20)


@st.composite
def models(draw: st.DrawFn, policy: str) -> str:
    n = draw(st.integers(2, 4))
    procs = []
    budget = 0.95
    for i in range(n):
        period = draw(st.sampled_from(PERIODS))
        chunks = [draw(st.integers(1, max(1, period // 3))) for _ in range(draw(st.integers(1, 3)))]
        while len(chunks) > 1 and sum(chunks) / period > budget:
            chunks.pop()
        if sum(chunks) / period > budget:
            continue
        budget -= sum(chunks) / period
        deadline = draw(st.integers(sum(chunks), period))
        nodes = ", ".join(f"n{k} => {c} ms" for k, c in enumerate(chunks))
        procs.append(f"process p{i} is attributes period => {period} ms; "
                     f"deadline => {deadline} ms; nodes => ({nodes}); end p{i};")
    if len(procs) < 2:
        procs.append("process pad is attributes period => 20 ms; execution_time => 1 ms; "
                     "end pad;")
    names = [p.split()[1] for p in procs]
    return (f"processor cpu is scheduling => {policy}; end cpu;\n" + "\n".join(procs)
            + f"\napplication a is processes {', '.join(names)}; on cpu; end a;\n")


SLOW = settings(max_examples=max(20, EXAMPLES // 3), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


@SLOW
@given(models("deadline_monotonic"))
def test_fp_responses_within_the_limited_preemptive_analysis(text: str) -> None:
    app = spec_of(text)
    analysed = app.analysed("default", "none")
    assert analysed is not None
    res = virtual(app, 2 * app.hyperperiod())
    lowest = max(app.processes, key=lambda p: p.rank).name
    for p in res.stats.processes:
        a = analysed.of(p.name)
        assert a is not None
        if a.response_ns is None:
            continue
        assert p.response_max_ns is not None and p.response_max_ns <= a.response_ns
        if p.name == lowest:  # no blocking: the synchronous release is its critical instant
            assert p.response_max_ns == a.response_ns
        if a.schedulable:
            assert p.misses == 0


@SLOW
@given(models("edf"))
def test_edf_meets_every_deadline_when_the_test_says_feasible(text: str) -> None:
    app = spec_of(text)
    analysed = app.analysed("default", "none")
    assert analysed is not None
    res = virtual(app, 2 * app.hyperperiod())
    if analysed.feasible:
        assert all(p.misses == 0 for p in res.stats.processes)


def test_figure8_misses_where_each_analysis_says() -> None:
    text = (ROOT / "models" / "figure8.mh").read_text()
    app = spec_of(text)
    res = virtual(app, 70_000_000)  # two hyperperiods
    by = {p.name: p for p in res.stats.processes}
    # preemption between nodes only: B (one node of 3.25 ms) blocks A -- A is the one
    # that can miss, by the limited-preemptive analysis; B meets its deadlines here
    lim = app.analysed("default", "none")
    assert lim is not None
    a_lim, b_lim = lim.of("A"), lim.of("B")
    assert a_lim is not None and b_lim is not None
    assert not a_lim.schedulable and a_lim.response_ns == 5_250_000
    assert by["A"].response_max_ns is not None
    assert by["A"].response_max_ns <= 5_250_000
    assert by["B"].misses == 0
    # fully preemptive (process isolation): B misses, as the paper says
    full = app.analysed("default", "process")
    assert full is not None
    b_full = full.of("B")
    assert b_full is not None and not b_full.schedulable


def test_preemption_only_between_nodes() -> None:
    """A low-priority job is preempted at its node boundary, not inside a node."""
    text = """
processor cpu is end cpu;
process hi is attributes period => 5 ms; execution_time => 1 ms; offset => 1 ms; end hi;
process lo is attributes period => 20 ms; nodes => (a => 3 ms, b => 3 ms); end lo;
application x is processes hi, lo; on cpu; end x;
"""
    app = spec_of(text)
    res = virtual(app, 20_000_000, trace=True)
    hi, lo = app.index("hi"), app.index("lo")
    slices = [s for s in res.slices if s[1] == 0]
    # lo.a runs 0-3 ms (hi released at 1 ms waits), hi 3-4, lo.b 4-7
    assert (lo, 0, 0, 0, 3_000_000) in slices
    assert (hi, 0, 0, 3_000_000, 4_000_000) in slices
    assert (lo, 0, 1, 4_000_000, 7_000_000) in slices
    hi_first = next(r for r in res.records if r.process == hi and r.job == 0)
    assert hi_first.seen_ns == 3_000_000 and not hi_first.flags & Flag.MISSED


def test_seeded_draws_are_deterministic() -> None:
    text = """
processor cpu is end cpu;
process p is attributes period => 10 ms; nodes => (a => 1 ms .. 3 ms, b => 2 ms); end p;
application x is processes p; on cpu; end x;
"""
    app = spec_of(text)

    def execs(seed: int) -> list[int]:
        res = virtual(app, 200_000_000, synthetic="random", seed=seed)
        return [r.nodes_ns[0] for r in res.records]

    a, b = execs(1), execs(1)
    assert a == b and len(set(a)) > 5 and all(1_000_000 <= x <= 3_000_000 for x in a)
    assert execs(2) != a
