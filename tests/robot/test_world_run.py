"""``metah run MODEL.mh --world FILE.ovl``: the contract (options, JSON keys, outputs).

Runs use the runtime's virtual clock (``--clock virtual --isolation none``): time
advances by the declared execution times, so the outcome is exact and independent of the
machine's load.
"""

from __future__ import annotations

import json
import xml.dom.minidom
from pathlib import Path

import pytest

from metah_py.cli import main, mlab2mh
from tests.robot.conftest import PIONEER
from tests.translate.mlab_paths import require_mlab

TASK2 = "demos/usability_demos-1997/Task2"
VIRTUAL = ["--clock", "virtual", "--isolation", "process"]


def translate(tmp: Path, mission: str) -> Path:
    mlab = require_mlab()
    out = tmp / "model"
    assert mlab2mh(["translate", str(mlab / "cdl" / mission), "--library",
                    str(mlab / "library"), "--profile", str(PIONEER), "-o", str(out)]) == 0
    (model,) = sorted(out.glob("*.mh"))
    return model


@pytest.fixture(scope="module")
def task2(tmp_path_factory: pytest.TempPathFactory) -> Path:
    return translate(tmp_path_factory.mktemp("task2"), f"{TASK2}/example.cdl")


def test_world_run_json_contract_and_outputs(task2: Path, tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    world = require_mlab() / "overlays" / TASK2 / "World_A.ovl"
    traj, plot, trace = tmp_path / "t.json", tmp_path / "p.svg", tmp_path / "tr.json"
    rc = main(["run", str(task2), "--world", str(world), "--duration", "20s", *VIRTUAL,
               "--format", "json", "--trajectory", str(traj), "--plot", str(plot),
               "--trace", str(trace)])
    out = json.loads(capsys.readouterr().out)
    assert rc == 0, out["findings"]
    assert out["schema"] == "metah-run/1" and out["within_analysis"] is True
    assert {p["name"] for p in out["processes"]} >= {"rate_100ms"}  # timing beside robot
    (robot,) = out["robots"]
    for key in ("final_state_reached", "collisions", "states_visited", "distance_m"):
        assert key in robot
    assert robot["final_state_reached"] is False  # 20 s is not enough for Task2
    assert robot["states_visited"][:2] == ["Start", "State1"]
    assert robot["collisions"] == 0 and robot["distance_m"] > 2.0
    rx = robot["reaction"]
    assert rx["events"] > 0 and rx["within_bound"] is True
    assert rx["max_ns"] <= rx["bound_ns"] == 2 * robot["detection_period_ns"]
    t = json.loads(traj.read_text())
    assert t["schema"] == "metah-trajectory/1" and len(t["trajectory"]) > 100
    assert [e["state"] for e in t["events"] if e["kind"] == "state"][:2] == ["Start", "State1"]
    assert t["results"]["states_visited"] == robot["states_visited"]
    doc = xml.dom.minidom.parse(str(plot))
    assert doc.documentElement.tagName == "svg"
    assert len(doc.getElementsByTagName("polyline")) >= 2  # path in two state colours
    tr = json.loads(trace.read_text())
    names = {e["args"]["name"] for e in tr["traceEvents"] if e["name"] == "process_name"}
    assert any(n.startswith("robot pioneer") for n in names)
    states = [e for e in tr["traceEvents"] if e.get("cat") == "state"]
    assert states and states[0]["ts"] == 0  # on the jobs' clock (µs)


def test_world_run_is_deterministic(task2: Path, capsys: pytest.CaptureFixture[str]) -> None:
    world = require_mlab() / "overlays" / TASK2 / "World_A.ovl"
    runs = []
    for _ in range(2):
        assert main(["run", str(task2), "--world", str(world), "--duration", "5s", *VIRTUAL,
                     "--format", "json"]) == 0
        runs.append(json.loads(capsys.readouterr().out)["robots"])
    assert runs[0] == runs[1]


def test_until_final_stops_at_the_final_state(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    model = translate(tmp_path, "demos/usability_demos-1997/Task0/example.cdl")
    world = require_mlab() / "overlays" / "demos/usability_demos-1997/Task0/Empty.ovl"
    capsys.readouterr()
    assert main(["run", str(model), "--world", str(world), *VIRTUAL, "--until", "final",
                 "--format", "json"]) == 0
    out = json.loads(capsys.readouterr().out)
    (robot,) = out["robots"]
    assert robot["final_state_reached"] is True
    assert robot["states_visited"][-1] == robot["final_state"]
    assert robot["time_ns"] < 10_000_000_000  # stopped long before the default 120 s


def test_world_options_need_a_world(task2: Path, capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["run", str(task2), "--duration", "1s", "--until", "final"]) == 2
    assert "--until needs --world" in capsys.readouterr().err
    assert main(["run", str(task2)]) == 2
    assert "--duration is required" in capsys.readouterr().err


def test_bad_robot_toml_is_a_located_error(task2: Path, tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str]) -> None:
    world = require_mlab() / "overlays" / TASK2 / "World_A.ovl"
    bad = tmp_path / "r.toml"
    bad.write_text('schema = "metah-robot/1"\n[base]\nmax_sped = 1.0\n')
    assert main(["run", str(task2), "--world", str(world), *VIRTUAL, "--robot",
                 str(bad)]) == 1
    err = capsys.readouterr().err
    assert f"{bad}:3:1: error:" in err and "[ML521]" in err


def test_model_without_implementations_is_refused(tmp_path: Path,
                                                  capsys: pytest.CaptureFixture[str]) -> None:
    world = require_mlab() / "overlays" / TASK2 / "World_A.ovl"
    model = Path(__file__).resolve().parents[2] / "models" / "goto_xy.mh"
    assert main(["run", str(model), "--world", str(world), *VIRTUAL]) == 1
    err = capsys.readouterr().err
    # every node, located at its declaration, in one pass
    assert err.count("[ML601]") == 8 and f"{model}:29:" in err
    assert "node localize.get_location cannot run" in err


def test_a_missing_primitive_is_a_located_error_naming_it(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    model = translate(tmp_path, "demos/mars2020_demos/tsrb-parking-archives/testCMDLi-single.cdl")
    world = require_mlab() / "overlays" / "demos/mars2020_demos/tsrb-parking-archives/Empty.ovl"
    capsys.readouterr()
    assert main(["run", str(model), "--world", str(world), *VIRTUAL]) == 1
    err = capsys.readouterr().err
    (line,) = [x for x in err.splitlines() if "procedure CMDLi " in x]
    assert line.startswith(f"{model}:") and "error:" in line and line.endswith("[ML601]")


def test_world_run_defaults_to_one_interpreter(task2: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    """Device calls are direct (as calibrated), not round trips to a host process."""
    world = require_mlab() / "overlays" / TASK2 / "World_A.ovl"
    assert main(["run", str(task2), "--world", str(world), "--duration", "2s",
                 "--clock", "virtual", "--format", "json"]) == 0
    doc = json.loads(capsys.readouterr().out)
    # one interpreter on the virtual clock, fully preemptive (the semantics whose mode
    # changes the analysis proves)
    assert doc["isolation"] == "process" and doc["clock"] == "virtual"
