"""The editor files we ship: the TextMate grammar (generated from the language, and
checked by tokenizing real lines the way TextMate does) and the VS Code extension that
starts ``metah lsp``."""

from __future__ import annotations

import json
import re
from typing import Any

import pytest

from metah_py.cli import main
from metah_py.lang.parser import keywords
from metah_py.lsp import textmate
from tests.conftest import ROOT

VSCODE = ROOT / "editors" / "vscode"
GRAMMAR = VSCODE / "syntaxes" / "metah.tmLanguage.json"


def test_shipped_grammar_is_the_generated_one() -> None:
    assert GRAMMAR.read_text(encoding="utf-8") == textmate.render(), (
        "run: python -m metah_py.lsp.textmate")


def _rules(g: dict[str, Any]) -> list[dict[str, Any]]:
    return [g["repository"][p["include"][1:]] for p in g["patterns"]]


def tokenize(line: str) -> list[tuple[str, str]]:
    """(text, scope) of a line as TextMate scans it: at each position the rule whose
    match starts first wins, ties going to the earlier rule; captures name the groups."""
    rules = [(re.compile(r["match"]), r) for r in _rules(json.loads(
        GRAMMAR.read_text(encoding="utf-8")))]
    out: list[tuple[str, str]] = []
    pos = 0
    while pos < len(line):
        best = None
        for rx, rule in rules:
            m = rx.search(line, pos)
            if m and m.end() > m.start() and (best is None or m.start() < best[0].start()):
                best = (m, rule)
        if best is None:
            break
        m, rule = best
        if "name" in rule:
            out.append((m.group(0), rule["name"]))
        for g, cap in rule.get("captures", {}).items():
            if m.group(int(g)) is not None:
                out.append((m.group(int(g)), cap["name"]))
        pos = m.end()
    return out


def test_every_pattern_compiles() -> None:
    for rule in _rules(json.loads(GRAMMAR.read_text(encoding="utf-8"))):
        re.compile(rule["match"])


@pytest.mark.parametrize(("line", "expected"), [
    ("    sense.pose -> drive.pose;", [("sense", "entity.name.function.metah"),
                                       ("->", "keyword.operator.metah"),
                                       ("pose", "variable.other.member.metah")]),
    ("  period => 10 ms; -- every -> frame", [("period", "variable.other.property.metah"),
                                             ("=>", "keyword.operator.metah"),
                                             ("10", "constant.numeric.metah"),
                                             ("ms", "keyword.other.unit.metah"),
                                             ("-- every -> frame",
                                              "comment.line.double-dash.metah")]),
    ('import "a--b.mh";', [("import", "keyword.control.metah"),
                           ('"a--b.mh"', "string.quoted.double.metah")]),
    ("  initial mode cruise is", [("initial", "storage.modifier.metah"),
                                  ("mode", "keyword.declaration.metah"),
                                  ("cruise", "entity.name.type.metah"),
                                  ("is", "keyword.control.metah")]),
    ("  q : in event data Cmd { queue_size => 4; };",
     [("in", "storage.modifier.direction.metah"), ("event data", "storage.type.port.metah"),
      ("Cmd", "entity.name.type.metah"), ("4", "constant.numeric.metah")]),
    ("  nodes => (fuse2 => 3 ms .. 6 ms);", [("fuse2", "variable.other.property.metah"),
                                            ("..", "keyword.operator.metah"),
                                            ("6", "constant.numeric.metah")]),
    ("end robot;", [("end", "keyword.control.metah"), ("robot", "entity.name.type.metah")]),
])
def test_lines_are_scoped(line: str, expected: list[tuple[str, str]]) -> None:
    got = tokenize(line)
    for item in expected:
        assert item in got, (item, got)
    # nothing inside a name is taken for a number
    assert ("2", "constant.numeric.metah") not in got


def test_every_keyword_is_highlighted() -> None:
    for word in sorted(keywords()):
        scopes = {s for t, s in tokenize(f"{word} x is") if t.split()[0] == word}
        assert any(s.startswith(("keyword.", "storage.")) for s in scopes), word


def test_vscode_extension_starts_metah_lsp(capsys: pytest.CaptureFixture[str]) -> None:
    pkg = json.loads((VSCODE / "package.json").read_text(encoding="utf-8"))
    (lang,) = pkg["contributes"]["languages"]
    assert lang["extensions"] == [".mh"]
    assert (VSCODE / lang["configuration"]).is_file()
    (gram,) = pkg["contributes"]["grammars"]
    assert (VSCODE / gram["path"]).resolve() == GRAMMAR.resolve()
    assert gram["scopeName"] == textmate.SCOPE
    props = pkg["contributes"]["configuration"]["properties"]
    assert props["metah.server.command"]["default"] == "metah"
    assert props["metah.server.args"]["default"] == ["lsp"]
    js = (VSCODE / pkg["main"]).read_text(encoding="utf-8")
    assert "vscode-languageclient/node" in js and "vscode-languageclient" in pkg["dependencies"]
    json.loads((VSCODE / "language-configuration.json").read_text(encoding="utf-8"))
    # the command the extension runs exists
    assert main(["lsp", "--help"]) == 0
    assert "language server" in capsys.readouterr().out
