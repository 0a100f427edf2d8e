"""Fixtures of the generator tests."""

from __future__ import annotations

from metah_py.translate.network import (
    Fsa,
    FsaRule,
    FsaState,
    Link,
    NetNode,
    Network,
    Source,
)


def tiny_network(nasty: bool = False) -> Network:
    """A hand-built goto(x,y)-like robot network with one FSA (two states). With
    ``nasty``, names carry every character DOT could choke on."""
    q = 'x"];\\N\nevil[label="' if nasty else ""
    sensor, goal, move, stop, at_goal, fsa, drive = (
        "$AN_1*sense-obs.1" + q, "goal" + q, "$AN_move" + q, "stop", "$at_goal" + q,
        "$AN_fsa" + q, "wheels")
    nodes = (
        NetNode(sensor, "DETECT_OBSTACLES", "Get obstacles"),
        NetNode(goal, "CONSTANT", None),
        NetNode(move, "MOVE_TO", 'move "there"' + q),
        NetNode(stop, "NOOP", None),
        NetNode(at_goal, "IS_AT_GOAL", None),
        NetNode(fsa, f"{fsa}_proc", "The State Machine"),
        NetNode(drive, "DRIVE", "The Wheels"),
    )
    links = (
        Link(move, "obstacles", Source(node=sensor)),
        Link(move, "goal", Source(node=goal)),
        Link(move, "gain", Source(const="{0.5}")),
        Link(at_goal, "goal", Source(node=goal)),
        Link(fsa, "society", Source(node=stop)),
        Link(fsa, "society", Source(node=move)),
        Link(fsa, "triggers", Source(node=at_goal)),
        Link(drive, "v", Source(node=fsa)),
    )
    states = (
        FsaState(0, "Start", "Start", "Stop", stop, ()),
        FsaState(1, "$AN_s1", "GoTo" + q, "GoTo", move, (at_goal,)),
        FsaState(2, "$AN_s2", "Done", "Stop", stop, ()),
    )
    rules = (
        FsaRule("Start", "$AN_s1", goal, 0, 0),
        FsaRule("$AN_s1", "$AN_s2", at_goal, 0, 0),
    )
    f = Fsa(fsa, f"{fsa}_proc", "The State Machine", (stop, move), (at_goal,), states, rules)
    return Network("tinyRobot1" + q, nodes, links, (f,))
