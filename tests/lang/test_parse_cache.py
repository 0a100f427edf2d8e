"""The parse cache (metah_py/lang/parse_cache.py): a file loaded from the cache gives
exactly what parsing it gives (model, diagnostics in order, fmt's layout and output), an
edited file or an edited import is parsed again, and a remembered file needs no textX.
"""

from __future__ import annotations

import os
import shutil
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file, load_with_layout, parse_cache
from metah_py.lang.printer import format_system
from metah_py.model import System
from tests.conftest import ROOT
from tests.lang.strategies import systems


@pytest.fixture(autouse=True)
def _own_cache(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> Path:
    d = tmp_path / "cache"
    monkeypatch.setenv("METAH_CACHE_DIR", str(d))
    monkeypatch.delenv("METAH_NO_CACHE", raising=False)
    return d


def _entries(d: Path) -> list[Path]:
    return sorted(d.glob("parse-*.pickle")) if d.is_dir() else []


def _load(path: Path) -> tuple[System | None, str, list[str]]:
    """The model (its repr too: equality leaves spans out), the diagnostics in order."""
    diags = Diagnostics()
    system = load_file(path, diags)
    return system, repr(system), [d.render() + repr(d.span) for d in diags]


def _fmt(path: Path) -> tuple[str | None, list[str]]:
    diags = Diagnostics()
    loaded = load_with_layout(path, diags)
    text = None if loaded is None else format_system(loaded[0], only_path=str(path),
                                                      layout=loaded[1])
    return text, [d.render() for d in diags]


def _uncached(fn, path: Path, monkeypatch: pytest.MonkeyPatch):  # type: ignore[no-untyped-def]
    with monkeypatch.context() as m:
        m.setenv("METAH_NO_CACHE", "1")
        return fn(path)


_COMMENTED = st.sampled_from(["", "-- a comment\n", "\n\n-- two\n-- lines\n"])


@settings(max_examples=25, deadline=None,
          suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(systems(), _COMMENTED, st.sampled_from([
    "",  # errors that lowering reports (MH311, MH203, MH207): remembered with the file
    "process bad_ is\nattributes\n  period => 10 zz;\n  deadline => 5;\nend q;\n",
    "type end;\n"]))
def test_a_remembered_file_loads_as_parsed(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                           _own_cache: Path, system: System, comment: str,
                                           extra: str) -> None:
    """Generated models (with comments, and with errors lowering reports): the cached
    load (a miss that stores, then a hit) equals the uncached load, diagnostics
    included, and fmt prints the same text from a remembered layout."""
    f = tmp_path / "m.mh"
    f.write_text(comment + format_system(system) + extra, encoding="utf-8")
    shutil.rmtree(_own_cache, ignore_errors=True)
    expected, expected_fmt = _uncached(_load, f, monkeypatch), _uncached(_fmt, f, monkeypatch)
    assert _load(f) == expected  # parsed and stored
    stored = bool(_entries(_own_cache))
    assert _load(f) == expected  # remembered
    assert _fmt(f) == expected_fmt  # layout not remembered yet: parsed again
    assert _fmt(f) == expected_fmt  # layout remembered
    assert _load(f) == expected
    assert stored or expected[0] is None


def test_example_models_load_as_parsed(monkeypatch: pytest.MonkeyPatch) -> None:
    for path in sorted((ROOT / "models").glob("*.mh")):
        expected = _uncached(_load, path, monkeypatch)
        expected_fmt = _uncached(_fmt, path, monkeypatch)
        for _ in range(2):
            assert _load(path) == expected, path
            assert _fmt(path) == expected_fmt, path


def test_an_edited_file_or_import_is_parsed_again(tmp_path: Path) -> None:
    lib = tmp_path / "lib.mh"
    main = tmp_path / "main.mh"
    lib.write_text("type Pose;\n", encoding="utf-8")
    main.write_text('import "lib.mh";\nprocessor cpu is\n  scheduling => rm;\nend cpu;\n',
                    encoding="utf-8")
    system, _, diags = _load(main)
    assert system is not None and [t.name for t in system.types] == ["Pose"], diags
    lib.write_text("type Pose;\ntype Twist;\n", encoding="utf-8")
    system, _, _ = _load(main)
    assert system is not None and [t.name for t in system.types] == ["Pose", "Twist"]
    main.write_text('import "lib.mh";\n', encoding="utf-8")
    system, _, _ = _load(main)
    assert system is not None and system.processors == ()
    # a one-byte edit the length does not show
    lib.write_text("type Posf;\ntype Twist;\n", encoding="utf-8")
    system, _, _ = _load(main)
    assert system is not None and [t.name for t in system.types] == ["Posf", "Twist"]


def test_changed_code_is_another_key(tmp_path: Path, monkeypatch: pytest.MonkeyPatch) -> None:
    f = tmp_path / "m.mh"
    f.write_text("type Pose;\n", encoding="utf-8")
    _load(f)
    parse_cache._stamp.cache_clear()
    lower = ROOT / "metah_py" / "lang" / "lower.py"
    st_ = lower.stat()
    try:
        os.utime(lower, ns=(st_.st_atime_ns, st_.st_mtime_ns + 1))
        assert parse_cache.load(str(f), "type Pose;\n", layout=False) is None
    finally:
        os.utime(lower, ns=(st_.st_atime_ns, st_.st_mtime_ns))
        parse_cache._stamp.cache_clear()
    assert parse_cache.load(str(f), "type Pose;\n", layout=False) is not None


def test_a_damaged_entry_is_parsed_again(tmp_path: Path, _own_cache: Path) -> None:
    f = tmp_path / "m.mh"
    f.write_text("type Pose;\n", encoding="utf-8")
    expected = _load(f)
    (entry,) = _entries(_own_cache)
    data = bytearray(entry.read_bytes())
    data[-5] ^= 0xFF
    entry.write_bytes(bytes(data))
    assert parse_cache.load(str(f), "type Pose;\n", layout=False) is None
    assert _load(f) == expected
    assert parse_cache.load(str(f), "type Pose;\n", layout=False) is not None


def test_the_cache_keeps_a_bounded_number_of_files(tmp_path: Path, _own_cache: Path,
                                                   monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(parse_cache, "KEEP", 5)
    for i in range(12):
        f = tmp_path / f"m{i}.mh"
        f.write_text(f"type T{i};\n", encoding="utf-8")
        _load(f)
    assert len(_entries(_own_cache)) == 5
    last = tmp_path / "m11.mh"
    assert parse_cache.load(str(last), "type T11;\n", layout=False) is not None
    size = _entries(_own_cache)[0].stat().st_size
    monkeypatch.setattr(parse_cache, "KEEP_BYTES", 3 * size + size // 2)
    _load(tmp_path / "m0.mh")
    assert len(_entries(_own_cache)) == 3
    monkeypatch.setattr(parse_cache, "MAX_ENTRY_BYTES", 10)
    big = tmp_path / "big.mh"
    big.write_text("type Big;\n", encoding="utf-8")
    _load(big)
    assert parse_cache.load(str(big), "type Big;\n", layout=False) is None


def test_texts_not_read_from_disk_are_not_remembered(_own_cache: Path) -> None:
    from metah_py.lang import load_text

    assert load_text("type Pose;\n", "<t>") is not None
    assert load_with_layout(ROOT / "models" / "goto_xy.mh", Diagnostics(),
                            text="type Pose;\n") is not None
    assert not _entries(_own_cache)


def test_syntax_errors_are_not_remembered(tmp_path: Path, _own_cache: Path) -> None:
    f = tmp_path / "m.mh"
    f.write_text("process p is\n", encoding="utf-8")
    first, second = _load(f), _load(f)
    assert first == second and first[0] is None and first[2]
    assert not _entries(_own_cache)


def test_a_remembered_model_needs_no_textx(_own_cache: Path) -> None:
    """The second `metah check` of the same files does not import textX (its import,
    importlib.metadata included, was ~0.05 s of every start)."""
    probe = ("import sys, io, contextlib; from metah_py.cli import main\n"
             "out = io.StringIO()\n"
             "with contextlib.redirect_stdout(out): rc = main(['check', sys.argv[1]])\n"
             "print(rc, 'textx' in sys.modules, out.getvalue().strip())\n")
    env = {**os.environ, "METAH_CACHE_DIR": str(_own_cache)}
    model = str(ROOT / "models" / "explore.mh")  # with an import
    runs = [subprocess.run([sys.executable, "-c", probe, model], capture_output=True,
                           text=True, env=env, cwd=ROOT, check=True).stdout.split(" ", 2)
            for _ in range(2)]
    assert runs[0][:2] == ["0", "True"]
    assert runs[1][:2] == ["0", "False"]
    assert runs[0][2] == runs[1][2]
