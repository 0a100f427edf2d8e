"""Sensitivity on demand past a size (issue 15: "sensitivity within a few times the
analysis, or on demand, with progress"): ``metah analyze`` computes the per-process
sensitivity by default on processors of at most ``SENSITIVITY_DEFAULT_MAX_PROCESSES``
processes; a bigger processor says it was not computed, why and how to ask for it (text
and JSON, never silently missing), and ``--sensitivity`` computes it exactly. The limit
is injected small here so that small models take every branch."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import jsonschema
import pytest

import metah_py.commands.analyze as analyze_command
from metah_py import schemas
from metah_py.analysis.sensitivity import fp_sensitivity
from metah_py.analysis.system import DEFAULT_MODE, SENSITIVITY_DEFAULT_MAX_PROCESSES, mode_tasksets
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.progress import Progress

MODEL = """processor cpu is
  scheduling => rate_monotonic;
end cpu;
processor small is
  scheduling => rate_monotonic;
end small;
""" + "".join(f"""process p{i} is
attributes
  period => {(5, 10, 20, 20, 40, 40)[i]} ms;
  execution_time => {500 + 250 * i} us;
end p{i};
""" for i in range(6)) + """application two is
  processes p0, p1, p2, p3, p4, p5;
  on cpu (p0, p1, p2, p3, p4);
  on small (p5);
end two;
"""


@pytest.fixture
def model(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    monkeypatch.setattr(analyze_command, "SENSITIVITY_DEFAULT_MAX_PROCESSES", 3)
    monkeypatch.setenv("METAH_PROGRESS", "never")
    path = tmp_path / "two.mh"
    path.write_text(MODEL, encoding="utf-8")
    return path


def _json(capsys: pytest.CaptureFixture[str], *argv: str) -> dict[str, Any]:
    assert main(["analyze", "--format", "json", *argv]) == 0
    doc: dict[str, Any] = json.loads(capsys.readouterr().out)
    jsonschema.Draft202012Validator(schemas.load(doc["schema"])).validate(doc)
    return doc


def _processors(doc: dict[str, Any]) -> dict[str, dict[str, Any]]:
    return {p["name"]: p for p in doc["applications"][0]["modes"][0]["processors"]}


def test_the_default_limit_is_what_the_docs_say() -> None:
    text = (Path(__file__).resolve().parents[2] / "docs" / "cli.md").read_text("utf-8")
    assert f"at most {SENSITIVITY_DEFAULT_MAX_PROCESSES} processes" in text


def test_a_processor_above_the_limit_says_not_computed_and_how_to_ask(
        model: Path, capsys: pytest.CaptureFixture[str]) -> None:
    procs = _processors(_json(capsys, str(model)))
    big, small = procs["cpu"], procs["small"]
    assert big["sensitivity"] == {"status": "not_computed", "reason": "size",
                                  "processes": 5, "max_processes": 3,
                                  "request": "--sensitivity"}
    assert all(p["max_execution_time_status"] == "skipped" and
               p["max_execution_time_ns"] is None for p in big["processes"])
    # the small processor of the same model is computed as before
    assert small["sensitivity"]["status"] == "computed"
    assert small["sensitivity"]["reason"] is None
    assert [p["max_execution_time_status"] for p in small["processes"]] == ["exact"]
    assert main(["analyze", str(model)]) == 0
    out = capsys.readouterr().out
    assert out.count("Max exec not computed: 5 processes on this processor, above the 3 "
                     "for which it is computed by default; run with --sensitivity") == 1


def test_sensitivity_option_computes_it_exactly(
        model: Path, capsys: pytest.CaptureFixture[str]) -> None:
    big = _processors(_json(capsys, "--sensitivity", str(model)))["cpu"]
    assert big["sensitivity"]["status"] == "computed"
    system = load_file(model, Diagnostics())
    assert system is not None
    ts = mode_tasksets(system, system.applications[0], DEFAULT_MODE)["cpu"][0]
    expected = {s.task: s.max_wcet_ns for s in fp_sensitivity(ts)}
    assert {p["name"]: p["max_execution_time_ns"] for p in big["processes"]} == expected
    assert all(p["max_execution_time_status"] == "exact" for p in big["processes"])
    assert main(["analyze", "--sensitivity", str(model)]) == 0
    assert "Max exec not computed" not in capsys.readouterr().out


def test_no_sensitivity_is_a_reason_of_its_own(
        model: Path, capsys: pytest.CaptureFixture[str]) -> None:
    procs = _processors(_json(capsys, "--no-sensitivity", str(model)))
    assert {p["sensitivity"]["reason"] for p in procs.values()} == {"skipped"}
    assert {p["sensitivity"]["request"] for p in procs.values()} == {None}
    assert main(["analyze", "--no-sensitivity", str(model)]) == 0
    assert "Max exec not computed" not in capsys.readouterr().out


def test_both_options_are_a_usage_error(model: Path,
                                        capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["analyze", "--sensitivity", "--no-sensitivity", str(model)]) == 2
    assert "not allowed with" in capsys.readouterr().err


def test_requested_sensitivity_shows_progress(
        model: Path, monkeypatch: pytest.MonkeyPatch,
        capsys: pytest.CaptureFixture[str]) -> None:
    import metah_py.commands.summary as summary
    import metah_py.progress as progress_module

    def every_update(label: str, total: int | None = None, **_: object) -> Progress:
        return Progress(label, total, delay=0.0, interval=0.0)  # no wall-clock throttle

    monkeypatch.setenv("METAH_PROGRESS", "always")
    monkeypatch.setattr(progress_module, "progress", every_update)
    monkeypatch.setattr(summary, "SENSITIVITY_PROGRESS_MIN", 1)
    assert main(["analyze", "--sensitivity", str(model)]) == 0
    err = capsys.readouterr().err
    for done in range(5):
        assert f"cpu: sensitivity {done}/5" in err


def test_report_follows_the_same_rule(model: Path, tmp_path: Path,
                                      monkeypatch: pytest.MonkeyPatch) -> None:
    """``metah report`` agrees with ``analyze``: the big processor's note says the max
    exec was not computed and how to ask; ``--sensitivity`` computes it (no note)."""
    import metah_py.commands.report as report_command

    monkeypatch.setattr(report_command, "SENSITIVITY_DEFAULT_MAX_PROCESSES", 3)
    out = tmp_path / "r.html"
    assert main(["report", str(model), "-o", str(out), "--horizon", "100 ms"]) == 0
    html = out.read_text(encoding="utf-8")
    assert html.count("Max exec not computed: 5 processes on this processor") == 1
    assert main(["report", str(model), "-o", str(out), "--horizon", "100 ms",
                 "--sensitivity"]) == 0
    assert "Max exec not computed" not in out.read_text(encoding="utf-8")
