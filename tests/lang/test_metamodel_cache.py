"""The metamodel cache (metah_py/lang/metamodel_cache.py, metah_py/cache.py).

A metamodel loaded from the cache must parse every text exactly as one built in the
process: same textX tree (rule classes, attributes, positions), same lowered model, same
diagnostics, for valid models (the round-trip strategies) and broken ones (mutations).
An entry for another key, a damaged entry or an unwritable directory must never be used
or fail a command: the metamodel is then built (and stored again when possible).
"""

from __future__ import annotations

import os
import subprocess
import sys
import threading
from collections.abc import Iterator
from pathlib import Path
from typing import Any
from unittest import mock

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from textx import metamodel_from_str

from metah_py import cache
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file, load_text, parser
from metah_py.lang import metamodel_cache as mc
from metah_py.lang.printer import format_system
from metah_py.model import System
from metah_py.resources import grammar
from tests.conftest import ROOT
from tests.lang.strategies import systems

OPTIONS = {"autokwd": True, "auto_init_attributes": False, "memoization": False}


def _grammar_text() -> str:
    return parser._COMMENT_RULE.sub("", grammar("metah.tx").read_text(encoding="utf-8"))


@pytest.fixture(autouse=True)
def _own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv("METAH_CACHE_DIR", str(d))
    monkeypatch.delenv("METAH_NO_CACHE", raising=False)
    return d


# one metamodel built here, and one that went through the cache's pickle, for all tests
_BUILT = metamodel_from_str(_grammar_text(), **OPTIONS)
_blob = mc.dumps(metamodel_from_str(_grammar_text(), **OPTIONS))
assert _blob is not None
_LOADED = mc.loads(_blob)


def _tree(obj: Any, depth: int = 0) -> Any:
    """The textX tree as nested tuples: rule class, positions, every attribute
    (references by the class and position of their target)."""
    if isinstance(obj, list):
        return ("list", tuple(_tree(x, depth) for x in obj))
    attrs = getattr(type(obj), "_tx_attrs", None)
    if attrs is None:
        return (type(obj).__name__, obj)
    out = []
    for name, meta in attrs.items():
        value = getattr(obj, name, None)
        if meta.cont:
            out.append((name, _tree(value, depth + 1)))
        else:
            targets = value if isinstance(value, list) else [value]
            out.append((name, tuple((type(t).__name__, getattr(t, "_tx_position", None))
                                    for t in targets)))
    return (type(obj).__name__, obj._tx_position, obj._tx_position_end, tuple(out))


def _parse_with(mm: Any, text: str) -> tuple[Any, System | None, str, list[str]]:
    """The textX tree, the model (and its repr: equality leaves spans out), the
    diagnostics."""
    diags = Diagnostics()
    with mock.patch.object(parser, "metamodel", lambda comments=True: mm):
        tree = parser.parse_text(text, "<t>", Diagnostics())
        system = load_text(text, "<t>", diags)
    return (None if tree is None else _tree(tree), system, repr(system),
            [d.render() for d in diags.sorted()])


@settings(max_examples=30, deadline=None)
@given(systems())
def test_cached_metamodel_parses_like_a_built_one(system: System) -> None:
    text = format_system(system)
    built = _parse_with(_BUILT, text)
    assert built[1] is not None, built[3]
    assert _parse_with(_LOADED, text) == built


@settings(max_examples=50, deadline=None)
@given(systems(), st.data())
def test_cached_metamodel_reports_broken_text_alike(system: System, data: st.DataObject
                                                     ) -> None:
    text = format_system(system)
    pos = data.draw(st.integers(0, len(text)))
    cut = data.draw(st.integers(0, 3))
    insert = data.draw(st.sampled_from(["", ";", "end", "x", "(", "->", "10 ms", "\n", "}"]))
    broken = text[:pos] + insert + text[pos + cut:]
    assert _parse_with(_LOADED, broken) == _parse_with(_BUILT, broken)


def test_example_models_parse_alike() -> None:
    for path in sorted((ROOT / "models").glob("*.mh")):
        text = path.read_text(encoding="utf-8")
        assert _parse_with(_LOADED, text) == _parse_with(_BUILT, text), path


def test_syntax_errors_are_worded_alike() -> None:
    for text in ("process p is\n  period => 10 ms\nend q;\n", "processor cpu is", "$",
                 "process p is period => ; end p;"):
        built, loaded = _parse_with(_BUILT, text), _parse_with(_LOADED, text)
        assert loaded == built
        assert built[3], text


# --------------------------------------------------------------------------- the store

def _entries(d: Path) -> list[Path]:
    return sorted(d.glob("metamodel-*.pickle")) if d.is_dir() else []


class _Builds:
    def __init__(self) -> None:
        self.count = 0

    def __call__(self) -> Any:
        self.count += 1
        return metamodel_from_str(_grammar_text(), **OPTIONS)


def test_second_load_comes_from_the_cache(_own_cache: Path) -> None:
    build = _Builds()
    first = mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    assert build.count == 1 and len(_entries(_own_cache)) == 1
    second = mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    assert build.count == 1, "the entry was not used"
    assert second is not first
    text = (ROOT / "models" / "figure8.mh").read_text(encoding="utf-8")
    assert _parse_with(second, text) == _parse_with(first, text)


def test_a_changed_grammar_or_option_is_rebuilt(_own_cache: Path) -> None:
    build = _Builds()
    mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    other = _grammar_text() + "\n// changed\n"
    mc.load_or_build("t", other, OPTIONS, lambda: metamodel_from_str(other, **OPTIONS))
    assert len(_entries(_own_cache)) == 2
    keys = {mc.cache_key(_grammar_text(), OPTIONS), mc.cache_key(other, OPTIONS),
            mc.cache_key(_grammar_text(), {**OPTIONS, "memoization": True})}
    assert len(keys) == 3


def test_the_key_follows_the_versions(monkeypatch: pytest.MonkeyPatch) -> None:
    import arpeggio
    import textx

    before = mc.cache_key(_grammar_text(), OPTIONS)
    monkeypatch.setattr(textx, "__version__", "0.0.0-other")
    assert mc.cache_key(_grammar_text(), OPTIONS) != before
    monkeypatch.undo()
    monkeypatch.setattr(arpeggio, "__version__", "0.0.0-other")
    assert mc.cache_key(_grammar_text(), OPTIONS) != before
    monkeypatch.undo()
    monkeypatch.setattr(sys, "version", sys.version + " other")
    assert mc.cache_key(_grammar_text(), OPTIONS) != before
    monkeypatch.undo()
    monkeypatch.setattr(mc, "FORMAT", mc.FORMAT + "-next")
    assert mc.cache_key(_grammar_text(), OPTIONS) != before


def _damage_cases(payload_of: bytes) -> Iterator[tuple[str, bytes]]:
    yield "truncated", payload_of[: len(payload_of) // 2]
    yield "empty", b""
    flipped = bytearray(payload_of)
    flipped[-10] ^= 0xFF
    yield "payload byte flipped", bytes(flipped)
    yield "not a cache file", b"\x80\x05garbage"


@pytest.mark.parametrize("case", ["truncated", "empty", "payload byte flipped",
                                  "not a cache file", "stale key", "stale key, same length",
                                  "valid digest, bad pickle"])
def test_a_damaged_or_stale_entry_is_rebuilt(_own_cache: Path, case: str) -> None:
    build = _Builds()
    mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    (entry,) = _entries(_own_cache)
    good = entry.read_bytes()
    key = mc.cache_key(_grammar_text(), OPTIONS)
    if case == "stale key":  # an entry written for another grammar, under this name
        other = key.replace(b"Model:", b"Model :", 1)
        assert other != key
        cache.write(entry.name, other, _blob)
    elif case == "stale key, same length":
        other = key.replace(b"Model:", b"Modem:", 1)
        assert other != key and len(other) == len(key)
        cache.write(entry.name, other, _blob)
    elif case == "valid digest, bad pickle":
        cache.write(entry.name, key, b"\x80\x05not a metamodel")
    else:
        entry.write_bytes(dict(_damage_cases(good))[case])
    assert cache.read(entry.name, key) is None or case == "valid digest, bad pickle"
    mm = mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    assert build.count == 2, "the damaged entry was used"
    assert entry.read_bytes() == good or cache.read(entry.name, key) is not None
    text = (ROOT / "models" / "goto_xy.mh").read_text(encoding="utf-8")
    assert _parse_with(mm, text) == _parse_with(_BUILT, text)
    mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    assert build.count == 2, "the rebuilt entry was not stored again"


def test_an_unwritable_cache_only_builds(tmp_path: Path, monkeypatch: pytest.MonkeyPatch
                                         ) -> None:
    blocker = tmp_path / "a-file"
    blocker.write_text("not a directory")
    monkeypatch.setenv("METAH_CACHE_DIR", str(blocker / "cache"))
    build = _Builds()
    for _ in range(2):
        mm = mc.load_or_build("t", _grammar_text(), OPTIONS, build)
        assert mm is not None
    assert build.count == 2
    assert not cache.write("x", b"k", b"data")
    diags = Diagnostics()
    assert load_file(ROOT / "models" / "goto_xy.mh", diags) is not None


def test_the_cache_can_be_turned_off(_own_cache: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("METAH_NO_CACHE", "1")
    build = _Builds()
    mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    mc.load_or_build("t", _grammar_text(), OPTIONS, build)
    assert build.count == 2 and not _own_cache.exists()


@pytest.mark.skipif(not hasattr(os, "geteuid") or os.geteuid() != 0,
                    reason="needs root to give a file to another user")
def test_an_entry_of_another_user_is_not_loaded(_own_cache: Path) -> None:
    assert cache.write("x", b"k", b"payload")
    assert cache.read("x", b"k") == b"payload"
    os.chown(_own_cache / "x", 12345, -1)
    assert cache.read("x", b"k") is None


def test_no_home_directory_means_no_cache(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.delenv("METAH_CACHE_DIR")
    monkeypatch.delenv("XDG_CACHE_HOME", raising=False)

    def no_home() -> Path:
        raise RuntimeError("Could not determine home directory.")

    monkeypatch.setattr(Path, "home", staticmethod(no_home))
    assert not cache.write("x", b"k", b"data")
    assert cache.read("x", b"k") is None
    build = _Builds()
    assert mc.load_or_build("t", _grammar_text(), OPTIONS, build) is not None
    assert build.count == 1
    assert load_file(ROOT / "models" / "goto_xy.mh", Diagnostics()) is not None


def test_where_the_cache_lives(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setenv("METAH_CACHE_DIR", str(tmp_path / "explicit"))
    assert cache.cache_dir() == tmp_path / "explicit"
    monkeypatch.delenv("METAH_CACHE_DIR")
    monkeypatch.setenv("XDG_CACHE_HOME", str(tmp_path / "xdg"))
    assert cache.cache_dir() == tmp_path / "xdg" / "metah-py"
    monkeypatch.delenv("XDG_CACHE_HOME")
    monkeypatch.setenv("HOME", str(tmp_path / "home"))
    assert cache.cache_dir() == tmp_path / "home" / ".cache" / "metah-py"


def test_a_reader_never_sees_half_an_entry(_own_cache: Path) -> None:
    """Writers replace the entry while a reader reads it: every read is one complete
    payload (or none yet)."""
    payloads = [bytes([i]) * (200_000 + i) for i in range(8)]
    seen: list[bytes | None] = []
    stop = threading.Event()

    def reader() -> None:
        while not stop.is_set():
            seen.append(cache.read("e", b"k"))

    t = threading.Thread(target=reader)
    t.start()
    try:
        for _ in range(6):
            for p in payloads:
                assert cache.write("e", b"k", p)
    finally:
        stop.set()
        t.join()
    assert seen and all(s is None or s in payloads for s in seen)
    assert not list(_own_cache.glob("*.tmp")), "a temporary file was left behind"


# --------------------------------------------------------------------------- commands

def _metah(*args: str, env: dict[str, str]) -> subprocess.Popen[str]:
    return subprocess.Popen([sys.executable, "-m", "metah_py.cli", *args], cwd=ROOT,
                            env={**os.environ, **env}, text=True,
                            stdout=subprocess.PIPE, stderr=subprocess.PIPE)


def test_concurrent_commands_share_one_cache(_own_cache: Path, tmp_path: Path) -> None:
    """Four commands start at once on an empty cache (they all build and write), then
    one more loads the entry: the same output each time, and the same as with the cache
    off."""
    bad = tmp_path / "bad.mh"
    bad.write_text("process p is\n  period => 10 ms;\nend q;\nprocessor cpu is\n",
                   encoding="utf-8")
    env = {"METAH_CACHE_DIR": str(_own_cache)}
    runs = [_metah("check", "models/figure8.mh", str(bad), env=env) for _ in range(4)]
    results = [(p.wait(timeout=300), *p.communicate()) for p in runs]
    assert len(_entries(_own_cache)) == 1
    after = _metah("check", "models/figure8.mh", str(bad), env=env)
    results.append((after.wait(timeout=300), *after.communicate()))
    off = _metah("check", "models/figure8.mh", str(bad), env={"METAH_NO_CACHE": "1"})
    expected = (off.wait(timeout=300), *off.communicate())
    assert expected[0] == 1 and "error" in expected[1]
    assert all(r == expected for r in results)
    fmt = [_metah("fmt", "models/figure8.mh", env=e)
           for e in (env, {"METAH_NO_CACHE": "1"})]
    outs = [(p.wait(timeout=300), *p.communicate()) for p in fmt]
    assert outs[0] == outs[1] and outs[0][0] == 0
    assert not list(_own_cache.glob("*.tmp"))
