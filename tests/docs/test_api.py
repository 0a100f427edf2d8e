"""The public Python API's examples are true: the doctests in ``metah_py/api.py`` and in
``docs/api.md`` run against the bundled models."""

from __future__ import annotations

import doctest

import metah_py
import metah_py.api
from tests.conftest import ROOT


def test_api_module_doctests() -> None:
    res = doctest.testmod(metah_py.api, optionflags=doctest.ELLIPSIS)
    assert res.attempted > 5 and res.failed == 0


def test_docs_api_md_doctests() -> None:
    res = doctest.testfile(str(ROOT / "docs" / "api.md"), module_relative=False,
                           optionflags=doctest.ELLIPSIS)
    assert res.attempted > 5 and res.failed == 0


def test_the_package_exposes_the_api_lazily() -> None:
    assert metah_py.load is metah_py.api.load
    assert metah_py.analyze is metah_py.api.analyze and metah_py.simulate is metah_py.api.simulate
    assert set(metah_py.__all__) >= {"load", "analyze", "simulate", "DiagnosticError"}
