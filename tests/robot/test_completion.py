"""When a mission is complete: a final state, or, for a cyclic FSA, its whole reachable
cycle traversed (``docs/robot.md``, "When a mission is complete")."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from metah_py.cli import main, mlab2mh
from metah_py.diagnostics import Diagnostics
from metah_py.sim import build_simulator
from metah_py.sim.config import RobotConfig
from metah_py.sim.device import RobotDevice, mission_cycle
from metah_py.sim.overlay import parse_overlay
from tests.robot.conftest import PIONEER
from tests.robot.test_world_run import VIRTUAL
from tests.translate.mlab_paths import require_mlab


def fsa(states: list[tuple[str, list[int]]], start: int = 0, top: bool = True
        ) -> dict[str, dict[str, Any]]:
    return {"f": {"fsa": {"start": start, "drives_modes": top, "states": [
        {"name": lab, "label": lab.rstrip("'"),
         "rules": [[f"t{k}", to] for k, to in enumerate(rules)]} for lab, rules in states]}}}


def test_mission_cycle_is_the_reachable_part_when_no_final_state_is_reachable() -> None:
    # Start -> A <-> B, plus C -> Done unreachable: cyclic, cycle {Start, A, B}
    cfg = fsa([("Start", [1]), ("A", [2]), ("B", [1, 1]), ("C", [4]), ("Done", [])])
    assert mission_cycle(cfg) == {"Start": "Start", "A": "A", "B": "B"}
    # labels may repeat (sound_demo_motivated): states are told apart by name
    two = fsa([("Start", [1]), ("S5", [2]), ("S5'", [1])])
    assert mission_cycle(two) == {"Start": "Start", "S5": "S5", "S5'": "S5"}
    # the final state reachable (through B): not cyclic
    assert mission_cycle(fsa([("Start", [1]), ("A", [2]), ("B", [1, 3]), ("D", [])])) is None
    assert mission_cycle(fsa([("Start", [0])], top=False)) is None  # no mode-driving FSA
    assert mission_cycle({}) is None


def device(cycle: dict[str, str] | None) -> tuple[RobotDevice, list[int]]:
    d = Diagnostics()
    sim = build_simulator(parse_overlay("", "w.ovl", d), RobotConfig(), d)
    assert sim is not None
    clock = [0]
    return RobotDevice(sim, lambda: clock[0], cycle=cycle), clock


def test_cycle_completed_after_every_state_and_one_more_transition() -> None:
    dev, clock = device({"Start": "Start", "A": "A", "B": "B"})
    for t, label in enumerate(["Start", "A", "A", "B"]):
        clock[0] = t
        dev.state_changed("f", label, False, True)
        assert dev.cycle_completed is None and not dev.complete()
    clock[0] = 7
    dev.state_changed("sub", "X", False, False)  # another FSA's transition: not counted
    assert dev.cycle_completed is None
    dev.state_changed("f", "A", False, True)  # B -> A closes the loop
    assert dev.cycle_completed == (7, "A") and dev.complete() and not dev.finished()
    r = dev.results()
    assert r["cyclic"] and r["cycle_completed"] and r["completed"]
    assert r["cycle_states"] == ["A", "B", "Start"] and r["final_state_reached"] is False


def test_a_reachable_state_never_entered_keeps_the_cycle_incomplete() -> None:
    dev, _ = device({"Start": "Start", "A": "A", "B": "S", "C": "S"})
    for name in ["Start", "A", "B", "A", "B", "A"]:  # C, labelled like B, never entered
        dev.state_changed("f", "S" if name in "BC" else name, False, True, state=name)
    assert dev.cycle_completed is None and not dev.results()["completed"]
    assert dev.cycle_missing() == ["S"] and dev.cycle_states() == ["A", "S", "S", "Start"]
    plain, _ = device(None)  # a mission with a final state never "completes a cycle"
    for label in ["Start", "A", "Start", "A"]:
        plain.state_changed("f", label, False, True)
    assert plain.cycle_completed is None and plain.results()["cyclic"] is False


GROUSAL = "demos/grousal_demos/missionlab/missionlab.cdl"
WORLD_A = "demos/usability_demos-1997/Task0/World_A.ovl"


def test_until_complete_stops_a_cyclic_mission_when_its_cycle_is_done(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    assert mlab2mh(["translate", str(mlab / "cdl" / GROUSAL), "--library",
                    str(mlab / "library"), "--profile", str(PIONEER), "-o",
                    str(tmp_path)]) == 0
    model = tmp_path / "missionlabRobot1.mh"  # robot 1 of 3: Start > State1 ... > State1
    world = mlab / "overlays" / WORLD_A
    capsys.readouterr()
    assert main(["run", str(model), "--world", str(world), *VIRTUAL, "--until", "complete",
                 "--duration", "300s", "--format", "json"]) == 0
    (robot,) = json.loads(capsys.readouterr().out)["robots"]
    assert robot["final_state_reached"] is False and robot["cyclic"] is True
    assert robot["cycle_completed"] is True and robot["completed"] is True
    assert set(robot["states_visited"]) == set(robot["cycle_states"])
    assert robot["states_visited"][-1] in robot["states_visited"][:-1]
    assert 0 <= robot["time_ns"] - robot["cycle_completed_ns"] < 1_000_000_000  # stopped
    assert robot["time_ns"] < 200_000_000_000 and robot["collisions"] == 0
