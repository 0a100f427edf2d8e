"""Fixtures for the robot tests: translated corpus missions (cached per session)."""

from __future__ import annotations

from collections.abc import Callable
from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.translate import cnl
from metah_py.translate.emit import Options, Translation
from metah_py.translate.pipeline import load_networks, translate_all
from metah_py.translate.profile import load_profile
from tests.translate.mlab_paths import ROOT, require_mlab

PIONEER = ROOT / "models" / "profiles" / "pioneer.toml"

_CACHE: dict[str, list[Translation]] = {}


@pytest.fixture(scope="session")
def translated() -> Callable[[str], list[Translation]]:
    """``translated("demos/.../x.cdl")``: the mission's translations (pioneer profile)."""
    mlab = require_mlab()

    def get(rel: str) -> list[Translation]:
        if rel not in _CACHE:
            d = Diagnostics()
            lib = mlab / "library"
            prof = load_profile(PIONEER, d)
            assert prof is not None
            nets = load_networks(mlab / "cdl" / rel, lib, d)
            trs = translate_all(nets, prof, cnl.library_index(lib, d), Options(), d)
            assert trs, [x.render() for x in d.errors]
            _CACHE[rel] = trs
        return _CACHE[rel]

    return get


@pytest.fixture(scope="session")
def overlays() -> Path:
    return require_mlab() / "overlays"
