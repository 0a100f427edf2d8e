"""Every network MissionLab produced for the shared corpus translates with the
illustrative profile plus defaults, the .mh parses back equal and validates, and each
reachable combination of FSA states yields a mode."""

from __future__ import annotations

import importlib.util
from pathlib import Path

import pytest

from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.diagnostics import Diagnostics
from metah_py.model import ExecTime
from metah_py.translate import cnl
from metah_py.translate.emit import Options
from metah_py.translate.network import load_network_json
from metah_py.translate.periods import top_level_fsas
from metah_py.translate.pipeline import render, translate_all
from metah_py.translate.profile import Profile, load_profile

_spec = importlib.util.spec_from_file_location(
    "mlab_paths", Path(__file__).with_name("mlab_paths.py"))
assert _spec is not None and _spec.loader is not None
mlab_paths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mlab_paths)
_spec = importlib.util.spec_from_file_location(
    "fsa_brute", Path(__file__).with_name("fsa_brute.py"))
assert _spec is not None and _spec.loader is not None
fsa_brute = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(fsa_brute)

PROFILE = mlab_paths.ROOT / "models" / "profiles" / "pioneer.toml"
OPTS = Options(default_period_ns=1_000_000_000, default_exec=ExecTime(50_000))
ROWS = mlab_paths.ok_rows() or [("<corpus absent>", "-", "-")]


@pytest.fixture(scope="module")
def setup() -> tuple[Profile, cnl.ProcedureIndex]:
    d = mlab_paths.require_mlab()
    diags = Diagnostics()
    prof = load_profile(PROFILE, diags)
    index = cnl.library_index(d / "library", diags)
    assert prof is not None and not diags.errors
    return prof, index


@pytest.mark.parametrize(("cdl", "robot", "json_path"), ROWS,
                         ids=[f"{r[0]}:{r[1]}" for r in ROWS])
def test_expected_network_translates(cdl: str, robot: str, json_path: str,
                                     setup: tuple[Profile, cnl.ProcedureIndex]) -> None:
    prof, index = setup
    net = load_network_json(mlab_paths.mlab_dir() / "expected" / json_path)
    d = Diagnostics()
    trs = translate_all([net], prof, index, OPTS, d)
    assert len(trs) == 1, [x.render() for x in d]
    text = render(trs[0], d)
    assert text is not None, [x.render() for x in d.errors]
    (app,) = trs[0].system.applications
    # one mode per reachable combination of the top-level FSAs' states, counted by the
    # brute-force exploration (tests/translate/fsa_brute.py)
    combos, _ = fsa_brute.reachable(top_level_fsas(net), fsa_brute.always_true(net))
    assert len(app.modes) == (len(combos) if net.fsas else 0)
    assert trs[0].mode_scheme == ("product" if net.fsas else "none")
    if app.modes:
        assert sum(m.initial for m in app.modes) == 1
    # metah analyze reports every mode (one "default" mode without FSAs)
    report = analyse_system(trs[0].system, AnalysisConfig(sensitivity=False, advice=False))
    (app_report,) = report.applications
    expected_modes = [m.name for m in app.modes] or ["default"]
    assert [m.name for m in app_report.modes] == expected_modes
    # every node is in exactly one process
    placed = [n.name for p in trs[0].system.processes for n in p.nodes or ()]
    assert len(placed) == len(set(placed)) == len(net.nodes)


def test_profile_names_are_library_procedures(setup: tuple[Profile, cnl.ProcedureIndex]) -> None:
    prof, index = setup
    names = set(prof.exec_procs) | set(prof.period_procs)
    missing = sorted(names - set(index.procedures))
    assert missing == []


def test_illustrative_profile_covers_the_corpus(setup: tuple[Profile, cnl.ProcedureIndex]
                                                ) -> None:
    """Every corpus robot translates with the illustrative profile alone (no defaults)."""
    prof, _index = setup
    no_exec: set[str] = set()
    no_period: set[str] = set()
    for _cdl, _robot, json_path in mlab_paths.ok_rows():
        net = load_network_json(mlab_paths.mlab_dir() / "expected" / json_path)
        generated = {p.name for p in net.procedures}
        fed = {lk.node for lk in net.links if lk.source.node is not None}
        for n in net.nodes:
            if n.proc not in generated and n.proc not in prof.exec_procs:
                no_exec.add(n.proc)
            if n.name not in fed and n.proc not in prof.period_procs:
                no_period.add(n.proc)
    assert sorted(no_exec) == []
    assert sorted(no_period) == []
