"""``jitter => T;`` end to end: parsed, printed back, analysed (JSON ``jitter_ns``), the
response measured from the arrival (Tindell, Burns & Wellings 1994)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main
from metah_py.lang import load_text
from metah_py.lang.printer import format_system

MS = 1_000_000
MODEL = """\
type T;
processor cpu is
  scheduling => rate_monotonic;
end cpu;
process hi is
  o : out data T;
attributes
  period => 4 ms;
  jitter => 2 ms;
  execution_time => 1 ms;
end hi;
process lo is
  i : in data T;
attributes
  period => 10 ms;
  jitter => 1 ms;
  deadline => 6 ms;
  execution_time => 3 ms;
end lo;
application app is
  processes hi, lo;
  connections
    hi.o -> lo.i;
  on cpu;
end app;
"""


def test_jitter_parses_and_prints_back() -> None:
    system = load_text(MODEL, "m.mh")
    assert system is not None
    hi = system.process("hi")
    assert hi is not None and hi.jitter_ns == 2 * MS
    text = format_system(system)
    assert "jitter => 2 ms;" in text
    again = load_text(text, "m.mh")
    assert again is not None
    lo = again.process("lo")
    assert lo is not None and lo.jitter_ns == MS


def test_jitter_in_analysis_json(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "m.mh"
    f.write_text(MODEL)
    rc = main(["analyze", str(f), "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc == 0
    (cpu,) = doc["applications"][0]["modes"][0]["processors"]
    by = {p["name"]: p for p in cpu["processes"]}
    assert by["hi"]["jitter_ns"] == 2 * MS and by["lo"]["jitter_ns"] == MS
    # lo: w = 3 + ceil((w + 2) / 4) -> 5 ms, plus its own 1 ms jitter
    assert by["lo"]["response_time_ns"] == 6 * MS and by["lo"]["slack_ns"] == 0
    assert by["hi"]["response_time_ns"] == 3 * MS


def test_jitter_miss_explained(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "m.mh"
    f.write_text(MODEL.replace("deadline => 6 ms;", "deadline => 5 ms;"))
    rc = main(["analyze", str(f)])
    out = capsys.readouterr().out
    assert rc == 3
    assert "released up to 1 ms after its arrival" in out
    assert "preempted by hi: 2 x 1 ms" in out


def test_negative_jitter_is_located(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "m.mh"
    f.write_text(MODEL.replace("jitter => 2 ms;", "jitter => -2 ms;"))
    rc = main(["check", str(f)])
    cap = capsys.readouterr()
    err = cap.out + cap.err
    assert rc == 1
    assert f"{f}:9:13: error:" in err and "[MH303]" in err
