"""Multi-robot missions: the per-robot models combined into one team model.

A MissionLab mission with several robots yields one network per robot (FORMATS.md §5);
``mlab2mh translate`` writes one ``.mh`` model per robot and, for a multi-robot mission,
one **team model** (``docs/mlab2mh.md``, "Multi-robot missions"):

- one processor per robot (``<robot>_cpu``, the profile's processor attributes), or the
  processors of a ``--robots-on ROBOT=PROCESSOR`` mapping (several robots may share one);
- every robot's processes, prefixed with the robot (``<robot>_<process>``), their local
  connections unchanged;
- the **inter-robot communication the mission uses**, as connections over one
  wireless-like bus (:data:`RADIO`): a sender node on one robot to every matching
  receiver node on every other robot (:data:`CHANNELS`);
- modes: one per FSA state of every robot (``<robot>_<mode>``): that robot's active set in
  that state, every other robot fully active (a superset of any state they may be in, so
  each processor's and the bus's analysis is a safe upper bound for every combination of
  the robots' states).

MissionLab's communication agents talk through a shared medium (the robots' radios; the
console's CNP auctioneer relays bids and awards): ``NOTIFY``/``NOTIFY_ROBOTS`` broadcast a
message that ``NOTIFIED_ONCE`` with the same message text detects;
``NOTIFY_ROBOTS_OBJECT_LOCATION`` feeds ``NOTIFIED_OBJECT_LOCATION`` /
``IS_OBJECT_LOCATION_NOTIFIED``; the contract-net agents (``CNP_*``) exchange task offers,
bids, awards and completions. ``ALERT`` (to the operator), ``NOTIFY_GOALS`` (to the
console) and ``COMM_SIGNAL_STRONG_ENOUGH`` (a radio measurement) carry nothing from robot
to robot; a sender with no receiver on another robot gives no connection (listed in the
team map as ``unmatched``). A robot does not receive its own messages.
"""

from __future__ import annotations

import re
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import Any

from metah_py.model import (
    Application,
    Binding,
    Bus,
    BusPolicy,
    Connection,
    Mode,
    Port,
    PortDirection,
    PortKind,
    Process,
    Processor,
    Scheduling,
    System,
    TypeDef,
)
from metah_py.translate.emit import Namer, Translation
from metah_py.translate.network import Network

RADIO = Bus("team_radio", bandwidth_bps=1_000_000, latency_ns=5_000_000,
            policy=BusPolicy.FIFO, frame_overhead_bits=400)
"""The default wireless-like bus (documented in ``docs/mlab2mh.md``): one shared medium,
first in first out (the medium serves one frame at a time whoever sends it, so the FIFO
bound ``J + L`` of ``docs/distribution.md`` holds for any work-conserving access order);
1 Mbit/s (802.11's lowest basic rate, what a robot radio keeps at the edge of its range),
5 ms per frame for channel access, propagation and the protocol stack, and 400 bits of
framing (802.11 MAC header, FCS and PHY preamble at the basic rate, rounded up).
Illustrative, like the timing profile: edit the ``bus team_radio`` block of the team model
with measured figures."""

CLOCK_SKEW_NS = 1_000_000
"""Default bound on the robots' clock skew (``clock_skew``): robots synchronised to 1 ms
(NTP on a local network or ``metah run``'s epoch agreement, ``docs/distribution.md``)."""


@dataclass(frozen=True, slots=True)
class Channel:
    """One kind of inter-robot message: who sends it, who receives it, how senders and
    receivers are matched (``key``: the constant input whose text must be equal, or
    ``None``: every sender reaches every receiver), the port type and message size."""

    name: str
    senders: frozenset[str]
    receivers: frozenset[str]
    key: tuple[str, str] | None  # (sender input, receiver input)
    type: str
    message_size: int


CHANNELS: tuple[Channel, ...] = (
    Channel("notify", frozenset({"NOTIFY", "NOTIFY_ROBOTS"}), frozenset({"NOTIFIED_ONCE"}),
            ("notifymessage", "notifymessage"), "team_notify", 64),
    Channel("object_location", frozenset({"NOTIFY_ROBOTS_OBJECT_LOCATION"}),
            frozenset({"NOTIFIED_OBJECT_LOCATION", "IS_OBJECT_LOCATION_NOTIFIED"}), None,
            "team_object_location", 32),
    Channel("cnp", frozenset({"CNP_INJECT_TASK", "CNP_BID_ON_TASK",
                              "CNP_NOTIFY_TASK_COMPLETED", "CNP_NOTIFY_WON_TASK_STARTED"}),
            frozenset({"CNP_GOT_A_TASK", "CNP_IS_TASK_CHANGED", "CNP_IS_TASK_WON",
                       "CNP_IS_TASK_LOST", "CNP_WON_TASK_IS", "CNP_IS_AUCTION_ENDED",
                       "CNP_IS_AUCTION_FAILED", "CNP_TASK_COMPLETION_NOTIFIED"}), None,
            "team_cnp", 256),
)
"""Default message sizes (bytes, illustrative): a notify message text, an object location
(three doubles and an id), a contract-net message (task name and constraint string)."""

ONE_WAY = frozenset({"ALERT", "NOTIFY_GOALS"})
"""Senders whose messages go to the operator's console, not to another robot."""


@dataclass(frozen=True, slots=True)
class TeamLink:
    """One inter-robot message path: sender node on one robot to a receiver node."""

    channel: str
    topic: str | None
    src_robot: str
    src_node: str
    dst_robot: str
    dst_node: str


@dataclass(frozen=True, slots=True)
class Team:
    """The team model and what maps it back to the robots."""

    system: System
    app_name: str
    robots: dict[str, dict[str, Any]]  # robot module -> processor, prefix, processes
    links: tuple[TeamLink, ...]
    unmatched: tuple[tuple[str, str, str], ...]  # (robot, node, procedure)
    # "a.p -> b.q" -> the message paths it carries (one sender, receivers in one process)
    connections: dict[str, tuple[TeamLink, ...]] = field(default_factory=dict)

    def team_map(self) -> dict[str, Any]:
        """The ``<mission>_team.map.json`` document (schema ``mlab2mh-team-map/1``)."""
        return {
            "schema": "mlab2mh-team-map/1",
            "application": self.app_name,
            "robots": self.robots,
            "bus": RADIO.name,
            "connections": {
                c: {"channel": lks[0].channel, "topic": lks[0].topic,
                    "from": [lks[0].src_robot, lks[0].src_node],
                    "to": [[lk.dst_robot, lk.dst_node] for lk in lks]}
                for c, lks in self.connections.items()},
            "unmatched": [{"robot": r, "node": n, "procedure": p} for r, n, p in
                          self.unmatched],
        }


def _const(net: Network, node: str, inp: str) -> str | None:
    for lk in net.inputs_of(node):
        if lk.input == inp and lk.source.const is not None:
            return lk.source.const.strip()
    return None


def message_links(nets: Sequence[Network]) -> tuple[list[TeamLink],
                                                     list[tuple[str, str, str]]]:
    """Every inter-robot (sender, receiver) pair of the mission (:data:`CHANNELS`), and
    the senders that reach no other robot."""
    links: list[TeamLink] = []
    unmatched: list[tuple[str, str, str]] = []
    for ch in CHANNELS:
        for a in nets:
            for s in a.nodes:
                if s.proc not in ch.senders:
                    continue
                topic = _const(a, s.name, ch.key[0]) if ch.key else None
                found = False
                for b in nets:
                    if b is a:
                        continue
                    for r in b.nodes:
                        if r.proc not in ch.receivers:
                            continue
                        if ch.key is not None and (topic is None
                                                   or _const(b, r.name, ch.key[1]) != topic):
                            continue
                        links.append(TeamLink(ch.name, topic, a.module, s.name, b.module,
                                              r.name))
                        found = True
                if not found:
                    unmatched.append((a.module, s.name, s.proc))
    for a in nets:
        unmatched.extend((a.module, s.name, s.proc) for s in a.nodes if s.proc in ONE_WAY)
    return links, sorted(set(unmatched))


def parse_robots_on(text: str) -> dict[str, str]:
    """``ROBOT=PROCESSOR[,ROBOT=PROCESSOR...]`` -> mapping; ``ValueError`` with a reason."""
    out: dict[str, str] = {}
    for item in text.split(","):
        robot, sep, proc = item.strip().partition("=")
        robot, proc = robot.strip(), proc.strip()
        if not sep or not robot or not proc:
            raise ValueError(f"'{item.strip()}' is not ROBOT=PROCESSOR")
        if not re.fullmatch(r"[A-Za-z][A-Za-z0-9_]*", proc):
            raise ValueError(f"processor name '{proc}' is not an identifier")
        if robot in out and out[robot] != proc:
            raise ValueError(f"robot '{robot}' is mapped twice")
        out[robot] = proc
    return out


def combine(trs: Sequence[Translation], mission: str,
            robots_on: Mapping[str, str] | None = None) -> Team:
    """The team model of a multi-robot mission's translations (module doc).

    ``robots_on`` maps robot names (the network's module name or the robot model's
    application name) to processor names; unmapped robots get their own ``<robot>_cpu``.
    Raises ``KeyError`` naming a robot of the mapping the mission does not have.
    """
    robots_on = dict(robots_on or {})
    known = {tr.network.module: tr for tr in trs} | {tr.app_name: tr for tr in trs}
    for r in robots_on:
        if r not in known:
            raise KeyError(r)
    proc_of_robot: dict[str, str] = {}
    for tr in trs:
        m = robots_on.get(tr.network.module) or robots_on.get(tr.app_name)
        proc_of_robot[tr.network.module] = m or f"{tr.app_name}_cpu"
    # processors (first robot mapped on a processor gives its attributes)
    processors: dict[str, Processor] = {}
    for tr in trs:
        name = proc_of_robot[tr.network.module]
        if name not in processors:
            cpu = tr.system.processors[0]
            processors[name] = Processor(name, cpu.scheduling, cpu.context_switch_ns,
                                         cpu.dispatch_overhead_ns)
    # processes, prefixed
    names = Namer([*processors, RADIO.name, *(ch.type for ch in CHANNELS)])
    prefixed: dict[tuple[str, str], str] = {}
    for tr in trs:
        for p in tr.system.processes:
            prefixed[(tr.network.module, p.name)] = names.fresh(f"{tr.app_name}_{p.name}")
    types: set[str] = {t.name for tr in trs for t in tr.system.types}
    links, unmatched = message_links([tr.network for tr in trs])
    by_module = {tr.network.module: tr for tr in trs}

    def process_of(robot: str, node: str) -> str:
        tr = by_module[robot]
        for p, members in tr.process_members.items():
            if node in members:
                return prefixed[(robot, p)]
        raise LookupError(node)  # every node is in one process (emit)

    channel = {ch.name: ch for ch in CHANNELS}
    extra_out: dict[str, dict[str, Port]] = {}
    extra_in: dict[str, dict[str, Port]] = {}
    team_conns: dict[tuple[str, str, str, str], list[TeamLink]] = {}
    for lk in links:
        ch = channel[lk.channel]
        types.add(ch.type)
        src_tr = by_module[lk.src_robot]
        a = process_of(lk.src_robot, lk.src_node)
        b = process_of(lk.dst_robot, lk.dst_node)
        out_port = f"tx_{src_tr.node_names[lk.src_node]}"
        in_port = f"rx_{src_tr.app_name}_{src_tr.node_names[lk.src_node]}"
        extra_out.setdefault(a, {})[out_port] = Port(out_port, PortDirection.OUT,
                                                     PortKind.DATA, ch.type,
                                                     message_size=ch.message_size)
        extra_in.setdefault(b, {})[in_port] = Port(in_port, PortDirection.IN, PortKind.DATA,
                                                   ch.type)
        team_conns.setdefault((a, out_port, b, in_port), []).append(lk)
    processes: list[Process] = []
    for tr in trs:
        for p in tr.system.processes:
            name = prefixed[(tr.network.module, p.name)]
            ports = (*p.ports, *sorted(extra_in.get(name, {}).values(), key=lambda q: q.name),
                     *sorted(extra_out.get(name, {}).values(), key=lambda q: q.name))
            processes.append(replace(p, name=name, ports=ports))
    processes = _priorities(processes, {
        prefixed[(tr.network.module, p.name)]: proc_of_robot[tr.network.module]
        for tr in trs for p in tr.system.processes}, processors)
    # connections: local ones renamed, then the team ones
    conns: list[Connection] = []
    for tr in trs:
        (app,) = tr.system.applications
        m = tr.network.module
        conns.extend(replace(c, src_process=prefixed[(m, c.src_process)],
                             dst_process=prefixed[(m, c.dst_process)]) for c in app.connections)
    robot_of_proc = {v: k[0] for k, v in prefixed.items()}
    used_bus = False
    conn_links: dict[str, tuple[TeamLink, ...]] = {}
    for (a, op, b, ip), lks in sorted(team_conns.items()):
        remote = proc_of_robot[robot_of_proc[a]] != proc_of_robot[robot_of_proc[b]]
        used_bus |= remote
        conns.append(Connection(a, op, b, ip, bus=RADIO.name if remote else None))
        conn_links[f"{a}.{op} -> {b}.{ip}"] = tuple(lks)
    # modes: one per robot state, the other robots fully active
    modes: list[Mode] = []
    mode_names = Namer(names.taken)
    all_procs = [p.name for p in processes]
    initial_done = False
    for tr in trs:
        (app,) = tr.system.applications
        m = tr.network.module
        mine = {prefixed[(m, p.name)] for p in tr.system.processes}
        others = [p for p in all_procs if p not in mine]
        for md in app.modes:
            on = [prefixed[(m, p)] for p in (md.processes or ())]
            on_set = set(on)
            modes.append(Mode(
                mode_names.fresh(f"{tr.app_name}_{md.name}"),
                initial=md.initial and not initial_done,
                processes=tuple(p for p in all_procs if p in on_set or p in others),
                nodes=tuple((prefixed[(m, p)], n) for p, n in md.nodes),
            ))
            initial_done |= md.initial
    if modes and not any(md.initial for md in modes):
        modes[0] = replace(modes[0], initial=True)
    app_name = Namer([*all_procs, *processors, RADIO.name, *types]).fresh(mission + "_team")
    bindings: list[Binding] = []
    for cpu_name in processors:
        on_cpu = tuple(p.name for p in processes
                       if proc_of_robot[robot_of_proc[p.name]] == cpu_name)
        bindings.append(Binding(cpu_name, on_cpu))
    application = Application(
        app_name, processes=tuple(all_procs), connections=tuple(conns),
        bindings=tuple(bindings), modes=tuple(modes),
        clock_skew_ns=CLOCK_SKEW_NS if len(processors) > 1 else 0,
    )
    system = System(
        types=tuple(TypeDef(t) for t in sorted(types)),
        processors=tuple(processors.values()),
        processes=tuple(processes),
        applications=(application,),
        buses=(RADIO,) if used_bus else (),
        path=f"<{mission}_team.mh>",
    )
    robots = {
        tr.network.module: {
            "application": tr.app_name,
            "processor": proc_of_robot[tr.network.module],
            "processes": {prefixed[(tr.network.module, p.name)]: p.name
                          for p in tr.system.processes},
        } for tr in trs}
    return Team(system, app_name, robots, tuple(links), tuple(unmatched), conn_links)


def _priorities(processes: list[Process], cpu_of: dict[str, str],
                processors: dict[str, Processor]) -> list[Process]:
    """Explicit fixed priorities renumbered per processor (rate order, then name) when
    several robots share one: each robot's own numbering would clash."""
    out = list(processes)
    for cpu, spec in processors.items():
        if spec.scheduling is not Scheduling.FIXED_PRIORITY:
            continue
        idx = [i for i, p in enumerate(out) if cpu_of[p.name] == cpu]
        ranked = sorted(idx, key=lambda i: (out[i].period_ns or 0, out[i].name))
        for k, i in enumerate(ranked):
            out[i] = replace(out[i], priority=len(ranked) - k)
    return out
