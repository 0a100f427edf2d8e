"""Mode changes end to end: ``mode a -> b when P.PORT;`` analysed by ``metah analyze``
(JSON ``mode_changes`` beside the per-mode results, the reason in words, exit 3 when a
transient can miss), and the model-level wiring (which processes are old, unchanged,
new or changed; their costs and priorities) checked against the independent tick
simulator of ``tests/analysis/_mode_sim.py`` on random models in nanoseconds."""

from __future__ import annotations

import json
import os
from math import lcm
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis.system import analyse_system
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.validate import validate
from tests.analysis._mode_sim import SimTask, run

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 5)

MODEL = """\
type T;
processor cpu is
  scheduling => SCHED;
end cpu;
process b is
attributes
  period => 10 ms;
  execution_time => 2 ms;
end b;
process a is
  go : out data T;
attributes
  period => 10 ms;
  deadline => 9 ms;
  execution_time => 2 ms;
end a;
process c is
attributes
  period => 20 ms;
  deadline => CDEAD;
  execution_time => 2 ms;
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


def _analyze(capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str,
             *args: str) -> tuple[int, str]:
    path = tmp_path / "m.mh"
    path.write_text(text, encoding="utf-8")
    rc = main(["analyze", str(path), *args])
    return rc, capsys.readouterr().out


def test_json_contract_and_minimal_offset(capsys: pytest.CaptureFixture[str],
                                          tmp_path: Path) -> None:
    """``c`` (D 4 ms) released just before the request waits for the old ``a`` job, so
    the new ``b`` must not start before 4 ms - 1 ns after the request."""
    text = MODEL.replace("SCHED", "rate_monotonic").replace("CDEAD", "4 ms")
    rc, out = _analyze(capsys, tmp_path, text, "--format", "json")
    assert rc == 0
    doc = json.loads(out)
    (change,) = doc["applications"][0]["mode_changes"]
    assert {k: change[k] for k in ("from", "to", "when", "protocol", "verdict")} == {
        "from": "cruise", "to": "dock", "when": "a.go", "protocol": "asynchronous_periodic",
        "verdict": "feasible"}
    assert change["latency_ns"] == 4_000_000 - 1
    (cpu,) = change["processors"]
    assert cpu["offset_ns"] == 4_000_000 - 1 and cpu["verdict"] == "feasible"
    rows = {p["name"]: (p["role"], p["transient_response_ns"]) for p in cpu["processes"]}
    assert rows == {"a": ("old", 2_000_000), "c": ("unchanged", 4_000_000),
                    "b": ("new", 2_000_000)}
    assert doc["verdict"]["ok"] is True


def test_text_names_offset_latency_and_roles(capsys: pytest.CaptureFixture[str],
                                             tmp_path: Path) -> None:
    text = MODEL.replace("SCHED", "rate_monotonic").replace("CDEAD", "4 ms")
    rc, out = _analyze(capsys, tmp_path, text)
    assert rc == 0
    assert "Mode change cruise -> dock when a.go: feasible, latency 3.999999 ms" in out
    assert ("change cruise -> dock when a.go on cpu: every deadline is met with new "
            "processes released 3.999999 ms after the request") in out
    rows = [line.split() for line in out.splitlines()[out.splitlines().index(
        "    process       role  deadline  transient response   ok") + 2:][:3]]
    assert rows == [["a", "old", "9", "ms", "2", "ms", "yes"],
                    ["c", "unchanged", "4", "ms", "4", "ms", "yes"],
                    ["b", "new", "10", "ms", "2", "ms", "yes"]]


def test_changed_process_is_old_and_new(capsys: pytest.CaptureFixture[str],
                                        tmp_path: Path) -> None:
    """A process whose active nodes differ between the modes is changed: its old
    version finishes, its new version starts with the other new processes."""
    text = MODEL.replace("SCHED", "rate_monotonic").replace("CDEAD", "20 ms").replace(
        "  period => 20 ms;\n  deadline => 20 ms;\n  execution_time => 2 ms;",
        "  period => 20 ms;\n  deadline => 20 ms;\n  nodes => (x => 1 ms, y => 1 ms);"
    ).replace("      processes b, c;\n", "      processes b, c;\n      nodes c.x;\n")
    rc, out = _analyze(capsys, tmp_path, text, "--format", "json")
    assert rc == 0, out
    (change,) = json.loads(out)["applications"][0]["mode_changes"]
    roles = [(p["name"], p["role"]) for p in change["processors"][0]["processes"]]
    assert roles == [("a", "old"), ("c", "old"), ("c", "new"), ("b", "new")]


def test_infeasible_mode_makes_the_change_infeasible(capsys: pytest.CaptureFixture[str],
                                                     tmp_path: Path) -> None:
    text = MODEL.replace("SCHED", "rate_monotonic").replace("CDEAD", "3 ms")
    rc, out = _analyze(capsys, tmp_path, text)
    assert rc == 3
    assert ("change cruise -> dock when a.go on cpu: in mode 'cruise' alone, released in "
            "the worst phasing, c can miss its deadline") in out
    assert "Mode change cruise -> dock when a.go: INFEASIBLE" in out


def test_edf_transient_by_processor_demand(capsys: pytest.CaptureFixture[str],
                                          tmp_path: Path) -> None:
    text = MODEL.replace("SCHED", "edf").replace("CDEAD", "4 ms")
    rc, out = _analyze(capsys, tmp_path, text, "--format", "json")
    assert rc == 0
    (change,) = json.loads(out)["applications"][0]["mode_changes"]
    assert change["verdict"] == "feasible"
    (cpu,) = change["processors"]
    assert "EDF" in cpu["reason"] and cpu["offset_ns"] == 0
    # old jobs finish by their deadlines: a's 9 ms deadline bounds the latency
    assert change["latency_ns"] == 9_000_000 - 1
    assert {p["name"]: p["transient_response_ns"] for p in cpu["processes"]} == {
        "a": 9_000_000, "c": 4_000_000, "b": 10_000_000}


def test_jitter_is_not_analysed_and_says_so(capsys: pytest.CaptureFixture[str],
                                            tmp_path: Path) -> None:
    text = MODEL.replace("SCHED", "rate_monotonic").replace("CDEAD", "4 ms").replace(
        "  deadline => 9 ms;\n", "  deadline => 9 ms;\n  jitter => 1 ms;\n")
    rc, out = _analyze(capsys, tmp_path, text, "--format", "json")
    doc = json.loads(out)
    (change,) = doc["applications"][0]["mode_changes"]
    assert change["verdict"] == "not_analysed" and change["latency_ns"] is None
    assert "release jitter on a" in change["processors"][0]["reason"]
    assert [w["kind"] for w in doc["verdict"]["warnings"]] == ["mode_change_not_analysed"]
    rc, out = _analyze(capsys, tmp_path, text)
    assert rc == 0 and "Mode change cruise -> dock when a.go: not analysed" in out


def test_one_event_two_targets(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """``mode a -> b when P.Q;`` and ``mode a -> c when P.Q;``: either may happen; each
    transition is analysed (and reported) on its own."""
    text = MODEL.replace("SCHED", "rate_monotonic").replace("CDEAD", "4 ms").replace(
        "    mode cruise -> dock when a.go;\n",
        "    mode cruise -> dock when a.go;\n    mode cruise -> idle when a.go;\n"
        "    mode idle is\n      processes c;\n    end idle;\n")
    rc, out = _analyze(capsys, tmp_path, text, "--format", "json")
    assert rc == 0, out
    changes = json.loads(out)["applications"][0]["mode_changes"]
    assert [(c["from"], c["to"], c["when"], c["verdict"]) for c in changes] == [
        ("cruise", "dock", "a.go", "feasible"), ("cruise", "idle", "a.go", "feasible")]


def test_no_transitions_no_mode_changes(capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["analyze", "models/multimode_robot.mh", "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0 and doc["applications"][0]["mode_changes"] == []


# --- random models in nanoseconds against the tick simulator ---------------------------

PERIODS = (4, 5, 6, 8, 10, 12)


@st.composite
def models(draw: st.DrawFn, edf: bool = False
           ) -> tuple[str, list[tuple[str, int, int, int, int, int, int]]]:
    """A model text and per process (role, old cost, new cost, period, deadline,
    priority, phase); role ``changed`` is a process with nodes whose second node is not
    active in the new mode."""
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
        phase = draw(st.integers(0, period - 1))
        body = (f"  nodes => (n1 => {c1} ns, n2 => {c2} ns);" if role == "changed"
                else f"  execution_time => {c1} ns;")
        procs.append(f"process p{k} is\nattributes\n  period => {period} ns;\n"
                     f"  deadline => {dead} ns;\n{body}\n  priority => {prios[k]};\n"
                     f"end p{k};\n")
        specs.append((role, c1 + c2, c1, period, dead, n - prios[k], phase))
    if not any(s[0] in ("old", "unchanged", "changed") for s in specs):
        specs[0] = ("unchanged", *specs[0][1:])
    olds = [f"p{k}" for k, s in enumerate(specs) if s[0] != "new"]
    news = [f"p{k}" for k, s in enumerate(specs) if s[0] != "old"]
    if not news:
        news = olds[:1]
        specs[0] = ("unchanged", *specs[0][1:]) if specs[0][0] == "old" else specs[0]
    old_nodes = [f"p{k}.n1, p{k}.n2" for k, s in enumerate(specs) if s[0] == "changed"]
    new_nodes = [f"p{k}.n1" for k, s in enumerate(specs) if s[0] == "changed"]
    sched = "edf" if edf else "fixed_priority"
    text = (f"type T;\nprocessor cpu is\n  scheduling => {sched};\nend cpu;\n"
            "process trig is\n  go : out data T;\nattributes\n  period => 120 ns;\n"
            "  execution_time => 1 ns;\n  priority => 0;\nend trig;\n"
            + "".join(procs)
            + f"application app is\n  processes trig, {', '.join(f'p{k}' for k in range(n))};\n"
            "  on cpu;\n  modes\n"
            f"    initial mode m1 is\n      processes trig, {', '.join(olds)};\n"
            + (f"      nodes {', '.join(old_nodes)};\n" if old_nodes else "")
            + "    end m1;\n"
            f"    mode m2 is\n      processes trig, {', '.join(news)};\n"
            + (f"      nodes {', '.join(new_nodes)};\n" if new_nodes else "")
            + "    end m2;\n    mode m1 -> m2 when trig.go;\nend app;\n")
    return text, specs


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.booleans().flatmap(lambda e: st.tuples(st.just(e), models(edf=e))))
def test_model_transient_bounds_simulation(arg: tuple[bool, tuple[str, list[tuple[
        str, int, int, int, int, int, int]]]]) -> None:
    edf, (text, specs) = arg
    diags = Diagnostics()
    system = load_text(text, "<gen>", diags)
    assert system is not None and not diags.has_errors, (text, diags.items)
    errors = [d for d in validate(system) if d.severity.value == "error"]
    assert not errors, (text, errors)
    report = analyse_system(system)
    (change,) = report.applications[0].mode_changes
    (cpu,) = change.processors
    tr = cpu.transient
    # EDF at exactly 100% utilization (or past the work cap) is "not analysed"
    assert tr is not None or cpu.status.value in ("infeasible", "not_analysed")
    if cpu.status.value != "feasible":
        return
    assert tr is not None
    # the simulator's own view of the model: trig (lowest priority, unchanged) + specs
    sim = [SimTask("unchanged", 1, 120, 120, 99, 0)]
    names = ["trig"]
    for k, (role, c_old, c_new, period, dead, rank, phase) in enumerate(specs):
        if role == "changed":
            sim.append(SimTask("old", c_old, period, dead, rank, phase))
            sim.append(SimTask("new", c_new, period, dead, rank, 0))
            names += [f"p{k} (old)", f"p{k} (new)"]
        else:
            sim.append(SimTask(role, c_old, period, dead, rank, phase))
            names.append(f"p{k}")
    analysed = {r.task.name: r.response_ns for r in tr.tasks}
    assert set(analysed) == set(names)
    h_old = lcm(*(t.period for t in sim if t.role != "new"))
    h_all = lcm(*(t.period for t in sim))
    for y in range(0, h_old, max(1, h_old // 60)):
        res = run(sim, y, tr.delta_ns, y + tr.delta_ns + 2 * h_all, edf=edf)
        for name, seen, miss in zip(names, res.worst, res.missed, strict=True):
            bound = analysed[name]
            assert not miss and bound is not None and seen is not None, (text, name, y)
            assert seen <= bound, (text, name, y, seen, bound)
        assert res.latency is not None and tr.latency_ns is not None
        assert res.latency <= tr.latency_ns, (text, y)
