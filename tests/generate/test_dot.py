"""metah gen dot: golden architecture / dataflow / behaviour diagrams, escaping of hostile
names, rendering with Graphviz, the CLI's outputs and errors, the textX generator."""

from __future__ import annotations

import json
import os
import subprocess
import sys
from pathlib import Path

import pytest
from hypothesis import given
from hypothesis import strategies as st

from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.commands.gen import network_diagrams
from metah_py.diagnostics import Diagnostics
from metah_py.generate.dot import architecture_views, file_part
from metah_py.generate.templates import dot_quote
from metah_py.lang import load_file
from metah_py.translate.profile import Profile
from tests.generate.conftest import tiny_network
from tests.generate.helpers import GOLDEN, MODELS, ROOT, check_golden, dot_objects, metah, need

MS = 1_000_000
PROFILE = Profile(period_procs={"DETECT_OBSTACLES": 100 * MS, "CONSTANT": 1000 * MS,
                                "NOOP": 500 * MS})


def _model_views(name: str) -> dict[str, str]:
    d = Diagnostics()
    system = load_file(MODELS / name, d)
    assert system is not None and not d.has_errors
    return architecture_views(system, analyse_system(system, AnalysisConfig(sensitivity=False)))


def _tiny_views(nasty: bool = False) -> dict[str, str]:
    d = Diagnostics()
    got = network_diagrams(tiny_network(nasty), PROFILE, None, d, stem="tiny")
    assert got is not None, [x.render() for x in d]
    return got[0]


ARCH_MODELS = ["goto_xy.mh", "figure8.mh", "multimode_robot.mh", "explore_near_moveto.mh"]


@pytest.mark.parametrize("model", ARCH_MODELS)
def test_architecture_golden(model: str, update_golden: bool) -> None:
    views = _model_views(model)
    assert views
    for name, text in views.items():
        check_golden(name, text, update_golden)


def test_network_golden(update_golden: bool) -> None:
    views = _tiny_views()
    assert sorted(views) == ["tiny.AN_fsa_Done.dataflow.dot", "tiny.AN_fsa_GoTo.dataflow.dot",
                             "tiny.AN_fsa_Start.dataflow.dot", "tiny.behaviour.dot",
                             "tiny.dataflow.dot"]
    for name, text in views.items():
        check_golden(name, text, update_golden)


def test_every_golden_renders_with_dot() -> None:
    goldens = sorted(GOLDEN.glob("*.dot"))
    assert len(goldens) >= 10
    for path in goldens:
        dot_objects(path.read_text(encoding="utf-8"))


def test_output_is_deterministic() -> None:
    assert _model_views("multimode_robot.mh") == _model_views("multimode_robot.mh")
    assert _tiny_views(True) == _tiny_views(True)


def test_architecture_marks_misses_and_sampling() -> None:
    f8 = _model_views("figure8.mh")["figure8.default.architecture.dot"]
    assert "MISS: R 7.25 ms > D 7 ms" in f8
    assert '"cluster_proc:B"' in f8 and 'fillcolor="#fadbd8"' in f8
    patrol = _model_views("multimode_robot.mh")
    assert sorted(patrol) == ["patrol.explore.architecture.dot",
                              "patrol.return_home.architecture.dot",
                              "patrol.track.architecture.dot"]
    explore = patrol["patrol.explore.architecture.dot"]
    assert "tracker\\ninactive in this mode" in explore
    assert "queue 1 needed, 4 declared (drop_oldest)" in explore
    assert "immediate, 1:1 same rate" in explore
    assert 'style="bold"' in explore  # immediate
    track = patrol["patrol.track.architecture.dot"]
    assert "sampled, 4:1 over-sampling" in track and 'style="dashed"' in track


def test_dot_quote_escapes() -> None:
    assert dot_quote('a"b') == '"a\\"b"'
    assert dot_quote("a\\N") == '"a\\\\N"'
    assert dot_quote("x\ny\x00z") == '"x\\nyz"'
    assert file_part("$AN_7*a/b") == "_AN_7_a_b"
    assert file_part("..x") == "x"


def _quote_by_character(text: str) -> str:
    """The rule of dot_quote, one character at a time (the reference)."""
    out = ['"']
    for ch in text:
        if ch == "\\":
            out.append("\\\\")
        elif ch == '"':
            out.append('\\"')
        elif ch == "\n":
            out.append("\\n")
        elif ord(ch) < 0x20 or ch == "\x7f":
            continue
        else:
            out.append(ch)
    return "".join(out) + '"'


@given(st.text(alphabet=st.characters(max_codepoint=0x2FF)) | st.text())
def test_dot_quote_is_the_per_character_rule(text: str) -> None:
    assert dot_quote(text) == _quote_by_character(text)


def test_modes_with_the_same_drawing_share_one(tmp_path: Path,
                                               monkeypatch: pytest.MonkeyPatch) -> None:
    """Two modes with the same processes and nodes get the same file text, titled with
    both; Graphviz renders it once; a mode that differs keeps its own drawing."""
    need("dot")
    from metah_py.generate import dotgraph
    from tests.daily.test_report_dedup import MODEL  # m0 and m1 run a.fast, m2 a.slow

    model = tmp_path / "m.mh"
    model.write_text(MODEL, encoding="utf-8")
    d = Diagnostics()
    system = load_file(model, d)
    assert system is not None and not d.has_errors
    views = architecture_views(system, analyse_system(system, AnalysisConfig(
        sensitivity=False)))
    m0, m1, m2 = (views[f"app.{m}.architecture.dot"] for m in ("m0", "m1", "m2"))
    assert m0 == m1 != m2
    assert "modes m0 (initial), m1 (the same processes and nodes)" in m0
    assert "mode m2:" in m2
    calls: list[str] = []
    real = dotgraph.run_dot

    def counting(text: str, fmt: str, program: str | None = None) -> bytes:
        calls.append(fmt)
        return real(text, fmt, program)

    done: list[str] = []
    monkeypatch.setattr(dotgraph, "run_dot", counting)
    files = dotgraph.render_images(views, True, dotgraph.dot_program(), on_done=done.append)
    monkeypatch.undo()
    assert sorted(calls) == ["png", "png", "svg", "svg"]  # two drawings, not three
    assert done == list(views)
    assert files["app.m0.architecture.svg"] == files["app.m1.architecture.svg"]
    assert files["app.m0.architecture.svg"] != files["app.m2.architecture.svg"]
    assert files["app.m2.architecture.svg"] == real(m2, "svg").decode("utf-8")


def test_mlab2mh_and_gen_dot_name_a_robot_alike() -> None:
    """One sanitiser (metah_py.output.robot_stem) names a robot's files in both."""
    from metah_py.output import robot_stem

    assert robot_stem("$AN_7") == "AN_7"
    assert robot_stem("$a b/c\\d") == "a_b_c_d"
    assert robot_stem("$") == robot_stem(" . ") == "robot"


def _as_read(name: str) -> str:
    return name.replace("\\", "\\\\").replace("\n", "\\n")


def test_hostile_names_cannot_inject_dot() -> None:
    """Names with quotes, brackets, semicolons, backslash escapes and newlines end up as
    exactly the node names and labels they are -- Graphviz reads no extra statement."""
    net = tiny_network(nasty=True)
    views = _tiny_views(nasty=True)
    for name, text in views.items():
        objects = dot_objects(text).get("objects", [])
        graph_nodes = {o["name"] for o in objects if "nodes" not in o and "edges" not in o}
        assert all('evil[label="' in n or not n.startswith("evil") for n in graph_nodes)
        if name.endswith("dataflow.dot"):
            # DOT keeps backslashes in names literally (only \" is an escape), so a name
            # reads back with our doubled backslashes and \n for a line break: injective.
            assert {_as_read(n.name) for n in net.nodes} <= graph_nodes
            assert not any(n.startswith("evil") for n in graph_nodes), name
            labels = {o["name"]: o.get("label", "") for o in objects}
            # the backslash of \N stays literal (Graphviz would put the node name there)
            assert "\\\\N" in labels[_as_read(net.nodes[0].name)]


def test_cli_model_writes_dot_and_svg(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                      ) -> None:
    need("dot")
    assert metah("gen", "dot", MODELS / "goto_xy.mh", "-o", tmp_path, "--png") == 0
    names = sorted(p.name for p in tmp_path.iterdir())
    assert names == ["goto_xy.default.architecture.dot", "goto_xy.default.architecture.png",
                     "goto_xy.default.architecture.svg"]
    svg = (tmp_path / "goto_xy.default.architecture.svg").read_text()
    assert svg.lstrip().startswith("<?xml") and "<svg" in svg and "steer" in svg
    assert (tmp_path / "goto_xy.default.architecture.png").read_bytes()[:4] == b"\x89PNG"
    assert "goto_xy.default.architecture.svg" in capsys.readouterr().out


def test_cli_mode_filter(tmp_path: Path) -> None:
    assert metah("gen", "dot", MODELS / "multimode_robot.mh", "-o", tmp_path,
                 "--mode", "track") == 0
    assert sorted(p.name for p in tmp_path.glob("*.dot")) == ["patrol.track.architecture.dot"]


def test_cli_network(tmp_path: Path) -> None:
    net_file = tmp_path / "tiny.json"
    net_file.write_text(json.dumps(tiny_network(nasty=True).to_json()))
    prof = tmp_path / "p.toml"
    prof.write_text('[periods.procedures]\nDETECT_OBSTACLES = "100 ms"\nCONSTANT = "1 s"\n'
                    'NOOP = "500 ms"\n')
    out = tmp_path / "out"
    assert metah("gen", "dot", "--network", net_file, "--profile", prof, "-o", out) == 0
    dots = sorted(p.name for p in out.glob("*.dot"))
    assert len(dots) == 5 and any(n.endswith(".behaviour.dot") for n in dots)
    for p in out.glob("*.dot"):
        assert p.with_suffix(".svg").exists() or not need("dot")


def test_cli_network_without_periods_says_how(tmp_path: Path,
                                              capsys: pytest.CaptureFixture[str]) -> None:
    net_file = tmp_path / "tiny.json"
    net_file.write_text(json.dumps(tiny_network().to_json()))
    assert metah("gen", "dot", "--network", net_file, "-o", tmp_path / "o") == 1
    err = capsys.readouterr().err
    assert "ML401" in err and "--default-period" in err
    assert not (tmp_path / "o").exists()
    assert metah("gen", "dot", "--network", net_file, "--default-period", "1 s",
                 "-o", tmp_path / "o") == 0


def test_cli_without_dot_writes_dot_only(tmp_path: Path, monkeypatch: pytest.MonkeyPatch,
                                         capsys: pytest.CaptureFixture[str]) -> None:
    monkeypatch.setenv("PATH", str(tmp_path / "nothing"))
    assert metah("gen", "dot", MODELS / "figure8.mh", "-o", tmp_path / "o") == 0
    assert sorted(p.name for p in (tmp_path / "o").iterdir()) == [
        "figure8.default.architecture.dot"]
    assert "warning: Graphviz 'dot' not found" in capsys.readouterr().err


@pytest.mark.parametrize(("argv", "code", "needle"), [
    (["gen", "dot", "missing.mh", "-o", "{out}"], 1, "missing.mh: error: cannot read file"),
    (["gen", "dot", str(ROOT / "tests/cases/syntax_error.mh"), "-o", "{out}"], 1,
     "syntax_error.mh:4:1: error:"),
    (["gen", "dot", str(MODELS / "figure8.mh"), "-o", "{out}", "--mode", "nope"], 2,
     "no mode nope"),
    (["gen", "dot", "-o", "{out}"], 2, "give a MODEL or --network NET [MH501]"),
    (["gen", "dot", "--network", "nowhere.json", "-o", "{out}"], 1, "input file not found"),
    (["gen", "dot", "--network", "x.json", "--default-period", "3 parsecs", "-o", "{out}"],
     2, "--default-period"),
    (["gen", "nothing"], 2, "invalid choice"),
])
def test_cli_errors(argv: list[str], code: int, needle: str, tmp_path: Path,
                    capsys: pytest.CaptureFixture[str]) -> None:
    out = tmp_path / "out"
    assert metah(*[a.replace("{out}", str(out)) for a in argv]) == code
    err = capsys.readouterr().err
    assert needle in err
    assert "Traceback" not in err
    assert not out.exists()


def test_cli_unwritable_output(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    blocker = tmp_path / "file"
    blocker.write_text("not a folder")
    assert metah("gen", "dot", MODELS / "multimode_robot.mh", "-o", blocker / "sub") == 1
    err = capsys.readouterr().err
    assert "cannot write into" in err and "Traceback" not in err
    assert blocker.read_text() == "not a folder"


def test_textx_generator(tmp_path: Path) -> None:
    textx = Path(sys.executable).with_name("textx")
    if not textx.exists():
        pytest.skip("textx console script not installed")
    proc = subprocess.run([str(textx), "generate", str(MODELS / "figure8.mh"), "--target",
                           "dot", "-o", str(tmp_path)], capture_output=True, text=True,
                          timeout=120, check=False, env={**os.environ})
    assert proc.returncode == 0, proc.stdout + proc.stderr
    text = (tmp_path / "figure8.default.architecture.dot").read_text()
    assert text == (GOLDEN / "figure8.default.architecture.dot").read_text()


def _corpus_rows() -> list[tuple[str, str, str]]:
    import importlib.util

    spec = importlib.util.spec_from_file_location(
        "mlab_paths", ROOT / "tests" / "translate" / "mlab_paths.py")
    assert spec is not None and spec.loader is not None
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    rows: list[tuple[str, str, str]] = mod.ok_rows()
    return rows


def test_corpus_networks_draw(tmp_path: Path) -> None:
    """Every robot of the MissionLab corpus with at most 130 nodes gets its diagrams; the
    small ones are rendered by Graphviz."""
    from metah_py.translate.network import load_network_json
    from metah_py.translate.periods import top_level_fsas
    from metah_py.translate.profile import load_profile
    from tests.translate import fsa_brute

    rows = _corpus_rows()
    if not rows:
        msg = "MissionLab corpus not found (../shared/mlab)"
        if os.environ.get("CI") == "true":
            pytest.fail(msg)
        pytest.skip(msg)
    mlab = ROOT.parent / "shared" / "mlab"
    d = Diagnostics()
    prof = load_profile(MODELS / "profiles" / "pioneer.toml", d)
    assert prof is not None
    drawn = rendered = 0
    for _cdl, _robot, json_path in rows:
        net = load_network_json(Path(os.environ.get("METAH_MLAB_DIR", str(mlab)))
                                / "expected" / json_path)
        if len(net.nodes) > 130:
            continue
        got = network_diagrams(net, prof, 1_000_000_000, d, stem="r")
        assert got is not None, [x.render() for x in d]
        views, modes = got
        # one view per mode: the reachable combinations of the top-level FSAs' states
        combos, _ = fsa_brute.reachable(top_level_fsas(net), fsa_brute.always_true(net))
        assert len(views) == 2 + len(modes) == 2 + (len(combos) if net.fsas else 0)
        drawn += 1
        if len(net.nodes) <= 30:
            for name in ("r.dataflow.dot", "r.behaviour.dot"):
                dot_objects(views[name])
            rendered += 1
    assert drawn >= 30 and rendered >= 5
