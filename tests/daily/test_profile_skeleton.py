"""``mlab2mh profile-skeleton``: the profile it writes is complete for the mission (it
translates as it is: no missing execution time or period), and names every procedure."""

from __future__ import annotations

import tomllib
from pathlib import Path

import pytest

from metah_py.cli import mlab2mh
from metah_py.diagnostics import Diagnostics
from metah_py.translate.pipeline import load_networks
from tests.translate.mlab_paths import require_mlab

MISSIONS = ["demos/ao-fnc_demos/sample-type-I-bidder.cdl",
            "demos/ao-fnc_demos/sample-type-I-intercept.cdl"]


@pytest.mark.parametrize("mission", MISSIONS)
def test_skeleton_translates_as_it_is(mission: str, tmp_path: Path,
                                      capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    cdl, lib = mlab / "cdl" / mission, mlab / "library"
    if not cdl.is_file():
        pytest.skip(f"{cdl} not in the corpus")
    profile = tmp_path / "p.toml"
    assert mlab2mh(["profile-skeleton", str(cdl), "--library", str(lib), "-o",
                    str(profile)]) == 0
    capsys.readouterr()
    data = tomllib.loads(profile.read_text(encoding="utf-8"))
    nets = load_networks(cdl, lib, Diagnostics())
    defined = {p.name for net in nets for p in net.procedures}
    used = {n.proc for net in nets for n in net.nodes} - defined
    assert set(data["execution"]["procedures"]) == used
    assert data["periods"]["procedures"], "a mission has sensors or parameter sources"
    assert mlab2mh(["translate", str(cdl), "--library", str(lib), "--profile", str(profile),
                    "-o", str(tmp_path / "out")]) == 0
    err = capsys.readouterr().err
    for code in ("ML401", "ML402", "ML403"):
        assert code not in err


def test_skeleton_to_stdout_and_errors(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    mlab = require_mlab()
    cdl = mlab / "cdl" / MISSIONS[1]
    assert mlab2mh(["profile-skeleton", str(cdl), "--library", str(mlab / "library")]) == 0
    out = capsys.readouterr().out
    assert out.startswith("# mlab2mh timing profile skeleton") and "PLACEHOLDER" in out
    tomllib.loads(out)
    missing = tmp_path / "nope.cdl"
    assert mlab2mh(["profile-skeleton", str(missing), "--library", str(mlab / "library")]) == 1
