"""The simulated world: an overlay's solid shapes, its objects, and the robot in it.

:class:`Simulator` is deterministic and time-driven from outside: :meth:`advance_to`
integrates the robot on a fixed grid of ``step`` nanoseconds up to a given time, and
every sensor read or command is given the time at which it happens (the runtime's
clock), so a late job is a late command. The state at a time depends only on the
commands and their times (never on how often the world was asked), and noise is drawn
from a generator keyed by (seed, channel, time), so a run with a deterministic clock is
reproducible bit for bit.

Bases (``[base] kind``): ``differential`` (a Pioneer: forward speed and turn rate, with
acceleration limits; turns in place when the commanded direction is more than 90° off)
and ``holonomic`` (velocity vector with an acceleration limit; the heading follows the
direction of motion at the turn-rate limit). A command is a velocity vector in the
robot's frame at the time of the command; it is held (as a direction in the world)
until the next command.

Collisions: the robot is a disc. A step that would make it penetrate a solid shape is
cut short where the robot touches it (bisection), the robot stops, and a collision is
counted when the contact begins (contact ends once the robot is 1 cm clear).

Start markers: a round shape (an ``OBJECT`` or ``OBSTACLE``) whose disc contains the
robot's start position cannot be a solid thing (a robot cannot stand inside a rock): it
is the map's drawing of the start place (the 2000 usability worlds draw ``PP StartPlace
x y r`` as ``OBJECT x y r Fixed blue``, up to 8 m across). It is left out of the solid
shapes (no sonar echo, no collision) and stays an object that vision sees. Without
this, every sonar beam read 0 from inside the disc and obstacle avoidance pinned the
robot near the marker's centre for thousands of seconds.
"""

from __future__ import annotations

import itertools
import math
import random
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

from metah_py.sim.config import RobotConfig
from metah_py.sim.geometry import (
    Circle,
    GridIndex,
    Seg,
    Shape,
    point_segment_distance,
    ray_hit,
    surface_distance,
    wrap_angle,
)
from metah_py.sim.overlay import Overlay

CONTACT_RELEASE = 0.01  # m: contact ends when the robot is this far from every surface
TRAJECTORY_EVERY_NS = 100_000_000  # trajectory sample interval (plus every event)
MAX_HIT_SAMPLES = 20_000  # sonar returns kept for the plot


@dataclass(frozen=True, slots=True)
class SonarReturn:
    """One sonar: its angle in the robot frame (rad), the range (m) of the nearest echo
    in its cone or ``None``, and the ident of the shape that echoed."""

    angle: float
    range: float | None
    ident: int | None


@dataclass(frozen=True, slots=True)
class SeenObject:
    """An object seen by the vision system, in the robot frame at the read time."""

    x: float
    y: float
    radius: float
    colour: str
    kind: str
    ident: int
    carried: bool = False


@dataclass
class WorldObject:
    ident: int  # ident of its circle shape
    x: float
    y: float
    radius: float
    kind: str
    colour: str
    present: bool = True  # False once picked up


@dataclass
class Event:
    t_ns: int
    kind: str  # collision, state, goal, pickup, drop, mark, database, note
    data: dict[str, Any] = field(default_factory=dict)

    def to_json(self) -> dict[str, Any]:
        return {"t_ns": self.t_ns, "kind": self.kind, **self.data}


def _keyed_rng(seed: int, channel: str, t_ns: int) -> random.Random:
    return random.Random(f"{seed}:{channel}:{t_ns}")


class Simulator:
    """One robot in one overlay world."""

    def __init__(self, overlay: Overlay, cfg: RobotConfig, start: tuple[float, float, float]
                 | None = None, track_visibility: bool = False) -> None:
        self.overlay = overlay
        self.cfg = cfg
        shapes: list[Shape] = []
        self.shape_kind: list[str] = []
        self.objects: dict[int, WorldObject] = {}
        solid = set(cfg.solid)

        def add(kind: str, shape: Shape) -> None:
            shapes.append(shape)
            self.shape_kind.append(kind)

        if "obstacles" in solid:
            for o in overlay.obstacles:
                add("obstacle", Circle(o.x, o.y, o.radius, len(shapes)))
        for thing in overlay.objects:
            ident = len(shapes)
            # Fixed objects (trees, rocks, buildings) are obstacles; movable objects and
            # containers are things the robot drives up to, picks up or drops into.
            solid_thing = thing.kind == "fixed" or "movable" in solid
            add("object" if solid_thing else "item", Circle(thing.x, thing.y, thing.radius,
                                                            ident))
            self.objects[ident] = WorldObject(ident, thing.x, thing.y, thing.radius, thing.kind,
                                              thing.colour)
        for kind, lines, closed in (("wall", overlay.walls, False),
                                    ("boundary", overlay.boundaries, False),
                                    ("room", overlay.rooms, True)):
            if kind + "s" not in solid:
                continue
            for pl in lines:
                pts = list(pl.points) + ([pl.points[0]] if closed else [])
                for (ax, ay), (bx, by) in itertools.pairwise(pts):
                    add(kind, Seg(ax, ay, bx, by, len(shapes)))
        self.shapes = shapes
        self.objects_solid = "objects" in solid
        x, y, th = start if start is not None else (0.0, 0.0, 0.0)
        self.markers = frozenset(
            s.ident for s in shapes
            if isinstance(s, Circle) and math.hypot(x - s.x, y - s.y) < s.r)
        self.index = GridIndex(
            [s for s in shapes if self.shape_kind[s.ident] != "item"
             and (self.shape_kind[s.ident] != "object" or self.objects_solid)
             and s.ident not in self.markers])
        self.object_index = GridIndex([s for s in shapes if s.ident in self.objects], cell=4.0)
        b = cfg.base
        self.radius = b.radius
        self.x, self.y, self.theta = x, y, wrap_angle(th)
        self.t_ns = 0
        self.v = 0.0  # forward speed (differential)
        self.w = 0.0  # turn rate
        self.vx = 0.0  # world velocity (holonomic)
        self.vy = 0.0
        self.target_dir = self.theta
        self.target_speed = 0.0
        self.distance = 0.0
        self.collisions = 0
        self.in_contact = False
        self.carried: list[int] = []  # picked-up objects, oldest first
        self.database: dict[str, object] = dict(cfg.database)
        self._db_events = list(cfg.database_events)
        self.events: list[Event] = []
        self.trajectory: list[tuple[int, float, float, float]] = [(0, x, y, self.theta)]
        self._next_sample = TRAJECTORY_EVERY_NS
        self.commands: list[tuple[int, float, float, int | None, int | None]] = []
        self.sonar_reads: list[tuple[int, frozenset[int]]] = []
        self.hits: list[tuple[int, float, float]] = []
        self._hit_stride = 1
        self._hit_count = 0
        self.steps = 0
        self.track_visibility = track_visibility
        self.visible: frozenset[int] = frozenset()
        self.entered: list[tuple[int, int]] = []  # (time, ident) a shape entered sonar range
        cs = cfg.sonar
        self.sonar_angles = tuple(2.0 * math.pi * i / cs.count for i in range(cs.count))
        if cs.rays == 1:
            offsets: tuple[float, ...] = (0.0,)
        else:
            offsets = tuple(-cs.cone / 2 + cs.cone * k / (cs.rays - 1) for k in range(cs.rays))
        self.ray_offsets = offsets
        clear, what = self.index.clearance(self.x, self.y, self.radius + CONTACT_RELEASE)
        if what is not None and clear < self.radius:
            # Starting on something (a start marker) is no collision; the robot may move
            # out of it (a move that does not deepen a penetration is allowed).
            self.in_contact = True
            self.event("start_overlap", what=self.shape_kind[what.ident], ident=what.ident,
                       x=self.x, y=self.y)
        for ident in sorted(self.markers):
            self.event("start_marker", what=self.shape_kind[ident], ident=ident,
                       x=self.x, y=self.y)
        if track_visibility:
            self.visible = self._visible_now()
            self.entered.extend((0, i) for i in sorted(self.visible))

    # ------------------------------------------------------------------ bookkeeping
    def event(self, kind: str, **data: Any) -> None:
        self.events.append(Event(self.t_ns, kind, data))
        self.trajectory.append((self.t_ns, self.x, self.y, self.theta))

    # ------------------------------------------------------------------ time
    def advance_to(self, t_ns: int) -> None:
        """Integrate up to the last grid point at or before ``t_ns`` (never backwards)."""
        step = self.cfg.step_ns
        while self.t_ns + step <= t_ns:
            self._step(step)

    def _step(self, step_ns: int) -> None:
        dt = step_ns / 1e9
        b = self.cfg.base
        if b.kind == "holonomic":
            tvx = self.target_speed * math.cos(self.target_dir)
            tvy = self.target_speed * math.sin(self.target_dir)
            dvx, dvy = tvx - self.vx, tvy - self.vy
            dv = math.hypot(dvx, dvy)
            lim = b.max_accel * dt
            if dv > lim:
                dvx, dvy = dvx * lim / dv, dvy * lim / dv
            self.vx += dvx
            self.vy += dvy
            speed = math.hypot(self.vx, self.vy)
            if speed > b.max_speed:
                self.vx, self.vy = self.vx * b.max_speed / speed, self.vy * b.max_speed / speed
                speed = b.max_speed
            if speed > 1e-6:
                err = wrap_angle(math.atan2(self.vy, self.vx) - self.theta)
                turn = max(-b.max_turn_rate * dt, min(b.max_turn_rate * dt, err))
                self.theta = wrap_angle(self.theta + turn)
            mx, my = self.vx * dt, self.vy * dt
        else:
            err = wrap_angle(self.target_dir - self.theta)
            if self.target_speed <= 0.0:
                v_goal, w_goal = 0.0, 0.0
            else:
                v_goal = self.target_speed * max(0.0, math.cos(err))
                w_goal = max(-b.max_turn_rate, min(b.max_turn_rate, b.turn_gain * err))
            lim_v, lim_w = b.max_accel * dt, b.max_turn_accel * dt
            self.v += max(-lim_v, min(lim_v, v_goal - self.v))
            self.v = min(self.v, b.max_speed)
            self.w += max(-lim_w, min(lim_w, w_goal - self.w))
            self.theta = wrap_angle(self.theta + self.w * dt)
            mx, my = self.v * dt * math.cos(self.theta), self.v * dt * math.sin(self.theta)
        if mx or my:
            self._move(mx, my)
        self.t_ns += step_ns
        self.steps += 1
        while self._db_events and self._db_events[0].at_ns <= self.t_ns:
            ev = self._db_events.pop(0)
            self.database[ev.key] = ev.value
            self.event("database", key=ev.key, value=ev.value)
        if self.t_ns >= self._next_sample:
            self.trajectory.append((self.t_ns, self.x, self.y, self.theta))
            self._next_sample += TRAJECTORY_EVERY_NS
        if self.track_visibility:
            now = self._visible_now()
            new = now - self.visible
            if new:
                # The shape became visible during this step: report the start of the step
                # (conservative: a measured reaction time is never too short).
                self.entered.extend((self.t_ns - step_ns, i) for i in sorted(new))
            self.visible = now

    def _move(self, mx: float, my: float) -> None:
        r = self.radius
        reach = r + math.hypot(mx, my) + CONTACT_RELEASE
        near = self.index.near(self.x, self.y, reach)
        if self.objects_solid:
            near = [s for s in near if s.ident not in self.objects
                    or self.objects[s.ident].present]

        def clearance(px: float, py: float) -> tuple[float, Shape | None]:
            best, what = math.inf, None
            for s in near:
                if isinstance(s, Circle):
                    d = math.hypot(px - s.x, py - s.y) - s.r
                else:
                    d = point_segment_distance(px, py, s)
                if d < best:
                    best, what = d, s
            return best - r, what

        old, _ = clearance(self.x, self.y)
        new, what = clearance(self.x + mx, self.y + my)
        if new >= 0.0 or new >= old:
            self.x += mx
            self.y += my
            self.distance += math.hypot(mx, my)
            if self.in_contact and new > CONTACT_RELEASE:
                self.in_contact = False
            return
        lo, hi = 0.0, 1.0  # move as far as the contact point
        for _ in range(20):
            mid = (lo + hi) / 2
            c, _ = clearance(self.x + mx * mid, self.y + my * mid)
            if c >= 0.0:
                lo = mid
            else:
                hi = mid
        self.x += mx * lo
        self.y += my * lo
        self.distance += math.hypot(mx, my) * lo
        self.v = self.w = self.vx = self.vy = 0.0
        if not self.in_contact:
            self.in_contact = True
            self.collisions += 1
            assert what is not None
            self.event("collision", what=self.shape_kind[what.ident], ident=what.ident,
                       x=self.x, y=self.y)

    # ------------------------------------------------------------------ actuators
    def command(self, t_ns: int, vx: float, vy: float, stamp: int | None = None,
                sonar: int | None = None) -> None:
        """Velocity ``(vx, vy)`` m/s in the robot frame, from time ``t_ns`` on; ``stamp``
        is the newest sensor time the command reflects, ``sonar`` the time of the sonar
        sweep its obstacle avoidance was computed from (for reaction-time checks)."""
        self.advance_to(t_ns)
        speed = min(math.hypot(vx, vy), self.cfg.base.max_speed)
        self.target_speed = speed
        if speed > 0.0:
            self.target_dir = wrap_angle(self.theta + math.atan2(vy, vx))
        self.commands.append((t_ns, vx, vy, stamp, sonar))

    # ------------------------------------------------------------------ sensors
    def _cast(self, ox: float, oy: float, ang: float, max_range: float,
              near: Sequence[Shape]) -> tuple[float | None, int | None]:
        best: float | None = None
        ident = None
        for off in self.ray_offsets:
            a = ang + off
            dx, dy = math.cos(a), math.sin(a)
            for s in near:
                t = ray_hit(ox, oy, dx, dy, s)
                if t is not None and t <= max_range and (best is None or t < best):
                    best, ident = t, s.ident
        return best, ident

    def _sonar_near(self) -> Sequence[Shape]:
        cs = self.cfg.sonar
        near = self.index.near(self.x, self.y, self.radius + cs.range)
        if self.objects_solid:
            near = [s for s in near if s.ident not in self.objects
                    or self.objects[s.ident].present]
        return near

    def _ring(self) -> list[tuple[float, float, float, float, int | None]]:
        """Every sonar: (angle in the robot frame, sensor x, y, range or inf, echoing
        shape), without noise."""
        cs = self.cfg.sonar
        near = self._sonar_near()
        out = []
        for a in self.sonar_angles:
            ang = self.theta + a
            ox = self.x + self.radius * math.cos(ang)
            oy = self.y + self.radius * math.sin(ang)
            d, ident = self._cast(ox, oy, ang, cs.range, near)
            out.append((a, ox, oy, math.inf if d is None else d, ident))
        return out

    def _visible_now(self) -> frozenset[int]:
        """Shapes within the ring's reach: surface within ``range`` + ``radius`` of the
        robot's centre. A superset of what the beams can echo from (every sensor sits
        on the rim), so an entry is never recorded later than a beam could see it and a
        measured reaction time is never too short; and cheap enough for every step."""
        reach = self.cfg.sonar.range + self.radius
        return frozenset(s.ident for s in self._sonar_near()
                         if surface_distance(self.x, self.y, s) <= reach)

    def sonar(self, t_ns: int) -> tuple[SonarReturn, ...]:
        """Fire the ring at ``t_ns``: one return per sonar, ranges from the sensor."""
        self.advance_to(t_ns)
        cs = self.cfg.sonar
        rng = _keyed_rng(self.cfg.seed, "sonar", t_ns) if cs.noise > 0 else None
        out = []
        seen = set()
        for a, ox, oy, dist, ident in self._ring():
            d: float | None = None if ident is None else dist
            if d is not None and rng is not None:
                d = min(cs.range, max(0.0, d + rng.gauss(0.0, cs.noise)))
            if d is not None and ident is not None:
                seen.add(ident)
                self._hit_count += 1
                if self._hit_count % self._hit_stride == 0:
                    ang = self.theta + a
                    self.hits.append((t_ns, ox + d * math.cos(ang), oy + d * math.sin(ang)))
                    if len(self.hits) >= MAX_HIT_SAMPLES:
                        self.hits = self.hits[::2]
                        self._hit_stride *= 2
            out.append(SonarReturn(a, d, ident))
        self.sonar_reads.append((t_ns, frozenset(seen)))
        return tuple(out)

    def position(self, t_ns: int) -> tuple[float, float, float]:
        """(x, y, heading in degrees) from the position sensor at ``t_ns``."""
        self.advance_to(t_ns)
        cp = self.cfg.position
        x, y, th = self.x, self.y, self.theta
        if cp.noise > 0 or cp.heading_noise > 0:
            rng = _keyed_rng(self.cfg.seed, "position", t_ns)
            x += rng.gauss(0.0, cp.noise) if cp.noise > 0 else 0.0
            y += rng.gauss(0.0, cp.noise) if cp.noise > 0 else 0.0
            th += rng.gauss(0.0, cp.heading_noise) if cp.heading_noise > 0 else 0.0
        return (x, y, math.degrees(wrap_angle(th)))

    def vision(self, t_ns: int, max_range: float) -> tuple[SeenObject, ...]:
        """Objects within ``max_range`` (and the vision range and field of view), in the
        robot frame, nearest first; the object the robot carries is not seen."""
        self.advance_to(t_ns)
        cv = self.cfg.vision
        reach = min(max_range, cv.range)
        c, s = math.cos(self.theta), math.sin(self.theta)
        rng = _keyed_rng(self.cfg.seed, "vision", t_ns) if cv.noise > 0 else None
        out = []
        for shape in self.object_index.near(self.x, self.y, reach + 50.0):
            ob = self.objects[shape.ident]
            if not ob.present:  # picked up (carried objects are not seen)
                continue
            dx, dy = ob.x - self.x, ob.y - self.y
            dist = math.hypot(dx, dy)
            if dist - ob.radius > reach:
                continue
            if cv.fov < 2 * math.pi - 1e-9:
                rel = wrap_angle(math.atan2(dy, dx) - self.theta)
                if abs(rel) > cv.fov / 2:
                    continue
            ex, ey = c * dx + s * dy, -s * dx + c * dy
            if rng is not None:
                ex += rng.gauss(0.0, cv.noise)
                ey += rng.gauss(0.0, cv.noise)
            out.append(SeenObject(ex, ey, ob.radius, ob.colour, ob.kind, ob.ident))
        out.sort(key=lambda o: (math.hypot(o.x, o.y), o.ident))
        return tuple(out)

    # ------------------------------------------------------------------ manipulation
    def pickup(self, t_ns: int, ident: int, reach: float = 0.3) -> bool:
        """Pick up movable object ``ident`` if the robot touches it (within ``reach`` m
        of its surface); the robot can carry several."""
        self.advance_to(t_ns)
        ob = self.objects.get(ident)
        if ob is None or not ob.present or ob.kind != "movable":
            return False
        if math.hypot(ob.x - self.x, ob.y - self.y) - ob.radius - self.radius > reach:
            return False
        self.carried.append(ident)
        ob.present = False
        self.event("pickup", ident=ident, colour=ob.colour)
        return True

    def drop(self, t_ns: int, basket: int | None, reach: float = 0.5) -> bool:
        """Drop the carried objects into container ``basket`` when the robot is next to
        it (on the floor at the robot when ``basket`` is None)."""
        self.advance_to(t_ns)
        if not self.carried:
            return False
        if basket is not None:
            bk = self.objects.get(basket)
            if bk is None or bk.kind != "container":
                return False
            if math.hypot(bk.x - self.x, bk.y - self.y) - bk.radius - self.radius > reach:
                return False
        for ident in self.carried:
            ob = self.objects[ident]
            if basket is not None:
                ob.x, ob.y = self.objects[basket].x, self.objects[basket].y
            else:
                ob.x, ob.y = self.x, self.y
                ob.present = True
            self.event("drop", ident=ident, basket=basket)
        self.carried = []
        return True

    def mark(self, t_ns: int, ident: int, colour: str, reach: float = 0.5) -> bool:
        self.advance_to(t_ns)
        ob = self.objects.get(ident)
        if ob is None or not ob.present:
            return False
        if math.hypot(ob.x - self.x, ob.y - self.y) - ob.radius - self.radius > reach:
            return False
        ob.colour = colour
        self.event("mark", ident=ident, colour=colour)
        return True

    # ------------------------------------------------------------------ results
    def summary(self) -> dict[str, Any]:
        return {
            "time_ns": self.t_ns,
            "x": self.x,
            "y": self.y,
            "heading_deg": math.degrees(self.theta),
            "distance_m": self.distance,
            "collisions": self.collisions,
            "steps": self.steps,
        }
