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


# Product modes (two FSAs W and C, docs/mlab2mh.md "Modes"): each FSA knows its state in
# every mode ("holds") and the mode each of its moves leads to ("switch").
PRODUCT_MODES = {"a0": (0, 0), "a1": (0, 1), "b0": (1, 0), "b1": (1, 1)}


def product_config(fsa_index: int) -> dict[str, Any]:
    holds = {m: s[fsa_index] for m, s in PRODUCT_MODES.items()}
    switch: dict[str, dict[str, str]] = {}
    for m, s in PRODUCT_MODES.items():
        to = 1 - s[fsa_index]
        if to == 1:  # only 0 -> 1 moves
            nxt = tuple(to if i == fsa_index else v for i, v in enumerate(s))
            switch[m] = {"1": next(n for n, v in PRODUCT_MODES.items() if v == nxt)}
    rule = f"go{fsa_index}"
    return {"fsa": {"start": 0, "drives_modes": fsa_index == 0, "holds": holds,
                    "switch": switch, "states": [
                        {"name": "Start", "label": "Start", "behaviour": "a", "mode": None,
                         "rules": [[rule, 1]]},
                        {"name": "S1", "label": "Go", "behaviour": "b", "mode": None,
                         "rules": []}]}}


def pstep(fsa_index: int, st: dict[str, object], job: int, go: bool, mode: str
          ) -> tuple[object, list[str]]:
    req: list[str] = []
    c = ctx(f"F{fsa_index}", config=product_config(fsa_index),
            local={"a": A, "b": B, f"go{fsa_index}": go}, state=st, job=job, mode=mode,
            requests=req)
    fsa(c)
    return c.local[f"F{fsa_index}"], req


def test_product_fsas_request_the_combination_their_move_leads_to() -> None:
    w: dict[str, object] = {}
    c: dict[str, object] = {}
    # both move in the same job of mode a0: each asks from a0
    assert pstep(0, w, 0, True, "a0")[1] == ["b0"]
    assert pstep(1, c, 0, True, "a0")[1] == ["a1"]
    # while the mode does not hold their new state they wait (new behaviour, no rules)
    assert pstep(0, w, 1, True, "a0") == (B, [])
    assert pstep(1, c, 1, True, "a0") == (B, [])
    # the runtime took C's request (a1): W's state is not held, it asks again from a1
    assert pstep(0, w, 2, False, "a1") == (B, ["b1"])
    assert pstep(1, c, 2, False, "a1") == (B, [])
    # once per mode, not every job
    assert pstep(0, w, 3, False, "a1") == (B, [])
    assert pstep(1, c, 3, False, "a1") == (B, [])
    # in b1 both are where they should be: nothing more is asked
    assert pstep(0, w, 4, False, "b1") == (B, [])
    assert pstep(1, c, 4, False, "b1") == (B, [])
