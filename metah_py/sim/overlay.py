"""Reader for MissionLab overlay files (``*.ovl``): the worlds missions run in.

An overlay is plain text, one entry per line, the keyword first (FORMATS.md §10). The
reader knows every entry kind the shared corpus uses; keywords are case-insensitive
(``OBSTACLE``/``Obstacle``, ``OBJECT``/``Object``/``object``) and the numbers of one
entry may continue on the following lines (lines that start with a number). ``--``
starts a comment, so a commented-out entry is not in the world.

Nothing is silently dropped: an unknown keyword, a malformed entry (missing or
non-numeric values, an odd coordinate count) or a stray continuation line is reported
as a located diagnostic (``path:line:col``) and the entry is left out of the world;
``LOAD-MAP`` and ``HEIGHTMAP`` name files that are not part of an overlay and are kept
as references with a warning.

Physical entries (what a robot can hit or see): ``OBSTACLE`` circles, ``OBJECT``
circles with a kind (``Fixed``, ``Movable``, ``Container``) and a colour, and ``WALL``
polylines. Everything else (named places ``PP``/``BP``/``ATK``/``OBJ``, boundaries,
rooms, doors, gaps, hallways, assembly areas, phase lines) is map information; the
simulator's TOML can make boundaries solid (``docs/robot.md``).
"""

from __future__ import annotations

import math
import re
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span, decode_source

Point = tuple[float, float]

_TOKEN = re.compile(r'"[^"]*"?|[^\s,]+')
_METRES_PER_DEGREE = 111_320.0  # equirectangular projection around the ORIGIN


@dataclass(frozen=True, slots=True)
class Place:
    """A named point with a radius: ``PP`` (passage point, e.g. ``StartPlace``, ``Goal``),
    ``BP`` (battle position), ``ATK`` (attack position), ``OBJ`` (objective)."""

    kind: str
    name: str
    x: float
    y: float
    radius: float
    span: Span

    @property
    def bare_name(self) -> str:
        """The name without the anonymous marker ``*``."""
        return self.name.rstrip("*")


@dataclass(frozen=True, slots=True)
class Obstacle:
    x: float
    y: float
    radius: float
    span: Span


@dataclass(frozen=True, slots=True)
class Thing:
    """An ``OBJECT``: a circle with a kind (``fixed``, ``movable``, ``container``, lower
    case) and a colour (lower case, quotes removed); what DETECT_OBJECTS sees."""

    x: float
    y: float
    radius: float
    kind: str
    colour: str
    span: Span


@dataclass(frozen=True, slots=True)
class Polyline:
    """``WALL``, ``BOUNDARY``, ``ROOM``, ``AA``, ``PL``, ``LDLC``: a name and points."""

    kind: str
    name: str
    points: tuple[Point, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Segment:
    """``DOOR`` (width 0), ``GAP`` and ``Axis`` (with a width)."""

    kind: str
    name: str
    a: Point
    b: Point
    width: float
    span: Span


@dataclass(frozen=True, slots=True)
class Hallway:
    name: str
    centerline: tuple[Point, Point]
    width: float
    extents: tuple[Point, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class FileRef:
    """``LOAD-MAP "file"`` or ``HEIGHTMAP file w h z scale``: data in another file."""

    kind: str
    file: str
    values: tuple[float, ...]
    span: Span


@dataclass(frozen=True, slots=True)
class Overlay:
    path: str
    area: Point | None = None
    origin: Point | None = None
    heading: float | None = None
    site: str | None = None
    scenario: str | None = None
    places: tuple[Place, ...] = ()
    obstacles: tuple[Obstacle, ...] = ()
    objects: tuple[Thing, ...] = ()
    walls: tuple[Polyline, ...] = ()
    boundaries: tuple[Polyline, ...] = ()
    rooms: tuple[Polyline, ...] = ()
    areas: tuple[Polyline, ...] = ()
    lines: tuple[Polyline, ...] = ()
    doors: tuple[Segment, ...] = ()
    gaps: tuple[Segment, ...] = ()
    hallways: tuple[Hallway, ...] = ()
    files: tuple[FileRef, ...] = ()

    def place(self, name: str) -> Place | None:
        """The named place ``name`` (case-insensitive, ``*`` ignored); the last one wins
        when a file defines it twice, as a later line overrides an earlier one."""
        key = name.rstrip("*").lower()
        found = None
        for p in self.places:
            if p.bare_name.lower() == key:
                found = p
        return found

    @property
    def start_place(self) -> Place | None:
        return self.place("StartPlace")

    def counts(self) -> dict[str, int]:
        """Entries per kind (for reports and the corpus test)."""
        out: dict[str, int] = {
            "obstacles": len(self.obstacles),
            "objects": len(self.objects),
            "walls": len(self.walls),
            "boundaries": len(self.boundaries),
            "rooms": len(self.rooms),
            "doors": len(self.doors),
            "gaps": len(self.gaps),
            "hallways": len(self.hallways),
            "areas": len(self.areas),
            "lines": len(self.lines),
            "places": len(self.places),
            "files": len(self.files),
        }
        return out

    def bounds(self) -> tuple[float, float, float, float]:
        """(xmin, ymin, xmax, ymax) of everything drawn, the mission area included."""
        xs: list[float] = []
        ys: list[float] = []
        if self.area is not None:
            ox, oy = (0.0, 0.0)
            xs += [ox, ox + self.area[0]]
            ys += [oy, oy + self.area[1]]
        circles: list[Obstacle | Thing] = [*self.obstacles, *self.objects]
        for c in circles:
            xs += [c.x - c.radius, c.x + c.radius]
            ys += [c.y - c.radius, c.y + c.radius]
        for p in self.places:
            xs.append(p.x)
            ys.append(p.y)
        for pl in (*self.walls, *self.boundaries, *self.rooms):
            for x, y in pl.points:
                xs.append(x)
                ys.append(y)
        if not xs:
            return (0.0, 0.0, 1.0, 1.0)
        return (min(xs), min(ys), max(xs), max(ys))


# --------------------------------------------------------------------------- parsing


@dataclass
class _Entry:
    keyword: str  # canonical upper-case keyword
    span: Span
    words: list[tuple[str, Span]] = field(default_factory=list)


class _Builder:
    def __init__(self, path: str, diags: Diagnostics) -> None:
        self.path = path
        self.diags = diags
        self.area: Point | None = None
        self.origin: Point | None = None
        self.heading: float | None = None
        self.site: str | None = None
        self.scenario: str | None = None
        self.places: list[Place] = []
        self.obstacles: list[Obstacle] = []
        self.objects: list[Thing] = []
        self.walls: list[Polyline] = []
        self.boundaries: list[Polyline] = []
        self.rooms: list[Polyline] = []
        self.areas: list[Polyline] = []
        self.lines: list[Polyline] = []
        self.doors: list[Segment] = []
        self.gaps: list[Segment] = []
        self.hallways: list[Hallway] = []
        self.files: list[FileRef] = []
        self.geo_origin: tuple[float, float] | None = None

    # -- helpers
    def bad(self, e: _Entry, message: str, span: Span | None = None) -> None:
        self.diags.error(span or e.span, codes.OVERLAY_MALFORMED,
                         f"{e.keyword}: {message}")

    def numbers(self, e: _Entry, words: list[tuple[str, Span]]) -> list[float] | None:
        out = []
        for w, sp in words:
            v = _number(w)
            if v is None:
                self.bad(e, f"'{w}' is not a number", sp)
                return None
            out.append(v)
        return out

    def name_and_numbers(self, e: _Entry) -> tuple[str, list[float]] | None:
        if not e.words:
            self.bad(e, "a name is missing")
            return None
        name = _unquote(e.words[0][0])
        nums = self.numbers(e, e.words[1:])
        return None if nums is None else (name, nums)

    def count(self, e: _Entry, nums: list[float], allowed: tuple[int, ...], what: str) -> bool:
        if len(nums) not in allowed:
            self.bad(e, f"expected {what}, found {len(nums)} number(s)")
            return False
        return True

    def pairs(self, e: _Entry, nums: list[float], minimum: int) -> tuple[Point, ...] | None:
        if len(nums) % 2 or len(nums) < 2 * minimum:
            self.bad(e, f"expected x y pairs (at least {minimum} points), found "
                        f"{len(nums)} number(s)")
            return None
        return tuple((nums[i], nums[i + 1]) for i in range(0, len(nums), 2))

    # -- entries
    def e_area(self, e: _Entry) -> None:
        nums = self.numbers(e, e.words)
        if nums is not None and self.count(e, nums, (2,), "width and height"):
            self.area = (nums[0], nums[1])

    def geo(self, e: _Entry) -> bool:
        """Replace every ``UTM LAT a LON b`` in the entry by local metres x y (an
        equirectangular projection around the geographic ``ORIGIN``); ``ORIGIN UTM ...``
        itself sets that origin."""
        words = e.words
        i = 0
        out: list[tuple[str, Span]] = []
        while i < len(words):
            w, sp = words[i]
            if w.upper() != "UTM":
                out.append(words[i])
                i += 1
                continue
            part = words[i + 1:i + 5]
            if (len(part) != 4 or part[0][0].upper() != "LAT" or part[2][0].upper() != "LON"
                    or _number(part[1][0]) is None or _number(part[3][0]) is None):
                self.bad(e, "expected UTM LAT latitude LON longitude", sp)
                return False
            lat, lon = float(part[1][0]), float(part[3][0])
            if e.keyword == "ORIGIN":
                self.geo_origin = (lat, lon)
                x, y = 0.0, 0.0
            elif self.geo_origin is None:
                self.bad(e, "a UTM position needs an 'ORIGIN UTM LAT .. LON ..' before it", sp)
                return False
            else:
                lat0, lon0 = self.geo_origin
                y = (lat - lat0) * _METRES_PER_DEGREE
                x = (lon - lon0) * _METRES_PER_DEGREE * math.cos(math.radians(lat0))
            out += [(repr(round(x, 6)), sp), (repr(round(y, 6)), sp)]
            i += 5
        e.words = out
        return True

    def e_origin(self, e: _Entry) -> None:
        nums = self.numbers(e, e.words)
        if nums is not None and self.count(e, nums, (2,), "x y"):
            self.origin = (nums[0], nums[1])

    def e_heading(self, e: _Entry) -> None:
        nums = self.numbers(e, e.words)
        if nums is not None and self.count(e, nums, (1,), "a heading in degrees"):
            self.heading = nums[0]

    def _text(self, e: _Entry) -> str | None:
        if not e.words:
            self.bad(e, "a text is missing")
            return None
        return " ".join(_unquote(w) for w, _ in e.words)

    def e_site(self, e: _Entry) -> None:
        self.site = self._text(e)

    def e_scenario(self, e: _Entry) -> None:
        self.scenario = self._text(e)

    def e_control(self, e: _Entry) -> None:
        rest = " ".join(w for w, _ in e.words).upper()
        if rest not in ("MEASURES:", "MEASURES", "MEASURES :"):
            self.bad(e, "expected 'CONTROL MEASURES:'")

    def e_loadmap(self, e: _Entry) -> None:
        if len(e.words) != 1:
            self.bad(e, "expected one file name")
            return
        f = _unquote(e.words[0][0])
        self.files.append(FileRef("LOAD-MAP", f, (), e.span))
        self.diags.warning(e.span, codes.OVERLAY_EXTERNAL,
                           f"LOAD-MAP '{f}': raster maps are not part of the overlay; "
                           "the simulator ignores it")

    def e_heightmap(self, e: _Entry) -> None:
        if not e.words:
            self.bad(e, "expected a file name")
            return
        f = _unquote(e.words[0][0])
        nums = self.numbers(e, e.words[1:])
        if nums is None:
            return
        self.files.append(FileRef("HEIGHTMAP", f, tuple(nums), e.span))
        self.diags.warning(e.span, codes.OVERLAY_EXTERNAL,
                           f"HEIGHTMAP '{f}': terrain height is not simulated (2-D world)")

    def _place(self, e: _Entry, counts: tuple[int, ...]) -> None:
        got = self.name_and_numbers(e)
        if got is None:
            return
        name, nums = got
        if self.count(e, nums, counts, "x y [r]" if 2 in counts else "x y r"):
            r = nums[2] if len(nums) > 2 else 0.0
            self.places.append(Place(e.keyword, name, nums[0], nums[1], r, e.span))

    def e_pp(self, e: _Entry) -> None:
        self._place(e, (2, 3))

    def e_bp(self, e: _Entry) -> None:
        self._place(e, (3,))

    def e_atk(self, e: _Entry) -> None:
        self._place(e, (2, 3))

    def e_obj(self, e: _Entry) -> None:
        # An objective is a point (x y [r]) or an area outline (x y pairs).
        if len(e.words) > 4:
            self._poly(e, self.areas, 3)
        else:
            self._place(e, (2, 3))

    def e_obstacle(self, e: _Entry) -> None:
        nums = self.numbers(e, e.words)
        if nums is not None and self.count(e, nums, (3,), "x y r"):
            if nums[2] <= 0:
                self.bad(e, "the radius must be positive")
                return
            self.obstacles.append(Obstacle(nums[0], nums[1], nums[2], e.span))

    def e_object(self, e: _Entry) -> None:
        if len(e.words) != 5:
            self.bad(e, f"expected x y r kind colour, found {len(e.words)} value(s)")
            return
        nums = self.numbers(e, e.words[:3])
        if nums is None:
            return
        if nums[2] <= 0:
            self.bad(e, "the radius must be positive")
            return
        kind = _unquote(e.words[3][0]).lower()
        colour = _unquote(e.words[4][0]).lower()
        self.objects.append(Thing(nums[0], nums[1], nums[2], kind, colour, e.span))

    def _poly(self, e: _Entry, into: list[Polyline], minimum: int) -> None:
        got = self.name_and_numbers(e)
        if got is None:
            return
        name, nums = got
        pts = self.pairs(e, nums, minimum)
        if pts is not None:
            into.append(Polyline(e.keyword, name, pts, e.span))

    def e_wall(self, e: _Entry) -> None:
        self._poly(e, self.walls, 2)

    def e_boundary(self, e: _Entry) -> None:
        self._poly(e, self.boundaries, 2)

    def e_room(self, e: _Entry) -> None:
        self._poly(e, self.rooms, 3)

    def e_aa(self, e: _Entry) -> None:
        self._poly(e, self.areas, 1)

    def e_line(self, e: _Entry) -> None:
        self._poly(e, self.lines, 2)

    def _segment(self, e: _Entry, into: list[Segment], with_width: bool) -> None:
        got = self.name_and_numbers(e)
        if got is None:
            return
        name, nums = got
        n = 5 if with_width else 4
        if self.count(e, nums, (n,), "x1 y1 x2 y2" + (" width" if with_width else "")):
            w = nums[4] if with_width else 0.0
            into.append(Segment(e.keyword, name, (nums[0], nums[1]), (nums[2], nums[3]), w,
                                e.span))

    def e_door(self, e: _Entry) -> None:
        self._segment(e, self.doors, False)

    def e_gap(self, e: _Entry) -> None:
        self._segment(e, self.gaps, True)

    def e_axis(self, e: _Entry) -> None:
        got = self.name_and_numbers(e)
        if got is None:
            return
        name, nums = got
        if self.count(e, nums, (4, 5), "x1 y1 x2 y2 [width]"):
            self.lines.append(Polyline("AXIS", name, ((nums[0], nums[1]), (nums[2], nums[3])),
                                       e.span))

    def e_hallway(self, e: _Entry) -> None:
        words = [w for w, _ in e.words]
        upper = [w.upper() for w in words]
        try:
            i_c, i_w, i_e = upper.index("CENTERLINE"), upper.index("WIDTH"), upper.index(
                "EXTENTS")
        except ValueError:
            self.bad(e, "expected NAME CENTERLINE x1 y1 x2 y2 WIDTH w EXTENTS x y ...")
            return
        if not (i_c == 1 and i_c < i_w < i_e):
            self.bad(e, "expected NAME CENTERLINE x1 y1 x2 y2 WIDTH w EXTENTS x y ...")
            return
        cl = self.numbers(e, e.words[i_c + 1:i_w])
        wd = self.numbers(e, e.words[i_w + 1:i_e])
        ex = self.numbers(e, e.words[i_e + 1:])
        if cl is None or wd is None or ex is None:
            return
        if not (self.count(e, cl, (4,), "a CENTERLINE of x1 y1 x2 y2")
                and self.count(e, wd, (1,), "one WIDTH")):
            return
        pts = self.pairs(e, ex, 3)
        if pts is None:
            return
        self.hallways.append(Hallway(_unquote(words[0]), ((cl[0], cl[1]), (cl[2], cl[3])),
                                     wd[0], pts, e.span))

    def build(self) -> Overlay:
        return Overlay(
            self.path, self.area, self.origin, self.heading, self.site, self.scenario,
            tuple(self.places), tuple(self.obstacles), tuple(self.objects),
            tuple(self.walls), tuple(self.boundaries), tuple(self.rooms), tuple(self.areas),
            tuple(self.lines), tuple(self.doors), tuple(self.gaps), tuple(self.hallways),
            tuple(self.files),
        )


# keyword (upper case) -> (canonical keyword, handler name, takes continuation lines)
_KEYWORDS: dict[str, tuple[str, str, bool]] = {
    "MISSION-AREA": ("MISSION-AREA", "e_area", False),
    "ORIGIN": ("ORIGIN", "e_origin", False),
    "HEADING": ("HEADING", "e_heading", False),
    "SITE": ("SITE", "e_site", False),
    "SCENARIO": ("SCENARIO", "e_scenario", False),
    "CONTROL": ("CONTROL", "e_control", False),
    "LOAD-MAP": ("LOAD-MAP", "e_loadmap", False),
    "HEIGHTMAP": ("HEIGHTMAP", "e_heightmap", False),
    "PP": ("PP", "e_pp", True),
    "BP": ("BP", "e_bp", True),
    "ATK": ("ATK", "e_atk", True),
    "OBJ": ("OBJ", "e_obj", True),
    "OBSTACLE": ("OBSTACLE", "e_obstacle", True),
    "OBJECT": ("OBJECT", "e_object", True),
    "WALL": ("WALL", "e_wall", True),
    "BOUNDARY": ("BOUNDARY", "e_boundary", True),
    "ROOM": ("ROOM", "e_room", True),
    "AA": ("AA", "e_aa", True),
    "PL": ("PL", "e_line", True),
    "LDLC": ("LDLC", "e_line", True),
    "AXIS": ("AXIS", "e_axis", True),
    "DOOR": ("DOOR", "e_door", True),
    "GAP": ("GAP", "e_gap", True),
    "HALLWAY": ("HALLWAY", "e_hallway", True),
}


def _number(text: str) -> float | None:
    try:
        v = float(text)
    except ValueError:
        return None
    if v != v or v in (float("inf"), float("-inf")):
        return None
    return v


def _unquote(text: str) -> str:
    if len(text) >= 2 and text[0] == '"' and text[-1] == '"':
        return text[1:-1]
    return text.strip('"')


def _strip_comment(line: str) -> str:
    in_q = False
    for i, ch in enumerate(line):
        if ch == '"':
            in_q = not in_q
        elif ch == "-" and not in_q and line.startswith("--", i):
            return line[:i]
    return line


def parse_overlay(text: str, path: str, diags: Diagnostics) -> Overlay:
    """Parse overlay ``text``; problems go to ``diags`` (the overlay keeps the rest)."""
    b = _Builder(path, diags)
    current: _Entry | None = None
    handlers: dict[str, Callable[[_Entry], None]] = {}

    def finish() -> None:
        nonlocal current
        if current is not None:
            handler = handlers.get(current.keyword)
            if handler is None:
                handler = getattr(b, _KEYWORDS[current.keyword][1])
                handlers[current.keyword] = handler
            if b.geo(current):
                handler(current)
        current = None

    for lineno, raw in enumerate(text.splitlines(), 1):
        line = _strip_comment(raw)
        toks = [(m.group(0), Span(path, lineno, m.start() + 1))
                for m in _TOKEN.finditer(line)]
        if not toks:
            continue
        head, head_span = toks[0]
        if _number(head) is not None:
            if current is not None and _KEYWORDS[current.keyword][2]:
                current.words.extend(toks)
            else:
                diags.error(head_span, codes.OVERLAY_MALFORMED,
                            "numbers outside an entry (a continuation line needs an entry "
                            "that takes coordinates before it)")
            continue
        finish()
        spec = _KEYWORDS.get(head.upper())
        if spec is None:
            diags.warning(head_span, codes.OVERLAY_UNKNOWN,
                          f"unknown overlay entry '{head}' (left out of the world)")
            continue
        current = _Entry(spec[0], head_span, list(toks[1:]))
    finish()
    return b.build()


def read_overlay(path: Path, diags: Diagnostics) -> Overlay | None:
    """Read and parse an overlay file; ``None`` (with a diagnostic) if unreadable."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        diags.error(Span(str(path), 1, 1), codes.OVERLAY_IO,
                    f"cannot read overlay: {exc.strerror or exc}")
        return None
    text = decode_source(data, str(path), diags, codes.OVERLAY_IO, what="overlay")
    if text is None:
        return None
    return parse_overlay(text, str(path), diags)
