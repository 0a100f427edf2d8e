"""The textX boundary shared by the three front ends (``.mh``, MissionLab CDL and CNL): a
text in, a textX tree or one located diagnostic out.

Every front end parses through :func:`parse_located`, so that the same rules hold for all
of them: textX never reads the file itself (it does when given an empty string), a syntax
error becomes ``path:line:col: error: message [CODE]`` with the front end's own wording,
and input nested too deeply for the parser is an error, not a traceback. What differs
(the code, the wording of the message) is passed in.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from typing import TYPE_CHECKING, Any, Generic, TypeVar

from metah_py.codes import Code
from metah_py.diagnostics import Diagnostics, Span

if TYPE_CHECKING:
    from textx import TextXError

__all__ = ["RULE_TABLES", "RuleTable", "error_position", "parse_located", "rule_name",
           "textx_message"]


def error_position(exc: TextXError, *, clamp: bool = False) -> tuple[int, int]:
    """``(line, col)`` of a textX error (``clamp``: at least ``1:1``)."""
    line = int(getattr(exc, "line", 0) or 0)
    col = int(getattr(exc, "col", 0) or 0)
    return (max(line, 1), max(col, 1)) if clamp else (line, col)


def textx_message(exc: TextXError) -> str:
    """textX's own message without its "at position" suffix (the span says where)."""
    return str(getattr(exc, "message", exc)).split(" at position")[0].strip()


def parse_located(metamodel: Any, text: str, path: str, diags: Diagnostics, code: Code,
                  message: Callable[[TextXError], str], too_deep: str, *,
                  clamp: bool = False) -> Any | None:
    """``metamodel.model_from_str(text)`` reported as ``path``, or ``None`` with one
    ``code`` diagnostic at the error's position (``message(exc)`` says what is wrong;
    ``too_deep`` when the input is nested beyond the parser's recursion limit)."""
    from textx import TextXError  # here: importing the front ends must not import textX

    try:
        return metamodel.model_from_str(text or "\n", file_name=path)
    except TextXError as exc:
        line, col = error_position(exc, clamp=clamp)
        diags.error(Span(path, line, col), code, message(exc))
    except RecursionError:
        diags.error(Span(path, 1, 1), code, too_deep)
    return None


# --------------------------------------------------------------------------- dispatch

H = TypeVar("H")


def rule_name(obj: Any) -> str:
    """The grammar rule that made a textX object (textX names its class after the rule)."""
    return type(obj).__name__


class RuleTable(Generic[H]):
    """What a front end does with each alternative of one choice rule of its grammar.

    ``RuleTable("metah.tx", "AppItem", {"ProcessesClause": ..., ...}, rest=("Prop",))``
    maps the concrete rules under ``AppItem`` to handlers; ``rest`` names the alternatives
    the caller handles elsewhere (or on purpose not at all). Every table is registered in
    :data:`RULE_TABLES`, and tests/lang/test_rule_tables.py checks each against its
    grammar: the handled and ``rest`` rules together are exactly the rule's alternatives.
    So a rule added to, renamed in or removed from a grammar cannot silently fall through a
    front end's dispatch, which is what comparing class-name strings in ``if`` chains
    allowed.
    """

    def __init__(self, grammar: str, rule: str, handlers: Mapping[str, H],
                 rest: tuple[str, ...] = ()) -> None:
        self.grammar = grammar
        self.rule = rule
        self.handlers: dict[str, H] = dict(handlers)
        self.rest = frozenset(rest)
        RULE_TABLES.append(self)

    def get(self, obj: Any) -> H | None:
        """The handler of ``obj``'s rule, or ``None`` for a ``rest`` rule."""
        kind = rule_name(obj)
        handler = self.handlers.get(kind)
        if handler is None and kind not in self.rest:
            raise KeyError(f"{self.grammar}: no handler for {self.rule} alternative {kind}")
        return handler

    def __getitem__(self, obj: Any) -> H:
        handler = self.get(obj)
        if handler is None:
            raise KeyError(f"{self.grammar}: {rule_name(obj)} is not handled here")
        return handler


RULE_TABLES: list[RuleTable[Any]] = []
"""Every front end's dispatch tables (filled as the front ends are imported)."""
