"""Motor schemas and their coordination (Arkin, *Behavior-Based Robotics*, ch. 4; AuRA).

Every motor schema outputs a vector in the robot frame; COOP sums them with weights
(cooperative coordination) and the drive actuator turns the sum into a velocity.

- MOVE_TO (move-to-goal): a unit vector towards the goal (zero without a goal).
- AVOID_OBSTACLES / AVOID_OBJECTS (avoid-static-obstacle): for every obstacle at
  clearance ``d`` (from the robot's edge to the obstacle's edge) a vector away from it of
  magnitude 0 for ``d > sphere``, ``(sphere - d) / (sphere - safety_margin)`` for
  ``safety_margin < d <= sphere`` and :data:`AVOID_INFINITY` inside the safety margin;
  the vectors add.
- NOISE (wander): a random direction of unit length, held for ``persistence`` cycles,
  drawn from a seeded generator (the run's seed and the node's name), so a run is
  reproducible.
- MOVE_TO_FREE_SPACE: the sum of unit vectors in 16 directions weighted by the free
  distance in each (up to ``horizon``), scaled to at most 1: it points to open space.
"""

from __future__ import annotations

import math
import random

from metah_py.behaviors.node import Args, Run, primitive
from metah_py.behaviors.values import (
    ZERO,
    Vec,
    as_bool,
    as_float,
    as_int,
    as_objects,
    as_obstacles,
    as_vec,
    newest,
    rotate,
)

AVOID_INFINITY = 1000.0  # magnitude inside the safety margin (AuRA: "infinite")
FREE_SPACE_DIRECTIONS = 16
FREE_SPACE_CONE = math.radians(22.5)


def _toward(v: Vec) -> Vec:
    n = v.norm()
    if n < 1e-9:
        return Vec(0.0, 0.0, v.stamp, v.sonar)
    return Vec(v.x / n, v.y / n, v.stamp, v.sonar)


@primitive("MOVE_TO", ("have_a_goal", "goal_rel_loc"), "Vector",
           doc="Move-to-goal: a unit vector towards goal_rel_loc (robot frame) when "
               "have_a_goal, else zero.")
def move_to(a: Args, run: Run) -> object:
    g = as_vec(a["goal_rel_loc"])
    if not as_bool(a["have_a_goal"]):
        return Vec(0.0, 0.0, g.stamp)
    return _toward(g)


def repulsion(points: list[tuple[float, float, float]], sphere: float, margin: float,
              robot_radius: float) -> tuple[float, float]:
    """The summed avoid-obstacle vector for obstacles (x, y, radius) in the robot frame."""
    vx = vy = 0.0
    for x, y, r in points:
        dist = math.hypot(x, y)
        if dist < 1e-9:
            continue
        clear = dist - r - robot_radius
        if clear > sphere:
            continue
        mag = AVOID_INFINITY if clear <= margin else (sphere - clear) / (sphere - margin)
        vx -= x / dist * mag
        vy -= y / dist * mag
    return vx, vy


@primitive("AVOID_OBSTACLES", ("sphere", "safety_margin", "readings"), "Vector",
           doc="Avoid-static-obstacle over a sonar sweep: sphere of influence and safety "
               "margin in metres, clearance measured from the robot's edge.")
def avoid_obstacles(a: Args, run: Run) -> object:
    obs = as_obstacles(a["readings"])
    sphere, margin = as_float(a["sphere"], 3.0), as_float(a["safety_margin"], 0.5)
    vx, vy = repulsion(list(obs.points), sphere, min(margin, sphere - 1e-9), obs.robot_radius)
    return Vec(vx, vy, obs.stamp, obs.stamp)


@primitive("AVOID_OBJECTS", ("sphere", "safety_margin", "objlist"), "Vector",
           doc="Avoid-static-obstacle over detected objects (their radii count).")
def avoid_objects(a: Args, run: Run) -> object:
    objs = as_objects(a["objlist"])
    sphere, margin = as_float(a["sphere"], 3.0), as_float(a["safety_margin"], 0.5)
    dev = run.robot_or_none()
    radius = float(dev.robot_radius()) if dev is not None else 0.0
    vx, vy = repulsion([(o.x, o.y, o.radius) for o in objs.items if not o.carried], sphere,
                       min(margin, sphere - 1e-9), radius)
    return Vec(vx, vy, objs.stamp)


@primitive("NOISE", ("persistence", "robot_heading"), "Vector",
           doc="Wander: a unit vector in a random world direction, a new one every "
               "`persistence` cycles (seeded), given in the robot frame.")
def noise(a: Args, run: Run) -> object:
    st = run.state
    rng = st.get("rng")
    if not isinstance(rng, random.Random):
        rng = random.Random(run.seed)
        st["rng"] = rng
        st["left"] = 0
    left = int(st.get("left", 0))
    if left <= 0:
        st["dir"] = rng.uniform(-180.0, 180.0)
        left = max(1, as_int(a["persistence"], 1))
    st["left"] = left - 1
    x, y = rotate(1.0, 0.0, float(st["dir"]) - as_float(a["robot_heading"]))
    return Vec(x, y)


@primitive("MOVE_TO_FREE_SPACE", ("horizon", "readings"), "Vector",
           doc="Towards open space: unit vectors in 16 directions weighted by the free "
               "distance (up to horizon) of each, summed and scaled to at most 1.")
def move_to_free_space(a: Args, run: Run) -> object:
    obs = as_obstacles(a["readings"])
    horizon = max(1e-6, as_float(a["horizon"], 3.0))
    free = [horizon] * FREE_SPACE_DIRECTIONS
    for x, y, r in obs.points:
        d = math.hypot(x, y) - r - obs.robot_radius
        ang = math.atan2(y, x)
        for k in range(FREE_SPACE_DIRECTIONS):
            da = abs((ang - 2 * math.pi * k / FREE_SPACE_DIRECTIONS + math.pi)
                     % (2 * math.pi) - math.pi)
            if da <= FREE_SPACE_CONE + 1e-9:
                free[k] = max(0.0, min(free[k], d))
    vx = vy = 0.0
    for k, f in enumerate(free):
        ang = 2 * math.pi * k / FREE_SPACE_DIRECTIONS
        vx += math.cos(ang) * f / horizon
        vy += math.sin(ang) * f / horizon
    n = math.hypot(vx, vy)
    if n > 1.0:
        vx, vy = vx / n, vy / n
    return Vec(vx, vy, obs.stamp, obs.stamp)


@primitive("COOP", ("members", "weight"), "Vector", lists=("members", "weight"),
           doc="Cooperative coordination: the weighted vector sum of the members (weights "
               "in link order). The stamp is the newest of the members that count.")
def coop(a: Args, run: Run) -> object:
    members, weights = a.all("members"), a.all("weight")
    vx = vy = 0.0
    stamps: list[int | None] = []
    sonars: list[int | None] = []
    for i, m in enumerate(members):
        w = as_float(weights[i], 1.0) if i < len(weights) else 1.0
        if w == 0.0:
            continue
        v = as_vec(m)
        vx += w * v.x
        vy += w * v.y
        stamps.append(v.stamp)
        sonars.append(v.sonar)
    return Vec(vx, vy, newest(*stamps), newest(*sonars))


@primitive("NORMALIZE", ("v", "max_magnitude"), "Vector",
           doc="A vector scaled down to at most max_magnitude (default 1); shorter vectors "
               "pass unchanged.")
def normalize(a: Args, run: Run) -> object:
    v = as_vec(a["v"])
    limit = as_float(a.get("max_magnitude", 1.0), 1.0)
    n = v.norm()
    if n <= limit or n == 0.0:
        return v
    return Vec(v.x * limit / n, v.y * limit / n, v.stamp, v.sonar)


@primitive("SCALE_VECTOR", ("v", "multiplier"), "Vector",
           doc="v multiplied by a scale factor.")
def scale_vector(a: Args, run: Run) -> object:
    v, k = as_vec(a["v"]), as_float(a["multiplier"])
    return Vec(v.x * k, v.y * k, v.stamp, v.sonar)


@primitive("TELOP", ("telop_mode", "robot_heading", "joystick_x", "joystick_y", "joystick2_x",
                     "joystick2_y", "slider_1", "slider_2", "joy_buttons"), "Vector",
           doc="Teleoperation: the operator's joystick as a vector. telop_mode 0: off (zero); "
               "1: joystick in the robot frame; 2: joystick in the world frame (rotated by "
               "-robot_heading). The joystick values come from DATABASE_* nodes (robot "
               "TOML [database]).")
def telop(a: Args, run: Run) -> object:
    mode = as_int(a["telop_mode"])
    jx, jy = as_float(a["joystick_x"]), as_float(a["joystick_y"])
    if mode == 0:
        return ZERO
    if mode == 2:
        x, y = rotate(jx, jy, -as_float(a["robot_heading"]))
        return Vec(x, y)
    return Vec(jx, jy)


@primitive("NOOP", (), "Vector", doc="No operation: the zero vector (MissionLab's Stop).")
def noop(a: Args, run: Run) -> object:
    return ZERO


@primitive("SOUND", ("robot_heading", "sound_direction_x", "sound_direction_y"), "Vector",
           doc="A unit vector towards a sound whose world direction is "
               "(sound_direction_x, sound_direction_y), in the robot frame.")
def sound(a: Args, run: Run) -> object:
    sx, sy = as_float(a["sound_direction_x"]), as_float(a["sound_direction_y"])
    n = math.hypot(sx, sy)
    if n < 1e-9:
        return ZERO
    x, y = rotate(sx / n, sy / n, -as_float(a["robot_heading"]))
    return Vec(x, y)
