"""Event queues (analysed capacity, overflow policies, never silent) and modes (switch at
the hyperperiod boundary, only the active processes and nodes run) -- exact runs on the
virtual clock."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.runtime import RunOptions, RunResult, run
from metah_py.runtime.records import Flag
from metah_py.runtime.spec import ApplicationSpec
from tests.runtime.helpers import node_module, spec_of, virtual

MS = 1_000_000


def _queue_model(queue: str = "", overflow: str = "") -> str:
    props = " ".join(x for x in (queue, overflow) if x)
    block = f" {{ {props} }}" if props else ""
    return f"""
type T;
processor cpu is end cpu;
process P is
  e : out event data T;
attributes
  period => 10 ms; execution_time => 100 us;
end P;
process C is
  e : in event data T;
attributes
  period => 40 ms; execution_time => 100 us;
end C;
application a is
  processes P, C;
  connections P.e -> C.e{block};
  on cpu;
end a;
"""


@pytest.fixture
def qnodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    return node_module(tmp_path, monkeypatch, "qnodes", (
        "got = []\n"
        "def P(ctx):\n"
        "    ctx.emit('e', ctx.job)\n"
        "def C(ctx):\n"
        "    got.append(ctx.inputs['e'])\n"))


def _run(text: str) -> object:
    app = spec_of(text)
    return run(app, options=RunOptions(duration_ns=200 * MS, isolation="none",
                                       clock="virtual", impl="qnodes"))


def test_queue_of_the_analysed_capacity_loses_nothing(qnodes: object) -> None:
    app = spec_of(_queue_model())
    assert app.connections[0].queue_capacity == 4  # analysed: 4 publications per window
    res = _run(_queue_model())
    got = qnodes.got  # type: ignore[attr-defined]
    # C at 40 k ms takes the events visible by then (P job j visible at 10 (j + 1) ms)
    assert got[0] == ()
    assert got[1] == (0, 1, 2, 3)
    assert got[2] == (4, 5, 6, 7)
    assert sum(len(x) for x in got) == 4 * (len(got) - 1)
    assert res.stats.ok  # type: ignore[attr-defined]


def test_drop_oldest_keeps_the_newest(qnodes: object) -> None:
    res = _run(_queue_model("queue_size => 2;", "overflow => drop_oldest;"))
    got = qnodes.got  # type: ignore[attr-defined]
    assert got[1] == (2, 3) and got[2] == (6, 7)
    c = res.stats.connections[0]  # type: ignore[attr-defined]
    assert c.dropped == 2 * (len(got) - 1)
    # the analysis predicted the overflow and the policy is declared: reported, no finding
    assert not any(f.kind == "overflow" for f in res.stats.findings)  # type: ignore[attr-defined]
    assert all(r.flags & Flag.DROPPED for r in res.records  # type: ignore[attr-defined]
               if r.process == 1 and r.job > 0)


def test_drop_newest_keeps_the_oldest(qnodes: object) -> None:
    _run(_queue_model("queue_size => 2;", "overflow => drop_newest;"))
    got = qnodes.got  # type: ignore[attr-defined]
    assert got[1] == (0, 1) and got[2] == (4, 5)


def test_overflow_error_is_a_finding(qnodes: object) -> None:
    res = _run(_queue_model("queue_size => 3;", "overflow => error;"))
    kinds = {f.kind for f in res.stats.findings}  # type: ignore[attr-defined]
    assert "overflow" in kinds and res.exit_status == 5  # type: ignore[attr-defined]


MODES = """
type T;
processor cpu is end cpu;
process fast is
  o : out data T;
attributes
  period => 10 ms;
  nodes => (sense => 1 ms, track => 2 ms, report => 1 ms);
end fast;
process slow is
  i : in data T;
attributes
  period => 40 ms; execution_time => 3 ms;
end slow;
application a is
  processes fast, slow;
  connections fast.o -> slow.i;
  on cpu;
  modes
    initial mode explore is processes fast; nodes fast.sense, fast.report; end explore;
    mode track is processes fast, slow; end track;
end a;
"""


def test_mode_switch_at_the_hyperperiod_boundary(tmp_path: Path,
                                                 monkeypatch: pytest.MonkeyPatch) -> None:
    node_module(tmp_path, monkeypatch, "mnodes", (
        "def fast_sense(ctx):\n"
        "    if ctx.job == 3 and ctx.mode == 'explore':\n"
        "        ctx.request_mode('track')\n"
        "def fast_track(ctx):\n"
        "    pass\n"
        "def fast_report(ctx):\n"
        "    pass\n"
        "def slow(ctx):\n"
        "    pass\n"))
    app = spec_of(MODES)
    res = run(app, options=RunOptions(duration_ns=200 * MS, isolation="none",
                                      clock="virtual", impl="mnodes"))
    # requested by fast job 3 (released 30 ms, deadline 40 ms); hyperperiod of the
    # processes of both modes: 40 ms -> the switch is at 40 ms
    assert res.mode_changes == ((40 * MS, "track"),)
    fast, slow = app.index("fast"), app.index("slow")
    for r in res.records:
        if r.process == fast:
            ran = [i for i, t in enumerate(r.nodes_ns) if t >= 0]
            assert ran == ([0, 2] if r.release_ns < 40 * MS else [0, 1, 2])
            assert r.mode == (0 if r.release_ns < 40 * MS else 1)
    slow_jobs = [r.job for r in res.records if r.process == slow]
    assert slow_jobs == [1, 2, 3, 4]  # released at 40, 80, 120, 160 ms only
    assert res.stats.ok


def test_unknown_mode_request_is_a_fault(tmp_path: Path,
                                         monkeypatch: pytest.MonkeyPatch) -> None:
    node_module(tmp_path, monkeypatch, "bnodes", (
        "def fast_sense(ctx):\n    ctx.request_mode('nope')\n"
        "def fast_track(ctx):\n    pass\n"
        "def fast_report(ctx):\n    pass\n"
        "def slow(ctx):\n    pass\n"))
    res = run(spec_of(MODES), options=RunOptions(duration_ns=30 * MS, isolation="none",
                                                 clock="virtual", impl="bnodes"))
    assert res.exit_status == 5
    assert "no mode 'nope'" in res.notices[0]


def test_initial_mode_option() -> None:
    app = spec_of(MODES)
    res = virtual(app, 80 * MS, mode="track")
    assert res.mode == "track"
    assert {r.process for r in res.records} == {0, 1}


def test_mode_switch_across_processes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    """Process isolation: the requesting group writes the switch to the shared mode log
    (at 40 ms, the same rule); every group switches there."""
    node_module(tmp_path, monkeypatch, "pmnodes", (
        "def fast_sense(ctx):\n"
        "    if ctx.job == 3 and ctx.mode == 'explore':\n"
        "        ctx.request_mode('track')\n"
        "def fast_track(ctx):\n    pass\n"
        "def fast_report(ctx):\n    pass\n"
        "def slow(ctx):\n    pass\n"))
    app = spec_of(MODES)
    res = run(app, options=RunOptions(duration_ns=200 * MS, isolation="process",
                                      impl="pmnodes"))
    # at 40 ms, the first hyperperiod boundary not before the requesting job's deadline,
    # nor before the last release already handled: later on a machine so loaded that job 3
    # wrote its request after a group had handled the 40 ms release (never later than the
    # boundary after job 3 completed)
    ((t_s, mode),) = res.mode_changes
    fast, slow = app.index("fast"), app.index("slow")
    (req,) = [r for r in res.records if r.process == fast and r.job == 3]
    assert mode == "track" and t_s % (40 * MS) == 0
    assert 40 * MS <= t_s <= max(40 * MS, (req.end_ns // (40 * MS) + 1) * 40 * MS), req
    for r in res.records:
        if r.process == fast and r.start_ns >= 0:
            assert r.mode == (0 if r.release_ns < t_s else 1)
    assert [r.job for r in res.records if r.process == slow] == \
        list(range(t_s // (40 * MS), 5))


def test_host_requests_a_mode() -> None:
    """The host asks through the run handle (on_start, or current_run() from a device)."""
    app = spec_of(MODES)
    res = run(app, options=RunOptions(
        duration_ns=100 * MS, isolation="none", clock="virtual", synthetic="worst",
        on_start=lambda h: h.request_mode("track")))
    assert res.mode_changes == ((0, "track"),)
    assert {r.mode for r in res.records} == {1}


def test_every_in_port_is_in_ctx_inputs(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    text = """
type T;
processor cpu is end cpu;
process p is
  d : in data T;
  e : in event data T;
attributes period => 10 ms; execution_time => 1 ms; end p;
application a is processes p; on cpu; end a;
"""
    mod = node_module(tmp_path, monkeypatch, "unodes", (
        "seen = []\n"
        "def p(ctx):\n"
        "    seen.append((dict(ctx.inputs), dict(ctx.fresh), dict(ctx.stale)))\n"))
    run(spec_of(text), options=RunOptions(duration_ns=20 * MS, isolation="none",
                                          clock="virtual", impl="unodes"))
    assert mod.seen[0] == ({"d": None, "e": ()}, {"d": False}, {"d": False})  # type: ignore[attr-defined]


HELD = """type T;
processor cpu is end cpu;
process src is
  o : out data T;
attributes
  period => 10 ms; execution_time => 1 ms;
end src;
process dst is
  i : in data T;
attributes
  period => 10 ms; execution_time => 1 ms;
end dst;
application a is
  processes src, dst;
  connections src.o -> dst.i;
  on cpu;
  modes
    initial mode both is processes src, dst; end both;
    mode alone is processes dst; end alone;
end a;
"""


def test_value_held_while_its_producer_does_not_run_is_no_violation() -> None:
    """In a mode without its producer, a consumer keeps reading the last value: older
    than the one-mode LET bound, and correct (the producer's mode is not active)."""
    app = spec_of(HELD)
    switched: list[int] = []

    def until() -> bool:
        from metah_py.runtime import current_run

        h = current_run()
        if h is not None and not switched and h.now_ns() >= 30 * MS:
            switched.append(h.request_mode("alone"))
        return False

    res = virtual(app, 200 * MS, until=until)
    assert res.mode_changes and res.mode_changes[0][1] == "alone"
    (conn,) = res.stats.connections
    assert conn.max_age_ns is not None and conn.analysed_max_age_ns is not None
    assert conn.max_age_ns > conn.analysed_max_age_ns  # the value was held across the mode
    assert conn.violations == 0
    assert res.stats.ok


def _held_run(back_after_ms: int) -> tuple[ApplicationSpec, RunResult]:
    app = spec_of(HELD)
    plan = [(30 * MS, "alone"), (30 * MS + back_after_ms * MS, "both")]

    def until() -> bool:
        from metah_py.runtime import current_run

        h = current_run()
        if h is not None and plan and h.now_ns() >= plan[0][0]:
            h.request_mode(plan.pop(0)[1])
        return False

    return app, virtual(app, 200 * MS, until=until)


@pytest.mark.parametrize("gap", [20, 30, 40, 50])
def test_producer_back_after_a_mode_without_it_does_not_overwrite_the_visible_value(
        gap: int) -> None:
    """src skips the jobs of mode ``alone``; its first job back must not take the slot
    of the value that is still the visible one (a ring indexed by job number mod slots
    did, for gaps of a multiple of the slot count: dst then read an older value, flagged
    stale and overwritten, although nothing was late). Every read is the LET value: the
    latest src job that ran, with release + deadline <= dst's release."""
    app, res = _held_run(gap)
    assert [m for _, m in res.mode_changes] == ["alone", "both"]
    src, dst = app.index("src"), app.index("dst")
    ran = {r.job: r.release_ns for r in res.records if r.process == src and r.start_ns >= 0}
    reads = [r for r in res.records if r.process == dst and r.start_ns >= 0]
    assert len(reads) > 15
    for r in reads:
        want = max((j for j, rel in ran.items() if rel + 10 * MS <= r.release_ns),
                   default=-1)
        assert not r.stale and not r.flags & (Flag.STALE | Flag.OVERWRITTEN), r
        assert r.inputs[0] == want, (r, want)
    assert res.stats.ok, res.stats.findings
