"""The values that flow between MissionLab nodes, and MissionLab constants.

Frames and units (MissionLab's): positions in metres in the overlay frame, headings in
degrees counter-clockwise from +x, and egocentric vectors in the robot frame (x ahead,
y to the left). Sensor-derived values carry ``stamp``: the time (ns, runtime clock) of
the sensor read they reflect, which lets a run measure the reaction time from a sensor
reading to the command it caused (paper Fig. 11).

Constants are CNL link constants such as ``{0.5}``, ``{true}``, ``{"joystick_x"}``,
``{209.46,277.67}``, ``{Mines}`` or ``{Blue_Robot | Red_Robot}``; :func:`parse_const`
reads them once (at translation time, to report bad ones, and at start-up).
"""

from __future__ import annotations

import math
import re
from typing import NamedTuple

from metah_py.sim.world import SeenObject as Seen  # one detected object, robot frame


class Vec(NamedTuple):
    """A 2-D vector (a motor-schema output, a location, a goal)."""

    x: float
    y: float
    stamp: int | None = None
    sonar: int | None = None
    """Time of the sonar sweep behind the vector's obstacle-avoidance term, if any: the
    reaction-time check (paper Fig. 11) follows it from AVOID_OBSTACLES to the wheels."""

    def norm(self) -> float:
        return math.hypot(self.x, self.y)


ZERO = Vec(0.0, 0.0)


class Pose(NamedTuple):
    """``robot_position``: where the robot is, heading in degrees."""

    x: float
    y: float
    heading: float
    stamp: int | None = None


class Obstacles(NamedTuple):
    """``obs_array``: obstacles in the robot frame as (x, y, radius) from one sonar
    sweep; ``robot_radius`` lets a behaviour measure clearance from the robot's edge."""

    points: tuple[tuple[float, float, float], ...]
    stamp: int | None = None
    robot_radius: float = 0.0


class Objects(NamedTuple):
    """``ObjectList``: detected objects, nearest first."""

    items: tuple[Seen, ...]
    stamp: int | None = None


class Reading(NamedTuple):
    """``Reading``: one object (the closest of a list) or none."""

    obj: Seen | None
    stamp: int | None = None


NO_OBJECTS = Objects(())
NO_READING = Reading(None)


class ConstError(ValueError):
    """A constant that cannot be read."""


Const = float | bool | str | Vec | tuple[str, ...]

_NUM = r"[-+]?(?:\d+\.?\d*|\.\d+)(?:[eE][-+]?\d+)?"
_NUMBER = re.compile(rf"^{_NUM}$")
_PAIR = re.compile(rf"^({_NUM})\s*,\s*({_NUM})$")
_NAME = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\-*]*$")


def parse_const(text: str) -> Const:
    """A CNL constant's value: a number (float), a boolean, a string, a 2-D vector, a
    name (enumeration value such as ``Mines``) or a tuple of names joined by ``|``."""
    t = text.strip()
    if t.startswith("{") and t.endswith("}"):
        t = t[1:-1].strip()
    if len(t) >= 2 and t[0] == t[-1] and t[0] in "\"'":
        return t[1:-1]
    low = t.lower()
    if low in ("true", "false"):
        return low == "true"
    if _NUMBER.match(t):
        return float(t)
    m = _PAIR.match(t)
    if m:
        return Vec(float(m.group(1)), float(m.group(2)))
    if "|" in t:
        names = tuple(p.strip() for p in t.split("|"))
        if all(_NAME.match(n) for n in names):
            return names
    if _NAME.match(t):
        return t
    raise ConstError(f"cannot read the constant {text!r}")


# ----------------------------------------------------------------------- coercions


def as_float(v: object, default: float = 0.0) -> float:
    if isinstance(v, bool):
        return 1.0 if v else 0.0
    if isinstance(v, int | float):
        return float(v)
    if isinstance(v, str):
        try:
            return float(v)
        except ValueError:
            return default
    return default


def as_bool(v: object) -> bool:
    if isinstance(v, str):
        return v.strip().lower() in ("true", "1", "yes", "on")
    if isinstance(v, Vec):
        return v.norm() > 0.0
    if isinstance(v, Objects):
        return bool(v.items)
    if isinstance(v, Reading):
        return v.obj is not None
    return bool(v)


def as_int(v: object, default: int = 0) -> int:
    f = as_float(v, float(default))
    return int(f) if math.isfinite(f) else default


def as_vec(v: object) -> Vec:
    if isinstance(v, Vec):
        return v
    if isinstance(v, Pose):
        return Vec(v.x, v.y, v.stamp)
    if isinstance(v, tuple) and len(v) >= 2 and all(isinstance(c, int | float)
                                                      for c in v[:2]):
        return Vec(float(v[0]), float(v[1]))
    return ZERO


def as_objects(v: object) -> Objects:
    return v if isinstance(v, Objects) else NO_OBJECTS


def as_reading(v: object) -> Reading:
    if isinstance(v, Reading):
        return v
    if isinstance(v, Objects):
        return Reading(v.items[0] if v.items else None, v.stamp)
    return NO_READING


def as_obstacles(v: object) -> Obstacles:
    return v if isinstance(v, Obstacles) else Obstacles(())


def as_pose(v: object) -> Pose | None:
    if isinstance(v, Pose):
        return v
    return None


def as_str(v: object) -> str:
    if isinstance(v, str):
        return v
    if isinstance(v, tuple):
        return " | ".join(str(x) for x in v)
    if isinstance(v, float) and v.is_integer():
        return str(int(v))
    return "" if v is None else str(v)


def newest(*stamps: int | None) -> int | None:
    """The newest of some sensor stamps (None when none is known)."""
    known = [s for s in stamps if s is not None]
    return max(known) if known else None


def rotate(x: float, y: float, deg: float) -> tuple[float, float]:
    """(x, y) rotated by ``deg`` degrees counter-clockwise."""
    a = math.radians(deg)
    c, s = math.cos(a), math.sin(a)
    return (c * x - s * y, s * x + c * y)
