"""Timing faults detected and contained: overruns and misses with their policies,
exceptions, devices across OS processes, restarts, and containment of an overrunning
slow group. Real-clock runs of a fraction of a second; what they assert does not depend
on timing except where the margin is generous (a 3x overrun, a 60 ms node against a
5 ms deadline)."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.runtime import RunOptions, current_call, run
from metah_py.runtime.records import Flag
from tests.runtime.helpers import need_realtime, node_module, spec_of

MS = 1_000_000


def _one(policy: str, impl: str, period: int = 20, budget: int = 2) -> str:
    return f"""
processor cpu is end cpu;
process p is
attributes
  period => {period} ms;
  nodes => (work => {budget} ms {{ implementation => "{impl}"; }});
  {policy}
end p;
application a is processes p; on cpu; end a;
"""


@pytest.fixture
def fnodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    return node_module(tmp_path, monkeypatch, "fnodes", (
        "from metah_py.runtime.synthetic import burn_ns\n"
        "states = []\n"
        "def counting_overrun(ctx):\n"
        "    ctx.state['n'] = ctx.state.get('n', 0) + 1\n"
        "    states.append((ctx.job, ctx.state['n']))\n"
        "    if ctx.job % 3 == 1:\n"
        "        burn_ns(3 * ctx.budget_ns)\n"
        "def boom(ctx):\n"
        "    if ctx.job == 2:\n"
        "        raise ValueError('boom at job 2')\n"))


def _run(text: str, isolation: str = "none", duration: int = 200, **kw: object) -> object:
    return run(spec_of(text), options=RunOptions(duration_ns=duration * MS,
                                                 isolation=isolation, **kw))  # type: ignore[arg-type]


def test_overrun_is_detected_and_logged() -> None:
    res = _run(_one("on_overrun => log;", "metah_py.runtime.synthetic:overrun"))
    p = res.stats.processes[0]  # type: ignore[attr-defined]
    assert p.overruns == p.jobs > 0
    assert p.exec_max_ns >= 5 * MS  # ran its 3x to completion (one interpreter)
    assert res.exit_status == 5  # type: ignore[attr-defined]
    kinds = {f.kind for f in res.stats.findings}  # type: ignore[attr-defined]
    assert {"overrun", "execution"} <= kinds


def _skips_follow(records: object, trigger: int) -> None:
    """``skip_next``: the first release handled after a triggering job completed is
    skipped, and only such releases are. Replayed in handling order (one process: release
    order) against the recorded instants, so the check holds however late a loaded machine
    runs the jobs: a trigger's completion (``end_ns``) arms the skip, and the next release
    handled at or after it (``seen_ns``) consumes it."""
    recs = sorted(records, key=lambda r: r.release_ns)  # type: ignore[call-overload]
    ends = sorted(r.end_ns for r in recs if r.flags & trigger)
    assert ends and all(e >= 0 for e in ends)  # these triggers complete (no abort here)
    armed, nxt, skips = False, 0, 0
    for r in recs:
        while nxt < len(ends) and ends[nxt] <= r.seen_ns:
            armed, nxt = True, nxt + 1
        if r.flags & Flag.SKIPPED:
            assert armed, f"release at {r.release_ns} ns skipped with no trigger before it"
            armed, skips = False, skips + 1
        else:
            assert not armed, f"release at {r.release_ns} ns ran although a trigger armed a skip"
    assert skips > 0


def test_skip_next_after_an_overrun(fnodes: object) -> None:
    res = _run(_one("on_overrun => skip_next;", "fnodes:counting_overrun"))
    by_job = {r.job: r for r in res.records}  # type: ignore[attr-defined]
    # jobs 1, 4, 7, ... overrun (3x); the job after each is skipped
    assert by_job[1].flags & Flag.OVERRUN and not by_job[0].flags & Flag.OVERRUN
    _skips_follow(res.records, Flag.OVERRUN)  # type: ignore[attr-defined]


def test_restart_aborts_the_job_and_resets_node_state(fnodes: object) -> None:
    res = _run(_one("on_overrun => restart;", "fnodes:counting_overrun"))
    recs = {r.job: r for r in res.records}  # type: ignore[attr-defined]
    assert recs[1].flags & Flag.RESTARTED and recs[1].flags & Flag.ABORTED
    # the budget timer stopped it at its budget, not after its 3x
    assert recs[1].exec_ns < 5 * MS
    states = dict(fnodes.states)  # type: ignore[attr-defined]
    assert states[0] == 1 and states[1] == 2  # counting up to the overrun ...
    assert states[2] == 1  # ... fresh state after the restart
    assert res.stats.processes[0].restarts >= 1  # type: ignore[attr-defined]


def test_node_exception_is_reported_not_fatal(fnodes: object) -> None:
    res = _run(_one("", "fnodes:boom", budget=1), duration=100)
    recs = {r.job: r for r in res.records}  # type: ignore[attr-defined]
    assert recs[2].flags & Flag.EXCEPTION and recs[2].flags & Flag.ABORTED
    assert not recs[3].flags & Flag.EXCEPTION  # the process goes on
    assert "boom at job 2" in res.notices[0]  # type: ignore[attr-defined]
    assert res.exit_status == 5  # type: ignore[attr-defined]


def test_skip_next_after_a_miss() -> None:
    # a 3x overrun of a 2 ms budget with a 4 ms deadline: every run job misses
    text = _one("on_miss => skip_next;", "metah_py.runtime.synthetic:overrun",
                period=10).replace("period => 10 ms;", "period => 10 ms; deadline => 4 ms;")
    res = _run(text)
    by_job = {r.job: r for r in res.records}  # type: ignore[attr-defined]
    assert by_job[0].flags & Flag.MISSED
    _skips_follow(res.records, Flag.MISSED)  # type: ignore[attr-defined]


class Recorder:
    """A host-side device: records every call with its timestamp."""

    def __init__(self) -> None:
        self.calls: list[tuple[str, int, int]] = []

    def hit(self, job: int) -> int:
        call = current_call()
        assert call is not None
        self.calls.append((call.process, call.job, call.time_ns))
        return job * 2


DEVICES = """
processor cpu is end cpu;
process fast is attributes period => 10 ms; nodes => (use => 1 ms); end fast;
process slow is attributes period => 40 ms; nodes => (use => 2 ms); end slow;
application a is processes fast, slow; on cpu; end a;
"""


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_devices_are_proxied_and_timestamped(isolation: str, tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    node_module(tmp_path, monkeypatch, "dnodes", (
        "def _use(ctx):\n"
        "    assert ctx.config['gain'] == (2 if ctx.process == 'fast' else 3)\n"
        "    got = ctx.device('rec').hit(ctx.job)\n"
        "    assert got == 2 * ctx.job, got\n"
        "    ctx.device('rec')  # cached proxy\n"
        "    try:\n"
        "        ctx.device('absent')\n"
        "    except KeyError as exc:\n"
        "        assert 'absent' in str(exc)\n"
        "    else:\n"
        "        raise AssertionError('no KeyError')\n"
        "IMPLEMENTATIONS = {'fast.use': _use, 'slow.use': _use}\n"))
    rec = Recorder()
    res = run(spec_of(DEVICES), devices={"rec": rec},
              node_config={"fast.use": {"gain": 2}, "slow.use": {"gain": 3}},
              options=RunOptions(duration_ns=120 * MS, isolation=isolation, impl="dnodes"))
    assert not res.notices, res.notices
    assert {p for p, _, _ in rec.calls} == {"fast", "slow"}
    assert len([c for c in rec.calls if c[0] == "fast"]) == 12
    for proc, job, t in rec.calls:
        period = 10 if proc == "fast" else 40
        assert t >= job * period * MS  # stamped on the runtime clock, after the release


@pytest.fixture
def rnodes(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> object:
    return node_module(tmp_path, monkeypatch, "rnodes", (
        "from metah_py.runtime.synthetic import burn_ns\n"
        "def slow_work(ctx):\n"
        "    ctx.state['n'] = ctx.state.get('n', 0) + 1\n"
        "    ctx.device('log').note(ctx.job, ctx.state['n'])\n"
        "    if ctx.job == 1:\n"
        "        burn_ns(3 * ctx.budget_ns)\n"
        "def fast_work(ctx):\n"
        "    pass\n"))


class Log:
    def __init__(self) -> None:
        self.notes: list[tuple[int, int]] = []

    def note(self, job: int, n: int) -> None:
        self.notes.append((job, n))


def test_process_restart_forks_a_fresh_group(rnodes: object) -> None:
    text = """
processor cpu is end cpu;
process fast is attributes period => 10 ms; nodes => (work => 1 ms); end fast;
process slow is attributes period => 50 ms; nodes => (work => 5 ms);
  on_overrun => restart; end slow;
application a is processes fast, slow; on cpu; end a;
"""
    log = Log()
    res = run(spec_of(text), devices={"log": log},
              options=RunOptions(duration_ns=300 * MS, isolation="process", impl="rnodes"))
    slow = {r.job: r for r in res.records if r.process == 1}
    restarted = sorted(j for j, r in slow.items() if r.flags & Flag.RESTARTED)
    # job 1 runs 3x its budget; on a loaded machine job 0 can overrun first (its device
    # call is a round trip to the host, charged to the job), and then job 1 is one of the
    # releases the restart swallows
    assert restarted and restarted[0] <= 1, sorted(slow.items())
    assert res.stats.processes[1].restarts == len(restarted)
    first = restarted[0]
    notes = dict(log.notes)
    assert [notes[j] for j in range(first + 1)] == list(range(1, first + 2))
    later = [n for j, n in log.notes if j > first]
    assert later and later[0] == 1  # a fresh process: state starts again
    # the releases the restart swallowed are recorded as skipped, none lost
    assert sorted(slow) == list(range(len(slow)))


CONTAIN = (Path(__file__).resolve().parents[2] / "models" / "overrun_containment.mh")


def test_process_isolation_contains_an_overrunning_slow_group() -> None:
    need_realtime()
    app = spec_of(CONTAIN.read_text())
    res = run(app, options=RunOptions(duration_ns=600 * MS, isolation="process"))
    by = {p.name: p for p in res.stats.processes}
    assert by["vision"].overruns > 0  # the slow group's node runs 3x its budget ...
    fast = [r for r in res.records if r.process == 0]
    missed = [(r.job, r.flags, r.seen_ns - r.release_ns, r.end_ns - r.release_ns, r.exec_ns)
              for r in fast if r.flags & Flag.MISSED]
    # ... and the fastest group is never delayed by it: once dispatched, each job ends
    # within its deadline, so a miss can only be a dispatch that came late. A VM stall
    # (the host deschedules the whole machine; seen once: dispatch 16.9 ms after release,
    # then 2.3 ms to finish) delays one or two consecutive 10 ms jobs of every group; a
    # containment failure (the slow group running 3x its budget all along) would delay
    # the fast group's jobs throughout. So: no job delayed once running, and at most one
    # short burst of late dispatches.
    deadline = by["obstacle"].deadline_ns
    assert all(r.end_ns - r.seen_ns <= deadline for r in fast if r.end_ns), missed
    late = [r.job for r in fast if r.flags & Flag.MISSED]
    assert len(late) <= 2 and (len(late) < 2 or late[1] - late[0] == 1), missed


def test_one_interpreter_cannot_contain_it() -> None:
    app = spec_of(CONTAIN.read_text())
    res = run(app, options=RunOptions(duration_ns=600 * MS, isolation="none"))
    by = {p.name: p for p in res.stats.processes}
    assert by["obstacle"].misses > 0  # blocked behind a node that cannot be preempted


def test_measure_overhead_for_calibration() -> None:
    from metah_py.runtime import measure_overhead

    ns = measure_overhead(200 * MS)
    assert isinstance(ns, int) and ns > 0 and ns % 10_000 == 0


@pytest.mark.parametrize("isolation", ["none", "process"])
def test_runs_without_real_time_privileges(isolation: str,
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    """An unprivileged machine (CI): no SCHED_FIFO, no affinity. The run goes on, says
    so, and its semantics hold; only timing claims are off."""
    from metah_py.runtime import realtime

    monkeypatch.setattr(realtime, "set_fifo", lambda priority, pid=0: False)
    monkeypatch.setattr(realtime, "pin", lambda cores, pid=0: False)
    res = run(spec_of(DEVICES), devices={"rec": Recorder()},
              node_config={"fast.use": {"gain": 2}, "slow.use": {"gain": 3}},
              options=RunOptions(duration_ns=60 * MS, isolation=isolation,
                                 synthetic="worst"))
    assert res.scheduling == "SCHED_OTHER"
    assert any("SCHED_FIFO not permitted" in w for w in res.warnings)
    assert len([r for r in res.records if r.process == 0]) == 6
