"""CNL front end: per-robot network files and procedure library files (FORMATS.md §7).

A CNL file mixes a small declarative language (``modulename``, ``module``, procedure
signatures, ``node ... nend``) with raw C++ code sections (``once``, ``header``,
``body``) that no grammar can parse. So reading is three steps:

1. :func:`prescan` walks the text line by line, finds every procedure, keeps its
   signature and section keyword lines, stores its raw C++ lines aside and blanks them
   in the text (line numbers stay exact). An unterminated procedure is reported here.
2. textX (``metamodel/cnl.tx``) parses the masked text.
3. Lowering turns the textX tree into :class:`~metah_py.translate.network.Network` or a
   :class:`ProcedureIndex`; the textX tree never leaves this module.

FSA nodes are nodes whose procedure is defined in the file with the list inputs
``society`` and ``triggers``. Their states and rules are recovered from the generated
code when it has the form documented in ``docs/mlab2mh.md`` ("FSA code"); otherwise
the node stays a plain node and an ML308 warning says so.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, field
from functools import cache
from pathlib import Path
from typing import Any

from textx import TextXError, metamodel_from_file

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span, decode_source
from metah_py.lang.textx_boundary import RuleTable, parse_located, textx_message
from metah_py.resources import grammar
from metah_py.translate.network import (
    Fsa,
    FsaRule,
    FsaState,
    Link,
    NetNode,
    Network,
    Procedure,
    ProcInput,
    Source,
)

SECTION_WORDS = ("once", "header", "body")
_END_WORDS = ("header", "body", "pend")
_PROC_START = re.compile(r"^\s*(nprocedure|procedure)\b")
_LINE_COMMENT = re.compile(r"\s*//.*$")


@dataclass(frozen=True, slots=True)
class RawProcedure:
    """The raw C++ of one procedure: section name -> its lines (in file order)."""

    line: int
    sections: dict[str, tuple[str, ...]]


@dataclass(frozen=True, slots=True)
class ProcedureIndex:
    """Procedure signatures by name, from CNL library files (and network files)."""

    procedures: dict[str, Procedure] = field(default_factory=dict)
    spans: dict[str, Span] = field(default_factory=dict)

    def output_type(self, name: str) -> str | None:
        p = self.procedures.get(name)
        return p.output if p is not None else None

    def merged(self, other: ProcedureIndex) -> ProcedureIndex:
        procs = dict(self.procedures)
        spans = dict(self.spans)
        for k, v in other.procedures.items():
            procs.setdefault(k, v)
            spans.setdefault(k, other.spans.get(k, Span("<library>")))
        return ProcedureIndex(procs, spans)


# --------------------------------------------------------------------------- pre-scan


def prescan(text: str, path: str, diags: Diagnostics) -> tuple[str, list[RawProcedure]]:
    """Blank the raw C++ lines of every procedure; return the masked text and the raw code.

    A procedure starts at a line whose first word is ``procedure`` or ``nprocedure``
    (outside a ``/* */`` comment). Its signature runs until a line whose first word is a
    section keyword (``once``, ``header``, ``body``) or ``pend``; from there every line is
    raw C++ until a line holding only ``header``, ``body`` or ``pend`` (a trailing ``//``
    comment allowed). Code written on a
    section keyword's own line (``body x = 1;``) is raw code of that section.
    """
    lines = text.split("\n")
    out: list[str] = []
    procs: list[RawProcedure] = []
    in_comment = False
    state = "top"  # top | signature | raw
    current: dict[str, list[str]] = {}
    section = ""
    start_line = 0
    for i, line in enumerate(lines, start=1):
        stripped = line.strip()
        if state == "top":
            if not in_comment and _PROC_START.match(line):
                state = "signature"
                start_line = i
                current = {}
            else:
                in_comment = _comment_state(line, in_comment)
            out.append(line)
            continue
        first = stripped.split(None, 1)[0] if stripped else ""
        if state == "signature":
            if first in SECTION_WORDS or first == "pend":
                rest = stripped[len(first):].strip()
                if first == "pend":
                    procs.append(RawProcedure(start_line, _freeze(current)))
                    state = "top"
                    out.append(line)
                    continue
                section = first
                current.setdefault(section, [])
                if rest:
                    current[section].append(rest)
                out.append(_keep_word(line, first))
                state = "raw"
                continue
            out.append(line)
            continue
        # raw C++
        stripped = _LINE_COMMENT.sub("", stripped).rstrip()
        if stripped in _END_WORDS:
            if stripped == "pend":
                procs.append(RawProcedure(start_line, _freeze(current)))
                state = "top"
            else:
                section = stripped
                current.setdefault(section, [])
            out.append(line)
            continue
        current.setdefault(section, []).append(line)
        out.append("")
    if state != "top":
        diags.error(
            Span(path, start_line, 1),
            codes.CNL_UNTERMINATED,
            f"procedure starting here is not terminated by 'pend' (end of file at line "
            f"{len(lines)})",
        )
    return "\n".join(out), procs


def _keep_word(line: str, word: str) -> str:
    idx = line.index(word)
    return line[: idx + len(word)]


def _freeze(sections: dict[str, list[str]]) -> dict[str, tuple[str, ...]]:
    return {k: tuple(v) for k, v in sections.items()}


def _comment_state(line: str, in_comment: bool) -> bool:
    """Whether a ``/* */`` comment is open after ``line`` (strings are not considered)."""
    pos = 0
    while True:
        if in_comment:
            end = line.find("*/", pos)
            if end < 0:
                return True
            in_comment = False
            pos = end + 2
        else:
            start = line.find("/*", pos)
            slash = line.find("//", pos)
            if start < 0 or (0 <= slash < start):
                return False
            in_comment = True
            pos = start + 2


# --------------------------------------------------------------------------- textX


@cache
def _metamodel() -> Any:
    return metamodel_from_file(
        str(grammar("cnl.tx")), autokwd=True, auto_init_attributes=False, memoization=False
    )


def _decode(data: bytes, path: str, diags: Diagnostics) -> str | None:
    return decode_source(data, path, diags, codes.CNL_ENCODING)


@dataclass
class _Parsed:
    path: str
    tree: Any
    raw: list[RawProcedure]
    parser: Any

    def span(self, obj: Any) -> Span:
        pos = getattr(obj, "_tx_position", None)
        if pos is None or self.parser is None:
            return Span(self.path)
        line, col = self.parser.pos_to_linecol(pos)
        return Span(self.path, line, col)


def _parse(path: Path, diags: Diagnostics) -> _Parsed | None:
    spath = str(path)
    try:
        data = path.read_bytes()
    except OSError as exc:
        diags.error(Span(spath, 1, 1), codes.CNL_IO,
                    f"cannot read file: {exc.strerror or exc}")
        return None
    text = _decode(data, spath, diags)
    if text is None:
        return None
    return _parse_text(text, spath, diags)


def _parse_text(text: str, path: str, diags: Diagnostics) -> _Parsed | None:
    before = len(diags.errors)
    masked, raw = prescan(text, path, diags)
    if len(diags.errors) > before:
        return None
    tree = parse_located(_metamodel(), masked, path, diags, codes.CNL_SYNTAX,
                         _syntax_message, "input is nested too deeply")
    if tree is None:
        return None
    if not hasattr(tree, "items"):  # textX gives a bare string for an empty model
        return _Parsed(path, _Empty(), raw, None)
    return _Parsed(path, tree, raw, tree._tx_parser)


class _Empty:
    """Stand-in for the textX model of a file with no statements."""

    items: list[Any] = []  # noqa: RUF012 - never mutated


def _syntax_message(exc: TextXError) -> str:
    expected = getattr(exc, "expected_rules", None)
    if expected:
        names: set[str] = set()
        for rule in expected:
            to_match = getattr(rule, "to_match", None)
            if rule.__class__.__name__ == "StrMatch" and isinstance(to_match, str):
                names.add(f"'{to_match}'")
            else:
                names.add(_RULE_NAMES.get(str(getattr(rule, "rule_name", "")), "a token"))
        shown = ", ".join(sorted(names)[:8]) + (", ..." if len(names) > 8 else "")
        return f"syntax error: expected {shown}"
    return "syntax error: " + textx_message(exc)


_RULE_NAMES = {
    "CName": "a name",
    "BraceConst": "a constant",
    "NumberConst": "a number",
    "CharConst": "a character",
    "StringConst": "a string",
    "Desc": "a |description|",
    "STRING": "a string",
}


# --------------------------------------------------------------------------- lowering


def _procedure(decl: Any, sections: tuple[str, ...]) -> Procedure:
    words = list(decl.words)
    name = words[-1]
    output = " ".join(words[:-1]) or "void"
    inputs = tuple(
        ProcInput(p.words[-1], " ".join(p.words[:-1]) or "int", bool(p.islist))
        for p in (decl.params or [])
    )
    return Procedure(name, str(decl.kind), output, inputs, sections)


def _procedures(parsed: _Parsed, diags: Diagnostics) -> list[tuple[Procedure, Span, Any]]:
    """(procedure, span, raw) for every procedure declaration, in file order."""
    decls = [it for it in parsed.tree.items if it.__class__.__name__ == "ProcDecl"]
    out: list[tuple[Procedure, Span, Any]] = []
    seen: dict[str, Span] = {}
    for decl, raw in zip(decls, parsed.raw, strict=False):
        sections = tuple(dict.fromkeys(s.kind for s in (decl.sections or [])))
        proc = _procedure(decl, sections)
        span = parsed.span(decl)
        if proc.name in seen:
            diags.error(
                span,
                codes.CNL_DUPLICATE_PROC,
                f"procedure '{proc.name}' is already defined at {seen[proc.name]}",
            )
            continue
        seen[proc.name] = span
        out.append((proc, span, raw))
    return out


def read_library(paths: list[Path], diags: Diagnostics) -> ProcedureIndex:
    """Index the procedure signatures of CNL library files (several per file allowed;
    procedure names need not match file names). Nodes in these files are ignored."""
    procs: dict[str, Procedure] = {}
    spans: dict[str, Span] = {}
    for path in paths:
        parsed = _parse(path, diags)
        if parsed is None:
            continue
        for proc, span, _raw in _procedures(parsed, diags):
            if proc.name in procs:
                diags.error(
                    span,
                    codes.CNL_DUPLICATE_PROC,
                    f"procedure '{proc.name}' is already defined at {spans[proc.name]}",
                )
                continue
            procs[proc.name] = proc
            spans[proc.name] = span
    return ProcedureIndex(procs, spans)


def library_files(directory: Path) -> list[Path]:
    """CNL library files below ``directory`` (``*.cnl``, ``*.inc``), sorted."""
    if not directory.is_dir():
        return []
    return sorted(
        p for p in directory.rglob("*") if p.is_file() and p.suffix in (".cnl", ".inc")
    )


def read_network(path: Path, diags: Diagnostics) -> Network | None:
    """Read one per-robot CNL network file; ``None`` (with diagnostics) on error."""
    parsed = _parse(path, diags)
    if parsed is None:
        return None
    return _lower_network(parsed, diags)


def read_network_text(text: str, path: str, diags: Diagnostics) -> Network | None:
    """:func:`read_network` for text already in memory (tests, generated CNL)."""
    parsed = _parse_text(text, path, diags)
    if parsed is None:
        return None
    return _lower_network(parsed, diags)


@dataclass(slots=True)
class _NetItems:
    """What the items of a network file add up to, in source order."""

    parsed: _Parsed
    diags: Diagnostics
    module: str | None = None
    modules: list[str] = field(default_factory=list)
    includes: list[str] = field(default_factory=list)
    nodes: list[NetNode] = field(default_factory=list)
    node_decls: list[Any] = field(default_factory=list)
    seen: dict[str, Span] = field(default_factory=dict)


def _module_name(item: Any, acc: _NetItems) -> None:
    acc.module = item.name


def _node_decl(item: Any, acc: _NetItems) -> None:
    span = acc.parsed.span(item)
    if item.name in acc.seen:
        acc.diags.error(span, codes.CNL_DUPLICATE_NODE,
                        f"node '{item.name}' is already defined at {acc.seen[item.name]}")
        return
    acc.seen[item.name] = span
    desc = item.desc[1:-1] if item.desc else None
    acc.nodes.append(NetNode(item.name, item.proc, desc, span))
    acc.node_decls.append(item)


_NET_ITEMS: RuleTable[Callable[[Any, _NetItems], None]] = RuleTable(
    "cnl.tx", "Item", {
        "ModuleName": _module_name,
        "ModuleDecl": lambda item, acc: acc.modules.append(item.name),
        "Include": lambda item, acc: acc.includes.append(Path(item.path).name),
        "NodeDecl": _node_decl,
    }, rest=("ProcDecl",))
"""Network file items (procedure declarations are read by :func:`_procedures`)."""


def _node_source(src: Any, what: str, acc: _NetItems) -> Source | None:
    if src.node not in acc.seen:
        acc.diags.error(acc.parsed.span(src), codes.CNL_UNKNOWN_SOURCE,
                        f"{what} comes from '{src.node}', which is no node of this network")
        return None
    return Source(node=src.node)


_SOURCES: RuleTable[Callable[[Any, str, _NetItems], Source | None]] = RuleTable(
    "cnl.tx", "SourceRef", {
        "ConstSource": lambda src, what, acc: Source(const=src.text),
        # Another robot's node: an external input of this robot's dataflow.
        "RemoteSource": lambda src, what, acc: Source(const=f"{src.module}:{src.node}"),
        "NodeSource": _node_source,
    })
"""Where a node input comes from."""


def _lower_network(parsed: _Parsed, diags: Diagnostics) -> Network | None:
    before = len(diags.errors)
    acc = _NetItems(parsed, diags)
    for item in parsed.tree.items:
        handler = _NET_ITEMS.get(item)
        if handler is not None:
            handler(item, acc)
    module, modules, includes = acc.module, acc.modules, acc.includes
    nodes, node_decls = acc.nodes, acc.node_decls
    if module is None:
        diags.error(Span(parsed.path, 1, 1), codes.CNL_NO_MODULE,
                    "network file has no 'modulename = NAME;'")
    links: list[Link] = []
    for decl in node_decls:
        for inp in decl.inputs or []:
            src = inp.source
            source = _SOURCES[src](src, f"input '{inp.name}' of node '{decl.name}'", acc)
            if source is None:
                continue
            links.append(Link(decl.name, inp.name, source))
    procs = _procedures(parsed, diags)
    fsas: list[Fsa] = []
    by_name = {p.name: (p, span, raw) for p, span, raw in procs}
    for node in nodes:
        entry = by_name.get(node.proc)
        if entry is None or not _is_fsa_proc(entry[0]):
            continue
        fsa = recover_fsa(node, entry[2], [lk for lk in links if lk.node == node.name])
        if fsa is None:
            diags.warning(
                node.span,
                codes.CNL_FSA_UNRECOGNISED,
                f"the code of FSA procedure '{node.proc}' is not in the recognised form; "
                f"node '{node.name}' is treated as a plain node (all its inputs always needed)",
            )
            continue
        fsas.append(fsa)
    if len(diags.errors) > before:
        return None
    return Network(
        module=module or "",
        nodes=tuple(nodes),
        links=tuple(links),
        fsas=tuple(fsas),
        modules=tuple(modules),
        procedures=tuple(p for p, _s, _r in procs),
        includes=tuple(includes),
        origin=Span(parsed.path),
    )


def _is_fsa_proc(proc: Procedure) -> bool:
    names = {i.name for i in proc.inputs if i.list}
    return {"society", "triggers"} <= names


# --------------------------------------------------------------------------- FSA code

_IDENT = r"[A-Za-z_$][A-Za-z0-9_$]*"
_STATE_CONST = re.compile(rf"\bconst\s+int\s+({_IDENT})\s*=\s*([0-9]+)\s*;")
_CASE = re.compile(rf"^\s*case\s+({_IDENT})\s*:")
_TRANSITION = re.compile(rf"\btriggers\s*\[\s*([0-9]+)\s*\].*?({_IDENT})\s*=\s*({_IDENT})\s*;")
_TABLE = r"\b{name}\s*\[\s*[0-9]*\s*\]\s*=\s*\{{(.*?)\}}"
_STRING = re.compile(r'"((?:[^"\\]|\\.)*)"')


def recover_fsa(node: NetNode, raw: RawProcedure, links: list[Link]) -> Fsa | None:
    """States and rules of an FSA node from its generated code, or ``None``.

    The recognised form (``docs/mlab2mh.md``): ``const int STATE = k;`` per state (k =
    0..n-1 in ``society`` order) in ``once``/``header``; optional tables
    ``state_names[] = {"…", …}`` and ``task_names[] = {"…", …}``; in ``body`` one
    ``case STATE:`` per state followed by its rules in priority order, each on one line
    containing ``triggers[i]`` and an assignment ``VAR = TARGET;``. Every check of
    FORMATS.md §8 must pass: constants 0..n-1 matching the ``society`` links, every trigger
    index used exactly once and matching the ``triggers`` links.
    """
    society = [lk.source.node for lk in links if lk.input == "society"]
    triggers = [lk.source.node for lk in links if lk.input == "triggers"]
    if any(s is None for s in society) or any(t is None for t in triggers):
        return None
    decl_text = "\n".join(raw.sections.get("once", ()) + raw.sections.get("header", ()))
    consts = [(m.group(1), int(m.group(2))) for m in _STATE_CONST.finditer(decl_text)]
    if not consts or sorted(v for _n, v in consts) != list(range(len(consts))):
        return None
    if len(consts) != len(society) or len({n for n, _v in consts}) != len(consts):
        return None
    names_by_index = {v: n for n, v in consts}
    state_names = [names_by_index[i] for i in range(len(consts))]
    all_text = decl_text + "\n" + "\n".join(raw.sections.get("body", ()))
    labels = _string_table(all_text, "state_names") or state_names
    tasks = _string_table(all_text, "task_names") or [""] * len(consts)
    if len(labels) != len(consts) or len(tasks) != len(consts):
        return None
    rules: list[FsaRule] = []
    current: str | None = None
    priority: dict[str, int] = {}
    for line in raw.sections.get("body", ()):
        m = _CASE.match(line)
        if m is not None:
            current = m.group(1) if m.group(1) in names_by_index.values() else None
            continue
        t = _TRANSITION.search(line)
        if t is None or current is None:
            continue
        idx, target = int(t.group(1)), t.group(3)
        if target not in names_by_index.values():
            return None
        prio = priority.get(current, 0)
        priority[current] = prio + 1
        if idx >= len(triggers):
            return None
        trig = triggers[idx]
        assert trig is not None
        rules.append(FsaRule(current, target, trig, idx, prio))
    if sorted(r.trigger_index for r in rules) != list(range(len(triggers))):
        return None
    rules.sort(key=lambda r: r.trigger_index)
    states = []
    for i, sname in enumerate(state_names):
        beh = society[i]
        assert beh is not None
        trig_nodes = tuple(
            dict.fromkeys(r.trigger for r in sorted(rules, key=lambda r: r.priority)
                          if r.from_state == sname)
        )
        states.append(FsaState(i, sname, labels[i], tasks[i], beh, trig_nodes))
    return Fsa(
        node.name,
        node.proc,
        node.desc,
        tuple(s for s in society if s is not None),
        tuple(t for t in triggers if t is not None),
        tuple(states),
        tuple(rules),
    )


def _string_table(text: str, name: str) -> list[str] | None:
    m = re.search(_TABLE.format(name=name), text, re.S)
    if m is None:
        return None
    return [_unescape(s) for s in _STRING.findall(m.group(1))]


def _unescape(s: str) -> str:
    return re.sub(r"\\(.)", r"\1", s)


# --------------------------------------------------------------------------- CDL classes

_PROCEDURE_KINDS = ("agent", "sensor", "actuator", "op")
"""CDL class kinds whose architecture bindings are CNL procedures (FORMATS.md §3)."""


def cdl_library_index(directory: Path) -> ProcedureIndex:
    """Output types of the architecture-bound classes of a CDL library (the CNL procedure
    names, FORMATS.md §3): ``def…[ARCH] binds GENERIC [OUTTYPE] NAME [STYLE] (``.

    Read by the one CDL front end (:func:`metah_py.translate.cdl.library.load_library`,
    cached on disk), for port types and profile checks only. Architectures in sorted
    order, the first binding of a name wins. Signatures carry no inputs. A folder that is
    not a CDL library (no ``default.gen``/``agents.gen``) contributes nothing.
    """
    from metah_py.translate.cdl.library import check_library, load_library

    quiet = Diagnostics()
    if not check_library(directory, quiet):
        return ProcedureIndex()
    world = load_library(directory, quiet)
    if world is None:
        return ProcedureIndex()
    procs: dict[str, Procedure] = {}
    spans: dict[str, Span] = {}
    for scope in sorted(world.classes):
        for name, cdef in world.classes[scope].items():
            if cdef.arch is None or cdef.binds is None or cdef.kind not in _PROCEDURE_KINDS:
                continue
            if name not in procs:
                procs[name] = Procedure(name, "procedure", cdef.out)
                spans[name] = Span(cdef.span.path, cdef.span.line, 1)
    return ProcedureIndex(procs, spans)


def library_index(directory: Path | None, diags: Diagnostics) -> ProcedureIndex:
    """Procedure index of ``--library DIR``: its CNL library files, then (for output types
    and names only) the CDL class definitions it holds."""
    if directory is None:
        return ProcedureIndex()
    index = read_library(library_files(directory), diags)
    return index.merged(cdl_library_index(directory))
