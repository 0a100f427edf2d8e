"""The runtime executes the analysed mode-change protocol (docs/runtime.md "Modes",
docs/analysis.md "Mode changes"): asynchronous with periodicity. On the virtual clock
(deterministic) the release pattern of a run is the protocol's: old processes are not
released at or after the request instant ``Y`` (the requesting job's deadline), new ones
are first released at ``Y + offset`` (the analysed offset, carried in the generated spec),
unchanged ones keep their phase; requests are checked against the declared transitions,
coalesced while a change is scheduled or in progress, and every executed change is
measured against its analysed latency and transient responses."""

from __future__ import annotations

import json
import sys
import types
from collections.abc import Callable
from pathlib import Path
from typing import Any

import pytest

from metah_py.cli import main
from metah_py.runtime import RunError, RunOptions, RunResult, run
from metah_py.runtime.records import Flag
from metah_py.runtime.spec import ApplicationSpec
from tests.runtime.helpers import spec_of

MS = 1_000_000

MODEL = """\
type T;
processor cpu is
  scheduling => fixed_priority;
end cpu;
process b is
attributes
  period => 10 ms;
  execution_time => 2 ms;
  priority => 3;
end b;
process a is
  go : out data T;
attributes
  period => 10 ms;
  deadline => 9 ms;
  execution_time => 2 ms;
  priority => 2;
end a;
process c is
attributes
  period => 20 ms;
  offset => 5 ms;
  deadline => 5 ms;
  execution_time => 2 ms;
  priority => 1;
end c;
application app is
  processes b, a, c;
  on cpu;
  modes
    initial mode cruise is
      processes a, c;
    end cruise;
    mode dock is
      processes b, c;
    end dock;
    mode cruise -> dock when a.go;
end app;
"""


def impl_module(name: str, table: dict[str, Callable[[Any], None]]) -> str:
    """An ``--impl`` module with an ``IMPLEMENTATIONS`` table, importable by ``name``."""
    mod = types.ModuleType(name)
    mod.IMPLEMENTATIONS = table  # type: ignore[attr-defined]
    sys.modules[name] = mod
    return name


def _noop(ctx: Any) -> None:
    return None


def fire_at(job: int, port: str = "go") -> Callable[[Any], None]:
    def fn(ctx: Any) -> None:
        ctx.outputs[port] = ctx.job == job
    return fn


def releases(res: RunResult, app: ApplicationSpec, name: str) -> list[int]:
    i = app.index(name)
    return sorted(r.release_ns for r in res.records if r.process == i
                  and not r.flags & Flag.SKIPPED)


def _run(app: ApplicationSpec, impls: dict[str, Callable[[Any], None]], duration: int,
         isolation: str = "process", **kw: Any) -> RunResult:
    mod = impl_module(f"mp_{abs(hash(tuple(sorted(impls))))}_{len(sys.modules)}", impls)
    return run(app, options=RunOptions(duration_ns=duration, isolation=isolation,
                                       clock="virtual", impl=mod, **kw))


def test_spec_carries_the_analysed_offsets_and_roles() -> None:
    app = spec_of(MODEL)
    (tr,) = app.transitions
    assert (tr.src, tr.dst, tr.process, tr.port) == ("cruise", "dock", "a", "go")
    full = tr.on("cpu", "process")
    assert full is not None and full.verdict == "feasible"
    assert full.offset_ns is not None and full.offset_ns > 0
    assert {(x.process, x.role) for x in full.processes} == {
        ("a", "old"), ("b", "new"), ("c", "unchanged")}
    lim = tr.on("cpu", "none")  # preemption between nodes: not analysed, said so
    assert lim is not None and lim.verdict == "not_analysed"
    assert tr.line > 0 and tr.col > 0


def test_release_pattern_is_the_protocol() -> None:
    """a (old) stops at Y, b (new) starts at Y + offset, c (unchanged) keeps its phase."""
    app = spec_of(MODEL)
    offset = app.transitions[0].on("cpu", "process").offset_ns  # type: ignore[union-attr]
    assert offset is not None
    res = _run(app, {"a": fire_at(2), "b": _noop, "c": _noop}, 120 * MS)
    y = 20 * MS + 9 * MS  # a's job 2: released at 20 ms, deadline 9 ms: its LET instant
    assert res.mode_changes == ((y, "dock"),)
    assert releases(res, app, "a") == [0, 10 * MS, 20 * MS]
    assert releases(res, app, "b") == [y + offset + k * 10 * MS
                                       for k in range(9) if y + offset + k * 10 * MS < 120 * MS]
    assert releases(res, app, "c") == [5 * MS + k * 20 * MS for k in range(6)]
    (ch,) = res.changes
    assert ch.request_ns == y and ch.protocol == "asynchronous_periodic"
    assert ch.verdict == "feasible"
    # complete when b is released and a's last job (released 20 ms) finished
    a_end = max(r.end_ns for r in res.records if r.process == app.index("a"))
    assert ch.latency_ns == max(offset, a_end - y)
    assert ch.analysed_latency_ns is not None and ch.latency_ns <= ch.analysed_latency_ns
    assert res.stats.ok, res.stats.findings
    b_jobs = [r.job for r in res.records if r.process == app.index("b")]
    assert b_jobs == sorted(set(b_jobs))  # distinct, increasing job indices


def test_new_jobs_read_values_by_stamp_after_an_off_grid_start() -> None:
    """A consumer released on the grid reads the new producer's latest visible job,
    although the producer's releases are off its grid (Y + offset + k T)."""
    text = MODEL.replace("process b is\n", "process b is\n  o : out data T;\n").replace(
        "process c is\n", "process c is\n  i : in data T;\n").replace(
        "  on cpu;", "  connections b.o -> c.i;\n  on cpu;")
    app = spec_of(text)
    seen: list[tuple[int, object]] = []

    def b(ctx: Any) -> None:
        ctx.outputs["o"] = ctx.now_ns

    def c(ctx: Any) -> None:
        seen.append((ctx.now_ns, ctx.inputs["i"]))

    res = _run(app, {"a": fire_at(2), "b": b, "c": c}, 120 * MS)
    rb = releases(res, app, "b")
    d_b = app.process("b").deadline_ns
    for a_t, value in seen:
        visible = [r for r in rb if r + d_b <= a_t]
        assert value == (visible[-1] if visible else None), (a_t, value, rb)
    assert res.stats.ok, res.stats.findings


def test_undeclared_request_is_refused_and_a_finding() -> None:
    app = spec_of(MODEL)

    def ask(ctx: Any) -> None:
        if ctx.job == 1:
            ctx.request_mode("cruise")  # we are in cruise already: nothing to do
    res = _run(app, {"a": fire_at(2), "b": _noop, "c": ask}, 120 * MS)
    assert [m for _, m in res.mode_changes] == ["dock"]  # c's job 1 ran in cruise
    res = _run(app, {"a": fire_at(2), "b": _noop,
                     "c": lambda ctx: ctx.request_mode("cruise") if ctx.job == 4 else None},
               120 * MS)
    # dock -> cruise is no declared transition: refused, not executed, a finding
    assert [m for _, m in res.mode_changes] == ["dock"]
    kinds = [(f.kind, f.subject) for f in res.stats.findings]
    assert ("mode_change", "dock -> cruise") in kinds
    assert res.exit_status == 5


THREE = MODEL.replace("    mode cruise -> dock when a.go;\n", """\
    mode halt is
      processes c;
    end halt;
    mode cruise -> dock when a.go;
    mode cruise -> halt when c.stop;
    mode dock -> halt when c.stop;
""").replace("process c is\n", "process c is\n  stop : out data T;\n")


def test_requests_while_a_change_is_scheduled_are_coalesced() -> None:
    """The FSA race: a's and c's events both fire in cruise before the first switch takes
    effect; the later one was asked from a mode that is no longer the last scheduled
    one, so it is dropped (its FSA asks again from the new mode); the executive never
    passes through an undeclared combination."""
    app = spec_of(THREE)
    res = _run(app, {"a": fire_at(2), "b": _noop, "c": fire_at(1, "stop")},
               120 * MS, unproven_changes=False)
    # a job 2: Y = 29 ms; c job 1 (released 25 ms, deadline 33 ms) fires in cruise too
    assert [m for _, m in res.mode_changes] == ["dock"]
    assert res.stats.ok, res.stats.findings


def test_request_during_a_change_is_deferred_to_its_completion() -> None:
    """A request made while a change is in progress, or before the processor was idle
    once after it (before ``Y + latency + settle``), takes effect then: the analysis of
    each transition assumes busy periods that start after the previous change."""
    from metah_py.runtime.modes import request_switch

    app = spec_of(THREE)
    lat = app.transitions[0].latency_ns("process")
    assert lat is not None and lat > 2
    cpu = app.transitions[0].on("cpu", "process")
    assert cpu is not None and cpu.settle_ns is not None
    # a busy period after the request: cruise's busy period (a 2 + c 2 ms) + dock's work
    # in the window (b 2 + c 2 ms; c counted twice, safe): 8 ms
    assert cpu.settle_ns == 8 * MS
    lat += cpu.settle_ns  # the change complete, and the processor idle once after
    names = [m.name for m in app.modes]
    y = 29 * MS
    entries = [(-(1 << 62), names.index("cruise"), -1), (y, names.index("dock"), 0)]
    written: list[tuple[int, int, int]] = []

    def write(t: int, m: int, tag: int) -> bool:
        written.append((t, m, tag))
        return True

    out = request_switch(app, entries, "halt", y + 1, names.index("dock"), "process",
                         write)
    assert out.kind == "scheduled" and out.deferred and out.at_ns == y + lat
    assert written == [(y + lat, names.index("halt"), app.transition("dock", "halt"))]
    # after the completion: taken as asked
    out = request_switch(app, entries, "halt", y + lat + 5, None, "process", write)
    assert out.at_ns == y + lat + 5 and not out.deferred
    # asked from cruise, which is no longer the last scheduled mode: coalesced
    assert request_switch(app, entries, "halt", y + 1, names.index("cruise"), "process",
                          write).kind == "stale"
    # no declared transition dock -> cruise: refused, recorded (mode < 0)
    n = len(written)
    assert request_switch(app, entries, "cruise", y + 1, None, "process",
                          write).kind == "undeclared"
    assert written[n] == (y + 1, -1 - names.index("cruise"), names.index("dock"))


def test_a_request_in_the_new_mode_runs_after_the_first_change() -> None:
    app = spec_of(THREE)
    y = 29 * MS
    res = _run(app, {"a": fire_at(2), "b": _noop,
                     "c": lambda ctx: ctx.outputs.__setitem__(
                         "stop", ctx.job == 2 and ctx.mode == "dock")}, 160 * MS)
    (t1, m1), (t2, m2) = res.mode_changes
    # c job 2: released 45 ms, deadline 5 ms: its request instant is 50 ms
    assert (t1, m1) == (y, "dock") and (t2, m2) == (50 * MS, "halt")
    assert releases(res, app, "b")[-1] < 50 * MS  # b (old in dock -> halt) stopped
    assert res.stats.ok, res.stats.findings


def test_unproven_transition_is_refused_at_start(capsys: pytest.CaptureFixture[str],
                                                 tmp_path: Path) -> None:
    """Preemption between nodes (--isolation none) has no transient analysis: a run that
    could execute the change is refused with a located diagnostic (MH567), unless
    --unproven-changes, and then each executed change is a finding."""
    app = spec_of(MODEL)
    with pytest.raises(RunError) as exc:
        _run(app, {"a": fire_at(2), "b": _noop, "c": _noop}, 60 * MS,
             isolation="none")
    assert exc.value.code == "MH567" and exc.value.exit_status == 2
    (line,) = exc.value.located
    assert line.startswith("<test>:") and "cruise -> dock" in line and "[MH567]" in line
    res = _run(app, {"a": fire_at(2), "b": _noop, "c": _noop}, 60 * MS,
               isolation="none", unproven_changes=True)
    assert [m for _, m in res.mode_changes] == ["dock"]
    assert any(f.kind == "mode_change" and "did not prove" in f.message
               for f in res.stats.findings)
    model = tmp_path / "m.mh"
    model.write_text(MODEL)
    (tmp_path / "mpn2.py").write_text("def a(ctx):\n    pass\nb = c = a\n")
    sys.path.insert(0, str(tmp_path))
    try:
        assert main(["run", str(model), "--duration", "60 ms", "--impl", "mpn2",
                     "--clock", "virtual", "--isolation", "none"]) == 2
    finally:
        sys.path.remove(str(tmp_path))
        sys.modules.pop("mpn2", None)
    err = capsys.readouterr().err
    line = MODEL.splitlines().index("    mode cruise -> dock when a.go;") + 1
    assert f"{model}:{line}:5: error: mode transition cruise -> dock when a.go" in err
    assert "[MH567]" in err
    # synthetic load cannot change modes (no node code asks): not refused
    assert main(["run", str(model), "--duration", "60 ms", "--synthetic", "--clock",
                 "virtual", "--isolation", "none"]) == 0


def test_json_reports_measured_against_analysed(capsys: pytest.CaptureFixture[str],
                                                tmp_path: Path,
                                                monkeypatch: pytest.MonkeyPatch) -> None:
    (tmp_path / "mpnodes.py").write_text(
        "def a(ctx):\n    ctx.outputs['go'] = ctx.job == 2\n"
        "def b(ctx):\n    pass\n"
        "def c(ctx):\n    pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    sys.modules.pop("mpnodes", None)
    model = tmp_path / "m.mh"
    model.write_text(MODEL)
    trace = tmp_path / "t.json"
    assert main(["run", str(model), "--duration", "80 ms", "--impl", "mpnodes",
                 "--clock", "virtual", "--isolation", "process", "--format", "json",
                 "--trace", str(trace)]) == 0
    doc = json.loads(capsys.readouterr().out)
    marks = [e for e in json.loads(trace.read_text())["traceEvents"]
             if e.get("cat") == "mode_change"]
    assert [m["args"]["time_ns"] for m in marks][:1] == [29 * MS]
    assert any(m["name"].startswith("first new releases on cpu") for m in marks)
    import jsonschema

    from metah_py import schemas

    jsonschema.Draft202012Validator(schemas.load("metah-run/1")).validate(doc)
    (ch,) = doc["mode_changes"]
    assert ch["time_ns"] == 29 * MS and ch["mode"] == "dock" and ch["from"] == "cruise"
    assert ch["protocol"] == "asynchronous_periodic" and ch["verdict"] == "feasible"
    assert ch["transition"] == "cruise -> dock when a.go"
    assert ch["latency_ns"] <= ch["analysed_latency_ns"]
    (cpu,) = ch["processors"]
    assert cpu["offset_ns"] > 0
    rows = {(p["name"], p["role"]): p for p in ch["processes"]}
    # the jobs from the change on (a's last job finished before the request instant)
    assert set(rows) == {("b", "new"), ("c", "unchanged")}
    assert rows[("b", "new")]["jobs"] == 5  # released at Y + offset + k 10 ms < 80 ms
    for p in rows.values():
        assert p["transient_response_max_ns"] <= p["analysed_transient_response_ns"]


def test_generated_wiring_carries_the_transitions(tmp_path: Path) -> None:
    from metah_py.runtime.generated import load_application

    model = tmp_path / "m.mh"
    model.write_text(MODEL)
    gen = load_application(str(model))
    (tr,) = gen.transitions
    ref = spec_of(MODEL).transitions[0]
    assert (tr.src, tr.dst, tr.process, tr.port) == (ref.src, ref.dst, ref.process, ref.port)
    assert tr.analysis == ref.analysis and (tr.line, tr.col) == (ref.line, ref.col)


def test_process_isolation_runs_the_protocol(tmp_path: Path,
                                             monkeypatch: pytest.MonkeyPatch) -> None:
    """Real clock, one OS process per rate group: a's group writes the switch to the
    shared mode log (decided under its lock); every group follows the protocol. Only
    the pattern is checked (nominal release instants), never a timing: on a loaded
    machine the request instant may be later than a's deadline (the request's instant
    + the 2 ms guard), and the pattern follows it."""
    from tests.runtime.helpers import node_module

    node_module(tmp_path, monkeypatch, "mprt_nodes", (
        "def a(ctx):\n    ctx.outputs['go'] = ctx.job == 2\n"
        "def b(ctx):\n    pass\n"
        "def c(ctx):\n    pass\n"))
    app = spec_of(MODEL)
    offset = app.transitions[0].on("cpu", "process").offset_ns  # type: ignore[union-attr]
    assert offset is not None
    res = run(app, options=RunOptions(duration_ns=120 * MS, isolation="process",
                                      impl="mprt_nodes"))
    ((y, mode),) = res.mode_changes
    (req,) = [r for r in res.records if r.process == app.index("a") and r.job == 2]
    assert mode == "dock" and 29 * MS <= y <= max(29 * MS, req.end_ns + 2 * MS), req
    assert releases(res, app, "a") == [t for t in range(0, 120 * MS, 10 * MS) if t < y]
    assert releases(res, app, "b") == list(range(y + offset, 120 * MS, 10 * MS))
    assert releases(res, app, "c") == list(range(5 * MS, 120 * MS, 20 * MS))
    (ch,) = res.changes
    assert ch.request_ns == y and ch.verdict == "feasible"


def test_changed_process_keeps_consecutive_job_indices() -> None:
    """A changed process (other nodes in the new mode) never stops: its new version's
    jobs continue its indices, so a node's per-activation state (behaviors.node: a gap
    in job indices with another mode means "was inactive") is kept. Found by the
    explore mission: its FSA went back to Start after a change."""
    text = MODEL.replace('''process c is
attributes
  period => 20 ms;
  offset => 5 ms;
  deadline => 5 ms;
  execution_time => 2 ms;''', '''process c is
attributes
  period => 10 ms;
  offset => 0 ms;
  deadline => 5 ms;
  nodes => (n1 => 1 ms, n2 => 1 ms);''').replace(
        "    mode dock is\n      processes b, c;\n",
        "    mode dock is\n      processes b, c;\n      nodes c.n1;\n")
    app = spec_of(text)
    cpu = app.transitions[0].on("cpu", "process")
    assert cpu is not None and cpu.role("c") == "changed" and cpu.verdict == "feasible"
    res = _run(app, {"a": fire_at(2), "b": _noop, "c.n1": _noop, "c.n2": _noop}, 160 * MS)
    (y, _), = res.mode_changes
    assert cpu.offset_ns is not None and y + cpu.offset_ns > 30 * MS  # past c's grid point
    jobs = [(r.release_ns, r.job) for r in res.records if r.process == app.index("c")]
    assert [j for _, j in sorted(jobs)] == list(range(len(jobs)))
    assert any(t >= y for t, _ in jobs) and any(t < y for t, _ in jobs)
    assert res.stats.ok, res.stats.findings
