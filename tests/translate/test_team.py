"""Multi-robot missions: one team model, one processor per robot (or ``--robots-on``), the
inter-robot messages as connections over the wireless-like bus (docs/mlab2mh.md,
"Multi-robot missions"). Over every multi-robot mission of the shared corpus."""

from __future__ import annotations

import functools
import importlib.util
import json
from collections import defaultdict
from pathlib import Path

import pytest

from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.cli import mlab2mh as main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.model import ExecTime, System
from metah_py.translate import cnl
from metah_py.translate.emit import Options, Translation
from metah_py.translate.network import Network, load_network_json
from metah_py.translate.pipeline import translate_all
from metah_py.translate.profile import Profile, load_profile
from metah_py.translate.team import RADIO, combine, parse_robots_on
from metah_py.validate import validate

_spec = importlib.util.spec_from_file_location(
    "mlab_paths", Path(__file__).with_name("mlab_paths.py"))
assert _spec is not None and _spec.loader is not None
mlab_paths = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(mlab_paths)

PROFILE = mlab_paths.ROOT / "models" / "profiles" / "pioneer.toml"
OPTS = Options(default_period_ns=1_000_000_000, default_exec=ExecTime(50_000))


def _missions() -> list[tuple[str, list[str]]]:
    by: dict[str, list[str]] = defaultdict(list)
    for cdl, _robot, js in mlab_paths.ok_rows():
        by[cdl].append(js)
    return [(c, js) for c, js in sorted(by.items()) if len(js) > 1]


MISSIONS = _missions() or [("<corpus absent>", [])]
FULL_ANALYSIS_MODES = 50
"""Missions with more team modes are analysed in their initial mode only here (the
three ao-fnc missions: 160-180 modes, ~10 s each; `metah analyze` does them all)."""


@functools.cache
def _setup() -> tuple[Profile, cnl.ProcedureIndex]:
    d = mlab_paths.require_mlab()
    diags = Diagnostics()
    prof = load_profile(PROFILE, diags)
    index = cnl.library_index(d / "library", diags)
    assert prof is not None
    return prof, index


def _translate(jsons: list[str]) -> tuple[list[Network], list[Translation]]:
    d = mlab_paths.require_mlab()
    prof, index = _setup()
    diags = Diagnostics()
    nets = [load_network_json(d / "expected" / j) for j in jsons]
    trs = translate_all(nets, prof, index, OPTS, diags)
    assert len(trs) == len(nets), [x.render() for x in diags.errors]
    return nets, trs


def _notify_pairs(nets: list[Network]) -> set[tuple[str, str, str, str, str]]:
    """(sender robot, sender node, receiver robot, receiver node, message) read straight
    from the networks: NOTIFY / NOTIFY_ROBOTS to NOTIFIED_ONCE of another robot with the
    same message constant."""
    def msg(net: Network, node: str) -> str | None:
        return next((lk.source.const for lk in net.links
                     if lk.node == node and lk.input == "notifymessage"), None)
    out = set()
    for a in nets:
        for s in a.nodes:
            if s.proc not in ("NOTIFY", "NOTIFY_ROBOTS"):
                continue
            for b in nets:
                for r in b.nodes:
                    if (b.module != a.module and r.proc == "NOTIFIED_ONCE"
                            and msg(b, r.name) == msg(a, s.name) is not None):
                        out.add((a.module, s.name, b.module, r.name, msg(a, s.name) or ""))
    return out


@pytest.mark.parametrize(("cdl", "jsons"), MISSIONS, ids=[m[0] for m in MISSIONS])
def test_multi_robot_mission_translates_and_analyses(cdl: str, jsons: list[str]) -> None:
    nets, trs = _translate(jsons)
    team = combine(trs, "mission")
    s = team.system
    (app,) = s.applications
    # one processor per robot, each robot's processes on its own
    assert len(s.processors) == len(nets)
    for tr in trs:
        cpu = team.robots[tr.network.module]["processor"]
        for p in team.robots[tr.network.module]["processes"]:
            assert app.processor_of(p) == cpu
    # the notify messages between robots, exactly; every team connection on the radio
    notify = {(lk.src_robot, lk.src_node, lk.dst_robot, lk.dst_node, lk.topic or "")
              for lk in team.links if lk.channel == "notify"}
    assert notify == _notify_pairs(nets)
    remote = [c for c in app.connections if c.bus is not None]
    assert len(remote) == len(team.connections)
    assert all(c.bus == RADIO.name for c in remote)
    carried = {(lk.src_robot, lk.src_node, lk.dst_robot, lk.dst_node)
               for lks in team.connections.values() for lk in lks}
    assert carried == {(lk.src_robot, lk.src_node, lk.dst_robot, lk.dst_node)
                       for lk in team.links}
    # one mode per mode (reachable FSA state combination) of every robot, one initial
    assert len(app.modes) == sum(len(tr.system.applications[0].modes) for tr in trs)
    if app.modes:
        assert sum(m.initial for m in app.modes) == 1
    # analysed: every mode (the initial one for the largest missions); the bus too
    small = len(app.modes) <= FULL_ANALYSIS_MODES
    system = s if small or not app.modes else _initial_only(s)
    report = analyse_system(system, AnalysisConfig(sensitivity=False, advice=False))
    (ar,) = report.applications
    assert len(ar.modes) == max(1, len(system.applications[0].modes))
    buses = [[b.name for b in m.buses] for m in ar.modes]
    assert all(b in ([], [RADIO.name]) for b in buses)
    assert bool(remote) == any(buses) or not small  # a mode with active senders


def _initial_only(s: System) -> System:
    from dataclasses import replace

    (app,) = s.applications
    init = app.initial_mode
    return replace(s, applications=(replace(app, modes=(init,)),))


def test_robots_on_shares_processors(tmp_path: Path, capsys: pytest.CaptureFixture[str]
                                     ) -> None:
    """The CLI writes the team model beside the robots' models; ``--robots-on`` puts both
    robots of iplan on one processor: their messages are local then (no bus)."""
    d = mlab_paths.require_mlab()
    nets = [load_network_json(d / "expected" / j) for j in dict(_missions())[
        "demos/mars2020_demos/iplan.cdl"]]
    src = tmp_path / "iplan.json"
    src.write_text(json.dumps({"networks": [n.to_json() for n in nets]}))
    base = ["translate", str(src), "--library", str(d / "library"), "--profile",
            str(PROFILE), "--default-period", "1s", "--default-exec-time", "50us", "-q"]
    rc = main([*base, "-o", str(tmp_path / "a")])
    out, err = capsys.readouterr()
    assert rc == 0, err
    assert str(tmp_path / "a" / "iplan_team.mh") in out.splitlines()
    diags = Diagnostics()
    team = load_file(tmp_path / "a" / "iplan_team.mh", diags)
    assert team is not None and not list(validate(team))
    assert [p.name for p in team.processors] == ["iplanRobot1_cpu", "iplanRobot2_cpu"]
    assert [b.name for b in team.buses] == [RADIO.name]
    tmap = json.loads((tmp_path / "a" / "iplan_team.map.json").read_text())
    assert tmap["schema"] == "mlab2mh-team-map/1"
    assert {c["channel"] for c in tmap["connections"].values()} == {"notify"}
    rc = main([*base, "-o", str(tmp_path / "b"), "--robots-on",
               "iplanRobot1=base,iplanRobot2=base"])
    out, err = capsys.readouterr()
    assert rc == 0, err
    shared = load_file(tmp_path / "b" / "iplan_team.mh", diags)
    assert shared is not None and not diags.errors
    assert [p.name for p in shared.processors] == ["base"]
    assert shared.buses == () and all(c.bus is None
                                      for c in shared.applications[0].connections)
    # located errors: an unknown robot; --robots-on on a one-robot input
    rc = main([*base, "-o", str(tmp_path / "c"), "--robots-on", "Robot9=base"])
    _out, err = capsys.readouterr()
    assert rc == 1 and "no robot 'Robot9'" in err and "[ML408]" in err
    assert not (tmp_path / "c").exists()
    one = tmp_path / "one.json"
    one.write_text(json.dumps(nets[0].to_json()))
    rc = main([*base[:1], str(one), *base[2:], "-o", str(tmp_path / "d"),
               "--robots-on", "iplanRobot1=base"])
    _out, err = capsys.readouterr()
    assert rc == 1 and "needs a multi-robot mission" in err


@pytest.mark.parametrize("bad", ["Robot1", "=cpu", "Robot1=9cpu", "R=a,R=b"])
def test_robots_on_syntax(bad: str) -> None:
    with pytest.raises(ValueError):
        parse_robots_on(bad)
