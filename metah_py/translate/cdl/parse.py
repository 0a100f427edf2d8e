"""Parse CDL text with textX and lower the tree into :mod:`.ast` dataclasses.

This is the only module that sees textX objects. Syntax errors, unreadable files,
non-UTF-8 text and binary junk all become located diagnostics (``ML1xx``); nothing
here raises for bad input.
"""

from __future__ import annotations

from collections.abc import Callable
from functools import cache
from pathlib import Path
from typing import Any

from textx import metamodel_from_file

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span, decode_source
from metah_py.lang.textx_boundary import RuleTable, parse_located, rule_name, textx_message
from metah_py.resources import grammar

from . import ast


@cache
def _metamodel() -> Any:
    return metamodel_from_file(str(grammar("cdl.tx")), auto_init_attributes=False)


def read_text(path: Path, diags: Diagnostics) -> str | None:
    """Read ``path`` as UTF-8 text, reporting I/O, encoding and binary problems."""
    try:
        data = path.read_bytes()
    except OSError as exc:
        diags.error(Span(str(path), 1, 1), codes.CDL_IO,
                    f"cannot read CDL file: {exc.strerror}")
        return None
    return decode_source(data, str(path), diags, codes.CDL_ENCODING,
                         codes.CDL_BINARY, what="CDL file")


def parse_file(path: Path, diags: Diagnostics) -> ast.CdlFile | None:
    """Read and parse one CDL file; None (with diagnostics) if it cannot be parsed."""
    text = read_text(path, diags)
    if text is None:
        return None
    return parse_text(text, str(path), diags)


def parse_text(text: str, path: str, diags: Diagnostics) -> ast.CdlFile | None:
    """Parse CDL source ``text`` (reported as coming from ``path``)."""
    model = parse_located(_metamodel(), text, path, diags, codes.CDL_SYNTAX,
                          lambda exc: f"CDL syntax error: {_friendly(textx_message(exc))}",
                          "CDL syntax error: nesting too deep", clamp=True)
    if model is None:
        return None
    if not hasattr(model, "_tx_parser"):
        # textX returns a plain string when the root matched nothing (an empty or
        # comment-only file): no statements.
        return ast.CdlFile(path, ())
    return _Lowerer(path, model).file()


_RULE_WORDS = {
    "LocText": "<x,y>",
    "DescText": "|description|",
    "ConstText": "{constant}",
    "NumberText": "number",
    "LhsName": "name",
    "Name": "name",
}


def _friendly(msg: str) -> str:
    """textX's rule names -> CDL words ("Expected LocText or ']'" -> "Expected <x,y> ...")."""
    head, sep, alts = msg.partition("Expected ")
    if not sep:
        return msg
    words = [_RULE_WORDS.get(a.strip(), a.strip()) for a in alts.split(" or ")]
    return head + sep + " or ".join(dict.fromkeys(words))


def _strip(text: str) -> str:
    """``|label|`` -> ``label``."""
    return text[1:-1]


class _Lowerer:
    """Converts one textX model into an :class:`ast.CdlFile`."""

    def __init__(self, path: str, model: Any) -> None:
        self.path = path
        self.model = model
        self.parser = model._tx_parser
        self.group = 0

    def span(self, obj: Any) -> Span:
        pos = getattr(obj, "_tx_position", None)
        if pos is None:
            return Span(self.path)
        line, col = self.parser.pos_to_linecol(pos)
        return Span(self.path, int(line), int(col))

    def file(self) -> ast.CdlFile:
        return ast.CdlFile(self.path, tuple(self.stmt(s) for s in self.model.stmts))

    def stmt(self, s: Any) -> ast.Stmt:
        return _STMTS[s](self, s)

    def inst_stmt(self, s: Any) -> ast.Stmt:
        if s.fromkw.lower() != "from" and not s.decos:
            # ``defType NAME DisplayAs WIDGET;`` has the same shape as an inst statement.
            v = s.value
            if rule_name(v.body) == "Ref" and not v.inlines:
                words: tuple[str, ...] = (s.name, s.fromkw, v.body.name)
                words += tuple(str(d.text) for d in v.body.decos or ())
                return ast.Decl(s.kw, None, words, None, self.span(s))
        return ast.InstDecl(
            kw=s.kw,
            desc=self.desc(s.decos),
            name=s.name,
            value=self.agent(s.value),
            span=self.span(s),
        )

    def decl_stmt(self, s: Any) -> ast.Stmt:
        dwords = tuple(w if isinstance(w, str) else str(w.text) for w in s.words or ())
        params: tuple[ast.ParamDecl | ast.SlotDecl, ...] | None = None
        if getattr(s, "params", None) is not None and self._has_parens(s):
            out: list[ast.ParamDecl | ast.SlotDecl] = []
            for p in s.params:
                out.extend(self.param(p))
            params = tuple(out)
        return ast.Decl(s.kw, getattr(s, "arch", None), dwords, params, self.span(s))

    def agent_stmt(self, s: Any) -> ast.Stmt:
        return ast.AgentStmt(self.agent(s.agent), self.span(s))

    def _has_parens(self, s: Any) -> bool:
        """Whether the declaration had a ``( ... )`` parameter list (possibly empty)."""
        text: str = self.parser.input
        end = getattr(s, "_tx_position_end", None)
        if end is None:
            return bool(s.params)
        return ")" in text[s._tx_position:end]

    def param(self, p: Any) -> list[ast.ParamDecl | ast.SlotDecl]:
        return _PARAMS[p](self, p)

    def slot_param(self, p: Any) -> list[ast.ParamDecl | ast.SlotDecl]:
        return [ast.SlotDecl(p.kind, p.slot, p.cls, self.span(p))]

    def list_group_param(self, p: Any) -> list[ast.ParamDecl | ast.SlotDecl]:
        self.group += 1
        return [self.simple(q, force_list=True, group=self.group) for q in p.params]

    def simple_param(self, p: Any) -> list[ast.ParamDecl | ast.SlotDecl]:
        return [self.simple(p, force_list=False, group=0)]

    def simple(self, p: Any, force_list: bool, group: int) -> ast.ParamDecl:
        names = list(p.names)
        is_list = force_list
        const = False
        while len(names) > 2 and names[0].lower() in ("list", "const"):
            if names[0].lower() == "list":
                is_list = True
            else:
                const = True
            names.pop(0)
        if len(names) >= 2 and names[0].lower() == "const":
            const = True
            names.pop(0)
        name = names[-1]
        typ = " ".join(names[:-1])
        default = p.default.text if getattr(p, "default", None) is not None else None
        return ast.ParamDecl(name, typ, const, is_list, group, default, self.span(p))

    def desc(self, decos: Any) -> str | None:
        for d in decos or ():
            if rule_name(d) == "Desc":
                return _strip(d.text)
        return None

    def agent(self, a: Any) -> ast.Agent:
        inlines = tuple(i.name for i in a.inlines or ())
        return _BODIES[a.body](self, a.body, inlines, self.span(a))

    def body_group(self, body: Any, inlines: tuple[str, ...], sp: Span) -> ast.Agent:
        items = tuple(self.item(i) for i in body.items or ())
        return ast.Agent(inlines, "group", "", items, self.desc(body.decos), sp)

    def body_call(self, body: Any, inlines: tuple[str, ...], sp: Span) -> ast.Agent:
        items = tuple(self.item(i) for i in body.args or ())
        return ast.Agent(inlines, "call", body.cls, items, self.desc(body.decos), sp)

    def body_ref(self, body: Any, inlines: tuple[str, ...], sp: Span) -> ast.Agent:
        return ast.Agent(inlines, "ref", body.name, (), self.desc(body.decos), sp)

    def item(self, i: Any) -> ast.Item:
        return _ITEMS[i](self, i)

    def link(self, i: Any) -> ast.Item:
        lhs = i.lhs
        rhs = getattr(i, "rhs", None)
        value = None if rhs is None else _RHS[rhs](self, rhs)
        return ast.Link(
            lhs.name, getattr(lhs, "index", None), self.desc(lhs.decos), value, self.span(i)
        )

    def const(self, rhs: Any) -> ast.Const | ast.IfGoto | ast.Agent:
        return ast.Const(rhs.text, self.span(rhs))

    def if_goto(self, rhs: Any) -> ast.Const | ast.IfGoto | ast.Agent:
        return ast.IfGoto(
            tuple(self.item(x) for x in rhs.items or ()),
            self.desc(rhs.decos),
            rhs.state,
            self.span(rhs),
        )

    def rhs_agent(self, rhs: Any) -> ast.Const | ast.IfGoto | ast.Agent:
        return self.agent(rhs)


# Dispatch tables: one handler per alternative of a choice rule of cdl.tx (checked
# against the grammar by tests/lang/test_rule_tables.py).
_STMTS: RuleTable[Callable[[_Lowerer, Any], ast.Stmt]] = RuleTable(
    "cdl.tx", "Stmt", {"InstStmt": _Lowerer.inst_stmt, "DeclStmt": _Lowerer.decl_stmt,
                       "AgentStmt": _Lowerer.agent_stmt})
_PARAMS: RuleTable[Callable[[_Lowerer, Any], list[ast.ParamDecl | ast.SlotDecl]]] = RuleTable(
    "cdl.tx", "Param", {"SlotParam": _Lowerer.slot_param,
                        "ListGroupParam": _Lowerer.list_group_param,
                        "SimpleParam": _Lowerer.simple_param})
_BODIES: RuleTable[Callable[[_Lowerer, Any, tuple[str, ...], Span], ast.Agent]] = RuleTable(
    "cdl.tx", "AgentBody", {"Group": _Lowerer.body_group, "Call": _Lowerer.body_call,
                            "Ref": _Lowerer.body_ref})
_ITEMS: RuleTable[Callable[[_Lowerer, Any], ast.Item]] = RuleTable(
    "cdl.tx", "Item", {"Link": _Lowerer.link, "Agent": _Lowerer.agent})
_RHS: RuleTable[Callable[[_Lowerer, Any], ast.Const | ast.IfGoto | ast.Agent]] = RuleTable(
    "cdl.tx", "Rhs", {"Const": _Lowerer.const, "IfGoto": _Lowerer.if_goto,
                      "Agent": _Lowerer.rhs_agent})
