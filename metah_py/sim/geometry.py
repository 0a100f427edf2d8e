"""Plane geometry for the simulator: circles and segments in a uniform grid index.

The world's solid shapes (obstacle and object circles, wall segments) are put in a
uniform grid of square cells so that clearance queries (collisions) and ray casts
(sonar) only look at the shapes near the robot. Everything is plain floats and tuples:
at the sizes of MissionLab worlds (up to a few thousand shapes) this is faster in
CPython than numpy, whose per-call overhead dominates for a handful of candidates.
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Iterator, Sequence
from dataclasses import dataclass

Point = tuple[float, float]


@dataclass(frozen=True, slots=True)
class Circle:
    x: float
    y: float
    r: float
    ident: int  # index of the shape in the world (what a sonar hit reports)


@dataclass(frozen=True, slots=True)
class Seg:
    ax: float
    ay: float
    bx: float
    by: float
    ident: int


Shape = Circle | Seg


def point_segment_distance(px: float, py: float, s: Seg) -> float:
    dx, dy = s.bx - s.ax, s.by - s.ay
    ll = dx * dx + dy * dy
    if ll == 0.0:
        return math.hypot(px - s.ax, py - s.ay)
    t = ((px - s.ax) * dx + (py - s.ay) * dy) / ll
    t = 0.0 if t < 0.0 else 1.0 if t > 1.0 else t
    return math.hypot(px - (s.ax + t * dx), py - (s.ay + t * dy))


def surface_distance(px: float, py: float, shape: Shape) -> float:
    """Distance from a point to the shape's surface (negative inside a circle)."""
    if isinstance(shape, Circle):
        return math.hypot(px - shape.x, py - shape.y) - shape.r
    return point_segment_distance(px, py, shape)


def ray_hit(ox: float, oy: float, dx: float, dy: float, shape: Shape) -> float | None:
    """Distance along the unit ray (o, d) to the first intersection with ``shape``, or
    ``None``; 0 when the origin is inside a circle."""
    if isinstance(shape, Circle):
        fx, fy = shape.x - ox, shape.y - oy
        tc = fx * dx + fy * dy
        d2 = fx * fx + fy * fy - tc * tc
        r2 = shape.r * shape.r
        if d2 > r2:
            return None
        if fx * fx + fy * fy <= r2:
            return 0.0
        t = tc - math.sqrt(r2 - d2)
        return t if t >= 0.0 else None
    ex, ey = shape.bx - shape.ax, shape.by - shape.ay
    den = dx * ey - dy * ex
    if den == 0.0:
        return None
    wx, wy = shape.ax - ox, shape.ay - oy
    t = (wx * ey - wy * ex) / den
    u = (wx * dy - wy * dx) / den
    if t >= 0.0 and 0.0 <= u <= 1.0:
        return t
    return None


class GridIndex:
    """Shapes bucketed by the grid cells their bounding boxes overlap.

    :meth:`near` answers with the shapes of the cells a query box overlaps. A robot moves
    millimetres per step, so consecutive queries almost always cover the same block of
    cells: the answer is cached per block ``(i0, j0, i1, j1)`` (at most ``CACHE_SIZE``
    blocks, then the cache starts over), which makes a query four floors and a dictionary
    look-up instead of a walk over ~100 cells. The cached answer is exactly what the walk
    gives (same shapes, same order), so trajectories do not change
    (``tests/robot/test_sim.py``).
    """

    CACHE_SIZE = 4096

    def __init__(self, shapes: Iterable[Shape], cell: float = 2.0, cache: bool = True) -> None:
        self.cell = cell
        self.cells: dict[tuple[int, int], list[Shape]] = {}
        self.shapes: list[Shape] = list(shapes)
        self.cache: dict[tuple[int, int, int, int], tuple[Shape, ...]] | None = (
            {} if cache else None)
        for s in self.shapes:
            x0, y0, x1, y1 = _bbox(s)
            for key in self._keys(x0, y0, x1, y1):
                self.cells.setdefault(key, []).append(s)

    def _keys(self, x0: float, y0: float, x1: float, y1: float) -> Iterator[tuple[int, int]]:
        c = self.cell
        i0, i1 = math.floor(x0 / c), math.floor(x1 / c)
        j0, j1 = math.floor(y0 / c), math.floor(y1 / c)
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                yield (i, j)

    def near(self, x: float, y: float, radius: float) -> Sequence[Shape]:
        """Every shape whose bounding box may come within ``radius`` of (x, y); each
        shape once, in a deterministic order (by ident). Do not mutate the answer."""
        c = self.cell
        i0, i1 = math.floor((x - radius) / c), math.floor((x + radius) / c)
        j0, j1 = math.floor((y - radius) / c), math.floor((y + radius) / c)
        cache = self.cache
        if cache is not None:
            block = (i0, j0, i1, j1)
            got = cache.get(block)
            if got is not None:
                return got
        seen: dict[int, Shape] = {}
        cells = self.cells
        for i in range(i0, i1 + 1):
            for j in range(j0, j1 + 1):
                bucket = cells.get((i, j))
                if bucket:
                    for s in bucket:
                        seen[s.ident] = s
        out = tuple(seen[k] for k in sorted(seen))
        if cache is not None:
            if len(cache) >= self.CACHE_SIZE:
                cache.clear()
            cache[block] = out
        return out

    def clearance(self, x: float, y: float, reach: float) -> tuple[float, Shape | None]:
        """(distance to the nearest surface within ``reach``, that shape); ``reach`` when
        nothing is that close."""
        best, what = reach, None
        for s in self.near(x, y, reach):
            d = surface_distance(x, y, s)
            if d < best:
                best, what = d, s
        return best, what


def _bbox(s: Shape) -> tuple[float, float, float, float]:
    if isinstance(s, Circle):
        return (s.x - s.r, s.y - s.r, s.x + s.r, s.y + s.r)
    return (min(s.ax, s.bx), min(s.ay, s.by), max(s.ax, s.bx), max(s.ay, s.by))


def wrap_angle(a: float) -> float:
    """An angle in radians in (-pi, pi]."""
    a = math.fmod(a + math.pi, 2.0 * math.pi)
    if a <= 0.0:
        a += 2.0 * math.pi
    return a - math.pi
