"""The lowered CDL syntax tree: frozen, slotted dataclasses with source spans.

The textX tree never leaves :mod:`metah_py.translate.cdl.parse`; everything after
parsing (library loading, expansion) works on these classes only. They stay close to
the surface syntax (FORMATS.md §3): keywords are still plain strings here, because the
real CDL lexer is context-sensitive and the meaning of a name is decided by the loader.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from metah_py.diagnostics import Span


@dataclass(frozen=True, slots=True)
class Const:
    """A constant ``{...}`` kept verbatim; ``{^}`` / ``{^TYPE %p}`` are pushed-up forms."""

    text: str
    span: Span

    @property
    def is_up(self) -> bool:
        """True for a pushed-up initializer (``{^...}``, and the unused ``{@^...}``, ``{&...}``)."""
        inner = self.text[1:-1].strip()
        return inner.startswith(("^", "@^", "&"))

    def up_name(self, own: str) -> str:
        """The ``%name`` a pushed-up initializer takes (``own`` for a bare ``{^}``)."""
        inner = self.text[1:-1].strip().lstrip("@&^").strip()
        for word in inner.split():
            if word.startswith("%"):
                return word[1:]
        return own.lstrip("%")


@dataclass(frozen=True, slots=True)
class IfGoto:
    """``if [ ITEMS ] goto STATE``: one FSA transition rule."""

    items: tuple[Item, ...]
    desc: str | None
    state: str
    span: Span


@dataclass(frozen=True, slots=True)
class Link:
    """``LHS = RHS``; ``value`` None means an unconnected (empty) right side."""

    name: str
    index: str | None
    desc: str | None
    value: Const | IfGoto | Agent | None
    span: Span

    @property
    def pushed(self) -> bool:
        """True for a ``%name`` item (a pushed-up parameter setting)."""
        return self.name.startswith("%")


AgentKind = Literal["group", "call", "ref"]


@dataclass(frozen=True, slots=True)
class Agent:
    """An agent expression: a group ``[...]``, a class call ``C(...)`` or a reference."""

    inlines: tuple[str, ...]
    kind: AgentKind
    name: str  # class name (call), referenced name (ref), "" (group)
    items: tuple[Item, ...]
    desc: str | None
    span: Span


Item = Link | Agent


@dataclass(frozen=True, slots=True)
class ParamDecl:
    """One formal parameter of a class: ``[list] [const] TYPE NAME [= {c}]``."""

    name: str
    type: str
    const: bool
    is_list: bool
    group: int  # params of one ``list [ ... ]`` share a group number (>0); 0 = none
    default: str | None
    span: Span


@dataclass(frozen=True, slots=True)
class SlotDecl:
    """A device slot of ``defRobot``: ``actuator base:DRIVE``."""

    kind: str
    slot: str
    cls: str
    span: Span


@dataclass(frozen=True, slots=True)
class Decl:
    """A ``def*`` / ``bindArch`` statement; ``words`` are the raw tokens before ``(``."""

    kw: str
    arch: str | None
    words: tuple[str, ...]
    params: tuple[ParamDecl | SlotDecl, ...] | None
    span: Span


@dataclass(frozen=True, slots=True)
class InstDecl:
    """``instBP|instGroup|instAgent [|d|] NAME from AGENT ;``."""

    kw: str
    desc: str | None
    name: str
    value: Agent
    span: Span


@dataclass(frozen=True, slots=True)
class AgentStmt:
    """A free-standing agent: a library assemblage or the mission's root."""

    agent: Agent
    span: Span


Stmt = Decl | InstDecl | AgentStmt


@dataclass(frozen=True, slots=True)
class CdlFile:
    path: str
    stmts: tuple[Stmt, ...]
