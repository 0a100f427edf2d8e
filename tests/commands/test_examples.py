"""``metah examples``: lists the bundled models and copies them (with the files they use)
so that the copies check cleanly outside the tree."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.cli import main
from tests.conftest import ROOT


def test_lists_every_bundled_model(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["examples"]) == 0
    out = capsys.readouterr().out
    listed = [line.split()[0] for line in out.splitlines()]
    assert listed == sorted(p.stem for p in (ROOT / "models").glob("*.mh"))
    assert "Figure 8" in out  # the first comment line says what each one is


def test_copies_and_the_copies_check(tmp_path: Path,
                                     capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "ex"
    assert main(["examples", "figure8", "multimode_robot.mh", "-o", str(out)]) == 0
    written = {Path(p).relative_to(out).as_posix() for p in capsys.readouterr().out.split()}
    assert {"figure8.mh", "multimode_robot.mh", "profiles/pioneer.toml"} <= written
    assert "goto_xy.mh" not in written
    assert (out / "figure8.mh").read_bytes() == (ROOT / "models" / "figure8.mh").read_bytes()
    assert main(["check", str(out / "figure8.mh"), str(out / "multimode_robot.mh")]) == 0


def test_unknown_name_is_a_usage_error(tmp_path: Path,
                                       capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["examples", "nosuch", "-o", str(tmp_path / "x")]) == 2
    assert "no example nosuch" in capsys.readouterr().err
    assert not (tmp_path / "x").exists()
