"""Where the shared MissionLab corpus is: ``$METAH_MLAB_DIR``, default ``../shared/mlab``
relative to the repository root. Tests skip when it is absent, except under ``CI=true``,
where its absence is a failure."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[2]


def mlab_dir() -> Path:
    return Path(os.environ.get("METAH_MLAB_DIR", str(ROOT.parent / "shared" / "mlab")))


def require_mlab() -> Path:
    d = mlab_dir()
    if not (d / "expected" / "INDEX.tsv").is_file():
        msg = f"MissionLab corpus not found at {d} (set METAH_MLAB_DIR)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    return d


def rows(result: str = "ok") -> list[tuple[str, str, str]]:
    """(cdl_path, robot, json path) of every INDEX.tsv row whose ``mlab_result`` is
    ``result`` (``ok``, ``fails``, ``no-robot``); [] if the corpus is absent."""
    index = mlab_dir() / "expected" / "INDEX.tsv"
    if not index.is_file():
        return []
    out = []
    for line in index.read_text(encoding="utf-8").splitlines()[1:]:
        cols = line.split("\t") + [""] * 8
        if cols[6] == result:
            out.append((cols[0], cols[1], cols[7]))
    return out


def ok_rows() -> list[tuple[str, str, str]]:
    """(cdl_path, robot, json path) of every network MissionLab produced; [] if absent."""
    return rows("ok")
