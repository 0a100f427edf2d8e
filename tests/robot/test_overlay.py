"""The overlay reader: hand-written cases, and every overlay of the shared corpus."""

from __future__ import annotations

import re
from collections import Counter
from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.sim.overlay import parse_overlay, read_overlay
from tests.translate.mlab_paths import require_mlab


def parse(text: str) -> tuple[object, Diagnostics]:
    d = Diagnostics()
    return parse_overlay(text, "w.ovl", d), d


def test_entries_comments_and_continuations() -> None:
    ov, d = parse(
        "MISSION-AREA 21.0 15.0\n"
        "ORIGIN 0.1 0.1\n"
        "CONTROL MEASURES:\n"
        "PP StartPlace* 3.5 4.5  0.01\n"
        "--OBSTACLE 1 1 1\n"
        "Obstacle 5 5 0.5   -- a rock\n"
        'Object 8.0 7.0 0.8 Fixed "DarkSeaGreen"\n'
        "OBJECT 1 8 0.5 Movable orange\n"
        'WALL "Rm 360" 19.7 17.3\n'
        "   28.0 17.3\n"
        "   28.0 20.0\n"
        "DOOR d1 14 8 14 9.5\n"
        'Gap "g*" 34.4 17.4 34.4 17.2 1.5\n'
        "ROOM r1 14 6 10 6 10 11.5 14 11.5\n"
        "HALLWAY h1 CENTERLINE 3 5 16 5 WIDTH 2 EXTENTS 3 4 16 4 16 6 3 6\n"
        "AA Alpha 1 1 2 1 2 2\n"
        "OBJ Recon 30 900\n"
        "BP Rec-1 470 260 8\n")
    assert not list(d), [x.render() for x in d]
    assert ov.area == (21.0, 15.0) and ov.origin == (0.1, 0.1)
    assert ov.start_place is not None and (ov.start_place.x, ov.start_place.y) == (3.5, 4.5)
    assert [(o.x, o.y, o.radius) for o in ov.obstacles] == [(5.0, 5.0, 0.5)]
    assert [(o.kind, o.colour) for o in ov.objects] == [("fixed", "darkseagreen"),
                                                       ("movable", "orange")]
    (wall,) = ov.walls
    assert wall.name == "Rm 360" and wall.points == ((19.7, 17.3), (28.0, 17.3), (28.0, 20.0))
    assert wall.span.line == 9
    assert ov.doors[0].a == (14.0, 8.0) and ov.gaps[0].width == 1.5
    assert len(ov.rooms[0].points) == 4 and ov.hallways[0].width == 2.0
    assert {p.name for p in ov.places} == {"StartPlace*", "Recon", "Rec-1"}


def test_unknown_and_malformed_entries_are_reported_with_position() -> None:
    ov, d = parse("SP Start* 3.4 4.54\n"
                  "OBSTACLE 1 2\n"
                  "WALL w 1 2 3\n"
                  "OBJECT 1 2 x fixed red\n"
                  "ORIGIN 0 0\n"
                  "   7 8\n"
                  "PP ok 1 2 0.5\n")
    got = [(x.span.line, x.span.col, x.code) for x in d]
    assert got == [(1, 1, "ML502"), (2, 1, "ML503"), (3, 1, "ML503"), (4, 12, "ML503"),
                   (6, 4, "ML503")]
    assert "'SP'" in d.items[0].message
    assert ov.obstacles == () and ov.walls == () and ov.objects == ()
    assert [p.name for p in ov.places] == ["ok"]


def test_geographic_positions_project_around_the_origin() -> None:
    ov, d = parse("ORIGIN UTM LAT 35.0 LON 86.0\n"
                  "PP StartPlace* UTM LAT 35.0001 LON 86.0 0.01\n"
                  "PP x UTM LAT 35.0 LON 86.001 .5\n")
    assert not list(d)
    sp, x = ov.places
    assert sp.x == 0.0 and sp.y == pytest.approx(11.132)
    assert x.y == 0.0 and x.x == pytest.approx(111.32 * 0.81915, rel=1e-4)


# ----------------------------------------------------------------- the shared corpus

_KINDS = {"OBSTACLE": "obstacles", "OBJECT": "objects", "WALL": "walls",
          "BOUNDARY": "boundaries", "ROOM": "rooms", "DOOR": "doors", "GAP": "gaps",
          "HALLWAY": "hallways", "AA": "areas"}


def _naive_counts(text: str) -> Counter[str]:
    """Entry lines per kind, by the first word of every uncommented line (independent
    of the reader)."""
    c: Counter[str] = Counter()
    for line in text.splitlines():
        words = line.split("--", 1)[0].split()
        if words and words[0].upper() in _KINDS:
            c[_KINDS[words[0].upper()]] += 1
    return c


def test_every_corpus_overlay_reads_and_nothing_is_dropped() -> None:
    root = require_mlab() / "overlays"
    files = sorted(root.rglob("*.ovl"))
    assert len(files) == 104
    totals: Counter[str] = Counter()
    codes: Counter[str] = Counter()
    for f in files:
        d = Diagnostics()
        ov = read_overlay(f, d)
        assert ov is not None
        for x in d:
            codes[x.code] += 1
            assert x.severity.value == "warning", x.render()
            assert re.match(r".*\.ovl:\d+:\d+: warning: ", x.render())
        counts = ov.counts()
        counts["areas"] = sum(1 for a in ov.areas if a.kind == "AA")  # OBJ outlines apart
        naive = _naive_counts(f.read_text(encoding="utf-8"))
        for kind in _KINDS.values():
            assert counts[kind] == naive[kind], (f, kind)
        totals.update(counts)
        totals["with_start_place"] += ov.start_place is not None
    # one unknown entry in the whole corpus (peaceful.ovl's 'SP'); LOAD-MAP / HEIGHTMAP
    # name files that are not part of the overlays
    assert codes == Counter({"ML504": 20, "ML502": 1})
    assert totals["obstacles"] == 4812 and totals["objects"] == 1211
    assert totals["walls"] == 1238 and totals["boundaries"] == 4210
    assert totals["places"] == 694 and totals["with_start_place"] == 74


def test_missing_file_is_located() -> None:
    d = Diagnostics()
    assert read_overlay(Path("/nonexistent/x.ovl"), d) is None
    assert d.items[0].code == "ML501"
