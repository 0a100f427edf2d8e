"""The docs say what the tools do: the tutorial's transcript, the exit-status table and
the list of diagnostic codes are checked against the code."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

from metah_py import codes, exit_status
from metah_py.cli import main
from tests.conftest import ROOT

DOCS = ROOT / "docs"


def _block_after(text: str, marker: str) -> str:
    """The fenced block that follows ``marker``."""
    at = text.index(marker)
    m = re.compile(r"```\n(.*?)```", re.S).search(text, at)
    assert m is not None, marker
    return m.group(1)


def test_tutorial_check_transcript_is_true(tmp_path: Path,
                                           capsys: pytest.CaptureFixture[str],
                                           monkeypatch: pytest.MonkeyPatch) -> None:
    text = (DOCS / "tutorial.md").read_text(encoding="utf-8")
    (tmp_path / "robot.mh").write_text(_block_after(text, "Save as `robot.mh`:"),
                                       encoding="utf-8")
    transcript = _block_after(text, "## 2. Check it")
    command, *expected = transcript.splitlines()
    assert command == "$ metah check robot.mh"
    monkeypatch.chdir(tmp_path)
    rc = main(["check", "robot.mh"])
    out, err = capsys.readouterr()
    assert rc == 1
    assert (err + out).splitlines() == expected


def test_tutorial_analyze_transcripts_start_as_documented(
        tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    text = (DOCS / "tutorial.md").read_text(encoding="utf-8")
    model = _block_after(text, "Save as `robot.mh`:").replace(
        "execution_time => 25;", "execution_time => 25 ms;").replace(
        "sonar.obstacles -> pilot.obstacle;", "sonar.obstacles -> pilot.obstacles;\n  on cpu;")
    (tmp_path / "robot.mh").write_text(model, encoding="utf-8")
    monkeypatch.chdir(tmp_path)
    for marker, argv in (("$ metah analyze robot.mh", ["robot.mh"]),
                         ("$ metah analyze models/figure8.mh",
                          [str(ROOT / "models" / "figure8.mh")])):
        at = text.index(marker)
        shown = text[at:text.index("```", at)].splitlines()[1:]
        main(["analyze", *argv])
        out = capsys.readouterr().out.splitlines()
        head = shown[:shown.index("  ...")] if "  ..." in shown else shown
        assert out[:len(head)] == head, marker


def test_exit_status_table_is_documented() -> None:
    cli = (DOCS / "cli.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| (\d+) \| (.+) \|$", cli, re.M))
    assert sorted(int(k) for k in rows) == sorted(code for code, _ in exit_status.TABLE)


def test_every_diagnostic_code_is_documented() -> None:
    page = (DOCS / "codes.md").read_text(encoding="utf-8")
    rows = dict(re.findall(r"^\| ((?:MH|ML)\d{3}) \| (.+?) \|", page, re.M))
    for code in codes.REGISTRY.values():
        assert code.code in rows, f"{code.code} ({code.title}) is not in docs/codes.md"
        assert rows[code.code] == code.title, code.code
    assert set(rows) <= set(codes.REGISTRY), "docs/codes.md lists codes that do not exist"
