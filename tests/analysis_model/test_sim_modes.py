"""``metah simulate --modes a,b,c --at T1,T2`` / ``--mode-events``: the simulator applies
the mode-change protocol of the transient analysis and cross-checks against it (text,
JSON, trace and Gantt marks, usage errors); on random models the product simulator never
exceeds the analysed transient bounds and latencies."""

from __future__ import annotations

import json
import os
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis.sim_modes import simulate_sequence
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from tests.analysis_model.test_mode_changes import models

EXAMPLES = max(10, int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "150")) // 5)

MODEL = """\
type T;
processor cpu is
  scheduling => rate_monotonic;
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
  back : out data T;
attributes
  period => 20 ms;
  deadline => 4 ms;
  nodes => (x => 1 ms, y => 1 ms);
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
      nodes c.x;
    end dock;
    mode cruise -> dock when a.go;
    mode dock -> cruise when c.back;
end app;
"""


@pytest.fixture
def model(tmp_path: Path) -> Path:
    p = tmp_path / "m.mh"
    p.write_text(MODEL, encoding="utf-8")
    return p


def test_text_deferral_and_cross_check(capsys: pytest.CaptureFixture[str],
                                       model: Path) -> None:
    rc = main(["simulate", str(model), "--modes", "cruise,dock,cruise", "--at",
               "25 ms,26 ms"])
    out = capsys.readouterr().out
    assert rc == 0, out
    assert "request cruise -> dock (when a.go) at 25 ms" in out
    assert "new processes from +3.999999 ms, complete after 3.999999 ms (analysed " \
        "latency 3.999999 ms, feasible)" in out
    # the second request comes while the first change is in progress: deferred until
    # it completed (29 ms) and the processor was idle (32 ms, after b and new c ran)
    assert "request dock -> cruise (when c.back) at 26 ms, deferred to 31.999999 ms" in out
    assert "Cross-check: observed <= analysed transient bounds and latencies: OK" in out
    rows = {line.split()[0] + (" " + line.split()[1] if line.split()[1].startswith("[")
                               else ""): line for line in out.splitlines()
            if line.startswith("    ") and not line.strip().startswith(("-", "process",
                                                                         "cpu"))}
    assert "c [dock]" in rows and "c [cruise]" in rows


def test_json_trace_and_gantt(capsys: pytest.CaptureFixture[str], model: Path,
                              tmp_path: Path) -> None:
    events = tmp_path / "ev.json"
    events.write_text(json.dumps({"initial": "cruise", "events": [
        {"at": "25 ms", "mode": "dock"}, {"at_ns": 80_000_000, "mode": "cruise"}]}))
    trace, gantt = tmp_path / "t.json", tmp_path / "g.svg"
    rc = main(["simulate", str(model), "--mode-events", str(events), "--format", "json",
               "--trace", str(trace), "--gantt", str(gantt)])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    assert doc["schema"] == "metah-simulate/1" and doc["cross_check_ok"] is True
    assert doc["mode_sequence"] == ["cruise", "dock", "cruise"]
    (app,) = doc["applications"]
    req = app["requests"]
    assert [(r["from"], r["to"], r["requested_ns"], r["effective_ns"]) for r in req] == [
        ("cruise", "dock", 25_000_000, 25_000_000), ("dock", "cruise", 80_000_000,
                                                     80_000_000)]
    cpu = req[0]["processors"][0]
    assert cpu["observed_latency_ns"] <= cpu["analysed_latency_ns"] == 3_999_999
    procs = {p["name"]: p for p in app["processors"][0]["processes"]}
    for p in procs.values():
        assert p["max_response_ns"] <= p["analysed_transient_response_ns"]
    marks = [e for e in json.loads(trace.read_text())["traceEvents"]
             if e.get("cat") == "mode_change"]
    assert [m["name"] for m in marks][:2] == ["request cruise->dock", "dock: new released"]
    assert "request dock-&gt;cruise" in gantt.read_text()


@pytest.mark.parametrize(("args", "needle"), [
    (["--modes", "cruise,dock"], "--modes needs --at"),
    (["--modes", "cruise,dock,cruise", "--at", "5 ms"], "3 modes need 2 request"),
    (["--modes", "cruise,nowhere", "--at", "5 ms"], "no mode nowhere"),
    (["--modes", "cruise,cruise", "--at", "5 ms"], "declares no transition"),
    (["--modes", "cruise,dock,cruise", "--at", "5 ms,5 ms"], "must increase"),
    (["--modes", "cruise,dock", "--at", "5 parsecs"], "--at"),
    (["--modes", "cruise,dock", "--at", "5 ms", "--mode", "dock"], "do not combine"),
])
def test_usage_errors(capsys: pytest.CaptureFixture[str], model: Path, args: list[str],
                      needle: str) -> None:
    rc = main(["simulate", str(model), *args])
    err = capsys.readouterr().err
    assert rc == 2 and needle in err, err


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.too_slow, HealthCheck.filter_too_much])
@given(st.booleans().flatmap(models), st.lists(st.integers(0, 200), min_size=1,
                                              max_size=3))
def test_product_simulator_within_transient_bounds(data: tuple[str, list[object]],
                                                   gaps: list[int]) -> None:
    """Fixed priority and EDF processors."""
    text, _specs = data
    text = text.replace("    mode m1 -> m2 when trig.go;\n",
                        "    mode m1 -> m2 when trig.go;\n    mode m2 -> m1 when trig.go;\n")
    diags = Diagnostics()
    system = load_text(text, "<gen>", diags)
    assert system is not None and not diags.has_errors
    at = []
    t = 0
    for g in gaps:
        t += g + 1
        at.append(t)
    modes = ["m1", "m2", "m1", "m2"][:len(at) + 1]
    runs, changes = simulate_sequence(system, system.applications[0], modes, at)
    for r in runs:
        assert r.ok, (text, at, r.problems)
    for c in changes:
        assert c.effective_ns >= c.requested_ns
