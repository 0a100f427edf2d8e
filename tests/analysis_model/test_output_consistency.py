"""Output that must never contradict itself: a feasible verdict with MISS rows, a bound
quoted for the wrong priority order, advice that deletes a process, a cross-check that
claims equality with an unbounded value, a rounded 100% at the edge of feasibility."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.analysis import Policy, Task, TaskSet, fp_sensitivity
from metah_py.analysis.render import render_text
from metah_py.analysis.report import to_json
from metah_py.analysis.scaling import LimitStatus
from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file, load_text

PROC = """\
process {name} is
attributes
  period => {period};
  {extra}execution_time => {exec};
end {name};
"""


def model(tmp_path: Path, scheduling: str, *procs: tuple[str, str, str, str]) -> Path:
    """``procs``: (name, period, execution time, extra attribute lines)."""
    text = f"processor cpu is\n  scheduling => {scheduling};\nend cpu;\n\n"
    for name, period, exec_time, extra in procs:
        text += PROC.format(name=name, period=period, exec=exec_time, extra=extra) + "\n"
    names = ", ".join(p[0] for p in procs)
    text += f"application app is\n  processes {names};\n  on cpu;\nend app;\n"
    path = tmp_path / "m.mh"
    path.write_text(text, encoding="utf-8")
    return path


def run(capsys: pytest.CaptureFixture[str], *args: str | Path) -> tuple[int, str]:
    rc = main([str(a) for a in args])
    return rc, capsys.readouterr().out


def test_edf_at_full_utilization_never_contradicts_its_verdict(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """U = 11999999/12000002: feasible, but the busy period holds ~6 million jobs, past
    the cap of the response computation. The demand test proves every deadline met, so
    the deadline is a sound response bound: no row may say MISS or unbounded."""
    path = model(tmp_path, "edf", ("A", "2 ns", "1 ns", ""),
                 ("B", "6000001 ns", "2999999 ns", ""))
    rc, out = run(capsys, "analyze", path)
    assert rc == 0
    assert "MISS" not in out and "unbounded" not in out
    assert "Total utilization = 99.99998%" in out  # not a rounded 100.0%
    assert "<= 6.000001 ms" in out and "Responses marked <= are the deadlines" in out
    rc, out = run(capsys, "analyze", path, "--format", "json")
    cpu = json.loads(out)["applications"][0]["modes"][0]["processors"][0]
    assert cpu["feasible"] is True
    for p in cpu["processes"]:
        assert p["schedulable"] is True
        assert p["response_time_kind"] == "deadline_bound"
        assert p["response_time_ns"] == p["deadline_ns"]


def test_edf_response_cap_on_an_infeasible_processor_says_not_computed(tmp_path: Path) -> None:

    path = model(tmp_path, "edf", ("A", "2 ns", "1 ns", ""),
                 ("B", "6000001 ns", "2999999 ns", "deadline => 3 ms;\n  "))
    system = load_file(path, Diagnostics())
    assert system is not None
    report = analyse_system(system, AnalysisConfig(sensitivity=False))
    out = render_text(report)
    assert not report.feasible
    assert "not computed" in out and "unbounded" not in out
    procs = to_json(report)["applications"][0]["modes"][0]["processors"][0]["processes"]
    assert {p["response_time_kind"] for p in procs} == {"not_computed"}


def test_a_response_not_computed_is_never_called_unbounded(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    """Preemption between nodes only (``--isolation none``) does not analyse release
    jitter: the responses are not computed and treated as misses. Text and JSON say the
    same, in the verdict line too (it used to say "worst response unbounded")."""
    path = model(tmp_path, "rate_monotonic", ("a", "5 ms", "2 ms", "jitter => 1 ms;\n  "),
                 ("b", "7 ms", "3.25 ms", ""))
    rc, out = run(capsys, "analyze", path, "--isolation", "none")
    assert rc == 3
    assert "unbounded" not in out
    assert "a can miss its deadline 5 ms (response not computed: treated as a miss)" in out
    assert "a: response not computed (treated as a miss)" in out
    rc, out = run(capsys, "analyze", path, "--isolation", "none", "--format", "json")
    procs = json.loads(out)["applications"][0]["modes"][0]["processors"][0]["processes"]
    assert {p["response_time_kind"] for p in procs} == {"not_computed"}


def test_liu_layland_only_for_rate_monotonic_order(capsys: pytest.CaptureFixture[str],
                                                   tmp_path: Path) -> None:
    # explicit priorities against the periods: the RM bounds say nothing about them
    path = model(tmp_path, "fixed_priority", ("fast", "5 ms", "3 ms", "priority => 1;\n  "),
                 ("slow", "10 ms", "3 ms", "priority => 2;\n  "))
    rc, out = run(capsys, "analyze", path)
    assert rc == 3
    assert "Liu & Layland" not in out
    assert "fixed priority priorities" not in out
    assert "infeasible under the declared priorities" in out
    rc, out = run(capsys, "analyze", path, "--format", "json")
    assert json.loads(out)["applications"][0]["modes"][0]["processors"][0][
        "utilization_bounds_apply"] is False
    # the same order as rate monotonic: the bounds apply
    path = model(tmp_path, "fixed_priority", ("fast", "5 ms", "3 ms", "priority => 2;\n  "),
                 ("slow", "10 ms", "3 ms", "priority => 1;\n  "))
    rc, out = run(capsys, "analyze", path)
    assert rc == 0 and "Liu & Layland 82.8% not met" in out


def test_advice_never_cuts_to_zero_and_prefers_deadline_monotonic(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = model(tmp_path, "rate_monotonic",
                 ("estop", "100 ms", "2 ms", "deadline => 2 ms;\n  "),
                 ("control", "10 ms", "2 ms", ""))
    rc, out = run(capsys, "analyze", path)
    assert rc == 3
    assert "to 0 ns" not in out
    advice = out[out.index("  Advice:"):]
    assert "or use deadline-monotonic priorities (scheduling => deadline_monotonic)" in advice
    assert "explicit priorities" not in advice
    assert "deadline-monotonic priorities are feasible" in out
    rc, out = run(capsys, "analyze", path, "--format", "json")
    adv = json.loads(out)["applications"][0]["modes"][0]["processors"][0]["explanation"][
        "advice"]
    assert adv["deadline_monotonic_feasible"] is True
    assert all(c["max_execution_time_ns"] > 0 for c in adv["execution_time_cuts"])


def test_cross_check_says_what_was_observed_when_unbounded(
        capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    path = model(tmp_path, "rate_monotonic", ("a", "10 ms", "6 ms", ""),
                 ("b", "20 ms", "10 ms", ""))
    rc, out = run(capsys, "simulate", path)
    assert rc == 3
    (line,) = [x for x in out.splitlines() if "Cross-check" in x]
    assert "for every process" not in line
    assert "observed = analysed for a" in line
    assert "b: analysed unbounded, observed up to 28 ms, 1 miss" in line
    assert line.endswith("; 1 deadline miss, as the analysis predicts: OK")


D_BEYOND_T = [(425_000, 805_955, 41_808), (621_000, 930_176, 269_100),
              (221_000, 264_187, 68_397), (741_000, 2_043_992, 66_582)]


def test_sensitivity_work_cap_is_not_computed_never_a_guess() -> None:
    """Deadlines beyond periods near saturation: the search is bounded by a deterministic
    work cap; what it could not finish is CAP (not computed), the rest is unchanged."""

    ts = TaskSet(tuple(Task(f"t{i}", p, d, c) for i, (p, d, c) in enumerate(D_BEYOND_T)),
                 Policy.RATE_MONOTONIC)
    full = {s.task: s for s in fp_sensitivity(ts, max_evaluations=None)}
    capped = fp_sensitivity(ts, max_evaluations=2_000)
    assert any(s.status is LimitStatus.CAP for s in capped)
    for s in capped:
        if s.status is LimitStatus.CAP:
            assert s.max_wcet_ns is None
        else:
            assert (s.status, s.max_wcet_ns) == (full[s.task].status, full[s.task].max_wcet_ns)


def test_work_cap_is_said_with_the_way_out() -> None:

    text = "processor cpu is\n  scheduling => rate_monotonic;\nend cpu;\n"
    for i, (p, d, c) in enumerate(D_BEYOND_T):
        text += (f"process t{i} is\nattributes\n  period => {p} ns;\n  deadline => {d} ns;\n"
                 f"  execution_time => {c} ns;\nend t{i};\n")
    text += "application app is\n  processes t0, t1, t2, t3;\n  on cpu;\nend app;\n"
    system = load_text(text, "m.mh")
    assert system is not None
    report = analyse_system(system, AnalysisConfig(sensitivity_evaluations=2_000))
    out = render_text(report)
    assert "not computed" in out and "use --no-sensitivity" in out
    procs = report.applications[0].modes[0].processors[0].processes
    assert {x.sensitivity_status for x in procs} >= {"not_computed"}


def test_percentages_never_round_onto_100() -> None:
    from fractions import Fraction

    from metah_py.analysis.verdict import pct

    assert pct(Fraction(1)) == "100.0%" and pct(Fraction(4177, 5000)) == "83.5%"
    assert pct(Fraction(11999999, 12000002)) == "99.99998%"
    assert pct(Fraction(2501, 2500)) == "100.04%"
    assert pct(1 - Fraction(1, 10**13)) == "99.999999999%"
    assert pct(1 + Fraction(1, 10**13)) == "100.000000001%"
