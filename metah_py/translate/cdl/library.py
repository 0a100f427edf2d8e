"""Loading the CDL library, with a content-hash cache of the loaded world.

Parsing the 676 KB library with textX takes a few seconds, so the loaded (and
reference-resolved) :class:`World` is pickled, keyed by a hash of the library files'
contents and of this package's grammar, in memory and in the per-user cache directory
(:func:`metah_py.cache.cache_dir`: ``$METAH_CACHE_DIR``, else
``$XDG_CACHE_HOME/metah-py``, default ``~/.cache/metah-py``; ``METAH_NO_CACHE=1`` keeps
it off the disk). An unwritable or corrupt cache is ignored: the library is then simply
parsed again.
"""

from __future__ import annotations

import hashlib
import os
import pickle
import sys
from pathlib import Path

from metah_py import cache, codes
from metah_py.diagnostics import Diagnostics, Span
from metah_py.resources import grammar

from .parse import parse_file
from .world import ARCHES, World

PREFIXES = ("default", "agents")
_CACHE_VERSION = "cdl-world-4"
_memory: dict[str, bytes] = {}


def library_files(library: Path) -> list[Path]:
    """The library files in MissionLab's loading order (FORMATS.md §3)."""
    out: list[Path] = []
    for prefix in PREFIXES:
        out.append(library / f"{prefix}.gen")
        for arch in ARCHES:
            f = library / f"{prefix}.{arch}"
            if f.is_file():
                out.append(f)
    return out


MARKERS = tuple(f"{prefix}.gen" for prefix in PREFIXES)
"""Files every CDL library has (``default.gen``, ``agents.gen``): checked before anything
is read, so a wrong ``--library`` fails at once however big the folder is."""


def check_library(library: Path, diags: Diagnostics) -> bool:
    """Is ``library`` a CDL library folder (its marker files present)? ``ML104`` if not."""
    if not library.is_dir():
        diags.error(Span(str(library), 1, 1), codes.CDL_LIBRARY,
                    f"CDL library folder '{library}' does not exist")
        return False
    missing = [m for m in MARKERS if not (library / m).is_file()]
    for m in missing:
        diags.error(Span(str(library / m), 1, 1), codes.CDL_LIBRARY,
                    f"CDL library file '{m}' is missing: '{library}' is not a MissionLab "
                    "CDL library folder (it holds default.gen, agents.gen, default.AuRA, ...)")
    return not missing


def _cache_dir() -> Path:
    return cache.cache_dir()


def _key(files: list[Path]) -> str:
    h = hashlib.sha256(_CACHE_VERSION.encode())
    h.update(grammar("cdl.tx").read_bytes())
    for name in ("world.py", "parse.py", "ast.py", "library.py"):
        h.update((Path(__file__).parent / name).read_bytes())
    for f in files:
        h.update(f.name.encode())
        h.update(f.read_bytes())
    return h.hexdigest()[:32]


def load_library(library: Path, diags: Diagnostics) -> World | None:
    """A fresh world holding the loaded library, or None (with ``ML104``) if missing."""
    if not library.is_dir():
        diags.error(Span(str(library), 1, 1), codes.CDL_LIBRARY,
                    f"CDL library folder '{library}' does not exist")
        return None
    if not check_library(library, diags):
        return None
    files = library_files(library)
    try:
        key = _key(files)
    except OSError as exc:
        diags.error(Span(str(library), 1, 1), codes.CDL_IO, f"cannot read library: {exc}")
        return None
    blob = _memory.get(key)
    if blob is None:
        blob = _read_disk(key)
    if blob is not None:
        try:
            world: World = _loads(blob)
            world.diags = diags
            _memory[key] = blob
            return world
        except Exception:  # a corrupt cache: rebuild it
            blob = None
    from metah_py.progress import progress

    world = World(Diagnostics())
    with progress("reading the CDL library (cached for next time)", total=len(files)) as bar:
        for f in files:
            bar.advance(0, item=f.name)
            parsed = parse_file(f, world.diags)
            bar.advance(item=f.name)
            if parsed is None:
                continue
            world.load_file(parsed)
    world.resolve_pending()
    lib_diags = list(world.diags)
    world.diags = Diagnostics()
    blob = _dumps(world)
    diags.extend(lib_diags)
    if blob is None:
        world.diags = diags
        return world
    if not lib_diags:
        _memory[key] = blob
        _write_disk(key, blob)
    fresh: World = _loads(blob)
    fresh.diags = diags
    return fresh


def _dumps(world: World) -> bytes | None:
    limit = sys.getrecursionlimit()
    try:
        sys.setrecursionlimit(max(limit, 20000))
        return pickle.dumps(world, protocol=pickle.HIGHEST_PROTOCOL)
    except (RecursionError, pickle.PicklingError):
        return None
    finally:
        sys.setrecursionlimit(limit)


def _read_disk(key: str) -> bytes | None:
    if cache.disabled():
        return None
    try:
        return (_cache_dir() / f"{key}.pickle").read_bytes()
    except (OSError, RuntimeError):  # RuntimeError: no home directory
        return None


def _write_disk(key: str, blob: bytes) -> None:
    if cache.disabled():
        return
    try:
        d = _cache_dir()
        d.mkdir(parents=True, exist_ok=True)
        tmp = d / f"{key}.{os.getpid()}.tmp"
        tmp.write_bytes(blob)
        tmp.replace(d / f"{key}.pickle")
    except (OSError, RuntimeError):
        pass


def _loads(blob: bytes) -> World:
    limit = sys.getrecursionlimit()
    try:
        sys.setrecursionlimit(max(limit, 20000))
        world: World = pickle.loads(blob)
        return world
    finally:
        sys.setrecursionlimit(limit)
