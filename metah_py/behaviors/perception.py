"""Sensors and perceptual processes: where the robot is, what its sonar and camera see.

Sensors read the simulator's robot device at the job's time; the values they produce
carry the read time as ``stamp``. Perceptual processes are pure functions of their
inputs (MissionLab's CNL library, AuRA's perceptual schemas).
"""

from __future__ import annotations

import math

from metah_py.behaviors.node import Args, Run, primitive
from metah_py.behaviors.values import (
    ZERO,
    Objects,
    Obstacles,
    Pose,
    Reading,
    Vec,
    as_bool,
    as_float,
    as_objects,
    as_pose,
    as_reading,
    as_vec,
    rotate,
)
from metah_py.sim.config import DEFAULT_CLASSES, MASK_CLASSES


@primitive("GET_LOCATION", (), "robot_position", device=True,
           doc="The robot's position and heading from the position sensor (shaft encoders).")
def get_location(a: Args, run: Run) -> object:
    x, y, heading = run.robot().position()
    return Pose(x, y, heading, run.now_ns)


@primitive("GET_HEADING", ("cur_pos",), "double",
           doc="The heading (degrees) of a robot_position.")
def get_heading(a: Args, run: Run) -> object:
    p = as_pose(a["cur_pos"])
    return p.heading if p is not None else 0.0


@primitive("GET_XY", ("cur_pos",), "Vector",
           doc="The (x, y) location of a robot_position (overlay frame).")
def get_xy(a: Args, run: Run) -> object:
    p = as_pose(a["cur_pos"])
    return Vec(p.x, p.y, p.stamp) if p is not None else ZERO


@primitive("GLOBAL_TO_EGOCENTRIC", ("global", "robot_location", "robot_heading"), "Vector",
           doc="A location of the overlay frame as a vector in the robot frame: "
               "rotate(global - robot_location, -robot_heading).")
def global_to_egocentric(a: Args, run: Run) -> object:
    g, loc = as_vec(a["global"]), as_vec(a["robot_location"])
    x, y = rotate(g.x - loc.x, g.y - loc.y, -as_float(a["robot_heading"]))
    return Vec(x, y, loc.stamp)


@primitive("DETECT_OBSTACLES", ("max_sensor_range",), "obs_array", device=True,
           doc="One sonar sweep: the echoes nearer than max_sensor_range, one obstacle "
               "point (radius 0) per echoing surface (its nearest echo), in the robot "
               "frame: the echo's range along the beam axis from the sensor on the rim.")
def detect_obstacles(a: Args, run: Run) -> object:
    dev = run.robot()
    limit = as_float(a["max_sensor_range"], 10.0)
    r = float(dev.robot_radius())
    nearest: dict[object, tuple[float, float]] = {}
    for ret in dev.sonar():
        if ret.range is not None and ret.range <= limit:
            key = ret.ident if ret.ident is not None else ("beam", ret.angle)
            best = nearest.get(key)
            if best is None or ret.range < best[0]:
                nearest[key] = (ret.range, ret.angle)
    points = []
    for rng, ang in sorted(nearest.values()):
        d = r + rng
        points.append((d * math.cos(ang), d * math.sin(ang), 0.0))
    return Obstacles(tuple(points), run.now_ns, r)


@primitive("DETECT_OBJECTS", ("max_sensor_range",), "ObjectList", device=True,
           doc="The objects the vision system sees within max_sensor_range, nearest first, "
               "in the robot frame (colour, kind and identity included).")
def detect_objects(a: Args, run: Run) -> object:
    dev = run.robot()
    limit = as_float(a["max_sensor_range"], 100.0)
    return Objects(tuple(dev.vision(limit)), run.now_ns)


def class_colours(spec: object, table: dict[str, tuple[str, ...]] | None = None
                  ) -> frozenset[str] | None:
    """Colours of an ObjectClasses constant: a name, names joined by ``|``, or a numeric
    bit mask over the free-level class list; ``None`` means every object."""
    classes = table or DEFAULT_CLASSES
    names: tuple[str, ...]
    if isinstance(spec, float | int) and not isinstance(spec, bool):
        mask = int(spec)
        names = tuple(c for i, c in enumerate(MASK_CLASSES) if mask >> i & 1)
    elif isinstance(spec, str):
        if spec in ("AnyObject", "ANY", "All"):
            return None
        names = (spec,)
    elif isinstance(spec, tuple):
        names = tuple(str(s) for s in spec)
    else:
        names = ()
    out: set[str] = set()
    for n in names:
        out.update(classes.get(n, (n.lower(),)))
    return frozenset(out)


@primitive("FILTER_OBJECTS_BY_CLASS", ("remove_these", "classes", "full_list"), "ObjectList",
           doc="Keep the objects of the given classes (remove_these = false) or all the "
               "others (remove_these = true). Classes map to overlay colours through the "
               "robot TOML's [classes] table.")
def filter_objects_by_class(a: Args, run: Run) -> object:
    objs = as_objects(a["full_list"])
    table = None
    dev = run.robot_or_none()
    if dev is not None:
        table = dev.object_classes()
    colours = class_colours(a["classes"], table)
    remove = as_bool(a["remove_these"])
    if colours is None:
        kept = () if remove else objs.items
    else:
        kept = tuple(o for o in objs.items if (o.colour in colours) != remove)
    return Objects(kept, objs.stamp)


@primitive("CLOSEST_OBJECT", ("object_list",), "Reading",
           doc="The nearest object of a list (or none).")
def closest_object(a: Args, run: Run) -> object:
    objs = as_objects(a["object_list"])
    if not objs.items:
        return Reading(None, objs.stamp)
    best = min(objs.items, key=lambda o: (math.hypot(o.x, o.y), o.ident))
    return Reading(best, objs.stamp)


@primitive("OBJECT_LOCATION", ("object",), "Vector",
           doc="The robot-frame location of an object reading (zero when there is none).")
def object_location(a: Args, run: Run) -> object:
    r = as_reading(a["object"])
    if r.obj is None:
        return Vec(0.0, 0.0, r.stamp)
    return Vec(r.obj.x, r.obj.y, r.stamp)


@primitive("IS_VALID_OBJECT", ("object",), "boolean",
           doc="True when the reading holds an object.")
def is_valid_object(a: Args, run: Run) -> object:
    return as_reading(a["object"]).obj is not None


@primitive("IS_AN_OBJECT", ("object_list",), "boolean",
           doc="Perceptual trigger: true when the list holds at least one object.")
def is_an_object(a: Args, run: Run) -> object:
    return bool(as_objects(a["object_list"]).items)


@primitive("IS_AN_OBJECT_MOTIVATED",
           ("object_list", "anger_lower", "anger_upper", "fear_lower", "fear_upper",
            "hunger_lower", "hunger_upper", "curiousity_lower", "curiousity_upper",
            "anger_level", "fear_level", "hunger_level", "curiousity_level"), "boolean",
           doc="IS_AN_OBJECT gated by the robot's motivations: true when the list holds an "
               "object and every level lies in its [lower, upper] band.")
def is_an_object_motivated(a: Args, run: Run) -> object:
    if not as_objects(a["object_list"]).items:
        return False
    for m in ("anger", "fear", "hunger", "curiousity"):
        level = as_float(a[f"{m}_level"])
        if not as_float(a[f"{m}_lower"]) <= level <= as_float(a[f"{m}_upper"], 1.0):
            return False
    return True


@primitive("PROJECTED_GOAL", ("robot_location", "robot_heading", "project_angle", "distance"),
           "Vector",
           doc="A goal `distance` metres away in direction heading + project_angle (degrees) "
               "from where the robot is when the node becomes active (latched for the "
               "activation, so the goal does not move with the robot); overlay frame.")
def projected_goal(a: Args, run: Run) -> object:
    goal = run.state.get("goal")
    if goal is None:
        loc = as_vec(a["robot_location"])
        ang = math.radians(as_float(a["robot_heading"]) + as_float(a["project_angle"]))
        d = as_float(a["distance"])
        goal = Vec(loc.x + d * math.cos(ang), loc.y + d * math.sin(ang))
        if a["robot_location"] is not None:
            run.state["goal"] = goal
    assert isinstance(goal, Vec)
    return goal
