"""What the model does not keep of a source file: comments, blank lines, construct extents.

``metah fmt`` prints a :class:`~metah_py.model.System` and weaves the comments of the
file back in (:mod:`metah_py.lang.printer`). For that it needs, per file, a
:class:`Layout`: every ``-- comment`` with its position, which lines are blank, and the
extent (start and end position) of every construct the parser built, so that a comment
can be placed relative to the constructs the model remembers by their start span.

Only ``metah fmt`` builds a layout (:func:`metah_py.lang.load_with_layout`); ``check``
and the analyses never pay for it.
"""

from __future__ import annotations

import bisect
import re
from dataclasses import dataclass, field
from typing import Any

Pos = tuple[int, int]
"""A 1-based ``(line, col)`` position."""

# A comment runs from ``--`` to the end of the line; a string (no newline, no escapes)
# may hold ``--``. The parser blanks comments with the same expression.
COMMENT_OR_STRING = re.compile(r'("[^"\n]*")|--[^\n]*')


@dataclass(frozen=True, slots=True)
class Comment:
    """One ``-- text`` comment: ``text`` is verbatim from ``--`` on, trailing blanks cut.

    ``trailing``: code precedes it on its line. ``blank_before``: an own-line comment
    with a blank line right above it."""

    line: int
    col: int
    text: str
    trailing: bool
    blank_before: bool = False

    @property
    def pos(self) -> Pos:
        return (self.line, self.col)


@dataclass
class Layout:
    """The comments, blank lines and construct extents of one source file."""

    path: str
    comments: list[Comment] = field(default_factory=list)
    blank_lines: frozenset[int] = frozenset()
    lines: list[str] = field(default_factory=list)
    # start position of a parsed construct -> its end position (just past its last char)
    extents: dict[Pos, Pos] = field(default_factory=dict)
    _starts: list[Pos] | None = field(default=None, repr=False)

    def end_of(self, start: Pos) -> Pos:
        return self.extents.get(start, start)

    def find_word(self, word: str, after: Pos, before: Pos) -> Pos | None:
        """The last ``word`` (a keyword, outside comments) strictly between two positions."""
        pattern = re.compile(rf"\b{re.escape(word)}\b")
        for line in range(min(before[0], len(self.lines)), max(after[0], 1) - 1, -1):
            text = self.lines[line - 1]
            cut = next((c.col - 1 for c in self.comments if c.line == line), len(text))
            for m in reversed(list(pattern.finditer(text, 0, cut))):
                pos = (line, m.start() + 1)
                if after < pos < before:
                    return pos
        return None

    def outer_start(self, anchor: Pos, after: Pos) -> Pos:
        """Where the construct at ``anchor`` really starts: the first start, later than
        ``after``, of a parsed construct that encloses ``anchor`` (``processes a, b;`` is
        anchored at ``a`` but starts at its keyword)."""
        if self._starts is None:
            self._starts = sorted(self.extents)
        lo = bisect.bisect_right(self._starts, after)
        hi = bisect.bisect_right(self._starts, anchor)
        for start in self._starts[lo:hi]:
            if self.extents[start] > anchor:
                return start
        return anchor

    def blank_before(self, pos: Pos) -> bool:
        """Whatever starts at ``pos`` is the first thing on its line, and a blank line is
        right above it."""
        line, col = pos
        if line - 1 not in self.blank_lines or line > len(self.lines):
            return False
        return not self.lines[line - 1][: col - 1].strip()


def scan(text: str, path: str) -> Layout:
    """Comments and blank lines of ``text`` (extents are added by :func:`add_extents`)."""
    starts = line_starts(text)
    lines = text.split("\n")
    blank = frozenset(i for i, s in enumerate(lines, 1) if not s.strip())
    comments: list[Comment] = []
    for m in COMMENT_OR_STRING.finditer(text):
        if m.group(1):
            continue
        line = bisect.bisect_right(starts, m.start())
        col = m.start() - starts[line - 1] + 1
        before = text[starts[line - 1]:m.start()]
        trailing = bool(before.strip())
        comments.append(Comment(line, col, m.group(0).rstrip(), trailing,
                                not trailing and (line - 1) in blank))
    return Layout(path, comments, blank, lines)


def line_starts(text: str) -> list[int]:
    return [0] + [m.end() for m in re.finditer("\n", text)]


def add_extents(layout: Layout, tree: Any, text: str) -> None:
    """Record the extent of every textX object of ``tree`` (parsed from ``text``)."""
    from textx import get_children

    starts = line_starts(text)

    def pos(offset: int) -> Pos:
        line = bisect.bisect_right(starts, offset)
        return (line, offset - starts[line - 1] + 1)

    if not hasattr(tree, "_tx_position"):
        return
    for obj in get_children(lambda _: True, tree):
        if obj is tree:  # the file itself starts where its first declaration does
            continue
        start = getattr(obj, "_tx_position", None)
        end = getattr(obj, "_tx_position_end", None)
        if start is None or end is None:
            continue
        key, value = pos(start), pos(end)
        if value > layout.extents.get(key, key):
            layout.extents[key] = value
    layout._starts = None
