"""Offset transactions end to end: ``metah analyze`` says which offset method gave the
responses, and why, in JSON (``offset_analysis``) and in words."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main

MS = 1_000_000
MODEL = """\
processor cpu is
  scheduling => fixed_priority;
end cpu;
process a is
attributes
  period => 10 ms;
  deadline => 5 ms;
  priority => 2;
  execution_time => 3 ms;
end a;
process b is
attributes
  period => 10 ms;
  deadline => BDL;
  priority => 3;
  offset => 5 ms;
  jitter => 2 ms;
  execution_time => 3 ms;
end b;
process c is
attributes
  period => 40 ms;
  priority => 1;
  execution_time => 2 ms;
end c;
application app is
  processes a, b, c;
  on cpu;
end app;
"""


def _analyze(capsys: pytest.CaptureFixture[str], tmp_path: Path, text: str,
             *args: str) -> tuple[int, str]:
    path = tmp_path / "m.mh"
    path.write_text(text)
    code = main(["analyze", str(path), *args])
    return code, capsys.readouterr().out


def test_jitter_with_offsets_uses_transactions(capsys: pytest.CaptureFixture[str],
                                              tmp_path: Path) -> None:
    """a (below b) meets its 5 ms deadline only thanks to b's offset and jitter: b is
    released 5 .. 7 ms after a's arrival, so a is never preempted (transaction bound 3 ms;
    the synchronous analysis: 3 + 3 = 6 ms, a miss)."""
    code, out = _analyze(capsys, tmp_path, MODEL.replace("BDL", "10 ms"), "--format",
                         "json")
    assert code == 0
    cpu = json.loads(out)["applications"][0]["modes"][0]["processors"][0]
    oa = cpu["offset_analysis"]
    assert oa["method"] == "offset_transactions"
    assert "jitter" in oa["reason"]
    assert oa["transactions"] == [{"period_ns": 40 * MS, "processes": ["a", "b", "c"]}]
    got = {p["name"]: p["response_time_ns"] for p in cpu["processes"]}
    assert got == {"a": 3 * MS, "b": 5 * MS, "c": 5 * MS}
    assert cpu["feasible"] is True
    code, out = _analyze(capsys, tmp_path, MODEL.replace("BDL", "10 ms"))
    assert code == 0
    assert "Offsets: offset transactions" in out and "40 ms: a, b, c" in out


def test_a_transaction_miss_is_explained(capsys: pytest.CaptureFixture[str],
                                        tmp_path: Path) -> None:
    code, out = _analyze(capsys, tmp_path, MODEL.replace("BDL", "4 ms"))
    assert code == 3
    assert "b may miss its deadline 4 ms by up to 1 ms: response bound 5 ms" in out
    assert "release of b" in out
    assert "b can miss its deadline 4 ms (response bound 5 ms)" in out
