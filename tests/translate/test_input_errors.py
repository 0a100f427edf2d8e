"""Plausible bad input to the MissionLab front ends gets a located error, never an
internal error: empty or comment-only CDL, network JSON of the wrong shape, a folder
where a file belongs, a ``--library`` that is not a CDL library (refused before anything
under it is read)."""

from __future__ import annotations

from pathlib import Path

import pytest

from metah_py.cli import main as metah
from metah_py.cli import mlab2mh

PROFILE = Path(__file__).parent / "data" / "goto_xy.toml"


def run(capsys: pytest.CaptureFixture[str], tool: object, *argv: str | Path
        ) -> tuple[int, str]:
    rc = tool([str(a) for a in argv])  # type: ignore[operator]
    return rc, capsys.readouterr().err


@pytest.mark.parametrize("text", ["", "// only a comment\n/* and a block */\n"])
def test_empty_or_comment_only_cdl(text: str, mlab: Path, tmp_path: Path,
                                   capsys: pytest.CaptureFixture[str]) -> None:
    cdl = tmp_path / "empty.cdl"
    cdl.write_text(text, encoding="utf-8")
    lib = mlab / "library"
    for tool, argv in ((mlab2mh, ["network", cdl, "--library", lib]),
                       (mlab2mh, ["translate", cdl, "--library", lib, "--profile", PROFILE,
                                  "-o", tmp_path / "out"]),
                       (metah, ["gen", "dot", "--network", cdl, "--library", lib,
                                "-o", tmp_path / "dot"])):
        rc, err = run(capsys, tool, *argv)
        assert rc == 1, err
        assert "internal error" not in err and "[ML212]" in err
    assert not (tmp_path / "out").exists() and not (tmp_path / "dot").exists()


@pytest.mark.parametrize(("text", "needle"), [
    ("5", "the file must be an object, not a number"),
    ('{"module": "m", "nodes": 3, "links": []}', "nodes must be a list, not a number"),
    ('{"module": "m", "nodes": [{"name": "a", "proc": 7}], "links": []}',
     "nodes[0].proc must be a string, not a number"),
    ('{"module": "m", "nodes": [], "links": [{"node": "a", "input": "x", "source": []}]}',
     "links[0].source must be an object, not a list"),
    ('{"networks": 4}', "networks must be a list, not a number"),
    ('{"networks": [{"module": "m", "links": []}]}', "networks[0] has no 'nodes'"),
    ('{"module": "m", "nodes": [], "links": [], "fsas": [{"node": "f"}]}',
     "fsas[0] has no 'proc'"),
])
def test_network_json_of_the_wrong_shape(text: str, needle: str, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    net = tmp_path / "n.json"
    net.write_text(text, encoding="utf-8")
    for tool, argv in ((mlab2mh, ["network", net]),
                       (metah, ["gen", "dot", "--network", net, "-o", tmp_path / "d"])):
        rc, err = run(capsys, tool, *argv)
        assert rc == 1
        assert f"{net}:1:1: error: not a cnlnet2json/1 network: {needle} [ML310]" in err
        assert "TypeError" not in err and "internal error" not in err


def test_network_json_syntax_error_is_located(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    net = tmp_path / "n.json"
    net.write_text('{"module": "m",\n  "nodes": [1 2]}', encoding="utf-8")
    rc, err = run(capsys, mlab2mh, "network", net)
    assert rc == 1 and f"{net}:2:15: error: not a JSON file" in err and "[ML310]" in err


def test_a_folder_is_not_an_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, err = run(capsys, mlab2mh, "network", tmp_path)
    assert rc == 1 and "is a directory" in err and "not found" not in err
    (tmp_path / "lib").mkdir()
    model = tmp_path / "m.mh"
    model.write_text('import "lib";\nprocessor cpu is\nend cpu;\n', encoding="utf-8")
    rc = metah(["check", str(model)])
    text = capsys.readouterr()
    said = text.out + text.err
    assert rc == 1 and "imported 'lib' is a directory" in said and "[MH103]" in said


def test_library_markers_are_checked_before_anything_is_read(
        mlab: Path, tmp_path: Path, capsys: pytest.CaptureFixture[str],
        monkeypatch: pytest.MonkeyPatch) -> None:
    """A --library that is not a CDL library fails at once: no .cnl under it is parsed."""
    import metah_py.translate.cnl as cnl

    junk = tmp_path / "junk"
    (junk / "deep").mkdir(parents=True)
    (junk / "deep" / "x.cnl").write_text("not cnl at all", encoding="utf-8")
    mission = next((mlab / "cdl").rglob("*.cdl"))

    def boom(*args: object, **kw: object) -> object:
        raise AssertionError("the library's CNL files were read before its markers")

    monkeypatch.setattr(cnl, "read_library", boom)
    rc, err = run(capsys, mlab2mh, "translate", mission, "--library", junk, "--profile",
                  PROFILE, "-o", tmp_path / "out")
    assert rc == 1
    assert "'default.gen' is missing" in err and "[ML104]" in err
    assert "not a MissionLab CDL library folder" in err


def test_coverage_of_a_folder_without_networks_says_so(
        tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    (tmp_path / "notes.txt").write_text("nothing here", encoding="utf-8")
    rc, err = run(capsys, mlab2mh, "coverage", tmp_path)
    assert rc == 1 and "no .cdl mission, .cnl or .json network" in err and "[ML405]" in err


def test_missing_periods_of_a_big_network_stay_readable() -> None:
    from metah_py.diagnostics import Diagnostics
    from metah_py.translate.network import Link, NetNode, Network, Source
    from metah_py.translate.periods import derive_periods
    from metah_py.translate.profile import Profile

    nodes = tuple(NetNode(f"s{i}", "GET_LOCATION" if i % 2 else "DETECT") for i in range(40))
    net = Network("big", (*nodes, NetNode("sink", "SINK")),
                  tuple(Link("sink", f"in{i}", Source(node=f"s{i}")) for i in range(40)))
    diags = Diagnostics()
    assert derive_periods(net, Profile(), None, diags) is None
    (err,) = diags.errors
    assert "40 node(s) with no inputs have no period" in err.message
    assert "and 30 more" in err.message and "s39" not in err.message
    assert "DETECT, GET_LOCATION" in err.message  # every procedure still named
