"""Issue 8, items 1 and 2, as models (``dataflow_cases/``): ``metah analyze --format
json`` must report these figures, and the brute-force port simulation must observe
what the analysis claims (inside every interval; attained where it says exact)."""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

import pytest

from metah_py.cli import main
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_file
from metah_py.model import PortKind, Scheduling, System
from tests.analysis_model.portsim import Observation, SimConn, SimFlow, SimProc, run
from tests.analysis_model.test_dataflow_sim import POLICY

CASES = Path(__file__).parent / "dataflow_cases"
MS = 1_000_000


def analyze(capsys: pytest.CaptureFixture[str], name: str) -> tuple[int, dict[str, Any]]:
    rc = main(["analyze", str(CASES / name), "--format", "json"])
    out, _ = capsys.readouterr()
    return rc, json.loads(out)


def cpu0(doc: dict[str, Any]) -> dict[str, Any]:
    return doc["applications"][0]["modes"][0]["processors"][0]  # type: ignore[no-any-return]


def simulate_model(system: System, execution: str | int = "wcet") -> Observation:
    """The port simulation of a model without modes, from the model's own numbers."""
    (app,) = system.applications
    procs = system.process_map()
    cpus = system.processor_map()
    conns, sim_conns = list(app.connections), []
    for c in conns:
        port = procs[c.dst_process].port(c.dst_port)
        assert port is not None
        event = port.kind is PortKind.EVENT_DATA
        cap = c.queue_size if c.queue_size is not None else port.queue_size
        pol = c.overflow or port.overflow
        sim_conns.append(SimConn(c.src_process, c.dst_process, c.timing.value, event,
                                 cap if event else None, pol.value if pol else None))
    sim_procs = []
    for name in app.processes:
        p = procs[name]
        cpu_name = app.processor_of(name)
        assert cpu_name is not None and p.period_ns is not None
        cpu = cpus[cpu_name]
        over = 2 * cpu.context_switch_ns + cpu.dispatch_overhead_ns + sum(
            c.transfer_ns for c in conns if c.dst_process == name)
        t = p.declared_time()
        assert t is not None and p.effective_deadline_ns is not None
        sim_procs.append(SimProc(name, cpu_name, p.period_ns, p.effective_deadline_ns,
                                 p.offset_ns, t.worst + over, t.best_or_worst + over,
                                 p.priority))
    keys = [(c.src_process, c.src_port, c.dst_process, c.dst_port) for c in conns]
    flows = [SimFlow(f.name, tuple(keys.index((s.src_process, s.src_port, s.dst_process,
                                               s.dst_port)) for s in f.steps))
             for f in app.flows]
    policies = {c.name: POLICY[c.scheduling.value] for c in system.processors}
    assert all(isinstance(c.scheduling, Scheduling) for c in system.processors)
    return run(sim_procs, sim_conns, flows, policies, execution=execution)


def load(name: str) -> System:
    diags = Diagnostics()
    system = load_file(CASES / name, diags)
    assert system is not None and not diags.has_errors
    return system


def test_under_sampled_event_queue_oldest_event_bounds_latency(
        capsys: pytest.CaptureFixture[str]) -> None:
    rc, doc = analyze(capsys, "under_sampled_events.mh")
    assert rc == 3 and doc["verdict"]["reasons"][0]["kind"] == "flow_latency_violated"
    (conn,) = cpu0(doc)["connections"]
    assert (conn["min_age_ns"], conn["max_age_ns"], conn["ages_exact"]) == (
        50 * MS, 200 * MS, True)  # was 50 .. 50 "exact"
    assert conn["queue_needed"] == 4 and conn["queue_exact"] is True
    (flow,) = cpu0(doc)["flows"]
    # the event of the job released at 0 is drained at 200 ms and processed by 211 ms;
    # a change just after the producer's dispatch at 150 ms is sampled at 200, visible
    # at 250, drained at 400 and processed by 411 ms: 261 ms.
    assert flow["max_age_ns"] == 211 * MS
    assert flow["latency_ns"] == flow["reaction_ns"] == 261 * MS
    assert flow["met"] is False and flow["latency_met"] is False
    assert flow["latency_constrains"] == "reaction_time"
    obs = simulate_model(load("under_sampled_events.mh"))
    assert (obs.flows[0].age_max, obs.flows[0].reaction_sup) == (211 * MS, 261 * MS)


def test_let_slots_follow_the_deadline(capsys: pytest.CaptureFixture[str]) -> None:
    _, doc = analyze(capsys, "let_deadline_beyond_period.mh")
    (conn,) = cpu0(doc)["connections"]
    assert conn["slots"] == 3 and conn["slots_exact"] is True  # was 2
    assert simulate_model(load("let_deadline_beyond_period.mh")).conns[0].max_live == 3


def test_startup_backlog_overflows_a_queue_of_one(capsys: pytest.CaptureFixture[str]
                                                  ) -> None:
    rc, doc = analyze(capsys, "startup_backlog.mh")
    assert rc == 3  # overflow => error
    delayed, sampled = cpu0(doc)["connections"]
    assert (delayed["queue_needed"], delayed["startup_backlog"]) == (3, 3)  # was 1
    assert delayed["queue_exact"] is True and delayed["overflow"] is True
    assert delayed["events_lost"] == 2
    assert sampled["queue_needed"] == 4 and sampled["overflow"] is True
    obs = simulate_model(load("startup_backlog.mh"))
    assert [(o.startup, o.max_window) for o in obs.conns] == [(3, 3), (4, 4)]
    assert all(o.errors for o in obs.conns)


def test_immediate_pair_age_and_reaction(capsys: pytest.CaptureFixture[str]) -> None:
    rc, doc = analyze(capsys, "immediate_pair.mh")
    kinds = [(r["kind"], r["subject"]) for r in doc["verdict"]["reasons"]]
    assert rc == 3 and kinds == [("flow_latency_violated", "tight")]
    fresh, tight = cpu0(doc)["flows"]
    assert (fresh["min_age_ns"], fresh["max_age_ns"]) == (2 * MS, 2 * MS)  # was 2 .. 13
    assert (fresh["min_reaction_ns"], fresh["reaction_ns"]) == (2 * MS, 12 * MS)
    assert fresh["met"] is True and fresh["age_met"] is True
    assert tight["met"] is False  # a change may wait a period to be sampled: 12 ms
    obs = simulate_model(load("immediate_pair.mh"), execution="bcet")
    assert (obs.flows[0].age_min, obs.flows[0].age_max) == (2 * MS, 2 * MS)
    assert obs.flows[0].reaction_sup == 12 * MS


def test_immediate_chain_beats_delayed(capsys: pytest.CaptureFixture[str]) -> None:
    _, imm = analyze(capsys, "immediate_chain.mh")
    _, let = analyze(capsys, "delayed_chain.mh")
    (fi,), (fl,) = cpu0(imm)["flows"], cpu0(let)["flows"]
    assert (fi["min_age_ns"], fi["max_age_ns"]) == (8 * MS, 8 * MS)  # the truth; was 40
    assert fi["reaction_ns"] == 18 * MS
    assert fl["max_age_ns"] == 38 * MS and fl["reaction_ns"] == 48 * MS
    for name in ("immediate_chain.mh", "delayed_chain.mh"):
        obs = simulate_model(load(name))
        (f,) = cpu0(imm if name.startswith("imm") else let)["flows"]
        assert obs.flows[0].age_max == f["max_age_ns"]
        assert obs.flows[0].reaction_sup == f["reaction_ns"]


def test_age_requirement_gates_the_verdict(capsys: pytest.CaptureFixture[str],
                                           tmp_path: Path) -> None:
    text = (CASES / "delayed_chain.mh").read_text(encoding="utf-8").replace(
        "c.o -> d.i;\nend chain;", "c.o -> d.i { latency => 50 ms; age => 30 ms; };\n"
        "end chain;")
    path = tmp_path / "aged.mh"
    path.write_text(text, encoding="utf-8")
    rc = main(["analyze", str(path), "--format", "json"])
    doc = json.loads(capsys.readouterr()[0])
    (flow,) = cpu0(doc)["flows"]
    assert (flow["latency_met"], flow["age_met"], flow["met"]) == (True, False, False)
    assert rc == 3
    (reason,) = doc["verdict"]["reasons"]
    assert reason["kind"] == "flow_age_violated"
    assert "data age up to 38 ms exceeds the required 30 ms" in reason["message"]
    rc = main(["fmt", str(path)])
    assert rc == 0 and "{ latency => 50 ms; age => 30 ms; }" in capsys.readouterr()[0]


def test_flows_through_inactive_processes_are_listed(capsys: pytest.CaptureFixture[str]
                                                     ) -> None:
    from tests.conftest import ROOT
    rc = main(["analyze", str(ROOT / "models" / "multimode_robot.mh"), "--format", "json"])
    modes = {m["name"]: m for m in json.loads(capsys.readouterr()[0])["applications"][0]
             ["modes"]}
    assert rc == 0
    assert modes["explore"]["inactive_flows"] == [
        {"name": "target_following", "inactive_processes": ["tracker"]}]
    assert modes["track"]["inactive_flows"] == []
    main(["analyze", str(ROOT / "models" / "multimode_robot.mh"), "--mode", "explore"])
    assert "Flow target_following: not active in this mode (tracker inactive)" in \
        capsys.readouterr()[0]


def test_tutorial_flow_excerpt_is_true(capsys: pytest.CaptureFixture[str]) -> None:
    from tests.conftest import ROOT
    text = (ROOT / "docs" / "tutorial.md").read_text(encoding="utf-8")
    at = text.index("  Flows:\n    obstacle_reaction")
    shown = text[at:text.index("```", at)].rstrip("\n")
    main(["analyze", str(ROOT / "models" / "multimode_robot.mh"), "--mode", "explore"])
    assert shown in capsys.readouterr()[0]


def test_unbounded_reader_means_unbounded_slots(capsys: pytest.CaptureFixture[str],
                                               tmp_path: Path) -> None:
    """An overloaded processor: the reader's response is unbounded, so it may hold a
    value for ever and no finite buffer is safe; every output says so."""
    text = (CASES / "let_deadline_beyond_period.mh").read_text(encoding="utf-8").replace(
        "  period => 10 ms;\n  execution_time => 1 ms;\nend C;",
        "  period => 10 ms;\n  deadline => 30 ms;\n  execution_time => 10 ms;\nend C;")
    path = tmp_path / "overload.mh"
    path.write_text(text, encoding="utf-8")
    assert main(["analyze", str(path), "--format", "json"]) == 3
    (conn,) = cpu0(json.loads(capsys.readouterr()[0]))["connections"]
    assert conn["slots"] is None and conn["slots_exact"] is False
    main(["analyze", str(path)])
    assert "P.o -> C.i [delayed] same rate 1:1, unbounded slots" in capsys.readouterr()[0]
    assert main(["gen", "dot", str(path), "-o", str(tmp_path / "dot")]) == 0
    capsys.readouterr()
    dots = [p.read_text(encoding="utf-8") for p in (tmp_path / "dot").glob("*.dot")]
    assert any("unbounded slots" in d for d in dots)
