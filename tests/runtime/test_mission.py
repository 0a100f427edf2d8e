"""A real MissionLab mission, translated by mlab2mh, runs with ``--synthetic``: exactly on
the virtual clock (every mode's processes, LET ages as analysed), and in real time with
process isolation (semantics only)."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from metah_py.cli import main, mlab2mh
from metah_py.runtime import RunOptions, load_application, run
from tests.runtime.helpers import ROOT
from tests.translate.mlab_paths import require_mlab

MISSION = "cdl/demos/usability_demos-1997/Task5/wander.cdl"


@pytest.fixture(scope="module")
def translated(tmp_path_factory: pytest.TempPathFactory) -> Path:
    mlab = require_mlab()
    out = tmp_path_factory.mktemp("mission")
    rc = mlab2mh(["translate", str(mlab / MISSION), "--library", str(mlab / "library"),
                  "--profile", str(ROOT / "models" / "profiles" / "pioneer.toml"),
                  "-o", str(out)])
    assert rc == 0
    models = sorted(out.glob("*.mh"))
    assert models
    return models[0]


def test_translated_mission_runs_synthetic_exactly(translated: Path) -> None:
    app = load_application(str(translated))
    assert len(app.modes) >= 2  # one mode per FSA state
    for mode in app.modes:
        res = run(app, options=RunOptions(duration_ns=3_000_000_000, isolation="none",
                                          clock="virtual", synthetic="worst",
                                          mode=mode.name))
        ran = {app.processes[r.process].name for r in res.records}
        assert ran == set(mode.processes)
        assert not any(f.kind in ("semantics", "stale", "overwritten", "miss")
                       for f in res.stats.findings)
        for c in res.stats.connections:
            if c.reads and c.analysed_max_age_ns is not None:
                assert c.analysed_min_age_ns <= c.min_age_ns <= c.max_age_ns
                assert c.max_age_ns <= c.analysed_max_age_ns


def test_translated_mission_runs_in_real_time(translated: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    rc = main(["run", str(translated), "--synthetic", "--duration", "600ms",
               "--format", "json"])
    doc = json.loads(capsys.readouterr().out)
    assert rc in (0, 5)  # figures on a loaded machine may exceed a profile's overheads
    assert doc["isolation"] == "process" and doc["schema"] == "metah-run/1"
    assert sum(p["jobs"] for p in doc["processes"]) > 0
    assert all(c["violations"] == 0 for c in doc["connections"])
    assert not any(f["kind"] in ("semantics", "exception") for f in doc["findings"])
