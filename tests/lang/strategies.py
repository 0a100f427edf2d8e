"""Hypothesis strategies for ``.mh`` models (shared by the round-trip and fmt tests)."""

from __future__ import annotations

import keyword

from hypothesis import strategies as st

from metah_py.lang.parser import keywords
from metah_py.model import (
    Application,
    Binding,
    Connection,
    ExecTime,
    Flow,
    FlowStep,
    MissPolicy,
    Mode,
    ModeTransition,
    Node,
    Overflow,
    OverrunPolicy,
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

implementations = st.none() | st.from_regex(
    r"\A[a-z_][a-z0-9_]{0,6}(\.[a-z_][a-z0-9_]{0,6}){0,2}:[a-z_][a-z0-9_]{0,6}\Z").filter(
    lambda s: not any(keyword.iskeyword(p) for p in s.replace(":", ".").split(".")))
names = st.from_regex(r"\A[A-Za-z_][A-Za-z0-9_]{0,10}\Z").filter(lambda s: s not in keywords())
times = st.integers(min_value=0, max_value=10**13)
positive = st.integers(min_value=1, max_value=10**13)


@st.composite
def exec_times(draw: st.DrawFn) -> ExecTime:
    worst = draw(times)
    best = draw(st.none() | st.integers(min_value=0, max_value=worst))
    return ExecTime(worst, best)


@st.composite
def ports(draw: st.DrawFn) -> Port:
    kind = draw(st.sampled_from(PortKind))
    queued = kind is PortKind.EVENT_DATA
    return Port(
        name=draw(names),
        direction=draw(st.sampled_from(PortDirection)),
        kind=kind,
        type=draw(names),
        queue_size=draw(st.none() | st.integers(1, 64)) if queued else None,
        overflow=draw(st.none() | st.sampled_from(Overflow)) if queued else None,
    )


@st.composite
def processes(draw: st.DrawFn) -> Process:
    use_nodes = draw(st.booleans())
    return Process(
        name=draw(names),
        ports=tuple(draw(st.lists(ports(), max_size=4))),
        period_ns=draw(st.none() | positive),
        deadline_ns=draw(st.none() | positive),
        offset_ns=draw(times),
        execution_time=None if use_nodes else draw(st.none() | exec_times()),
        nodes=tuple(
            Node(draw(names), draw(exec_times()), draw(implementations))
            for _ in range(draw(st.integers(0, 5)))
        ) if use_nodes else None,
        priority=draw(st.none() | st.integers(-5, 1000)),
        criticality=draw(st.none() | st.integers(0, 5)),
        implementation=None if use_nodes else draw(implementations),
        on_overrun=draw(st.none() | st.sampled_from(OverrunPolicy)),
        on_miss=draw(st.none() | st.sampled_from(MissPolicy)),
    )


@st.composite
def applications(draw: st.DrawFn) -> Application:
    procs = tuple(draw(st.lists(names, min_size=1, max_size=5)))
    conns = tuple(
        Connection(draw(names), draw(names), draw(names), draw(names),
                   timing=draw(st.sampled_from(Timing)),
                   queue_size=draw(st.none() | st.integers(1, 9)),
                   overflow=draw(st.none() | st.sampled_from(Overflow)),
                   transfer_ns=draw(times))
        for _ in range(draw(st.integers(0, 4)))
    )
    binds = tuple(
        Binding(draw(names), draw(st.none() | st.lists(names, min_size=1, max_size=3).map(tuple)))
        for _ in range(draw(st.integers(0, 3)))
    )
    modes = tuple(
        Mode(draw(names), draw(st.booleans()),
             draw(st.none() | st.lists(names, min_size=1, max_size=3).map(tuple)),
             tuple(draw(st.lists(st.tuples(names, names), max_size=3))))
        for _ in range(draw(st.integers(0, 3)))
    )
    flows = tuple(
        Flow(draw(names),
             tuple(FlowStep(draw(names), draw(names), draw(names), draw(names))
                   for _ in range(draw(st.integers(1, 3)))),
             draw(st.none() | positive), age_ns=draw(st.none() | positive))
        for _ in range(draw(st.integers(0, 2)))
    )
    transitions = tuple(
        ModeTransition(draw(names), draw(names), draw(names), draw(names))
        for _ in range(draw(st.integers(0, 3)))
    )
    return Application(draw(names), procs, conns, binds, modes, flows,
                       transitions=transitions)


@st.composite
def systems(draw: st.DrawFn) -> System:
    return System(
        types=tuple(TypeDef(n) for n in draw(st.lists(names, max_size=4))),
        processors=tuple(
            Processor(draw(names), draw(st.sampled_from(Scheduling)), draw(times), draw(times))
            for _ in range(draw(st.integers(0, 3)))
        ),
        processes=tuple(draw(st.lists(processes(), max_size=4))),
        applications=tuple(draw(st.lists(applications(), max_size=2))),
    )
