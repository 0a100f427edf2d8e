"""Event-triggered chains (``released_by``): the holistic fixed point (Tindell & Clark
1994) against hand-worked figures and, as a property, against a brute-force simulator of
the distributed system (``tests/analysis/_holistic_bf.py``): no simulated response ever
exceeds the analysed bound, and a simulated miss is never called schedulable."""

from __future__ import annotations

from hypothesis import given, settings
from hypothesis import strategies as st

from metah_py.analysis.system import AnalysisConfig, analyse_system
from metah_py.model import (
    Application,
    Binding,
    Bus,
    BusPolicy,
    Connection,
    ExecTime,
    Port,
    PortDirection,
    PortKind,
    Process,
    Processor,
    Scheduling,
    System,
    Timing,
    TypeDef,
)
from metah_py.validate import validate
from tests.analysis._holistic_bf import HTask, worst

CFG = AnalysisConfig(sensitivity=False, advice=False, breakdown=False)


def _system(tasks: list[HTask], ms: int = 1) -> System:
    """The model of brute-force tasks (times scaled by ``ms`` ns); a trigger on another
    processor with a delay travels on a bus of that latency and no transmission time."""
    by = {t.name: t for t in tasks}
    procs = []
    conns = []
    buses = []
    for t in tasks:
        ports = []
        if t.trigger is not None:
            ports.append(Port("i", PortDirection.IN, PortKind.DATA, "T"))
        if any(u.trigger == t.name for u in tasks):
            ports.append(Port("o", PortDirection.OUT, PortKind.DATA, "T", message_size=0))
        procs.append(Process(t.name, tuple(ports), period_ns=t.period * ms,
                             execution_time=ExecTime(t.worst * ms, t.best * ms),
                             priority=t.priority,
                             released_by="i" if t.trigger is not None else None))
        if t.trigger is not None:
            bus = None
            if by[t.trigger].cpu != t.cpu and t.delay:
                bus = f"net_{t.name}"
                buses.append(Bus(bus, bandwidth_bps=1_000_000_000, latency_ns=t.delay * ms,
                                 policy=BusPolicy.FIFO))
            conns.append(Connection(t.trigger, "o", t.name, "i", timing=Timing.SAMPLED,
                                    bus=bus))
    cpus = sorted({t.cpu for t in tasks})
    app = Application("app", tuple(t.name for t in tasks), tuple(conns), tuple(
        Binding(f"cpu{c}", tuple(t.name for t in tasks if t.cpu == c)) for c in cpus))
    return System((TypeDef("T"),), tuple(Processor(f"cpu{c}", Scheduling.FIXED_PRIORITY)
                                         for c in cpus), tuple(procs), (app,),
                  buses=tuple(buses))


def _responses(system: System) -> tuple[dict[str, int | None], dict[str, object]]:
    assert not [d for d in validate(system) if d.severity.value == "error"], \
        [d.render() for d in validate(system)]
    (app,) = analyse_system(system, CFG).applications
    (mode,) = app.modes
    out = {p.name: p.response_time_ns for c in mode.processors for p in c.processes}
    return out, {"holistic": mode.holistic}


def test_mutual_chains_need_iterations() -> None:
    """p1 (cpu0) triggers c1 (cpu1), p2 (cpu1) triggers c2 (cpu0); each consumer has the
    higher priority on its processor, so each chain's jitter feeds the other's."""
    tasks = [HTask("p1", 0, 10, 2, 2, 1), HTask("c1", 1, 10, 3, 3, 2, trigger="p1"),
             HTask("p2", 1, 15, 2, 2, 1), HTask("c2", 0, 15, 4, 4, 2, trigger="p2")]
    r, info = _responses(_system(tasks, 1_000_000))
    hol = info["holistic"]
    assert hol is not None and hol.converged and hol.iterations >= 3  # type: ignore[attr-defined]
    # hand-worked (ms): step 1 (no jitter) R_p1 = 2 + 4 = 6, R_p2 = 2 + 3 = 5 -> J_c1 = 6,
    # J_c2 = 5; step 2: R_p2 = 2 + ceil((w + 6)/10) 3 = 8 (c1 twice) -> J_c2 = 8; step 3:
    # R_p1 = 2 + ceil((w + 8)/15) 4 = 6, R_p2 = 8: unchanged. R_c1 = 6 + 3, R_c2 = 8 + 4.
    assert r == {"p1": 6_000_000, "c1": 9_000_000, "p2": 8_000_000, "c2": 12_000_000}
    assert hol.jitter_ns == (("c1", 6_000_000), ("c2", 8_000_000))  # type: ignore[attr-defined]
    bf = worst(tasks, draws=0)
    assert all(bf[k] * 1_000_000 <= (r[k] or 0) for k in bf)


def test_a_chain_alone_is_exact() -> None:
    """Head alone on cpu0, its consumer alone on cpu1 behind a 2-unit network: the bound
    R_p + latency + C_c is attained."""
    tasks = [HTask("p", 0, 8, 3, 3, 1), HTask("c", 1, 8, 2, 2, 1, trigger="p", delay=2)]
    r, _ = _responses(_system(tasks))
    assert r == {"p": 3, "c": 7}
    assert worst(tasks, draws=0) == {"p": 3, "c": 7}


@st.composite
def _chains(draw: st.DrawFn) -> list[HTask]:
    n_heads = draw(st.integers(1, 3))
    tasks: list[HTask] = []
    for h in range(n_heads):
        period = draw(st.sampled_from([4, 5, 6, 8, 10, 12]))
        prev = None
        for k in range(draw(st.integers(1, 3))):
            w = draw(st.integers(1, max(1, period // 4)))
            b = draw(st.integers(1, w))
            cpu = draw(st.integers(0, 1))
            name = f"t{h}_{k}"
            delay = 0
            if prev is not None and prev.cpu != cpu:
                delay = draw(st.integers(0, 2))
            tasks.append(HTask(name, cpu, period, b, w, 0,
                               trigger=prev.name if prev else None, delay=delay))
            prev = tasks[-1]
    # distinct priorities per cpu, in a drawn order
    out = []
    for cpu in (0, 1):
        on = [t for t in tasks if t.cpu == cpu]
        order = draw(st.permutations(list(range(len(on)))))
        out += [HTask(t.name, t.cpu, t.period, t.best, t.worst, order[i] + 1, t.trigger,
                      t.delay) for i, t in enumerate(on)]
    return sorted(out, key=lambda t: t.name)


@settings(max_examples=40, deadline=None)
@given(_chains(), st.integers(0, 2 ** 16))
def test_holistic_bound_is_safe(tasks: list[HTask], seed: int) -> None:
    r, info = _responses(_system(tasks))
    bf = worst(tasks, draws=1, seed=seed)
    for t in tasks:
        bound = r[t.name]
        if bound is not None:
            assert bf[t.name] <= bound, (t.name, bf, r, info)
        if bf[t.name] > t.period:  # a simulated miss: never called schedulable
            assert bound is None or bound > t.period, (t.name, bf, r)
