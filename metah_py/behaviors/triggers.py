"""Perceptual triggers (boolean nodes an FSA's rules test) and operator-database reads.

MissionLab's trigger assemblages are built from these: ``Immediate`` and ``FirstTime`` are
CONSTANT(true), ``AtGoal`` is IS_AT_GOAL on the goal's robot-frame location, ``Near`` is
IS_AT_GOAL on the closest object of the wanted classes, ``Detect`` is IS_AN_OBJECT of
those classes, ``Wait`` is WAIT.

Time-based triggers count from the node's activation (MissionLab re-initialises a node
when it becomes active again): WAIT measures the time since its first job of the
current activation, MOVED_DISTANCE the distance from where the robot was then.
"""

from __future__ import annotations

import math

from metah_py.behaviors.node import Args, Run, primitive
from metah_py.behaviors.values import (
    Vec,
    as_bool,
    as_float,
    as_int,
    as_pose,
    as_str,
    as_vec,
)


@primitive("CONSTANT", ("value",), "boolean",
           doc="A constant truth value (Immediate, FirstTime, Never). An object-class "
               "value (Holding / NotHolding: CONSTANT(value = {^ObjectClasses "
               "%Objects})) is MissionLab's class bit mask: true when it names a class.")
def constant(a: Args, run: Run) -> object:
    v = a["value"]
    names = v if isinstance(v, tuple) else (v,) if isinstance(v, str) else ()
    if names and all(_is_class(str(n), run) for n in names):
        return True
    return as_bool(v)


def _is_class(name: str, run: Run) -> bool:
    """Whether ``name`` is an object class (the library's ObjectClasses /
    OneObjectClass values, or a class of the robot TOML's ``[classes]``)."""
    from metah_py.sim.config import DEFAULT_CLASSES, MASK_CLASSES

    if name in DEFAULT_CLASSES or name in MASK_CLASSES:
        return True
    dev = run.robot_or_none()
    return dev is not None and name in dev.object_classes()


@primitive("NOT", ("a",), "boolean", doc="Logical negation.")
def not_(a: Args, run: Run) -> object:
    return not as_bool(a["a"])


@primitive("AND", ("a", "b"), "boolean", doc="Logical conjunction.")
def and_(a: Args, run: Run) -> object:
    return as_bool(a["a"]) and as_bool(a["b"])


@primitive("IS_AT_GOAL", ("have_a_goal", "goal_rel_loc", "success_radius"), "boolean",
           doc="True when there is a goal and it lies within success_radius of the robot "
               "(goal_rel_loc in the robot frame).")
def is_at_goal(a: Args, run: Run) -> object:
    if not as_bool(a["have_a_goal"]):
        return False
    g = as_vec(a["goal_rel_loc"])
    return math.hypot(g.x, g.y) <= as_float(a["success_radius"], 0.5)


@primitive("WAIT", ("delay_time",), "boolean",
           doc="True once delay_time seconds have passed since the node became active.")
def wait(a: Args, run: Run) -> object:
    start = run.state.setdefault("start", run.now_ns)
    return run.now_ns - int(start) >= round(as_float(a["delay_time"]) * 1e9)


@primitive("MOVED_DISTANCE", ("desired_distance", "position"), "boolean",
           doc="True once the robot is desired_distance metres from where it was when the "
               "node became active.")
def moved_distance(a: Args, run: Run) -> object:
    p = as_pose(a["position"])
    if p is None:
        return False
    origin = run.state.setdefault("origin", Vec(p.x, p.y))
    assert isinstance(origin, Vec)
    return math.hypot(p.x - origin.x, p.y - origin.y) >= as_float(a["desired_distance"])


@primitive("EQUAL_INT", ("a", "b"), "boolean",
           doc="True when the two values are equal (numbers, or names such as a key "
               "pressed on the console).")
def equal_int(a: Args, run: Run) -> object:
    x, y = a["a"], a["b"]
    if isinstance(x, str) or isinstance(y, str):
        return as_str(x).strip().lower() == as_str(y).strip().lower()
    return as_int(x) == as_int(y)


@primitive("STRING_TO_INT", ("inputString",), "int", doc="The integer in a string (0 if none).")
def string_to_int(a: Args, run: Run) -> object:
    return as_int(a["inputString"])


def _db(run: Run, key: object, initial: object) -> object:
    dev = run.robot_or_none()
    if dev is None:
        return initial
    return dev.db_get(as_str(key), initial)


@primitive("DATABASE_DOUBLE", ("key", "initial"), "double",
           doc="A number from the operator database (robot TOML [database] and timed "
               "[[database.events]]); initial when unset.")
def database_double(a: Args, run: Run) -> object:
    return as_float(_db(run, a["key"], a["initial"]))


@primitive("DATABASE_INT", ("key", "initial"), "int",
           doc="An integer from the operator database; initial when unset.")
def database_int(a: Args, run: Run) -> object:
    return as_int(_db(run, a["key"], a["initial"]))


@primitive("DATABASE_BOOLEAN", ("key", "initial"), "boolean",
           doc="A truth value from the operator database; initial when unset.")
def database_boolean(a: Args, run: Run) -> object:
    return as_bool(_db(run, a["key"], a["initial"]))


@primitive("DATABASE_VEC", ("key", "new_vector"), "Vector",
           doc="A vector (a location) from the operator database; new_vector when unset. "
               "Database vectors are written \"x, y\".")
def database_vec(a: Args, run: Run) -> object:
    v = _db(run, a["key"], a["new_vector"])
    if isinstance(v, str):
        parts = v.replace("{", "").replace("}", "").split(",")
        if len(parts) == 2:
            return Vec(as_float(parts[0]), as_float(parts[1]))
    return as_vec(v)


@primitive("LAST_KEY_PRESS", (), "int", device=True,
           doc="The last key pressed on the operator console (database key 'last_key').")
def last_key_press(a: Args, run: Run) -> object:
    return run.robot().db_get("last_key", 0)


@primitive("DETECT_SOUND", ("volume_threshold",), "boolean", device=True,
           doc="True when the sound volume heard (database key 'sound_volume') exceeds the "
               "threshold.")
def detect_sound(a: Args, run: Run) -> object:
    return as_float(run.robot().db_get("sound_volume", 0.0)) > as_float(a["volume_threshold"])


@primitive("DETECT_SOUND_MOTIVATED", ("volume_threshold", "curiousity_threshold",
                                      "curiousity_level"), "boolean", device=True,
           doc="DETECT_SOUND when the robot's curiosity level reaches the threshold.")
def detect_sound_motivated(a: Args, run: Run) -> object:
    loud = as_float(run.robot().db_get("sound_volume", 0.0)) > as_float(a["volume_threshold"])
    return loud and as_float(a["curiousity_level"]) >= as_float(a["curiousity_threshold"])


@primitive("NOTIFIED_ONCE", ("notifymessage",), "boolean", device=True,
           doc="True once for every received message equal to notifymessage (messages "
               "come from other robots or the robot TOML's [[messages]]).")
def notified_once(a: Args, run: Run) -> object:
    want = as_str(a["notifymessage"])
    dev = run.robot()
    seen = int(run.state.get("seen", 0))
    inbox = dev.inbox()
    hit = False
    for i in range(seen, len(inbox)):
        if inbox[i] == want:
            hit = True
            seen = i + 1
            break
    else:
        seen = len(inbox)
    run.state["seen"] = seen
    return hit


@primitive("ALERTED_ONCE", ("value",), "boolean",
           doc="True once (per activation) when value becomes true (the 'alerted' database "
               "key that ALERT sets).")
def alerted_once(a: Args, run: Run) -> object:
    if run.state.get("done"):
        return False
    if as_bool(a["value"]):
        run.state["done"] = True
        return True
    return False
