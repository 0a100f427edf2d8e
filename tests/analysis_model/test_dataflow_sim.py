"""The dataflow analysis judged by an independent brute-force simulation of the port
semantics (:mod:`tests.analysis_model.portsim`).

Random ``.mh`` models (printed, parsed, validated, analysed end to end): one or two
processors under RM, DM, explicit fixed priorities or EDF; harmonic and non-harmonic
periods; offsets (also beyond the period); deadlines below, at and beyond the period;
data and event data connections of all three timings with queue sizes and overflow
policies; a flow along the chain. The simulator gets its own task sets (effective costs
from this file's formula) and plays each port out job by job on real schedules (worst,
best and drawn execution times). Every analysed interval must contain every observed
value; where the analysis claims exactness the extremes must be attained; a dropped
event must be reported.

``METAH_HYPOTHESIS_EXAMPLES`` scales the example counts for deep runs.
"""

from __future__ import annotations

import os
from dataclasses import dataclass

from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st

from metah_py.analysis.dataflow import BufferReport, FlowReport
from metah_py.analysis.system import analyse_system
from metah_py.analysis.taskset import Policy
from metah_py.diagnostics import Diagnostics
from metah_py.lang import load_text
from metah_py.validate import validate
from tests.analysis_model.portsim import (
    Observation,
    SimConn,
    SimFlow,
    SimProc,
    Unfinished,
    run,
)

EXAMPLES = int(os.environ.get("METAH_HYPOTHESIS_EXAMPLES", "100"))
US = 1_000
POLICY = {"rate_monotonic": Policy.RATE_MONOTONIC,
          "deadline_monotonic": Policy.DEADLINE_MONOTONIC,
          "fixed_priority": Policy.FIXED_PRIORITY, "edf": Policy.EDF}
HARMONIC = [2_000, 4_000, 8_000, 16_000]
MIXED = [2_000, 3_000, 4_000, 5_000, 6_000, 10_000, 12_000, 15_000]


@dataclass
class Model:
    text: str
    procs: list[SimProc]
    conns: list[SimConn]
    flows: list[SimFlow]
    policies: dict[str, Policy]


@st.composite
def models(draw: st.DrawFn, sizes: tuple[int, int] = (2, 4), focus: bool = False
           ) -> Model:
    """A chain ``p0 -> p1 -> ...`` of ``sizes`` processes with a flow along it, and
    sometimes a process outside the chain that only interferes. ``focus``: event data,
    large offsets and small queues (start-up backlogs, losses)."""
    ncpu = draw(st.integers(1, 2))
    cpus = []
    for i in range(ncpu):
        sched = draw(st.sampled_from(list(POLICY)))
        cs, disp = draw(st.sampled_from([(0, 0), (0, 0), (5, 3), (10, 0)]))
        cpus.append((f"cpu{i}", sched, cs, disp))
    pool = draw(st.sampled_from([HARMONIC, MIXED]))
    n = draw(st.integers(*sizes))
    timings = [draw(st.sampled_from(["delayed", "delayed", "immediate", "sampled"]))
               for _ in range(n - 1)]
    kinds = [draw(st.booleans()) or focus for _ in range(n - 1)]  # event data?
    procs: list[dict[str, int | str | None]] = []
    for i in range(n):
        period = draw(st.sampled_from(pool))
        cpu = draw(st.integers(0, ncpu - 1))
        offset = draw(st.sampled_from([0, 0, period // 4, period // 2, 3 * period // 2,
                                       draw(st.integers(0, 2 * period))]))
        if focus and i > 0:
            offset = draw(st.integers(0, 4 * period))
        deadline = draw(st.sampled_from([period, period, period // 2 + 100,
                                         3 * period // 2, 2 * period]))
        if i > 0 and timings[i - 1] == "immediate":  # same frame as the producer
            prev = procs[i - 1]
            period, cpu, offset = int(prev["period"]), int(prev["cpu"]), int(prev["offset"])
            deadline = max(deadline, int(prev["deadline"]) + 100)
        procs.append({"period": period, "cpu": cpu, "offset": offset, "deadline": deadline})
    extra = draw(st.booleans())
    if extra:  # interferes only: not in the chain
        period = draw(st.sampled_from(pool))
        procs.append({"period": period, "cpu": draw(st.integers(0, ncpu - 1)),
                      "offset": draw(st.integers(0, period)), "deadline": period})
    for p in procs:
        period = int(p["period"])
        share = draw(st.integers(1, 12 if not extra else 25))  # percent of the period
        wcet = max(1, period * share // 100)
        bcet = draw(st.sampled_from([wcet, max(1, wcet // 2), 1]))
        p["wcet"], p["bcet"] = wcet, bcet
    # explicit priorities: producers of immediate connections above their consumers
    prios = draw(st.permutations(list(range(1, len(procs) + 1))))
    prio = list(prios)
    for i in range(1, n):
        if timings[i - 1] == "immediate" and prio[i - 1] < prio[i]:
            prio[i - 1], prio[i] = prio[i], prio[i - 1]
    for i in range(n - 1, 0, -1):  # re-establish after swaps
        if timings[i - 1] == "immediate":
            assume(prio[i - 1] > prio[i])
    conns = []
    for i in range(n - 1):
        caps = [None, 1, 2] if focus else [None, None, 1, 2, 3]
        cap = draw(st.sampled_from(caps)) if kinds[i] else None
        pol = draw(st.sampled_from(["drop_oldest", "drop_newest", "error"])) if cap else None
        transfer = draw(st.sampled_from([0, 0, 0, 2]))
        conns.append((i, i + 1, timings[i], kinds[i], cap, pol, transfer))
    lines = ["type T;"]
    for name, sched, cs, disp in cpus:
        lines += [f"processor {name} is", f"  scheduling => {sched};",
                  f"  context_switch => {cs} us;", f"  dispatch_overhead => {disp} us;",
                  f"end {name};"]
    for i, p in enumerate(procs):
        ports = []
        if 0 < i < n:
            ports.append(f"  i : in {'event ' if kinds[i - 1] else ''}data T;")
        if i < n - 1:
            ports.append(f"  o : out {'event ' if kinds[i] else ''}data T;")
        attrs = [f"  period => {p['period']} us;", f"  deadline => {p['deadline']} us;",
                 f"  offset => {p['offset']} us;",
                 f"  execution_time => {p['bcet']} us .. {p['wcet']} us;",
                 f"  priority => {prio[i]};"]
        lines += [f"process p{i} is", *ports, "attributes", *attrs, f"end p{i};"]
    lines += ["application app is", "  processes "
              + ", ".join(f"p{i}" for i in range(len(procs)))
              + ";", "  connections"]
    for s, d, timing, _, cap, pol, transfer in conns:
        props = [f"timing => {timing};"]
        if cap:
            props += [f"queue_size => {cap};", f"overflow => {pol};"]
        if transfer:
            props.append(f"transfer_time => {transfer} us;")
        lines.append(f"    p{s}.o -> p{d}.i {{ {' '.join(props)} }};")
    for ci in range(ncpu):
        members = [f"p{i}" for i, p in enumerate(procs) if p["cpu"] == ci]
        if members:
            lines.append(f"  on cpu{ci} ({', '.join(members)});")
    steps = ", ".join(f"p{i}.o -> p{i + 1}.i" for i in range(n - 1))
    lines += ["  flows", f"    flow chain : {steps};", "end app;"]
    sim_procs = []
    for i, p in enumerate(procs):
        _, sched, cs, disp = cpus[int(p["cpu"])]
        over = (2 * cs + disp + (conns[i - 1][6] if 0 < i < n else 0)) * US
        sim_procs.append(SimProc(f"p{i}", f"cpu{p['cpu']}", int(p["period"]) * US,
                                 int(p["deadline"]) * US, int(p["offset"]) * US,
                                 int(p["wcet"]) * US + over, int(p["bcet"]) * US + over,
                                 prio[i]))
    sim_conns = [SimConn(f"p{s}", f"p{d}", t, ev, cap, pol)
                 for s, d, t, ev, cap, pol, _ in conns]
    policies = {name: POLICY[sched] for name, sched, _, _ in cpus}
    return Model("\n".join(lines) + "\n", sim_procs, sim_conns,
                 [SimFlow("chain", tuple(range(n - 1)))], policies)


def _analyse(m: Model) -> tuple[list[BufferReport], FlowReport, bool]:
    diags = Diagnostics()
    system = load_text(m.text, "<random>", diags)
    assert system is not None and not diags.has_errors, diags
    errors = [d for d in validate(system) if d.severity.value == "error"]
    assume(not errors)
    (mode,) = analyse_system(system).applications[0].modes
    by_label = {b.connection.label: b for p in mode.processors for b in p.connections}
    conns = [by_label[f"{c.src}.o -> {c.dst}.i"] for c in m.conns]
    (flow,) = [f for p in mode.processors for f in p.flows]
    return conns, flow, mode.schedulable if hasattr(mode, "schedulable") else mode.feasible


def _within(lo: int | None, hi: int | None, seen: list[int], what: str) -> None:
    if not seen:
        return
    if lo is not None:
        assert lo <= min(seen), f"{what}: lower bound {lo} above observed {min(seen)}"
    if hi is not None:
        assert max(seen) <= hi, f"{what}: upper bound {hi} below observed {max(seen)}"


def _attained(lo: int | None, hi: int | None, seen: list[int], what: str) -> None:
    assert seen, f"{what}: claimed exact but nothing observed"
    assert (lo, hi) == (min(seen), max(seen)), f"{what}: exact {lo}..{hi}, observed " \
        f"{min(seen)}..{max(seen)}"


def check(m: Model, obs: Observation, conns: list[BufferReport], flow: FlowReport,
          exactness: bool) -> None:
    for c, b, o in zip(m.conns, conns, obs.conns, strict=True):
        label = b.connection.label
        _within(b.min_age_ns, b.max_age_ns, o.ages, f"{label} age")
        _within(b.min_reaction_ns, b.max_reaction_ns, o.reactions, f"{label} reaction")
        if c.event:
            need = b.queue_needed
            assert need is None or o.max_window <= need, (label, o.max_window, need)
            if b.startup_backlog is not None and o.startup is not None:
                assert o.startup <= b.startup_backlog, (label, o.startup)
            if o.dropped:
                assert b.overflow, f"{label}: {o.dropped} events dropped, not reported"
            if exactness and b.queue_exact:
                assert o.max_window == need, (label, o.max_window, need)
                assert o.startup == b.startup_backlog, (label, o.startup)
                if b.overflow:
                    assert o.dropped, f"{label}: overflow reported, nothing dropped"
        else:
            assert b.slots is None or o.max_live <= b.slots, (label, o.max_live, b.slots)
            if exactness and b.slots_exact:
                assert o.max_live == b.slots, (label, o.max_live, b.slots)
            seen = (o.max_reads_per_value, o.max_skipped)
            if b.max_reads_per_value is not None and b.max_values_skipped is not None:
                assert o.max_reads_per_value <= b.max_reads_per_value, (label, seen)
                assert o.max_skipped <= b.max_values_skipped, (label, seen)
                if exactness and b.freshness_exact:
                    assert seen == (b.max_reads_per_value, b.max_values_skipped), (
                        label, seen, b.max_reads_per_value, b.max_values_skipped)
        if exactness and b.exact_age:
            _attained(b.min_age_ns, b.max_age_ns, o.ages, f"{label} age")
        if exactness and b.reaction_exact:
            _attained(b.min_reaction_ns, b.max_reaction_ns, o.reactions,
                      f"{label} reaction")
    (fo,) = obs.flows
    if fo.reaction_sup is not None:
        assert flow.min_latency_ns <= fo.reaction_min, ("reaction min", flow, fo)
        if flow.latency_ns is not None:
            assert fo.reaction_sup <= flow.latency_ns, ("reaction max", flow, fo)
        if exactness and flow.reaction_exact:
            assert (flow.min_latency_ns, flow.latency_ns) == (fo.reaction_min,
                                                              fo.reaction_sup)
    if fo.age_max is not None:
        assert fo.age_min is not None and flow.min_age_ns <= fo.age_min, ("age min", fo)
        if flow.max_age_ns is not None:
            assert fo.age_max <= flow.max_age_ns, ("age max", flow, fo)
        if exactness and flow.age_exact:
            assert (flow.min_age_ns, flow.max_age_ns) == (fo.age_min, fo.age_max)


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(models(), st.sampled_from(["wcet", "bcet", 1, 2]))
def test_dataflow_bounds_contain_simulation(m: Model, execution: str | int) -> None:
    judge(m, execution)


def judge(m: Model, execution: str | int) -> None:
    """Analyse ``m``, simulate it, and check every figure against what was observed."""
    conns, flow, schedulable = _analyse(m)
    assume(schedulable)
    try:
        obs = run(m.procs, m.conns, m.flows, m.policies, execution=execution)
    except Unfinished:
        raise AssertionError("analysis says schedulable, simulation never finished") from None
    assert not obs.missed, "analysis says schedulable, simulation missed a deadline"
    check(m, obs, conns, flow, exactness=True)


@settings(max_examples=EXAMPLES, deadline=None,
          suppress_health_check=[HealthCheck.filter_too_much, HealthCheck.too_slow])
@given(models(sizes=(2, 3), focus=True), st.sampled_from(["wcet", "bcet", 3]))
def test_queues_backlogs_and_losses_against_simulation(m: Model, execution: str | int
                                                       ) -> None:
    """Event data with large consumer offsets and queues of 1 or 2: start-up backlogs,
    overflows under every policy, and reactions that follow the next event through."""
    judge(m, execution)
