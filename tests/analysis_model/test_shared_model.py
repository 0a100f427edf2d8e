"""Shared data, locking protocols and ``preemptible => false`` end to end: parsed,
printed back, analysed (JSON ``blocking_ns`` beside ``response_time_ns``, the resource
and the blocking process named), explained in words."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main
from metah_py.lang import load_text
from metah_py.lang.printer import format_system

MS = 1_000_000
US = 1_000
MODEL = """\
processor cpu is
  scheduling => rate_monotonic;
  protocol => PROTOCOL;
end cpu;
shared data pose is
  access => (hi => 1 ms, lo => 2 ms);
end pose;
shared data map is
  access => (mid => 500 us, lo => 3 ms);
end map;
process hi is
attributes
  period => 5 ms;
  execution_time => 1 ms;
end hi;
process mid is
attributes
  period => 10 ms;
  execution_time => 2 ms;
end mid;
process lo is
attributes
  period => 20 ms;
  execution_time => 5 ms;
end lo;
application app is
  processes hi, mid, lo;
  on cpu;
end app;
"""


def _run(capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str,
         *args: str) -> tuple[int, str, str]:
    path = tmp_path / "m.mh"
    path.write_text(text)
    code = main(["analyze", str(path), *args])
    out = capsys.readouterr()
    return code, out.out, out.err


def _processes(out: str) -> dict[str, dict[str, object]]:
    doc = json.loads(out)
    procs = doc["applications"][0]["modes"][0]["processors"][0]["processes"]
    return {p["name"]: p for p in procs}


@pytest.mark.parametrize("protocol", ["priority_ceiling", "immediate_ceiling"])
def test_blocking_in_json_and_words(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                    protocol: str) -> None:
    text = MODEL.replace("PROTOCOL", protocol)
    code, out, _ = _run(capsys, tmp_path, text, "--format", "json")
    assert code == 0
    doc = json.loads(out)
    assert doc["applications"][0]["modes"][0]["processors"][0]["protocol"] == protocol
    p = _processes(out)
    got = {n: (x["blocking_ns"], x["blocking_resource"], x["blocker"], x["response_time_ns"])
           for n, x in p.items()}
    # hi: 1 + 2 (lo on pose); mid: 2 + 3 (lo on map) + 2 hi jobs = 7; lo: never blocked
    assert got == {"hi": (2 * MS, "pose", "lo", 3 * MS),
                   "mid": (3 * MS, "map", "lo", 7 * MS),
                   "lo": (0, None, None, 9 * MS)}
    code, out, _ = _run(capsys, tmp_path, text)
    assert "hi: up to 2 ms by lo's critical section on pose" in out
    assert "mid: up to 3 ms by lo's critical section on map" in out


def test_round_trip() -> None:
    text = MODEL.replace("PROTOCOL", "immediate_ceiling").replace(
        "  execution_time => 5 ms;\nend lo;", "  execution_time => 5 ms;\n"
        "  preemptible => false;\nend lo;")
    system = load_text(text)
    assert system is not None
    again = load_text(format_system(system))
    assert again == system


def test_none_with_shared_data_is_an_error(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    code, out, err = _run(capsys, tmp_path, MODEL.replace("PROTOCOL", "none"))
    assert code == 1 and out == ""
    assert "unbounded priority inversion" in err and "[MH341]" in err
    assert "m.mh:3:3:" in err  # at the processor's protocol


def test_a_miss_names_the_resource_and_the_blocker(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    text = MODEL.replace("PROTOCOL", "priority_ceiling").replace(
        "access => (hi => 1 ms, lo => 2 ms)", "access => (hi => 1 ms, lo => 4500 us)")
    code, out, _ = _run(capsys, tmp_path, text)
    assert code == 3
    assert "hi misses its deadline 5 ms by 500 us" in out
    assert "blocked 4.5 ms by lo's critical section on pose" in out


def test_non_preemptive_processes_can_counterexample(capsys: pytest.CaptureFixture[str],
                                                     tmp_path: Path) -> None:
    """Bril, Lukkien & Verhaegh (2009) / Davis, Burns, Bril & Lukkien (2007): the CAN
    example as three non-preemptive processes (A 2.5 ms, B and C 3.5 ms, 1 ms each; C's
    deadline 3.4 ms). The first job of C responds in 3 ms; the second, pushed by its own
    predecessor's non-preemptive run, in 3.5 ms: a miss the first-job-only analysis
    does not see."""
    text = """\
processor link is
  scheduling => fixed_priority;
end link;
process A is attributes period => 2.5 ms; execution_time => 1 ms; priority => 3;
  preemptible => false; end A;
process B is attributes period => 3.5 ms; execution_time => 1 ms; priority => 2;
  preemptible => false; end B;
process C is attributes period => 3.5 ms; deadline => 3.4 ms; execution_time => 1 ms;
  priority => 1; preemptible => false; end C;
application can is
  processes A, B, C;
  on link;
end can;
"""
    code, out, _ = _run(capsys, tmp_path, text, "--format", "json")
    assert code == 3
    p = _processes(out)
    assert p["C"]["response_time_ns"] == 3500 * US and not p["C"]["schedulable"]
    assert p["A"]["blocking_ns"] == 1 * MS and p["A"]["blocker"] in ("B", "C")


def test_non_preemptive_node(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """A non-preemptive node blocks higher-priority processes for its length; the rest of
    the job stays preemptible."""
    text = """\
processor cpu is
end cpu;
process hi is attributes period => 5 ms; execution_time => 1 ms; end hi;
process lo is attributes period => 20 ms;
  nodes => (plan => 2 ms { preemptible => false; }, act => 3 ms); end lo;
application app is
  processes hi, lo;
  on cpu;
end app;
"""
    code, out, _ = _run(capsys, tmp_path, text, "--format", "json")
    assert code == 0
    p = _processes(out)
    assert (p["hi"]["blocking_ns"], p["hi"]["blocker"], p["hi"]["response_time_ns"]) == (
        2 * MS, "lo", 3 * MS)
    # lo: 5 + ceil(w/5) 1 = 7 (fully preemptive end: the exact RTA)
    assert p["lo"]["response_time_ns"] == 7 * MS


def test_simulate_cross_check_holds_with_blocking(capsys: pytest.CaptureFixture[str],
                                                  tmp_path: Path) -> None:
    """``metah simulate`` runs the locks and the non-preemptive process as analysed, and
    its cross-check (observed <= analysed) holds; with offsets the low process locks just
    before the others arrive and the high one is blocked in the simulation too."""
    text = MODEL.replace("PROTOCOL", "immediate_ceiling").replace(
        "  execution_time => 1 ms;\nend hi;", "  execution_time => 1 ms;\n"
        "  offset => 1 ms;\nend hi;").replace(
        "  execution_time => 2 ms;\nend mid;", "  execution_time => 2 ms;\n"
        "  offset => 1 ms;\nend mid;")
    path = tmp_path / "m.mh"
    path.write_text(text)
    code = main(["simulate", str(path), "--format", "json"])
    out = capsys.readouterr().out
    assert code == 0, out
    doc = json.loads(out)
    assert doc["cross_check_ok"] is True
    procs = {p["name"]: p for a in doc["applications"] for r in a["processors"]
             for p in r["processes"]}
    # hi arrives at 1 ms while lo holds pose (locked at 0 for 2 ms): it waits 1 ms
    assert procs["hi"]["max_response_time_ns"] == 2 * MS
    assert procs["hi"]["analysed_response_time_ns"] == 3 * MS
