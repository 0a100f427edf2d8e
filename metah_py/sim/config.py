"""Robot and world parameters of the simulator: a small TOML file (``metah-robot/1``).

Every table and key is optional; the defaults are a Pioneer-like differential-drive base
with a ring of 16 sonars, starting at the overlay's ``StartPlace`` (else the origin).
``docs/robot.md`` documents every key. Example::

    schema = "metah-robot/1"
    name = "pioneer"
    seed = 1                        # noise and NOISE behaviours are seeded from it
    step = "5 ms"                   # physics step of the world

    [base]
    kind = "differential"           # or "holonomic"
    radius = 0.25                   # m, the robot is a disc
    max_speed = 0.75                # m/s (the mission's max_vel limits further)
    max_accel = 0.5                 # m/s^2
    max_turn_rate = 120             # deg/s
    max_turn_accel = 360            # deg/s^2
    turn_gain = 3.0                 # 1/s: turn rate per radian of heading error

    [start]                         # place = a named place of the overlay, or x/y
    place = "StartPlace"
    heading = 0                     # deg, 0 = +x

    [sonar]
    count = 16                      # evenly spaced, sensor 0 facing forward
    range = 5.0                     # m
    cone = 30                       # deg, full beam width
    rays = 5                        # rays cast across each beam
    noise = 0.01                    # m, standard deviation of a return

    [position]
    noise = 0.0                     # m (x and y), standard deviation
    heading_noise = 0.0             # deg

    [vision]                        # what DETECT_OBJECTS sees
    range = 30.0                    # m
    fov = 360                       # deg, centred on the heading
    noise = 0.0                     # m

    [world]
    solid = ["obstacles", "objects", "walls"]   # "objects": the fixed ones; add "movable",
                                                # "boundaries" or "rooms" (indoor maps)

    [classes]                       # MissionLab object classes -> overlay colours
    Mines = ["orange"]

    [database]                      # operator database read by DATABASE_* nodes
    joystick_x = 0.0
    [[database.events]]             # timed operator input
    at = "30 s"
    key = "proceed"
    value = true

    [[messages]]                    # messages received from the operator / other robots
    at = "10 s"
    text = "Enemy found."
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.lang.times import TimeError, parse_time
from metah_py.translate.profile import _locate, read_toml
from metah_py.translate.profile import _Reader as ProfileReader

SCHEMA = "metah-robot/1"
SOLID_KINDS = ("obstacles", "objects", "movable", "walls", "boundaries", "rooms")

# MissionLab object classes (the names of the ObjectClasses / OneObjectClass types of
# default.gen and the architecture files) -> overlay colours, read from the corpus'
# comments: mines are orange ("-- And some mines"), flags purple ("-- Put out a flag"),
# the home base / start place white or blue ("Identify it as Start_Place object",
# "-- start / home"), enemies red, trees green, rocks black, EOD areas (baskets) green
# containers, possible victims purple, hostages and hiding places light blue, objects in
# rooms brown. The rest is our choice (docs/robot.md); the robot TOML can change any.
DEFAULT_CLASSES: dict[str, tuple[str, ...]] = {
    "Mines": ("orange",), "Mine": ("orange",),
    "Enemy_Robots": ("red",), "Enemy_Robot": ("red",), "Enemies": ("red",),
    "Enemy": ("red",), "Red_Robot": ("red",), "Red_Marker": ("red",),
    "Flags": ("purple",), "Flag": ("purple",), "Red_Flags": ("purple",),
    "Red_Flag": ("purple",),
    "EOD_Areas": ("green",), "EOD_Area": ("green",),
    "Rocks": ("black",), "Rock": ("black",),
    "Trees_and_Shrubs": ("darkseagreen", "green"), "Tree_or_Shrub": ("darkseagreen", "green"),
    "Home_Base": ("white", "blue"), "Start_Place": ("white", "blue"),
    "Unknown_Objects": ("brown",), "Unknown_Object": ("brown",),
    "Hiding_Places": ("lightblue",), "Hiding_Place": ("lightblue",),
    "Cans": ("yellow",), "Can": ("yellow",),
    "Friendly_Robots": ("blue",), "Friendly_Robot": ("blue",),
    "Blue_Robot": ("blue",), "Green_Robot": ("green",), "Yellow_Robot": ("yellow",),
    "Yellow_Marker": ("yellow",), "Green_Marker": ("green",),
    "Possible_Victim": ("purple",), "Possible_Hostage": ("lightblue",),
    "Possible_Biohazard": ("purple",), "Biohazard": ("purple",), "Safe_Material": ("white",),
    "Illegal_Weapons": ("brown",), "Biological_Agent": ("purple",),
    "Chemical_Agent": ("purple",), "Radioactive_Material": ("purple",),
}
# Numeric class masks ({0}, {2}, {3}) index the free-level ObjectClasses list (default.gen).
MASK_CLASSES = ("Mines", "Enemy_Robots", "Flags", "EOD_Areas", "Rocks", "Trees_and_Shrubs",
                "Home_Base", "Unknown_Objects", "Hiding_Places", "Cans")


@dataclass(frozen=True, slots=True)
class BaseSpec:
    kind: str = "differential"
    radius: float = 0.25
    max_speed: float = 0.75
    max_accel: float = 0.5
    max_turn_rate: float = math.radians(120.0)  # rad/s
    max_turn_accel: float = math.radians(360.0)  # rad/s^2
    turn_gain: float = 3.0


@dataclass(frozen=True, slots=True)
class SonarSpec:
    count: int = 16
    range: float = 5.0
    cone: float = math.radians(30.0)
    rays: int = 5
    noise: float = 0.01


@dataclass(frozen=True, slots=True)
class PositionSpec:
    noise: float = 0.0
    heading_noise: float = 0.0  # rad


@dataclass(frozen=True, slots=True)
class VisionSpec:
    range: float = 30.0
    fov: float = 2.0 * math.pi
    noise: float = 0.0


@dataclass(frozen=True, slots=True)
class StartSpec:
    place: str | None = None  # None: StartPlace if the overlay has one, else the origin
    x: float | None = None
    y: float | None = None
    heading: float = 0.0  # rad


@dataclass(frozen=True, slots=True)
class DatabaseEvent:
    at_ns: int
    key: str
    value: object


@dataclass(frozen=True, slots=True)
class Message:
    at_ns: int
    text: str


@dataclass(frozen=True, slots=True)
class RobotConfig:
    name: str = "pioneer"
    seed: int = 0
    step_ns: int = 5_000_000
    base: BaseSpec = field(default_factory=BaseSpec)
    sonar: SonarSpec = field(default_factory=SonarSpec)
    position: PositionSpec = field(default_factory=PositionSpec)
    vision: VisionSpec = field(default_factory=VisionSpec)
    start: StartSpec = field(default_factory=StartSpec)
    solid: tuple[str, ...] = ("obstacles", "objects", "walls")
    classes: dict[str, tuple[str, ...]] = field(default_factory=lambda: dict(DEFAULT_CLASSES))
    database: dict[str, object] = field(default_factory=dict)
    database_events: tuple[DatabaseEvent, ...] = ()
    messages: tuple[Message, ...] = ()
    path: str = "<default robot>"

    def colours_of(self, cls: str) -> tuple[str, ...] | None:
        return self.classes.get(cls)


# --------------------------------------------------------------------------- reading


class _Reader(ProfileReader):
    unknown_code = codes.ROBOT_UNKNOWN_KEY
    bad_code = codes.ROBOT_BAD_VALUE

    def bad(self, key: tuple[str, ...], message: str) -> None:
        self.diags.error(self.span(key), self.bad_code, f"'{'.'.join(key)}': {message}")

    def tab(self, doc: dict[str, Any], key: tuple[str, ...]) -> dict[str, Any]:
        return self.table(doc, key) or {}

    def number(self, tab: dict[str, Any], key: tuple[str, ...], default: float,
               lo: float | None = 0.0, strict: bool = False) -> float:
        if key[-1] not in tab:
            return default
        v = tab[key[-1]]
        if isinstance(v, bool) or not isinstance(v, int | float) or not math.isfinite(v):
            self.bad(key, f"must be a number, not {v!r}")
            return default
        if lo is not None and (v < lo or (strict and v == lo)):
            self.bad(key, f"must be {'>' if strict else '>='} {lo:g}, not {v!r}")
            return default
        return float(v)

    def integer(self, tab: dict[str, Any], key: tuple[str, ...], default: int,
                lo: int) -> int:
        if key[-1] not in tab:
            return default
        v = tab[key[-1]]
        if isinstance(v, bool) or not isinstance(v, int) or v < lo:
            self.bad(key, f"must be an integer >= {lo}, not {v!r}")
            return default
        return v

    def duration(self, tab: dict[str, Any], key: tuple[str, ...], default: int,
             positive: bool = False) -> int:
        if key[-1] not in tab:
            return default
        v = tab[key[-1]]
        if not isinstance(v, str):
            self.bad(key, f"must be a time string with a unit such as \"5 ms\", not {v!r}")
            return default
        try:
            t = parse_time(v)
        except TimeError as exc:
            self.bad(key, str(exc))
            return default
        if positive and t <= 0:
            self.bad(key, "must be positive")
            return default
        return t

    def string(self, tab: dict[str, Any], key: tuple[str, ...], default: str | None,
               choices: tuple[str, ...] | None = None) -> str | None:
        if key[-1] not in tab:
            return default
        v = tab[key[-1]]
        if not isinstance(v, str) or (choices is not None and v not in choices):
            what = f"one of {', '.join(choices)}" if choices else "a string"
            self.bad(key, f"must be {what}, not {v!r}")
            return default
        return v


def parse_robot(text: str, path: str, diags: Diagnostics) -> RobotConfig | None:
    """Parse a robot TOML; ``None`` with located diagnostics on any error."""
    doc = read_toml(text, path, diags, codes.ROBOT_SYNTAX, "robot file")
    if doc is None:
        return None
    before = len(diags.errors)
    r = _Reader(path, _locate(text, path), diags)
    r.keys(doc, (), {"schema", "name", "seed", "step", "base", "start", "sonar", "position",
                     "vision", "world", "classes", "database", "messages"})
    schema = doc.get("schema", SCHEMA)
    if schema != SCHEMA:
        r.bad(("schema",), f"must be \"{SCHEMA}\"")
    d = RobotConfig()
    name = r.string(doc, ("name",), d.name) or d.name
    seed = r.integer(doc, ("seed",), d.seed, 0)
    step = r.duration(doc, ("step",), d.step_ns, positive=True)

    bt = r.tab(doc, ("base",))
    r.keys(bt, ("base",), {"kind", "radius", "max_speed", "max_accel", "max_turn_rate",
                           "max_turn_accel", "turn_gain"})
    db = BaseSpec()
    base = BaseSpec(
        kind=r.string(bt, ("base", "kind"), db.kind, ("differential", "holonomic")) or db.kind,
        radius=r.number(bt, ("base", "radius"), db.radius, 0.0, strict=True),
        max_speed=r.number(bt, ("base", "max_speed"), db.max_speed, 0.0, strict=True),
        max_accel=r.number(bt, ("base", "max_accel"), db.max_accel, 0.0, strict=True),
        max_turn_rate=math.radians(r.number(bt, ("base", "max_turn_rate"),
                                            math.degrees(db.max_turn_rate), 0.0, True)),
        max_turn_accel=math.radians(r.number(bt, ("base", "max_turn_accel"),
                                             math.degrees(db.max_turn_accel), 0.0, True)),
        turn_gain=r.number(bt, ("base", "turn_gain"), db.turn_gain, 0.0, strict=True),
    )
    st = r.tab(doc, ("start",))
    r.keys(st, ("start",), {"place", "x", "y", "heading"})
    start = StartSpec(
        place=r.string(st, ("start", "place"), None),
        x=r.number(st, ("start", "x"), 0.0, None) if "x" in st else None,
        y=r.number(st, ("start", "y"), 0.0, None) if "y" in st else None,
        heading=math.radians(r.number(st, ("start", "heading"), 0.0, None)),
    )
    if (start.x is None) != (start.y is None):
        r.bad(("start",), "give both x and y")
    if start.place is not None and start.x is not None:
        r.bad(("start",), "give either place or x/y, not both")
    so = r.tab(doc, ("sonar",))
    r.keys(so, ("sonar",), {"count", "range", "cone", "rays", "noise"})
    ds = SonarSpec()
    sonar = SonarSpec(
        count=r.integer(so, ("sonar", "count"), ds.count, 0),
        range=r.number(so, ("sonar", "range"), ds.range, 0.0, strict=True),
        cone=math.radians(r.number(so, ("sonar", "cone"), math.degrees(ds.cone), 0.0)),
        rays=r.integer(so, ("sonar", "rays"), ds.rays, 1),
        noise=r.number(so, ("sonar", "noise"), ds.noise),
    )
    po = r.tab(doc, ("position",))
    r.keys(po, ("position",), {"noise", "heading_noise"})
    position = PositionSpec(
        noise=r.number(po, ("position", "noise"), 0.0),
        heading_noise=math.radians(r.number(po, ("position", "heading_noise"), 0.0)),
    )
    vi = r.tab(doc, ("vision",))
    r.keys(vi, ("vision",), {"range", "fov", "noise"})
    dv = VisionSpec()
    vision = VisionSpec(
        range=r.number(vi, ("vision", "range"), dv.range, 0.0, strict=True),
        fov=math.radians(min(360.0, r.number(vi, ("vision", "fov"), 360.0, 0.0, True))),
        noise=r.number(vi, ("vision", "noise"), 0.0),
    )
    wo = r.tab(doc, ("world",))
    r.keys(wo, ("world",), {"solid"})
    solid = d.solid
    if "solid" in wo:
        v = wo["solid"]
        if not isinstance(v, list) or any(k not in SOLID_KINDS for k in v):
            r.bad(("world", "solid"), f"must be a list of {', '.join(SOLID_KINDS)}")
        else:
            solid = tuple(dict.fromkeys(v))
    classes = dict(DEFAULT_CLASSES)
    ct = r.tab(doc, ("classes",))
    for k, v in ct.items():
        if isinstance(v, str):
            v = [v]
        if not isinstance(v, list) or not all(isinstance(c, str) for c in v):
            r.bad(("classes", k), "must be a colour or a list of colours")
            continue
        classes[k] = tuple(c.lower() for c in v)
    database: dict[str, object] = {}
    events: list[DatabaseEvent] = []
    dt = r.tab(doc, ("database",))
    for k, v in dt.items():
        if k == "events":
            if not isinstance(v, list):
                r.bad(("database", "events"), "must be an array of tables [[database.events]]")
                continue
            for i, ev in enumerate(v):
                evkey = ("database", "events")
                if not isinstance(ev, dict):
                    r.bad(evkey, f"event {i + 1} must be a table")
                    continue
                r.keys(ev, evkey, {"at", "key", "value"})
                if "key" not in ev or "value" not in ev or "at" not in ev:
                    r.bad(evkey, f"event {i + 1} needs at, key and value")
                    continue
                key = ev["key"]
                if not isinstance(key, str):
                    r.bad(evkey, f"event {i + 1}: key must be a string")
                    continue
                if not _db_value_ok(ev["value"]):
                    r.bad(evkey, f"event {i + 1}: value must be a number, boolean or string")
                    continue
                events.append(DatabaseEvent(r.duration(ev, (*evkey, "at"), 0), key, ev["value"]))
            continue
        if not _db_value_ok(v):
            r.bad(("database", k), "must be a number, boolean or string")
            continue
        database[k] = v
    messages: list[Message] = []
    mt = doc.get("messages", [])
    if not isinstance(mt, list) or not all(isinstance(m, dict) for m in mt):
        r.bad(("messages",), "must be an array of tables [[messages]] with at and text")
        mt = []
    for i, m in enumerate(mt):
        r.keys(m, ("messages",), {"at", "text"})
        if not isinstance(m.get("text"), str) or "at" not in m:
            r.bad(("messages",), f"message {i + 1} needs at and a text string")
            continue
        messages.append(Message(r.duration(m, ("messages", "at"), 0), m["text"]))
    if len(diags.errors) > before:
        return None
    return RobotConfig(name, seed, step, base, sonar, position, vision, start, solid,
                       classes, database, tuple(sorted(events, key=lambda e: e.at_ns)),
                       tuple(sorted(messages, key=lambda m: m.at_ns)), path)


def _db_value_ok(v: object) -> bool:
    return isinstance(v, bool | int | float | str)


def load_robot(path: Path, diags: Diagnostics) -> RobotConfig | None:
    try:
        text = path.read_bytes().decode("utf-8")
    except OSError as exc:
        diags.error(Span(str(path), 1, 1), codes.ROBOT_SYNTAX,
                    f"cannot read robot file: {exc.strerror or exc}")
        return None
    except UnicodeDecodeError:
        diags.error(Span(str(path), 1, 1), codes.ROBOT_SYNTAX,
                    "robot file is not UTF-8 text")
        return None
    return parse_robot(text, str(path), diags)
