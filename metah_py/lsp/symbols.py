"""Names in ``.mh`` text, with exact positions: what the language server navigates.

A lexical scanner, independent of the parser on purpose: an editor asks about text that
is being typed and is often not parseable, and go-to-definition, references and
completion must keep working then. It knows the shape of the language
(``metamodel/metah.tx``) well enough to tell definitions from references and which
process a ``p.port`` belongs to. The parser and the validator stay the judges of what
is correct (the server's diagnostics come from them).

Positions are 0-based ``(line, column)`` in characters of the line (the server converts
columns to the UTF-16 units of the protocol).
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field

from metah_py.lang.parser import keywords
from metah_py.lang.source import COMMENT_OR_STRING

# Kinds of named things; a symbol is identified by (kind, container, name): a port or a
# node belongs to its process, a mode (or flow, choice ...) to its application.
TYPE, PROCESSOR, PROCESS, APPLICATION = "type", "processor", "process", "application"
MODE, PORT, NODE, FLOW = "mode", "port", "node", "flow"
CHOICE, OPTION, CONSTANT, PARAMETER, CONSTRAINT = (
    "choice", "option", "constant", "parameter", "constraint")
IMPORT = "import"

_TOKEN = re.compile(
    r'(?P<str>"[^"\n]*"?)'
    r"|(?P<num>[-+]?(?:[0-9]+(?:\.(?!\.)[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?)"
    r"|(?P<id>[A-Za-z_][A-Za-z0-9_]*)"
    r"|(?P<op>=>|->|\.\.|>=|<=|==|\S)"
)

# Attribute keys and values by where they are written (lang/lower.py is the judge).
PROCESSOR_KEYS = ("scheduling", "context_switch", "dispatch_overhead")
PROCESS_KEYS = ("period", "deadline", "offset", "jitter", "execution_time", "nodes",
                "priority", "criticality", "implementation", "on_overrun", "on_miss",
                "released_by")
PORT_KEYS = ("queue_size", "overflow")
CONNECTION_KEYS = ("timing", "queue_size", "overflow", "transfer_time")
FLOW_KEYS = ("latency", "age")
NODE_KEYS = ("implementation",)
UNITS = ("ns", "us", "ms", "s")
KEYWORDS: tuple[str, ...] = tuple(sorted(keywords()))
"""The reserved words, derived from the grammar (``lang.parser.keywords``), not copied."""


@dataclass(frozen=True, slots=True)
class Token:
    kind: str  # "str" | "num" | "id" | "op"
    text: str
    line: int
    col: int

    @property
    def end(self) -> int:
        return self.col + len(self.text)


@dataclass(frozen=True, slots=True)
class Occurrence:
    """One written name: a definition (``is_def``) or a reference to one."""

    kind: str
    name: str
    container: str
    line: int
    col: int
    is_def: bool

    @property
    def key(self) -> tuple[str, str, str]:
        return (self.kind, self.container, self.name)

    @property
    def end(self) -> int:
        return self.col + len(self.name)

    def covers(self, line: int, col: int) -> bool:
        return self.line == line and self.col <= col <= self.end


@dataclass(frozen=True, slots=True)
class ConnectionOcc:
    """A written connection ``a.x -> b.y`` (from ``a`` to the end of ``y``)."""

    src_process: str
    src_port: str
    dst_process: str
    dst_port: str
    application: str
    line: int
    col: int
    end_line: int
    end_col: int

    def covers(self, line: int, col: int) -> bool:
        return (self.line, self.col) <= (line, col) <= (self.end_line, self.end_col)


@dataclass
class Context:
    """Where a position is, for completion: the construct it is inside and what precedes."""

    construct: str = "top"  # top | processor | process | ports | attributes | application
    #                          | mode | option | choice
    process: str = ""
    application: str = ""
    clause: str = ""  # the application clause being written: processes, connections, on ...
    depth: int = 0  # parentheses or braces open in the current attribute or clause
    in_nodes: bool = False  # inside ``nodes => ( ... )``
    in_braces: str = ""  # inside ``{ ... }`` of a port / connection / flow / node
    prev: tuple[Token, ...] = ()  # the last few tokens before the position


@dataclass
class Index:
    """Every name written in one file, and the imports it names."""

    path: str
    occurrences: list[Occurrence] = field(default_factory=list)
    connections: list[ConnectionOcc] = field(default_factory=list)
    imports: list[tuple[str, int, int, int]] = field(default_factory=list)
    """``(imported path, line, col, end col)`` of every ``import "...";``."""

    def at(self, line: int, col: int) -> Occurrence | None:
        for occ in self.occurrences:
            if occ.covers(line, col):
                return occ
        return None

    def connection_at(self, line: int, col: int) -> ConnectionOcc | None:
        for c in self.connections:
            if c.covers(line, col):
                return c
        return None

    def definitions(self) -> list[Occurrence]:
        return [o for o in self.occurrences if o.is_def]


def blank_comments(text: str) -> str:
    """``text`` with comments replaced by spaces (positions kept)."""
    return COMMENT_OR_STRING.sub(
        lambda m: m.group(0) if m.group(1) else " " * len(m.group(0)), text)


def tokens(text: str) -> list[Token]:
    out: list[Token] = []
    for n, line in enumerate(blank_comments(text).split("\n")):
        for m in _TOKEN.finditer(line):
            kind = m.lastgroup or "op"
            out.append(Token(kind, m.group(0), n, m.start()))
    return out


class _Scanner:
    """One pass over the tokens, keeping the construct stack of :class:`Context`."""

    def __init__(self, path: str, toks: list[Token]) -> None:
        self.index = Index(path)
        self.toks = toks
        self.i = 0
        self.stack: list[tuple[str, str]] = []  # (kind, name) of the open constructs
        self.ctx = Context()
        self.attributes = False  # inside the ``attributes`` section of a process
        self.loose: list[Token] = []  # names in expressions: constants or parameters

    # -- helpers ---------------------------------------------------------------------
    def tok(self, k: int = 0) -> Token | None:
        j = self.i + k
        return self.toks[j] if 0 <= j < len(self.toks) else None

    def text(self, k: int = 0) -> str:
        t = self.tok(k)
        return t.text if t is not None else ""

    def is_id(self, k: int = 0) -> bool:
        t = self.tok(k)
        return t is not None and t.kind == "id"

    def add(self, kind: str, t: Token, container: str, is_def: bool) -> None:
        self.index.occurrences.append(
            Occurrence(kind, t.text, container, t.line, t.col, is_def))

    def app(self) -> str:
        for kind, name in reversed(self.stack):
            if kind == APPLICATION:
                return name
        return ""

    def process(self) -> str:
        return self.stack[-1][1] if self.stack and self.stack[-1][0] == PROCESS else ""

    def container(self, kind: str) -> str:
        return self.app() if kind in (MODE, FLOW, CHOICE, OPTION, CONSTANT, PARAMETER,
                                      CONSTRAINT) else ""

    # -- the pass --------------------------------------------------------------------
    def run(self, stop: tuple[int, int] | None = None) -> None:
        if stop is not None:  # what is written before the position, nothing after it
            self.toks = [t for t in self.toks if (t.line, t.col) < stop]
        while self.i < len(self.toks):
            self.step(self.toks[self.i])
        self.ctx.construct = self.stack[-1][0] if self.stack else "top"
        if self.ctx.construct == PROCESS:
            self.ctx.construct = "attributes" if self.attributes else "ports"
        self.ctx.process = self.process()
        self.ctx.application = self.app()
        lo = self.i - 4 if self.i >= 4 else 0
        self.ctx.prev = tuple(self.toks[lo:self.i])

    def step(self, t: Token) -> None:
        w = t.text if t.kind == "id" else ""
        ctx = self.ctx
        if t.kind == "op":
            self.punct(t)
            return
        if w == "import" and self.tok(1) is not None and self.text(1).startswith('"'):
            s = self.toks[self.i + 1]
            self.index.imports.append((s.text.strip('"'), s.line, s.col, s.end))
            self.i += 2
            return
        if w == "end" and self.is_id(1):
            name_tok = self.toks[self.i + 1]
            if self.stack:
                kind, name = self.stack.pop()
                if name_tok.text == name:
                    self.add(kind, name_tok, self.container(kind), False)
            self.attributes = False
            ctx.clause, ctx.depth, ctx.in_nodes, ctx.in_braces = "", 0, False, ""
            self.i += 2
            return
        decl = {"type": TYPE, "processor": PROCESSOR, "process": PROCESS,
                "application": APPLICATION, "mode": MODE, "choice": CHOICE,
                "option": OPTION}.get(w)
        if decl is not None and self.is_id(1) and ctx.depth == 0 and not ctx.in_braces:
            name_tok = self.toks[self.i + 1]
            self.add(decl, name_tok, self.container(decl), True)
            if decl != TYPE:
                self.stack.append((decl, name_tok.text))
                self.attributes = False
                ctx.clause = ""
            self.i += 2
            return
        if w in ("flow", "constant", "parameter", "constraint") and self.is_id(1) \
                and self.app() and ctx.depth == 0:
            kind = {"flow": FLOW, "constant": CONSTANT, "parameter": PARAMETER,
                    "constraint": CONSTRAINT}[w]
            self.add(kind, self.toks[self.i + 1], self.app(), True)
            if kind != FLOW:
                ctx.clause = "expression"
            self.i += 2
            return
        if w == "attributes" and self.process():
            self.attributes = True
            self.i += 1
            return
        in_app = bool(self.app())
        if in_app and ctx.depth == 0 and not ctx.in_braces and w in (
                "processes", "connections", "on", "modes", "nodes", "flows", "harmonic",
                "apart"):
            ctx.clause = w
            self.i += 1
            return
        if t.kind == "id" and self.text(1) == "." and self.is_id(2):
            self.dotted(t)
            return
        if t.kind == "id" and self.text(1) == "=>":
            self.key(t)
            return
        if t.kind == "id" and self.process() and not self.attributes and not ctx.in_braces \
                and self.text(1) == ":":
            self.port_decl(t)
            return
        if t.kind == "id" and in_app:
            if ctx.clause == "processes" or (ctx.clause in ("on", "harmonic", "apart")
                                             and ctx.depth > 0):
                self.add(PROCESS, t, "", False)
            elif ctx.clause == "on" and ctx.depth == 0:
                self.add(PROCESSOR, t, "", False)
            elif ctx.clause == "expression":
                self.loose.append(t)
        self.i += 1

    def punct(self, t: Token) -> None:
        ctx = self.ctx
        if t.text in "({":
            ctx.depth += 1
            if t.text == "{" and not ctx.in_braces:
                ctx.in_braces = self.brace_owner()
        elif t.text in ")}":
            ctx.depth = max(ctx.depth - 1, 0)
            if ctx.depth == 0:
                ctx.in_nodes = False
                ctx.in_braces = ""
            elif t.text == "}" and ctx.in_nodes:
                ctx.in_braces = ""
        elif t.text == ";" and ctx.depth == 0:
            if ctx.clause in ("processes", "on", "harmonic", "apart", "expression", "nodes"):
                ctx.clause = ""
            ctx.in_braces = ""
        self.i += 1

    def brace_owner(self) -> str:
        """What a ``{`` opens: the properties of a port, connection, flow or node."""
        if self.ctx.in_nodes:
            return "node"
        if self.process() and not self.attributes:
            return "port"
        if self.ctx.clause == "flows":
            return "flow"
        if self.ctx.clause == "connections":
            return "connection"
        return "other"

    def key(self, t: Token) -> None:
        ctx = self.ctx
        if ctx.in_nodes and not ctx.in_braces and ctx.depth == 1 and self.process():
            self.add(NODE, t, self.process(), True)
        elif t.text == "nodes" and self.process() and ctx.depth == 0 \
                and self.text(2) == "(":
            ctx.in_nodes = True
        self.i += 2

    def port_decl(self, t: Token) -> None:
        proc = self.process()
        self.add(PORT, t, proc, True)
        j = self.i + 2
        while j < len(self.toks) and self.toks[j].text in ("in", "out", "data", "event"):
            j += 1
        if j < len(self.toks) and self.toks[j].kind == "id" and j > self.i + 2:
            self.add(TYPE, self.toks[j], "", False)
            j += 1
        self.i = j

    def dotted(self, t: Token) -> None:
        """``process.port`` (connections, flows), ``process.node`` (mode and option
        ``nodes``) or ``process.attribute`` (constraints)."""
        member = self.toks[self.i + 2]
        ctx = self.ctx
        self.add(PROCESS, t, "", False)
        if ctx.clause == "nodes":
            self.add(NODE, member, t.text, False)
        elif ctx.clause in ("connections", "flows"):
            self.add(PORT, member, t.text, False)
            if self.text(3) == "->" and self.is_id(4) and self.text(5) == "." \
                    and self.is_id(6) and ctx.clause == "connections":
                dst, dport = self.toks[self.i + 4], self.toks[self.i + 6]
                self.add(PROCESS, dst, "", False)
                self.add(PORT, dport, dst.text, False)
                self.index.connections.append(ConnectionOcc(
                    t.text, member.text, dst.text, dport.text, self.app(),
                    t.line, t.col, dport.line, dport.end))
                self.i += 7
                return
        self.i += 3


def scan(text: str, path: str = "") -> Index:
    """The names of ``text`` (written in file ``path``)."""
    s = _Scanner(path, tokens(text))
    s.run()
    consts = {(o.container, o.name): o.kind for o in s.index.occurrences
              if o.kind in (CONSTANT, PARAMETER)}
    for t in s.loose:
        for (app, name), kind in consts.items():
            if name == t.text:
                s.index.occurrences.append(Occurrence(kind, t.text, app, t.line, t.col, False))
                break
    s.index.occurrences.sort(key=lambda o: (o.line, o.col))
    return s.index


def context_at(text: str, line: int, col: int) -> Context:
    """The construct and preceding tokens at a position (for completion)."""
    s = _Scanner("", tokens(text))
    s.run(stop=(line, col))
    return s.ctx


def word_at(text: str, line: int, col: int) -> tuple[int, int] | None:
    """Start and end column of the word (name, number with unit, string) at a position."""
    lines = text.split("\n")
    if not 0 <= line < len(lines):
        return None
    for m in _TOKEN.finditer(lines[line]):
        if m.start() <= col < m.end() or (m.end() == col and m.lastgroup == "id"):
            return m.start(), m.end()
    return None
