"""The real MissionLab corpus: every mission of ``expected/INDEX.tsv``, table-driven.

- ``ok``: each robot network is structurally identical to MissionLab's own output
  (``compare`` returns no difference), and the CNL we write reads back identically;
- ``no-robot``: the fragment gives no network and no error;
- ``fails``: MissionLab rejects the mission, and so do we, with a located error.
"""

from __future__ import annotations

import re
from pathlib import Path

from metah_py.diagnostics import Diagnostics
from metah_py.translate.cdl import expand_mission
from metah_py.translate.compare import compare
from metah_py.translate.network import Network, load_network_json

_RENDER = re.compile(r"^.+:\d+:\d+: error: .+ \[ML\d{3}\]$")


_cache: dict[str, tuple[list[Network], Diagnostics]] = {}


def expand(mlab: Path, cdl: str) -> tuple[list[Network], Diagnostics]:
    if cdl not in _cache:
        d = Diagnostics()
        _cache[cdl] = (expand_mission(mlab / "cdl" / cdl, mlab / "library", d), d)
    return _cache[cdl]


def test_index_has_the_documented_rows(mlab: Path) -> None:
    rows = (mlab / "expected" / "INDEX.tsv").read_text(encoding="utf-8").splitlines()[1:]
    results = [line.split("\t")[6] for line in rows if line.strip()]
    assert results.count("ok") == 65
    assert results.count("fails") == 3
    assert results.count("no-robot") == 4


def test_mission(mlab: Path, mlab_case: tuple[str, str, list[dict[str, str]]]) -> None:
    cdl, kind, rows = mlab_case
    nets, diags = expand(mlab, cdl)
    if kind == "fails":
        assert nets == []
        assert diags.errors, "MissionLab rejects this mission; we must report why"
        for e in diags.errors:
            assert _RENDER.match(e.render()), e.render()
        return
    assert not diags.errors, [d.render() for d in diags.errors]
    if kind == "no-robot":
        assert nets == []
        return
    assert kind == "ok"
    assert len(nets) == len(rows)
    got = {n.module: n for n in nets}
    for r in rows:
        expected = load_network_json(mlab / "expected" / r["json"])
        net = got.get(r["robot"])
        if net is None and r["robot"].startswith("$AN_"):
            anon = [n for n in nets if n.module.startswith("$AN_")]
            net = anon[0] if len(anon) == 1 else None
        assert net is not None, f"no network for robot {r['robot']} (got {sorted(got)})"
        assert compare(expected, net) == []
        assert len(net.nodes) == int(r["nodes"])
        assert len(net.links) == int(r["links"])
        assert len(net.fsas) == int(r["fsas"])


def test_known_failures_name_their_cause(mlab: Path) -> None:
    """The private-name rule (FORMATS.md §3) explains ``sample_indoor_task2``."""
    _nets, d = expand(mlab, "demos/usability_demos-2000/sample_indoor_task2.cdl")
    assert "ML202" in {e.code for e in d.errors}
    first = d.errors[0]
    assert first.span.line > 0 and "ProceedAlongHallway" in first.message


def test_sample_coc_duplication_counts(mlab: Path) -> None:
    """FORMATS.md §5: 7 GoTo and 6 AtGoal copies give 215 nodes, 40 GET_LOCATION."""
    nets, _d = expand(mlab, "demos/usability_demos-2000/sample_coc.cdl")
    (net,) = nets
    assert len(net.nodes) == 215
    assert sum(1 for n in net.nodes if n.proc == "GET_LOCATION") == 40
    weights = {lk.source.const for lk in net.links if lk.input == "weight"}
    assert "{1.0}" in weights  # the mission's %avoid_obstacle_gain overrides GoTo's 0.03


def test_written_cnl_reads_back(mlab: Path,
                                mlab_ok_case: tuple[str, str, list[dict[str, str]]]) -> None:
    """``write_cnl`` output parses with the CNL reader into the same structure."""
    from metah_py.translate.cnl import read_network_text
    from metah_py.translate.cnl_writer import write_cnl

    cdl, _kind, _rows = mlab_ok_case
    nets, _d = expand(mlab, cdl)
    for net in nets:
        d = Diagnostics()
        text = write_cnl(net)
        back = read_network_text(text, f"{net.module}.cnl", d)
        assert back is not None and not d.errors, [x.render() for x in d]
        assert compare(net, back) == []
        assert len(back.fsas) == len(net.fsas)
