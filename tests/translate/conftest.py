"""Fixtures for the MissionLab translator tests.

The real MissionLab corpus (library, missions, expected networks) is licensed test
data and never copied into the repository: tests read it from ``$METAH_MLAB_DIR``
(default ``../shared/mlab`` relative to the repository root). Without it the tests that
need it are skipped with a message, except under ``CI=true``, where a missing corpus is
a failure.
"""

from __future__ import annotations

import csv
import os
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def mlab_dir() -> Path:
    """Where the corpus lives (it may not exist)."""
    env = os.environ.get("METAH_MLAB_DIR")
    return Path(env) if env else (REPO / ".." / "shared" / "mlab").resolve()


def mlab_available() -> bool:
    d = mlab_dir()
    return (d / "library").is_dir() and (d / "expected" / "INDEX.tsv").is_file()


def require_mlab() -> Path:
    """The corpus folder, or skip (fail under ``CI=true``) when it is absent."""
    d = mlab_dir()
    if not mlab_available():
        msg = (f"MissionLab corpus not found at {d} (set METAH_MLAB_DIR to the folder "
               "holding library/, cdl/ and expected/)")
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return d


@pytest.fixture(scope="session")
def mlab() -> Path:
    """The MissionLab corpus folder (``library/``, ``cdl/``, ``expected/``)."""
    return require_mlab()


def mlab_index() -> list[tuple[str, str, list[dict[str, str]]]]:
    """``expected/INDEX.tsv`` grouped by mission: (cdl path, result, rows)."""
    if not mlab_available():
        return [("<corpus missing>", "missing", [])]
    path = mlab_dir() / "expected" / "INDEX.tsv"
    with path.open(encoding="utf-8") as fh:
        rows = list(csv.DictReader(fh, delimiter="\t"))
    by: dict[str, list[dict[str, str]]] = {}
    for r in rows:
        by.setdefault(r["cdl_path"], []).append(r)
    return [(p, rs[0]["mlab_result"], rs) for p, rs in by.items()]


def pytest_generate_tests(metafunc: pytest.Metafunc) -> None:
    """Parametrize ``mlab_case`` over the corpus index (one case per mission) and
    ``mlab_ok_case`` over the missions MissionLab compiled."""
    if "mlab_case" in metafunc.fixturenames:
        cases = mlab_index()
        metafunc.parametrize("mlab_case", cases, ids=[c[0] for c in cases])
    if "mlab_ok_case" in metafunc.fixturenames:
        ok = [c for c in mlab_index() if c[1] in ("ok", "missing")]
        metafunc.parametrize("mlab_ok_case", ok, ids=[c[0] for c in ok])
