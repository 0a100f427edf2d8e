"""MOVE_TO_GOAL_DSTAR: D* path planning under the free-space assumption (Stentz 1994),
replanned when sensed obstacles block the path."""

from __future__ import annotations

import itertools
import math

from metah_py.behaviors import planning
from metah_py.behaviors.planning import SQRT2, Planner, astar
from metah_py.behaviors.values import Obstacles, Pose, Vec
from tests.robot.helpers import call, link

BOUNDS = (0, 0, 39, 39)


def cost(path: list[tuple[int, int]]) -> float:
    return sum(math.hypot(b[0] - a[0], b[1] - a[1]) for a, b in itertools.pairwise(path))


def brute_force(start: tuple[int, int], goal: tuple[int, int], blocked: set[tuple[int, int]],
                bounds: tuple[int, int, int, int]) -> float:
    """Dijkstra by repeated relaxation over every cell (independent of A*)."""
    i0, j0, i1, j1 = bounds
    dist = {(i, j): math.inf for i in range(i0, i1 + 1) for j in range(j0, j1 + 1)
            if (i, j) not in blocked}
    dist[start] = 0.0
    changed = True
    while changed:
        changed = False
        for (i, j), d in list(dist.items()):
            for di in (-1, 0, 1):
                for dj in (-1, 0, 1):
                    n = (i + di, j + dj)
                    if (di or dj) and n in dist and not (
                            di and dj and ((i + di, j) in blocked or (i, j + dj) in blocked)):
                        nd = d + (SQRT2 if di and dj else 1.0)
                        if nd < dist[n] - 1e-12:
                            dist[n] = nd
                            changed = True
    return dist[goal]


def test_astar_is_optimal_and_does_not_cut_corners() -> None:
    small = (0, 0, 11, 11)
    wall = {(6, j) for j in range(0, 9)} | {(i, 8) for i in range(2, 7)}
    for start, goal in (((1, 1), (10, 1)), ((10, 10), (1, 2)), ((0, 11), (11, 0))):
        path = astar(start, goal, wall, small)
        assert path is not None and path[0] == start and path[-1] == goal
        assert not set(path) & wall
        for a, b in itertools.pairwise(path):
            assert max(abs(b[0] - a[0]), abs(b[1] - a[1])) == 1
            if a[0] != b[0] and a[1] != b[1]:  # diagonal: both side cells free
                assert (b[0], a[1]) not in wall and (a[0], b[1]) not in wall
        assert math.isclose(cost(path), brute_force(start, goal, wall, small))
    box = {(i, j) for i in range(3, 8) for j in range(3, 8)} - {(5, 5)}
    assert astar((0, 0), (5, 5), box, small) is None  # enclosed goal
    assert astar((0, 0), (39, 39), set(), BOUNDS, max_expansions=10) is None  # bounded


def test_planner_replans_only_when_a_new_obstacle_blocks_the_path() -> None:
    p = Planner(5.0, 5.0, 0.25, 10.0, 10.0)  # grid over (0, 0) .. (10, 10)
    first = p.step(1.0, 5.0, 9.0, 5.0, set())
    assert p.plans == 1 and first is not None and math.isclose(first[1], 5.125)
    assert p.step(1.1, 5.0, 9.0, 5.0, set()) is not None and p.plans == 1  # on the path
    off = p.mark(8.0, 8.0, 0.3)  # far from the path: kept
    assert off and p.step(1.2, 5.0, 9.0, 5.0, off) is not None and p.plans == 1
    new: set[tuple[int, int]] = set()
    for y in (3.0, 3.5, 4.0, 4.5, 5.0, 5.5, 6.0, 6.5, 7.0):  # a wall across at x = 5
        new |= p.mark(5.0, y, 0.25)
    point = p.step(1.2, 5.0, 9.0, 5.0, new)
    assert p.plans == 2 and point is not None
    assert p.path is not None and not set(p.path) & p.blocked
    assert max(abs(p.centre(c)[1] - 5.0) for c in p.path) > 2.0  # goes round the wall
    assert p.step(1.2, 5.0, 40.0, 5.0, set()) is None  # goal outside the grid


def test_move_to_goal_dstar_node_heads_round_a_sensed_wall() -> None:
    pose = Pose(0.0, 0.0, 90.0)  # heading north: robot frame x = world north
    wall = Obstacles(tuple((2.0, float(y) / 2, 0.0) for y in range(-6, 5)), 1, 0.25)
    links = (link("goal_rel_loc", "@g"), link("pos", "@p"), link("obstacles", "@o"),
             link("gridsize", "{0.25}"), link("length", "{40}"), link("width", "{40}"),
             link("ao_val", "{1.0}"), link("ao_vec", "@a"), link("persistence", "{3.0}"),
             link("angle_dev", "{25.0}"), link("goal_gain", "{1.0}"))
    state: dict[str, object] = {}
    local = {"g": Vec(6.0, 0.0), "p": pose, "o": Obstacles(()), "a": Vec(0.0, 0.0)}
    free = call(planning.move_to_goal_dstar, *links, local=local, state=state)
    assert isinstance(free, Vec) and free.x > 0.99  # straight on (cell centres: +-0.125 m)
    local["o"] = wall  # a wall 2 m ahead, from 3 m right to 2 m left (robot frame)
    out = call(planning.move_to_goal_dstar, *links, local=local, state=state, job=1)
    assert isinstance(out, Vec) and math.isclose(math.hypot(out.x, out.y), 1.0)
    assert out.y > 0.3  # turns left, round the wall's nearer end
