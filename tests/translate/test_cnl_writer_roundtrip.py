"""The CNL reader recovers every corpus network that ``write_cnl`` prints, FSA states and
rules included (the two helpers' halves of the generated FSA code form agree)."""

from __future__ import annotations

import importlib.util
from pathlib import Path
from typing import Any

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.translate import cnl
from metah_py.translate.network import Fsa, load_network_json

_spec = importlib.util.spec_from_file_location(
    "mlab_paths", Path(__file__).with_name("mlab_paths.py"))
assert _spec is not None and _spec.loader is not None
mlab_paths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mlab_paths)

pytestmark = pytest.mark.skipif(
    importlib.util.find_spec("metah_py.translate.cnl_writer") is None,
    reason="metah_py.translate.cnl_writer not available")

ROWS = mlab_paths.ok_rows() or [("<corpus absent>", "-", "-")]


def norm(f: Fsa) -> tuple[Any, ...]:
    """An FSA without its state constant names (the writer may sanitise them)."""
    index = {s.name: s.index for s in f.states}
    return (
        f.node, f.proc, f.desc, f.society, f.triggers,
        [(s.index, s.label, s.task, s.behaviour, s.triggers) for s in f.states],
        [(index[r.from_state], index[r.to_state], r.trigger, r.trigger_index, r.priority)
         for r in f.rules],
    )


@pytest.mark.parametrize(("cdl", "robot", "json_path"), ROWS,
                         ids=[f"{r[0]}:{r[1]}" for r in ROWS])
def test_reader_recovers_written_network(cdl: str, robot: str, json_path: str) -> None:
    d = mlab_paths.require_mlab()
    from metah_py.translate.cnl_writer import write_cnl

    net = load_network_json(d / "expected" / json_path)
    diags = Diagnostics()
    back = cnl.read_network_text(write_cnl(net), f"{robot}.cnl", diags)
    assert back is not None, [x.render() for x in diags]
    assert not diags.warnings, [x.render() for x in diags]
    assert back.module == net.module and back.modules == net.modules
    assert [(n.name, n.proc, n.desc) for n in back.nodes] == [
        (n.name, n.proc, n.desc) for n in net.nodes]
    assert back.links == net.links
    assert [norm(f) for f in back.fsas] == [norm(f) for f in net.fsas]
