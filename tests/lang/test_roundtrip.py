"""parse -> print -> parse gives an equal model (hypothesis), and printing is idempotent."""

from __future__ import annotations

from pathlib import Path

from hypothesis import given, settings

from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file, load_text
from metah_py.lang.printer import format_system
from metah_py.lang.times import format_time, parse_time
from metah_py.model import System
from tests.conftest import ROOT
from tests.lang.strategies import positive, systems


@settings(max_examples=150, deadline=None)
@given(systems())
def test_print_parse_roundtrip(system: System) -> None:
    text = format_system(system)
    diags = Diagnostics()
    again = load_text(text, "<printed>", diags)
    assert not diags.has_errors, (text, diags.items)
    assert again == system
    assert format_system(again) == text


@given(positive)
def test_time_format_is_exact(ns: int) -> None:
    assert parse_time(format_time(ns)) == ns


def test_bundled_models_roundtrip() -> None:
    for path in sorted((ROOT / "models").glob("*.mh")):
        diags = Diagnostics()
        system = load_file(path, diags)
        assert system is not None and not diags.has_errors, diags.items
        text = format_system(system, only_path=str(path))
        again = load_text(text, str(path), diags, base=Path(path).parent)
        assert again == system, path
