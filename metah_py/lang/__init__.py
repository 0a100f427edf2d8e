"""The ``.mh`` language: parse files (with imports) into a :class:`~metah_py.model.System`.

Entry points: :func:`load_file`, :func:`load_text`, and :func:`load_with_layout` for
``metah fmt`` (which also needs the file's comments). None raises for bad input: every
problem goes to the :class:`~metah_py.diagnostics.Diagnostics` passed in, and ``None``
comes back when nothing usable could be read.
"""

from __future__ import annotations

from pathlib import Path

from metah_py import codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.lang import parse_cache
from metah_py.lang.lower import Lowered, lower
from metah_py.lang.parser import blank_comments, decode, parse_blanked
from metah_py.lang.source import Layout, add_extents, scan
from metah_py.model import System
from metah_py.perf import gc_paused

__all__ = ["Layout", "load_file", "load_text", "load_with_layout"]


def load_file(path: Path | str, diags: Diagnostics) -> System | None:
    """Parse ``path`` and, recursively, the files it imports."""
    p = Path(path)
    data = _read(p, diags)
    return None if data is None else _load(data, str(path), p.parent, diags, remember=True)


def _read(p: Path, diags: Diagnostics) -> bytes | None:
    try:
        return p.read_bytes()
    except OSError as exc:
        diags.error(Span(str(p)), codes.IO_ERROR, f"cannot read file: {exc.strerror}")
        return None


def load_with_layout(path: Path | str, diags: Diagnostics, text: str | None = None
                     ) -> tuple[System, Layout] | None:
    """:func:`load_file` (of ``text`` instead of the file's content when given), plus the
    comments, blank lines and construct extents of ``path`` itself (not of its imports):
    what :func:`~metah_py.lang.printer.format_system` needs to print the file without
    losing a comment."""
    p = Path(path)
    data = text.encode("utf-8") if text is not None else _read(p, diags)
    if data is None:
        return None
    layouts: list[Layout] = []
    system = _load(data, str(path), p.parent, diags, layouts, remember=text is None)
    if system is None or not layouts:
        return None
    return system, layouts[0]


def load_text(text: str, path: str = "<string>", diags: Diagnostics | None = None,
              base: Path | None = None) -> System | None:
    """Parse model text (imports resolve relative to ``base``, default: the cwd)."""
    d = diags if diags is not None else Diagnostics()
    return _load(text.encode("utf-8"), path, base or Path.cwd(), d)


def _load(data: bytes, path: str, base: Path, diags: Diagnostics,
          layouts: list[Layout] | None = None, *, remember: bool = False) -> System | None:
    loader = _Loader(diags, layouts, remember)
    with gc_paused():
        root = loader.file(data, path, base)
    if root is None:
        return None
    files = loader.order
    return System(
        types=tuple(t for f in files for t in f.types),
        processors=tuple(p for f in files for p in f.processors),
        processes=tuple(p for f in files for p in f.processes),
        applications=tuple(a for f in files for a in f.applications),
        buses=tuple(b for f in files for b in f.buses),
        shared=tuple(s for f in files for s in f.shared),
        imports=tuple(imp for imp, _ in root.imports),
        import_spans=tuple(span for _, span in root.imports),
        path=path,
    )


class _Loader:
    """Loads a file and its imports depth first; each file once (diamonds are fine).

    ``remember``: the root file was read from disk (not given as a text), so it and its
    imports may be taken from, and are stored in, the parse cache
    (:mod:`metah_py.lang.parse_cache`); imported files are always read from disk."""

    def __init__(self, diags: Diagnostics, layouts: list[Layout] | None = None,
                 remember: bool = False) -> None:
        self.diags = diags
        self.layouts = layouts  # when given: receives the root file's layout
        self.remember = remember
        self.order: list[Lowered] = []
        self.done: set[Path] = set()
        self.active: list[Path] = []

    def file(self, data: bytes, path: str, base: Path, *, imported: bool = False
             ) -> Lowered | None:
        text = decode(data, path, self.diags)
        if text is None:
            return None
        remember = (self.remember or imported) and not path.startswith("<")
        want_layout = self.layouts is not None and not self.layouts
        lowered = self.parsed(text, path, want_layout, remember)
        if lowered is None:
            return None
        key = Path(path).resolve() if not path.startswith("<") else None
        if key is not None:
            self.active.append(key)
            self.done.add(key)
        for imp, span in lowered.imports:
            self.imported(imp, span, base)
        if key is not None:
            self.active.pop()
        self.order.append(lowered)
        return lowered

    def imported(self, imp: str, span: Span, base: Path) -> None:
        target = (base / imp).resolve()
        if target in self.active:
            self.diags.error(span, codes.IMPORT_CYCLE, f"import cycle through '{imp}'")
            return
        if target in self.done:
            return
        if target.is_dir():
            self.diags.error(span, codes.IO_ERROR,
                             f"imported '{imp}' is a directory ({target}); import a .mh file")
            return
        try:
            data = target.read_bytes()
        except FileNotFoundError:
            self.diags.error(
                span, codes.IMPORT_NOT_FOUND, f"imported file '{imp}' not found ({target})"
            )
            return
        except OSError as exc:
            self.diags.error(span, codes.IO_ERROR,
                             f"cannot read imported file '{imp}': {exc.strerror} ({target})")
            return
        self.file(data, _display(target), target.parent, imported=True)

    def parsed(self, text: str, path: str, want_layout: bool, remember: bool
               ) -> Lowered | None:
        """The declarations of ``text`` (parsed, or remembered from an earlier run), its
        diagnostics added to the collector in the order parsing reports them, and its
        layout appended when ``want_layout``."""
        hit = parse_cache.load(path, text, layout=want_layout) if remember else None
        if hit is not None:
            lowered, found, layout = hit
            self.diags.extend(found)
        else:
            own = Diagnostics()
            blanked = blank_comments(text)
            tree = parse_blanked(blanked, path, own)
            if tree is None:
                self.diags.extend(own)
                return None
            lowered = lower(tree, path, blanked, own)
            layout = None
            if want_layout:
                layout = scan(text, path)
                add_extents(layout, tree, text)
            self.diags.extend(own)
            if remember:
                parse_cache.store(path, text, lowered, list(own), layout)
        if want_layout and self.layouts is not None and layout is not None:
            self.layouts.append(layout)
        return lowered


def _display(p: Path) -> str:
    try:
        return str(p.relative_to(Path.cwd()))
    except ValueError:
        return str(p)
