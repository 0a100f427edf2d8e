"""The textX boundary shared by the three front ends (``.mh``, MissionLab CDL and CNL): a
text in, a textX tree or one located diagnostic out.

Every front end parses through :func:`parse_located`, so that the same rules hold for all
of them: textX never reads the file itself (it does when given an empty string), a syntax
error becomes ``path:line:col: error: message [CODE]`` with the front end's own wording,
and input nested too deeply for the parser is an error, not a traceback. What differs
(the code, the wording of the message) is passed in.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

from textx import TextXError

from metah_py.codes import Code
from metah_py.diagnostics import Diagnostics, Span

__all__ = ["error_position", "parse_located", "textx_message"]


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
    try:
        return metamodel.model_from_str(text or "\n", file_name=path)
    except TextXError as exc:
        line, col = error_position(exc, clamp=clamp)
        diags.error(Span(path, line, col), code, message(exc))
    except RecursionError:
        diags.error(Span(path, 1, 1), code, too_deep)
    return None
