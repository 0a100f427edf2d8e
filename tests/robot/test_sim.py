"""The simulator: motion, collisions, sensors, determinism, and the robot TOML."""

from __future__ import annotations

import math
from dataclasses import replace

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.sim import build_simulator, start_pose
from metah_py.sim.config import BaseSpec, RobotConfig, SonarSpec, parse_robot
from metah_py.sim.overlay import parse_overlay
from metah_py.sim.world import Simulator

S = 1_000_000_000


def world(text: str = "", **cfg: object) -> Simulator:
    d = Diagnostics()
    ov = parse_overlay(text, "w.ovl", d)
    assert not d.has_errors
    c = replace(RobotConfig(), **cfg)  # type: ignore[arg-type]
    sim = build_simulator(ov, c, d)
    assert sim is not None
    return sim


HOLO = BaseSpec(kind="holonomic", radius=0.25, max_speed=0.5, max_accel=0.5)


def test_holonomic_acceleration_and_speed_limits() -> None:
    sim = world(base=HOLO, step_ns=5_000_000)
    sim.command(0, 10.0, 0.0)  # far above max_speed
    sim.advance_to(1 * S)
    n, dt, a = 200, 0.005, 0.5  # v_k = k a dt, each step moves v_k dt
    assert sim.x == pytest.approx(a * dt * dt * n * (n + 1) / 2)
    assert math.hypot(sim.vx, sim.vy) == pytest.approx(0.5)
    sim.advance_to(3 * S)
    assert math.hypot(sim.vx, sim.vy) == pytest.approx(0.5)  # capped
    assert sim.distance == pytest.approx(sim.x)


def test_state_does_not_depend_on_how_often_the_world_is_queried() -> None:
    a, b = world(base=HOLO), world(base=HOLO)
    for sim in (a, b):
        sim.command(0, 0.3, 0.2)
    a.advance_to(2 * S)
    t = 0
    while t < 2 * S:
        t += 7_000_001
        b.advance_to(min(t, 2 * S))
        b.sonar(min(t, 2 * S))
    assert (a.x, a.y, a.theta, a.t_ns) == (b.x, b.y, b.theta, b.t_ns)


def test_collision_stops_at_contact_and_counts_once() -> None:
    sim = world("WALL w 2 -5 2 5\n", base=HOLO)
    sim.command(0, 0.5, 0.0)
    sim.advance_to(10 * S)
    assert sim.collisions == 1
    assert sim.x == pytest.approx(2 - 0.25, abs=1e-3)  # touching, not through
    assert [e.kind for e in sim.events] == ["collision"]
    sim.command(10 * S, 0.5, 0.0)  # keeps pushing: same contact
    sim.advance_to(12 * S)
    assert sim.collisions == 1
    sim.command(12 * S, -0.5, 0.0)  # backs off, comes again: a second collision
    sim.advance_to(16 * S)
    assert sim.x < 1.0 and abs(math.degrees(sim.theta)) > 179  # faces where it goes
    sim.command(16 * S, -0.5, 0.0)  # robot frame: back towards the wall
    sim.advance_to(26 * S)
    assert sim.collisions == 2


def test_movable_objects_are_not_obstacles_but_fixed_ones_are() -> None:
    sim = world("OBJECT 2 0 0.3 Movable orange\nOBJECT 4 0 0.3 Fixed black\n", base=HOLO)
    sim.command(0, 0.5, 0.0)
    sim.advance_to(20 * S)
    assert sim.collisions == 1
    assert sim.x == pytest.approx(4 - 0.3 - 0.25, abs=1e-3)


def test_a_disc_around_the_start_is_a_start_marker_not_an_obstacle() -> None:
    """The 2000 usability worlds draw their StartPlace as a Fixed blue object of the
    place's radius (up to 8 m): inside it every beam read 0 and obstacle avoidance held
    the robot near its centre (sample_coc crawled 3.7 m in 4800 s)."""
    text = ("CONTROL MEASURES:\nPP StartPlace 0 0 4\nOBJECT 0 0 4 Fixed blue\n"
            "OBJECT 7 0 0.5 Fixed black\nOBSTACLE 0 6 0.5\n")
    sim = world(text, base=HOLO, sonar=SonarSpec(count=8, range=5.0, rays=3, noise=0.0))
    assert [sim.objects[i].colour for i in sorted(sim.markers)] == ["blue"]
    assert [e.kind for e in sim.events] == ["start_marker"]
    rets = sim.sonar(0)
    assert [r.ident for r in rets if r.range is not None] == []  # nothing within 5 m
    assert [o.colour for o in sim.vision(0, 10.0)] == ["blue", "black"]  # still an object
    sim.command(0, 0.5, 0.0)
    sim.advance_to(20 * S)  # out of the marker, on to the rock: its only collision
    assert sim.collisions == 1
    assert sim.x == pytest.approx(7 - 0.5 - 0.25, abs=1e-3)
    near = world("OBJECT 0.4 0 0.3 Fixed black\n", base=HOLO)  # overlapping, centre outside
    assert not near.markers and [e.kind for e in near.events] == ["start_overlap"]


def test_differential_base_turns_in_place_towards_a_command_behind() -> None:
    sim = world(base=BaseSpec(kind="differential", max_turn_rate=math.radians(90),
                              max_turn_accel=math.radians(1000), turn_gain=5.0))
    sim.command(0, -0.3, 0.0)  # straight behind
    sim.advance_to(S // 2)
    assert math.hypot(sim.x, sim.y) < 1e-3  # spins first
    sim.advance_to(6 * S)
    assert abs(abs(math.degrees(sim.theta)) - 180) < 1.0
    assert sim.x < -0.5


def test_sonar_ranges_and_cone() -> None:
    sim = world("OBSTACLE 3 0 0.5\n", sonar=SonarSpec(count=4, range=5.0,
                                                      cone=math.radians(30), rays=5,
                                                      noise=0.0))
    rets = sim.sonar(0)
    assert [round(math.degrees(r.angle)) for r in rets] == [0, 90, 180, 270]
    # from the sensor on the rim (0.25) to the surface (2.5)
    assert rets[0].range == pytest.approx(3 - 0.5 - 0.25)
    assert rets[0].ident == 0
    assert all(r.range is None for r in rets[1:])
    off = world("OBSTACLE 3 0.6 0.2\n", sonar=SonarSpec(count=4, rays=5, noise=0.0))
    assert off.sonar(0)[0].range is not None  # 12° off axis: inside a 30° cone
    far = world("OBSTACLE 3 2.5 0.2\n", sonar=SonarSpec(count=4, rays=5, noise=0.0))
    assert far.sonar(0)[0].range is None


def test_sonar_noise_is_seeded_and_keyed_by_time() -> None:
    text = "OBSTACLE 3 0 0.5\n"
    a = world(text, seed=3, sonar=SonarSpec(noise=0.05))
    b = world(text, seed=3, sonar=SonarSpec(noise=0.05))
    c = world(text, seed=4, sonar=SonarSpec(noise=0.05))
    ra, rb, rc = a.sonar(0)[0].range, b.sonar(0)[0].range, c.sonar(0)[0].range
    assert ra == rb and ra != rc
    assert a.sonar(S)[0].range != ra


def test_vision_frame_range_and_field_of_view() -> None:
    sim = world("OBJECT 1 2 0.3 Fixed red\nOBJECT -3 0 0.3 Movable orange\n",
                start=replace(RobotConfig().start, x=1.0, y=0.0, heading=math.pi / 2))
    seen = sim.vision(0, 10.0)
    assert [o.colour for o in seen] == ["red", "orange"]
    red = seen[0]
    assert (red.x, red.y) == pytest.approx((2.0, 0.0))  # straight ahead (facing +y)
    assert [o.colour for o in sim.vision(0, 2.0)] == ["red"]
    narrow = replace(sim.cfg, vision=replace(sim.cfg.vision, fov=math.radians(90)))
    sim2 = Simulator(sim.overlay, narrow, (1.0, 0.0, math.pi / 2))
    assert [o.colour for o in sim2.vision(0, 10.0)] == ["red"]


def test_pickup_and_drop_in_basket() -> None:
    sim = world("OBJECT 0.6 0 0.2 Movable orange\nOBJECT 0 3 0.3 Container green\n")
    mine, basket = sorted(sim.objects)
    assert sim.pickup(0, mine)
    assert [o.ident for o in sim.vision(0, 10)] == [basket]
    assert not sim.drop(0, basket)  # too far from the basket
    sim.x, sim.y = 0.0, 2.3
    assert sim.drop(0, basket)
    assert sim.carried == []


# ----------------------------------------------------------------------- robot TOML


def test_robot_toml_defaults_and_values() -> None:
    d = Diagnostics()
    cfg = parse_robot('schema = "metah-robot/1"\nseed = 7\nstep = "2 ms"\n'
                      '[base]\nkind = "holonomic"\nmax_turn_rate = 90\n'
                      '[sonar]\ncount = 8\ncone = 20\n[start]\nplace = "Goal"\n'
                      '[classes]\nMines = ["Orange", "red"]\n'
                      '[database]\nproceed = false\n'
                      '[[database.events]]\nat = "3 s"\nkey = "proceed"\nvalue = true\n'
                      '[[messages]]\nat = "1 s"\ntext = "go"\n', "r.toml", d)
    assert cfg is not None, [x.render() for x in d]
    assert cfg.seed == 7 and cfg.step_ns == 2_000_000 and cfg.base.kind == "holonomic"
    assert cfg.base.max_turn_rate == pytest.approx(math.pi / 2)
    assert cfg.sonar.count == 8 and cfg.sonar.cone == pytest.approx(math.radians(20))
    assert cfg.classes["Mines"] == ("orange", "red")
    assert cfg.database == {"proceed": False}
    assert cfg.database_events[0].at_ns == 3 * S and cfg.messages[0].text == "go"
    ov = parse_overlay("PP Goal 4 5 0.1\nPP StartPlace 1 1 0.1\n", "w.ovl", d)
    assert start_pose(ov, cfg, d) == (4.0, 5.0, 0.0)
    assert start_pose(ov, RobotConfig(), d) == (1.0, 1.0, 0.0)
    assert start_pose(parse_overlay("", "e.ovl", d), RobotConfig(), d) == (0.0, 0.0, 0.0)


def test_robot_toml_errors_are_located_and_all_reported() -> None:
    d = Diagnostics()
    cfg = parse_robot('seed = -1\n[base]\nkind = "tank"\nradius = 0\nwheels = 4\n'
                      '[sonar]\nrange = "far"\n', "r.toml", d)
    assert cfg is None
    got = sorted((x.span.line, x.code) for x in d)
    assert got == [(1, "ML522"), (3, "ML522"), (4, "ML522"), (5, "ML521"), (7, "ML522")]
    d = Diagnostics()
    assert parse_robot("[base\n", "r.toml", d) is None
    assert d.items[0].code == "ML520" and d.items[0].span.line == 1
    d = Diagnostics()
    cfg = parse_robot('[start]\nplace = "Nowhere"\n', "r.toml", d)
    assert cfg is not None
    assert start_pose(parse_overlay("PP A 1 1 1\n", "w.ovl", d), cfg, d) is None
    assert d.items[0].code == "ML523" and "places: A" in d.items[0].message


CLUTTER = "".join(f"OBSTACLE {(i * 37) % 23 - 11 + 0.3 * (i % 3)} {(i * 53) % 19 - 9} "
                  f"{0.2 + 0.1 * (i % 4)}\n" for i in range(60)) + (
    "WALL w1 -12 -10 12 -10\nWALL w2 12 -10 12 10\n"
    "Object 4 4 0.5 Movable orange\nObject -5 3 0.4 Fixed Black\n")


def _drive_cluttered(cache: bool) -> tuple[object, ...]:
    sim = world(CLUTTER, base=HOLO, sonar=SonarSpec(count=16, range=5.0, rays=3, noise=0.02))
    sim.track_visibility = True
    if not cache:
        sim.index.cache = sim.object_index.cache = None
    sonar, seen = [], []
    t = 0
    for k in range(400):  # 40 s at 10 Hz: sweep, look, command
        t += 100_000_000
        sonar.append(sim.sonar(t))
        seen.append(sim.vision(t, 8.0))
        sim.command(t, 0.5 * math.cos(k / 17), 0.5 * math.sin(k / 23))
    return (sim.trajectory, sonar, seen, sim.collisions, sim.entered, sim.x, sim.y,
            sim.distance)


def test_grid_index_cache_changes_nothing() -> None:
    """The per-block cache of GridIndex.near gives exactly the uncached walk's answers:
    same trajectory, sonar returns, vision, collisions and reach entries, bit for bit."""
    cached, walked = _drive_cluttered(True), _drive_cluttered(False)
    assert cached == walked
    assert cached[3] > 0 and len(cached[4]) > 10  # the run did meet obstacles


def test_grid_index_near_cached_equals_walk() -> None:
    from metah_py.sim.geometry import Circle, GridIndex

    shapes = [Circle((i * 7.3) % 40 - 20, (i * 3.1) % 30 - 15, 0.1 + (i % 5) * 0.4, i)
              for i in range(200)]
    a, b = GridIndex(shapes), GridIndex(shapes, cache=False)
    a.CACHE_SIZE = 8  # also exercise the cache starting over
    for k in range(2000):
        x, y, r = (k * 0.37) % 44 - 22, (k * 0.91) % 34 - 17, 0.5 + (k % 7)
        assert tuple(a.near(x, y, r)) == tuple(b.near(x, y, r))
