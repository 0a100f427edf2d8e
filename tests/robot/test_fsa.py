"""The FSA node: ordered rules, first true trigger wins, one-cycle lag, modes."""

from __future__ import annotations

from typing import Any

from metah_py.behaviors.fsa import fsa
from metah_py.behaviors.values import Vec
from tests.robot.helpers import ctx

A, B, C = Vec(1.0, 0.0), Vec(0.0, 1.0), Vec(-1.0, 0.0)


def config(drives: bool = False) -> dict[str, Any]:
    return {"fsa": {"start": 0, "drives_modes": drives, "states": [
        {"name": "Start", "label": "Start", "behaviour": "a", "mode": "M_Start",
         "rules": [["t1", 1], ["t2", 2]]},
        {"name": "S1", "label": "Go", "behaviour": "b", "mode": "M_Go",
         "rules": [["t3", 2]]},
        {"name": "S2", "label": "Done", "behaviour": "c", "mode": "M_Done", "rules": []},
    ]}}


class Robot:
    def __init__(self) -> None:
        self.states: list[tuple[str, str, bool, bool]] = []

    def state_changed(self, fsa: str, label: str, final: bool, top: bool,
                      state: str | None = None) -> None:
        self.states.append((fsa, label, final, top))


def step(st: dict[str, object], job: int, trig: dict[str, bool], mode: str | None = None,
         drives: bool = False, robot: Robot | None = None) -> tuple[object, list[str]]:
    req: list[str] = []
    local: dict[str, object] = {"a": A, "b": B, "c": C, **trig}
    c = ctx("F", config=config(drives), local=local, state=st, job=job, mode=mode,
            requests=req, devices={"robot": robot} if robot else {})
    fsa(c)
    return c.local["F"], req


def test_first_true_trigger_wins_and_takes_effect_one_cycle_later() -> None:
    st: dict[str, object] = {}
    robot = Robot()
    out0, _ = step(st, 0, {"t1": False, "t2": False}, robot=robot)
    out1, _ = step(st, 1, {"t1": True, "t2": True}, robot=robot)  # both true: rule 1 wins
    out2, _ = step(st, 2, {"t3": False}, robot=robot)
    out3, _ = step(st, 3, {"t3": True}, robot=robot)
    out4, _ = step(st, 4, {}, robot=robot)
    assert [out0, out1, out2, out3, out4] == [A, A, B, B, C]
    assert [(lab, fin) for _, lab, fin, _ in robot.states] == [
        ("Start", False), ("Go", False), ("Done", True)]


def test_the_mode_driving_fsa_waits_for_its_mode() -> None:
    st: dict[str, object] = {}
    out, req = step(st, 0, {"t1": True}, mode="M_Start", drives=True)
    assert out == A and req == ["M_Go"]
    # the runtime has not switched yet: the new behaviour if available, rules not tested
    out, req = step(st, 1, {"t3": True}, mode="M_Start", drives=True)
    assert out == B and req == []
    out, req = step(st, 2, {"t3": True}, mode="M_Go", drives=True)
    assert out == B and req == ["M_Done"]


def test_an_fsa_restarts_at_start_when_it_becomes_active_again() -> None:
    st: dict[str, object] = {}
    step(st, 0, {"t1": True}, mode="X")
    out, _ = step(st, 1, {}, mode="X")
    assert out == B
    out, _ = step(st, 5, {}, mode="Y")  # jobs 2..4 ran without it: a new activation
    assert out == A
