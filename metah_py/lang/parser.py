"""textX front end for ``.mh`` files: bytes in, textX tree or located diagnostics out.

For ``.mh`` this module (parsing, syntax errors as located diagnostics) and
:mod:`metah_py.lang.lower` (the tree to the model) are the only places that touch textX
(plus :mod:`metah_py.lang.textx_registration`, which registers the grammar with textX's
CLI); no textX object leaves ``lang/``. The MissionLab readers
(:mod:`metah_py.translate.cnl`, :mod:`metah_py.translate.cdl.parse`) have their own grammars
and boundaries.
"""

from __future__ import annotations

import re
from functools import cache
from typing import TYPE_CHECKING, Any

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span, decode_source
from metah_py.lang.metamodel_cache import load_or_build
from metah_py.lang.source import COMMENT_OR_STRING
from metah_py.lang.textx_boundary import error_position, parse_located, textx_message
from metah_py.resources import grammar

if TYPE_CHECKING:
    from textx import TextXError

# textX itself is imported where a text is parsed (in :func:`metamodel`), not with this
# module: a model loaded from the parse cache (metah_py/lang/parse_cache.py) never needs
# it, and importing textX (with importlib.metadata) is ~0.05 s of a start.

_COMMENT_RULE = re.compile(r"^Comment:.*$", re.MULTILINE)


@cache
def metamodel(*, comments: bool = True) -> Any:
    """The textX metamodel of ``metamodel/metah.tx`` (built once per process).

    ``comments=False`` drops the grammar's ``Comment`` rule: :func:`parse_text` blanks
    comments out beforehand (keeping every offset), which spares Arpeggio a comment
    probe before each token and roughly halves parse time on large models. The
    metamodel registered with textX keeps the rule.
    """
    path = grammar("metah.tx")
    text = path.read_text(encoding="utf-8")
    if not comments:
        text = _COMMENT_RULE.sub("", text)
    from textx import metamodel_from_str

    options = {"autokwd": True, "auto_init_attributes": False, "memoization": False}
    return load_or_build("metah" if comments else "metah-nocomments", text, options,
                         lambda: metamodel_from_str(text, **options))


_GRAMMAR_COMMENT = re.compile(r"/\*.*?\*/|//[^\n]*", re.DOTALL)
_QUOTED_WORD = re.compile(r"'([A-Za-z_][A-Za-z0-9_]*)'")
# a regular expression of words only: /(in|out)\b/, /event\s+data\b/
_WORDS_REGEX = re.compile(r"/((?:[a-z]+|\\s\+|\\b|[()|])+)/")


@cache
def keywords() -> frozenset[str]:
    """The reserved words of ``.mh``: every word the grammar (``metamodel/metah.tx``)
    matches literally (a quoted word, or a word of a regex made only of words). None of
    them may be a name (MH207)."""
    text = _GRAMMAR_COMMENT.sub("", grammar("metah.tx").read_text(encoding="utf-8"))
    words = set(_QUOTED_WORD.findall(text))
    for m in _WORDS_REGEX.finditer(text):
        words.update(re.findall(r"[a-z]+", m.group(1).replace("\\s", " ").replace("\\b", " ")))
    return frozenset(words)


def blank_comments(text: str) -> str:
    """``text`` with every ``-- comment`` replaced by spaces (strings are left alone)."""

    def repl(m: re.Match[str]) -> str:
        return m.group(0) if m.group(1) else " " * len(m.group(0))

    return COMMENT_OR_STRING.sub(repl, text)


def decode(data: bytes, path: str, diags: Diagnostics) -> str | None:
    """UTF-8 text of ``data`` (a leading byte-order mark, as some editors write, is
    dropped), or ``None`` with a located MH102 diagnostic."""
    text = decode_source(data, path, diags, codes.ENCODING)
    return None if text is None else text.removeprefix("\ufeff")


def parse_text(text: str, path: str, diags: Diagnostics) -> Any | None:
    """The textX model of ``text``, or ``None`` with an MH101 diagnostic."""
    return parse_blanked(blank_comments(text), path, diags)


def parse_blanked(blanked: str, path: str, diags: Diagnostics) -> Any | None:
    """:func:`parse_text` of a text whose comments :func:`blank_comments` blanked out."""
    return parse_located(
        metamodel(comments=False), blanked, path, diags, codes.SYNTAX,
        lambda exc: _syntax_message(exc, _found(blanked, *error_position(exc))),
        "input is nested too deeply to parse")


_TOKEN = re.compile(r'[A-Za-z_][A-Za-z0-9_]*|[0-9][0-9.]*|"[^"\n]*"?|=>|->|\.\.|\S')


def _found(text: str, line: int, col: int) -> str:
    """What the text holds at ``line:col``: a word or a symbol, or the end of the file."""
    lines = text.split("\n")
    if line < 1 or line > len(lines):
        return "the end of the file"
    offset = sum(len(ln) + 1 for ln in lines[: line - 1]) + max(col - 1, 0)
    m = _TOKEN.search(text, offset)
    if m is None:
        return "the end of the file"
    return f"'{m.group(0)[:24]}'"


def _syntax_message(exc: TextXError, found: str) -> str:
    expected = getattr(exc, "expected_rules", None)
    if expected:
        names = sorted({_rule_text(r) for r in expected}, key=_rank)
        if "the end of the file" in names and len(names) > 1:
            # at the top level: something other than a declaration
            names = ["a declaration (type, processor, bus, shared data, process, "
                     "application)"] + [
                n for n in names if n not in _TOP_LEVEL]
        shown = ", ".join(names[:6]) + (", ..." if len(names) > 6 else "")
        if len(names) > 1:
            shown = "one of " + shown
        return f"syntax error: expected {shown}, found {found}"
    return "syntax error: " + textx_message(exc)


_TOP_LEVEL = {"'import'", "'type'", "'processor'", "'bus'", "'shared'", "'process'",
              "'application'", "the end of the file"}


def _rank(name: str) -> tuple[int, str]:
    """Symbols first (the usual slip is a missing ';'), then words, then descriptions."""
    if name.startswith("'") and not name[1:2].isalpha():
        return (0, name)
    return (1 if name.startswith("'") else 2, name)


def _rule_text(rule: Any) -> str:
    """A grammar element as users know it: ``';'``, ``'end'``, "a name" (never a rule name
    such as ``Atom``)."""
    named = _RULE_NAMES.get(getattr(rule, "rule_name", "") or "")
    if named:
        return named
    to_match = getattr(rule, "to_match", None)
    if isinstance(to_match, str):
        if rule.__class__.__name__ == "RegExMatch":
            word = to_match.removesuffix("\\b")
            if re.fullmatch(r"[A-Za-z_]+", word):  # a keyword (textX autokwd)
                return "'one of (...)'" if word == "one" else f"'{word}'"
            if to_match in _REGEX_NAMES:
                return _REGEX_NAMES[to_match]
            return "a number" if to_match.startswith("[0-9]") else (
                "a name" if to_match.startswith("[A-Za-z_]") else "a token")
        return f"'{to_match}'"
    if rule.__class__.__name__ == "EndOfFile":
        return "the end of the file"
    return "a token"


_RULE_NAMES = {
    "Name": "a name",
    "NameRef": "a name",
    "VarRef": "a name",
    "Atom": "a value (a time such as '10 ms', a number or a name)",
    "Direction": "'in' or 'out'",
    "PortKind": "'data' or 'event data'",
    "PortRef": "a port 'process.port'",
    "String": "a string in double quotes",
    "EOF": "the end of the file",
    "Quantity": "a number (with a unit)",
    "CmpOp": "a comparison (>=, <=, =, <, >)",
}

_REGEX_NAMES = {
    r"[A-Za-z_][A-Za-z0-9_]*": "a name",
    r"event\s+data\b": "'event data'",
}


def _parser_of(obj: Any) -> Any:
    from textx import get_model

    return getattr(get_model(obj), "_tx_parser", None)


def location(obj: Any, path: str) -> Span:
    """Span of a textX object."""
    tx_parser = _parser_of(obj)
    pos = getattr(obj, "_tx_position", None)
    if tx_parser is None or pos is None:
        return Span(path)
    line, col = tx_parser.pos_to_linecol(pos)
    return Span(path, line, col)


def offset_span(obj: Any, path: str, text: str, needle: str) -> Span:
    """Span of the last occurrence of ``needle`` inside ``obj``'s text (e.g. ``end X``)."""
    tx_parser = _parser_of(obj)
    start = getattr(obj, "_tx_position", None)
    end = getattr(obj, "_tx_position_end", None)
    if tx_parser is None or start is None or end is None:
        return location(obj, path)
    idx = text.rfind(needle, start, end)
    if idx < 0:
        return location(obj, path)
    line, col = tx_parser.pos_to_linecol(idx)
    return Span(path, line, col)
