"""Per-state activation against the corpus: for every FSA state, the FSA node plus the
upstream closure of its behaviour and triggers has exactly the expected
``upstream_nodes`` count (FORMATS.md §8), and the mode's active set contains it."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

import pytest

from metah_py.translate.network import network_from_json
from metah_py.translate.periods import Activation, node_predecessors

_spec = importlib.util.spec_from_file_location(
    "mlab_paths", Path(__file__).with_name("mlab_paths.py"))
assert _spec is not None and _spec.loader is not None
mlab_paths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mlab_paths)

ROWS = mlab_paths.ok_rows() or [("<corpus absent>", "-", "-")]


def closure(preds: dict[str, list[str]], start: list[str]) -> set[str]:
    seen: set[str] = set()
    stack = list(start)
    while stack:
        n = stack.pop()
        if n not in seen:
            seen.add(n)
            stack.extend(preds[n])
    return seen


@pytest.mark.parametrize(("cdl", "robot", "json_path"), ROWS,
                         ids=[f"{r[0]}:{r[1]}" for r in ROWS])
def test_state_upstream_counts(cdl: str, robot: str, json_path: str) -> None:
    d = mlab_paths.require_mlab()
    data = json.loads((d / "expected" / json_path).read_text(encoding="utf-8"))
    net = network_from_json(data)
    preds = node_predecessors(net)
    activation = Activation(net)
    for fj, fsa in zip(data["fsas"], net.fsas, strict=True):
        for sj, st in zip(fj["states"], fsa.states, strict=True):
            upstream = closure(preds, [st.behaviour, *st.triggers]) | {fsa.node}
            assert len(upstream) == sj["upstream_nodes"], (fsa.node, st.name)
            assert upstream <= activation.active(fsa, st)
