"""The import direction that ``docs/architecture.md`` describes, enforced.

The stages of the pipeline import only the stages before them::

    model  <-  lang  <-  validate  <-  analysis  <-  generate  <-  commands (+ cli.py)

``model`` is the vocabulary every stage shares (lang builds it, so lang imports it; model
imports no stage). ``generate`` renders results into strings and never runs a stage;
nothing but ``cli.py`` imports ``commands``, the one place that composes stages and prints.
Modules beside the chain (``translate``, ``synth``, ``runtime``, ``behaviors``, ``sim``) may
use the stages but must not be imported by ``model``, ``lang`` or ``validate``.
"""

from __future__ import annotations

import ast
from pathlib import Path

from tests.conftest import ROOT

PACKAGE = ROOT / "metah_py"
CHAIN = ("model", "lang", "validate", "analysis", "generate", "commands")
BESIDE = ("translate", "synth", "runtime", "behaviors", "sim")
BASE = ("diagnostics", "codes", "exit_status", "resources", "perf", "output", "cache")
"""Leaf modules (no stage imports) that every layer may use."""


def _imports(path: Path) -> set[str]:
    out: set[str] = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            names = [node.module]
            if node.module == "metah_py":
                names = [f"metah_py.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        out |= {n.split(".")[1] for n in names if n.startswith("metah_py.")}
    return out


def _layer(path: Path) -> str:
    rel = path.relative_to(PACKAGE)
    return rel.parts[0] if len(rel.parts) > 1 else rel.stem


def _graph() -> dict[str, set[tuple[str, str]]]:
    """Per layer: the (imported layer, importing file) pairs that leave the layer."""
    graph: dict[str, set[tuple[str, str]]] = {}
    for path in sorted(PACKAGE.rglob("*.py")):
        layer = _layer(path)
        for target in _imports(path) - {layer}:
            graph.setdefault(layer, set()).add((target, str(path.relative_to(ROOT))))
    return graph


def test_stages_import_only_earlier_stages() -> None:
    rank = {name: i for i, name in enumerate(CHAIN)}
    bad = []
    for layer, edges in _graph().items():
        for target, where in edges:
            if layer in rank and target in rank and rank[target] > rank[layer]:
                bad.append(f"{where} ({layer}) imports the later stage {target}")
            if layer in ("model", "lang", "validate") and target in BESIDE:
                bad.append(f"{where} ({layer}) imports {target}")
    assert not bad, "\n".join(sorted(bad))


def test_only_the_cli_imports_commands() -> None:
    bad = sorted(where for layer, edges in _graph().items() if layer not in ("commands", "cli")
                 for target, where in edges if target == "commands")
    assert not bad, bad


def test_base_modules_import_no_stage() -> None:
    graph = _graph()
    bad = sorted(where for layer in BASE for target, where in graph.get(layer, ())
                 if target in CHAIN or target in BESIDE)
    assert not bad, bad


def test_the_checker_sees_imports() -> None:
    # guard against a checker that finds nothing (e.g. a wrong root)
    graph = _graph()
    assert ("model", "metah_py/analysis/taskset.py") in graph["analysis"]
    assert any(target == "commands" for target, _ in graph["cli"])
