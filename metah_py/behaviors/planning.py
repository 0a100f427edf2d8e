"""Path planning agents: MOVE_TO_GOAL_DSTAR (Stentz's D*, as MissionLab's AuRA.urban uses it).

D* (Stentz 1994, "Optimal and efficient path planning for partially-known environments")
keeps, on a grid of cells, the cost-optimal path from the robot to the goal under the
*free-space assumption*: a cell is traversable until a sensor shows it occupied; when new
obstacles appear on the path, the path is repaired. D* repairs incrementally; the path it
holds is, after every repair, an optimal path on the grid as currently known, which is
what an A* search from scratch on the same grid gives (up to ties between paths of equal
cost). This implementation replans with A* (8-connected, diagonal cost sqrt 2, octile
heuristic, deterministic tie-breaking) whenever a newly occupied cell lies on the path,
the robot is no longer on or next to one of the path's next cells, or the goal moved to
another cell. A search is bounded (``MAX_EXPANSIONS`` cells): a goal not reached within
it counts as no path for that cycle.

The grid: ``gridsize`` metre cells over ``length`` x ``width`` metres centred on the
robot's position when the agent is activated (world frame of the position sensor).
Every sonar echo (``obstacles``, robot frame) marks the cells within the robot's radius of
the echo point occupied (the configuration space of a disc robot); marks are kept for the
activation (static obstacles). The robot's own cell never counts as occupied (an echo
inside the robot's disc is sensor noise).

Output (``displacement``, robot frame): ``goal_gain`` x the unit vector to the path's
look-ahead point (the farthest of the next ``LOOKAHEAD_CELLS`` cells of the path, the
goal itself at the end); ``MOVE_TO`` heads for it. The library's ``GoTo_Dstar`` adds the
avoid-obstacles vector itself (a COOP member weighted by the database gain
``DSTAR_avoid_obstacle_gain``), so ``ao_vec`` / ``ao_val``, also wired into the agent,
are not added again. No path (the goal enclosed by known obstacles, outside the grid, or
not found within the search bound): the zero vector (the COOP's other members act).
``persistence`` and ``angle_dev`` (MissionLab's smoothing of heading changes) are not
modelled: the planned direction is used as it is.
"""

from __future__ import annotations

import heapq
import math
from typing import Any

from metah_py.behaviors.node import Args, Run, primitive
from metah_py.behaviors.values import Vec, as_float, as_obstacles, as_pose, as_vec, rotate

LOOKAHEAD_CELLS = 4
MAX_EXPANSIONS = 100_000  # bound on one A* search (a 2000 x 2000 grid has 4 M cells)
SQRT2 = math.sqrt(2.0)
_STEPS = ((1, 0, 1.0), (-1, 0, 1.0), (0, 1, 1.0), (0, -1, 1.0),
          (1, 1, SQRT2), (1, -1, SQRT2), (-1, 1, SQRT2), (-1, -1, SQRT2))

Cell = tuple[int, int]


def astar(start: Cell, goal: Cell, blocked: set[Cell], bounds: tuple[int, int, int, int],
          max_expansions: int = MAX_EXPANSIONS) -> list[Cell] | None:
    """An optimal 8-connected path from ``start`` to ``goal`` (both included) avoiding
    ``blocked`` cells within ``bounds`` = (i0, j0, i1, j1) inclusive, or ``None``. A
    diagonal step may not cut the corner of a blocked cell."""
    i0, j0, i1, j1 = bounds

    def h(c: Cell) -> float:
        dx, dy = abs(c[0] - goal[0]), abs(c[1] - goal[1])
        return (dx + dy) + (SQRT2 - 2.0) * min(dx, dy)

    g: dict[Cell, float] = {start: 0.0}
    came: dict[Cell, Cell] = {}
    heap: list[tuple[float, float, Cell]] = [(h(start), 0.0, start)]
    closed: set[Cell] = set()
    while heap and len(closed) < max_expansions:
        _, gc, c = heapq.heappop(heap)
        if c in closed:
            continue
        if c == goal:
            path = [c]
            while c in came:
                c = came[c]
                path.append(c)
            return path[::-1]
        closed.add(c)
        for di, dj, cost in _STEPS:
            n = (c[0] + di, c[1] + dj)
            if not (i0 <= n[0] <= i1 and j0 <= n[1] <= j1) or n in blocked or n in closed:
                continue
            if di and dj and ((c[0] + di, c[1]) in blocked or (c[0], c[1] + dj) in blocked):
                continue
            ng = gc + cost
            if ng < g.get(n, math.inf):
                g[n] = ng
                came[n] = c
                heapq.heappush(heap, (ng + h(n), ng, n))
    return None


def _on_path(path: list[Cell], here: Cell) -> int | None:
    """Index of the path cell the robot is on or next to (8-neighbourhood), among the
    next ``LOOKAHEAD_CELLS`` + 1 cells; ``None``: the robot has left the path (obstacle
    avoidance pushed it aside) and the path is replanned from where it is."""
    best = None
    for k, c in enumerate(path[:LOOKAHEAD_CELLS + 1]):
        if abs(c[0] - here[0]) <= 1 and abs(c[1] - here[1]) <= 1:
            best = k
            if c == here:
                return k
    return best


class Planner:
    """The D* agent's state for one activation: grid, known obstacles, current path."""

    def __init__(self, x: float, y: float, cell: float, length: float, width: float) -> None:
        self.cell = cell
        self.ox, self.oy = x - length / 2.0, y - width / 2.0
        self.bounds = (0, 0, max(0, math.ceil(length / cell) - 1),
                       max(0, math.ceil(width / cell) - 1))
        self.blocked: set[Cell] = set()
        self.path: list[Cell] | None = None
        self.goal: Cell | None = None
        self.plans = 0

    def at(self, x: float, y: float) -> Cell:
        return (math.floor((x - self.ox) / self.cell), math.floor((y - self.oy) / self.cell))

    def centre(self, c: Cell) -> tuple[float, float]:
        return (self.ox + (c[0] + 0.5) * self.cell, self.oy + (c[1] + 0.5) * self.cell)

    def inside(self, c: Cell) -> bool:
        i0, j0, i1, j1 = self.bounds
        return i0 <= c[0] <= i1 and j0 <= c[1] <= j1

    def mark(self, x: float, y: float, radius: float) -> set[Cell]:
        """Mark the cells within ``radius`` of (x, y) occupied; the newly marked ones."""
        new: set[Cell] = set()
        k = math.ceil(radius / self.cell)
        ci, cj = self.at(x, y)
        for i in range(ci - k, ci + k + 1):
            for j in range(cj - k, cj + k + 1):
                cx, cy = self.centre((i, j))
                if math.hypot(cx - x, cy - y) <= radius + self.cell * SQRT2 / 2 and \
                        (i, j) not in self.blocked and self.inside((i, j)):
                    new.add((i, j))
        self.blocked |= new
        return new

    def step(self, rx: float, ry: float, gx: float, gy: float,
             new: set[Cell]) -> tuple[float, float] | None:
        """The look-ahead point (world frame) from the robot at (rx, ry) to the goal at
        (gx, gy), replanning if needed; ``None`` without a path."""
        here, goal = self.at(rx, ry), self.at(gx, gy)
        if not self.inside(here) or not self.inside(goal):
            return None
        if here == goal:
            return (gx, gy)
        path = self.path
        k = _on_path(path, here) if path is not None else None
        if path is not None and (goal != self.goal or k is None
                                 or any(c in new for c in path)):
            path = None
        if path is None:
            self.blocked.discard(here)
            self.plans += 1
            path = astar(here, goal, self.blocked - {goal}, self.bounds)
            self.path, self.goal = path, goal
            if path is None:
                return None
            k = 0
        assert k is not None
        path = path[k:]
        self.path = path
        ahead = path[min(len(path) - 1, LOOKAHEAD_CELLS)]
        return (gx, gy) if ahead == goal else self.centre(ahead)


@primitive("MOVE_TO_GOAL_DSTAR",
           ("goal_rel_loc", "pos", "obstacles", "gridsize", "length", "width", "ao_val",
            "ao_vec", "persistence", "angle_dev", "goal_gain"), "displacement",
           doc="D* path planning (free-space assumption, replanned when a sensed obstacle "
               "blocks the path): goal_gain x the unit vector to the path's look-ahead "
               "point; grid of gridsize cells over length x width metres around the "
               "robot's position at activation.")
def move_to_goal_dstar(a: Args, run: Run) -> object:
    g = as_vec(a["goal_rel_loc"])
    pose = as_pose(a["pos"])
    if pose is None:
        return Vec(0.0, 0.0, g.stamp)
    st: dict[str, Any] = run.state
    planner = st.get("planner")
    if not isinstance(planner, Planner):
        planner = Planner(pose.x, pose.y, max(1e-3, as_float(a["gridsize"], 0.25)),
                          as_float(a["length"], 100.0), as_float(a["width"], 100.0))
        st["planner"] = planner
    obs = as_obstacles(a["obstacles"])
    new: set[Cell] = set()
    for ox, oy, orad in obs.points:
        wx, wy = rotate(ox, oy, pose.heading)
        new |= planner.mark(pose.x + wx, pose.y + wy, orad + obs.robot_radius)
    gx, gy = rotate(g.x, g.y, pose.heading)
    point = planner.step(pose.x, pose.y, pose.x + gx, pose.y + gy, new)
    if point is None:
        return Vec(0.0, 0.0, g.stamp)
    dx, dy = rotate(point[0] - pose.x, point[1] - pose.y, -pose.heading)
    n = math.hypot(dx, dy)
    gain = as_float(a["goal_gain"], 1.0)
    ux, uy = (gain * dx / n, gain * dy / n) if n > 1e-9 else (0.0, 0.0)
    return Vec(ux, uy, g.stamp)
