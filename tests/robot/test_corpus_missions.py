"""Shared corpus missions driven to their final FSA state in their worlds (a representative
part of ``bench/bench_missions.py``, whose full table is in ``docs/robot.md``): the quick
ones, in virtual time, so the outcome is exact and independent of the machine's load.
A cyclic corpus mission driven to the completion of its cycle: ``test_completion.py``
(grousal's patrol, through ``metah run --until complete``)."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.sim.missions import candidate_worlds, final_states, run_mission
from metah_py.translate import cnl
from metah_py.translate.profile import load_profile
from tests.robot.conftest import PIONEER
from tests.translate.mlab_paths import mlab_dir, require_mlab

S = 1_000_000_000
QUICK = {
    # mission: (world, states visited)
    "demos/usability_demos-2000/sample_eod.cdl": (
        "demos/usability_demos-2000/airport.ovl", None),
    "demos/usability_demos-1997/Task0/example.cdl": (
        "demos/usability_demos-1997/Task0/Empty.ovl", ("Start", "State1", "State3")),
    "demos/usability_demos-1997/Task5/wander.cdl": (
        "demos/usability_demos-1997/Task5/World_A.ovl", ("Start", "State1")),
    "demos/mars2020_demos/benning-archives/testLaser.cdl": (
        "demos/usability_demos-1997/Task0/World_A.ovl", ("Start", "State1")),
}


@pytest.fixture(scope="module")
def tools() -> tuple[object, object]:
    mlab = require_mlab()
    d = Diagnostics()
    prof = load_profile(PIONEER, d)
    assert prof is not None
    return prof, cnl.library_index(mlab / "library", d)


@pytest.mark.parametrize("mission", sorted(QUICK))
def test_mission_reaches_its_final_state(mission: str, tools: tuple[object, object]) -> None:
    mlab = mlab_dir()
    world, states = QUICK[mission]
    prof, index = tools
    (run,) = run_mission(mlab, mission, prof, index, 60 * S, world=mlab / "overlays" / world)
    assert run.end == "final", run
    assert run.misses == 0 and run.collisions == 0
    if states is not None:
        assert run.states == states
    if run.reaction_max_ns is not None and run.reaction_bound_ns is not None:
        assert run.reaction_max_ns <= run.reaction_bound_ns
    again = run_mission(mlab, mission, prof, index, 60 * S, world=mlab / "overlays" / world)
    assert (again[0].states, again[0].time_ns, again[0].distance_m) == (
        run.states, run.time_ns, run.distance_m)


def test_worlds_of_a_mission_and_its_final_states(tools: tuple[object, object]) -> None:
    mlab = require_mlab()
    worlds = candidate_worlds(mlab, "demos/usability_demos-2000/sample_hospital.cdl")
    assert worlds[0].name == "hospital.ovl" and worlds[-1].name == "Empty.ovl"
    assert len(set(worlds)) == len(worlds)
    assert final_states({"n": {"fsa": {"drives_modes": True, "states": [
        {"label": "Start", "rules": [["t", 1]]}, {"label": "Done", "rules": []}]}}}) == ["Done"]
    assert final_states({}) is None


def test_a_mission_with_a_missing_procedure_is_reported_not_run(
        tools: tuple[object, object]) -> None:
    mlab = require_mlab()
    prof, index = tools
    (run,) = run_mission(mlab, "demos/mars2020_demos/mini-demo.cdl", prof, index, S)
    assert run.end == "not run: no CMDLi"
    assert Path(run.world).suffix == ".ovl"
