"""``metah synthesize`` end to end: the paper's two examples, the JSON contract, ``-o``
round trips, exit statuses.

No outcome here may depend on the clock: every synthesis runs with ``--timeout none`` and
a counted ``--work`` limit (Z3 resource units) many times what it needs, and the tests
check the margin on the work it reports."""

from __future__ import annotations

import json
from fractions import Fraction
from pathlib import Path

import pytest
import z3

from metah_py.cli import main
from metah_py.synth import explain
from tests.conftest import ROOT

MODELS = ROOT / "models"


WORK = "200000000"
"""A counted limit far above what any synthesis here spends (asserted below)."""


def run(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    argv = list(args)
    if argv[0] == "synthesize" and "--timeout" not in argv:
        argv += ["--timeout", "none", "--work", WORK]
    rc = main(argv)
    out, err = capsys.readouterr()
    return rc, out, err


def test_explorer_takes_detect_goto_only_because_near_moveto_cannot_work(
        capsys: pytest.CaptureFixture[str], monkeypatch: pytest.MonkeyPatch) -> None:
    # A smaller explanation budget (counted, so deterministic): the relaxations found
    # need under 0.1 million units each; the bounds no change repairs would otherwise
    # spend their full share proving nothing
    monkeypatch.setattr(explain, "EXPLAIN_WORK", 2_000_000)
    monkeypatch.setattr(explain, "PER_CANDIDATE_WORK", 500_000)
    rc, out, _ = run(capsys, "synthesize", str(MODELS / "explore.mh"),
                     "--objective", "max-quality", "--format", "json")
    assert rc == 0
    doc = json.loads(out)
    assert doc["schema"] == "metah-synthesize/1" and doc["status"] == "optimal"
    assert doc["assignment"]["alternatives"] == {"behaviours": "detect_goto"}
    assert doc["verification"]["feasible"] is True
    (why,) = doc["why_not"]
    assert why["option"] == "near_moveto" and why["status"] == "infeasible"
    kinds = {c["kind"] for c in why["explanation"]["conflicts"]}
    # Near/MoveTo fails for both detector periods: at 200 ms the processor (home_moveto
    # misses), at 300 ms the flow's latency; every item is located
    assert {"processor", "flow", "period"} <= kinds
    texts = " | ".join(c["text"] for c in why["explanation"]["conflicts"])
    assert "home_moveto misses its deadline" in texts and "flow hide_near" in texts
    assert all(c["line"] > 0 for c in why["explanation"]["conflicts"])
    expl = why["explanation"]
    # what the explanation's budget cut short is told apart from what is proved hopeless
    assert set(expl["undecided"]) <= set(expl["not_repairing"])
    assert "latency:hide_near" not in expl["not_repairing"]
    relax = why["explanation"]["minimal_relaxation"]
    assert relax.startswith("require flow hide_near within ") and relax.endswith("(now 500 ms)")
    assert doc["search"]["stopped_by"] is None and doc["search"]["work"] < int(WORK) // 50


def test_explorer_keeps_near_moveto_when_it_can_be_made_feasible(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    text = (MODELS / "explore.mh").read_text(encoding="utf-8").replace(
        "latency => 500 ms", "latency => 700 ms")
    (tmp_path / "lib").mkdir()
    (tmp_path / "lib" / "robot_types.mh").write_text(
        (MODELS / "lib" / "robot_types.mh").read_text(encoding="utf-8"), encoding="utf-8")
    path = tmp_path / "explore700.mh"
    path.write_text(text, encoding="utf-8")
    rc, out, _ = run(capsys, "synthesize", str(path), "--objective", "max-quality",
                     "--format", "json")
    doc = json.loads(out)
    assert rc == 0 and doc["assignment"]["alternatives"] == {"behaviours": "near_moveto"}
    assert doc["assignment"]["periods_ns"] == {"objects_near": 300_000_000}
    assert doc["why_not"] == []


def test_fastest_safe_speed_is_exact_and_the_closed_form_holds(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_mh = tmp_path / "stop.mh"
    rc, out, _ = run(capsys, "synthesize", str(MODELS / "stopping.mh"), "--objective",
                     "max:speed", "--format", "json", "-o", str(out_mh))
    assert rc == 0
    doc = json.loads(out)
    assert doc["status"] == "optimal"
    # decided by the proof, far from any limit: the same on a loaded machine
    assert doc["search"]["stopped_by"] is None and doc["search"]["work"] < int(WORK) // 50
    p_ns = doc["assignment"]["periods_ns"]["steer"]
    p = Fraction(p_ns, 10**9)
    v = Fraction(doc["assignment"]["parameters"]["speed"])
    d, a = Fraction(3), Fraction(1, 2)
    # the paper's constraint, in the closed form of the issue: p <= (d - v^2/2a) / (2v)
    assert p <= (d - v * v / (2 * a)) / (2 * v)
    (term,) = doc["objective"]["terms"]
    assert term["optimal"] is True and term["value"] is None  # irrational
    # the exact optimum is the root of v^2/(2a) + 2 p v - d: -2ap + sqrt(4a^2p^2 + 2ad)
    coeffs = [int(c) for c in term["algebraic"]["polynomial"]]
    x = z3.Real("x")
    s = z3.Solver()
    poly = sum(c * x**k for k, c in enumerate(coeffs))
    closed = -2 * a * p + z3.Sqrt(4 * a * a * p * p + 2 * a * d)
    qa, qp, qd = (z3.RealVal(str(f)) for f in (a, p, d))
    closed = -2 * qa * qp + z3.Sqrt(4 * qa * qa * qp * qp + 2 * qa * qd)
    s.add(poly == 0, x > 0, x == closed)
    assert s.check() == z3.sat
    s2 = z3.Solver()
    s2.add(poly == 0, x > 0, x != closed)
    assert s2.check() == z3.unsat  # the only positive root is the closed form
    approx = Fraction(term["decimal"].rstrip("."))
    assert 0 < approx - v < Fraction(1, 10**5)  # the model's speed is just below
    # the period is the shortest the processor can schedule: 1 ns less is infeasible
    text = out_mh.read_text(encoding="utf-8")
    assert "constant speed => " in text
    rc, _, _ = run(capsys, "analyze", str(out_mh))
    assert rc == 0
    faster = tmp_path / "faster.mh"
    faster.write_text(text.replace(f"period => {_ms(p_ns)};", f"period => {_ms(p_ns - 1)};"),
                      encoding="utf-8")
    rc, out, _ = run(capsys, "analyze", str(faster))
    assert rc == 3 and "infeasible" in out
    rc, _, _ = run(capsys, "fmt", "--check", str(out_mh))
    assert rc == 0


def _ms(ns: int) -> str:
    from metah_py.lang.times import format_time

    return format_time(ns)


MODEL = """
processor cpu is
  scheduling => fixed_priority;
end cpu;
process a is
attributes
  period => one of (5 ms, 10 ms);
  execution_time => 2 ms;
  priority => free;
end a;
process b is
attributes
  period => 7 ms .. 14 ms step 1 ms;
  execution_time => 3.25 ms;
  priority => free;
end b;
application app is
  processes a, b;
  on cpu;
{extra}end app;
"""


def model(tmp_path: Path, extra: str = "") -> str:
    path = tmp_path / "m.mh"
    path.write_text(MODEL.format(extra=extra), encoding="utf-8")
    return str(path)


def test_json_contract_and_priorities(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    rc, out, _ = run(capsys, "synthesize", model(tmp_path), "--format", "json")
    assert rc == 0
    doc = json.loads(out)
    assert set(doc) >= {"schema", "status", "assignment", "objective"}
    assert set(doc["assignment"]) == {"periods_ns", "priorities", "parameters",
                                      "alternatives"}
    # a at 5 ms above b: b needs 3.25 + 2 * 2 = 7.25 ms > 7 ms, so b at 8 ms is the best
    assert doc["assignment"]["periods_ns"] == {"a": 5_000_000, "b": 8_000_000}
    assert doc["assignment"]["priorities"] == {"a": 2, "b": 1}
    assert doc["objective"]["terms"][0]["value"] == "13000000/1"


def test_infeasible_explained_with_minimal_relaxation(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    quick = "  constraint quick: a.period + b.period <= 12 ms;\n"
    rc, out, _ = run(capsys, "synthesize", model(tmp_path, quick))
    assert rc == 3
    assert "infeasible" in out.splitlines()[0]
    assert "m.mh:20:3: constraint quick: a.period + b.period <= 12 ms" in out
    assert "Smallest single relaxation" in out
    rc, out, _ = run(capsys, "synthesize", model(tmp_path, quick), "--format", "json")
    doc = json.loads(out)
    assert doc["status"] == "infeasible" and doc["assignment"] is None
    assert doc["explanation"]["minimal_relaxation"] == "relax constraint quick by 1 ms"


def test_usage_errors_and_unknown(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    path = model(tmp_path)
    rc, _, err = run(capsys, "synthesize", path, "--objective", "max:nothing")
    assert rc == 2 and "not a parameter" in err
    rc, _, err = run(capsys, "synthesize", path, "--objective", "fastest")
    assert rc == 2 and "unknown objective" in err
    rc, _, err = run(capsys, "synthesize", path, "--weight", "a=-1")
    assert rc == 2
    rc, _, err = run(capsys, "synthesize", path, "--timeout", "0 s")
    assert rc == 2
    rc, out, _ = run(capsys, "synthesize", path, "--timeout", "1 ns", "--format", "json")
    assert rc == 6 and json.loads(out)["status"] == "unknown"
    assert json.loads(out)["search"]["stopped_by"] == "time"
    rc, _, err = run(capsys, "synthesize", path, "--work", "0")
    assert rc == 2 and "--work" in err
    # the counted limit stops a search reproducibly (the first Z3 call already)
    rc, out, _ = run(capsys, "synthesize", path, "--timeout", "none", "--work", "1",
                     "--format", "json")
    doc = json.loads(out)
    assert rc == 6 and doc["status"] == "unknown" and doc["search"]["stopped_by"] == "work"
    rc, out, _ = run(capsys, "synthesize", path, "--timeout", "none", "--work", "1")
    assert rc == 6 and "raise --work" in out
