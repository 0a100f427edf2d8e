"""Shared data locking (immediate ceiling) and ``preemptible => false`` in the runtime,
at node granularity (``metah_py.runtime.protocols``): the dispatch decisions on the
virtual clock (deterministic), a property test that every response of the one-interpreter
executive stays within ``metah analyze --isolation none`` on models with non-preemptive
processes and nodes and shared data, the priorities process isolation runs at, the node
API, and a real-clock run with process isolation whose responses stay within the fully
preemptive analysis (asserted when the run stayed within the analysis' assumptions)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.runtime import RunError, RunOptions, run
from metah_py.runtime.protocols import keeps_processor, running_rank, synthetic_sections
from metah_py.runtime.records import Flag
from tests.runtime.helpers import (
    node_module,
    realtime_permitted,
    spec_of,
    stolen_ns,
    virtual,
)

MS = 1_000_000
US = 1_000

MODEL = """\
processor cpu is
  scheduling => rate_monotonic;
  protocol => immediate_ceiling;
end cpu;
shared data pose is
  access => (hi => 500 us, lo => 1 ms);
end pose;
process hi is
attributes
  period => 10 ms;
  offset => 2 ms;
  execution_time => 1 ms;
end hi;
process lo is
attributes
  period => 20 ms;
  PREEMPTIBLE
  nodes => (n0 => 3 ms, n1 => 3 ms);
end lo;
application a is
  processes hi, lo;
  on cpu;
end a;
"""


def _starts(res: object, name: str) -> list[tuple[int, int]]:
    app = res.app  # type: ignore[attr-defined]
    idx = app.index(name)
    return sorted((r.start_ns, r.end_ns) for r in res.records  # type: ignore[attr-defined]
                  if r.process == idx)


def test_a_non_preemptive_job_keeps_the_processor_at_its_node_boundary() -> None:
    """hi arrives at 2 ms while lo's first node runs (0..3 ms). Preemptible, lo yields at
    the boundary: hi runs 3..4 ms, lo's second node 4..7 ms. ``preemptible => false``: lo
    runs both nodes (0..6 ms), hi 6..7 ms -- the 6 ms of blocking the analysis charges."""
    free = virtual(spec_of(MODEL.replace("PREEMPTIBLE", "")), 20 * MS)
    assert _starts(free, "hi")[0] == (3 * MS, 4 * MS)
    assert _starts(free, "lo")[0] == (0, 7 * MS)
    app = spec_of(MODEL.replace("PREEMPTIBLE", "preemptible => false;"))
    np = virtual(app, 20 * MS)
    assert _starts(np, "hi")[0] == (6 * MS, 7 * MS)
    assert _starts(np, "lo")[0] == (0, 6 * MS)
    analysed = app.analysed("default", "none")
    assert analysed is not None
    hi = analysed.of("hi")
    assert hi is not None and hi.response_ns == 7 * MS and hi.blocking_ns == 6 * MS
    for p in np.stats.processes:
        a = analysed.of(p.name)
        assert a is not None and a.response_ns is not None
        assert p.response_max_ns is not None and p.response_max_ns <= a.response_ns
    assert np.exit_status == 0


def test_spec_carries_the_protocols() -> None:
    app = spec_of(MODEL.replace("PREEMPTIBLE", "preemptible => false;"))
    hi, lo = app.process("hi"), app.process("lo")
    assert app.processor("cpu").protocol == "immediate_ceiling"
    assert not lo.preemptible and hi.preemptible
    assert [(x.name, x.critical_ns, x.ceiling_rank) for x in lo.locks] == [("pose", MS, 0)]
    assert [(x.name, x.critical_ns, x.ceiling_rank) for x in hi.locks] == [
        ("pose", 500 * US, 0)]


def test_running_rank_decisions() -> None:
    """The priorities process isolation runs a job at: its own rank; the top (rank 0) for
    a non-preemptive process or node; a held object's ceiling."""
    text = MODEL.replace("PREEMPTIBLE", "").replace(
        "nodes => (n0 => 3 ms, n1 => 3 ms);",
        "nodes => (n0 => 3 ms, n1 => 3 ms { preemptible => false; });")
    text = text.replace("access => (hi => 500 us, lo => 1 ms);",
                        "access => (mid => 500 us, lo => 1 ms);").replace(
        "process lo is", "process mid is attributes period => 15 ms; execution_time => "
        "1 ms; end mid;\nprocess lo is").replace("processes hi, lo;", "processes hi, mid, lo;")
    app = spec_of(text)
    hi, mid, lo = app.process("hi"), app.process("mid"), app.process("lo")
    assert (hi.rank, mid.rank, lo.rank) == (0, 1, 2)
    assert running_rank(lo, 0) == 2
    assert running_rank(lo, 0, ["pose"]) == 1  # ceiling: mid, not hi
    assert running_rank(lo, 1) == 0  # non-preemptive node
    assert running_rank(lo, None, ["pose"]) == 1
    assert running_rank(mid, 0, ["pose"]) == 1
    assert running_rank(hi, 0) == 0
    assert not keeps_processor(lo, True)
    np = spec_of(MODEL.replace("PREEMPTIBLE", "preemptible => false;")).process("lo")
    assert running_rank(np, 0) == running_rank(np, None) == 0
    assert keeps_processor(np, True) and not keeps_processor(np, False)
    # synthetic load: the first node long enough for every section holds them
    assert synthetic_sections(lo, (0, 1)) == (0, lo.locks)
    assert synthetic_sections(mid, (0,)) == (0, mid.locks)
    assert synthetic_sections(hi, (0,)) == (None, ())  # locks nothing
    assert synthetic_sections(lo, ()) == (None, ())


@pytest.fixture
def lnodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    return node_module(tmp_path, monkeypatch, "lnodes", (
        "seen = []\n"
        "def locking(ctx):\n"
        "    with ctx.lock('pose'):\n"
        "        seen.append((ctx.process, ctx.job))\n"
        "def long(ctx):\n"
        "    from metah_py.runtime.synthetic import burn_ns\n"
        "    with ctx.lock('pose'):\n"
        "        burn_ns(2_000_000)\n"
        "def wrong(ctx):\n"
        "    with ctx.lock('map'):\n"
        "        pass\n"))


def test_nodes_lock_shared_data(lnodes: object) -> None:
    text = MODEL.replace("PREEMPTIBLE", "").replace(
        "execution_time => 1 ms;", 'execution_time => 1 ms; implementation => '
        '"lnodes:locking";').replace(
        "nodes => (n0 => 3 ms, n1 => 3 ms);",
        'nodes => (n0 => 3 ms { implementation => "lnodes:wrong"; }, '
        'n1 => 3 ms { implementation => "lnodes:locking"; });')
    res = run(spec_of(text), options=RunOptions(duration_ns=20 * MS, isolation="none",
                                                clock="virtual"))
    assert ("hi", 0) in lnodes.seen  # type: ignore[attr-defined]
    lo = [r for r in res.records if r.process == res.app.index("lo")]
    assert lo and all(r.flags & Flag.EXCEPTION for r in lo)
    assert any("does not lock shared data 'map'" in n for n in res.notices)


def test_a_section_longer_than_declared_is_reported(lnodes: object) -> None:
    """hi declares 500 us on pose and holds it 2 ms of CPU time: the run says the
    analysed blocking is optimistic (real clock: CPU time is what a section costs)."""
    text = MODEL.replace("PREEMPTIBLE", "").replace(
        "execution_time => 1 ms;", 'execution_time => 3 ms; implementation => '
        '"lnodes:long";').replace(
        "nodes => (n0 => 3 ms, n1 => 3 ms);",
        'nodes => (n0 => 3 ms { implementation => "metah_py.runtime.synthetic:burn"; }, '
        'n1 => 3 ms { implementation => "metah_py.runtime.synthetic:burn"; });')
    res = run(spec_of(text), options=RunOptions(duration_ns=20 * MS, isolation="none",
                                                realtime=False))
    assert any("held shared data pose" in n and "optimistic" in n for n in res.notices), (
        res.notices)


def test_process_isolation_refuses_edf_with_protocols() -> None:
    text = MODEL.replace("PREEMPTIBLE", "").replace("rate_monotonic", "edf")
    with pytest.raises(RunError) as exc:
        run(spec_of(text), options=RunOptions(duration_ns=20 * MS, isolation="process",
                                              synthetic="worst"))
    assert exc.value.code == "MH566" and exc.value.exit_status == 2


PERIODS = (4, 5, 6, 8, 10, 12, 20)
EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150"))
SLOW = settings(max_examples=max(20, EXAMPLES // 3), deadline=None,
                suppress_health_check=[HealthCheck.too_slow])


@st.composite
def models(draw: st.DrawFn) -> str:
    """Random processes of 1-3 nodes, some ``preemptible => false`` (process or node),
    some sharing data under the immediate ceiling, synchronous or offset releases."""
    n = draw(st.integers(2, 4))
    procs, names, lens = [], [], []
    budget = 0.9
    for i in range(n):
        period = draw(st.sampled_from(PERIODS))
        chunks = [draw(st.integers(1, max(1, period // 3)))
                  for _ in range(draw(st.integers(1, 3)))]
        while len(chunks) > 1 and sum(chunks) / period > budget:
            chunks.pop()
        if sum(chunks) / period > budget:
            continue
        budget -= sum(chunks) / period
        deadline = draw(st.integers(sum(chunks), 2 * period))
        flags = [draw(st.booleans()) and draw(st.booleans()) for _ in chunks]
        nodes = ", ".join(f"n{k} => {c} ms" + (" { preemptible => false; }" if f else "")
                          for k, (c, f) in enumerate(zip(chunks, flags, strict=True)))
        np = "preemptible => false; " if draw(st.booleans()) and draw(st.booleans()) else ""
        off = draw(st.integers(0, period - 1)) if draw(st.booleans()) else 0
        procs.append(f"process p{i} is attributes period => {period} ms; "
                     f"deadline => {deadline} ms; offset => {off} ms; {np}"
                     f"nodes => ({nodes}); end p{i};")
        names.append(f"p{i}")
        lens.append(min(chunks))
    if len(procs) < 2:
        procs.append("process pad is attributes period => 20 ms; execution_time => 1 ms; "
                     "end pad;")
        names.append("pad")
        lens.append(1)
    users = [k for k in range(len(names)) if draw(st.booleans())]
    shared = ""
    if len(users) >= 2:
        acc = ", ".join(f"{names[k]} => {draw(st.integers(1, lens[k] * 2)) * 500} us"
                        for k in users)
        shared = f"shared data d is access => ({acc}); end d;\n"
    return (f"processor cpu is scheduling => deadline_monotonic; protocol => "
            f"immediate_ceiling; end cpu;\n{shared}" + "\n".join(procs)
            + f"\napplication a is processes {', '.join(names)}; on cpu; end a;\n")


@SLOW
@given(models())
def test_responses_within_the_analysis_with_protocols(text: str) -> None:
    """On the virtual clock (deterministic), every response of the one-interpreter
    executive is within the limited-preemptive analysis, non-preemptive processes and
    nodes and shared data included."""
    app = spec_of(text)
    analysed = app.analysed("default", "none")
    assert analysed is not None
    off = max(p.offset_ns for p in app.processes)
    res = virtual(app, off + 2 * app.hyperperiod())
    for p in res.stats.processes:
        a = analysed.of(p.name)
        assert a is not None
        if a.response_ns is None:
            continue
        assert p.response_max_ns is not None and p.response_max_ns <= a.response_ns, (
            p.name, p.response_max_ns, a.response_ns)
        if a.schedulable:
            assert p.misses == 0


RT_MODEL = """\
processor cpu is
  scheduling => rate_monotonic;
  protocol => immediate_ceiling;
  context_switch => 100 us;
  dispatch_overhead => 300 us;
end cpu;
shared data pose is
  access => (fast => 1 ms, slow => 4 ms);
end pose;
process fast is
attributes
  period => 20 ms;
  nodes => (read => 2 ms);
end fast;
process mid is
attributes
  period => 40 ms;
  preemptible => false;
  nodes => (a => 2 ms, b => 2 ms);
end mid;
process slow is
attributes
  period => 80 ms;
  nodes => (plan => 6 ms, act => 2 ms { preemptible => false; });
end slow;
application a is
  processes fast, mid, slow;
  on cpu;
end a;
"""


@pytest.mark.parametrize("isolation", ["process", "none"])
def test_real_clock_run_stays_within_the_analysis(isolation: str) -> None:
    """Synthetic worst-case load for 1.2 s on the real clock: ``slow`` holds ``pose``
    (ceiling: ``fast``) for 4 ms at the start of ``plan``, ``mid`` and ``slow.act`` are
    non-preemptive. Every measured response is within the analysis of the isolation that
    ran (fully preemptive with blocking for ``process``; between nodes for ``none``).
    A timing claim: asserted where SCHED_FIFO is permitted, the machine is not
    overloaded, and the run stayed within the analysis' assumptions (measured execution
    and overhead within the charged budget, release lateness within the slack)."""
    app = spec_of(RT_MODEL)
    res = run(app, options=RunOptions(duration_ns=1_200 * MS, isolation=isolation,
                                      synthetic="worst"))
    analysed = app.analysed("default", isolation)
    assert analysed is not None and analysed.feasible
    for p in res.stats.processes:
        assert p.jobs > 0 and p.exceptions == 0
    timing = realtime_permitted() and os.getloadavg()[0] <= 2 * (os.cpu_count() or 1)
    within = all(
        p.exec_max_ns is not None and p.overhead_max_ns is not None
        and p.exec_max_ns + p.overhead_max_ns <= p.declared_exec_ns + p.charged_overhead_ns
        and p.analysed_response_ns is not None and p.lateness_max_ns is not None
        and p.lateness_max_ns <= p.deadline_ns - p.analysed_response_ns
        for p in res.stats.processes)
    if timing and within:
        # responses are measured from the release instant on the grid: a release handled
        # late (within the slack, checked above) shifts them by at most that lateness;
        # time the machine took from the processor while jobs ran (a VM's steal: a
        # SCHED_FIFO thread pinned to its core still lost up to 5 ms inside 6 ms nodes on
        # this machine, quiet) is no part of the model, so it is taken out of each
        # response: the claim is about the work the runtime scheduled
        late = max(p.lateness_max_ns or 0 for p in res.stats.processes)
        index = {p.name: k for k, p in enumerate(app.processes)}
        for p in res.stats.processes:
            a = p.analysed_response_ns
            assert a is not None and p.response_max_ns is not None
            for r in res.records:
                if r.process == index[p.name] and r.end_ns >= 0:
                    response = r.end_ns - r.release_ns - stolen_ns(res.records, r)
                    assert response <= a + late, (p.name, r, a, late)




def _group_ranks(app: object, name: str, duration_ns: int) -> list[tuple[int, int]]:
    """Run the executive of one rate group as process isolation does (one process per
    executive) on the virtual clock, with a recording ``boost``: ``(time, rank)`` per
    priority change -- the decisions, without the kernel or timing."""
    import asyncio

    from metah_py.runtime.clock import VirtualClock
    from metah_py.runtime.executive import ExecOptions, Executive
    from metah_py.runtime.loader import resolve
    from metah_py.runtime.plan import plan_memory

    spec = app  # type: ignore[assignment]
    plan = plan_memory(spec, "process", 1 << 12)  # type: ignore[arg-type]
    log = plan.bind(memoryview(bytearray(plan.size)))
    plan.clear(log, 0)
    clock = VirtualClock()
    calls: list[tuple[int, int]] = []
    ex = Executive(spec, [spec.index(name)], clock=clock, plan=plan,  # type: ignore[arg-type,attr-defined]
                   log=log, impls=resolve(spec, None, True), devices={},  # type: ignore[arg-type]
                   node_config={}, options=ExecOptions(
                       duration_ns, duration_ns + 100 * MS, "process", "worst",
                       budget_timer=False,
                       boost=lambda r: calls.append((clock.now(), r))),
                   sink=lambda _r: None, notice=lambda _m: None)
    asyncio.run(ex.run())
    return calls


def test_process_isolation_priority_decisions() -> None:
    """The ranks a rate group asks the kernel for, in order: ``slow`` (rank 2) holds
    ``pose`` (ceiling: ``fast``, rank 0) for the first 4 ms of ``plan``, then runs at its
    own rank, then ``act`` (non-preemptive) at the top; ``mid`` (non-preemptive process)
    runs its whole job at the top; ``fast`` never changes."""
    app = spec_of(RT_MODEL)
    assert [lk.ceiling_rank for lk in app.process("slow").locks] == [0]
    slow = _group_ranks(app, "slow", 80 * MS)
    ovh = app.process("slow").overhead_ns
    assert slow == [(ovh, 0), (ovh + 4 * MS, 2), (ovh + 6 * MS, 0), (ovh + 8 * MS, 2)]
    mid = _group_ranks(app, "mid", 40 * MS)
    ovh = app.process("mid").overhead_ns
    # from its release (the job's start-up work is part of its non-preemptive region)
    assert mid == [(0, 0), (ovh + 4 * MS, 1)]
    assert _group_ranks(app, "fast", 40 * MS) == []
