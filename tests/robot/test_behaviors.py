"""Every primitive against hand-computed values (Arkin's motor schemas, AuRA)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from typing import Any

import pytest

from metah_py import behaviors
from metah_py.behaviors import actuators as act
from metah_py.behaviors import motor, perception, triggers
from metah_py.behaviors.node import BehaviorError
from metah_py.behaviors.values import (
    Objects,
    Obstacles,
    Pose,
    Reading,
    Seen,
    Vec,
    parse_const,
)
from metah_py.sim.world import SonarReturn
from tests.robot.helpers import call, ctx, link

MS = 1_000_000


@dataclass
class FakeRobot:
    pose: tuple[float, float, float] = (1.0, 2.0, 90.0)
    returns: tuple[SonarReturn, ...] = ()
    seen: tuple[Any, ...] = ()
    radius: float = 0.25
    classes: dict[str, tuple[str, ...]] = field(default_factory=lambda: {"Mines": ("orange",)})
    db: dict[str, object] = field(default_factory=dict)
    drives: list[tuple[float, float, int | None]] = field(default_factory=list)
    picked: list[int] = field(default_factory=list)
    sonar_stamps: list[int | None] = field(default_factory=list)

    def robot_radius(self) -> float:
        return self.radius

    def object_classes(self) -> dict[str, tuple[str, ...]]:
        return self.classes

    def position(self) -> tuple[float, float, float]:
        return self.pose

    def sonar(self) -> tuple[SonarReturn, ...]:
        return self.returns

    def vision(self, max_range: float) -> tuple[Any, ...]:
        return tuple(o for o in self.seen if math.hypot(o.x, o.y) - o.radius <= max_range)

    def drive(self, vx: float, vy: float, stamp: int | None = None,
              sonar: int | None = None) -> None:
        self.drives.append((vx, vy, stamp))
        self.sonar_stamps.append(sonar)

    def db_get(self, key: str, default: object) -> object:
        return self.db.get(key, default)

    def pickup(self, ident: int) -> bool:
        self.picked.append(ident)
        return True


def V(x: float, y: float, stamp: int | None = None) -> Vec:
    return Vec(x, y, stamp)


def near(v: object, x: float, y: float) -> bool:
    assert isinstance(v, Vec)
    return v.x == pytest.approx(x, abs=1e-9) and v.y == pytest.approx(y, abs=1e-9)


# ------------------------------------------------------------------ constants


def test_constants() -> None:
    assert parse_const("{0.5}") == 0.5
    assert parse_const("{true}") is True and parse_const("{FALSE}") is False
    assert parse_const('{"joystick_x"}') == "joystick_x"
    assert parse_const("{209.46,277.67}") == Vec(209.46, 277.67)
    assert parse_const("{Mines}") == "Mines"
    assert parse_const("{Blue_Robot | Red_Robot}") == ("Blue_Robot", "Red_Robot")
    assert parse_const("2.5") == 2.5


# ------------------------------------------------------------------ motor schemas


def test_move_to() -> None:
    out = call(motor.move_to, link("have_a_goal", "{true}"), link("goal_rel_loc", "@g"),
               local={"g": V(3, 4, 7)})
    assert out == Vec(0.6, 0.8, 7)
    out = call(motor.move_to, link("have_a_goal", "{false}"), link("goal_rel_loc", "@g"),
               local={"g": V(3, 4)})
    assert near(out, 0, 0)


def test_avoid_obstacles_sphere_and_margin() -> None:
    obs = Obstacles(((2.25, 0.0, 0.0), (0.0, 0.6, 0.0), (4.0, 0.0, 0.0)), 5, 0.25)
    out = call(motor.avoid_obstacles, link("sphere", "{3.0}"), link("safety_margin", "{0.5}"),
               link("readings", "@d"), local={"d": obs})
    # clearance 2.0 -> (3 - 2) / (3 - 0.5) = 0.4 away; clearance 0.35 < margin -> 1000
    assert near(out, -0.4, -motor.AVOID_INFINITY)
    assert isinstance(out, Vec) and out.stamp == 5


def test_avoid_objects_counts_their_radius() -> None:
    objs = Objects((Seen(2.0, 0.0, 0.5, "black", "fixed", 1),), 3)
    out = call(motor.avoid_objects, link("sphere", "{2.0}"), link("safety_margin", "{0.5}"),
               link("objlist", "@o"), local={"o": objs}, devices={"robot": FakeRobot()})
    # clearance 2 - 0.5 - 0.25 = 1.25 -> (2 - 1.25) / 1.5 = 0.5
    assert near(out, -0.5, 0.0)


def test_noise_persists_and_is_seeded() -> None:
    def run(seed: int, heading: float) -> list[Vec]:
        st: dict[str, object] = {}
        out = []
        for j in range(6):
            c = ctx(config={"inputs": [link("persistence", "{3}"),
                                       link("robot_heading", "@h")], "seed": seed},
                    local={"h": heading}, state=st, job=j)
            motor.noise(c)
            v = c.local["n"]
            assert isinstance(v, Vec)
            out.append(v)
        return out

    a = run(1, 0.0)
    assert a[0] == a[1] == a[2] and a[3] == a[4] == a[5] and a[0] != a[3]
    assert all(v.norm() == pytest.approx(1.0) for v in a)
    assert run(1, 0.0) == a and run(2, 0.0) != a
    turned = run(1, 90.0)[0]  # same world direction, seen from a robot facing +y
    assert (turned.x, turned.y) == pytest.approx((a[0].y, -a[0].x))


def test_move_to_free_space_points_away_from_a_wall_ahead() -> None:
    obs = Obstacles(((1.0, 0.0, 0.0),), 1, 0.25)
    out = call(motor.move_to_free_space, link("horizon", "{2.0}"), link("readings", "@d"),
               local={"d": obs})
    assert isinstance(out, Vec) and out.x < 0 and abs(out.y) < 1e-9


def test_coop_weighted_sum_and_stamp() -> None:
    out = call(motor.coop, link("members", "@a"), link("members", "@b"), link("members", "@c"),
               link("weight", "{0.5}"), link("weight", "{1.5}"), link("weight", "{0.0}"),
               local={"a": V(1, 0, 10), "b": V(0, 2, 20), "c": V(5, 5, 30)})
    assert out == Vec(0.5, 3.0, 20)  # c has weight 0: it counts for nothing


def test_normalize_and_scale() -> None:
    assert near(call(motor.normalize, link("v", "@v"), local={"v": V(3, 4)}), 0.6, 0.8)
    assert near(call(motor.normalize, link("v", "@v"), local={"v": V(0.3, 0.4)}), 0.3, 0.4)
    assert near(call(motor.scale_vector, link("v", "@v"), link("multiplier", "@m"),
                     local={"v": V(1, -2), "m": 0.5}), 0.5, -1.0)


def test_telop_modes() -> None:
    links = [link("telop_mode", "@m"), link("robot_heading", "{90}"),
             link("joystick_x", "{1.0}"), link("joystick_y", "{0.0}")]
    assert near(call(motor.telop, *links, local={"m": 0}), 0, 0)
    assert near(call(motor.telop, *links, local={"m": 1}), 1, 0)
    assert near(call(motor.telop, *links, local={"m": 2}), 0, -1)  # world +x, facing +y


# ------------------------------------------------------------------ perception


def test_location_heading_xy_and_egocentric() -> None:
    robot = FakeRobot(pose=(1.0, 1.0, 90.0))
    pose = call(perception.get_location, devices={"robot": robot}, now_ns=5)
    assert pose == Pose(1.0, 1.0, 90.0, 5)
    assert call(perception.get_heading, link("cur_pos", "@p"), local={"p": pose}) == 90.0
    assert call(perception.get_xy, link("cur_pos", "@p"), local={"p": pose}) == Vec(1, 1, 5)
    ego = call(perception.global_to_egocentric, link("global", "{2, 1}"),
               link("robot_location", "@l"), link("robot_heading", "@h"),
               local={"l": Vec(1.0, 1.0), "h": 90.0})
    assert near(ego, 0.0, -1.0)  # one metre along +x is on the right of a robot facing +y


def test_detect_obstacles_one_point_per_surface() -> None:
    robot = FakeRobot(returns=(SonarReturn(0.0, 2.0, 7), SonarReturn(math.pi / 8, 1.5, 7),
                               SonarReturn(math.pi / 2, 0.75, 9),
                               SonarReturn(math.pi, None, None),
                               SonarReturn(-math.pi / 2, 4.0, 3)))
    out = call(perception.detect_obstacles, link("max_sensor_range", "{3}"),
               devices={"robot": robot}, now_ns=42)
    assert isinstance(out, Obstacles) and out.stamp == 42 and out.robot_radius == 0.25
    pts = [(round(x, 6), round(y, 6)) for x, y, _ in out.points]
    # ident 7: its nearest echo (1.5 m at 22.5°); ident 9; ident 3 is beyond 3 m
    r = 0.25 + 1.5
    assert pts == [(0.0, 1.0), (round(r * math.cos(math.pi / 8), 6),
                                round(r * math.sin(math.pi / 8), 6))]


def _objs() -> Objects:
    return Objects((Seen(3.0, 0.0, 0.5, "orange", "movable", 1),
                    Seen(1.0, 1.0, 0.5, "black", "fixed", 2),
                    Seen(-2.0, 0.0, 0.5, "orange", "movable", 3)), 9)


def test_filter_closest_location_and_triggers() -> None:
    robot = FakeRobot()
    kept = call(perception.filter_objects_by_class, link("remove_these", "{false}"),
                link("classes", "{Mines}"), link("full_list", "@o"), local={"o": _objs()},
                devices={"robot": robot})
    assert isinstance(kept, Objects) and [o.ident for o in kept.items] == [1, 3]
    others = call(perception.filter_objects_by_class, link("remove_these", "{true}"),
                  link("classes", "{Mines}"), link("full_list", "@o"), local={"o": _objs()},
                  devices={"robot": robot})
    assert isinstance(others, Objects) and [o.ident for o in others.items] == [2]
    everything = call(perception.filter_objects_by_class, link("remove_these", "{true}"),
                      link("classes", "{0}"), link("full_list", "@o"), local={"o": _objs()})
    assert isinstance(everything, Objects) and len(everything.items) == 3  # empty mask
    masked = call(perception.filter_objects_by_class, link("remove_these", "{false}"),
                  link("classes", "{16}"), link("full_list", "@o"), local={"o": _objs()})
    assert isinstance(masked, Objects) and [o.ident for o in masked.items] == [2]  # Rocks
    close = call(perception.closest_object, link("object_list", "@k"), local={"k": kept})
    assert isinstance(close, Reading) and close.obj is not None and close.obj.ident == 3
    assert call(perception.object_location, link("object", "@c"),
                local={"c": close}) == Vec(-2.0, 0.0, 9)
    assert call(perception.is_valid_object, link("object", "@c"), local={"c": close}) is True
    assert call(perception.is_an_object, link("object_list", "@k"), local={"k": kept}) is True
    assert call(perception.is_an_object, link("object_list", "@k"),
                local={"k": Objects(())}) is False
    assert call(perception.object_location, link("object", "@c"),
                local={"c": Reading(None)}) == Vec(0.0, 0.0)


def test_is_at_goal() -> None:
    def at(goal: Vec, have: str = "{true}") -> object:
        return call(triggers.is_at_goal, link("have_a_goal", have), link("goal_rel_loc", "@g"),
                    link("success_radius", "{0.5}"), local={"g": goal})

    assert at(V(0.3, 0.4)) is True and at(V(0.3, 0.41)) is False
    assert at(V(0, 0), have="{false}") is False


# ------------------------------------------------------------------ triggers


def test_wait_counts_from_activation_and_restarts() -> None:
    st: dict[str, object] = {}

    def job(j: int, t_ms: int, mode: str) -> object:
        c = ctx(config={"inputs": [link("delay_time", "{0.25}")]}, state=st, job=j,
                now_ns=t_ms * MS, mode=mode)
        triggers.wait(c)
        return c.local["n"]

    assert [job(0, 0, "A"), job(1, 100, "A"), job(2, 200, "A"), job(3, 300, "A")] == [
        False, False, False, True]
    # inactive for jobs 4..6 (another mode), active again at job 7: counts afresh
    assert [job(7, 700, "B"), job(8, 800, "B"), job(9, 900, "B"), job(10, 1000, "B")] == [
        False, False, False, True]


def test_moved_distance_constant_not_and_equal() -> None:
    st: dict[str, object] = {}
    outs = []
    for j, x in enumerate((0.0, 0.5, 1.1)):
        c = ctx(config={"inputs": [link("desired_distance", "{1.0}"),
                                   link("position", "@p")]},
                local={"p": Pose(x, 0.0, 0.0)}, state=st, job=j)
        triggers.moved_distance(c)
        outs.append(c.local["n"])
    assert outs == [False, False, True]
    assert call(triggers.constant, link("value", "{true}")) is True
    assert call(triggers.not_, link("a", "@a"), local={"a": True}) is False
    assert call(triggers.equal_int, link("a", "{Danger}"), link("b", "@k"),
                local={"k": "danger"}) is True


def test_holding_is_a_constant_of_an_object_class() -> None:
    """The library's Holding / NotHolding are CONSTANT(value = {^ObjectClasses
    %Objects}): MissionLab passes the class set as a bit mask, true when it names a
    class (sample_camp's PickUp -> Holding {Mine} never left the PickUp state)."""
    assert call(triggers.constant, link("value", "{Mine}")) is True
    assert call(triggers.constant, link("value", "{Mines|EOD_Areas}")) is True
    assert call(triggers.constant, link("value", "{false}")) is False
    assert call(triggers.constant, link("value", "{0}")) is False
    assert call(triggers.constant, link("value", "{Not_A_Class}")) is False


def test_database_reads() -> None:
    robot = FakeRobot(db={"joystick_x": 0.5, "proceed": "true"})
    dev = {"robot": robot}
    assert call(triggers.database_double, link("key", '{"joystick_x"}'),
                link("initial", "{0.0}"), devices=dev) == 0.5
    assert call(triggers.database_double, link("key", '{"other"}'),
                link("initial", "{2.0}"), devices=dev) == 2.0
    assert call(triggers.database_boolean, link("key", '{"proceed"}'),
                link("initial", '{"FALSE"}'), devices=dev) is True
    assert call(triggers.database_int, link("key", '{"mode"}'), link("initial", "{3}"),
                devices=dev) == 3
    assert call(triggers.database_vec, link("key", '{"CTarget"}'),
                link("new_vector", "{1.0, 2.0}"), devices=dev) == Vec(1.0, 2.0)


# ------------------------------------------------------------------ actuators


def test_drive_speed_limits_and_stamp() -> None:
    robot = FakeRobot()
    links = [link("v", "@v"), link("max_vel", "{0.2}"), link("base_vel", "{1}"),
             link("cautious_vel", "{0.05}"), link("cautious_mode", "@c")]
    call(act.drive_w_spin, *links, local={"v": V(3, 4, 11), "c": False},
         devices={"robot": robot})
    call(act.drive, *links, local={"v": V(0.03, 0.04), "c": False}, devices={"robot": robot})
    call(act.drive, *links, local={"v": V(3, 4), "c": True}, devices={"robot": robot})
    call(act.drive, *links, local={"v": None, "c": False}, devices={"robot": robot})
    got = [(round(x, 9), round(y, 9), s) for x, y, s in robot.drives]
    assert got == [(0.12, 0.16, 11), (0.03, 0.04, None), (0.03, 0.04, None), (0.0, 0.0, None)]


def test_pickup_uses_the_reading() -> None:
    robot = FakeRobot()
    r = Reading(Seen(0.1, 0.0, 0.2, "orange", "movable", 4))
    call(act.pickup_object, link("object", "@r"), local={"r": r}, devices={"robot": robot})
    call(act.pickup_object, link("object", "@r"), local={"r": Reading(None)},
         devices={"robot": robot})
    assert robot.picked == [4]


def test_a_sensor_without_the_robot_device_fails_naming_the_node() -> None:
    with pytest.raises(BehaviorError, match=r"node AN_7 \(GET_LOCATION\) needs the robot"):
        call(perception.get_location, node="AN_7", config={"procedure": "GET_LOCATION"})


def test_missing_primitive_fails_loudly() -> None:
    with pytest.raises(BehaviorError, match="CMDLi has no implementation"):
        behaviors.missing(ctx("AN_1", config={"procedure": "CMDLi"}))
    assert behaviors.implementation("CMDLi") is None
    assert behaviors.implementation("MOVE_TO") == "metah_py.behaviors.motor:move_to"
    assert behaviors.implementation("$AN_5_proc", generated=True) == \
        "metah_py.behaviors.fsa:fsa"


def test_bad_constant_is_reported() -> None:
    with pytest.raises(BehaviorError, match="input sphere"):
        call(motor.avoid_obstacles, link("sphere", "{1 2 3}"))


def test_docs_have_one_entry_per_primitive() -> None:
    from tests.conftest import ROOT

    text = (ROOT / "docs" / "robot.md").read_text(encoding="utf-8")
    for name in behaviors.REGISTRY:
        assert f"- **`{name}`**" in text, f"docs/robot.md has no entry for {name}"
