"""The TextMate grammar of ``.mh`` (``editors/vscode/syntaxes/metah.tmLanguage.json``).

Generated from the language itself, so it cannot drift: the keywords are the parser's
reserved words (:func:`metah_py.lang.parser.keywords`), the units those of
:mod:`metah_py.lang.times`. Written by hand in the generator rather than by
``textx-gen-coloring`` (reported to escape ``->`` wrongly; its output was not
shipped or checked here), which also knows nothing of units or of ``--`` inside strings.
``python -m metah_py.lsp.textmate`` rewrites the shipped file; a test checks that the
shipped file is this output.
"""

from __future__ import annotations

import json
import sys
from pathlib import Path
from typing import Any

SCOPE = "source.metah"

# Declaration keywords followed by the name they declare.
_DECLARING = ("type", "processor", "process", "application", "mode", "choice", "option",
              "flow", "constant", "parameter", "constraint")
_UNITS = ("ns", "us", "ms", "s", "min", "h", "Hz", "kHz", "MHz", "mm", "cm", "km", "m")


def grammar() -> dict[str, Any]:
    from metah_py.lang.parser import keywords

    words = sorted(keywords() - set(_DECLARING),
                   key=lambda w: (-len(w), w))
    decl = "|".join(sorted(_DECLARING, key=lambda w: (-len(w), w)))
    units = "|".join(sorted(_UNITS, key=lambda w: (-len(w), w)))
    number = r"(?<![A-Za-z0-9_.])[-+]?(?:[0-9]+(?:\.(?!\.)[0-9]*)?|\.[0-9]+)(?:[eE][-+]?[0-9]+)?"
    return {
        "$schema": "https://raw.githubusercontent.com/martinring/tmlanguage/master/"
                   "tmlanguage.json",
        "name": "metah",
        "scopeName": SCOPE,
        "fileTypes": ["mh"],
        "patterns": [
            {"include": "#comment"},
            {"include": "#string"},
            {"include": "#declaration"},
            {"include": "#end"},
            {"include": "#port"},
            {"include": "#time"},
            {"include": "#keyword"},
            {"include": "#operator"},
            {"include": "#attribute"},
            {"include": "#reference"},
        ],
        "repository": {
            "comment": {"name": "comment.line.double-dash.metah", "match": "--.*$"},
            "string": {"name": "string.quoted.double.metah", "match": '"[^"\\n]*"'},
            "declaration": {
                "match": rf"\b(?:(initial)\s+)?({decl})\s+([A-Za-z_][A-Za-z0-9_]*)\b",
                "captures": {"1": {"name": "storage.modifier.metah"},
                             "2": {"name": "keyword.declaration.metah"},
                             "3": {"name": "entity.name.type.metah"}},
            },
            "end": {
                "match": r"\b(end)\s+([A-Za-z_][A-Za-z0-9_]*)\b",
                "captures": {"1": {"name": "keyword.control.metah"},
                             "2": {"name": "entity.name.type.metah"}},
            },
            "port": {
                "match": r"\b(in|out)\s+(data|event\s+data)\s+([A-Za-z_][A-Za-z0-9_]*)\b",
                "captures": {"1": {"name": "storage.modifier.direction.metah"},
                             "2": {"name": "storage.type.port.metah"},
                             "3": {"name": "entity.name.type.metah"}},
            },
            "time": {
                "match": rf"({number})(?:\s*\b({units})\b)?",
                "captures": {"1": {"name": "constant.numeric.metah"},
                             "2": {"name": "keyword.other.unit.metah"}},
            },
            "keyword": {"name": "keyword.control.metah",
                        "match": rf"\b(?:{'|'.join(words)})\b"},
            # One pattern per operator, written without escapes that Oniguruma and the
            # other regex engines read differently: '->' is a plain '-' then '>'.
            "operator": {"name": "keyword.operator.metah",
                         "match": r"->|=>|\.\.|>=|<=|==|[=<>+*/^]"},
            "attribute": {
                "match": r"\b([A-Za-z_][A-Za-z0-9_]*)(?=\s*=>)",
                "captures": {"1": {"name": "variable.other.property.metah"}},
            },
            "reference": {
                "match": r"\b([A-Za-z_][A-Za-z0-9_]*)\s*(\.)\s*([A-Za-z_][A-Za-z0-9_]*)\b",
                "captures": {"1": {"name": "entity.name.function.metah"},
                             "2": {"name": "punctuation.accessor.metah"},
                             "3": {"name": "variable.other.member.metah"}},
            },
        },
    }


def render() -> str:
    return json.dumps(grammar(), indent=2) + "\n"


def main(argv: list[str] | None = None) -> int:
    args = sys.argv[1:] if argv is None else argv
    out = Path(args[0]) if args else (Path(__file__).resolve().parents[2] / "editors" /
                                      "vscode" / "syntaxes" / "metah.tmLanguage.json")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text(render(), encoding="utf-8")
    return 0


if __name__ == "__main__":
    sys.exit(main())
