"""``metah analyze`` on models with free choices (worst case or "run synthesize"), and
the constraints of determined models as verdicts."""

from __future__ import annotations

import json
import re
from pathlib import Path

import pytest

from metah_py.cli import main

HEAD = """
processor cpu is
  scheduling => {sched};
end cpu;
process a is
attributes
  period => {pa};
  execution_time => 4 ms;
end a;
process b is
attributes
  period => {pb};
  execution_time => 5 ms;
end b;
application app is
  processes a, b;
  on cpu;
{extra}end app;
"""


def model(tmp_path: Path, *, sched: str = "rate_monotonic", pa: str = "one of (10 ms, 20 ms)",
          pb: str = "20 ms .. 40 ms step 5 ms", extra: str = "") -> str:
    path = tmp_path / "m.mh"
    path.write_text(HEAD.format(sched=sched, pa=pa, pb=pb, extra=extra), encoding="utf-8")
    return str(path)


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    rc = main(list(args))
    out, err = capsys.readouterr()
    return rc, out, err


def test_worst_case_feasible_means_every_choice(tmp_path: Path,
                                                capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "analyze", model(tmp_path))
    assert rc == 0
    assert "a.period in one of (10 ms, 20 ms)" in out
    assert "every free period at its shortest" in out
    assert re.search(r"^\s+a\s+10 ms", out, re.M) and re.search(r"^\s+b\s+20 ms", out, re.M)


def test_worst_case_infeasible_is_a_false_verdict(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = run(capsys, "analyze", model(tmp_path, pa="one of (5 ms, 20 ms)"),
                     "--format", "json")
    assert rc == 3
    doc = json.loads(out)
    assert doc["worst_case"] is True and doc["feasible"] is False
    assert [f["name"] for f in doc["free"]] == ["a.period", "b.period"]


def test_no_single_worst_case_points_to_synthesize(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    extra = "  parameter speed => 0 m/s .. 2 m/s;\n"
    rc, _, err = run(capsys, "analyze", model(tmp_path, extra=extra))
    assert rc == 1
    assert "speed in 0 m/s .. 2 m/s" in err and "[MH616]" in err
    assert "metah synthesize" in err


def test_other_commands_refuse_free_models(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    rc, _, err = run(capsys, "simulate", model(tmp_path))
    assert rc == 1 and "[MH616]" in err and "metah synthesize" in err


def test_constraints_are_verdicts(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    holds = "  constant d => 3 m;\n  constraint c: d >= 2 m/s * b.period;\n"
    rc, out, _ = run(capsys, "analyze", model(tmp_path, pa="10 ms", pb="20 ms", extra=holds))
    assert rc == 0 and "c: holds (3 m vs 0.04 m)" in out
    violated = "  constraint late: b.response <= 8 ms;\n"
    rc, out, _ = run(capsys, "analyze", model(tmp_path, pa="10 ms", pb="20 ms", extra=violated),
                     "--format", "json")
    assert rc == 3
    req = json.loads(out)["requirements"][0]
    assert req["holds"] is False
    assert req["constraints"][0] == {"name": "late", "mode": "default", "holds": False,
                                     "left": "9/1000", "right": "1/125", "line": 18}
