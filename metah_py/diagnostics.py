"""Source spans and diagnostics shared by every stage.

Every stage (parsing, lowering, validation, translation) appends to one
:class:`Diagnostics` collector and the caller decides at the end; nothing raises
half-way with a partial picture (mypy's ``Errors``, sqlglot's collect-then-raise).
The single rendering is ``path:line:col: severity: message [CODE]``.
"""

from __future__ import annotations

from collections.abc import Iterable, Iterator
from dataclasses import dataclass, field
from enum import StrEnum

from metah_py.codes import Code


class Severity(StrEnum):
    ERROR = "error"
    WARNING = "warning"
    NOTE = "note"


@dataclass(frozen=True, slots=True, order=True)
class Span:
    """A position in a source file; ``line`` and ``col`` are 1-based (0 = unknown)."""

    path: str
    line: int = 0
    col: int = 0

    def __str__(self) -> str:
        if self.line <= 0:
            return self.path
        return f"{self.path}:{self.line}:{self.col or 1}"


NO_SPAN = Span("<unknown>")


@dataclass(frozen=True, slots=True)
class Diagnostic:
    span: Span
    severity: Severity
    code: str
    message: str

    def render(self) -> str:
        return f"{self.span}: {self.severity.value}: {self.message} [{self.code}]"

    def to_json(self) -> dict[str, object]:
        return {
            "path": self.span.path,
            "line": self.span.line,
            "col": self.span.col,
            "severity": self.severity.value,
            "code": self.code,
            "message": self.message,
        }


@dataclass
class Diagnostics:
    """An ordered collector of diagnostics."""

    items: list[Diagnostic] = field(default_factory=list)

    def error(self, span: Span, code: Code, message: str) -> None:
        """Add a error ``code`` (from :mod:`metah_py.codes`, the one registry) at ``span``."""
        self.items.append(Diagnostic(span, Severity.ERROR, code.code, message))

    def warning(self, span: Span, code: Code, message: str) -> None:
        """Add a warning ``code`` (from :mod:`metah_py.codes`, the one registry) at ``span``."""
        self.items.append(Diagnostic(span, Severity.WARNING, code.code, message))

    def note(self, span: Span, code: Code, message: str) -> None:
        """Add a note ``code`` (from :mod:`metah_py.codes`, the one registry) at ``span``."""
        self.items.append(Diagnostic(span, Severity.NOTE, code.code, message))

    def extend(self, diags: Iterable[Diagnostic]) -> None:
        self.items.extend(diags)

    def __iter__(self) -> Iterator[Diagnostic]:
        return iter(self.items)

    def __len__(self) -> int:
        return len(self.items)

    @property
    def errors(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity is Severity.ERROR]

    @property
    def warnings(self) -> list[Diagnostic]:
        return [d for d in self.items if d.severity is Severity.WARNING]

    @property
    def has_errors(self) -> bool:
        return any(d.severity is Severity.ERROR for d in self.items)

    def sorted(self) -> list[Diagnostic]:
        """Diagnostics in source order (stable for equal positions)."""
        return sorted(self.items, key=lambda d: (d.span.path, d.span.line, d.span.col))


class DiagnosticError(Exception):
    """Raised once at the end of a stage that found errors; carries all of them."""

    def __init__(self, diagnostics: Iterable[Diagnostic]) -> None:
        self.diagnostics = list(diagnostics)
        super().__init__("\n".join(d.render() for d in self.diagnostics))


def decode_source(data: bytes, path: str, diags: Diagnostics, code: Code,
                  binary_code: Code | None = None, what: str = "file") -> str | None:
    """UTF-8 text of a source file, or ``None`` with one located diagnostic: ``code`` for
    bytes that are not UTF-8, ``binary_code`` (default ``code``) for a NUL character."""
    try:
        text = data.decode("utf-8")
    except UnicodeDecodeError as exc:
        line = data.count(b"\n", 0, exc.start) + 1
        col = exc.start - (data.rfind(b"\n", 0, exc.start) + 1) + 1
        diags.error(Span(path, line, col), code,
                    f"{what} is not UTF-8 text (byte 0x{data[exc.start]:02x} at offset "
                    f"{exc.start})")
        return None
    nul = text.find("\x00")
    if nul >= 0:
        line = text.count("\n", 0, nul) + 1
        col = nul - (text.rfind("\n", 0, nul) + 1) + 1
        diags.error(Span(path, line, col), binary_code or code,
                    f"{what} holds binary data (a NUL character)")
        return None
    return text


def did_you_mean(word: str, candidates: Iterable[str]) -> str:
    """``"; did you mean 'period'?"`` for the candidate closest to a misspelt ``word``
    (``""`` when none is close): appended to messages about unknown names."""
    import difflib  # imported here: most runs never suggest a name

    close = difflib.get_close_matches(word, sorted(set(candidates)), n=1, cutoff=0.75)
    return f"; did you mean '{close[0]}'?" if close else ""


def render_text(diags: Iterable[Diagnostic]) -> str:
    return "".join(d.render() + "\n" for d in diags)


def render_json(diags: Iterable[Diagnostic]) -> str:
    import json

    return json.dumps([d.to_json() for d in diags], indent=2)
