"""The verdict gates CI: any requirement of the model that does not hold (an infeasible
processor, a violated flow latency, a queue that loses events the model does not allow
to lose) makes ``metah analyze`` and ``metah report`` exit 3, and the text, JSON and HTML
lead with it. Losses the model allows (``drop_oldest``/``drop_newest``) are warnings."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.analysis.system import analyse_system
from metah_py.analysis.verdict import Kind
from metah_py.cli import main
from metah_py.lang import load_text
from tests.conftest import ROOT

MODEL = """\
type Reading;

processor cpu is
  scheduling => rate_monotonic;
end cpu;

process sensor is
  reading : out event data Reading;
  level : out data Reading;
attributes
  period => 10 ms;
  execution_time => 1 ms;
end sensor;

process logger is
  readings : in event data Reading;
  level : in data Reading;
attributes
  period => 50 ms;
  execution_time => 5 ms;
end logger;

application app is
  processes sensor, logger;
  connections
    sensor.reading -> logger.readings {QUEUE};
    sensor.level -> logger.level;
  on cpu;
  flows
    flow f : sensor.level -> logger.level { latency => LATENCY; };
end app;
"""


def model(tmp_path: Path, queue: str = "", latency: str = "1 s") -> Path:
    path = tmp_path / "m.mh"
    path.write_text(MODEL.replace("QUEUE", queue).replace("LATENCY", latency),
                    encoding="utf-8")
    return path


def run(capsys: pytest.CaptureFixture[str], *args: str | Path) -> tuple[int, str]:
    rc = main([str(a) for a in args])
    return rc, capsys.readouterr().out


def test_all_requirements_hold(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    rc, out = run(capsys, "analyze", model(tmp_path), "--format", "json")
    doc = json.loads(out)
    assert rc == 0
    assert doc["schema"] == "metah-analyze/1"
    assert doc["feasible"] is True and doc["schedulable"] is True
    assert doc["verdict"] == {"ok": True, "reasons": [], "warnings": []}
    rc, out = run(capsys, "analyze", model(tmp_path))
    assert rc == 0 and out.splitlines()[0] == "Verdict: feasible: every requirement holds"


def test_violated_flow_fails_although_every_schedule_is_feasible(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = model(tmp_path, latency="1 ms")
    rc, out = run(capsys, "analyze", path, "--format", "json")
    doc = json.loads(out)
    assert rc == 3
    assert doc["schedulable"] is True and doc["feasible"] is False
    (reason,) = doc["verdict"]["reasons"]
    assert reason["kind"] == "flow_latency_violated" and reason["subject"] == "f"
    assert "required 1 ms" in reason["message"]
    (mode,) = doc["applications"][0]["modes"]
    assert mode["feasible"] is False and mode["schedulable"] is True
    rc, out = run(capsys, "analyze", path)
    lines = out.splitlines()
    assert rc == 3
    assert lines[0] == "Verdict: INFEASIBLE: 1 requirement does not hold"
    assert lines[1].startswith("  - flow f: latency up to ")
    assert lines[1].endswith("exceeds the required 1 ms")


@pytest.mark.parametrize("queue", ["queue_size => 2; overflow => error;", "queue_size => 2;"])
def test_queue_overflow_not_allowed_fails(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                          queue: str) -> None:
    rc, out = run(capsys, "analyze", model(tmp_path, queue=f" {queue} "), "--format", "json")
    doc = json.loads(out)
    assert rc == 3 and doc["feasible"] is False and doc["schedulable"] is True
    (reason,) = doc["verdict"]["reasons"]
    assert reason["kind"] == "queue_overflow"
    assert reason["subject"] == "sensor.reading -> logger.readings"
    assert doc["verdict"]["warnings"] == []


@pytest.mark.parametrize("policy", ["drop_oldest", "drop_newest"])
def test_allowed_overflow_is_a_warning(capsys: pytest.CaptureFixture[str], tmp_path: Path,
                                       policy: str) -> None:
    path = model(tmp_path, queue=f" queue_size => 2; overflow => {policy}; ")
    rc, out = run(capsys, "analyze", path, "--format", "json")
    doc = json.loads(out)
    assert rc == 0 and doc["feasible"] is True
    (warning,) = doc["verdict"]["warnings"]
    assert warning["kind"] == "queue_overflow_allowed" and policy in warning["message"]
    rc, out = run(capsys, "analyze", path)
    lines = out.splitlines()
    assert rc == 0 and lines[0] == "Verdict: feasible: every requirement holds"
    assert lines[1] == "Warning:" and policy in lines[2]


def test_infeasible_processor_is_a_reason(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out = run(capsys, "analyze", ROOT / "models" / "figure8.mh", "--format", "json")
    doc = json.loads(out)
    assert rc == 3 and doc["feasible"] is False and doc["schedulable"] is False
    (reason,) = doc["verdict"]["reasons"]
    assert (reason["kind"], reason["processor"]) == ("processor_infeasible", "cpu")
    assert "B can miss its deadline 7 ms (worst response 7.25 ms)" in reason["message"]


def test_every_finding_is_reported_once_in_order(tmp_path: Path) -> None:
    text = MODEL.replace("QUEUE", " queue_size => 2; overflow => error; ").replace(
        "LATENCY", "1 ms").replace("execution_time => 5 ms", "execution_time => 46 ms")
    system = load_text(text, "m.mh")
    assert system is not None
    v = analyse_system(system).verdict
    assert [f.kind for f in v.reasons] == [Kind.PROCESSOR_INFEASIBLE, Kind.QUEUE_OVERFLOW,
                                           Kind.FLOW_LATENCY_VIOLATED]


def test_report_leads_with_the_verdict(capsys: pytest.CaptureFixture[str],
                                       tmp_path: Path) -> None:
    out = tmp_path / "r.html"
    rc, _ = run(capsys, "report", model(tmp_path, latency="1 ms"), "-o", out)
    html = out.read_text(encoding="utf-8")
    assert rc == 3
    summary = html.index('id="summary"')
    assert "Infeasible: 1 requirement does not hold" in html[summary:summary + 200]
    reasons = html.index('id="reasons"')
    assert "flow f: latency up to" in html[reasons:reasons + 300]
    assert "Every processor schedule is feasible" not in html
