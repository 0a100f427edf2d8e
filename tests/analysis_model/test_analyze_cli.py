"""``metah analyze`` end to end: verdicts in the paper's words, exact numbers, the JSON
contract and exit codes."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main
from tests.conftest import ROOT

MODELS = ROOT / "models"
MS, US = 1_000_000, 1_000


def analyze(capsys: pytest.CaptureFixture[str], *args: str) -> tuple[int, str, str]:
    rc = main(["analyze", *args])
    out, err = capsys.readouterr()
    return rc, out, err


def test_figure8_verdict_in_words(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "figure8.mh"))
    assert rc == 3
    lines = out.splitlines()
    # the verdict of the whole analysis first, then the paper's words per processor
    assert lines[:3] == ["Verdict: INFEASIBLE: 1 requirement does not hold",
                         "  - processor cpu is infeasible: B can miss its deadline 7 ms "
                         "(worst response 7.25 ms)", ""]
    lines = lines[3:]
    assert lines[:4] == [
        "Processor cpu (rate monotonic)",
        "  Total utilization = 86.4%",
        "  Breakdown utilization = 83.4%",
        "  Processor schedule is infeasible: infeasible under any fixed-priority order "
        "although utilization is 86.4%; feasible under EDF",
    ]
    assert "B misses its deadline 7 ms by 250 us: worst response 7.25 ms" in out
    assert "preempted by A: 2 x 2 ms = 4 ms" in out


def test_figure8_json(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "figure8.mh"), "--format", "json")
    assert rc == 3
    doc = json.loads(out)
    (app,) = doc["applications"]
    (mode,) = app["modes"]
    assert mode["name"] == "default"
    (cpu,) = mode["processors"]
    assert cpu["feasible"] is False
    assert cpu["total_utilization"] == pytest.approx(2 / 5 + 3.25 / 7)
    # Lehoczky-Sha-Ding: B's only useful scheduling point is t = 7 ms:
    # alpha * (3.25 + 2 * 2) <= 7  ->  alpha = 7 / 7.25 = 28 / 29.
    assert cpu["scaling_factor_exact"] == "28/29"
    b = next(p for p in cpu["processes"] if p["name"] == "B")
    assert b["response_time_ns"] == 7_250_000 and b["slack_ns"] == -250_000
    assert b["schedulable"] is False and b["priority"] == 2
    advice = cpu["explanation"]["advice"]
    assert advice["fixed_priority_order_exists"] is False
    assert advice["edf_feasible"] is True
    cuts = {c["process"]: c["max_execution_time_ns"] for c in advice["execution_time_cuts"]}
    assert cuts == {"A": 1_875_000, "B": 3_000_000}


def test_goto_exact_numbers_and_contract(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "goto_xy.mh"), "--format", "json")
    assert rc == 0
    cpu = json.loads(out)["applications"][0]["modes"][0]["processors"][0]
    expected_keys = {"name", "policy", "total_utilization", "breakdown_utilization",
                     "scaling_factor", "feasible", "processes", "connections", "flows",
                     "explanation"}
    assert expected_keys <= set(cpu)
    proc_keys = {"name", "period_ns", "deadline_ns", "execution_time_ns",
                 "effective_execution_time_ns", "priority", "response_time_ns", "slack_ns",
                 "schedulable", "max_execution_time_ns"}
    procs = {p["name"]: p for p in cpu["processes"]}
    for p in procs.values():
        assert proc_keys <= set(p)
        for k, v in p.items():
            if k.endswith("_ns"):
                assert v is None or isinstance(v, int), (k, v)
    # effective = declared + 2 x 50 us context switch + 800 us dispatch
    assert procs["steer"]["effective_execution_time_ns"] == 37 * MS + 900 * US
    assert procs["localize"]["effective_execution_time_ns"] == 15 * MS + 900 * US
    # hand-computed RTA: R_steer = 37.9; R_localize = 15.9 + 37.9; R_goal = 1.9 + both
    assert procs["steer"]["response_time_ns"] == 37_900_000
    assert procs["localize"]["response_time_ns"] == 53_800_000
    assert procs["goal_input"]["response_time_ns"] == 55_700_000
    assert [procs[n]["priority"] for n in ("steer", "localize", "goal_input")] == [1, 2, 3]
    conns = {(c["source"], c["destination"]): c for c in cpu["connections"]}
    goal = conns[("goal_input.goal", "steer.goal")]
    assert goal["sampling"] == "over-sampling" and goal["slots"] == 2
    assert (goal["min_age_ns"], goal["max_age_ns"]) == (500 * MS, 900 * MS)


def test_paper_header_form(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "goto_xy.mh"))
    assert rc == 0
    lines = out.splitlines()
    assert lines[:2] == ["Verdict: feasible: every requirement holds", ""]
    lines = lines[2:]
    assert lines[0] == "Processor robot_cpu (rate monotonic)"
    assert lines[1].startswith("  Total utilization = ") and lines[1].endswith("%")
    assert lines[2].startswith("  Breakdown utilization = ")
    assert lines[3] == "  Processor schedule is feasible"


def test_exploring_robot_pair(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "explore_near_moveto.mh"))
    assert rc == 3 and "home misses its deadline" in out
    rc, out, _ = analyze(capsys, str(MODELS / "explore_detect_goto.mh"))
    assert rc == 0 and "Processor schedule is feasible" in out


def test_exit_codes(capsys: pytest.CaptureFixture[str], tmp_path: Path) -> None:
    assert analyze(capsys, str(ROOT / "tests" / "cases" / "times.mh"))[0] == 1
    assert analyze(capsys, str(tmp_path / "missing.mh"))[0] == 1
    assert analyze(capsys)[0] == 2
    rc, _, err = analyze(capsys, str(MODELS / "goto_xy.mh"), "--mode", "nope")
    assert rc == 2 and "[MH503]" in err


def test_every_mode_analysed_on_its_own(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "multimode_robot.mh"), "--format", "json")
    assert rc == 0
    (app,) = json.loads(out)["applications"]
    modes = {m["name"]: m for m in app["modes"]}
    assert list(modes) == ["explore", "track", "return_home"]
    assert [m["initial"] for m in modes.values()] == [True, False, False]

    def proc(mode: str, cpu: str, name: str) -> dict[str, object]:
        (c,) = [c for c in modes[mode]["processors"] if c["name"] == cpu]
        (p,) = [p for p in c["processes"] if p["name"] == name]
        return p

    # pilot's execution time is the sum of the nodes active in the mode
    assert proc("explore", "nav_cpu", "pilot")["execution_time_ns"] == 6 * MS
    assert proc("track", "nav_cpu", "pilot")["execution_time_ns"] == 9 * MS
    assert proc("return_home", "nav_cpu", "pilot")["execution_time_ns"] == 7 * MS
    # effective: + 2 x 25 us context switch + 10 us dispatch
    assert proc("track", "nav_cpu", "pilot")["effective_execution_time_ns"] == 9 * MS + 60 * US
    # the tracker is active only in 'track' (no process list there: all processes)
    explore_vision = [c for c in modes["explore"]["processors"] if c["name"] == "vision_cpu"]
    assert [p["name"] for p in explore_vision[0]["processes"]] == ["operator"]
    track_vision = next(c for c in modes["track"]["processors"] if c["name"] == "vision_cpu")
    assert [p["name"] for p in track_vision["processes"]] == ["tracker", "operator"]
    assert track_vision["policy"] == "edf"
    # the target flow exists only where the tracker runs
    flows = {m: [f["name"] for c in modes[m]["processors"] for f in c["flows"]] for m in modes}
    assert "target_following" in flows["track"] and "target_following" not in flows["explore"]


def test_mode_filter(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _ = analyze(capsys, str(MODELS / "multimode_robot.mh"), "--mode", "track",
                         "--format", "json")
    assert rc == 0
    assert [m["name"] for m in json.loads(out)["applications"][0]["modes"]] == ["track"]
