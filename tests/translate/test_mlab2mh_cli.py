"""The ``mlab2mh`` command line: exit codes, located diagnostics, atomic output."""

from __future__ import annotations

import importlib.util
import json
import re
from pathlib import Path

import pytest

from metah_py.cli import mlab2mh as main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.translate import cnl
from metah_py.validate import validate

DATA = Path(__file__).parent / "data"
LIB = DATA / "lib"
GOTO = DATA / "goto_xy.cnl"
GOTO_PROFILE = DATA / "goto_xy.toml"
LOCATED = re.compile(r"^(.+?):(\d+):(\d+): error: .+ \[(ML\d{3})\]$")

_spec = importlib.util.spec_from_file_location(
    "mlab_paths", Path(__file__).with_name("mlab_paths.py"))
assert _spec is not None and _spec.loader is not None
mlab_paths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mlab_paths)


def run(capsys: pytest.CaptureFixture[str], *argv: str | Path) -> tuple[int, str, str]:
    rc = main([str(a) for a in argv])
    out, err = capsys.readouterr()
    return rc, out, err


def located(err: str) -> list[tuple[str, int, int, str]]:
    """(path, line, col, code) of every error line; every error line must be located."""
    out = []
    for line in err.splitlines():
        if ": error: " not in line:
            continue
        m = LOCATED.match(line)
        assert m is not None, line
        out.append((m.group(1), int(m.group(2)), int(m.group(3)), m.group(4)))
    return out


def test_translate_goto(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    out_dir = tmp_path / "out"
    rc, out, err = run(capsys, "translate", GOTO, "--library", LIB, "--profile", GOTO_PROFILE,
                       "-o", out_dir)
    assert rc == 0, err
    # no errors; the test network's invented procedures are reported as not runnable
    lines = err.splitlines()
    assert lines[-1].startswith("mlab2mh: behaviour coverage: 0/8 procedures")
    assert all(": warning: " in ln and ln.endswith("[ML601]") for ln in lines[:-1])
    assert len(lines) == 9
    assert out.strip() == str(out_dir / "goto_robot.mh")
    assert sorted(p.name for p in out_dir.iterdir()) == ["goto_robot.map.json", "goto_robot.mh"]
    d = Diagnostics()
    system = load_file(out_dir / "goto_robot.mh", d)
    assert system is not None and not d.errors
    assert not [x for x in validate(system) if x.severity.value == "error"]
    assert [p.name for p in system.processes] == ["rate_100ms", "rate_250ms", "rate_500ms"]
    mapping = json.loads((out_dir / "goto_robot.map.json").read_text())
    assert mapping["module"] == "goto_robot"
    # deterministic: a second run writes the same bytes
    first = (out_dir / "goto_robot.mh").read_bytes()
    assert run(capsys, "translate", GOTO, "--library", LIB, "--profile", GOTO_PROFILE,
               "-o", out_dir)[0] == 0
    assert (out_dir / "goto_robot.mh").read_bytes() == first


def test_translate_fsa_network_with_defaults(tmp_path: Path,
                                             capsys: pytest.CaptureFixture[str]) -> None:
    prof = tmp_path / "p.toml"
    prof.write_text('[periods.procedures]\nGET_LOCATION = "100 ms"\nDETECT_OBSTACLES = "50 ms"\n')
    rc, _out, err = run(capsys, "translate", DATA / "fsa_patrol.cnl", "--profile", prof,
                        "-o", tmp_path / "o", "--default-period", "1 s",
                        "--default-exec-time", "0.1 ms .. 0.2 ms")
    assert rc == 0, err
    text = (tmp_path / "o" / "patrol-Robot.1.mh").read_text()
    assert "initial mode Patrol_starFSA_Start is" in text


USAGE = [
    [],
    ["translate", str(GOTO)],
    ["translate", str(GOTO), "--profile", str(GOTO_PROFILE)],
    ["translate", str(GOTO), "--profile", str(GOTO_PROFILE), "-o", "x",
     "--default-period", "soon"],
    ["translate", str(GOTO), "--profile", str(GOTO_PROFILE), "-o", "x",
     "--default-period", "0 ms"],
    ["network", str(GOTO), "--format", "xml"],
    ["frobnicate"],
]


@pytest.mark.parametrize("argv", USAGE)
def test_usage_errors_exit_2(argv: list[str], capsys: pytest.CaptureFixture[str]) -> None:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "Traceback" not in err and err.rstrip().endswith("[MH501]")


def test_library_not_a_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _out, err = run(capsys, "translate", GOTO, "--library", tmp_path / "nope",
                        "--profile", GOTO_PROFILE, "-o", tmp_path / "o")
    assert rc == 2
    assert "[MH501]" in err


TRUNCATED = "modulename = r;\nnode a is P with\n  x = {1};\n"
GOOD_PROFILE = GOTO_PROFILE.read_text()

BAD = [
    # what, cnl text (None: goto_xy.cnl), profile text, bytes?, extra args, expected (line, code)
    ("truncated CNL", TRUNCATED, GOOD_PROFILE, [], [(4, "ML301")]),
    ("unterminated procedure",
     "modulename = r;\nnprocedure int F with\n  int a;\nbody\n  return a;\n", GOOD_PROFILE, [],
     [(2, "ML304")]),
    ("unknown procedure in profile", None, GOOD_PROFILE.replace("AVOID =", "AVIOD ="), [],
     [(13, "ML323"), (27, "ML403")]),
    ("missing execution times", None,
     GOOD_PROFILE.replace('STEER = "3 ms"\n', "").replace('AVOID = "5 ms"\n', ""), [],
     [(27, "ML403")]),
    ("bad TOML", None, GOOD_PROFILE.replace('STEER = "3 ms"', "STEER = 3 ms"), [],
     [(14, "ML320")]),
    ("missing period", None, GOOD_PROFILE.replace('get_location = "250 ms"\n', ""), [],
     [(10, "ML401")]),
    ("cycle without a critical node",
     "modulename = r;\nnode s is SONAR_OBSTACLES\nnend\n"
     "node x is AVOID with\n  a = y;\nnend\nnode y is STEER with\n  b = x;\nnend\n",
     '[execution.procedures]\nSONAR_OBSTACLES = "1 ms"\nAVOID = "1 ms"\nSTEER = "1 ms"\n'
     '[periods.procedures]\nSONAR_OBSTACLES = "100 ms"\n', [],
     [(4, "ML402")]),
]


@pytest.mark.parametrize(("what", "net_text", "profile_text", "extra", "expected"), BAD,
                         ids=[b[0] for b in BAD])
def test_bad_input_exit_1_located_nothing_written(
    what: str, net_text: str | None, profile_text: str, extra: list[str],
    expected: list[tuple[int, str]], tmp_path: Path, capsys: pytest.CaptureFixture[str],
) -> None:
    net = GOTO
    if net_text is not None:
        net = tmp_path / "robot.cnl"
        net.write_text(net_text)
    prof = tmp_path / "profile.toml"
    prof.write_text(profile_text)
    out_dir = tmp_path / "out"
    out_dir.mkdir()
    (out_dir / "keep.txt").write_text("old")
    rc, out, err = run(capsys, "translate", net, "--library", LIB, "--profile", prof,
                       "-o", out_dir, *extra)
    assert rc == 1, (what, err)
    assert "Traceback" not in err
    got = [(line, code) for _p, line, _c, code in located(err)]
    assert got == expected, err
    assert sorted(p.name for p in out_dir.iterdir()) == ["keep.txt"]
    assert out == ""


def test_non_utf8_cnl(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    net = tmp_path / "r.cnl"
    net.write_bytes(b"modulename = r;\n/* \xff */\n")
    rc, _out, err = run(capsys, "translate", net, "--profile", GOTO_PROFILE, "-o", tmp_path)
    assert rc == 1
    assert located(err) == [(str(net), 2, 4, "ML302")]


def test_unknown_input_kind(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    f = tmp_path / "mission.txt"
    f.write_text("x")
    rc, _out, err = run(capsys, "network", f)
    assert rc == 1
    assert [c for *_r, c in located(err)] == ["ML405"]


def test_missing_input(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, _out, err = run(capsys, "network", tmp_path / "none.cnl")
    assert rc == 1
    assert [c for *_r, c in located(err)] == ["ML303"]


def test_network_json_from_cnl(capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, err = run(capsys, "network", DATA / "fsa_patrol.cnl")
    assert rc == 0, err
    doc = json.loads(out)
    (net,) = doc["networks"]
    assert net["schema"] == "cnlnet2json/1"
    assert net["module"] == "patrol-Robot.1"
    assert len(net["nodes"]) == 14
    assert len(net["fsas"][0]["rules"]) == 4


def test_network_json_to_folder(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    rc, out, _err = run(capsys, "network", GOTO, "-o", tmp_path / "nets")
    assert rc == 0
    assert out == ""
    doc = json.loads((tmp_path / "nets" / "goto_xy.json").read_text())
    assert doc["networks"][0]["module"] == "goto_robot"


def _has_writer() -> bool:
    return importlib.util.find_spec("metah_py.translate.cnl_writer") is not None


@pytest.mark.skipif(not _has_writer(), reason="metah_py.translate.cnl_writer not available")
def test_network_cnl_round_trips_through_reader(tmp_path: Path,
                                               capsys: pytest.CaptureFixture[str]) -> None:
    rc, _out, err = run(capsys, "network", DATA / "fsa_patrol.cnl", "--format", "cnl",
                        "-o", tmp_path)
    assert rc == 0, err
    d = Diagnostics()
    again = cnl.read_network(tmp_path / "patrol-Robot.1.cnl", d)
    orig = cnl.read_network(DATA / "fsa_patrol.cnl", Diagnostics())
    assert again is not None and orig is not None, [x.render() for x in d]
    assert [(n.name, n.proc, n.desc) for n in again.nodes] == [
        (n.name, n.proc, n.desc) for n in orig.nodes]
    assert again.links == orig.links
    (fa,), (fo,) = again.fsas, orig.fsas
    assert [(s.label, s.task, s.behaviour, s.triggers) for s in fa.states] == [
        (s.label, s.task, s.behaviour, s.triggers) for s in fo.states]
    assert [(r.trigger, r.trigger_index, r.priority) for r in fa.rules] == [
        (r.trigger, r.trigger_index, r.priority) for r in fo.rules]


# ------------------------------------------------------------------ real missions (.cdl)

MISSIONS = ["demos/usability_demos-1997/Task5/wander.cdl",
            "demos/usability_demos-2000/sample_coc.cdl",
            "demos/mars2020_demos/mini-demo.cdl"]


@pytest.mark.parametrize("mission", MISSIONS)
def test_translate_cdl_mission(mission: str, tmp_path: Path,
                               capsys: pytest.CaptureFixture[str]) -> None:
    d = mlab_paths.require_mlab()
    rc, out, err = run(capsys, "translate", d / "cdl" / mission, "--library", d / "library",
                       "--profile", mlab_paths.ROOT / "models" / "profiles" / "pioneer.toml",
                       "-o", tmp_path, "--default-period", "1 s", "--default-exec-time",
                       "50 us")
    assert rc == 0, err
    robots = [r for r in mlab_paths.ok_rows() if r[0] == mission]
    written = sorted(p.name for p in tmp_path.glob("*.mh"))
    # one model per robot, and the team model of a multi-robot mission
    team = len(robots) > 1
    assert len(written) == len(robots) + team == len(out.splitlines())
    assert any(n.endswith("_team.mh") for n in written) == team
    for p in tmp_path.glob("*.mh"):
        diags = Diagnostics()
        system = load_file(p, diags)
        assert system is not None and not diags.errors
        assert not [x for x in validate(system) if x.severity.value == "error"]


def test_network_json_from_cdl_matches_expected_counts(
        capsys: pytest.CaptureFixture[str]) -> None:
    d = mlab_paths.require_mlab()
    mission = "demos/usability_demos-2000/sample_coc.cdl"
    rc, out, err = run(capsys, "network", d / "cdl" / mission, "--library", d / "library")
    assert rc == 0, err
    (net,) = json.loads(out)["networks"]
    expected = json.loads(
        (d / "expected" / "demos/usability_demos-2000/sample_coc/sample_cocRobot1.json")
        .read_text())
    assert len(net["nodes"]) == expected["counts"]["nodes"]
    assert len(net["links"]) == expected["counts"]["links"]


NOT_OK = ([r[0] for r in mlab_paths.rows("fails") + mlab_paths.rows("no-robot")]
          or ["<corpus absent>"])


@pytest.mark.parametrize("mission", NOT_OK)
def test_missions_without_network_exit_1(mission: str, tmp_path: Path,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    """MissionLab itself rejects these (``fails``) or they have no robot (``no-robot``)."""
    d = mlab_paths.require_mlab()
    out_dir = tmp_path / "out"
    rc, out, err = run(capsys, "translate", d / "cdl" / mission, "--library", d / "library",
                       "--profile", mlab_paths.ROOT / "models" / "profiles" / "pioneer.toml",
                       "-o", out_dir)
    assert rc == 1, err
    assert located(err)
    assert out == ""
    assert not out_dir.exists()
