"""Property: for random small models with two modes and a transition, a virtual-clock
run of the runtime (fully preemptive, ``--isolation process``) through the change gives
exactly what the independent tick simulator (``tests/analysis/_mode_sim.py``, written
apart from the runtime and the analysis) gives for the same request instant and
offset, and stays within the analysis (``metah_py.analysis.mode_changes``): every
process's worst response (per role) and the change's latency.

The request is made by the runtime itself: the trigger process writes ``True`` on its
port in one job, so the request instant is that job's deadline (its LET visibility
instant), varied by the trigger's offset, deadline and job. Fixed priority and EDF
(where the analysed transient response is the deadline, which a feasible change meets)."""

from __future__ import annotations

import os
import sys
import types
from math import lcm
from typing import Any

from hypothesis import HealthCheck, assume, event, given, settings
from hypothesis import strategies as st

from metah_py.runtime import RunError, RunOptions, run
from metah_py.runtime.records import Flag
from tests.analysis._mode_sim import SimTask
from tests.analysis._mode_sim import run as simulate
from tests.runtime.helpers import spec_of

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 3)
PERIODS = (8, 10, 12, 15, 20, 24)
TRIG = 40


@st.composite
def models(draw: st.DrawFn, edf: bool = False
           ) -> tuple[str, list[tuple[str, int, int, int, int, int, int]], tuple[int, int, int]]:
    """A model text; per process (role, old cost, new cost, period, deadline, rank,
    offset); and the trigger's (offset, deadline, firing job)."""
    n = draw(st.integers(2, 4))
    prios = draw(st.permutations(range(1, n + 1)))
    specs = []
    procs = []
    for k in range(n):
        role = draw(st.sampled_from(["old", "new", "unchanged", "changed"]))
        period = draw(st.sampled_from(PERIODS))
        c1 = draw(st.integers(1, max(1, period // 4)))
        c2 = draw(st.integers(1, max(1, period // 4))) if role == "changed" else 0
        dead = draw(st.integers(max(c1 + c2, period // 2), period))
        offset = draw(st.integers(0, period - 1))
        body = (f"  nodes => (n1 => {c1} ns, n2 => {c2} ns);" if role == "changed"
                else f"  execution_time => {c1} ns;")
        procs.append(f"process p{k} is\nattributes\n  period => {period} ns;\n"
                     f"  deadline => {dead} ns;\n  offset => {offset} ns;\n{body}\n"
                     f"  priority => {prios[k]};\nend p{k};\n")
        specs.append((role, c1 + c2, c1, period, dead, n + 1 - prios[k], offset))
    if not any(s[0] in ("old", "unchanged", "changed") for s in specs):
        specs[0] = ("unchanged", *specs[0][1:])
    if not any(s[0] != "old" for s in specs):
        specs[0] = ("unchanged", *specs[0][1:])
    olds = [f"p{k}" for k, s in enumerate(specs) if s[0] != "new"]
    news = [f"p{k}" for k, s in enumerate(specs) if s[0] != "old"]
    old_nodes = [f"p{k}.n1, p{k}.n2" for k, s in enumerate(specs) if s[0] == "changed"]
    new_nodes = [f"p{k}.n1" for k, s in enumerate(specs) if s[0] == "changed"]
    t_off = draw(st.integers(0, TRIG - 1))
    t_dead = draw(st.integers(1, TRIG))
    t_job = draw(st.integers(0, 2))
    sched = "edf" if edf else "fixed_priority"
    text = (f"type T;\nprocessor cpu is\n  scheduling => {sched};\nend cpu;\n"
            f"process trig is\n  go : out data T;\nattributes\n  period => {TRIG} ns;\n"
            f"  deadline => {t_dead} ns;\n  offset => {t_off} ns;\n"
            f"  execution_time => 1 ns;\n  priority => {n + 1};\nend trig;\n"
            + "".join(procs)
            + f"application app is\n  processes trig, {', '.join(f'p{k}' for k in range(n))};\n"
            "  on cpu;\n  modes\n"
            f"    initial mode m1 is\n      processes trig, {', '.join(olds)};\n"
            + (f"      nodes {', '.join(old_nodes)};\n" if old_nodes else "")
            + "    end m1;\n"
            f"    mode m2 is\n      processes trig, {', '.join(news)};\n"
            + (f"      nodes {', '.join(new_nodes)};\n" if new_nodes else "")
            + "    end m2;\n    mode m1 -> m2 when trig.go;\nend app;\n")
    return text, specs, (t_off, t_dead, t_job)


def _impls(specs: list[tuple[str, int, int, int, int, int, int]], fire: int) -> str:
    def noop(ctx: Any) -> None:
        return None

    def trig(ctx: Any) -> None:
        ctx.outputs["go"] = ctx.job == fire

    table: dict[str, Any] = {"trig": trig}
    for k, s in enumerate(specs):
        if s[0] == "changed":
            table[f"p{k}.n1"] = table[f"p{k}.n2"] = noop
        else:
            table[f"p{k}"] = noop
    name = "mode_protocol_property_impl"
    mod = types.ModuleType(name)
    mod.IMPLEMENTATIONS = table  # type: ignore[attr-defined]
    sys.modules[name] = mod
    return name


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.booleans().flatmap(lambda e: st.tuples(st.just(e), models(edf=e))))
def test_virtual_run_equals_the_simulator_and_is_within_the_analysis(
        arg: tuple[bool, tuple[str, list[tuple[str, int, int, int, int, int, int]],
                               tuple[int, int, int]]]) -> None:
    edf, (text, specs, (t_off, t_dead, t_job)) = arg
    app = spec_of(text)
    (tr,) = app.transitions
    cpu = tr.on("cpu", "process")
    assert cpu is not None
    assume(cpu.verdict == "feasible")
    assert cpu.offset_ns is not None and cpu.latency_ns is not None
    delta = cpu.offset_ns
    y = t_off + t_job * TRIG + t_dead  # the firing job's deadline
    # EDF breaks ties of equal absolute deadlines by the analysis' order: give the
    # simulator the same (fixed priority: the declared priorities, checked)
    sim = [SimTask("unchanged", 1, TRIG, t_dead, app.process("trig").rank if edf else 0,
                   t_off)]
    names = [("trig", "unchanged")]
    for k, (role, c_old, c_new, period, dead, rank, offset) in enumerate(specs):
        if edf:
            rank = app.process(f"p{k}").rank
        else:
            assert app.process(f"p{k}").rank == rank
        if role == "changed":
            sim.append(SimTask("old", c_old, period, dead, rank, offset))
            sim.append(SimTask("new", c_new, period, dead, rank, 0))
            names += [(f"p{k}", "old"), (f"p{k}", "new")]
        else:
            sim.append(SimTask(role, c_old, period, dead, rank, offset))
            names.append((f"p{k}", role))
    h_all = lcm(*(t.period for t in sim))
    stop = y + delta + 2 * h_all
    expected = simulate(sim, y, delta, stop, edf=edf)
    try:
        res = run(app, options=RunOptions(duration_ns=stop, isolation="process",
                                          clock="virtual", impl=_impls(specs, t_job)))
    except RunError as exc:  # pragma: no cover - a feasible change is never refused
        raise AssertionError(exc) from None
    assert res.mode_changes == ((y, "m2"),), (text, res.mode_changes)
    worst: dict[tuple[str, str], int] = {}
    for r in res.records:
        assert not r.flags & (Flag.MISSED | Flag.UNFINISHED), (text, r)
        p = app.processes[r.process].name
        roles = [ro for (nm, ro) in names if nm == p]
        # a changed process: its jobs before the request are its old version
        role = roles[0] if len(roles) == 1 else ("old" if r.release_ns < y else "new")
        key = (p, role)
        worst[key] = max(worst.get(key, 0), r.end_ns - r.release_ns)
    analysed = {(x.process, x.role): x.response_ns for x in cpu.processes}
    for (name, role), seen, miss in zip(names, expected.worst, expected.missed, strict=True):
        assert not miss, (text, name, role)
        got = worst.get((name, role))
        assert got == seen or (got is None and seen == 0), (text, name, role, got, seen)
        bound = analysed[(name, role)]
        assert bound is not None and (got or 0) <= bound, (text, name, role, got, bound)
    (ch,) = res.changes
    assert ch.request_ns == y and ch.latency_ns is not None
    assert expected.latency is not None
    if any(t.role == "new" for t in sim):
        assert ch.latency_ns == expected.latency, (text, ch.latency_ns, expected.latency)
    else:
        assert ch.latency_ns <= expected.latency
    assert ch.latency_ns <= cpu.latency_ns, (text, ch.latency_ns, cpu.latency_ns)
    # the settle bound (requests after a change are deferred by it): from any instant
    # the processor is idle within it; busy = some job released and not finished
    busy = sorted((r.release_ns, r.end_ns) for r in res.records)
    assert cpu.settle_ns is not None
    for done in (y + ch.latency_ns, y + cpu.latency_ns):
        if done + cpu.settle_ns > stop:
            continue
        t = done
        for a, b in busy:
            if a <= t < b:
                t = b
        assert t <= done + cpu.settle_ns, (text, done, t, cpu.settle_ns)
    assert res.stats.ok, (text, res.stats.findings)


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.booleans().flatmap(lambda e: st.tuples(st.just(e), models(edf=e))),
       st.integers(1, 3))
def test_back_and_forth_stays_within_the_analysis(
        arg: tuple[bool, tuple[str, list[tuple[str, int, int, int, int, int, int]],
                               tuple[int, int, int]]], later: int) -> None:
    """m1 -> m2, then m2 -> m1 asked ``later`` trigger jobs after: the second request is
    deferred while the first change is in progress or the processor has not idled once
    after it, and then every job and both changes stay within their analysed bounds
    (no finding), on the fully preemptive virtual clock."""
    _edf, (text, specs, (t_off, _t_dead, t_job)) = arg
    text = text.replace("  go : out data T;\n", "  go : out data T;\n  back : out data T;\n")
    text = text.replace("    mode m1 -> m2 when trig.go;\n",
                        "    mode m1 -> m2 when trig.go;\n    mode m2 -> m1 when trig.back;\n")
    app = spec_of(text)
    assume(all(t.verdict("process") == "feasible" for t in app.transitions))
    back = t_job + later

    def trig(ctx: Any) -> None:
        ctx.outputs["go"] = ctx.job == t_job
        ctx.outputs["back"] = ctx.job == back and ctx.mode == "m2"

    def noop(ctx: Any) -> None:
        return None

    table: dict[str, Any] = {"trig": trig}
    for k, s in enumerate(specs):
        if s[0] == "changed":
            table[f"p{k}.n1"] = table[f"p{k}.n2"] = noop
        else:
            table[f"p{k}"] = noop
    mod = types.ModuleType("mode_protocol_back_impl")
    mod.IMPLEMENTATIONS = table  # type: ignore[attr-defined]
    sys.modules["mode_protocol_back_impl"] = mod
    h = lcm(TRIG, *(s[3] for s in specs))
    res = run(app, options=RunOptions(duration_ns=t_off + (back + 2) * TRIG + 4 * h,
                                      isolation="process", clock="virtual",
                                      impl="mode_protocol_back_impl"))
    assert [m for _, m in res.mode_changes][:1] == ["m2"], (text, res.mode_changes)
    event(f"{len(res.mode_changes)} changes")
    for r in res.records:
        assert not r.flags & (Flag.MISSED | Flag.UNFINISHED), (text, r)
    assert res.stats.ok, (text, res.mode_changes, res.stats.findings)
