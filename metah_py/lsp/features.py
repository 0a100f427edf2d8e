"""What the language server answers, as pure functions of document text.

:mod:`metah_py.lsp.server` wires these to the protocol (pygls); everything here takes
text and positions and returns :mod:`lsprotocol` values, so each answer is the same
whether a test, an editor or a script asks. Diagnostics come from the real pipeline
(:func:`metah_py.lang.load_text` and :func:`metah_py.validate.validate`), hover figures
from the real analysis (:func:`metah_py.analysis.system.analyse_system`), formatting from
the ``metah fmt`` printer.
"""

from __future__ import annotations

from collections.abc import Iterable
from dataclasses import dataclass
from pathlib import Path

from lsprotocol import types as lsp

from metah_py.analysis.report import ProcessorReport, ProcessReport, SystemReport
from metah_py.diagnostics import Diagnostic, Diagnostics, Severity
from metah_py.lang.times import format_time
from metah_py.lsp import symbols as sym
from metah_py.model import System

_SEVERITY = {Severity.ERROR: lsp.DiagnosticSeverity.Error,
             Severity.WARNING: lsp.DiagnosticSeverity.Warning,
             Severity.NOTE: lsp.DiagnosticSeverity.Information}


def utf16_col(line_text: str, col: int) -> int:
    """A column in characters as the protocol counts it (UTF-16 code units)."""
    return len(line_text[:col].encode("utf-16-le")) // 2


def char_col(line_text: str, col16: int) -> int:
    """The inverse of :func:`utf16_col`."""
    units = 0
    for i, ch in enumerate(line_text):
        if units >= col16:
            return i
        units += 2 if ord(ch) > 0xFFFF else 1
    return len(line_text)


@dataclass
class Checked:
    """One check of a document: its diagnostics, and the model when it is usable."""

    diagnostics: list[Diagnostic]
    system: System | None

    @property
    def ok(self) -> bool:
        return self.system is not None and not any(
            d.severity is Severity.ERROR for d in self.diagnostics)


def check_text(text: str, path: str) -> Checked:
    """Parse and validate ``text`` as the content of file ``path`` (imports resolve
    beside it), exactly as ``metah check`` does."""
    from metah_py.lang import load_text
    from metah_py.validate import validate

    diags = Diagnostics()
    system = load_text(text, path, diags, base=Path(path).parent)
    if system is not None:
        diags.extend(validate(system))
    return Checked(diags.sorted(), system)


def lsp_diagnostics(checked: Checked, text: str, path: str) -> list[lsp.Diagnostic]:
    """The protocol's diagnostics of this file: each over the exact word it is about;
    problems inside an imported file are shown on the ``import`` that brings it in."""
    lines = text.split("\n")
    imports = sym.scan(text, path).imports
    out: list[lsp.Diagnostic] = []
    for d in checked.diagnostics:
        if d.span.path == path:
            rng = word_range(lines, d.span.line - 1, d.span.col - 1)
            message = d.message
        else:
            rng = _import_range(lines, imports, d.span.path, path)
            message = f"in {d.span}: {d.message}"
        out.append(lsp.Diagnostic(range=rng, message=message, code=d.code,
                                  severity=_SEVERITY[d.severity], source="metah"))
    return out


def _import_range(lines: list[str], imports: list[tuple[str, int, int, int]],
                  other: str, path: str) -> lsp.Range:
    base = Path(path).parent
    target = Path(other).resolve()
    for imp, line, col, end in imports:
        if (base / imp).resolve() == target:
            return text_range(lines, line, col, line, end)
    if imports:
        _, line, col, end = imports[0]
        return text_range(lines, line, col, line, end)
    return text_range(lines, 0, 0, 0, len(lines[0]) if lines else 0)


def word_range(lines: list[str], line: int, col: int) -> lsp.Range:
    """The range of the word a diagnostic points at (its name, number with unit or
    string); one character when it points at punctuation; the first line when the
    position is unknown."""
    if line < 0 or line >= len(lines):
        last = max(len(lines) - 1, 0)
        n = len(lines[last]) if lines else 0
        return text_range(lines, last, n, last, n) if line >= len(lines) else \
            text_range(lines, 0, 0, 0, len(lines[0]) if lines else 0)
    col = max(col, 0)
    text = "\n".join(lines)
    w = sym.word_at(text, line, col)
    if w is None:
        end = col + 1 if col < len(lines[line]) else col
        return text_range(lines, line, col, line, end)
    return text_range(lines, line, w[0], line, w[1])


def text_range(lines: list[str], l1: int, c1: int, l2: int, c2: int) -> lsp.Range:
    def pos(ln: int, c: int) -> lsp.Position:
        t = lines[ln] if 0 <= ln < len(lines) else ""
        return lsp.Position(line=ln, character=utf16_col(t, c))

    return lsp.Range(start=pos(l1, c1), end=pos(l2, c2))


def occ_range(lines: list[str], o: sym.Occurrence) -> lsp.Range:
    return text_range(lines, o.line, o.col, o.line, o.end)


# -- navigation ----------------------------------------------------------------------

@dataclass
class FileIndex:
    uri: str
    path: str
    text: str
    index: sym.Index

    @property
    def lines(self) -> list[str]:
        return self.text.split("\n")


def definitions(files: Iterable[FileIndex], key: tuple[str, str, str]) -> list[lsp.Location]:
    out = []
    for f in files:
        lines = f.lines
        for o in f.index.occurrences:
            if o.is_def and o.key == key:
                out.append(lsp.Location(uri=f.uri, range=occ_range(lines, o)))
    return out


def references(files: Iterable[FileIndex], key: tuple[str, str, str],
               include_declaration: bool) -> list[lsp.Location]:
    out = []
    for f in files:
        lines = f.lines
        for o in f.index.occurrences:
            if o.key == key and (include_declaration or not o.is_def):
                out.append(lsp.Location(uri=f.uri, range=occ_range(lines, o)))
    return out


# -- hover ---------------------------------------------------------------------------

def _t(ns: int | None) -> str:
    return "unbounded" if ns is None else format_time(ns)


def _where(report: SystemReport) -> Iterable[tuple[str, str, ProcessorReport]]:
    multi = len(report.applications) > 1
    for a in report.applications:
        for m in a.modes:
            label = f"{a.name}/{m.name}" if multi else m.name
            for p in m.processors:
                yield label, a.name, p


def hover_process(name: str, system: System | None, report: SystemReport | None,
                  why: str) -> str:
    """Markdown: the process' declared timing and, per mode, its analysed figures."""
    head = [f"**process {name}**"]
    proc = system.process(name) if system is not None else None
    if proc is not None:
        decl = []
        if proc.period_ns is not None:
            decl.append(f"period {format_time(proc.period_ns)}")
        if proc.effective_deadline_ns is not None:
            decl.append(f"deadline {format_time(proc.effective_deadline_ns)}")
        if proc.nodes is not None:
            decl.append(f"{len(proc.nodes)} node{'s' if len(proc.nodes) != 1 else ''}")
        if decl:
            head.append(", ".join(decl))
    if report is None:
        return "\n\n".join([*head, f"_Not analysed: {why}._"])
    rows = []
    for label, _app, p in _where(report):
        for x in p.processes:
            if x.name == name:
                rows.append(_process_row(label, p, x))
    if not rows:
        return "\n\n".join([*head, "_Not active in any analysed mode._"])
    table = ["| mode | processor | effective C | response R | slack | priority |",
             "|---|---|---|---|---|---|", *rows]
    return "\n\n".join(head) + "\n\n" + "\n".join(table)


def _process_row(label: str, p: ProcessorReport, x: ProcessReport) -> str:
    from metah_py.analysis.render import response_cell, slack_cell

    verdict = "feasible" if p.feasible else "**infeasible**"
    prio = "EDF" if x.priority is None else str(x.priority)
    miss = "" if x.schedulable else " (misses)"
    return (f"| {label} | {p.name}: {verdict} | {_t(x.effective_execution_time_ns)} | "
            f"{response_cell(x)}{miss} | {slack_cell(x)} | {prio} |")


def hover_processor(name: str, report: SystemReport | None, why: str) -> str:
    from metah_py.analysis.render import policy_name, verdict_sentence
    from metah_py.analysis.verdict import pct

    head = f"**processor {name}**"
    if report is None:
        return f"{head}\n\n_Not analysed: {why}._"
    rows = [f"| {label} | {policy_name(p.policy)} | {pct(p.utilization.utilization)} | "
            f"{verdict_sentence(p)} |"
            for label, _app, p in _where(report) if p.name == name]
    if not rows:
        return f"{head}\n\n_No process runs on it in the analysed modes._"
    return "\n".join([head, "", "| mode | policy | utilization | verdict |",
                      "|---|---|---|---|", *rows])


def hover_connection(c: sym.ConnectionOcc, report: SystemReport | None, why: str) -> str:
    head = (f"**connection {c.src_process}.{c.src_port} -> "
            f"{c.dst_process}.{c.dst_port}**")
    if report is None:
        return f"{head}\n\n_Not analysed: {why}._"
    rows = []
    for label, app, p in _where(report):
        if c.application and app != c.application:
            continue
        for b in p.connections:
            k = b.connection
            if (k.src_process, k.src_port, k.dst_process, k.dst_port) != (
                    c.src_process, c.src_port, c.dst_process, c.dst_port):
                continue
            buf = (f"queue {b.queue_needed if b.queue_needed is not None else 'unbounded'}"
                   if b.queue_needed is not None or b.port_kind.value == "event data"
                   else f"{b.slots if b.slots is not None else 'unbounded'} slot"
                        f"{'' if b.slots == 1 else 's'}")
            age = f"[{_t(b.min_age_ns)}, {_t(b.max_age_ns)}]" + (
                "" if b.exact_age else " (bounds)")
            rows.append(f"| {label} | {k.timing.value} | {b.sampling.value} | {buf} | "
                        f"{age} |")
    if not rows:
        return f"{head}\n\n_Not active in any analysed mode._"
    return "\n".join([head, "", "| mode | timing | sampling | buffer | data age |",
                      "|---|---|---|---|---|", *rows])


def analyse(system: System) -> tuple[SystemReport | None, str]:
    """The analysis a hover shows (no sensitivity search: hover must stay quick), or
    ``None`` and why not."""
    from metah_py.analysis.system import AnalysisConfig, analyse_system
    from metah_py.synth.determine import free_items, worst_case

    if not system.applications:
        return None, "the model has no application"
    if any(free_items(system, a) for a in system.applications):
        worst, _reasons = worst_case(system)
        if worst is None:
            return None, "the model has free choices (run 'metah synthesize')"
        system = worst
    return analyse_system(system, AnalysisConfig(sensitivity=False)), ""


# -- completion ----------------------------------------------------------------------

def _enum_values() -> dict[str, tuple[str, ...]]:
    from metah_py.model import MissPolicy, Overflow, OverrunPolicy, Scheduling, Timing

    return {"scheduling": tuple(e.value for e in Scheduling),
            "timing": tuple(e.value for e in Timing),
            "overflow": tuple(e.value for e in Overflow),
            "on_overrun": tuple(e.value for e in OverrunPolicy),
            "on_miss": tuple(e.value for e in MissPolicy)}


_KIND = {sym.TYPE: lsp.CompletionItemKind.Class,
         sym.PROCESSOR: lsp.CompletionItemKind.Module,
         sym.PROCESS: lsp.CompletionItemKind.Function,
         sym.APPLICATION: lsp.CompletionItemKind.Module,
         sym.MODE: lsp.CompletionItemKind.EnumMember,
         sym.PORT: lsp.CompletionItemKind.Field,
         sym.NODE: lsp.CompletionItemKind.Method,
         sym.FLOW: lsp.CompletionItemKind.Event,
         sym.CONSTANT: lsp.CompletionItemKind.Constant,
         sym.PARAMETER: lsp.CompletionItemKind.Variable}


def completions(text: str, line: int, col: int, files: list[FileIndex]
                ) -> list[lsp.CompletionItem]:
    """Names, attribute keys, values and units that fit at a position."""
    lines = text.split("\n")
    cur = lines[line] if 0 <= line < len(lines) else ""
    start = col
    while start > 0 and (cur[start - 1].isalnum() or cur[start - 1] == "_"):
        start -= 1
    ctx = sym.context_at(text, line, start)
    prev = ctx.prev
    last = prev[-1] if prev else None
    defs = [o for f in files for o in f.index.definitions()]

    def names(kind: str, container: str | None = None) -> list[lsp.CompletionItem]:
        seen: dict[str, lsp.CompletionItem] = {}
        for o in defs:
            if o.kind == kind and (container is None or o.container == container):
                seen.setdefault(o.name, lsp.CompletionItem(
                    label=o.name, kind=_KIND.get(kind), detail=kind))
        return sorted(seen.values(), key=lambda i: i.label)

    def words(ws: Iterable[str], kind: lsp.CompletionItemKind, detail: str
              ) -> list[lsp.CompletionItem]:
        return [lsp.CompletionItem(label=w, kind=kind, detail=detail) for w in ws]

    if last is not None and last.text == "." and len(prev) >= 2 and prev[-2].kind == "id":
        owner = prev[-2].text
        if ctx.clause == "nodes":
            return names(sym.NODE, owner)
        if ctx.clause == "expression":
            return words(sym.PROCESS_KEYS, lsp.CompletionItemKind.Property, "attribute")
        return names(sym.PORT, owner)
    if last is not None and last.kind == "num" and last.line == line:
        return words(sym.UNITS, lsp.CompletionItemKind.Unit, "unit")
    if last is not None and last.text == "=>" and len(prev) >= 2:
        values = _enum_values().get(prev[-2].text)
        if values:
            return words(values, lsp.CompletionItemKind.EnumMember, prev[-2].text)
        return []
    # a key is written after ';', '{', 'is' ... or first on its line
    key_pos = (last is None or last.text in (";", "{", "is", "attributes", ",", "(")
               or (last.line < line and not cur[:start].strip()))
    if ctx.in_braces and key_pos:
        keys = {"port": sym.PORT_KEYS, "connection": sym.CONNECTION_KEYS,
                "flow": sym.FLOW_KEYS, "node": sym.NODE_KEYS}.get(ctx.in_braces, ())
        return words(keys, lsp.CompletionItemKind.Property, "attribute")
    if ctx.construct == "processor" and key_pos:
        return words(sym.PROCESSOR_KEYS, lsp.CompletionItemKind.Property, "attribute")
    if ctx.construct == "attributes" and key_pos and not ctx.in_nodes:
        return words(sym.PROCESS_KEYS, lsp.CompletionItemKind.Property, "attribute")
    if ctx.construct == "ports" and last is not None and last.text == "data":
        return names(sym.TYPE)
    if ctx.application:
        if ctx.clause == "processes" or (ctx.clause in ("on", "harmonic", "apart")
                                         and ctx.depth):
            return names(sym.PROCESS)
        if ctx.clause == "on":
            return names(sym.PROCESSOR)
        if ctx.clause in ("connections", "flows", "nodes") and last is not None \
                and last.text in (";", "->", ":", ",", "connections", "nodes", "flows"):
            return names(sym.PROCESS)
    items = words(sym.KEYWORDS, lsp.CompletionItemKind.Keyword, "keyword")
    for kind in (sym.TYPE, sym.PROCESSOR, sym.PROCESS, sym.APPLICATION):
        items.extend(names(kind))
    return items


# -- formatting ----------------------------------------------------------------------

def format_text(text: str, path: str) -> str | None:
    """The ``metah fmt`` output of ``text``, or ``None`` when it has errors (``metah fmt``
    changes nothing then either)."""
    from metah_py.lang import load_with_layout
    from metah_py.lang.printer import format_system

    diags = Diagnostics()
    loaded = load_with_layout(path, diags, text)
    if loaded is None or diags.has_errors:
        return None
    system, layout = loaded
    return format_system(system, only_path=path, layout=layout)


def whole_document(text: str) -> lsp.Range:
    lines = text.split("\n")
    last = len(lines) - 1
    return lsp.Range(start=lsp.Position(line=0, character=0),
                     end=lsp.Position(line=last, character=utf16_col(lines[last],
                                                                     len(lines[last]))))
