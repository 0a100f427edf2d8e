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


def ok_rows() -> list[tuple[str, str, str]]:
    """(cdl_path, robot, json path) of every network MissionLab produced; [] if absent."""
    index = mlab_dir() / "expected" / "INDEX.tsv"
    if not index.is_file():
        return []
    rows = []
    for line in index.read_text(encoding="utf-8").splitlines()[1:]:
        cols = line.split("\t")
        if len(cols) >= 8 and cols[6] == "ok":
            rows.append((cols[0], cols[1], cols[7]))
    return rows
