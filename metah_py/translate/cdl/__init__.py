"""MissionLab CDL front end: parse a mission with the library and expand it into networks.

``expand_mission`` is the public entry point (the ``mlab2mh`` CLI calls it). It loads
the library in MissionLab's order (:mod:`.library`), then the mission, then applies the
sub-tree duplication rule and emits one :class:`~metah_py.translate.network.Network`
per robot (:mod:`.expand`, :mod:`.emit`). Every problem goes to ``diags``; bad input
never raises and yields ``[]``. See ``docs/mlab-cdl.md``.
"""

from __future__ import annotations

import sys
from pathlib import Path

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.translate.network import Network

from .emit import Emitter
from .expand import Duplicator, find_robots
from .library import load_library
from .parse import parse_file

__all__ = ["expand_mission"]


def expand_mission(path: Path, library: Path, diags: Diagnostics) -> list[Network]:
    """Expand the CDL mission at ``path`` against ``library`` into one network per robot.

    Returns ``[]`` if any error was reported (and for fragments without a robot).
    """
    mine = Diagnostics()
    limit = sys.getrecursionlimit()
    try:
        sys.setrecursionlimit(max(limit, 20000))
        nets = _expand(path, library, mine)
    except RecursionError:
        mine.error(Span(str(path), 1, 1), codes.CDL_CYCLE, "mission nests too deeply")
        nets = []
    finally:
        sys.setrecursionlimit(limit)
    diags.extend(mine)
    return [] if mine.has_errors else nets


def _expand(path: Path, library: Path, diags: Diagnostics) -> list[Network]:
    parsed = parse_file(path, diags)
    if parsed is None:
        return []
    world = load_library(library, diags)
    if world is None or diags.has_errors:
        return []
    fid = world.load_file(parsed)
    world.resolve_pending()
    world.check_file(fid)
    if diags.has_errors:
        return []
    roots = world.roots[fid]
    if not roots:
        diags.error(Span(str(path), 1, 1), codes.CDL_NO_ROOT,
                    "mission has no configuration (no free-standing agent)")
        return []
    root = roots[-1]
    robots = find_robots(world, root, diags)
    if diags.has_errors or not robots:
        return []
    Duplicator(world).run(root)
    arch = world.root_arch[fid]
    names = tuple(r.name for r in robots)
    nets = []
    for r in robots:
        others = tuple(n for n in names if n != r.name)
        nets.append(Emitter(world, r, arch, others, diags).network())
    return nets
