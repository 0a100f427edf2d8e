"""Parsed files remembered between runs: a file whose text has not changed is not parsed
again (mypy and ruff keep per-file caches for the same reason).

Parsing and lowering a ``.mh`` file costs textX's import (~0.05 s) plus ~0.01 s per KB
(a 24-mode translated robot, 30 KB: ~0.15 s); loading the result of the same file from
the cache costs a few milliseconds. The entry of a file holds what parsing it produced:
its :class:`~metah_py.lang.lower.Lowered` declarations, the diagnostics parsing and
lowering reported for it (in their order), and, once ``metah fmt`` asked for it, its
:class:`~metah_py.lang.source.Layout`. Imports are still resolved and read at every run
(each imported file has its own entry), and validation always runs on the whole model,
so only what depends on the file's own text alone is remembered.

An entry is used only when its key matches byte for byte: the file's full text and its
name as reported in diagnostics, the grammar, the code that parses and lowers (the
size and modification time of every module of ``metah_py/lang/`` and
``metah_py/model/``, of ``diagnostics.py`` and ``codes.py``), the installed textX and
Arpeggio (their files and distribution names) and the Python version. Entries live in
the per-user cache directory (:mod:`metah_py.cache`, ``METAH_NO_CACHE=1`` turns them
off); at most :data:`KEEP` files and :data:`KEEP_BYTES` are kept, the least recently
written go first, and a file whose entry would exceed :data:`MAX_ENTRY_BYTES` is not
remembered. Only files
read from disk are remembered (not standard input, not texts an editor passes in).
"""

from __future__ import annotations

import contextlib
import os
import pickle
import sys
from functools import cache as memoize
from pathlib import Path
from typing import TYPE_CHECKING

from metah_py import cache
from metah_py.diagnostics import Diagnostic
from metah_py.resources import grammar

if TYPE_CHECKING:
    from metah_py.lang.lower import Lowered
    from metah_py.lang.source import Layout

__all__ = ["KEEP", "load", "store"]

FORMAT = "mh-parse-1"
KEEP = 256
"""How many parsed files the cache keeps (the oldest entries are removed beyond)."""
KEEP_BYTES = 256 * 2**20
"""How many bytes of parsed files the cache keeps (the oldest entries go first)."""
MAX_ENTRY_BYTES = 32 * 2**20
"""A parsed file bigger than this is not remembered."""

_PREFIX = "parse"
_PACKAGE = Path(__file__).resolve().parent.parent


@memoize
def _stamp() -> bytes:
    """What every entry depends on besides the file itself (computed once a process)."""
    parts = [FORMAT, sys.version, grammar("metah.tx").read_text(encoding="utf-8")]
    files = sorted([*(_PACKAGE / "lang").glob("*.py"), *(_PACKAGE / "model").glob("*.py"),
                    _PACKAGE / "diagnostics.py", _PACKAGE / "codes.py"])
    for dist in ("textx", "arpeggio"):
        files += _distribution_files(dist, parts)
    for f in files:
        try:
            st = os.stat(f)
        except OSError:
            parts.append(f"{f}:missing")
            continue
        parts.append(f"{f}:{st.st_size}:{st.st_mtime_ns}")
    return "\0".join(parts).encode("utf-8")


def _distribution_files(dist: str, parts: list[str]) -> list[Path]:
    """The modules of an installed package (found without importing it) and, into
    ``parts``, the names of its ``*.dist-info`` folders (they carry the version)."""
    from importlib.util import find_spec

    spec = find_spec(dist)
    if spec is None or not spec.origin:
        parts.append(f"{dist}:absent")
        return []
    package = Path(spec.origin).parent
    try:
        infos = sorted(n for n in os.listdir(package.parent)
                       if n.lower().startswith(dist + "-") and n.endswith(".dist-info"))
    except OSError:
        infos = []
    parts.append(f"{dist}:{package}:{','.join(infos)}")
    return sorted(package.glob("*.py"))


def _key(path: str, text: str) -> bytes:
    return _stamp() + b"\0" + path.encode("utf-8") + b"\0" + text.encode("utf-8")


def _name(path: str) -> str:
    # one entry per file name (and installation): an edited file replaces its entry
    return cache.entry_name(_PREFIX, _stamp() + b"\0" + path.encode("utf-8"))


def load(path: str, text: str, *, layout: bool
         ) -> tuple[Lowered, list[Diagnostic], Layout | None] | None:
    """What parsing ``text`` (the content of ``path``) produced, if remembered (with its
    layout when ``layout`` is asked for), else ``None``."""
    if cache.disabled():
        return None
    payload = cache.read(_name(path), _key(path, text))
    if payload is None:
        return None
    try:
        lowered, diags, lay = pickle.loads(payload)
    except Exception:  # a damaged or foreign entry: parse again
        return None
    if layout and lay is None:
        return None
    return lowered, diags, lay


def store(path: str, text: str, lowered: Lowered, diags: list[Diagnostic],
          layout: Layout | None) -> None:
    """Remember what parsing ``text`` (the content of ``path``) produced."""
    if cache.disabled():
        return
    try:
        payload = pickle.dumps((lowered, diags, layout), protocol=pickle.HIGHEST_PROTOCOL)
    except Exception:  # something that does not pickle: do not remember the file
        return
    if len(payload) > MAX_ENTRY_BYTES:
        return
    if cache.write(_name(path), _key(path, text), payload):
        _prune()


def _prune() -> None:
    """Keep the most recently written entries: at most :data:`KEEP` of them, and at most
    :data:`KEEP_BYTES` in all."""
    entries: list[tuple[int, int, str]] = []
    try:
        for e in os.scandir(cache.cache_dir()):  # written just now: there is a directory
            if e.name.startswith(_PREFIX + "-") and e.name.endswith(".pickle"):
                try:
                    st = e.stat()
                except OSError:  # removed meanwhile by another process
                    continue
                entries.append((st.st_mtime_ns, st.st_size, e.path))
    except (OSError, RuntimeError):
        return
    entries.sort(reverse=True)  # newest first
    kept = total = 0
    for _, size, p in entries:
        kept, total = kept + 1, total + size
        if kept > KEEP or total > KEEP_BYTES:
            with contextlib.suppress(OSError):  # another process removed it first
                os.unlink(p)
