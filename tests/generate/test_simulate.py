"""metah simulate: observed responses against the analysis (Figure 8, goto(x,y)), JSON
contract, Gantt and trace outputs, bad input, and a property test on random models."""

from __future__ import annotations

import json
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.analysis.simulation import simulate_mode
from metah_py.analysis.system import DEFAULT_MODE, AnalysisConfig, analyse_system
from metah_py.generate.timeline import chrome_trace, gantt_svg
from metah_py.model import (
    Application,
    Binding,
    ExecTime,
    Process,
    Processor,
    Scheduling,
    System,
)
from tests.generate.helpers import MODELS, ROOT, metah

MS = 1_000_000
US = 1_000


def test_figure8_misses_as_analysed(capsys: pytest.CaptureFixture[str]) -> None:
    assert metah("simulate", MODELS / "figure8.mh") == 3
    out = capsys.readouterr().out
    assert "horizon 35 ms (hyperperiod), 14 jobs simulated" in out
    row = next(line for line in out.splitlines() if line.strip().startswith("B "))
    assert row.split() == ["B", "5", "7.25", "ms", "5.9", "ms", "7.25", "ms", "7", "ms", "1",
                           "MISS"]
    assert ("Cross-check: observed = analysed for every process (synchronous fixed priority, "
            "implicit deadlines); 1 deadline miss, as the analysis predicts: OK") in out


def test_figure8_edf_meets_every_deadline(capsys: pytest.CaptureFixture[str]) -> None:
    assert metah("simulate", MODELS / "figure8_edf.mh", "--format", "json") == 0
    data = json.loads(capsys.readouterr().out)
    (cpu,) = data["applications"][0]["processors"]
    assert cpu["policy"] == "edf" and cpu["misses"] == 0 and cpu["cross_check"]["ok"]
    for p in cpu["processes"]:
        assert isinstance(p["max_response_time_ns"], int)
        assert p["max_response_time_ns"] <= p["analysed_response_time_ns"]


def test_goto_xy_json_contract(capsys: pytest.CaptureFixture[str]) -> None:
    assert metah("simulate", MODELS / "goto_xy.mh", "--format", "json") == 0
    data = json.loads(capsys.readouterr().out)
    assert data["schema"] == "metah-simulate/1" and data["cross_check_ok"] is True
    (app,) = data["applications"]
    assert (app["name"], app["mode"]) == ("goto_xy", "default")
    (cpu,) = app["processors"]
    assert cpu["horizon_ns"] == cpu["hyperperiod_ns"] == 500 * MS
    assert cpu["release"] == "synchronous" and cpu["complete"] is True
    got = {p["name"]: (p["jobs"], p["max_response_time_ns"], p["analysed_response_time_ns"])
           for p in cpu["processes"]}
    # hand-computed in tests/analysis_model: steer 37.9, localize 53.8, goal_input 55.7 ms
    assert got == {"goal_input": (1, 55_700_000, 55_700_000),
                   "localize": (2, 53_800_000, 53_800_000),
                   "steer": (5, 37_900_000, 37_900_000)}
    assert cpu["cross_check"] == {"ok": True, "expect_equal": True, "problems": []}


def test_modes_offsets_and_horizon(capsys: pytest.CaptureFixture[str]) -> None:
    assert metah("simulate", MODELS / "multimode_robot.mh", "--mode", "track",
                 "--horizon", "1 s", "--format", "json") == 0
    data = json.loads(capsys.readouterr().out)
    (app,) = data["applications"]
    assert app["mode"] == "track"
    vision = next(p for p in app["processors"] if p["name"] == "vision_cpu")
    assert vision["release"] == "offsets" and vision["horizon_ns"] == 1000 * MS
    assert not vision["horizon_is_default"]
    tracker = next(p for p in vision["processes"] if p["name"] == "tracker")
    assert tracker["offset_ns"] == 10 * MS and tracker["jobs"] == 5


def test_gantt_and_trace(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    g, t = tmp_path / "f8.svg", tmp_path / "f8.json"
    assert metah("simulate", MODELS / "figure8.mh", "--gantt", g, "--trace", t) == 3
    svg = g.read_text()
    assert svg.startswith("<?xml") and "<svg" in svg
    assert "<dc:date>" not in svg  # no timestamp: deterministic
    assert "cpu (rate monotonic), figure8 mode default: 14 jobs, 1 deadline miss" in svg
    trace = json.loads(t.read_text())
    ev = trace["traceEvents"]
    threads = {e["args"]["name"]: e["tid"] for e in ev if e["name"] == "thread_name"}
    assert threads == {"A": 1, "B": 2}
    slices = [e for e in ev if e["ph"] == "X"]
    assert all(isinstance(e["ts"], int | float) and e["dur"] > 0 for e in slices)
    assert sum(e["dur"] for e in slices if e["tid"] == 1) == 7 * 2000  # 7 jobs of 2 ms (µs)
    # B's first job is preempted at 5 ms: two slices, the second one late
    b0 = [e for e in slices if e["name"] == "B #0"]
    assert [(e["ts"], e["dur"], e["cat"]) for e in b0] == [(2000, 3000, "late"),
                                                          (7000, 250, "late")]
    instants = [e for e in ev if e["ph"] == "i"]
    assert sum(1 for e in instants if e["cat"] == "release") == 14
    misses = [e for e in instants if e["cat"] == "miss"]
    assert [(e["name"], e["ts"]) for e in misses] == [("deadline miss B #0", 7000)]
    capsys.readouterr()
    g2, t2 = tmp_path / "again.svg", tmp_path / "again.json"
    assert metah("simulate", MODELS / "figure8.mh", "--gantt", g2, "--trace", t2) == 3
    assert g2.read_bytes() == g.read_bytes() and t2.read_bytes() == t.read_bytes()


@pytest.mark.parametrize(("argv", "code", "needle"), [
    (["simulate", "missing.mh"], 1, "missing.mh: error: cannot read file"),
    (["simulate", str(ROOT / "tests/cases/syntax_error.mh")], 1,
     "syntax_error.mh:4:1: error:"),
    (["simulate", str(MODELS / "figure8.mh"), "--mode", "nope"], 2, "no mode nope"),
    (["simulate", str(MODELS / "figure8.mh"), "--horizon", "3 parsecs"], 2, "[MH311]"),
    (["simulate", str(MODELS / "figure8.mh"), "--horizon", "1.5 ns"], 2, "[MH304]"),
    (["simulate", str(MODELS / "figure8.mh"), "--horizon", "0 ms"], 2, "positive"),
    (["simulate", str(MODELS / "figure8.mh"), "--format", "xml"], 2, "invalid choice"),
])
def test_bad_input(argv: list[str], code: int, needle: str,
                   capsys: pytest.CaptureFixture[str]) -> None:
    assert metah(*argv) == code
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err


def test_unwritable_output_writes_nothing(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("x")
    trace = tmp_path / "t.json"
    assert metah("simulate", MODELS / "figure8.mh", "--trace", trace,
                 "--gantt", blocker / "g.svg") == 1
    assert "cannot write into" in capsys.readouterr().err
    assert not trace.exists()


# --------------------------------------------------------------------------- property

PERIODS_MS = (2, 3, 4, 5, 6, 8, 10, 12)
POLICIES = (Scheduling.RATE_MONOTONIC, Scheduling.DEADLINE_MONOTONIC,
            Scheduling.FIXED_PRIORITY, Scheduling.EDF)


@st.composite
def models(draw: st.DrawFn) -> tuple[System, bool]:
    """A one-processor model of 1-5 processes; returns (system, synchronous implicit)."""
    n = draw(st.integers(1, 5))
    policy = draw(st.sampled_from(POLICIES))
    kind = draw(st.sampled_from(("implicit", "implicit", "constrained", "offsets")))
    cs = draw(st.sampled_from((0, 10 * US, 50 * US)))
    procs = []
    prios = draw(st.permutations(list(range(1, n + 1))))
    for i in range(n):
        period = draw(st.sampled_from(PERIODS_MS)) * MS
        wcet = draw(st.integers(1, max(1, period // (100 * US) // 2))) * 100 * US
        deadline = None
        offset = 0
        if kind == "constrained":
            deadline = draw(st.integers(max(1, wcet // (100 * US)),
                                        period // (100 * US))) * 100 * US
        elif kind == "offsets":
            offset = draw(st.integers(0, period // MS)) * MS
        procs.append(Process(f"p{i}", period_ns=period, deadline_ns=deadline,
                             offset_ns=offset, execution_time=ExecTime(wcet),
                             priority=prios[i] if policy is Scheduling.FIXED_PRIORITY
                             else None))
    system = System(
        processors=(Processor("cpu", policy, cs, 0),),
        processes=tuple(procs),
        applications=(Application("app", tuple(p.name for p in procs),
                                  bindings=(Binding("cpu"),)),),
    )
    return system, kind == "implicit"


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(models())
def test_simulation_agrees_with_analysis(case: tuple[System, bool]) -> None:
    system, sync_implicit = case
    (app,) = system.applications
    report = analyse_system(system, AnalysisConfig(sensitivity=False, advice=False))
    (mrep,) = report.applications[0].modes
    (run,) = simulate_mode(system, app, DEFAULT_MODE, mrep, record=False)
    analysed = {p.name: p.response_time_ns for p in mrep.processors[0].processes}
    for s in run.result.stats:
        r = analysed[s.task]
        if r is not None and s.max_response_ns is not None:
            assert s.max_response_ns <= r, (s, r)
            if sync_implicit and system.processors[0].scheduling is not Scheduling.EDF:
                assert s.max_response_ns == r, (s, r)
    if sync_implicit:
        assert (run.result.misses > 0) == (not mrep.feasible)
    assert run.check.ok, run.check.problems


def test_renderers_on_a_random_like_model() -> None:
    system = System(
        processors=(Processor("cpu", Scheduling.EDF),),
        processes=(Process("a", period_ns=3 * MS, execution_time=ExecTime(2 * MS)),
                   Process("b", period_ns=4 * MS, execution_time=ExecTime(2 * MS))),
        applications=(Application("app", ("a", "b"), bindings=(Binding("cpu"),)),),
    )
    report = analyse_system(system, AnalysisConfig(sensitivity=False))
    (mrep,) = report.applications[0].modes
    runs = simulate_mode(system, system.applications[0], DEFAULT_MODE, mrep)
    assert runs[0].result.misses > 0 and runs[0].check.ok  # U = 7/6 > 1
    assert "deadline miss" in gantt_svg(runs, "overload")
    assert any(e.get("cat") == "miss" for e in chrome_trace(runs)["traceEvents"])


def test_huge_hyperperiod_needs_a_horizon(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    model = tmp_path / "huge.mh"
    model.write_text(
        "processor cpu is\nend cpu;\n"
        "process fast is\nattributes\n  period => 1 us;\n  execution_time => 100 ns;\n"
        "end fast;\n"
        "process slow is\nattributes\n  period => 9.999991 s;\n  execution_time => 1 ms;\n"
        "end slow;\n"
        "application a is\n  processes fast, slow;\n  on cpu;\nend a;\n")
    assert metah("simulate", model) == 2
    assert "give a shorter --horizon" in capsys.readouterr().err


def test_one_entry_for_every_mode_and_the_report_note() -> None:
    """``simulate_system`` is the one entry (``metah simulate`` and ``metah report``): every
    selected mode, its processors cross-checked; a mode too long for ``max_jobs`` is
    skipped with its job count, and the report says so."""
    from metah_py.analysis.simulation import all_modes, mode_jobs, simulate_system
    from metah_py.commands.common import load_checked
    from metah_py.generate.report import render_report

    system = load_checked(str(MODELS / "multimode_robot.mh")).system
    assert system is not None
    selected = all_modes(system)
    assert len(selected) == sum(max(1, len(a.modes)) for a in system.applications) > 1
    sims = simulate_system(system, selected, record=False)
    assert [(m.app, m.mode) for m in sims] == [(a.name, m.name) for a, m in selected]
    assert all(m.runs and m.jobs is None and all(r.check.ok for r in m.runs) for m in sims)
    app, mode = selected[0]
    jobs = max(n for _, n in mode_jobs(system, app, mode, None).values())
    skipped = simulate_system(system, selected[:1], max_jobs=jobs - 1)
    assert skipped[0].runs == () and skipped[0].jobs == jobs
    report = analyse_system(system, AnalysisConfig(sensitivity=False))
    html = render_report(system, "m.mh", report, skipped, None)
    assert f"Not simulated: {jobs} jobs in the hyperperiod" in html


def test_gantt_draws_every_slice_release_deadline_and_miss(tmp_path: Path) -> None:
    """The SVG Gantt of Figure 8: one box per execution slice (B's first job in two late,
    hatched boxes joined by a dotted wait), an up arrow per release, a down arrow per
    deadline inside the window, one miss marker."""
    import re

    g = tmp_path / "f8.svg"
    assert metah("simulate", MODELS / "figure8.mh", "--gantt", g) == 3
    svg = g.read_text()
    boxes = re.findall(r'<rect x="[^"]+" y="[^"]+" width="[^"]+" height="18" '
                       r'fill="([^"]+)"[^>]*><title>([^<]+)</title>', svg)
    assert [t for f, t in boxes if f == "url(#late)"] == ["B #0: 2 ms .. 5 ms",
                                                         "B #0: 7 ms .. 7.25 ms"]
    assert sum(1 for _, t in boxes if t.startswith("A #")) == 7
    assert svg.count('<use href="#up"') == 7 + 5 + 1  # A and B in [0, 35 ms), legend
    assert svg.count('<use href="#miss"') == 1 + 1
    assert "<title>deadline miss B #0</title>" in svg
    assert svg.count('stroke-dasharray="2,2"') >= 2  # B #0 waits; legend
