"""``mlab2mh profile-skeleton``: a complete timing profile to start from.

Every CNL procedure the mission's robots run gets an execution-time line, every node
with no node inputs (a sensor or a parameter source: a critical node) a period line by
its procedure, and every node that no critical node would reach (a cycle fed by
nothing) a period line of its own: exactly what ``mlab2mh translate`` needs (no ML401,
ML402 or ML403). The values are PLACEHOLDERS, valid so that the file translates at
once, and each line says so and how many nodes use it, with an example node: replace
them with measured times (``metah calibrate``) and designed rates.
"""

from __future__ import annotations

import json
from collections.abc import Sequence

from metah_py.translate.network import Network
from metah_py.translate.periods import node_predecessors

PLACEHOLDER_EXEC = "1 ms"
PLACEHOLDER_PERIOD = "100 ms"
PLACEHOLDER_FSA = "0.1 ms"


def _key(name: str) -> str:
    """A TOML key: bare when it can be, else a basic string."""
    bare = name.replace("_", "").replace("-", "").isalnum() and name.isascii()
    return name if bare else json.dumps(name)


def _uses(nodes: Sequence[tuple[str, str]]) -> dict[str, list[str]]:
    out: dict[str, list[str]] = {}
    for node, proc in nodes:
        out.setdefault(proc, []).append(node)
    return out


def _unreached(net: Network, critical: set[str]) -> list[str]:
    """Nodes no critical node reaches through node links: one per cycle is listed (the
    first, in declaration order, of each group a single period would feed)."""
    preds = node_predecessors(net)
    succs: dict[str, list[str]] = {n: [] for n in preds}
    for dst, srcs in preds.items():
        for src in srcs:
            succs[src].append(dst)

    def spread(start: list[str], seen: set[str]) -> None:
        todo = list(start)
        while todo:
            n = todo.pop()
            if n in seen:
                continue
            seen.add(n)
            todo.extend(succs[n])

    reached: set[str] = set()
    spread(sorted(critical), reached)
    picked: list[str] = []
    for n in (x.name for x in net.nodes):
        if n not in reached:
            picked.append(n)
            spread([n], reached)
    return picked


def render_skeleton(nets: Sequence[Network], source: str) -> str:
    """The profile text for the robots of ``nets`` (translated from ``source``)."""
    exec_uses: list[tuple[str, str]] = []
    source_uses: list[tuple[str, str]] = []
    unreached: list[tuple[str, str]] = []
    for net in nets:
        defined = {p.name for p in net.procedures}
        preds = node_predecessors(net)
        sources = {n.name for n in net.nodes if not preds[n.name]}
        for n in net.nodes:
            if n.proc not in defined:
                exec_uses.append((n.name, n.proc))
            if n.name in sources:
                source_uses.append((n.name, n.proc))
        for name in _unreached(net, sources):
            unreached.append((name, net.node(name).proc))
    robots = ", ".join(net.module for net in nets)
    lines = [
        f"# mlab2mh timing profile skeleton for {source} (robots: {robots}).",
        "#",
        "# Every value below is a PLACEHOLDER, valid only so that the file translates as it",
        "# is: measure execution times (metah calibrate) and choose the periods of the",
        "# critical nodes (sensors, parameter sources) before trusting any analysis.",
        "# Times are strings with a unit (ns, us, ms, s); reference: docs/mlab2mh.md.",
        'schema = "mlab2mh-profile/1"',
        "",
        "[processor]",
        'name = "robot_cpu"',
        'scheduling = "rate_monotonic"     # rate_monotonic | deadline_monotonic | '
        "fixed_priority | edf",
        'context_switch = "0 us"           # PLACEHOLDER',
        'dispatch_overhead = "0 us"        # PLACEHOLDER',
        "",
        "[execution]",
        f'fsa = "{PLACEHOLDER_FSA}"                   # PLACEHOLDER: every generated FSA '
        "procedure",
        "",
        "[execution.procedures]",
    ]
    for proc, nodes in sorted(_uses(exec_uses).items()):
        lines.append(f'{_key(proc)} = "{PLACEHOLDER_EXEC}"  # PLACEHOLDER: {len(nodes)} '
                     f"node{'s' if len(nodes) != 1 else ''}, e.g. {nodes[0]}")
    lines += ["", "[execution.nodes]", "# per node, wins over the procedure", "",
              "[periods.procedures]",
              "# critical nodes: the nodes with no node inputs, by procedure"]
    for proc, nodes in sorted(_uses(source_uses).items()):
        lines.append(f'{_key(proc)} = "{PLACEHOLDER_PERIOD}"  # PLACEHOLDER: {len(nodes)} '
                     f"source node{'s' if len(nodes) != 1 else ''}, e.g. {nodes[0]}")
    lines += ["", "[periods.nodes]", "# per node, wins over the procedure"]
    for name, proc in unreached:
        lines.append(f'{_key(name)} = "{PLACEHOLDER_PERIOD}"  # PLACEHOLDER: a cycle no '
                     f"critical node reaches ({proc})")
    return "\n".join(lines) + "\n"
