"""The Jinja2 environments of the generators (one place; ENGINEERING.md §1).

* DOT templates (``generators/graphviz/``): every ``{{ value }}`` that is a plain ``str``
  is emitted as a quoted, escaped DOT string by the environment's ``finalize`` hook, so a
  name from a model can never close a string or inject DOT statements, whatever the
  template does. Text that is DOT syntax on purpose (attribute lists the generator
  built from constants) is wrapped in :class:`Raw`. Integers pass through.
* HTML templates (``generators/report/``): autoescape on; SVG produced by Graphviz or
  the Gantt writer is inserted as :class:`markupsafe.Markup`.
* Python templates (``generators/runtime/``): every ``{{ value }}`` is emitted as a Python
  literal by ``finalize`` (a ``str`` becomes its ``repr``, so a model's text can never end
  a string or add code); identifiers go through the ``ident`` filter, which refuses
  anything but ``[A-Za-z_][A-Za-z0-9_]*`` that is not a keyword; code the generator built
  from constants is wrapped in :class:`Raw`.

Both use ``StrictUndefined`` (a typo in a template is an error, not an empty string) and
``keep_trailing_newline``.
"""

from __future__ import annotations

import re
from functools import cache
from typing import Any

import jinja2

from metah_py.resources import template_dir

__all__ = ["HtmlLabel", "Raw", "dot_attrs", "dot_environment", "dot_quote", "html_environment",
           "html_text", "py_ident", "python_environment"]


class Raw(str):
    """DOT text emitted verbatim (built by the generator from constants, never from a
    model)."""

    __slots__ = ()


class HtmlLabel(str):
    """A Graphviz HTML-like label (``<...>``) built by the generator from constants only
    (the legends); emitted between angle brackets instead of quotes. Model text must be
    passed through :func:`html_text` before it goes into one."""

    __slots__ = ()


def html_text(text: str) -> str:
    """``text`` escaped for a Graphviz HTML-like label."""
    return (text.replace("&", "&amp;").replace("<", "&lt;").replace(">", "&gt;")
            .replace('"', "&quot;"))


_PLAIN = re.compile(r'[^\x00-\x1f\x7f\\"]*')
_DOT_QUOTE = {**{c: None for c in range(0x20)}, 0x7F: None,
              ord("\\"): "\\\\", ord('"'): '\\"', ord("\n"): "\\n"}


def dot_quote(text: str) -> str:
    """``text`` as a DOT double-quoted string.

    Backslashes are doubled (so ``\\N`` or ``\\G`` in a name stay literal instead of
    becoming Graphviz label escapes), double quotes escaped, and line breaks become
    DOT's centred ``\\n``; other control characters are dropped. The result is a single
    token that ends where it should. (One ``str.translate``: a per-character loop here
    was most of ``gen dot``'s time on a big team model.)
    """
    if _PLAIN.fullmatch(text):
        return '"' + text + '"'
    return '"' + text.translate(_DOT_QUOTE) + '"'


def dot_attrs(**attrs: str | int | float | None) -> Raw:
    """`` [key="value", ...]`` (leading space; empty without attributes), every value
    quoted (an :class:`HtmlLabel` in angle brackets), ``None`` values skipped, keys
    sorted for deterministic output."""
    parts = []
    for key in sorted(attrs):
        value = attrs[key]
        if value is None:
            continue
        if isinstance(value, HtmlLabel):
            parts.append(f"{key}=<{value}>")
            continue
        if isinstance(value, bool):
            value = "true" if value else "false"
        parts.append(f"{key}={dot_quote(str(value))}")
    return Raw(" [" + ", ".join(parts) + "]") if parts else Raw("")


def _dot_finalize(value: Any) -> Any:
    if isinstance(value, Raw):
        return str(value)
    if isinstance(value, bool):
        raise TypeError("booleans have no DOT form; convert them in the generator")
    if isinstance(value, int):
        return str(value)
    if isinstance(value, str):
        return dot_quote(value)
    raise TypeError(f"cannot emit {type(value).__name__} into DOT")


_KEY = re.compile(r"[A-Za-z_][A-Za-z0-9_]*\Z")


def _attrs_key(key: str) -> Raw:
    """An attribute name: a plain identifier (they come from the generator, never from a
    model; anything else is a bug)."""
    if not _KEY.match(key):
        raise ValueError(f"not a DOT attribute name: {key!r}")
    return Raw(key)


def _attrs_filter(attrs: dict[str, str | int | float | None]) -> Raw:
    for key in attrs:
        _attrs_key(key)
    return dot_attrs(**attrs)


def _printable(text: str) -> str:
    """``text`` without control characters (nothing can end a comment line early)."""
    return "".join(ch for ch in str(text) if ch >= " " and ch != "\x7f")


def _comment(line: str) -> Raw:
    """A ``//`` comment line; control characters are dropped so nothing escapes it."""
    return Raw("// " + _printable(line))


def _verbatim(text: str) -> Raw:
    """Output of a template macro (already DOT), emitted as is (final newlines dropped:
    the template places line breaks)."""
    return Raw(text.rstrip("\n"))


def _environment(kind: str, finalize: Any, filters: dict[str, Any]) -> jinja2.Environment:
    """A code-emitting environment (no HTML escaping; ``finalize`` makes every value safe
    for the target language)."""
    env = jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir(kind))),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=False,
        finalize=finalize,
    )
    env.filters.update(filters)
    return env


@cache
def dot_environment() -> jinja2.Environment:
    return _environment("graphviz", _dot_finalize, {
        "attrs": _attrs_filter, "attrs_key": _attrs_key, "comment": _comment,
        "verbatim": _verbatim})


@cache
def html_environment() -> jinja2.Environment:
    return jinja2.Environment(
        loader=jinja2.FileSystemLoader(str(template_dir("report"))),
        undefined=jinja2.StrictUndefined,
        keep_trailing_newline=True,
        trim_blocks=True,
        lstrip_blocks=True,
        autoescape=True,
    )


def _py_finalize(value: Any) -> Any:
    if isinstance(value, Raw):
        return str(value)
    if value is None or isinstance(value, bool | int):
        return repr(value)
    if isinstance(value, str):
        return repr(value)
    raise TypeError(f"cannot emit {type(value).__name__} into Python")


def py_ident(name: str) -> Raw:
    """``name`` as a Python identifier (a keyword gets a trailing ``_``); anything that is
    not an identifier is refused (a bug: model names are identifiers by the grammar)."""
    import keyword

    if not _KEY.match(name):
        raise ValueError(f"not a Python identifier: {name!r}")
    if keyword.iskeyword(name) or keyword.issoftkeyword(name):
        name += "_"
    return Raw(name)


def _py_ns(value: int | None) -> Raw:
    """An integer of nanoseconds with digit groups (``100_000_000``), or ``None``."""
    if value is None:
        return Raw("None")
    if isinstance(value, bool) or not isinstance(value, int):
        raise TypeError(f"not an integer: {value!r}")
    return Raw(f"{value:_}")


def _py_comment(text: str) -> Raw:
    """Text for a ``#`` comment or a docstring line (model names and times only):
    control characters dropped so nothing escapes the line."""
    return Raw(_printable(text))


@cache
def python_environment() -> jinja2.Environment:
    return _environment("runtime", _py_finalize, {
        "ident": py_ident, "ns": _py_ns, "comment": _py_comment, "time": _py_time})


def _py_time(value: int) -> Raw:
    """A time for a comment or docstring (``100 ms``)."""
    from metah_py.lang.times import format_time

    return Raw(format_time(int(value)))
