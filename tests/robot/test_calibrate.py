"""``metah calibrate`` and the goto(x,y) loop end to end: translate, calibrate, analyse,
run in a world with obstacles.

Measured times differ from run to run (and with the machine's load); the tests assert
what must hold for any measurement: the profile is complete and reads back equal, every
exercised procedure has a budget >= its measured maximum x margin x speed factor, and
the mission driven with the calibrated profile (virtual clock: exact, load-independent)
reaches its goal without collision and without a deadline miss.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from metah_py.cli import main, mlab2mh
from metah_py.diagnostics import Diagnostics
from metah_py.sim.calibrate import budget_ns, gumbel_pwcet, gumbel_pwcet_upper
from metah_py.translate.profile import dump_profile, load_profile, parse_profile
from tests.robot.conftest import PIONEER
from tests.translate.mlab_paths import ROOT, require_mlab

GOTO = ROOT / "models" / "missions" / "goto_xy.cdl"
WORLD = "demos/usability_demos-1997/Task0/World_A.ovl"
GOAL = (15.0, 10.0)
VIRTUAL = ["--clock", "virtual", "--isolation", "process"]


def test_budget_is_max_times_margin_and_speed_rounded_up_to_a_microsecond() -> None:
    assert budget_ns(10_000, 1.5, 1.0) == 15_000
    assert budget_ns(10_001, 1.0, 1.0) == 11_000
    assert budget_ns(10, 1.0, 1.0) == 1_000  # never below 1 us
    assert budget_ns(100_000, 1.5, 8.0) == 1_200_000


def test_gumbel_estimate_is_above_the_block_maxima() -> None:
    samples = [1000 + (i * 7919) % 500 for i in range(2000)]
    est = gumbel_pwcet(samples)
    assert est is not None and est > max(samples)
    assert gumbel_pwcet(samples[:100]) is None  # fewer than 10 blocks
    up = gumbel_pwcet_upper(samples)
    assert up is not None and up >= est * 0.999
    assert gumbel_pwcet_upper(samples) == up  # seeded bootstrap: deterministic


@pytest.fixture(scope="module")
def calibrated(tmp_path_factory: pytest.TempPathFactory) -> tuple[Path, dict[str, object]]:
    """goto_xy.cdl calibrated in Task0's World_A (30 s driven), overhead given."""
    mlab = require_mlab()
    out = tmp_path_factory.mktemp("cal") / "goto.toml"
    import contextlib
    import io

    buf = io.StringIO()
    with contextlib.redirect_stdout(buf):
        rc = main(["calibrate", str(GOTO), "--library", str(mlab / "library"),
                   "--world", str(mlab / "overlays" / WORLD), "--profile", str(PIONEER),
                   "--duration", "30s", "--overhead", "800 us", "--per-node",
                   "--format", "json", "-o", str(out)])
    assert rc == 0
    return out, json.loads(buf.getvalue())


def test_calibrate_writes_a_profile_that_reads_back_equal(
        calibrated: tuple[Path, dict[str, object]]) -> None:
    out, doc = calibrated
    assert doc["schema"] == "metah-calibrate/1"
    import jsonschema

    from metah_py import schemas

    jsonschema.Draft202012Validator(schemas.load("metah-calibrate/1")).validate(doc)
    d = Diagnostics()
    prof = load_profile(out, d)
    assert prof is not None and not d.has_errors
    assert prof.processor.dispatch_overhead_ns == 800_000
    again = parse_profile(dump_profile(prof), "<again>", Diagnostics())
    assert again == prof
    (inp,) = doc["inputs"]  # type: ignore[misc]
    nodes = inp["nodes"]
    assert inp["driven_ns"] == 30_000_000_000
    exercised = [n for n in nodes if n["samples"]]
    assert len(exercised) >= len(nodes) - 2  # Start's Stop runs only for a cycle or two
    for n in exercised:
        assert n["budget_ns"] >= n["max_ns"] * doc["margin"]  # type: ignore[operator]
        assert n["max_ns"] >= n["p99_ns"] >= 0 and n["max_ns"] >= n["mean_ns"]
        if n["procedure"] == "<FSA>":
            assert prof.fsa_exec is not None and prof.fsa_exec.worst >= n["budget_ns"]
        else:
            assert prof.exec_procs[n["procedure"]].worst >= n["budget_ns"]
        assert prof.exec_nodes[n["original"]].worst == n["budget_ns"]
    sonar = [n for n in exercised if n["procedure"] == "DETECT_OBSTACLES"]
    assert sonar and sonar[0]["samples"] >= 250  # 100 ms period, 30 s driven


def test_speed_factor_scales_every_budget(tmp_path: Path,
                                          capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    out = tmp_path / "slow.toml"
    assert main(["calibrate", str(GOTO), "--library", str(mlab / "library"),
                 "--world", str(mlab / "overlays" / WORLD), "--profile", str(PIONEER),
                 "--duration", "5s", "--overhead", "1 ms", "--speed-factor", "10",
                 "--margin", "1", "--format", "json", "-o", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    for n in doc["inputs"][0]["nodes"]:
        if n["samples"]:
            assert n["budget_ns"] == max(1000, math.ceil(n["max_ns"] * 10 / 1000) * 1000)


def test_calibrate_measures_the_runtime_overhead(tmp_path: Path,
                                                 capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    out = tmp_path / "p.toml"
    assert main(["calibrate", str(GOTO), "--library", str(mlab / "library"),
                 "--world", str(mlab / "overlays" / WORLD), "--profile", str(PIONEER),
                 "--duration", "2s", "--probe", "300ms", "--format", "json",
                 "-o", str(out)]) == 0
    doc = json.loads(capsys.readouterr().out)
    ovh = doc["dispatch_overhead_ns"]
    assert ovh > 0 and ovh % 10_000 == 0  # measure_overhead rounds up to 10 us
    prof = load_profile(out, Diagnostics())
    assert prof is not None and prof.processor.dispatch_overhead_ns == ovh


def test_calibrate_input_errors_are_located_and_write_nothing(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "p.toml"
    assert main(["calibrate", str(GOTO), "-o", str(out), "--overhead", "1 ms"]) == 1
    err = capsys.readouterr().err
    assert f"{GOTO}:1:1: error:" in err and "[ML701]" in err and "--profile" in err
    assert not out.exists()
    model = ROOT / "models" / "goto_xy.mh"  # no implementations, no world
    assert main(["calibrate", str(model), "-o", str(out), "--overhead", "1 ms"]) == 1
    assert "[ML701]" in capsys.readouterr().err and not out.exists()


def test_goto_translated_calibrated_analysed_and_run(
        calibrated: tuple[Path, dict[str, object]], tmp_path: Path,
        capsys: pytest.CaptureFixture[str]) -> None:
    """The RT-MLab loop: calibrate -> translate with the profile -> analyse -> run."""
    mlab = require_mlab()
    profile, _ = calibrated
    out = tmp_path / "model"
    assert mlab2mh(["translate", str(GOTO), "--library", str(mlab / "library"),
                    "--profile", str(profile), "-o", str(out)]) == 0
    (model,) = sorted(out.glob("*.mh"))
    capsys.readouterr()
    assert main(["analyze", str(model), "--format", "json"]) == 0  # feasible
    analysis = json.loads(capsys.readouterr().out)
    assert analysis["feasible"] is True
    assert main(["run", str(model), "--world", str(mlab / "overlays" / WORLD), *VIRTUAL,
                 "--until", "final", "--format", "json"]) == 0
    run = json.loads(capsys.readouterr().out)
    (robot,) = run["robots"]
    assert robot["final_state_reached"] and robot["states_visited"] == ["Start", "GoTo",
                                                                       "AtGoal"]
    assert robot["collisions"] == 0
    x, y = robot["pose"]["x"], robot["pose"]["y"]
    assert math.hypot(x - GOAL[0], y - GOAL[1]) <= 0.5 + 0.1  # tolerance + last cycle
    assert run["within_analysis"] is True
    assert sum(p["misses"] for p in run["processes"]) == 0
    for p in run["processes"]:  # measured (virtual: declared) within the analysis
        assert p["response_time_max_ns"] <= p["analysed_response_time_ns"]
    rx = robot["reaction"]
    assert rx["events"] > 0 and rx["within_bound"] is True and rx["unanswered"] == 0
