"""Translated corpus missions driven in their worlds by the virtual-time executor."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace
from pathlib import Path

import pytest

from metah_py.diagnostics import Diagnostics
from metah_py.sim import build_simulator, load_world
from metah_py.sim.device import RobotDevice
from metah_py.sim.lockstep import ExecutorError, VirtualExecutor
from metah_py.translate.emit import Translation

S = 1_000_000_000
TASK2 = "demos/usability_demos-1997/Task2/example.cdl"


def drive(tr: Translation, world: Path, until_s: float, seed: int = 0
          ) -> tuple[RobotDevice, object]:
    d = Diagnostics()
    got = load_world(world, None, d)
    assert got is not None
    sim = build_simulator(*got, d)
    assert sim is not None
    clock = [0]
    dev = RobotDevice(sim, lambda: clock[0])
    ex = VirtualExecutor(tr.system, tr.node_config, {"robot": dev}, clock=clock, seed=seed,
                         record_jobs=True)
    return dev, ex.run(int(until_s * S), stop=dev.finished)


def test_node_order_config_and_implementations(translated: Callable[[str], list[Translation]]
                                               ) -> None:
    (tr,) = translated(TASK2)
    net = tr.network
    ident = tr.node_names
    proc_of = {n: p for p, ms in tr.process_members.items() for n in ms}
    for p in tr.system.processes:
        pos = {n.name: i for i, n in enumerate(p.nodes or ())}
        for lk in net.links:  # producers run before their consumers in a process
            src = lk.source.node
            if src and proc_of[src] == proc_of[lk.node] == p.name:
                assert pos[ident[src]] < pos[ident[lk.node]]
    assert set(tr.node_config) == set(ident.values())
    for orig, cfg in ((n.name, tr.node_config[ident[n.name]]) for n in net.nodes):
        assert cfg["procedure"] == net.node(orig).proc
        assert cfg["implementation"], orig  # every procedure of this mission is covered
        assert len(cfg["inputs"]) == len(net.inputs_of(orig))
        exported = any(lk.source.node == orig and proc_of[lk.node] != proc_of[orig]
                       for lk in net.links)
        assert (cfg["port"] is not None) == exported
    (fsa,) = net.fsas
    fcfg = tr.node_config[ident[fsa.node]]["fsa"]
    assert fcfg["drives_modes"] is True
    assert [s["label"] for s in fcfg["states"]] == [s.label for s in fsa.states]
    modes = {m.name for m in tr.system.applications[0].modes}
    # product modes: the FSA's state in every mode, and where each of its moves leads
    assert set(fcfg["holds"]) == modes
    assert all(fcfg["states"][fcfg["holds"][m]]["name"] == parts[0][1]
               for m, parts in tr.mode_states.items())
    assert all(to in modes for tbl in fcfg["switch"].values() for to in tbl.values())


def test_task2_runs_deterministically_and_visits_its_states(
        translated: Callable[[str], list[Translation]], overlays: Path) -> None:
    (tr,) = translated(TASK2)
    world = overlays / "demos/usability_demos-1997/Task2/World_A.ovl"
    dev, res = drive(tr, world, 60)
    dev2, res2 = drive(tr, world, 60)
    assert res2.modes == res.modes  # type: ignore[attr-defined]
    assert dev.results() == dev2.results()
    r = dev.results()
    assert r["states_visited"][:4] == ["Start", "State1", "State2", "State3"]
    assert r["collisions"] == 0 and r["distance_m"] > 5
    assert res.misses == 0  # type: ignore[attr-defined]
    # modes followed the FSA: the executor entered the mode of every visited state
    entered = [m for _, m in res.modes]  # type: ignore[attr-defined]
    assert entered[0].endswith("_Start") and entered[1].endswith("_State1")


def test_a_node_without_implementation_is_refused(
        translated: Callable[[str], list[Translation]]) -> None:
    (tr,) = translated(TASK2)
    cfg = {k: dict(v) for k, v in tr.node_config.items()}
    victim = next(k for k, v in cfg.items() if v["procedure"] == "MOVE_TO")
    cfg[victim]["implementation"] = None
    system = replace(tr.system, processes=tuple(
        replace(p, nodes=tuple(replace(n, implementation=None) if n.name == victim else n
                               for n in p.nodes or ())) for p in tr.system.processes))
    with pytest.raises(ExecutorError, match=rf"{victim} \(MOVE_TO\)"):
        VirtualExecutor(system, cfg, {})


def test_translate_names_every_implementation_in_the_model(
        translated: Callable[[str], list[Translation]]) -> None:
    (tr,) = translated(TASK2)
    for p in tr.system.processes:
        for n in p.nodes or ():
            assert n.implementation == tr.node_config[n.name]["implementation"], n.name
