"""``metah lsp`` driven through the Language Server Protocol: a subprocess speaking
JSON-RPC over stdio (tests/lsp/client.py), as an editor would."""

from __future__ import annotations

from collections.abc import Iterator
from pathlib import Path

import pytest

from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.lang.times import format_time
from tests.lsp.client import LspClient

TYPES = """\
-- shared types
type Pose;
type Cmd;
"""

ROBOT = """\
import "types.mh";

processor cpu is
  scheduling => rate_monotonic;
end cpu;

process sense is
  pose : out data Pose;
attributes
  period => 10 ms;
  nodes => (read_imu => 1 ms, fuse => 2 ms);
end sense;

process drive is
  pose : in data Pose;
  cmd : out data Cmd;
attributes
  period => 20 ms;
  execution_time => 5 ms;
end drive;

application robot is
  processes sense, drive;
  connections
    sense.pose -> drive.pose;
  on cpu;
  modes
    initial mode cruise is
      nodes sense.read_imu, sense.fuse;
    end cruise;
    mode careful is
      nodes sense.read_imu;
    end careful;
end robot;
"""


def pos(text: str, needle: str, nth: int = 0, offset: int = 0) -> tuple[int, int]:
    """0-based (line, character) of the ``nth`` occurrence of ``needle`` (+ offset)."""
    at = -1
    for _ in range(nth + 1):
        at = text.index(needle, at + 1)
    at += offset
    line = text.count("\n", 0, at)
    return line, at - (text.rfind("\n", 0, at) + 1)


@pytest.fixture
def project(tmp_path: Path) -> Path:
    (tmp_path / "types.mh").write_text(TYPES, encoding="utf-8")
    (tmp_path / "robot.mh").write_text(ROBOT, encoding="utf-8")
    return tmp_path


@pytest.fixture(scope="module")
def server(tmp_path_factory: pytest.TempPathFactory) -> Iterator[LspClient]:
    """One server for the module (each test opens its own files, in its own folder)."""
    root = tmp_path_factory.mktemp("lsp")
    c = LspClient(cwd=root)
    c.initialize(root)
    yield c
    assert c.close() == 0


@pytest.fixture
def client(server: LspClient) -> Iterator[LspClient]:
    yield server
    while not server.notifications.empty():  # what this test left unread
        server.notifications.get_nowait()


def test_capabilities(project: Path) -> None:
    c = LspClient(cwd=project)
    caps = c.initialize(project)["capabilities"]
    for cap in ("hoverProvider", "definitionProvider", "referencesProvider",
                "completionProvider", "documentFormattingProvider"):
        assert caps.get(cap), cap
    assert c.close() == 0


def test_clean_model_has_no_diagnostics(client: LspClient, project: Path) -> None:
    uri = client.open(project / "robot.mh")
    assert client.diagnostics(uri, 1) == []


def test_diagnostics_have_exact_ranges_and_codes(client: LspClient, project: Path) -> None:
    text = ROBOT.replace("period => 20 ms;", "perod => 20 ms;").replace(
        "processes sense, drive;", "processes sense, drvie;")
    uri = client.open(project / "robot.mh", text)
    diags = client.diagnostics(uri, 1)
    by_code = {d["code"]: d for d in diags}
    assert len(by_code) >= 2, diags
    ranges = {(d["range"]["start"]["line"], d["range"]["start"]["character"],
               d["range"]["end"]["character"]) for d in diags}
    line, col = pos(text, "perod")
    assert (line, col, col + len("perod")) in ranges
    line, col = pos(text, "drvie")
    assert (line, col, col + len("drvie")) in ranges
    assert all(d["code"].startswith("MH") and d["source"] == "metah" for d in diags)
    assert any("did you mean 'period'" in d["message"] for d in diags)
    # the codes are those `metah check` reports for the same text
    (project / "bad.mh").write_text(text, encoding="utf-8")
    d = Diagnostics()
    system = load_file(project / "bad.mh", d)
    from metah_py.validate import validate
    assert system is not None
    d.extend(validate(system))
    assert sorted(x.code for x in d) == sorted(x["code"] for x in diags)
    # fixing the text clears them, for the version that fixed it
    client.change(uri, ROBOT, 2)
    assert client.diagnostics(uri, 2) == []


def test_syntax_error_range(client: LspClient, project: Path) -> None:
    text = ROBOT.replace("end cpu;", "end cpu")
    uri = client.open(project / "robot.mh", text)
    (diag,) = client.diagnostics(uri, 1)
    assert diag["code"] == "MH101" and diag["severity"] == 1
    line, col = pos(text, "process sense")
    assert diag["range"]["start"] == {"line": line, "character": col}
    assert diag["range"]["end"] == {"line": line, "character": col + len("process")}


def test_error_in_imported_file_is_shown_on_the_import(client: LspClient,
                                                       project: Path) -> None:
    (project / "types.mh").write_text("type Pose;\ntype Cmd\n", encoding="utf-8")
    uri = client.open(project / "robot.mh")
    diags = client.diagnostics(uri, 1)
    (imported,) = [d for d in diags if "types.mh:" in d["message"]]
    assert imported["code"] == "MH101"
    assert imported["range"]["start"] == {"line": 0, "character": len("import ")}
    assert imported["range"]["end"] == {"line": 0, "character": len('import "types.mh"')}


def _hover(client: LspClient, uri: str, text: str, needle: str, nth: int = 0) -> str:
    line, col = pos(text, needle, nth, 1)
    result = client.at("textDocument/hover", uri, line, col)
    assert result is not None
    assert result["contents"]["kind"] == "markdown"
    return str(result["contents"]["value"])


def test_hover_shows_analysed_figures(client: LspClient, project: Path) -> None:
    uri = client.open(project / "robot.mh")
    client.diagnostics(uri, 1)
    d = Diagnostics()
    system = load_file(project / "robot.mh", d)
    assert system is not None
    report = analyse_system(system, AnalysisConfig(sensitivity=False))
    figures = {}
    for m in report.applications[0].modes:
        (cpu,) = m.processors
        for x in cpu.processes:
            figures[(m.name, x.name)] = x
    value = _hover(client, uri, ROBOT, "drive", 1)  # `processes sense, drive`
    assert "**process drive**" in value
    for mode in ("cruise", "careful"):
        x = figures[(mode, "drive")]
        assert x.response_time_ns is not None and x.slack_ns is not None
        row = next(r for r in value.splitlines() if r.startswith(f"| {mode} |"))
        assert format_time(x.response_time_ns) in row
        assert format_time(x.slack_ns) in row
        assert format_time(x.effective_execution_time_ns) in row
        assert f"| {x.priority} |" in row
        assert "feasible" in row
    # in `careful` fuse is inactive: sense's effective time drops
    sense = _hover(client, uri, ROBOT, "sense is")
    assert format_time(figures[("careful", "sense")].effective_execution_time_ns) in sense
    cpu = _hover(client, uri, ROBOT, "cpu;\n  modes")
    assert "**processor cpu**" in cpu and "feasible" in cpu
    conn = _hover(client, uri, ROBOT, "-> drive.pose", 0)
    assert "**connection sense.pose -> drive.pose**" in conn
    buf = next(b for m in report.applications[0].modes for p in m.processors
               for b in p.connections)
    assert format_time(buf.min_age_ns) in conn
    assert buf.max_age_ns is not None and format_time(buf.max_age_ns) in conn


def test_hover_on_a_model_with_errors_says_why(client: LspClient, project: Path) -> None:
    text = ROBOT.replace("execution_time => 5 ms;", "execution_time => 5 parsecs;")
    uri = client.open(project / "robot.mh", text)
    client.diagnostics(uri, 1)
    value = _hover(client, uri, text, "drive", 1)
    assert "Not analysed" in value and "errors" in value


def _locations(result: list[dict[str, object]]) -> set[tuple[str, int, int]]:
    out = set()
    for loc in result:
        start = loc["range"]["start"]  # type: ignore[index]
        out.add((str(loc["uri"]).rsplit("/", 1)[-1], start["line"], start["character"]))
    return out


def test_definition_of_every_kind_of_name(client: LspClient, project: Path) -> None:
    uri = client.open(project / "robot.mh")
    cases = [
        (("drive", 1), ("robot.mh", pos(ROBOT, "drive"))),              # process
        (("sense.pose -> ", 0, 7), ("robot.mh", pos(ROBOT, "pose :"))),  # port
        (("drive.pose", 0, 7), ("robot.mh", pos(ROBOT, "pose : in"))),   # port of drive
        (("on cpu", 0, 3), ("robot.mh", pos(ROBOT, "cpu"))),             # processor
        (("end cruise", 0, 4), ("robot.mh", pos(ROBOT, "cruise"))),      # mode
        (("sense.fuse", 0, 6), ("robot.mh", pos(ROBOT, "fuse =>"))),     # node
        (("end robot", 0, 4), ("robot.mh", pos(ROBOT, "robot is"))),     # application
        (("Pose;", 0), ("types.mh", pos(TYPES, "Pose"))),                # imported type
    ]
    for (needle, *rest), (file, (line, col)) in cases:
        nth = rest[0] if rest else 0
        off = rest[1] if len(rest) > 1 else 0
        at = pos(ROBOT, needle, nth, off)
        result = client.at("textDocument/definition", uri, *at)
        assert result, needle
        assert _locations(result) == {(file, line, col)}, needle
    at = pos(ROBOT, '"types.mh"', 0, 2)
    (loc,) = client.at("textDocument/definition", uri, *at)
    assert loc["uri"].endswith("/types.mh")


def test_references(client: LspClient, project: Path) -> None:
    uri = client.open(project / "robot.mh")
    line, col = pos(ROBOT, "sense")
    refs = client.at("textDocument/references", uri, line, col,
                     context={"includeDeclaration": True})
    want = {("robot.mh", *pos(ROBOT, "sense", n)) for n in range(6)}
    # sense (decl), end sense, processes sense, sense.pose, sense.read_imu, sense.fuse
    want |= {("robot.mh", *pos(ROBOT, "sense", 6))}
    assert _locations(refs) == want
    refs = client.at("textDocument/references", uri, *pos(ROBOT, "Pose"),
                     context={"includeDeclaration": True})
    assert _locations(refs) == {("types.mh", *pos(TYPES, "Pose")),
                                ("robot.mh", *pos(ROBOT, "Pose")),
                                ("robot.mh", *pos(ROBOT, "Pose", 1))}
    refs = client.at("textDocument/references", uri, *pos(ROBOT, "read_imu"),
                     context={"includeDeclaration": False})
    assert _locations(refs) == {("robot.mh", *pos(ROBOT, "read_imu", n)) for n in (1, 2)}


def _labels(client: LspClient, uri: str, line: int, col: int) -> set[str]:
    result = client.at("textDocument/completion", uri, line, col)
    return {i["label"] for i in result["items"]}


def test_completion(client: LspClient, project: Path) -> None:
    text = ROBOT.replace("    sense.pose -> drive.pose;\n",
                         "    sense.pose -> drive.pose;\n    sense.\n").replace(
        "  period => 20 ms;\n", "  period => 20 \n  sch\n")
    text = text.replace("  scheduling => rate_monotonic;\n", "  scheduling => \n")
    uri = client.open(project / "robot.mh", text)
    line, col = pos(text, "sense.\n", 0, len("sense."))
    assert _labels(client, uri, line, col) == {"pose"}
    line, col = pos(text, "period => 20 ", 0, len("period => 20 "))
    assert {"ms", "us", "ns", "s"} <= _labels(client, uri, line, col)
    line, col = pos(text, "  sch\n", 0, 5)
    labels = _labels(client, uri, line, col)
    assert {"period", "deadline", "execution_time", "nodes", "priority"} <= labels
    line, col = pos(text, "scheduling => ", 0, len("scheduling => "))
    assert {"rate_monotonic", "edf", "deadline_monotonic"} <= _labels(client, uri, line, col)
    line, col = pos(text, "processes sense, ", 0, len("processes sense, "))
    assert _labels(client, uri, line, col) == {"sense", "drive"}
    line, col = pos(text, "cmd : out data ", 0, len("cmd : out data "))
    assert _labels(client, uri, line, col) == {"Pose", "Cmd"}


def test_formatting_is_metah_fmt(client: LspClient, project: Path,
                                 capsys: pytest.CaptureFixture[str]) -> None:
    messy = ROBOT.replace("  period => 10 ms;", "      period   =>   10   ms ;").replace(
        "processes sense, drive;", "processes sense,drive;")
    path = project / "robot.mh"
    path.write_text(messy, encoding="utf-8")
    uri = client.open(path)
    client.diagnostics(uri, 1)
    edits = client.request("textDocument/formatting", {
        "textDocument": {"uri": uri}, "options": {"tabSize": 2, "insertSpaces": True}})
    assert len(edits) == 1
    assert edits[0]["range"]["start"] == {"line": 0, "character": 0}
    capsys.readouterr()
    assert main(["fmt", str(path)]) == 0
    assert edits[0]["newText"] == capsys.readouterr().out
    assert "period => 10 ms;" in edits[0]["newText"]
    # a model with errors is not formatted
    client.change(uri, messy.replace("end cpu;", "end cpu"), 2)
    client.diagnostics(uri, 2)
    assert client.request("textDocument/formatting", {
        "textDocument": {"uri": uri}, "options": {"tabSize": 2, "insertSpaces": True}}
    ) is None

