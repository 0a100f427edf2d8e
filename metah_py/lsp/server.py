"""``metah lsp``: the ``.mh`` language server (pygls over stdio).

Diagnostics as you type (the ``metah check`` pipeline, each over the exact word it is
about, with its code), hover with the analysed figures of a process, processor or
connection, go-to-definition and find-references for every name (types, ports, nodes,
processes, processors, modes, flows, imports), completion of names, attribute keys,
values and units, and document formatting by the ``metah fmt`` printer. The answers
themselves are :mod:`metah_py.lsp.features`; this module keeps the documents and their
latest check, and speaks the protocol.

Checks run off the event loop (a thread), one at a time, after a short pause in typing;
a result is published only if the document has not changed meanwhile, tagged with the
document version it is about.
"""

from __future__ import annotations

import asyncio
import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from lsprotocol import types as lsp
from pygls.lsp.server import LanguageServer
from pygls.uris import from_fs_path, to_fs_path

from metah_py import __version__
from metah_py.analysis.report import SystemReport
from metah_py.lsp import features as ft
from metah_py.lsp import symbols as sym

DEBOUNCE_S = 0.15
"""Pause after a change before the document is re-checked (typing coalesces)."""


@dataclass
class _State:
    version: int | None
    checked: ft.Checked
    report: SystemReport | None = None
    why: str = ""
    analysed: bool = False


class MetahServer(LanguageServer):
    def __init__(self) -> None:
        super().__init__("metah", __version__,
                         text_document_sync_kind=lsp.TextDocumentSyncKind.Full)
        self.states: dict[str, _State] = {}
        self.lock = asyncio.Lock()
        self.disk: dict[str, tuple[float, ft.FileIndex]] = {}

    # -- documents --------------------------------------------------------------------
    def path_of(self, uri: str) -> str:
        return to_fs_path(uri) or uri

    def text_of(self, uri: str) -> tuple[str, int | None]:
        doc = self.workspace.get_text_document(uri)
        return doc.source, doc.version

    async def check(self, uri: str, version: int | None) -> _State | None:
        """Check the document (if still at ``version``) and publish its diagnostics."""
        async with self.lock:
            text, current = self.text_of(uri)
            if version is not None and current != version:
                return None  # a newer change is on its way
            st = self.states.get(uri)
            if st is not None and st.version == current:
                return st
            path = self.path_of(uri)
            loop = asyncio.get_running_loop()
            checked = await loop.run_in_executor(None, ft.check_text, text, path)
            st = _State(current, checked)
            self.states[uri] = st
            diags = ft.lsp_diagnostics(checked, text, path)
            self.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(
                uri=uri, diagnostics=diags, version=current))
            return st

    async def analysed(self, uri: str) -> _State:
        """The latest check of the document with its analysis (computed on first need)."""
        _text, version = self.text_of(uri)
        st = await self.check(uri, None)
        assert st is not None
        if not st.analysed and st.version == version:
            if st.checked.ok and st.checked.system is not None:
                loop = asyncio.get_running_loop()
                st.report, st.why = await loop.run_in_executor(
                    None, ft.analyse, st.checked.system)
            else:
                st.why = "the model has errors"
            st.analysed = True
        return st

    def files(self, uri: str) -> list[ft.FileIndex]:
        """The document, what it imports (transitively) and every other open document."""
        out: dict[str, ft.FileIndex] = {}
        todo = [uri]
        while todo:
            u = todo.pop()
            if u in out:
                continue
            f = self.file_index(u)
            if f is None:
                continue
            out[u] = f
            base = Path(f.path).parent
            for imp, *_ in f.index.imports:
                target = (base / imp).resolve()
                if target.is_file():
                    todo.append(from_fs_path(str(target)) or str(target))
        for u in list(self.workspace.text_documents):
            if u not in out:
                f = self.file_index(u)
                if f is not None:
                    out[u] = f
        return list(out.values())

    def file_index(self, uri: str) -> ft.FileIndex | None:
        path = self.path_of(uri)
        if uri in self.workspace.text_documents:
            text, _ = self.text_of(uri)
            return ft.FileIndex(uri, path, text, sym.scan(text, path))
        try:
            mtime = os.stat(path).st_mtime
            cached = self.disk.get(path)
            if cached is not None and cached[0] == mtime:
                return cached[1]
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError):
            return None
        f = ft.FileIndex(uri, path, text, sym.scan(text, path))
        self.disk[path] = (mtime, f)
        return f

    def position(self, uri: str, pos: lsp.Position) -> tuple[str, int, int]:
        text, _ = self.text_of(uri)
        lines = text.split("\n")
        line_text = lines[pos.line] if 0 <= pos.line < len(lines) else ""
        return text, pos.line, ft.char_col(line_text, pos.character)


server = MetahServer()


@server.feature(lsp.TEXT_DOCUMENT_DID_OPEN)
async def did_open(ls: MetahServer, params: lsp.DidOpenTextDocumentParams) -> None:
    await ls.check(params.text_document.uri, params.text_document.version)


@server.feature(lsp.TEXT_DOCUMENT_DID_CHANGE)
async def did_change(ls: MetahServer, params: lsp.DidChangeTextDocumentParams) -> None:
    await asyncio.sleep(DEBOUNCE_S)
    await ls.check(params.text_document.uri, params.text_document.version)


@server.feature(lsp.TEXT_DOCUMENT_DID_SAVE)
async def did_save(ls: MetahServer, params: lsp.DidSaveTextDocumentParams) -> None:
    ls.disk.clear()
    await ls.check(params.text_document.uri, None)


@server.feature(lsp.TEXT_DOCUMENT_DID_CLOSE)
def did_close(ls: MetahServer, params: lsp.DidCloseTextDocumentParams) -> None:
    ls.states.pop(params.text_document.uri, None)
    ls.text_document_publish_diagnostics(lsp.PublishDiagnosticsParams(
        uri=params.text_document.uri, diagnostics=[]))


@server.feature(lsp.TEXT_DOCUMENT_HOVER)
async def hover(ls: MetahServer, params: lsp.HoverParams) -> lsp.Hover | None:
    uri = params.text_document.uri
    text, line, col = ls.position(uri, params.position)
    index = sym.scan(text, ls.path_of(uri))
    occ = index.at(line, col)
    conn = index.connection_at(line, col)
    if occ is None and conn is None:
        return None
    st = await ls.analysed(uri)
    lines = text.split("\n")
    if conn is not None and (occ is None or occ.kind != sym.PROCESS):
        body = ft.hover_connection(conn, st.report, st.why)
        rng = ft.text_range(lines, conn.line, conn.col, conn.end_line, conn.end_col)
    else:
        assert occ is not None
        rng = ft.occ_range(lines, occ)
        if occ.kind == sym.PROCESS:
            body = ft.hover_process(occ.name, st.checked.system, st.report, st.why)
        elif occ.kind == sym.PROCESSOR:
            body = ft.hover_processor(occ.name, st.report, st.why)
        else:
            where = f" of {occ.container}" if occ.container else ""
            body = f"**{occ.kind} {occ.name}**{where}"
    return lsp.Hover(contents=lsp.MarkupContent(kind=lsp.MarkupKind.Markdown, value=body),
                     range=rng)


def _target(ls: MetahServer, uri: str, pos: lsp.Position
            ) -> tuple[sym.Occurrence | None, list[ft.FileIndex], str | None]:
    text, line, col = ls.position(uri, pos)
    path = ls.path_of(uri)
    index = sym.scan(text, path)
    for imp, iline, c1, c2 in index.imports:
        if iline == line and c1 <= col <= c2:
            target = (Path(path).parent / imp).resolve()
            return None, [], from_fs_path(str(target)) or str(target)
    return index.at(line, col), ls.files(uri), None


@server.feature(lsp.TEXT_DOCUMENT_DEFINITION)
def definition(ls: MetahServer, params: lsp.DefinitionParams) -> list[lsp.Location] | None:
    occ, files, imported = _target(ls, params.text_document.uri, params.position)
    if imported is not None:
        zero = lsp.Position(line=0, character=0)
        return [lsp.Location(uri=imported, range=lsp.Range(start=zero, end=zero))]
    if occ is None:
        return None
    return ft.definitions(files, occ.key) or None


@server.feature(lsp.TEXT_DOCUMENT_REFERENCES)
def references(ls: MetahServer, params: lsp.ReferenceParams) -> list[lsp.Location] | None:
    occ, files, _imported = _target(ls, params.text_document.uri, params.position)
    if occ is None:
        return None
    return ft.references(files, occ.key, params.context.include_declaration)


@server.feature(lsp.TEXT_DOCUMENT_COMPLETION,
                lsp.CompletionOptions(trigger_characters=[".", " "]))
def completion(ls: MetahServer, params: lsp.CompletionParams) -> lsp.CompletionList:
    uri = params.text_document.uri
    text, line, col = ls.position(uri, params.position)
    items = ft.completions(text, line, col, ls.files(uri))
    return lsp.CompletionList(is_incomplete=False, items=items)


@server.feature(lsp.TEXT_DOCUMENT_FORMATTING)
async def formatting(ls: MetahServer, params: lsp.DocumentFormattingParams
                     ) -> list[lsp.TextEdit] | None:
    uri = params.text_document.uri
    text, _ = ls.text_of(uri)
    loop = asyncio.get_running_loop()
    async with ls.lock:
        new = await loop.run_in_executor(None, ft.format_text, text, ls.path_of(uri))
    if new is None:
        ls.window_show_message(lsp.ShowMessageParams(
            type=lsp.MessageType.Warning,
            message="metah fmt: not formatted: the model has errors"))
        return None
    if new == text:
        return []
    return [lsp.TextEdit(range=ft.whole_document(text), new_text=new)]


def main(argv: Any = None) -> int:
    """Serve over stdin/stdout until the client says ``exit``."""
    server.start_io()
    return 0
