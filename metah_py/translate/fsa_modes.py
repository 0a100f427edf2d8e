"""FSA transitions and the reachable product of a robot's independent FSAs.

MissionLab's FSA (FORMATS.md §6, :mod:`metah_py.behaviors.fsa`): each cycle the FSA
evaluates the current state's rules in their written order and the *first true trigger*
gives the next state. A state without rules is final.

A robot often has several **independent** (top-level) FSAs: one for the wheels and one
for the camera. Each runs on its own, so the robot's state is a *combination* (one state
per FSA), and the nodes that run in a cycle depend on the whole combination. This module

1. extracts each FSA's transitions (:func:`fsa_transitions`): rule order kept; a rule
   after one whose trigger is *always true* (a ``CONSTANT`` node fed ``{true}``, the
   CDL ``Immediate``) or whose trigger repeats an earlier rule's of the same state can
   never fire first and gives no transition; a rule back to its own state changes
   nothing and gives none;
2. enumerates the combinations reachable from the start states, breadth first, one
   FSA moving at a time (:func:`reachable_product`). Triggers are inputs the translator
   cannot evaluate, so every live rule may fire in any cycle; two FSAs moving in the same
   cycle reach the same combination as the two moves one after the other, so the
   reachable set is the same as under simultaneous moves. A documented limit
   (:data:`MAX_COMBINATIONS`) bounds the enumeration: beyond it the caller falls back to
   one mode per FSA state and says so (never silently).

Pure functions of plain data: the property tests compare them with a brute-force
exploration of the full product (``tests/translate/test_fsa_modes.py``).
"""

from __future__ import annotations

from collections import deque
from collections.abc import Callable, Sequence
from dataclasses import dataclass

from metah_py.translate.network import Fsa, Network

MAX_COMBINATIONS = 4096
"""Most reachable combinations (modes) one robot's product may have. The corpus's largest
has 24 (a 12-state wheels FSA with a 2-state camera FSA); 4096 modes is already more than
a readable model or an analysis report of every mode can carry."""


@dataclass(frozen=True, slots=True)
class Transition:
    """One live rule of one FSA: ``source -> target when trigger`` (``priority``: the
    rule's rank among its state's rules, 0 first)."""

    fsa: str
    source: str
    target: str
    trigger: str
    priority: int


@dataclass(frozen=True, slots=True)
class Machine:
    """One FSA as the product needs it: its node, start state, states and transitions."""

    fsa: str
    start: str
    states: tuple[str, ...]
    transitions: tuple[Transition, ...]


@dataclass(frozen=True, slots=True)
class Edge:
    """A transition between two combinations (indices into :attr:`Product.combinations`);
    ``machine`` is the index of the FSA that moves."""

    source: int
    target: int
    machine: int
    transition: Transition


@dataclass(frozen=True, slots=True)
class Product:
    """The reachable combinations (one state per machine, machine order), breadth-first
    order from the start combination (index 0), and every edge between them."""

    machines: tuple[Machine, ...]
    combinations: tuple[tuple[str, ...], ...]
    edges: tuple[Edge, ...]


def start_state(fsa: Fsa) -> str:
    """The state called ``Start`` (case-insensitively), else the first by index (the
    FSA node's own rule, :mod:`metah_py.translate.nodes`)."""
    for s in fsa.states:
        if s.name.lower() == "start":
            return s.name
    return min(fsa.states, key=lambda s: s.index).name


def always_true_triggers(net: Network) -> frozenset[str]:
    """Nodes that are true in every cycle: ``CONSTANT`` with its one input the constant
    ``{true}`` (what CDL's ``Immediate`` becomes)."""
    out = set()
    for n in net.nodes:
        if n.proc != "CONSTANT":
            continue
        links = net.inputs_of(n.name)
        if len(links) == 1 and links[0].source.const is not None and \
                links[0].source.const.replace(" ", "").lower() == "{true}":
            out.add(n.name)
    return frozenset(out)


def fsa_transitions(fsa: Fsa, always: Callable[[str], bool]) -> tuple[Transition, ...]:
    """The rules of ``fsa`` that can fire, per source state in priority order (module
    doc, step 1). ``always(node)`` tells whether a trigger is true in every cycle."""
    by_state: dict[str, list[tuple[int, int, str, str]]] = {}
    for pos, r in enumerate(fsa.rules):
        by_state.setdefault(r.from_state, []).append((r.priority, pos, r.trigger, r.to_state))
    order = {s.name: s.index for s in fsa.states}
    out: list[Transition] = []
    for state in sorted(by_state, key=lambda s: (order.get(s, len(order)), s)):
        seen: set[str] = set()
        for rank, (_, _, trigger, target) in enumerate(sorted(by_state[state])):
            if trigger in seen:
                continue  # an earlier rule with the same trigger always fires first
            seen.add(trigger)
            if target != state:
                out.append(Transition(fsa.node, state, target, trigger, rank))
            if always(trigger):
                break  # no later rule of this state is ever evaluated first
    return tuple(out)


def machine(fsa: Fsa, always: Callable[[str], bool]) -> Machine:
    return Machine(fsa.node, start_state(fsa),
                   tuple(s.name for s in sorted(fsa.states, key=lambda s: s.index)),
                   fsa_transitions(fsa, always))


class TooManyCombinations(Exception):
    """The reachable product has more than the limit; ``found`` is the number reached
    when the enumeration stopped (limit + 1)."""

    def __init__(self, found: int) -> None:
        super().__init__(found)
        self.found = found


def reachable_product(machines: Sequence[Machine], limit: int = MAX_COMBINATIONS) -> Product:
    """Breadth-first enumeration of the combinations reachable from the start states,
    one machine moving at a time (machine order, then rule order, at each combination).
    Raises :class:`TooManyCombinations` as soon as more than ``limit`` are reached."""
    out_of: list[dict[str, list[Transition]]] = []
    for m in machines:
        table: dict[str, list[Transition]] = {}
        for t in m.transitions:
            table.setdefault(t.source, []).append(t)
        out_of.append(table)
    start = tuple(m.start for m in machines)
    index: dict[tuple[str, ...], int] = {start: 0}
    combos: list[tuple[str, ...]] = [start]
    edges: list[Edge] = []
    todo: deque[int] = deque([0])
    while todo:
        i = todo.popleft()
        combo = combos[i]
        for k, table in enumerate(out_of):
            for t in table.get(combo[k], ()):
                nxt = (*combo[:k], t.target, *combo[k + 1:])
                j = index.get(nxt)
                if j is None:
                    if len(combos) >= limit:
                        raise TooManyCombinations(len(combos) + 1)
                    j = len(combos)
                    index[nxt] = j
                    combos.append(nxt)
                    todo.append(j)
                edges.append(Edge(i, j, k, t))
    return Product(tuple(machines), tuple(combos), tuple(edges))
